"""The numba decorator used by the compiled kernels outside the online solver.

It is the same cached-with-fallback helper as ``camt_mpc.online.solvers.ipm.solver._jit``,
placed at the bottom of the import graph so that :mod:`camt_mpc.model` and
:mod:`camt_mpc.control` can use it.
"""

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
    except Exception:  # pragma: no cover - depends on the file system
        return njit(cache=False)(fn)
