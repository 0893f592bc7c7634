"""Degradation curves: every controller against the size of one driveline fault at a time.

Fault dimensions (docs/driveline.md): ``lash`` (``lash_rad``), ``delay`` (measurement and
command delay, both directions, s), ``jitter`` (both directions, s), ``loss`` (frame-loss
probability) and ``resolution`` (``sensor_counts_per_rev``; fewer counts = coarser). Each run
starts from the base scenario's ``[driveline]`` (``tipin`` by default: lash, motor lag, rate
limit, envelope, 12-bit resolver, no network) with the swept field set to the fault size; the
other fields keep the base's values. Every controller sees the identical runs (same seed).

Per (dimension, size, controller): IAE of the wheel-speed error (rad), peak and RMS
longitudinal jerk (m/s^3), lash contacts, the share of certified samples (samples whose gain is
a verified solution of the LMI problem: the proposed family only; ``None`` for laws without a
per-sample certificate) and, for the other online optimisers, the share of samples their solver
solved. A run **works** when it is finite, its wheel speed settles (2 % band) after the last
reference step, its IAE is at most :data:`IAE_FACTOR` times the same controller's at the
smallest fault size, and (for an MPC) at most 10 % of its samples fell back. The first size at
which a controller stops working is its **breakdown** size in that dimension.

Command (writes ``degradation.csv``, ``degradation.json``, ``degradation.md`` and
``degradation.png`` atomically)::

    python -m camt_mpc.study.degradation --out results/degradation [--t-end 5]
        [--controllers proposed,proposed-delay,baseline,lqr,pi,linear-mpc,nmpc]
        [--dimensions lash,delay,jitter,loss,resolution] [--base tipin]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from camt_mpc.errors import CamtMpcError, ConfigError
from camt_mpc.serialize import atomic_write_json, atomic_write_text, jsonable, versions
from camt_mpc.sim.config import ScenarioConfig, load_scenario

DIMENSIONS: dict[str, tuple[tuple[str, ...], tuple[float, ...]]] = {
    "lash": (("lash_rad",), (0.0, 0.005, 0.01, 0.02, 0.04, 0.08)),
    "delay": (("measurement_delay_s", "command_delay_s"), (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)),
    "jitter": (("measurement_jitter_s", "command_jitter_s"), (0.0, 0.002, 0.005, 0.01, 0.02)),
    "loss": (("frame_loss",), (0.0, 0.01, 0.05, 0.1, 0.2, 0.4)),
    "resolution": (("sensor_counts_per_rev",), (65536, 4096, 1024, 256, 44)),
}
"""Fault dimension -> (``[driveline]`` fields set, sizes from the mildest to the worst)."""

DEFAULT_CONTROLLERS = ("proposed", "proposed-delay", "baseline", "lqr", "pi", "linear-mpc",
                       "nmpc")
IAE_FACTOR = 2.0
"""A run stops working when its IAE exceeds this factor times the mildest size's."""

COLUMNS = ("dimension", "size", "controller", "iae_wheel_speed", "jerk_peak_m_s3",
           "jerk_rms_m_s3", "lash_contacts", "certified_share", "solved_share", "settled",
           "fallback_fraction", "works", "error")


def fault_config(base: ScenarioConfig, dimension: str, size: float) -> ScenarioConfig:
    """``base`` with the fault ``dimension`` at ``size`` (its ``[driveline]`` fields set)."""
    if dimension not in DIMENSIONS:
        raise ConfigError("dimension", dimension, f"one of {', '.join(DIMENSIONS)}",
                          choices=tuple(DIMENSIONS))
    keys, _ = DIMENSIONS[dimension]
    val = int(size) if dimension == "resolution" else float(size)
    return replace(base, driveline=replace(base.driveline, **{k: val for k in keys}))


