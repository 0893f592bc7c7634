"""Figures equivalent to the paper's Figs. 5, 6 and 7, comparisons and drive-cycle figures.

One colour per controller in every figure (:data:`CONTROLLER_COLOURS`: proposed red, baseline
[4] green, peers distinct); the desired reference is solid black and the proposed controller's
estimate dotted blue, as in the paper's captions. Input panels show the bound
``T_m* +- u_max`` the controller saturates at (dashed grey); Figs. 5 and 6 add the estimation
error ``||x - xhat||`` on a log scale, which makes the first 0.3 s (the observer transient)
readable. :func:`save_figure` writes a PDF and a PNG at :data:`PNG_DPI` dpi.

This module does not choose a matplotlib backend: matplotlib picks a non-interactive one by
itself on a headless machine, and the command line selects Agg before it draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

if TYPE_CHECKING:   # one direction of imports: sim.results -> plotting (SimulationResult.plot)
    from camt_mpc.sim.results import SimulationResult

CONTROLLER_COLOURS: dict[str, str] = {
    "proposed": "#d62728",     # red
    "proposed-of": "#e377c2",  # pink
    "baseline": "#2ca02c",     # green
    "lqr": "#9467bd",          # purple
    "pi": "#ff7f0e",           # orange
    "linear-mpc": "#8c564b",   # brown
    "nmpc": "#17becf",         # cyan
}
"""The colour of each controller kind, used by every figure of the package."""

REFERENCE_COLOUR = "k"
ESTIMATE_COLOUR = "#1f77b4"
BOUND_COLOUR = "0.45"
_SPARE_COLOURS = ("#bcbd22", "#7f7f7f", "#1f3b73", "#aec7e8")

CONTROLLER_LABELS: dict[str, str] = {"proposed": "proposed", "baseline": "ref. [4]"}
"""Legend names in the paper figures (other kinds are shown by name)."""

PNG_DPI = 200
"""Resolution of the PNG written beside every PDF."""

KMH_PER_MPS = 3.6

_STATES = (
    ("omega_m", "omega_m_ref", "xhat1", r"$\omega_m$ (rad/s)"),
    ("omega_w", "omega_w_ref", "xhat2", r"$\omega_w$ (rad/s)"),
    ("phi", "phi_ref", "xhat3", r"$\phi = \theta_m/i - \theta_w$ (rad)"),
)


def colour(kind: str) -> str:
    """Colour of a controller kind (a stable spare colour for unknown names)."""
    if kind in CONTROLLER_COLOURS:
        return CONTROLLER_COLOURS[kind]
    return _SPARE_COLOURS[sum(map(ord, kind)) % len(_SPARE_COLOURS)]


def label(kind: str) -> str:
    """Legend name of a controller kind."""
    return CONTROLLER_LABELS.get(kind, kind)


def _finish(ax, ylabel: str, tag: str | None = None) -> None:
    ax.set_ylabel(ylabel)
    if tag:
        ax.set_title(tag, loc="left", fontsize=9)
    ax.grid(alpha=0.3)


def _input_panel(ax, results: Sequence[SimulationResult], tag: str | None = None) -> None:
    """Motor torque of each run with the saturation band ``T_m* +- u_max``."""
    bounds_drawn: set[float] = set()
    for r in results:
        d = r.data
        ax.plot(d["t"], d["T_m"], "-", color=colour(r.controller), lw=0.9,
                label=label(r.controller))
        u_max = float(r.info.get("u_max", np.nan))
        if np.isfinite(u_max) and u_max not in bounds_drawn:
            first = not bounds_drawn
            bounds_drawn.add(u_max)
            for sign in (1, -1):
                ax.plot(d["t"], d["T_m_ref"] + sign * u_max, "--", color=BOUND_COLOUR, lw=0.8,
                        label=r"$T_m^* \pm u_{max}$" if first and sign == 1 else None)
    _finish(ax, r"$T_m$ (N m)", tag)


def _estimation_panel(ax, results: Sequence[SimulationResult], tag: str | None = None) -> bool:
    """``||x - xhat||`` (log scale) of the runs whose law uses the observer; False if none."""
    drawn = False
    for r in results:
        if not r.info.get("estimator"):
            continue
        e = np.maximum(r.data["est_err_norm"], 1e-12)
        ax.semilogy(r.data["t"], e, "-", color=colour(r.controller), lw=0.9,
                    label=label(r.controller))
        drawn = True
    _finish(ax, r"$\|x - \hat x\|$", tag)
    return drawn


def plot_result(result: SimulationResult, ax=None):
    """States (with reference and estimate) and input of one run.

    Parameters
    ----------
    result : SimulationResult
    ax : sequence of 4 Axes, optional
        Where to draw; a new figure by default.

    Returns
    -------
    matplotlib.figure.Figure
        Titled "scenario - controller".
    """
    if ax is None:
        fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    else:
        axes = ax
        fig = axes[0].figure
    d = result.data
    t = d["t"]
    c = colour(result.controller)
    for a, (key, ref, est, ylab) in zip(axes[:3], _STATES, strict=True):
        a.plot(t, d[ref], "-", color=REFERENCE_COLOUR, lw=1.2, label="reference")
        a.plot(t, d[key], "-", color=c, lw=1.0, label=label(result.controller))
        if result.info.get("estimator"):
            a.plot(t, d[ref] + d[est], ":", color=ESTIMATE_COLOUR, lw=1.2, label="estimate")
        _finish(a, ylab)
    _input_panel(axes[3], [result])
    axes[3].set_xlabel("time (s)")
    axes[0].legend(loc="best", fontsize=8)
    axes[3].legend(loc="best", fontsize=8)
    fig.suptitle(f"{result.config.name} - {result.controller}", fontsize=10)
    fig.tight_layout()
    return fig


def _states_figure(prop: SimulationResult, base: SimulationResult, with_input: bool, title: str):
    n = 5 if with_input else 4
    fig, axes = plt.subplots(n, 1, figsize=(7.5, 2.2 * n + 0.6), sharex=True)
    t = prop.data["t"]
    letters = "abcde"
    cp, cb = colour(prop.controller), colour(base.controller)
    for k, (a, (key, ref, est, ylab)) in enumerate(zip(axes[:3], _STATES, strict=True)):
        a.plot(t, prop.data[ref], "-", color=REFERENCE_COLOUR, lw=1.3, label="desired reference")
        a.plot(t, prop.data[key], "-", color=cp, lw=1.0, label=f"{label(prop.controller)} "
               "(actual)")
        a.plot(t, prop.data[ref] + prop.data[est], ":", color=ESTIMATE_COLOUR, lw=1.4,
               label=f"{label(prop.controller)} (estimate)")
        a.plot(base.data["t"], base.data[key], "-", color=cb, lw=0.9, label=label(base.controller))
        _finish(a, ylab, f"({letters[k]})")
    k = 3
    if with_input:
        _input_panel(axes[3], [prop, base], "(d)")
        axes[3].legend(loc="best", fontsize=8)
        k = 4
    _estimation_panel(axes[k], [prop, base], f"({letters[k]}) estimation error (log scale)")
    axes[k].legend(loc="best", fontsize=8)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def comparison_figure(results: list[SimulationResult], title: str):
    """States and input of several controllers on one scenario (reference in black)."""
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 9.8), sharex=True)
    first = results[0]
    t0 = first.data["t"]
    for a, (_key, ref, _est, ylab) in zip(axes[:3], _STATES, strict=True):
        a.plot(t0, first.data[ref], "-", color=REFERENCE_COLOUR, lw=1.3,
               label="desired reference")
        _finish(a, ylab)
    for r in results:
        for a, (key, _ref, _est, _label) in zip(axes[:3], _STATES, strict=True):
            a.plot(r.data["t"], r.data[key], "-", color=colour(r.controller), lw=0.9,
                   label=r.controller)
    _input_panel(axes[3], results)
    axes[3].set_xlabel("time (s)")
    axes[0].legend(loc="best", fontsize=8)
    axes[3].legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def figure5(prop: SimulationResult, base: SimulationResult):
    """Fig. 5: scenario 1, states (a)-(c), control input (d), estimation error (e)."""
    return _states_figure(prop, base, True, "Scenario 1: closed-loop CAMT (cf. Fig. 5)")


def figure6(prop: SimulationResult, base: SimulationResult):
    """Fig. 6: scenario 2, states (a)-(c), estimation error (d)."""
    return _states_figure(prop, base, False, "Scenario 2: closed-loop CAMT (cf. Fig. 6)")


def figure7(prop: SimulationResult, base: SimulationResult):
    """Fig. 7: scenario 2, (a) road torque of each run, (b) disturbance, (c) control input.

    The road torque ``T_road = k_a omega_w |omega_w| + w_load`` depends on each run's own wheel
    speed, so each controller has its curve; the effective disturbance ``w_eff`` of the error
    model depends on the road and the reference only, and is the same for both runs.
    """
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.6), sharex=True)
    a = axes[0]
    for r in (prop, base):
        a.plot(r.data["t"], r.data["T_road"], "-", color=colour(r.controller), lw=1.0,
               label=label(r.controller))
    _finish(a, r"$T_{road}$ (N m)", r"(a) road torque $k_a\,\omega_w|\omega_w| + w$ of each run")
    a.legend(loc="best", fontsize=8)
    b = axes[1]
    b.plot(prop.data["t"], prop.data["w_eff"], "-", color=REFERENCE_COLOUR, lw=1.0,
           label="both runs")
    _finish(b, r"$\tilde w_{eff}$ (N m)", r"(b) disturbance $\tilde w_{eff} = (w - w^*) + "
            r"(k_a - k_{a,nom})\,\omega_w^{*2}$")
    b.legend(loc="best", fontsize=8)
    _input_panel(axes[2], [prop, base], "(c) control input")
    axes[2].legend(loc="best", fontsize=8)
    axes[2].set_xlabel("time (s)")
    fig.suptitle("Scenario 2 (cf. Fig. 7)", fontsize=10)
    fig.tight_layout()
    return fig


def _envelope(ax, t: np.ndarray, y: np.ndarray, col: str, name: str, width_s: float) -> None:
    """Thin line for short runs; min/max band per ``width_s`` window for long ones."""
    if t[-1] - t[0] <= 40 * width_s:
        ax.plot(t, y, "-", color=col, lw=0.7, label=name)
        return
    idx = np.floor((t - t[0]) / width_s).astype(int)
    n = idx[-1] + 1
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, idx, y)
    np.maximum.at(hi, idx, y)
    tc = t[0] + (np.arange(n) + 0.5) * width_s
    ax.fill_between(tc, lo, hi, color=col, alpha=0.45, lw=0, label=f"{name} (min/max per "
                    f"{width_s:g} s)")


def cycle_figure(results: list[SimulationResult], title: str, band_kmh: float = 2.0):
    """Drive-cycle run(s): (a) vehicle speed and reference (km/h), (b) speed error (km/h) with
    the +-2 km/h tolerance band, (c) motor torque, (d) shaft twist deviation; torque and twist
    as min/max envelopes per second on long runs."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    first = results[0]
    r_w = first.config.vehicle.r_w
    kmh = KMH_PER_MPS * r_w
    t0 = first.data["t"]
    axes[0].plot(t0, kmh * first.data["omega_w_ref"], "-", color=REFERENCE_COLOUR, lw=1.2,
                 label="reference")
    # the proposed controller last, so that it is drawn on top of the others
    for r in sorted(results, key=lambda r: r.controller == "proposed"):
        d, c, name = r.data, colour(r.controller), label(r.controller)
        axes[0].plot(d["t"], kmh * d["omega_w"], "-", color=c, lw=0.8, label=name)
        _envelope(axes[1], d["t"], kmh * d["x2"], c, name, 1.0)
        _envelope(axes[2], d["t"], d["T_m"], c, name, 1.0)
        _envelope(axes[3], d["t"], d["x3"], c, name, 1.0)
    for sign in (1, -1):
        axes[1].axhline(sign * band_kmh, ls="--", color=BOUND_COLOUR, lw=0.8,
                        label=f"$\\pm${band_kmh:g} km/h" if sign == 1 else None)
    _finish(axes[0], "speed (km/h)", "(a) vehicle speed")
    _finish(axes[1], "error (km/h)", "(b) speed tracking error")
    _finish(axes[2], r"$T_m$ (N m)", "(c) motor torque")
    _finish(axes[3], r"$\phi - \phi^*$ (rad)", "(d) shaft twist deviation")
    for a in axes:
        a.legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def save_figure(fig, directory: str | Path, stem: str) -> list[Path]:
    """Save ``fig`` as PDF and PNG (:data:`PNG_DPI` dpi) under ``directory``; returns the paths.

    Each file is written to a temporary name and renamed; the figure is closed.
    """
    out = []
    for ext in ("pdf", "png"):
        path = Path(directory) / f"{stem}.{ext}"
        tmp = path.with_name(f".{path.stem}.tmp.{ext}")
        fig.savefig(tmp, dpi=PNG_DPI)
        tmp.replace(path)
        out.append(path)
    plt.close(fig)
    return out


