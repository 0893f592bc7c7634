"""Per-sample cost of the shift loop in each phase, and the wall time of a shift scenario.

    PYTHONPATH=src python benchmarks/bench_shift.py [SCENARIO]   (default: upshift, 20 s)

Runs the proposed and the conventional phase controllers once each (after a warm-up of the
compiled kernels) and prints, per phase, the samples taken and the mean controller cost per
sample (ms), plus the wall time of the run and its ratio to the simulated time.
"""

from __future__ import annotations

import sys
import time

from camt_mpc.sim.loader import load_scenario
from camt_mpc.sim.registry import get_controller
from camt_mpc.sim.shift_loop import build_shift, simulate_shift


def main(name: str = "upshift") -> None:
    cfg = load_scenario(name)
    print(f"{name}: {cfg.simulation.t_end_s:g} s simulated, dt = {cfg.simulation.dt_s:g} s")
    for kind in ("proposed-shift", "conventional-shift"):
        setup = build_shift(cfg)
        ctrl = get_controller(kind).factory(setup)
        t0 = time.perf_counter()
        run = simulate_shift(setup, ctrl)
        wall = time.perf_counter() - t0
        print(f"  {kind}: wall {wall:.2f} s ({wall / cfg.simulation.t_end_s:.3f} x real time)")
        for ph, ms in run.info["compute_per_phase_ms"].items():
            n = run.info["samples_per_phase"][ph]
            if n:
                print(f"    {ph:10} {n:6d} samples  {ms:8.3f} ms/sample")


if __name__ == "__main__":
    main(*sys.argv[1:2])