def _row(dimension: str, size: float, kind: str, cfg: ScenarioConfig) -> dict[str, Any]:
    from camt_mpc.sim.closed_loop import build, simulate

    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(dimension=dimension, size=size, controller=kind)
    try:
        res = simulate(build(cfg), kind)
        m = res.metrics()
    except CamtMpcError as err:     # non-finite run, failed design: a result, not a crash
        row.update(works=False, settled=False, error=str(err)[:200])
        return row
    steps = m.get("mpc_steps") or 0
    solved = m.get("mpc_solved_steps")
    lmi = "lmi" in m["metric_groups"]
    row.update(
        iae_wheel_speed=m["iae_wheel_speed"], jerk_peak_m_s3=m.get("jerk_peak_m_s3"),
        jerk_rms_m_s3=m.get("jerk_rms_m_s3"), lash_contacts=m.get("lash_contacts"),
        certified_share=(solved / steps) if lmi and steps else None,
        solved_share=(solved / steps) if steps and not lmi else None,
        settled=math.isfinite(m["settling_time_wheel_speed_s"]),
        fallback_fraction=m.get("mpc_fallback_fraction"))
    return row


def _judge(rows: list[dict[str, Any]]) -> None:
    """Fill ``works`` from the mildest size's IAE of the same (dimension, controller)."""
    ref: dict[tuple[str, str], float] = {}
    for r in rows:
        key = (r["dimension"], r["controller"])
        if key not in ref and r["iae_wheel_speed"] is not None:
            ref[key] = r["iae_wheel_speed"]
    for r in rows:
        if r["works"] is False:
            continue
        base = ref.get((r["dimension"], r["controller"]))
        fb = r["fallback_fraction"]
        r["works"] = bool(r["settled"] and base is not None
                          and r["iae_wheel_speed"] <= IAE_FACTOR * base
                          and (fb is None or fb <= 0.1))


def breakdown(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """``{dimension: {controller: first size that does not work, or None (works on the whole
    grid)}}``."""
    out: dict[str, dict[str, Any]] = {}
    for r in rows:
        d = out.setdefault(r["dimension"], {})
        if r["controller"] not in d:
            d[r["controller"]] = None
        if not r["works"] and d[r["controller"]] is None:
            d[r["controller"]] = r["size"]
    return out


def run(base: str = "tipin", controllers: Sequence[str] = DEFAULT_CONTROLLERS,
        dimensions: Sequence[str] = tuple(DIMENSIONS), t_end: float | None = None,
        progress: bool = True) -> tuple[list[dict[str, Any]], ScenarioConfig]:
    """All runs of the study (rows of :data:`COLUMNS`) and the base configuration."""
    cfg = load_scenario(base)
    if t_end is not None:
        steps = tuple(s for s in cfg.reference.steps if s[0] < t_end - 1e-9)
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end),
                      reference=replace(cfg.reference, steps=steps))
    for dim in dimensions:
        if dim not in DIMENSIONS:
            raise ConfigError("dimension", dim, f"one of {', '.join(DIMENSIONS)}",
                              choices=tuple(DIMENSIONS))
    rows = []
    for dim in dimensions:
        for size in DIMENSIONS[dim][1]:
            fcfg = fault_config(cfg, dim, size)
            for kind in controllers:
                t0 = time.perf_counter()
                rows.append(_row(dim, size, kind, fcfg))
                if progress:
                    r = rows[-1]
                    print(f"{dim:10s} {size:<8g} {kind:15s} IAE={r['iae_wheel_speed']} "
                          f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)
    _judge(rows)
    return rows, cfg


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown(rows: list[dict[str, Any]], brk: dict[str, dict[str, Any]], command: str) -> str:
    """The table of every run and the breakdown sizes."""
    cols = ("dimension", "size", "controller", "iae_wheel_speed", "jerk_peak_m_s3",
            "jerk_rms_m_s3", "lash_contacts", "certified_share", "solved_share", "works")
    text = ["# Degradation curves", "", f"Command: `{command}`", "",
            "## Where each controller stops working", "",
            "First fault size at which the run is not finite, does not settle, has more than "
            f"{IAE_FACTOR:g} x the IAE of the mildest size, or falls back at more than 10 % of "
            "its samples ('-': works on the whole grid).", "",
            "| dimension | " + " | ".join(next(iter(brk.values())).keys()) + " |",
            "|---|" + "---|" * len(next(iter(brk.values())))]
    for dim, d in brk.items():
        text.append(f"| {dim} | " + " | ".join("-" if v is None else _fmt(v)
                                              for v in d.values()) + " |")
    text += ["", "## Every run", "", "| " + " | ".join(cols) + " |",
             "|" + "---|" * len(cols)]
    text += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(text) + "\n"


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    """IAE, peak jerk and certified share against each fault size (PNG, atomic)."""
    import matplotlib.pyplot as plt

    from camt_mpc.plotting import colour, label

    dims = list(dict.fromkeys(r["dimension"] for r in rows))
    panels = (("iae_wheel_speed", "IAE (rad)"), ("jerk_peak_m_s3", "peak jerk (m/s^3)"),
              ("certified_share", "certified share"))
    fig, axes = plt.subplots(len(panels), len(dims), figsize=(3.2 * len(dims), 8),
                             squeeze=False)
    kinds = list(dict.fromkeys(r["controller"] for r in rows))
    for j, dim in enumerate(dims):
        for i, (key, name) in enumerate(panels):
            ax = axes[i][j]
            for kind in kinds:
                pts = [(r["size"], r[key], r["works"]) for r in rows
                       if r["dimension"] == dim and r["controller"] == kind
                       and r[key] is not None]
                if not pts:
                    continue
                xs = list(range(len(pts)))
                ax.plot(xs, [p[1] for p in pts], marker="o", ms=3, lw=1, color=colour(kind),
                        label=label(kind))
                bad = [(x, p[1]) for x, p in zip(xs, pts, strict=True) if not p[2]]
                if bad:
                    ax.scatter(*zip(*bad, strict=True), marker="x", color=colour(kind), s=40)
                ax.set_xticks(xs, [_fmt(p[0]) for p in pts], fontsize=7)
            if key != "certified_share":
                ax.set_yscale("log")
            else:
                ax.set_ylim(0.0, 1.05)
            ax.set_title(dim if i == 0 else "", fontsize=9)
            ax.set_ylabel(name if j == 0 else "", fontsize=8)
            ax.grid(True, lw=0.3)
    axes[0][0].legend(fontsize=6)
    fig.suptitle("Degradation against one fault at a time (x: stopped working)", fontsize=10)
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110, format="png")
    tmp.replace(path)
    plt.close(fig)


