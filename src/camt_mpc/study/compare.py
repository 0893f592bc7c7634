"""Every controller on the same scenarios (and the same Monte Carlo draws): one comparison table.

:func:`compare` runs each controller kind of :data:`~camt_mpc.sim.closed_loop.CONTROLLER_KINDS`
(or a subset) on each scenario, one after the other in this process (so that the compute times
of the laws are wall times measured under the same conditions), optionally runs a seeded
campaign (:func:`camt_mpc.study.campaign.run_campaign`) on base ``scenario2`` with the same
controllers, and writes into one output folder (:func:`camt_mpc.outputs.output_folder`)::

    OUT/comparison.csv          one row per scenario x controller (:data:`COLUMNS`)
    OUT/comparison.md           the same table rounded, command line, machine, versions
    OUT/comparison.json         the rows (full precision) and the configuration
    OUT/<scenario>/comparison.{png,pdf}      all controllers on the scenario
    OUT/<scenario>/<controller>/metrics.json every metric of the run
    OUT/campaign/...            with ``campaign_runs > 0`` (campaign.csv, campaign.json, ...)
    OUT/manifest.json

A cell is empty when its metric does not apply to the controller (a PI or the baseline has no
MPC log; the continuous-time baseline has no per-sample compute time) and, for a drive cycle,
the settling time is empty (the reference never settles), ``cycle_rms_speed_err_kmh`` is
filled instead and the peak twist is the cycle group's (over the whole cycle).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from camt_mpc.errors import ConfigError
from camt_mpc.outputs import check_output_dir, output_folder
from camt_mpc.serialize import atomic_write_json, atomic_write_text, versions
from camt_mpc.sim.closed_loop import CONTROLLER_KINDS
from camt_mpc.sim.config import ScenarioConfig, load_scenario
from camt_mpc.sim.metrics import json_metrics
from camt_mpc.sim.registry import check_controller_names
from camt_mpc.sim.results import SimulationResult
from camt_mpc.study.campaign import require_campaign_extras

DEFAULT_COMPARE_DIR = Path("results") / "compare"
"""Default output folder of ``camt-mpc compare``."""

DEFAULT_SCENARIOS = ("scenario1", "scenario2")
"""Scenarios compared by default."""

CAMPAIGN_BASE = "scenario2"
"""Base scenario of the campaign draws of a comparison."""

Reporter = Callable[[str, float], None]
Counter = Callable[[int, int], None]


@dataclass(frozen=True)
class Column:
    """One column of the comparison table.

    Attributes
    ----------
    key : str
        Column name in the CSV and JSON.
    header : str
        Column header in the Markdown table (with the unit).
    digits : int
        Significant digits in the Markdown table.
    metric : str
        Key in :meth:`SimulationResult.metrics` (``"a.b"``: key ``b`` of the dict ``a``).
    """

    key: str
    header: str
    digits: int
    metric: str


COLUMNS: tuple[Column, ...] = (
    Column("settling_time_s", "settling (s)", 3, "settling_time_wheel_speed_s"),
    Column("iae_x2_rad", "IAE x2 (rad)", 3, "iae_wheel_speed"),
    Column("rms_wheel_speed_err_rad_s", "RMS x2 (rad/s)", 3, "rms_wheel_speed_err"),
    Column("final_wheel_speed_err_rad_s", "final abs x2 (rad/s)", 2, "final_abs_wheel_speed_err"),
    Column("cycle_rms_speed_err_kmh", "cycle RMS err (km/h)", 3, "cycle_rms_speed_err_kmh"),
    Column("peak_twist_rad", "peak abs x3 (rad)", 3, "peak_abs_twist_dev_rad"),
    Column("twist_osc_p2p_rad", "x3 p2p tail (rad)", 2, "osc_p2p_twist"),
    Column("peak_u_Nm", "peak abs u (N m)", 3, "max_abs_u_Nm"),
    Column("rms_u_Nm", "RMS u (N m)", 3, "rms_u_Nm"),
    Column("u_total_variation_Nm", "TV u (N m)", 3, "u_total_variation_Nm"),
    Column("u_saturated_fraction", "saturated", 2, "u_saturated_fraction"),
    Column("compute_ms_median", "compute median (ms)", 2, "compute_time_ms.median"),
    Column("compute_ms_p99", "compute p99 (ms)", 2, "compute_time_ms.p99"),
    Column("mpc_solved_steps", "MPC solves", 0, "mpc_solved_steps"),
    Column("mpc_fallback_steps", "MPC fallbacks", 0, "mpc_fallback_steps"),
    Column("mpc_infeasible_steps", "MPC infeasible", 0, "mpc_infeasible_steps"),
    Column("campaign_settled_fraction", "campaign settled", 2, ""),
)
"""The columns after ``scenario`` and ``controller``, in order."""

MPC_COLUMNS = ("mpc_solved_steps", "mpc_fallback_steps", "mpc_infeasible_steps")
"""Columns that apply only to controllers with an MPC log (empty for the others)."""


def _metric(m: dict[str, Any], path: str) -> Any:
    head, _, tail = path.partition(".")
    value = m.get(head)
    if tail:
        value = value.get(tail) if isinstance(value, dict) else None
    return value


def comparison_row(res: SimulationResult, scenario: str,
                   settled_fraction: float | None = None) -> dict[str, Any]:
    """One row of the table from a run; ``None`` where a metric does not apply.

    Parameters
    ----------
    res : SimulationResult
        The run.
    scenario : str
        Scenario name of the row.
    settled_fraction : float, optional
        Fraction of the campaign draws this controller settled in (``None``: no campaign).
    """
    m = res.metrics()
    row: dict[str, Any] = {"scenario": scenario, "controller": res.controller}
    for col in COLUMNS:
        row[col.key] = _metric(m, col.metric) if col.metric else None
    if res.config.reference.cycle is not None:
        row["settling_time_s"] = None  # the reference of a cycle never settles
        row["peak_twist_rad"] = m["cycle_peak_twist_dev_rad"]  # over the whole cycle
    row["campaign_settled_fraction"] = settled_fraction
    row["mpc_degraded"] = bool(res.degraded)  # not a column: the CLI's exit code 3
    return row


def _cell_csv(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        return "inf" if math.isinf(v) else f"{v:.9g}"
    return str(v)


def format_csv(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as CSV (full precision; empty cells where a metric does not apply)."""
    keys = ["scenario", "controller", *(c.key for c in COLUMNS)]
    lines = [",".join(keys)]
    lines += [",".join(_cell_csv(r.get(k)) for k in keys) for r in rows]
    return "\n".join(lines) + "\n"


