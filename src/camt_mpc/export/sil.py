"""Software in the loop: the exported C controller as the registered controller ``proposed-c``.

The factory generates the scenario's C package (:mod:`camt_mpc.export.package`), builds it with
gcc (cached by content hash) and calls ``camt_mpc_step`` through ctypes at every sample, on the
estimate of the Python loop's observer -- the same interface as ``proposed``, so the two are
compared sample by sample (``tests/test_export.py``). The C writes the per-sample records of
the Python controller (:class:`~camt_mpc.control.mpc.MPCStepRecord`), so the metrics are the
same.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from camt_mpc.control.mpc import Branch, MPCStepRecord
from camt_mpc.export.binding import STATUS_BITS, CController
from camt_mpc.export.package import build_shared, package_files
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
from camt_mpc.sim.registry import register_controller

_BRANCHES = (Branch.SOLVED, Branch.HELD, Branch.FALLBACK, Branch.NAN_GUARD, Branch.INITIAL)
_COPIES: list[tempfile.TemporaryDirectory] = []


def _private_copy(lib: Path) -> Path:
    """A copy of the shared library under a fresh name: the C state is static, and ``dlopen``
    of the same path returns the same instance."""
    d = tempfile.TemporaryDirectory(prefix="camt-mpc-c-")
    _COPIES.append(d)
    dst = Path(d.name) / lib.name
    shutil.copyfile(lib, dst)
    return dst


class CMPCController:
    """The exported C controller in the Python closed loop (ctypes).

    Parameters
    ----------
    setup : ClosedLoopSetup
        The scenario; the C package is generated from it.
    tol : Tolerances
        ``verify_rel_tol`` becomes the C verification margin.
    """

    name = "proposed-c"
    estimator = "lpv-observer (28)"

    def __init__(self, setup, tol: Tolerances = DEFAULT_TOLERANCES) -> None:
        t0 = time.perf_counter()
        c = setup.config.controller
        self.files = package_files(setup, tol)
        self.library = build_shared(self.files)
        n, m = setup.model.n, setup.model.m
        self.c = CController(_private_copy(self.library), n, m)
        self.period_s = float(c.T)
        self.u_max = np.full(m, float(c.u_max))
        self.n, self.m = n, m
        self.setup_time_s = time.perf_counter() - t0
        self.reset()

    @property
    def F_init(self) -> np.ndarray:
        """F(-1) as the C computed it at ``camt_init`` (physical)."""
        return self._F_init.copy()

    def reset(self) -> None:
        """``camt_reset``: F(-1), no previous point."""
        self.c.reset()
        self.records: list[MPCStepRecord] = []
        self.F = np.zeros((self.m, self.n))
        self._F_init = None

    def shift_reference(self, dx: np.ndarray) -> None:
        """A reference change keeps the gain (as ``proposed``)."""

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``camt_mpc_step`` on the estimate (``x`` is ignored)."""
        t0 = time.perf_counter()
        u, status = self.c.mpc_step(np.asarray(xhat, dtype=float).reshape(-1))
        dt = time.perf_counter() - t0
        info = self.c.info
        self.F = self.c.gain()
        if self._F_init is None:
            self._F_init = self.F.copy() if info.branch != 0 else np.zeros_like(self.F)
        branch = _BRANCHES[info.branch]
        solved = branch is Branch.SOLVED
        self.records.append(MPCStepRecord(
            k=k, t=t, branch=branch, status=status_text(status),
            attempts=int(info.attempts), alpha=np.nan, iterations=int(info.ipm_last),
            solve_time_ms=1e3 * dt, gamma=info.gamma if solved else np.nan,
            beta=info.beta if solved else np.nan,
            max_violation=info.max_violation, coupling_active=False, u_unsat=info.u_unsat,
            u=float(u[0]), F=tuple(self.F[0]), gamma_min=info.gamma_min if solved else np.nan,
            tie_break=("failed: C centre" if status & 32 else "centre") if solved else "",
            tie_break_iterations=int(info.newton_centre)))
        return u


def status_text(status: int) -> str:
    """The names of the set status bits (``"ok"`` for 0)."""
    names = [v for b, v in STATUS_BITS.items() if status & b]
    return "+".join(names) if names else "ok"


@register_controller("proposed-c")
def proposed_c(setup, solver: str | None = None, tol: Tolerances = DEFAULT_TOLERANCES):
    """the proposed MPC as exported C99 (camt-mpc export), built with gcc and called by ctypes"""
    return CMPCController(setup, tol)
