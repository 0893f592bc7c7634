"""Baseline state feedback of the paper's reference [4]: ``u = sat(+K x~)``, gain (53).

The gain acts on the *true* full error state (no observer). With ``u = +K x~`` the continuous
loop is stable but lightly damped (eigenvalues about -1000 and -0.19 +- 7.82j, note 6.3);
sampled with a zero-order hold it is stable only for periods up to about 2 ms, so it is run as
continuous-time feedback by default (or sampled with a short period).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import discretize_zoh


class StateFeedbackBaseline:
    """Saturated linear state feedback ``u = sat_{+-u_max}(K x~)`` (N m).

    Parameters
    ----------
    K : sequence of float
        Gain (N m per state unit), u = +K x~.
    u_max : float
        Saturation bound (N m).
    period_s : float
        Sampling period (s); 0 means continuous-time feedback.
    """

    name = "baseline"
    estimator = None

    def __init__(self, K: Sequence[float], u_max: float, period_s: float = 0.0) -> None:
        self.K = np.atleast_2d(np.asarray(K, dtype=float))
        if not np.all(np.isfinite(self.K)):
            raise ConfigError("baseline.K", list(np.ravel(K)), "finite numbers")
        if not u_max > 0:
            raise ConfigError("baseline.u_max", u_max, "a number > 0 (N m)")
        if not period_s >= 0:
            raise ConfigError("baseline.period_s", period_s, "a number >= 0 (s)")
        self.u_max = float(u_max)
        self.period_s = float(period_s)

    @property
    def continuous_gain(self) -> tuple[np.ndarray, float] | None:
        """``(K, u_max)`` when the law is continuous-time (``period_s == 0``), else ``None``:
        the linear-state-feedback description the compiled simulator evaluates itself."""
        return (self.K, self.u_max) if self.period_s == 0 else None

    def law(self, x: np.ndarray) -> np.ndarray:
        """Saturated input for true error state ``x`` (physical units)."""
        return np.clip(self.K @ np.asarray(x, dtype=float), -self.u_max, self.u_max)

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Simulator interface: the baseline uses the true error state ``x``."""
        return self.law(x)

    def reset(self) -> None:
        """Stateless; present for the common controller interface."""

    def shift_reference(self, dx: np.ndarray) -> None:
        """Stateless; present for the common controller interface."""


def sampled_loop_spectral_radius(A: np.ndarray, B: np.ndarray, K: np.ndarray, T: float) -> float:
    """Spectral radius of ``e^{AT} + Gamma(T) K`` (exact ZOH of ``x' = A x + B u``, u = K x(kT)).

    Parameters
    ----------
    A, B : ndarray
        Continuous-time error model at a frozen theta.
    K : ndarray
        Gain (u = +K x).
    T : float
        Sampling period (s).
    """
    Ad, Bd = discretize_zoh(A, B, T)
    return float(np.max(np.abs(np.linalg.eigvals(Ad + Bd @ np.atleast_2d(K)))))


def largest_stabilising_period(A: np.ndarray, B: np.ndarray, K: np.ndarray,
                               T_max: float = 0.05, n_grid: int = 2000) -> float:
    """Largest period T (s) on a grid in (0, T_max] below which the ZOH loop stays stable."""
    Ts = np.linspace(T_max / n_grid, T_max, n_grid)
    last = 0.0
    for T in Ts:
        if sampled_loop_spectral_radius(A, B, K, T) < 1.0:
            last = float(T)
        else:
            break
    return last
