"""Integration-step check: the fixed RK4 step must resolve the fastest mode of the loop.

Plant and observer are integrated together with fixed-step RK4 (``simulation.dt_s``). RK4 is
stable on a linear mode ``lambda`` when ``lambda dt`` lies in its stability region, which holds
the closed left half-disk ``|z| <= 2.61``; beyond it the trajectories grow without bound and
fill with NaN. Before a run (:func:`check_integration_step`, called by
:func:`camt_mpc.sim.closed_loop.build` and, for a continuous-time controller, by
:func:`~camt_mpc.sim.closed_loop.simulate`) every mode ``lambda`` of

1. the **plant linearisation**: the error model (6)-(7) of the simulated vehicle (``[plant]``
   when given, else ``[vehicle]``), ``A(theta)`` at the vertices of the design box and at the
   largest ``|theta| = 2 k_a omega_max`` the run can reach on any road segment
   (``omega_max``: the largest reference or initial wheel speed, times 1.5);
2. the **observer error dynamics** ``A_i - L_j C`` at every vertex pair (i, j) of the nominal
   model and the observer gains in use;
3. the **closed loop of a continuous-time state feedback** (the baseline [4], or any controller
   exposing ``continuous_gain``): ``A(theta) + B K`` of the simulated vehicle at the same theta;

must satisfy ``|lambda| dt <= RK4_LAMBDA_DT_MAX`` (2.5, a 4 % margin inside the disk). Otherwise
the run is refused with a :class:`~camt_mpc.errors.ConfigError` on ``simulation.dt_s`` that
names the step, the mode, where it comes from and the largest admissible divisor of ``T``
(the step is never changed silently). Sampled controllers hold their input over a step, so
they do not enter the RK4 stability of the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.lpv import error_matrices

RK4_LAMBDA_DT_MAX = 2.5
"""Largest ``|lambda| dt`` accepted for any mode (RK4 is stable for ``|z| <= 2.61``, Re z <= 0)."""

THETA_MARGIN = 1.5
"""Factor on the largest reference or initial wheel speed for the plant's theta range."""


@dataclass(frozen=True)
class FastestMode:
    """The fastest mode found by :func:`fastest_modes`.

    Attributes
    ----------
    eigenvalue : complex
        The eigenvalue (1/s).
    source : str
        Where it comes from (``"plant linearisation at theta = 0.58"``...).
    """

    eigenvalue: complex
    source: str

    @property
    def magnitude(self) -> float:
        """``|lambda|`` (1/s)."""
        return float(abs(self.eigenvalue))


def _theta_values(config) -> list[float]:
    """The design box vertices and +- the largest theta the run can reach (N m s/rad)."""
    veh = config.true_vehicle
    lo, hi = config.observer.theta_bounds
    omega = THETA_MARGIN * max(config.max_reference_rad_s(), abs(config.initial.state[1]))
    k_a = max(veh.k_a(c) for _, c in config.road.segments)
    th = 2.0 * k_a * omega
    return sorted({float(lo), float(hi), 0.0, th, -th})


def _fastest(mats: list[tuple[np.ndarray, str]]) -> FastestMode:
    best = FastestMode(0j, "")
    for M, src in mats:
        ev = np.linalg.eigvals(M)
        if not np.all(np.isfinite(ev)):
            return FastestMode(complex(math.inf), src)
        k = int(np.argmax(np.abs(ev)))
        if abs(ev[k]) > best.magnitude:
            best = FastestMode(complex(ev[k]), src)
    return best


