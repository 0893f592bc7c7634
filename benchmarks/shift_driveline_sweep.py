"""Per-shift metrics of the upshift with each element of the [driveline] table alone and all
together (``upshift-lash``), for the proposed and the conventional shift controllers
(docs/shift.md section 8.1). Not a timing benchmark: one run per cell.

    PYTHONPATH=src python benchmarks/shift_driveline_sweep.py [--only NAME ...]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from camt_mpc.sim.driveline_config import DrivelineConfig
from camt_mpc.sim.loader import load_scenario
from camt_mpc.sim.shift_metrics import run_metrics
from camt_mpc.study.shift import run_shift_scenario

LASH_PHI = 0.0648 + 0.005   # upshift's initial twist with the 0.01 rad lash closed
VARIANTS = {
    "ideal": {},
    "lash": {"lash_rad": 0.01},
    "lag-2ms": {"motor_time_constant_s": 0.002},
    "lag-2ms-rate-2000": {"motor_time_constant_s": 0.002, "motor_rate_limit_Nm_per_s": 2000.0},
    "lag-2ms-rate-20000": {"motor_time_constant_s": 0.002,
                           "motor_rate_limit_Nm_per_s": 20000.0},
    "envelope": {"motor_peak_torque_Nm": 280.0, "motor_peak_power_W": 80000.0},
    "sensor-4096-10ms": {"sensor_counts_per_rev": 4096},
    "sensor-4096-2ms": {"sensor_counts_per_rev": 4096, "sensor_window_s": 0.002},
    "upshift-lash": None,
}
COLS = ("completed", "shift_duration_s", "torque_gap_s", "engagement_speed_diff_rad_s",
        "engage_d_omega_measured_rad_s", "engagement_impact_Nms", "peak_jerk_m_s3",
        "lash_contacts", "impact_velocity_max_rad_s")


def config(name: str):
    """The scenario of a variant."""
    if VARIANTS[name] is None:
        return load_scenario(name)
    cfg = load_scenario("upshift")
    dl = VARIANTS[name]
    cfg = replace(cfg, driveline=DrivelineConfig(**dl))
    if dl.get("lash_rad", 0) > 0:
        cfg = replace(cfg, initial=replace(cfg.initial, state=(547.7, 39.53, LASH_PHI)))
    return cfg


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=list(VARIANTS))
    args = ap.parse_args(argv)
    print("variant controller " + " ".join(COLS))
    for name in args.only:
        runs = run_shift_scenario(config(name), ("proposed-shift", "conventional-shift"))
        for kind, run in runs.items():
            m = run_metrics(run)
            row = m["shifts"][0]
            vals = []
            for c in COLS:
                v = row.get(c, float("nan"))
                vals.append(f"{v:.4g}" if isinstance(v, float) else str(v))
            print(name, kind, " ".join(vals), f"aborts={m['shifts_aborted']}",
                  f"outside_window={m['engagements_outside_window']}", flush=True)


if __name__ == "__main__":
    main()
