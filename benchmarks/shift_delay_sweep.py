"""The shipped upshift with the real driveline (``upshift-lash``) over a CAN delay in both
directions: where each shift controller stops completing the shift (docs/shift.md section 19).
Not a timing benchmark: one run per cell, the run cut at ``--t-end`` s.

    PYTHONPATH=src python benchmarks/shift_delay_sweep.py [--delays-ms 0 1 2 3 5 10]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from camt_mpc.sim.loader import load_scenario
from camt_mpc.sim.shift_metrics import run_metrics
from camt_mpc.study.shift import run_shift_scenario

COLS = ("completed", "shift_duration_s", "torque_gap_s", "time_sync_s",
        "engagement_speed_diff_rad_s", "peak_jerk_m_s3")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delays-ms", type=float, nargs="*", default=[0, 1, 2, 3, 5, 10])
    ap.add_argument("--t-end", type=float, default=8.0)
    args = ap.parse_args(argv)
    base = load_scenario("upshift-lash")
    print("delay_ms controller " + " ".join(COLS) + " aborts outside_window frames_lost")
    for d in args.delays_ms:
        cfg = replace(base, driveline=replace(base.driveline, measurement_delay_s=d / 1e3,
                                              command_delay_s=d / 1e3),
                      simulation=replace(base.simulation, t_end_s=args.t_end))
        for kind, run in run_shift_scenario(cfg, ("proposed-shift",
                                                  "conventional-shift")).items():
            m = run_metrics(run)
            row = m["shifts"][0] if m["shifts"] else {}
            vals = [f"{row.get(c, float('nan')):.4g}" if isinstance(row.get(c), float)
                    else str(row.get(c)) for c in COLS]
            fr = run.info["driveline"].get("frames", {})
            lost = sum(v["lost"] for v in fr.values()) if fr else 0
            print(f"{d:g} {kind} " + " ".join(vals), m["shifts_aborted"],
                  m["engagements_outside_window"], lost, flush=True)


if __name__ == "__main__":
    main()
