"""ctypes binding of the exported C controller (``camt_mpc.h``)."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

STATUS_BITS = {
    1: "held", 2: "fallback", 4: "initial", 8: "bad_measurement", 16: "bad_reference",
    32: "tie_break_failed", 64: "retried", 128: "not_initialised",
}
"""The status bits of ``camt_mpc.h`` (0: a new verified gain)."""


def _info_type(n: int, m: int) -> type:
    class Info(ctypes.Structure):
        _fields_ = [("branch", ctypes.c_int), ("attempts", ctypes.c_int),
                    ("newton_min", ctypes.c_int), ("newton_centre", ctypes.c_int),
                    ("ipm_last", ctypes.c_int),
                    ("gamma_min", ctypes.c_double), ("gamma", ctypes.c_double),
                    ("beta", ctypes.c_double), ("max_violation", ctypes.c_double),
                    ("u_unsat", ctypes.c_double), ("flops", ctypes.c_double),
                    ("F", ctypes.c_double * (m * n))]
    return Info


class CInput(ctypes.Structure):
    """``camt_input_t``."""

    _fields_ = [("omega_w", ctypes.c_double), ("omega_w_ref", ctypes.c_double),
                ("accel_ref", ctypes.c_double)]


def _output_type(n: int) -> type:
    class Output(ctypes.Structure):
        _fields_ = [("T_m", ctypes.c_double), ("u", ctypes.c_double),
                    ("T_m_ref", ctypes.c_double), ("xhat", ctypes.c_double * n)]
    return Output


class CController:
    """The shared library of one exported controller.

    Parameters
    ----------
    lib_path : Path
        ``libcamt_mpc.so`` (:func:`camt_mpc.export.package.build_shared`).
    n, m : int
        State and input dimension the library was generated for.

    Notes
    -----
    The C state is static (one controller per loaded library); load a copy of the file for a
    second independent instance.
    """

    def __init__(self, lib_path: Path, n: int, m: int) -> None:
        self.lib = ctypes.CDLL(str(lib_path))
        self.n, self.m = n, m
        self.Info = _info_type(n, m)
        self.Output = _output_type(n)
        dp = ctypes.POINTER(ctypes.c_double)
        self.lib.camt_init.restype = ctypes.c_int
        self.lib.camt_reset.restype = None
        self.lib.camt_mpc_step.argtypes = [dp, dp, ctypes.POINTER(self.Info)]
        self.lib.camt_mpc_step.restype = ctypes.c_int
        self.lib.camt_step.argtypes = [ctypes.POINTER(CInput), ctypes.POINTER(self.Output),
                                       ctypes.POINTER(self.Info)]
        self.lib.camt_step.restype = ctypes.c_int
        self.lib.camt_set_estimate.argtypes = [dp]
        self.info = self.Info()
        self._u = np.zeros(m)
        self.init_status = int(self.lib.camt_init())

    def reset(self) -> None:
        """``camt_reset()``."""
        self.lib.camt_reset()

    def mpc_step(self, xhat: np.ndarray) -> tuple[np.ndarray, int]:
        """``camt_mpc_step``: the saturated input u (N m) and the status."""
        x = np.ascontiguousarray(xhat, dtype=float)
        u = np.zeros(self.m)
        st = self.lib.camt_mpc_step(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                                    u.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                                    ctypes.byref(self.info))
        return u, int(st)

    def step(self, omega_w: float, omega_w_ref: float, accel_ref: float = 0.0):
        """``camt_step``: ``(output, status)``."""
        out = self.Output()
        st = self.lib.camt_step(ctypes.byref(CInput(omega_w, omega_w_ref, accel_ref)),
                                ctypes.byref(out), ctypes.byref(self.info))
        return out, int(st)

    def gain(self) -> np.ndarray:
        """F(k) of the last step (physical, (m, n))."""
        return np.array(self.info.F[:]).reshape(self.m, self.n)
