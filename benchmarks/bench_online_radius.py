"""The per-sample perturbation radius bound (R) of the online solutions against the radius the
numpy verifier finds by bisection, on recorded problems of a scenario (issue 20, item 2), and
the bound's cost beside the verifier's (one run, side by side).

    python benchmarks/bench_online_radius.py                 # scenario2, 6 samples
    python benchmarks/bench_online_radius.py scenario1 --samples 4

For each chosen sample the recorded data (x(k), F(k-1)) are solved again (tailored IPM, then the
analytic centre within 1 % of min gamma, cold), and the bound is compared with the bisected
radius along the direction attacking the limiting block and along +-(A_l, B) (uniform scaling).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from camt_mpc.online.radius import RadiusBound, attack_direction, bisect_radius, limiting_block
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.tiebreak import AnalyticCentre
from camt_mpc.online.verify import Verifier, verify
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="scenario2")
    ap.add_argument("--samples", type=int, default=6)
    args = ap.parse_args(argv)
    setup = build(load_scenario(args.scenario))
    ctrl = setup.make_controller("proposed")
    simulate(setup, ctrl)
    prob = ctrl.problem
    log = ctrl.problem_log
    idx = np.unique(np.linspace(0, len(log) - 1, args.samples).astype(int))
    rb, ipm, ver = RadiusBound(prob), InteriorPointSolver(prob), Verifier(prob)
    last = None
    print("sample  bound(R)   limiting  bisected: attack    +uniform   -uniform   attack/R")
    for i in idx:
        xs, Fs = log[i]
        star = ipm.solve(xs, Fs)
        c = AnalyticCentre(prob, 0.01, warm_start=False).solve(xs, Fs, star.z)
        if not (star.solved and c.solved):
            print(f"{i:6d}  not solved again cold ({star.status}, {c.status})")
            continue
        last = (xs, Fs, c.z)
        v = verify(prob, xs, Fs, c.z)
        r = rb.bound(xs, Fs, c.z, v.min_eigs)
        name = limiting_block(rb, xs, Fs, c.z, v.min_eigs)
        rad = [bisect_radius(prob, xs, Fs, c.z, *attack_direction(prob, xs, Fs, c.z, name)),
               bisect_radius(prob, xs, Fs, c.z, np.array(prob.Ac), prob.Bc),
               bisect_radius(prob, xs, Fs, c.z, -np.array(prob.Ac), -prob.Bc)]
        flag = "" if r <= min(rad) else "  BOUND ABOVE A BISECTED RADIUS"
        print(f"{i:6d}  {r:.3e}  {name:8s}  {rad[0]:.3e}  {rad[1]:.3e}  {rad[2]:.3e}  "
              f"{rad[0] / r:8.1f}{flag}")
    if last is None:
        return 1
    xs, Fs, z = last
    chk = ver.check(xs, Fs, z)
    reps = 2000
    t0 = time.perf_counter()
    for _ in range(reps):
        ver.check(xs, Fs, z)
    t1 = time.perf_counter()
    for _ in range(reps):
        rb.bound(xs, Fs, z, chk.min_eigs)
    t2 = time.perf_counter()
    print(f"per call: verifier check {1e6 * (t1 - t0) / reps:.1f} us, bound (R) "
          f"{1e6 * (t2 - t1) / reps:.1f} us (ratio {(t2 - t1) / (t1 - t0):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
