"""Shift-campaign results against each drawn dimension (docs/shift.md, section 18).

For every controller and every dimension of :data:`~camt_mpc.study.shift_campaign.DIMENSIONS`
that was drawn (vehicle mass, grade, shift speed, demand and, with a driveline, lash, motor lag
and rate limit), the draws are split into equal-width bins of the drawn value; per bin: the
number of runs, the completion and abort rates, the share of engagements inside the window and
the median and maximum of the per-shift metrics of the completed shifts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from camt_mpc.study.shift_campaign import DIMENSIONS

BIN_METRICS = ("shift_duration_s", "torque_gap_s", "engagement_speed_diff_rad_s",
               "peak_jerk_m_s3", "time_sync_s")
"""Per-shift metrics reported per bin (median and max over the completed shifts)."""


def val(r: dict, k: str) -> float:
    """Row value ``r[k]`` as a float (NaN for None or a missing key)."""
    v = r.get(k)
    return math.nan if v is None else float(v)


def bin_edges(rows: list[dict], dim: str, bins: int) -> np.ndarray | None:
    """Equal-width edges of the drawn values of ``dim`` (None: not drawn)."""
    v = np.array([val(r, dim) for r in rows])
    v = v[np.isfinite(v)]
    if v.size == 0 or np.ptp(v) == 0:
        return None
    return np.linspace(v.min(), v.max(), bins + 1)


def _bin_stats(rs: list[dict]) -> dict[str, Any]:
    done = [r for r in rs if r["completed"]]
    eng = sum(r["engagements"] or 0 for r in rs)
    out: dict[str, Any] = {
        "runs": len(rs),
        "completed_rate": len(done) / len(rs) if rs else None,
        "abort_rate": sum(bool(r["aborted"]) for r in rs) / len(rs) if rs else None,
        "inside_window_share": (1.0 - sum(r["engagements_outside_window"] or 0 for r in rs)
                                / eng) if eng else None}
    for k in BIN_METRICS:
        v = np.array([val(r, k) for r in done])
        v = v[np.isfinite(v)]
        out[k] = {"median": float(np.median(v)) if v.size else None,
                  "max": float(np.max(v)) if v.size else None}
    return out


def summarise_by_dimension(rows: list[dict], bins: int = 4) -> dict[str, Any]:
    """``{controller: {dimension: [bin, ...]}}`` with each bin ``{"lo", "hi", **stats}``
    (module docstring); the edges of a dimension are common to all controllers."""
    out: dict[str, Any] = {}
    edges = {d: bin_edges(rows, d, bins) for d in DIMENSIONS}
    for c in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == c]
        per: dict[str, Any] = {}
        for d, e in edges.items():
            if e is None:
                continue
            v = np.array([val(r, d) for r in rs])
            idx = np.clip(np.searchsorted(e, v, side="right") - 1, 0, bins - 1)
            per[d] = [{"lo": float(e[j]), "hi": float(e[j + 1]),
                       **_bin_stats([r for r, i in zip(rs, idx, strict=True) if i == j])}
                      for j in range(bins)]
        out[c] = per
    return out


def format_by_dimension(summ: dict[str, Any]) -> str:
    """The per-dimension summary as text tables (one per controller and dimension)."""
    lines = []
    for c, per in summ.items():
        for d, bs in per.items():
            lines.append(f"{c} by {d}:")
            lines.append("  bin                      runs  done   abort  inside  dur_med  "
                         "dw_med  dw_max  jerk_med  sync_max")
            for b in bs:
                def f(x, fmt=".3g"):
                    return "-" if x is None else format(x, fmt)
                lines.append(
                    f"  [{b['lo']:<10.4g}, {b['hi']:<10.4g}] {b['runs']:5d}  "
                    f"{f(b['completed_rate'], '.1%'):>6} {f(b['abort_rate'], '.1%'):>6} "
                    f"{f(b['inside_window_share'], '.1%'):>6}  "
                    f"{f(b['shift_duration_s']['median']):>7}  "
                    f"{f(b['engagement_speed_diff_rad_s']['median']):>6}  "
                    f"{f(b['engagement_speed_diff_rad_s']['max']):>6}  "
                    f"{f(b['peak_jerk_m_s3']['median']):>8}  {f(b['time_sync_s']['max']):>8}")
    return "\n".join(lines)


__all__ = ["BIN_METRICS", "bin_edges", "format_by_dimension", "summarise_by_dimension",
           "val"]