def fastest_modes(config, L: np.ndarray | None = None, K: np.ndarray | None = None,
                  observer_model=None) -> list[FastestMode]:
    """The fastest mode of the plant linearisation, of the observer error dynamics (when the
    gains ``L`` (p, n[, 1]) are given; on ``observer_model``, a polytopic model of any state
    dimension such as the disturbance-augmented one, else the scenario's) and of the closed
    loop ``A + B K`` (when ``K`` (1, n) is given); see the module docstring."""
    from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel, observer_error_poles

    A0, A_th, B, _, _ = error_matrices(config.true_vehicle)
    thetas = _theta_values(config)
    who = "[plant]" if config.plant is not None else "[vehicle]"
    out = [_fastest([(A0 + th * A_th, f"plant linearisation ({who}) at theta = {th:.3g} "
                      "N m s/rad") for th in thetas])]
    if L is not None:
        model = observer_model if observer_model is not None else (
            PolytopicErrorModel.from_vehicle(config.vehicle,
                                             ParameterBox(*config.observer.theta_bounds)))
        Ls = np.asarray(L, dtype=float).reshape(model.p, model.n, -1)
        poles = observer_error_poles(model, Ls)           # [i, j]: A_i - L_j C
        best = FastestMode(0j, "")
        for i in range(model.p):
            for j in range(model.p):
                src = f"observer error dynamics A_{i + 1} - L_{j + 1} C (n = {model.n})"
                ev = poles[i, j]
                if not np.all(np.isfinite(ev)):
                    best = FastestMode(complex(math.inf), src)
                    break
                k = int(np.argmax(np.abs(ev)))
                if abs(ev[k]) > best.magnitude:
                    best = FastestMode(complex(ev[k]), src)
            if not math.isfinite(best.magnitude):
                break
        out.append(best)
    if K is not None:
        K = np.atleast_2d(np.asarray(K, dtype=float))
        out.append(_fastest([(A0 + th * A_th + B @ K, f"closed loop A + B K with the "
                              f"continuous-time gain K = {np.round(K[0], 4).tolist()} at "
                              f"theta = {th:.3g} N m s/rad") for th in thetas]))
    return out


def check_integration_step(config, L: np.ndarray | None = None,
                           K: np.ndarray | None = None, observer_model=None) -> float:
    """Refuse a step ``simulation.dt_s`` that does not resolve the fastest mode of the loop.

    Parameters
    ----------
    config : ScenarioConfig
    L : ndarray (p, n) or (p, n, 1), optional
        Observer gains in use.
    K : ndarray (1, n), optional
        Gain of a continuous-time state feedback on the true error state.
    observer_model : PolytopicErrorModel, optional
        The model the observer gains ``L`` belong to (default: the scenario's).

    Returns
    -------
    float
        The largest ``|lambda| dt`` of the loop (<= :data:`RK4_LAMBDA_DT_MAX`).

    Raises
    ------
    ConfigError
        On ``simulation.dt_s``: the step, the mode and where it comes from, and the largest
        admissible divisor of ``controller.T``.
    """
    dt, T = config.simulation.dt_s, config.controller.T
    modes = fastest_modes(config, L, K, observer_model)
    top = max(m.magnitude for m in modes)
    worst = next(m for m in modes if m.magnitude >= 0.999 * top)  # the plant first on a tie
    z = worst.magnitude * dt
    if z <= RK4_LAMBDA_DT_MAX:
        return z
    lam = worst.eigenvalue
    lam_txt = (f"{lam.real:.4g} 1/s" if abs(lam.imag) < 1e-9 * max(1.0, abs(lam))
               else f"{lam.real:.4g} {'+-'} {abs(lam.imag):.4g}j 1/s")
    if not math.isfinite(z):
        raise ConfigError("simulation.dt_s", dt, f"a loop whose {worst.source} is finite")
    dt_max = RK4_LAMBDA_DT_MAX / worst.magnitude
    n = math.ceil(T / dt_max - 1e-9)
    hint = (f"e.g. dt_s = {T / n:.6g} (T/{n})" if T / n >= 1e-6 else
            "no step >= 1e-6 s does: the input is too stiff to simulate")
    raise ConfigError("simulation.dt_s", dt,
                      f"a step <= {dt_max:.3g} s that divides controller.T = {T:g} s, {hint}: "
                      f"the fastest mode, lambda = {lam_txt} of the {worst.source}, needs "
                      f"|lambda| dt <= {RK4_LAMBDA_DT_MAX:g} for the RK4 step (here "
                      f"{z:.3g})")


def check_scenario_step(config, kinds: tuple[str, ...] = ("proposed", "baseline")) -> None:
    """:func:`check_integration_step` from the configuration alone, before any work: the
    plant, the observer when its gains are known without a design (``paper``, ``explicit``)
    and the continuous-time baseline when it is among ``kinds``."""
    from camt_mpc.paper import PAPER_L

    obs = config.observer
    L = (np.array(PAPER_L) if obs.gains == "paper"
         else np.array(obs.L) if obs.gains == "explicit" else None)
    K = None
    if "baseline" in kinds and config.baseline.period_s == 0:
        K = np.array([config.baseline.K])
    check_integration_step(config, L, K)


__all__ = ["RK4_LAMBDA_DT_MAX", "FastestMode", "check_integration_step", "check_scenario_step",
           "fastest_modes"]
