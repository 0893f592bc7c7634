"""``camt-mpc compare`` on shift scenarios: one per-shift table (docs/shift.md, section 14).

Every registered shift controller (or the ones asked for) runs every scenario, one after the
other in this process; each gear change is one row::

    OUT/comparison.csv      one row per scenario x controller x shift (:data:`SHIFT_COLUMNS`)
    OUT/comparison.md       the table, and who wins which metric by how much
    OUT/comparison.json     rows, the verdicts and the configuration
    OUT/<scenario>/<controller>/metrics.json
    OUT/manifest.json

Verdicts (:func:`verdicts`): for each metric (smaller is better), over the shifts both
controllers completed, the number of shifts each wins and the mean of the ratio
``controller / reference`` (the reference is ``proposed-shift``); aborts are counted per
controller.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from camt_mpc.outputs import check_output_dir, output_folder
from camt_mpc.serialize import atomic_write_json, atomic_write_text, versions

SHIFT_COLUMNS: tuple[tuple[str, str, int], ...] = (
    ("shift_duration_s", "duration (s)", 3),
    ("torque_gap_s", "torque gap (s)", 3),
    ("engagement_speed_diff_rad_s", "speed diff. at engagement (rad/s)", 3),
    ("engagement_impact_Nms", "impact (N m s)", 3),
    ("peak_jerk_m_s3", "peak jerk (m/s^3)", 3),
    ("speed_lost_kmh", "speed lost (km/h)", 3),
    ("twist_estimate_err_max_rad", "twist est. err (rad)", 2),
)
"""Per-shift metrics of the table: key, header, significant digits (smaller is better)."""

REFERENCE = "proposed-shift"
"""The controller the others are compared with."""


def shift_controller_names(kinds: Sequence[str]) -> tuple[str, ...]:
    """The shift controllers to run: every registered one when ``kinds`` is the one-speed
    default list (all of :data:`~camt_mpc.sim.closed_loop.CONTROLLER_KINDS`), else ``kinds``
    mapped by :data:`~camt_mpc.sim.shift_controllers.SHIFT_ALIASES` (a one-speed controller is
    a :class:`~camt_mpc.errors.ConfigError` listing the shift controllers)."""
    from camt_mpc.sim.closed_loop import CONTROLLER_KINDS
    from camt_mpc.sim.registry import controller_names, get_controller
    from camt_mpc.sim.shift_controllers import SHIFT_ALIASES, SHIFT_FLAG, shift_factory

    if tuple(kinds) == tuple(CONTROLLER_KINDS):
        return tuple(n for n in controller_names()
                     if getattr(get_controller(n).factory, SHIFT_FLAG, False))
    for k in kinds:
        shift_factory(k)
    return tuple(dict.fromkeys(SHIFT_ALIASES.get(k, k) for k in kinds))


def shift_rows(name: str, run, controller: str | None = None) -> list[dict[str, Any]]:
    """Rows of one run (:class:`~camt_mpc.sim.shift_loop.ShiftRun`) of scenario ``name``
    (``controller``: its registered name, default the run's)."""
    from camt_mpc.sim.shift_metrics import shift_metrics

    out = []
    for r in shift_metrics(run):
        row = {"scenario": name, "controller": controller or run.controller, "shift": r["shift"],
               "gears": f"{r['gear_from']}->{r['gear_to']}", "completed": r["completed"],
               "aborted": r["aborted"]}
        row.update({k: _finite(r.get(k)) for k, _, _ in SHIFT_COLUMNS})
        out.append(row)
    return out


def _finite(v: Any) -> Any:
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v


def verdicts(rows: Sequence[dict[str, Any]], reference: str = REFERENCE) -> list[dict[str, Any]]:
    """Per controller other than ``reference`` and per metric: shifts won by each and the mean
    ratio ``controller / reference`` over the shifts both completed (module docstring)."""
    by = {(r["scenario"], r["shift"], r["controller"]): r for r in rows}
    ctrls = sorted({r["controller"] for r in rows} - {reference})
    out = []
    for c in ctrls:
        pairs = [(by[k], by[(k[0], k[1], c)]) for k in by if k[2] == reference
                 and (k[0], k[1], c) in by and by[k]["completed"]
                 and by[(k[0], k[1], c)]["completed"]]
        for key, header, _ in SHIFT_COLUMNS:
            vals = [(p[key], q[key]) for p, q in pairs if p[key] is not None
                    and q[key] is not None]
            if not vals:
                continue
            ref_w = sum(abs(p) < abs(q) for p, q in vals)
            oth_w = sum(abs(q) < abs(p) for p, q in vals)
            ratios = [abs(q) / abs(p) for p, q in vals if abs(p) > 0]
            out.append({"controller": c, "metric": key, "header": header, "shifts": len(vals),
                        f"{reference}_wins": ref_w, "other_wins": oth_w,
                        "mean_ratio_other_over_reference": (sum(ratios) / len(ratios)
                                                            if ratios else None)})
    return out


def _cell(v: Any, digits: int) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def shift_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The per-shift table as Markdown."""
    head = ["scenario", "controller", "shift", "gears", "completed", "aborted",
            *(h for _, h, _ in SHIFT_COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["scenario"], r["controller"], str(r["shift"]), r["gears"],
                 _cell(r["completed"], 0), _cell(r["aborted"], 0),
                 *(_cell(r[k], d) for k, _, d in SHIFT_COLUMNS)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def verdict_markdown(ver: Sequence[dict[str, Any]], rows: Sequence[dict[str, Any]]) -> str:
    """Who wins which metric, by how much, and the aborts per controller."""
    lines = ["| controller | metric | shifts | proposed wins | other wins | mean other/proposed |",
             "|---|---|---|---|---|---|"]
    for v in ver:
        r = v["mean_ratio_other_over_reference"]
        lines.append(f"| {v['controller']} | {v['header']} | {v['shifts']} | "
                     f"{v[f'{REFERENCE}_wins']} | {v['other_wins']} | "
                     f"{'' if r is None else f'{r:.3g}'} |")
    ab = {}
    for r in rows:
        a = ab.setdefault(r["controller"], [0, 0])
        a[0] += 1
        a[1] += bool(r["aborted"])
    lines += ["", "aborts: " + ", ".join(f"{c} {a[1]}/{a[0]}" for c, a in ab.items())]
    return "\n".join(lines)


def compare_shift(scenarios: Sequence[str], controllers: Sequence[str], out_dir: str | Path,
                  solver: str | None = None, report: Callable | None = None,
                  force: bool = False, command: str | None = None) -> list[dict[str, Any]]:
    """Run the shift controllers on the shift scenarios and write the per-shift comparison
    (module docstring); returns the rows."""
    from camt_mpc.errors import ConfigError
    from camt_mpc.sim.loader import load_scenario
    from camt_mpc.sim.shift_metrics import run_metrics
    from camt_mpc.study.shift import run_shift_scenario

    kinds = shift_controller_names(controllers)
    configs = {}
    for s in scenarios:
        cfg = load_scenario(s)
        if cfg.transmission is None:
            raise ConfigError("--scenarios", s, "shift scenarios only (do not mix one-speed and "
                              "shift scenarios in one comparison)")
        configs[cfg.name] = cfg
    check_output_dir(out_dir, force)
    command = command if command is not None else " ".join(["camt-mpc", *sys.argv[1:]])
    config: dict[str, Any] = {"command": command, "scenarios": list(scenarios),
                              "controllers": list(kinds), "solver": solver,
                              "versions": versions(machine=True)}
    rows: list[dict[str, Any]] = []
    with output_folder(out_dir, force=force, extra={"runs": len(configs) * len(kinds)}) as stage:
        t0, load0 = time.perf_counter(), os.getloadavg()[0]
        for name, cfg in configs.items():
            runs = run_shift_scenario(cfg, kinds, solver, report)
            for kind, run in runs.items():
                rows += shift_rows(name, run, kind)
                (stage / name / kind).mkdir(parents=True, exist_ok=True)
                atomic_write_json(stage / name / kind / "metrics.json", run_metrics(run))
        config["load_average"] = {"start": load0, "end": os.getloadavg()[0]}
        config["wall_time_s"] = time.perf_counter() - t0
        ver = verdicts(rows)
        head = ["scenario", "controller", "shift", "gears", "completed", "aborted",
                *(k for k, _, _ in SHIFT_COLUMNS)]
        import pandas as pd

        atomic_write_text(stage / "comparison.csv",
                          pd.DataFrame(rows, columns=head).to_csv(index=False,
                                                                 float_format="%.9g"))
        atomic_write_text(stage / "comparison.md",
                          f"# Shift comparison\n\n`{command}`\n\n{shift_markdown(rows)}\n\n"
                          f"## Who wins (smaller is better)\n\n{verdict_markdown(ver, rows)}\n")
        atomic_write_json(stage / "comparison.json", {"columns": head, "rows": rows,
                                                      "verdicts": ver, "config": config})
    return rows


__all__ = ["REFERENCE", "SHIFT_COLUMNS", "compare_shift", "shift_controller_names",
           "shift_markdown", "shift_rows", "verdict_markdown", "verdicts"]
