"""Largest relative torque difference of ``proposed-c`` against ``proposed`` (default and with
gamma* to 1e-9) and of the default against the tight Python run, per sample, in the closed
loop of a scenario (docs/deploy.md). Differences are taken against ``max(|u|, 1e-3 u_max)``.
Usage::

    python benchmarks/sil_equality.py scenario1 [--t-end 30]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_export import TIGHT, U_FLOOR  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--t-end", type=float, default=None)
    a = ap.parse_args()
    cfg = load_scenario(a.scenario)
    if a.t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=a.t_end))
    setup = build(cfg)
    u = {}
    for lab, kind, tol in (("default", "proposed", None), ("tight", "proposed", TIGHT),
                           ("C", "proposed-c", None)):
        ctrl = setup.make_controller(kind) if tol is None else setup.make_controller(kind,
                                                                                     tol=tol)
        simulate(setup, ctrl)
        u[lab] = np.array([r.u for r in ctrl.records])
    floor = U_FLOOR * cfg.controller.u_max
    for x, y in (("C", "tight"), ("C", "default"), ("default", "tight")):
        rel = np.abs(u[x] - u[y]) / np.maximum(np.abs(u[y]), floor)
        print(f"{a.scenario}: {x} vs {y}: max relative torque difference {rel.max():.2e} "
              f"over {len(rel)} samples")


if __name__ == "__main__":
    main()