def write(out: Path, rows: list[dict[str, Any]], cfg: ScenarioConfig, command: str,
          figures: bool = True) -> None:
    """``degradation.{csv,json,md,png}`` into ``out`` (each written atomically)."""
    out.mkdir(parents=True, exist_ok=True)
    brk = breakdown(rows)
    csv = [",".join(COLUMNS)] + [",".join("" if r[c] is None else str(r[c]).replace(",", ";")
                                          for c in COLUMNS) for r in rows]
    atomic_write_text(out / "degradation.csv", "\n".join(csv) + "\n")
    atomic_write_json(out / "degradation.json", jsonable({
        "command": command, "base": cfg.to_dict(), "dimensions": DIMENSIONS,
        "iae_factor": IAE_FACTOR, "breakdown": brk, "rows": rows, "seed": cfg.simulation.seed,
        "versions": versions()}))
    atomic_write_text(out / "degradation.md", markdown(rows, brk, command))
    if figures:
        figure(rows, out / "degradation.png")


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (see the module docstring); exit code 2 on a bad argument."""
    ap = argparse.ArgumentParser(prog="python -m camt_mpc.study.degradation",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/degradation")
    ap.add_argument("--base", default="tipin")
    ap.add_argument("--t-end", type=float, default=None,
                    help="horizon (s); default: the base scenario's")
    ap.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS))
    ap.add_argument("--dimensions", default=",".join(DIMENSIONS))
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    command = "python -m camt_mpc.study.degradation " + " ".join(
        sys.argv[1:] if argv is None else argv)
    try:
        from camt_mpc.sim.registry import get_controller

        kinds = tuple(k for k in args.controllers.split(",") if k)
        for k in kinds:
            get_controller(k)
        dims = tuple(d for d in args.dimensions.split(",") if d)
        for d in dims:
            if d not in DIMENSIONS:
                raise ConfigError("--dimensions", d, f"one of {', '.join(DIMENSIONS)}")
        rows, cfg = run(args.base, kinds, dims, args.t_end)
    except ConfigError as err:
        print(f"degradation: {err}", file=sys.stderr)
        return 2
    write(Path(args.out), rows, cfg, command, figures=not args.no_figures)
    print(json.dumps(breakdown(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
