"""Summary statistics used by metrics, campaigns and benchmarks (one definition)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def summary(x: Sequence[float] | np.ndarray,
            quantiles: Sequence[tuple[str, float]] = (("median", 50.0), ("p90", 90.0),
                                                      ("p99", 99.0)),
            with_max: bool = True) -> dict[str, float | None]:
    """Quantiles (and the maximum) of the finite entries of ``x``; ``None`` when there are none.

    Parameters
    ----------
    x : sequence of float
    quantiles : sequence of (name, percent)
    with_max : bool
        Add ``"max"``.
    """
    a = np.asarray(x, dtype=float).ravel()
    a = a[np.isfinite(a)]
    names = [name for name, _ in quantiles] + (["max"] if with_max else [])
    if a.size == 0:
        return dict.fromkeys(names)
    out: dict[str, float | None] = {name: float(np.percentile(a, q)) for name, q in quantiles}
    if with_max:
        out["max"] = float(np.max(a))
    return out
