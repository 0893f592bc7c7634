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


__all__ = ["shift_figure"]
