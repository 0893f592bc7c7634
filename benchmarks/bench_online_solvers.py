"""Benchmark the online solvers (reference CVXPY+Clarabel, Clarabel API, tailored IPM).

Replays an identical sequence of online problems through every path, interleaved per problem,
and prints the table and the JSON result: either a closed-loop-like synthetic sequence
(``synthetic_problems``) or, with ``--recorded``, the problems of the real scenario 1 and 2
closed loops (``camt_mpc.study.replay.record_closed_loop_problems``, gain hold off; recording takes
about 45 s). Not part of the test suite. Examples::

    python benchmarks/bench_online_solvers.py --recorded
    python benchmarks/bench_online_solvers.py --steps 400 --json bench.json
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings
from camt_mpc.study.bench import format_bench_table, run_bench, synthetic_problems


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recorded", action="store_true",
                    help="replay the recorded scenario 1 + 2 closed-loop problems")
    ap.add_argument("--steps", type=int, default=None,
                    help="number of problems (default: 400 synthetic, all recorded)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--paths", nargs="*", default=None)
    ap.add_argument("--json", default=None, help="write the result dict to this file")
    args = ap.parse_args()
    if args.recorded:
        from camt_mpc.study.replay import record_closed_loop_problems
        prob, problems = record_closed_loop_problems()
        if args.steps is not None:
            problems = problems[:args.steps]
    else:
        ub = 100.0
        model = PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))
        st = OnlineProblemSettings(T=0.01, u_max=[ub], w_max=[10.0],
                                   L_weight=np.diag([1 / 50**2, 1 / 5**2, 1 / 0.01**2]),
                                   R_weight=np.array([[1 / ub**2]]), alpha=0.05, eps=-0.26,
                                   q_min=0.01)
        prob = OnlineProblem.from_model(model, st)
        problems = synthetic_problems(prob, 400 if args.steps is None else args.steps,
                                      seed=args.seed)
    res = run_bench(prob, problems, paths=args.paths, repeats=args.repeats)
    if args.recorded:
        res["source"] = "scenario1+scenario2 closed loops, gain hold off, reference solver"
    print(format_bench_table(res))
    print(json.dumps(res, indent=2, allow_nan=False))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2, allow_nan=False)


if __name__ == "__main__":
    main()
