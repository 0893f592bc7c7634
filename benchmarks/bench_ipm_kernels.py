"""Legacy single-function IPM kernel against the staged kernel, interleaved per problem.

Replays one sequence of online problems through the legacy kernel (``legacy_kernel.py``: the
kernel before it was split into stages, verbatim) and through
:class:`camt_mpc.online.solvers.ipm.InteriorPointSolver`, both warm-started with the legacy
kernel's fixed blend, kappa = 1 and no warm iteration cap (``adaptive_warm=False``,
``warm_centred_kappa=False``, ``warm_max_iter = max_iter``),
alternating which of the two solves a problem first. Reports the solve-time quantiles, the
iterations and the time per iteration of each, and asserts that both produce identical
iterates (status, iterations, every bit of z, the final S and Z, the info vector).
Not part of the test suite. Examples::

    python benchmarks/bench_ipm_kernels.py                       # recorded closed loops (~1100)
    python benchmarks/bench_ipm_kernels.py --steps 300
    python benchmarks/bench_ipm_kernels.py --synthetic 200       # paper problem, synthetic
    python benchmarks/bench_ipm_kernels.py --problems rec.npz    # record once, then reuse
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from legacy_kernel import load_legacy  # noqa: E402

LegacySolver = load_legacy().InteriorPointSolver

from camt_mpc.online.solvers.ipm import InteriorPointSolver  # noqa: E402
from camt_mpc.settings import DEFAULT_TOLERANCES  # noqa: E402


def load_problems(args):
    """(prob, problems, source) of the chosen sequence."""
    if args.synthetic:
        from camt_mpc.online.problem import paper_problem
        from camt_mpc.study.bench import synthetic_problems
        prob = paper_problem()
        return prob, synthetic_problems(prob, args.synthetic, seed=args.seed), \
            f"synthetic_problems(paper_problem(), {args.synthetic}, seed={args.seed})"
    from camt_mpc.study.replay import record_closed_loop_problems
    path = Path(args.problems) if args.problems else None
    if path is not None and path.exists():
        data = np.load(path)
        problems = list(zip(data["xs"], data["Fs"], strict=True))
        prob, _ = _scenario_problem(), None
    else:
        sys.stderr.write("recording the scenario 1 and 2 closed loops (reference solver)...\n")
        prob, problems = record_closed_loop_problems()
        if path is not None:
            np.savez(path, xs=np.array([p[0] for p in problems]),
                     Fs=np.array([p[1] for p in problems]))
    if args.steps is not None:
        problems = problems[:args.steps]
    return prob, problems, "scenario1+scenario2 closed loops (record_closed_loop_problems)"


def _scenario_problem():
    from camt_mpc.online.problem import OnlineProblem
    from camt_mpc.sim.closed_loop import build
    from camt_mpc.sim.config import load_scenario
    setup = build(load_scenario("scenario1"))
    return OnlineProblem.from_model(setup.model, setup.online_settings())


def _outputs(solver, r) -> tuple:
    """Everything that must be bit-identical between the two kernels."""
    z = None if r.z is None else r.z.tobytes()
    keys = sorted(k for k in solver.last_info if k != "warm_weight")   # not in the legacy
    info = np.array([solver.last_info[k] for k in keys]).tobytes()
    return (str(r.status), r.detail, int(r.iterations), z, solver._S_out.tobytes(),
            solver._Z_out.tobytes(), info)


def _summary(times_s: list[float], iters: list[int]) -> dict:
    t = np.asarray(times_s) * 1e3
    return {"median_ms": float(np.median(t)), "p90_ms": float(np.quantile(t, 0.9)),
            "p99_ms": float(np.quantile(t, 0.99)), "max_ms": float(t.max()),
            "iterations": int(sum(iters)), "us_per_iter": float(t.sum() * 1e3 / max(sum(iters), 1))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=None, help="replay the first STEPS problems")
    ap.add_argument("--synthetic", type=int, default=0, metavar="N",
                    help="N synthetic problems of the paper problem instead of the recording")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=1,
                    help="time each solve REPEATS times from the same warm start, keep the "
                         "fastest (robust on a loaded machine)")
    ap.add_argument("--problems", default=None, metavar="FILE.npz",
                    help="load the recorded problems from FILE (record and save when absent)")
    args = ap.parse_args()
    prob, problems, source = load_problems(args)
    # like for like: the legacy kernel's warm start (fixed blend, kappa = 1, no warm cap)
    tol = replace(DEFAULT_TOLERANCES, ipm=replace(
        DEFAULT_TOLERANCES.ipm, warm_centred_kappa=False,
        warm_max_iter=DEFAULT_TOLERANCES.ipm.max_iter))
    solvers = {"legacy": LegacySolver(prob),
               "staged": InteriorPointSolver(prob, tol, adaptive_warm=False)}
    first = {k: s.warmup() for k, s in solvers.items()}
    times = {k: [] for k in solvers}
    iters = {k: [] for k in solvers}
    n_diff = 0
    for i, (xs, Fs) in enumerate(problems):
        order = ("legacy", "staged") if i % 2 == 0 else ("staged", "legacy")
        out = {}
        for k in order:
            solver = solvers[k]
            prev = solver._prev
            best = np.inf
            for _ in range(max(1, args.repeats)):
                solver._prev = prev
                t0 = time.perf_counter()
                r = solver.solve(xs, Fs)
                best = min(best, time.perf_counter() - t0)
            times[k].append(best)
            iters[k].append(r.iterations)
            out[k] = _outputs(solver, r)
        if out["legacy"] != out["staged"]:
            n_diff += 1
            print(f"problem {i}: outputs differ", out["legacy"][:3], out["staged"][:3])
    print(f"source: {source}; {len(problems)} problems, interleaved, warm start, "
          f"fastest of {max(1, args.repeats)} timed solves per problem")
    print("| kernel | median ms | p90 ms | p99 ms | max ms | iterations | us/iter | 1st call ms |")
    print("|---|---|---|---|---|---|---|---|")
    for k in solvers:
        s = _summary(times[k], iters[k])
        print(f"| {k} | {s['median_ms']:.3f} | {s['p90_ms']:.3f} | {s['p99_ms']:.3f} | "
              f"{s['max_ms']:.2f} | {s['iterations']} | {s['us_per_iter']:.1f} | "
              f"{first[k]:.0f} |")
    ratio = np.median(times["staged"]) / np.median(times["legacy"])
    print(f"median staged / legacy = {ratio:.3f}; problems with differing outputs: {n_diff}")
    assert n_diff == 0, f"{n_diff} problems with differing iterates"


if __name__ == "__main__":
    main()
