"""The numba decorator of every compiled kernel (plant, observer, closed loop, verification,
tie-break, interior-point method), at the bottom of the import graph."""

from __future__ import annotations

from numba import njit


def jit(fn):
    """``njit(cache=True)``, falling back to an uncached build when no cache dir is usable.

    Numba stores the cache next to the module, or (when that is not writable, e.g. a
    site-packages install) in the user-wide cache dir; ``NUMBA_CACHE_DIR`` overrides both. If
    no location is usable, numba refuses ``cache=True`` at decoration time; then compile in
    memory instead.
    """
    try:
        return njit(cache=True)(fn)
    except RuntimeError:  # pragma: no cover - numba: "cannot cache function ...: no locator"
        return njit(cache=False)(fn)
