"""The engagement guard on the shipped shift scenarios (docs/shift.md section 20).

    PYTHONPATH=src python benchmarks/shift_guard_check.py [upshift upshift-lash ...]

Runs each scenario with both shift controllers with ``transmission.engage_guard`` off and on
and prints, per run, the first shift's duration (s), its speed difference at engagement
(rad/s), whether it completed, the engagements (all, outside the window) and the guard's holds.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from camt_mpc.sim.loader import load_scenario
from camt_mpc.sim.shift_controllers import shift_factory
from camt_mpc.sim.shift_loop import build_shift, simulate_shift
from camt_mpc.sim.shift_metrics import run_metrics


def main(names: list[str]) -> None:
    for name in names or ["upshift", "upshift-lash"]:
        base = load_scenario(name)
        for kind in ("proposed-shift", "conventional-shift"):
            for guard in (False, True):
                cfg = replace(base, transmission=replace(base.transmission, engage_guard=guard))
                setup = build_shift(cfg)
                m = run_metrics(simulate_shift(setup, shift_factory(kind)(setup, None)))
                sh = m["shifts"][0] if m["shifts"] else {}
                print(f"{name:14s} {kind:19s} guard={'on ' if guard else 'off'} "
                      f"duration {sh.get('shift_duration_s', float('nan')):.4f} s  "
                      f"d_omega {sh.get('engagement_speed_diff_rad_s', float('nan')):.4f} rad/s"
                      f"  completed {sh.get('completed')}  engagements {m['engagements']} "
                      f"(outside {m['engagements_outside_window']})  holds {m['engage_guard']}")


if __name__ == "__main__":
    main(sys.argv[1:])
