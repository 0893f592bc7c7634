"""Give-up verdicts of the tailored IPM on a wide draw of other vehicles (issue 20, item 7).

Every VehicleParams parameter (except g) scaled by a log-uniform factor in [0.2, 5] (draws
outside the allowed ranges skipped), the +-0.58 box by [0.3, 3], u_max log-uniform in [1, 1000]
N m (Bryson weights), w_max in [5, 30] N m, alpha in [0.01, 0.5], (50) dropped in 30 % of the
draws or eps = -0.26 x [0.3, 4], q_min in {0, 0.01, 0.1, 1}; four random states and previous
gains per vehicle (:func:`camt_mpc.online.solvers.fuzz.random_state` / ``random_gain``); each
problem solved once by a fresh solver (cold, no certificate reuse).

Prints the statuses and the solves whose verdict came from a give-up (a run that ended at the
iteration limit or stalled, whose kept dual iterate passed the numpy certificate check): before
the give-up check those were ``max_iter`` / ``numerical_error``.

    python benchmarks/bench_giveup_verdicts.py --seed 7 --vehicles 150
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import Counter

import numpy as np

from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings
from camt_mpc.online.solvers import fuzz
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.paper import bryson_weights


def wide_cases(seed: int, n: int):
    """The problems of the module docstring, in draw order: ``(k, j, prob, xs, Fs)``."""
    rng = np.random.default_rng(seed)
    base = VehicleParams()
    for k in range(n):
        kw = {f.name: getattr(base, f.name) * float(np.exp(rng.uniform(np.log(0.2), np.log(5))))
              for f in dataclasses.fields(base) if f.name != "g"}
        th = 0.58 * rng.uniform(0.3, 3)
        try:
            veh = VehicleParams(**kw)
        except Exception:  # noqa: BLE001 - a draw outside the allowed ranges
            continue
        model = PolytopicErrorModel.from_vehicle(veh, ParameterBox(-th, th))
        u_max = float(np.exp(rng.uniform(np.log(1), np.log(1000))))
        L, R = bryson_weights(u_max)
        st = OnlineProblemSettings(
            T=0.01, u_max=[u_max], w_max=[10 * rng.uniform(0.5, 3)], L_weight=L, R_weight=R,
            alpha=rng.uniform(0.01, 0.5),
            eps=(None if rng.random() < .3 else -0.26 * rng.uniform(0.3, 4)),
            q_min=rng.choice([0.0, 0.01, 0.1, 1.0]))
        try:
            prob = OnlineProblem.from_model(model, st)
        except Exception:  # noqa: BLE001
            continue
        for j in range(4):
            yield k, j, prob, fuzz.random_state(rng, prob.n), fuzz.random_gain(rng, prob.m, prob.n)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--vehicles", type=int, default=150)
    args = ap.parse_args(argv)
    count: Counter = Counter()
    for k, j, prob, xs, Fs in wide_cases(args.seed, args.vehicles):
        s = InteriorPointSolver(prob, reuse_certificates=False)
        r = s.solve(xs, Fs)
        count[str(r.status)] += 1
        if s.n_give_up_verdicts or r.status in ("max_iter", "numerical_error"):
            count["give-up runs"] += 1
            count["give-up verdicts"] += int(s.n_give_up_verdicts > 0)
            print(f"vehicle {k} state {j}: {r.status} after {r.iterations} iterations, "
                  f"radius {r.radius:.3g}; {r.detail}")
    print(dict(count))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
