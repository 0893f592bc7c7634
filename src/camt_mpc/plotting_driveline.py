"""Figure of a run with backlash: the twist against the lash band, with the impacts."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt

from camt_mpc.plotting import colour, label
from camt_mpc.sim.driveline_metrics import vehicle_acceleration
from camt_mpc.sim.results import SimulationResult


def lash_figure(results: Sequence[SimulationResult], title: str):
    """Twist ``phi`` (rad) with the band ``|phi| <= b/2`` and the contacts marked (size: impact
    velocity), the shaft torque and the vehicle acceleration, one line per controller."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    a = results[0].config.driveline.backlash.half
    axes[0].axhspan(-a, a, color="0.85", label=f"lash band |phi| <= {a:g} rad")
    for r in results:
        col = colour(r.controller)
        d = r.data
        axes[0].plot(d["t"], d["phi"], color=col, lw=1.0, label=label(r.controller))
        ev = [e for e in r.info["driveline"]["events"] if abs(e["kind"]) == 1]
        if ev:
            axes[0].scatter([e["t"] for e in ev], [e["phi"] for e in ev],
                            s=[10 + 40 * abs(e["dphi"]) for e in ev], color=col,
                            edgecolor="k", zorder=3)
        axes[1].plot(d["t"], d["T_f"], color=col, lw=1.0, label=label(r.controller))
        axes[2].plot(d["t"], vehicle_acceleration(r), color=col, lw=1.0,
                     label=label(r.controller))
    axes[0].set_ylim(-6 * a, 6 * a)
    axes[0].set_ylabel("twist phi (rad)")
    axes[0].set_title("twist near the lash band (zoom: +-6 b/2); dots: "
                      "contacts (size ~ impact velocity)", fontsize=9)
    axes[1].set_ylabel("shaft torque T_f (N m)")
    axes[2].set_ylabel("acceleration (m/s^2)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


__all__ = ["lash_figure"]
