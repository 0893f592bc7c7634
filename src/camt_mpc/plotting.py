"""Figures equivalent to the paper's Figs. 5, 6 and 7 (matplotlib, Agg backend).

Line styles follow the captions: desired reference solid black, the proposed controller's actual
state solid red, its estimate dotted blue, the baseline [4] solid green.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from camt_mpc.sim.results import SimulationResult  # noqa: E402

_STATES = (
    ("omega_m", "omega_m_ref", "xhat1", r"$\omega_m$ (rad/s)"),
    ("omega_w", "omega_w_ref", "xhat2", r"$\omega_w$ (rad/s)"),
    ("phi", "phi_ref", "xhat3", r"$\phi = \theta_m/i - \theta_w$ (rad)"),
)


def plot_result(result: SimulationResult, ax=None):
    """States (with reference and estimate) and input of one run; returns the figure."""
    if ax is None:
        fig, axes = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    else:
        axes = ax
        fig = axes[0].figure
    d = result.data
    t = d["t"]
    for a, (key, ref, est, label) in zip(axes[:3], _STATES, strict=True):
        a.plot(t, d[ref], "k-", lw=1.2, label="reference")
        a.plot(t, d[key], "r-", lw=1.0, label=result.controller)
        a.plot(t, d[ref] + d[est], "b:", lw=1.2, label="estimate")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    axes[3].plot(t, d["T_m"], "r-", lw=1.0, label=r"$T_m$")
    axes[3].set_ylabel(r"$T_m$ (N m)")
    axes[3].set_xlabel("time (s)")
    axes[3].grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def _states_figure(prop: SimulationResult, base: SimulationResult, with_input: bool, title: str):
    n = 4 if with_input else 3
    fig, axes = plt.subplots(n, 1, figsize=(7.5, 2.3 * n + 0.6), sharex=True)
    t = prop.data["t"]
    letters = "abcd"
    for k, (a, (key, ref, est, label)) in enumerate(zip(axes[:3], _STATES, strict=True)):
        a.plot(t, prop.data[ref], "k-", lw=1.3, label="desired reference")
        a.plot(t, prop.data[key], "r-", lw=1.0, label="proposed (actual)")
        a.plot(t, prop.data[ref] + prop.data[est], "b:", lw=1.4, label="proposed (estimate)")
        a.plot(base.data["t"], base.data[key], "g-", lw=0.9, label="ref. [4]")
        a.set_ylabel(label)
        a.set_title(f"({letters[k]})", loc="left", fontsize=9)
        a.grid(alpha=0.3)
    if with_input:
        a = axes[3]
        a.plot(t, prop.data["T_m"], "r-", lw=1.0, label="proposed")
        a.plot(base.data["t"], base.data["T_m"], "g-", lw=0.9, label="ref. [4]")
        a.set_ylabel(r"$T_m$ (N m)")
        a.set_title("(d)", loc="left", fontsize=9)
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


_COLOURS = {"proposed": "r", "baseline": "g", "lqr": "m", "pi": "c"}


def comparison_figure(results: list[SimulationResult], title: str):
    """States and input of several controllers on one scenario (reference in black)."""
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 9.8), sharex=True)
    first = results[0]
    t0 = first.data["t"]
    for a, (_key, ref, _est, label) in zip(axes[:3], _STATES, strict=True):
        a.plot(t0, first.data[ref], "k-", lw=1.3, label="desired reference")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    for r in results:
        col = _COLOURS.get(r.controller, "b")
        for a, (key, _ref, _est, _label) in zip(axes[:3], _STATES, strict=True):
            a.plot(r.data["t"], r.data[key], f"{col}-", lw=0.9, label=r.controller)
        axes[3].plot(r.data["t"], r.data["T_m"], f"{col}-", lw=0.9, label=r.controller)
    axes[3].set_ylabel(r"$T_m$ (N m)")
    axes[3].grid(alpha=0.3)
    axes[3].set_xlabel("time (s)")
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def figure5(prop: SimulationResult, base: SimulationResult):
    """Fig. 5: scenario 1, states (a)-(c) and control input (d)."""
    return _states_figure(prop, base, True, "Scenario 1: closed-loop CAMT (cf. Fig. 5)")


def figure6(prop: SimulationResult, base: SimulationResult):
    """Fig. 6: scenario 2, states (a)-(c)."""
    return _states_figure(prop, base, False, "Scenario 2: closed-loop CAMT (cf. Fig. 6)")


def figure7(prop: SimulationResult, base: SimulationResult):
    """Fig. 7: scenario 2, (a) external disturbance w_eff and road torque, (b) control input."""
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True)
    t = prop.data["t"]
    a = axes[0]
    a.plot(t, prop.data["w_eff"], "r-", lw=1.0, label=r"proposed: $\tilde w_{eff}$")
    a.plot(base.data["t"], base.data["w_eff"], "g-", lw=0.9, label=r"ref. [4]: $\tilde w_{eff}$")
    a.set_ylabel(r"$\tilde w_{eff}$ (N m)")
    a.set_title(r"(a) disturbance $\tilde w_{eff} = (w - w^*) + (k_a - k_{a,nom})\,"
                r"\omega_w^{*2}$", loc="left", fontsize=9)
    a.grid(alpha=0.3)
    a.legend(loc="best", fontsize=8)
    b = axes[1]
    b.plot(t, prop.data["T_m"], "r-", lw=1.0, label="proposed")
    b.plot(base.data["t"], base.data["T_m"], "g-", lw=0.9, label="ref. [4]")
    b.set_ylabel(r"$T_m$ (N m)")
    b.set_xlabel("time (s)")
    b.set_title("(b) control input", loc="left", fontsize=9)
    b.grid(alpha=0.3)
    b.legend(loc="best", fontsize=8)
    fig.suptitle("Scenario 2 (cf. Fig. 7)", fontsize=10)
    fig.tight_layout()
    return fig


def save_figure(fig, directory: str | Path, stem: str) -> list[Path]:
    """Save ``fig`` as PNG and PDF under ``directory``; returns the paths."""
    out = []
    for ext in ("png", "pdf"):
        path = Path(directory) / f"{stem}.{ext}"
        tmp = path.with_name(f".{path.stem}.tmp.{ext}")
        fig.savefig(tmp, dpi=130)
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
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
