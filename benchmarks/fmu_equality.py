"""The FMU of ``camt-mpc export --fmu`` stepped by FMPy in a closed loop with the Python plant
(:func:`camt_mpc.export.fmu_loop.ecu_closed_loop`), against the same loop with ``camt_step``
through ctypes, the loop of the controller FMU with the plant FMU against it, and the FMU loop
against the Python closed loops of ``proposed-c`` and ``proposed``: largest
and median |T_m| difference (N m), where the largest is, and the largest error of the linear
interpolation of the measured wheel speed over a period (what the ECU's observer integrates),
taken on the Python run's recorded trajectory (docs/deploy.md). Usage::

    python benchmarks/fmu_equality.py scenario2 [--t-end 30]
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace

import numpy as np

from camt_mpc.export.fmu import write_fmu
from camt_mpc.export.fmu_loop import FMPyECU, ecu_closed_loop, two_fmu_closed_loop
from camt_mpc.export.plant_fmu import write_plant_fmu
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def _interp_error(d: dict, T: float) -> float:
    """max |omega_w(t) - linear interpolation of omega_w between the samples| (rad/s)."""
    t, w = np.asarray(d["t"]), np.asarray(d["omega_w"])
    ts = np.arange(0.0, t[-1] + 1e-12, T)
    return float(np.max(np.abs(w - np.interp(t, ts, np.interp(ts, t, w)))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--t-end", type=float, default=None)
    a = ap.parse_args()
    cfg = load_scenario(a.scenario)
    if a.t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=a.t_end))
    setup = build(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        fmu = write_fmu(setup, tmp)
        with FMPyECU(fmu) as ecu:
            t, T_fmu, _ = ecu_closed_loop(setup, ecu)
            fallbacks, bad = ecu.get("fallbacks", "bad_inputs")
        _, T_two, z_two = two_fmu_closed_loop(setup, fmu, write_plant_fmu(setup, tmp))
    _, T_c, z_c = ecu_closed_loop(setup)
    print(f"{a.scenario}: {len(t)} samples, FMU fallbacks {fallbacks}, bad inputs {bad}")
    print(f"  FMU vs ctypes camt_step: max |dT_m| {np.max(np.abs(T_fmu - T_c)):.2e} N m")
    print(f"  controller FMU + plant FMU vs ctypes camt_step + Python plant: max |dT_m| "
          f"{np.max(np.abs(T_two - T_c)):.2e} N m, max |dz| {np.max(np.abs(z_two - z_c)):.2e}")
    for kind in ("proposed-c", "proposed"):
        d = simulate(setup, setup.make_controller(kind)).data
        err = np.abs(T_fmu - np.interp(t, d["t"], d["T_m"]))
        i = int(np.argmax(err))
        print(f"  FMU vs Python {kind}: max |dT_m| {err[i]:.2e} N m at t = {t[i]:.2f} s, "
              f"median {np.median(err):.2e} N m, "
              f"max / u_max {err[i] / cfg.controller.u_max:.2e}")
    print(f"  measured omega_w: max linear-interpolation error over T "
          f"{_interp_error(d, cfg.controller.T):.2e} rad/s "
          f"(Python run recorded every {d['t'][1] - d['t'][0]:.3g} s)")


if __name__ == "__main__":
    main()