_CAMPAIGN_PANELS = (
    ("settling_time_wheel_speed_s", "settling time (s), settled runs only"),
    ("final_abs_wheel_speed_err", "final |x2| (rad/s)"),
    ("iae_wheel_speed", "IAE of x2 (rad)"),
    ("peak_abs_twist_dev_rad", "peak |x3| (rad)"),
    ("osc_p2p_wheel_speed", "oscillation p2p of x2 (rad/s)"),
    ("max_abs_u_Nm", "max |u| (N m)"),
)


def plot_campaign(rows: list[dict], controllers: tuple[str, ...] | None = None):
    """Per-controller distributions (box plots) of a campaign's main metrics.

    Non-finite values (a run that never settles has an infinite settling time) are left out of
    the boxes; the settling-time panel states the settled fraction of every controller.

    Parameters
    ----------
    rows : list of dict
        Campaign rows (:func:`camt_mpc.study.campaign.run_campaign`).
    controllers : tuple of str, optional
        Order of the boxes (default: order of appearance).

    Returns
    -------
    matplotlib.figure.Figure
        Built without pyplot (no backend is selected or switched).
    """
    import numpy as np
    from matplotlib.figure import Figure

    kinds = list(controllers or dict.fromkeys(r["controller"] for r in rows))
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    axes = fig.subplots(2, 3).ravel()
    for ax, (key, title) in zip(axes, _CAMPAIGN_PANELS, strict=True):
        data, labels = [], []
        for k in kinds:
            x = np.array([np.nan if r.get(key) is None else float(r[key])
                          for r in rows if r["controller"] == k])
            fin = x[np.isfinite(x)]
            data.append(fin if fin.size else np.array([np.nan]))
            if key == "settling_time_wheel_speed_s":
                labels.append(f"{k}\n{fin.size}/{x.size} settled")
            else:
                labels.append(k)
        ax.boxplot(data, tick_labels=labels, showfliers=True)
        if all(np.isnan(d).all() for d in data):
            ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center")
        ax.set_title(title, fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    n_runs = len({r["run"] for r in rows})
    fig.suptitle(f"Robustness campaign: {n_runs} draws of plant and road mismatch")
    return fig


def save_campaign_figure(rows: list[dict], path: str | Path,
                         controllers: tuple[str, ...] | None = None) -> Path:
    """Write :func:`plot_campaign` as a PNG via a temporary file and a rename."""
    import os
    import tempfile

    path = Path(path)
    fig = plot_campaign(rows, controllers)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, format="png")
        from camt_mpc.serialize import current_umask

        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes it 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


__all__ = ["CONTROLLER_COLOURS", "PNG_DPI", "colour", "comparison_figure", "cycle_figure",
           "figure5", "figure6", "figure7", "label", "plot_campaign", "plot_result",
           "save_campaign_figure", "save_figure"]
