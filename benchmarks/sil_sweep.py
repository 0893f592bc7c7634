"""Distribution of the ``proposed-c`` / ``proposed`` torque difference over a sweep of vehicles
(docs/deploy.md, issue 24 item 2).

For every vehicle of :data:`VEHICLES` (overrides of the scenario's Table 1 vehicle: masses,
inertias, shaft stiffness and damping, wheel radius, gear ratio, within
:data:`camt_mpc.model.params.VEHICLE_RANGES` and around a passenger car) and every scenario
window of ``--cases``, the closed loop is run with ``proposed`` and with ``proposed-c`` (the
exported C through ctypes) at each ``--gamma-star-rel-tol`` value, and one JSON line per run is
written (appended) to ``--out``: the largest relative torque difference at any sample (against
``max(|u_py|, 1e-3 u_max)``, :func:`relative_difference`), the number of samples above 1e-6,
the fraction of samples with the same iteration counts and the mean interior-point iterations
and tie-break Newton steps of ``proposed``. Usage::

    python benchmarks/sil_sweep.py --out sweep.jsonl [--vehicles 0,1,2] \\
        [--cases scenario2:3,scenario1:3,udds:30] [--gamma-star-rel-tol 1e-5,1e-6]
    python benchmarks/sil_sweep.py --summarise sweep.jsonl    # one line per run, then the worst

A vehicle whose closed loop cannot be built (e.g. no certified offline design, or a cycle whose
reference fixes another wheel radius) is recorded with its error and skipped.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

#: the vehicle overrides of the sweep (none is a shipped vehicle; 0-2 are the rows of the
#: docs/deploy.md table)
VEHICLES: tuple[dict[str, float], ...] = (
    {"m_v": 1500.0, "J_w": 6.0},
    {"r_w": 0.3, "i_g": 3.2},
    {"k_f": 4500.0, "c_f": 60.0},
    {"m_v": 800.0, "J_m": 0.02, "k_f": 8000.0, "c_f": 30.0},
    {"m_v": 2200.0, "J_w": 8.0, "i_g": 4.5, "r_w": 0.33},
    {"k_f": 3000.0, "c_f": 25.0, "J_g": 0.8},
    {"k_f": 12000.0, "c_f": 90.0, "m_v": 1300.0, "i_o": 4.1},
    {"J_m": 0.03, "J_w": 4.0, "r_w": 0.26, "i_g": 2.8, "c_m": 0.3},
    {"m_v": 1800.0, "k_f": 5000.0, "c_f": 50.0, "i_g": 4.0},
    {"m_v": 1000.0, "J_w": 3.0, "k_f": 7000.0, "c_f": 35.0, "r_w": 0.29},
)

U_FLOOR = 1e-3
"""Relative differences are taken against ``max(|u_py|, U_FLOOR u_max)``."""


def relative_difference(u_c: np.ndarray, u_p: np.ndarray, u_max: float) -> np.ndarray:
    """``|u_c - u_p| / max(|u_p|, 1e-3 u_max)`` per sample (u in N m)."""
    return np.abs(u_c - u_p) / np.maximum(np.abs(u_p), U_FLOOR * u_max)


def _run(setup, kind: str, tol):
    ctrl = setup.make_controller(kind, tol=tol)
    simulate(setup, ctrl)
    return (np.array([r.u for r in ctrl.records]),
            np.array([(r.iterations, r.tie_break_iterations) for r in ctrl.records]))


def one_case(scenario: str, t_end: float, vehicle: dict[str, float], rel_tol: float,
             gap_tol: float | None = None) -> dict:
    """The numbers of one (scenario window, vehicle, gamma_star_rel_tol) run; ``gap_tol``
    overrides ``IPMSettings.gap_tol`` (the floor of the minimum-gamma solve's gap)."""
    row: dict = {"scenario": scenario, "t_end": t_end, "vehicle": vehicle,
                 "gamma_star_rel_tol": rel_tol}
    t0 = time.process_time()
    try:
        cfg = load_scenario(scenario)
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end),
                      vehicle=replace(cfg.vehicle, **vehicle))
        tol = replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=rel_tol)
        if gap_tol is not None:
            tol = replace(tol, ipm=replace(tol.ipm, gap_tol=gap_tol))
            row["ipm_gap_tol"] = gap_tol
        setup = build(cfg, tol)
        u_p, it_p = _run(setup, "proposed", tol)
        u_c, it_c = _run(setup, "proposed-c", tol)
    except Exception as exc:   # noqa: BLE001 - a sweep records and skips a failed vehicle
        row["error"] = f"{type(exc).__name__}: {exc}"
        return row
    rel = relative_difference(u_c, u_p, float(cfg.controller.u_max))
    row.update(samples=int(len(rel)), max_rel=float(rel.max()),
               k_max=int(np.argmax(rel)), above_1e6=int(np.sum(rel > 1e-6)),
               same_iterations=float(np.mean(np.all(it_c == it_p, axis=1))),
               ipm_mean=float(np.mean(it_p[:, 0])), newton_mean=float(np.mean(it_p[:, 1])),
               cpu_s=time.process_time() - t0)
    return row


