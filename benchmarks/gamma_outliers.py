"""Who is right where the tailored IPM and the CVXPY reference disagree on gamma?

Records the online problems of the scenario 1 and 2 closed loops (as ``camt-mpc bench``),
solves each with the reference (CVXPY + Clarabel, default tolerances) and the IPM (cold), and
re-solves the problems with the largest relative gamma difference with Clarabel at 1e-11 gap
and feasibility tolerances. For each it prints the three gammas and the relative LMI violation
(``verify().max_violation``) of the reference's and the tight solve's points. Usage::

    python benchmarks/gamma_outliers.py [--steps 200] [--top 4]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.solvers.reference import CvxpyClarabelSolver
from camt_mpc.online.verify import verify
from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.study.replay import record_closed_loop_problems


def main() -> None:
    """Find the largest gamma differences and re-solve them tightly."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=None, help="first N recorded problems")
    ap.add_argument("--top", type=int, default=4)
    args = ap.parse_args()
    prob, problems = record_closed_loop_problems()
    problems = problems[:args.steps]
    ref = CvxpyClarabelSolver(prob)
    ipm = InteriorPointSolver(prob, warm_start=False)
    tol = replace(DEFAULT_TOLERANCES, clarabel=replace(DEFAULT_TOLERANCES.clarabel,
                                                       tol_gap=1e-11, tol_feas=1e-11))
    tight = CvxpyClarabelSolver(prob, tol)
    diffs = []
    for k, (xs, Fs) in enumerate(problems):
        a, b = ref.solve(xs, Fs), ipm.solve(xs, Fs)
        if a.solved and b.solved:
            diffs.append(((b.z[-2] - a.z[-2]) / abs(a.z[-2]), k))
    diffs.sort(key=lambda d: -abs(d[0]))
    print(f"{len(problems)} problems, {len(diffs)} solved by both; largest |gamma_ipm - "
          "gamma_ref| / gamma_ref:")
    for d, k in diffs[:args.top]:
        xs, Fs = problems[k]
        a, b, t = ref.solve(xs, Fs), ipm.solve(xs, Fs), tight.solve(xs, Fs)
        tg = f"{t.z[-2]:.9f}" if t.solved else "none"
        tv = f"{verify(prob, xs, Fs, t.z).max_violation:.1e}" if t.solved else "-"
        print(f"problem {k:4d}: ipm - ref {d:+.2e}; gamma ref {a.z[-2]:.9f} ({a.status}, "
              f"violation {verify(prob, xs, Fs, a.z).max_violation:.1e}), ipm {b.z[-2]:.9f}, "
              f"tight {tg} ({t.status}, violation {tv})")


if __name__ == "__main__":
    main()
