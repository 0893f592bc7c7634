"""The online solvers on seeded problems outside the recorded sequence (the large fuzz run).

Generates :func:`camt_mpc.online.solvers.fuzz.generate` cases (random vehicles and tuning,
synthetic sizes, random states, states at 0.97-0.999 of the feasibility edge) and solves each
with the interior-point method (warm-started per problem, as in the loop) and Clarabel's API;
prints the status counts per kind, the give-up rates (neither a verified point nor an
infeasibility verdict) and the iteration counts of the IPM. Not part of the test suite::

    python benchmarks/bench_ipm_fuzz.py --seed 1 --vehicles 300 --synthetic 200 --edge 100
"""

from __future__ import annotations

import argparse
import collections
import json
import warnings

import numpy as np

from camt_mpc.online.solvers import SolverStatus
from camt_mpc.online.solvers.clarabel import ClarabelDirectSolver
from camt_mpc.online.solvers.fuzz import generate
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.verify import verify

_INFEASIBLE = (SolverStatus.INFEASIBLE, SolverStatus.INFEASIBLE_WITHIN_RADIUS)


def _outcome(case, r) -> str:
    if r.solved:
        return "point" if verify(case.prob, case.xs, case.Fs_prev, r.z).ok else "unverified"
    return "infeasible" if r.status in _INFEASIBLE else "give-up"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--vehicles", type=int, default=100)
    ap.add_argument("--synthetic", type=int, default=60)
    ap.add_argument("--edge", type=int, default=40)
    ap.add_argument("--states", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    warnings.filterwarnings("ignore")
    cases = generate(args.seed, args.vehicles, args.synthetic, args.edge, args.states)
    counts: dict = collections.defaultdict(collections.Counter)
    iters: dict = collections.defaultdict(list)
    solvers: dict = {}
    for c in cases:
        if id(c.prob) not in solvers:
            solvers[id(c.prob)] = (InteriorPointSolver(c.prob), ClarabelDirectSolver(c.prob))
        ipm, cla = solvers[id(c.prob)]
        r, rc = ipm.solve(c.xs, c.Fs_prev), cla.solve(c.xs, c.Fs_prev)
        counts[("ipm", c.kind)][_outcome(c, r)] += 1
        counts[("clarabel", c.kind)][_outcome(c, rc)] += 1
        counts[("ipm-status", c.kind)][str(r.status)] += 1
        iters[c.kind].append(r.iterations)
    out = {"n_cases": len(cases), "seed": args.seed,
           "counts": {f"{a}/{b}": dict(v) for (a, b), v in sorted(counts.items())},
           "ipm_iterations": {k: {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)),
                                  "max": int(max(v))} for k, v in iters.items()}}
    for kind in ("vehicle", "synthetic", "edge"):
        for path in ("ipm", "clarabel"):
            cnt = counts[(path, kind)]
            n = sum(cnt.values())
            if n:
                print(f"{kind:10s} {path:9s} n={n:5d} give-up {cnt['give-up'] / n:6.2%} "
                      f"unverified {cnt['unverified'] / n:6.2%} {dict(cnt)}")
    print(json.dumps(out, indent=1))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