def _cell_md(v: Any, digits: int) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, float) and math.isinf(v):
        return "not settled"
    if digits == 0:
        return str(int(v))
    if v == 0:
        return "0"
    if abs(v) >= 10 ** digits:  # 1630, not 1.63e+03
        return f"{float(v):.0f}"
    return f"{float(v):.{digits}g}"


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table, rounded; columns empty in every row are left out."""
    if rows and "shift" in rows[0]:     # a shift comparison (study/compare_shift.py)
        from camt_mpc.study.compare_shift import shift_markdown

        return shift_markdown(rows)
    cols = [c for c in COLUMNS if any(r.get(c.key) is not None for r in rows)]
    head = ["scenario", "controller", *(c.header for c in cols)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * 2 + "---:|" * len(cols)]
    for r in rows:
        cells = [r["scenario"], r["controller"], *(_cell_md(r.get(c.key), c.digits)
                                                   for c in cols)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _machine_line(v: dict[str, Any]) -> str:
    return (f"CPU {v.get('cpu', v.get('processor', '?'))}, {v.get('cpu_count', '?')} cores, "
            f"Python {v['python']}, {v['platform']}, camt-mpc {v['camt-mpc']}, "
            f"numpy {v['numpy']}, casadi {v['casadi']}, osqp {v['osqp']}")


def format_markdown(rows: Sequence[dict[str, Any]], config: dict[str, Any]) -> str:
    """``comparison.md``: command line, the table, machine and timing notes."""
    v = config["versions"]
    load = config["load_average"]
    text = [
        "# Controller comparison", "",
        f"Command: `{config['command']}`", "",
        markdown_table(rows), "",
        f"Machine: {_machine_line(v)}.", "",
        "Compute times are wall times of one call of the control law per sample, measured in "
        "this same run on this machine (runs one after the other; the continuous-time baseline "
        "has no per-sample call). Load average (1 min) at the start and at the end of the "
        f"scenario runs: {load['start']:.2f} and {load['end']:.2f}.", "",
        "Empty cells: the metric does not apply (no MPC log, no per-sample law, no drive "
        "cycle, no campaign). 'not settled': the wheel speed does not stay in the 2 % band "
        "after the last reference change before the end of the run. Settling is in s from "
        "the last reference change; IAE, RMS and final error are of x2 = omega_w - omega_w*; "
        "x3 p2p tail is the peak-to-peak twist over the last 40 % of the run; TV u is the "
        "total variation sum |u(k+1) - u(k)|; saturated is the fraction of time at the bound.",
        "", "One measurement path: every controller receives the same measured wheel speed "
        "(noise, and a scenario's [driveline] sensor and network, docs/driveline.md): the "
        "observer-based laws through the observer, PI, linear MPC and NMPC through x[1]; only "
        "the full-state baseline [4] also reads the true motor speed and twist.",
    ]
    if config.get("campaign_runs"):
        text += ["", f"Campaign settled: fraction of {config['campaign_runs']} seeded draws "
                 f"(seed {config['seed']}, base {CAMPAIGN_BASE}) after which the wheel speed "
                 "settles in the 2 % band; the rows are in campaign/campaign.csv."]
    return "\n".join(text) + "\n"


def _settled_fractions(campaign_rows: list[dict]) -> dict[str, float]:
    from camt_mpc.study.campaign import summarise

    return {k: float(s["settled_fraction"]) for k, s in summarise(campaign_rows).items()}


def compare(scenarios: Sequence[str] = DEFAULT_SCENARIOS,
            controllers: Sequence[str] = CONTROLLER_KINDS,
            out_dir: str | Path = DEFAULT_COMPARE_DIR, solver: str | None = None,
            campaign_runs: int = 0, seed: int = 0, jobs: int = 1,
            report: Reporter | None = None, campaign_progress: Counter | None = None,
            force: bool = False, figures: bool = True,
            command: str | None = None) -> list[dict[str, Any]]:
    """Run every controller on every scenario (and campaign draws); write the comparison.

    Parameters
    ----------
    scenarios : sequence of str
        Shipped scenario names or TOML files.
    controllers : sequence of str
        Controller kinds (:data:`~camt_mpc.sim.closed_loop.CONTROLLER_KINDS`).
    out_dir : path
        Output folder, replaced as a whole (:func:`camt_mpc.outputs.output_folder`).
    solver : str, optional
        Online solver of the proposed MPC (``None``: the scenario's).
    campaign_runs : int
        Seeded Monte Carlo draws on base :data:`CAMPAIGN_BASE` (0: none).
    seed : int
        Seed of the draws.
    jobs : int
        Worker processes of the campaign (the scenario runs are sequential in this process).
    report : callable, optional
        Progress ``(label, fraction)`` of each run.
    campaign_progress : callable, optional
        Progress ``(done, total)`` of the campaign pairs.
    force : bool
        Replace a non-empty ``out_dir`` camt-mpc did not write.
    figures : bool
        Draw one comparison figure per scenario.
    command : str, optional
        Command line recorded in ``comparison.md`` and ``comparison.json``.

    Returns
    -------
    list of dict
        The rows of ``comparison.csv`` (``None`` where a metric does not apply).

    Raises
    ------
    ConfigError
        An unknown scenario or controller, bad numbers, or an unusable ``out_dir``; raised
        before any simulation.
    """
    kinds = tuple(controllers)
    if not kinds:
        raise ConfigError("--controllers", "", "at least one controller")
    check_controller_names(kinds)
    if scenarios and load_scenario(scenarios[0]).transmission is not None:   # shift scenarios
        from camt_mpc.study.compare_shift import compare_shift

        return compare_shift(scenarios, kinds, out_dir, solver, report, force, command)
    if isinstance(campaign_runs, bool) or not isinstance(campaign_runs, int) or campaign_runs < 0:
        raise ConfigError("--campaign-runs", campaign_runs, "an integer >= 0")
    if campaign_runs:
        require_campaign_extras()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError("--jobs", jobs, "an integer >= 1")
    if not scenarios:
        raise ConfigError("--scenarios", "", "at least one scenario")
    from camt_mpc.sim.stepcheck import check_scenario_step

    configs: dict[str, ScenarioConfig] = {}
    for s in scenarios:
        cfg = load_scenario(s)
        if cfg.name in configs:
            raise ConfigError("--scenarios", s, "scenarios with distinct names")
        check_scenario_step(cfg, kinds)
        configs[cfg.name] = cfg
    if campaign_runs:
        load_scenario(CAMPAIGN_BASE)
    check_output_dir(out_dir, force)
    command = command if command is not None else " ".join(["camt-mpc", *sys.argv[1:]])
    config: dict[str, Any] = {
        "command": command, "scenarios": list(scenarios), "controllers": list(kinds),
        "solver": solver, "seed": seed, "campaign_runs": campaign_runs,
        "campaign_base": CAMPAIGN_BASE if campaign_runs else None, "jobs": jobs,
        "versions": versions(machine=True)}
    extra: dict[str, Any] = {"runs": len(configs) * len(kinds), "campaign_runs": campaign_runs}
    with output_folder(out_dir, force=force, extra=extra) as stage:
        runs = _run_scenarios(configs, kinds, solver, report, config)
        fractions: dict[str, float] = {}
        if campaign_runs:
            fractions = _run_campaign(kinds, solver, campaign_runs, seed, jobs,
                                      campaign_progress, stage / "campaign")
        rows = [comparison_row(res, name, fractions.get(kind) if campaign_runs else None)
                for name, by_kind in runs.items() for kind, res in by_kind.items()]
        _write(stage, rows, runs, config, figures)
    return rows


def _run_scenarios(configs: dict[str, ScenarioConfig], kinds: tuple[str, ...],
                   solver: str | None, report: Reporter | None,
                   config: dict[str, Any]) -> dict[str, dict[str, SimulationResult]]:
    from camt_mpc.study.reproduce import run_scenario_pair

    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    runs = {name: run_scenario_pair(cfg, solver, report, kinds) for name, cfg in configs.items()}
    config["load_average"] = {"start": load0, "end": os.getloadavg()[0]}
    config["scenario_runs_wall_time_s"] = time.perf_counter() - t0
    return runs


def _run_campaign(kinds: tuple[str, ...], solver: str | None, runs: int, seed: int, jobs: int,
                  progress: Counter | None, out: Path) -> dict[str, float]:
    from camt_mpc.study.campaign import CampaignSpec, run_campaign

    spec = CampaignSpec(base=CAMPAIGN_BASE, runs=runs, seed=seed, controllers=kinds)
    rows = run_campaign(spec, solver=solver, jobs=jobs, progress=progress, out_dir=out)
    return _settled_fractions(rows)


def _write(stage: Path, rows: list[dict[str, Any]],
           runs: dict[str, dict[str, SimulationResult]], config: dict[str, Any],
           figures: bool) -> None:
    atomic_write_text(stage / "comparison.csv", format_csv(rows))
    atomic_write_text(stage / "comparison.md", format_markdown(rows, config))
    atomic_write_json(stage / "comparison.json", {
        "columns": ["scenario", "controller", *(c.key for c in COLUMNS)],
        "rows": rows, "config": config})
    for name, by_kind in runs.items():
        for kind, res in by_kind.items():
            (stage / name / kind).mkdir(parents=True, exist_ok=True)
            atomic_write_json(stage / name / kind / "metrics.json", json_metrics(res.metrics()))
        if figures:
            from camt_mpc.plotting import comparison_figure, save_figure

            save_figure(comparison_figure(list(by_kind.values()), name), stage / name,
                        "comparison")


__all__ = ["CAMPAIGN_BASE", "COLUMNS", "DEFAULT_COMPARE_DIR", "DEFAULT_SCENARIOS",
           "MPC_COLUMNS", "Column", "compare", "comparison_row", "format_csv",
           "format_markdown", "markdown_table"]
