"""Figure of one gear change: motor and synchronous speed, shaft torque, sleeve, phase bands."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from camt_mpc.control.shift_supervisor import PHASES

_COLOURS = {"unload": "#fde0c5", "disengage": "#f9c0c0", "sync": "#d0e4f7",
            "engage": "#c8ecc8", "reload": "#eadcf5"}


def shift_figure(run, k: int, margin_s: float = 0.15):
    """Figure of shift ``k`` of a :class:`~camt_mpc.sim.shift_loop.ShiftRun`."""
    rec = run.shifts[k]
    d = run.data
    t = d["t"]
    t1 = rec.t_end if np.isfinite(rec.t_end) else t[-1]
    sel = (t >= rec.t_start - margin_s) & (t <= t1 + margin_s)
    ts = t[sel]
    fig, ax = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    ax[0].plot(ts, d["omega_m"][sel], label="motor speed")
    ax[0].plot(ts, d["omega_sync"][sel], "--", label=f"synchronous speed, gear {rec.gear_to}")
    ax[0].set_ylabel("rad/s")
    ax[1].plot(ts, d["T_f"][sel], label="shaft torque T_f")
    ax[1].plot(ts, d["T_f_ref"][sel], "--", label="shaft-torque reference k_f phi*")
    ax[1].plot(ts, d["T_demand"][sel], ":", label="demand")
    ax[1].set_ylabel("N m")
    ax[2].plot(ts, 1e3 * d["x_s"][sel], label="sleeve depth (selected gear)")
    ax[2].plot(ts, 1e3 * d["x_ref"][sel], "--", label="sleeve reference")
    ax[2].axhline(1e3 * run.setup.tr.overlap_m, color="k", lw=0.5)
    ax[2].set_ylabel("mm")
    ax[3].plot(ts, d["d_omega"][sel], label="speed difference at the sleeve")
    w = run.setup.tr.speed_window_rad_s
    ax[3].axhspan(-w, w, color="0.6", alpha=0.35, zorder=3, label="window")
    ax[3].set_ylim(-5 * w, 5 * w)
    ax[3].set_ylabel("rad/s")
    if "phi_hat" in d:      # the estimate through the phases (docs/shift.md, section 13)
        ax[4].plot(ts, 1e3 * (d["phi_hat"][sel] - d["phi"][sel]),
                   label="twist estimation error (in gear: observer (28); neutral: shaft observer)")
    ax[4].set_ylabel("mrad")
    ax[4].set_xlabel("t (s)")
    ph = d["phase"][sel].astype(int)
    for a in ax:
        start = 0
        for j in range(1, ph.size + 1):
            if j == ph.size or ph[j] != ph[start]:
                name = PHASES[ph[start]].value
                if name in _COLOURS:
                    a.axvspan(ts[start], ts[j - 1], color=_COLOURS[name], lw=0)
                start = j
        a.legend(loc="best", fontsize=7)
        a.grid(alpha=0.3)
    fig.suptitle(f"{run.setup.config.name}, {run.controller}: shift {k} "
                 f"{rec.gear_from}->{rec.gear_to} ({'completed' if rec.completed else 'aborted'})")
    fig.tight_layout()
    return fig


__all__ = ["shift_campaign_dims_figure", "shift_campaign_figure", "shift_figure"]


def shift_campaign_figure(rows, metrics=None):
    """Distribution of every per-shift metric of a shift campaign, one histogram per metric,
    one colour per controller (completed shifts only)."""
    from camt_mpc.study.shift_campaign import SUMMARY_KEYS

    metrics = metrics or SUMMARY_KEYS
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    n = len(metrics)
    cols = 2
    fig, axes = plt.subplots((n + 1) // cols, cols, figsize=(10, 2.4 * ((n + 1) // cols)))
    for ax, key in zip(np.ravel(axes), metrics, strict=False):
        vals = {c: np.array([r[key] for r in rows if r["controller"] == c and r["completed"]
                             and r[key] is not None], dtype=float) for c in ctrls}
        allv = np.concatenate([v for v in vals.values() if v.size] or [np.zeros(1)])
        bins = np.linspace(np.min(allv), np.max(allv) + 1e-12, 30)
        for c, v in vals.items():
            ax.hist(v, bins=bins, alpha=0.55, label=f"{c} (n={v.size})")
        ax.set_title(key, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in np.ravel(axes)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


def shift_campaign_dims_figure(rows: list[dict]):
    """Per-shift metrics and completion against every drawn dimension: one column per
    dimension, one row per metric (duration, speed difference at the engagement, peak jerk,
    sync time: points of the completed shifts) and a last row with the share of runs not
    completed per bin, one colour per controller."""
    from camt_mpc.study.shift_campaign import DIMENSIONS
    from camt_mpc.study.shift_campaign_dims import bin_edges, summarise_by_dimension, val

    dims = [d for d in DIMENSIONS if bin_edges(rows, d, 4) is not None]
    mets = ("shift_duration_s", "engagement_speed_diff_rad_s", "peak_jerk_m_s3", "time_sync_s")
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axes = plt.subplots(len(mets) + 1, len(dims), figsize=(2.6 * len(dims), 9.5),
                             squeeze=False)
    summ = summarise_by_dimension(rows, bins=6)
    for j, d in enumerate(dims):
        for c in ctrls:
            rs = [r for r in rows if r["controller"] == c and r["completed"]]
            x = np.array([val(r, d) for r in rs])
            for i, m in enumerate(mets):
                axes[i, j].plot(x, [val(r, m) for r in rs], ".", ms=2, alpha=0.5, label=c)
            bs = summ[c][d]
            axes[-1, j].plot([0.5 * (b["lo"] + b["hi"]) for b in bs],
                             [1.0 - b["completed_rate"] if b["runs"] else np.nan for b in bs],
                             "o-", ms=3, label=c)
        axes[-1, j].set_xlabel(d, fontsize=8)
        for i, m in enumerate(list(mets) + ["not completed (share)"]):
            if j == 0:
                axes[i, j].set_ylabel(m, fontsize=7)
            axes[i, j].grid(alpha=0.3)
            axes[i, j].tick_params(labelsize=6)
    axes[0, 0].legend(fontsize=6)
    fig.tight_layout()
    return fig
