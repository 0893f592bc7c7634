"""Driveline loop cost: every element on (lash events, motor lag, sensor, network) vs the ideal
loop, in the same run; and the cost per simulated second of a 0.5 s and a 5 s run with events.

The ideal run is ``tipin-can`` with its ``[driveline]`` table removed (the compiled loop of
``camt_mpc.sim.engine``), the driveline run is ``tipin-can`` as shipped (the event loop of
``camt_mpc.sim.driveline_engine``). Runs alternate; the minimum ``info["wall_time_s"]`` over the
repeats of each (the least disturbed by other load on the machine; the median is in the JSON)
is reported with the part spent outside the controller (the loop's own cost), and the load
average; "lash/no lash" is the 5 s run against the same run without lash (the cost of the
contact events), "per sim s 5/0.5" the wall time per simulated second of the 5 s run over the
0.5 s run (in brackets: the same for the ideal loop). Usage::

    python benchmarks/bench_driveline.py [--repeats 3] [--controllers lqr,proposed] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from dataclasses import replace

from camt_mpc.serialize import versions
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.sim.driveline_config import DrivelineConfig


def _short(cfg, t_end: float):
    """``cfg`` cut to ``t_end`` s, with the reference steps inside the run kept."""
    steps = tuple(s for s in cfg.reference.steps if s[0] < t_end - 1e-9)
    return replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end),
                   reference=replace(cfg.reference, steps=steps))


def _wall(setup, kind: str) -> tuple[float, float, int]:
    r = simulate(setup, kind)
    ctrl = float(r.compute_times_s.sum())
    return r.info["wall_time_s"], r.info["wall_time_s"] - ctrl, r.info.get(
        "driveline", {}).get("n_events", 0)


def main() -> None:
    """Run the benchmark and print a table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--controllers", default="lqr,proposed")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    full = load_scenario("tipin-can")
    ideal = replace(full, driveline=DrivelineConfig())
    out: dict = {"repeats": args.repeats, "versions": versions(True), "controllers": {},
                 "load_average_start": os.getloadavg()[0]}
    for kind in args.controllers.split(","):
        setups = {"ideal": build(ideal), "driveline": build(full),
                  "driveline_0.5s": build(_short(full, 0.5)),
                  "ideal_0.5s": build(_short(ideal, 0.5)),
                  "driveline_no_lash": build(replace(full, driveline=replace(
                      full.driveline, lash_rad=0.0)))}
        for s in setups.values():          # warm up: numba cache load, solver setup
            simulate(replace(s, config=_short(s.config, 0.05)), kind)
        res: dict[str, list] = {k: [] for k in setups}
        for _ in range(args.repeats):
            for name, s in setups.items():
                res[name].append(_wall(s, kind))
        row = {}
        for name, vals in res.items():
            t_end = setups[name].config.simulation.t_end_s
            row[name] = {"wall_s": min(v[0] for v in vals),
                         "wall_median_s": statistics.median(v[0] for v in vals),
                         "loop_s": min(v[1] for v in vals),
                         "events": vals[0][2], "t_end_s": t_end}
            row[name]["wall_per_sim_s"] = row[name]["wall_s"] / t_end
        row["ratio_wall"] = row["driveline"]["wall_s"] / row["ideal"]["wall_s"]
        row["ratio_loop"] = row["driveline"]["loop_s"] / row["ideal"]["loop_s"]
        row["per_sim_s_5s_over_0.5s"] = (row["driveline"]["wall_per_sim_s"]
                                         / row["driveline_0.5s"]["wall_per_sim_s"])
        row["ideal_per_sim_s_5s_over_0.5s"] = (row["ideal"]["wall_per_sim_s"]
                                               / row["ideal_0.5s"]["wall_per_sim_s"])
        row["ratio_lash_events"] = (row["driveline"]["wall_s"]
                                    / row["driveline_no_lash"]["wall_s"])
        out["controllers"][kind] = row
    out["load_average_end"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print(f"{'controller':12s} {'ideal s':>9s} {'driveline s':>12s} {'ratio':>6s} "
          f"{'loop ratio':>10s} {'events':>7s} {'lash/no lash':>12s} "
          f"{'per sim s 5/0.5 (ideal)':>24s}")
    for kind, r in out["controllers"].items():
        print(f"{kind:12s} {r['ideal']['wall_s']:9.3f} {r['driveline']['wall_s']:12.3f} "
              f"{r['ratio_wall']:6.2f} {r['ratio_loop']:10.2f} {r['driveline']['events']:7d} "
              f"{r['ratio_lash_events']:12.2f} {r['per_sim_s_5s_over_0.5s']:15.2f} "
              f"({r['ideal_per_sim_s_5s_over_0.5s']:.2f})")
    print(f"load average (1 min) at start / end: {out['load_average_start']:.2f} / "
          f"{out['load_average_end']:.2f}")


if __name__ == "__main__":
    main()
