"""Largest relative torque difference of ``proposed-c`` against the default ``proposed`` in the
closed loop of a scenario, per sample (against ``max(|u|, 1e-3 u_max)``), the fraction of
samples with the same interior-point and tie-break iteration counts, and the reproducibility
floor of ``proposed`` itself (docs/deploy.md).

The floor: the numba kernels call BLAS (``np.dot``) for products of at least
``linalg.BLAS_MIN`` multiply-adds, the C uses plain loops. With ``--floor`` a second Python
process runs ``proposed`` with ``BLAS_MIN`` raised above every product (loops everywhere, its
own numba cache in a temporary directory) -- the same algorithm, rounded differently -- and its
distance to the default run is printed next to the C's. Usage::

    python benchmarks/sil_equality.py scenario1 [--t-end 30] [--vehicle k_f=4500,c_f=60] [--floor]

``--gamma-star-rel-tol R`` runs both controllers with ``Tolerances.gamma_star_rel_tol = R``
instead of the controller's default (1e-7) (and prints the mean interior-point iterations of
``proposed``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

U_FLOOR = 1e-3


def _setup(a):
    cfg = load_scenario(a.scenario)
    if a.t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=a.t_end))
    if a.vehicle:
        kw = {k: float(v) for k, v in (p.split("=") for p in a.vehicle.split(","))}
        cfg = replace(cfg, vehicle=replace(cfg.vehicle, **kw))
    return cfg, build(cfg)


def _run(setup, kind: str, tol=DEFAULT_TOLERANCES):
    ctrl = setup.make_controller(kind, tol=tol)
    simulate(setup, ctrl)
    return (np.array([r.u for r in ctrl.records]),
            np.array([(r.iterations, r.tie_break_iterations) for r in ctrl.records]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--vehicle", default="", help="vehicle overrides, e.g. k_f=4500,c_f=60")
    ap.add_argument("--floor", action="store_true", help="also run proposed without BLAS")
    ap.add_argument("--gamma-star-rel-tol", type=float, default=None)
    ap.add_argument("--loops-out", default="", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.loops_out:                      # the child process of --floor
        import camt_mpc.online.solvers.ipm.linalg as la

        la.BLAS_MIN = 1 << 60
        _cfg, setup = _setup(a)
        u, it = _run(setup, "proposed")
        np.savez(a.loops_out, u=u, it=it)
        return
    cfg, setup = _setup(a)
    tol = DEFAULT_TOLERANCES
    if a.gamma_star_rel_tol is not None:
        tol = replace(tol, gamma_star_rel_tol=a.gamma_star_rel_tol)
        if a.floor:
            ap.error("--floor runs the default tolerances only")
    u_p, it_p = _run(setup, "proposed", tol)
    u_c, it_c = _run(setup, "proposed-c", tol)
    print(f"mean interior-point iterations of proposed: {np.mean(it_p[:, 0]):.2f}")
    runs = {"C": (u_c, it_c)}
    if a.floor:
        with tempfile.TemporaryDirectory() as d:
            out = str(Path(d) / "loops.npz")
            env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(d) / "numba"))
            args = [sys.executable, __file__, a.scenario, "--loops-out", out]
            if a.t_end is not None:
                args += ["--t-end", str(a.t_end)]
            if a.vehicle:
                args += ["--vehicle", a.vehicle]
            subprocess.run(args, env=env, check=True)
            f = np.load(out)
            runs["python-loops"] = (f["u"], f["it"])
    floor = U_FLOOR * cfg.controller.u_max
    tag = f"{a.scenario}{' ' + a.vehicle if a.vehicle else ''}"
    for lab, (u, it) in runs.items():
        rel = np.abs(u - u_p) / np.maximum(np.abs(u_p), floor)
        same = np.mean(np.all(it == it_p, axis=1))
        print(f"{tag}: {lab} vs default proposed: max relative torque difference "
              f"{rel.max():.2e}, samples above 1e-6: {int(np.sum(rel > 1e-6))} of {len(rel)}, "
              f"same iteration counts: {same:.4f} (interior point alone "
              f"{np.mean(it[:, 0] == it_p[:, 0]):.4f})")
    if a.floor:
        u, _ = runs["python-loops"]
        rel = np.abs(u_c - u) / np.maximum(np.abs(u), floor)
        print(f"{tag}: C vs python-loops: max relative torque difference {rel.max():.2e}")


if __name__ == "__main__":
    main()