def summarise(path: str) -> None:
    """Print one line per run of a JSON-lines file (the last row of a repeated run), then per
    gamma_star_rel_tol the worst run and the runs above 1e-6."""
    rows: dict = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            r = json.loads(line)
            key = (r["vehicle_index"], r["scenario"], r["t_end"], r["gamma_star_rel_tol"],
                   r.get("ipm_gap_tol"))
            rows[key] = r
    for key, r in sorted(rows.items(), key=lambda kv: (kv[0][3], kv[0][0], kv[0][1])):
        head = f"{key[3]:7.0e} vehicle {key[0]} {key[1]:9} {key[2]:5.0f} s"
        if "error" in r:
            print(f"{head}  not run: {r['error'][:80]}")
            continue
        print(f"{head}  max {r['max_rel']:.2e} (k {r['k_max']}), above 1e-6: "
              f"{r['above_1e6']}/{r['samples']}, same iterations {r['same_iterations']:.3f}, "
              f"IPM it {r['ipm_mean']:.2f}")
    for tol in sorted({k[3] for k in rows}):
        ok = [r for k, r in rows.items() if k[3] == tol and "error" not in r]
        worst = max(ok, key=lambda r: r["max_rel"])
        print(f"gamma_star_rel_tol {tol:.0e}: {len(ok)} runs, "
              f"{sum(r['above_1e6'] > 0 for r in ok)} above 1e-6, largest {worst['max_rel']:.2e} "
              f"(vehicle {worst['vehicle_index']}, {worst['scenario']})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", help="JSON-lines file (appended)")
    ap.add_argument("--summarise", default="", help="print the summary of a JSON-lines file")
    ap.add_argument("--vehicles", default="", help="indices into VEHICLES (default: all)")
    ap.add_argument("--cases", default="scenario2:3,scenario1:3",
                    help="comma-separated SCENARIO:T_END_S")
    ap.add_argument("--gamma-star-rel-tol", default="1e-5", help="comma-separated values")
    ap.add_argument("--ipm-gap-tol", type=float, default=None,
                    help="override IPMSettings.gap_tol (default: unchanged)")
    a = ap.parse_args()
    if a.summarise:
        summarise(a.summarise)
        return
    if not a.out:
        ap.error("--out is required (or --summarise FILE)")
    idx = [int(i) for i in a.vehicles.split(",")] if a.vehicles else range(len(VEHICLES))
    cases = [(s, float(t)) for s, t in (c.split(":") for c in a.cases.split(","))]
    tols = [float(r) for r in a.gamma_star_rel_tol.split(",")]
    for i in idx:
        for scenario, t_end in cases:
            for r in tols:
                row = one_case(scenario, t_end, VEHICLES[i], r, a.ipm_gap_tol)
                row["vehicle_index"] = i
                with open(a.out, "a", encoding="utf-8") as fh:
                    fh.write(json.dumps(row) + "\n")
                print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
