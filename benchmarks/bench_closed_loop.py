"""Closed-loop wall time: the pure-Python RK4 loop vs the compiled (numba) loop.

Runs scenario 1 (5 s by default) with the proposed controller solving at every sample
(``gain_hold = false``, solver ipm) and with the continuous baseline, alternating the two
engines on the same setup, and prints the median ``info["wall_time_s"]`` of each, the part
spent in the controller, and the ratio. Usage::

    python benchmarks/bench_closed_loop.py [--repeats 5] [--t-end 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
from dataclasses import replace

from camt_mpc.serialize import versions
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def main() -> None:
    """Run the benchmark and print a table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--t-end", type=float, default=5.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, controller=replace(cfg.controller, gain_hold=False, solver="ipm"),
                  simulation=replace(cfg.simulation, t_end_s=args.t_end))
    setup = build(cfg)
    for kind in ("proposed", "baseline"):   # warm up: numba compile/cache load, solver setup
        for engine in ("compiled", "python"):
            simulate(replace(setup, config=replace(cfg, simulation=replace(
                cfg.simulation, t_end_s=0.05))), kind, engine=engine)
    out: dict = {"t_end_s": args.t_end, "repeats": args.repeats, "versions": versions(True)}
    for kind in ("proposed", "baseline"):
        wall: dict[str, list[float]] = {"python": [], "compiled": []}
        ctrl: dict[str, list[float]] = {"python": [], "compiled": []}
        for _ in range(args.repeats):
            for engine in ("python", "compiled"):
                res = simulate(setup, kind, engine=engine)
                wall[engine].append(res.info["wall_time_s"])
                ctrl[engine].append(float(res.compute_times_s.sum()))
        med = {e: statistics.median(w) for e, w in wall.items()}
        med_c = {e: statistics.median(c) for e, c in ctrl.items()}
        out[kind] = {"wall_median_s": med, "controller_median_s": med_c,
                     "loop_only_median_s": {e: med[e] - med_c[e] for e in med},
                     "ratio_python_over_compiled": med["python"] / med["compiled"],
                     "wall_s": wall}
    if args.json:
        print(json.dumps(out))
        return
    print(f"scenario 1, t_end = {args.t_end} s, {args.repeats} alternating repeats, medians")
    print(f"{'controller':10} {'python (s)':>11} {'compiled (s)':>13} {'ratio':>7} "
          f"{'controller part (s)':>20} {'loop only py/cc (s)':>22}")
    for kind in ("proposed", "baseline"):
        d = out[kind]
        w, c, lo = d["wall_median_s"], d["controller_median_s"], d["loop_only_median_s"]
        print(f"{kind:10} {w['python']:11.3f} {w['compiled']:13.3f} "
              f"{d['ratio_python_over_compiled']:7.1f} {c['compiled']:20.3f} "
              f"{lo['python']:10.3f} / {lo['compiled']:.3f}")


if __name__ == "__main__":
    main()
