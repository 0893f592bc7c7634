"""Scenario configuration: one frozen dataclass per section, each validating itself.

A :class:`ScenarioConfig` is made of :class:`ReferenceConfig`, :class:`InitialConfig`,
:class:`ControllerConfig`, :class:`ObserverConfig`, :class:`BaselineConfig` and
:class:`SimulationConfig` (plus the vehicle and road of :mod:`camt_mpc.model.params`). Every
section checks its own fields in ``__post_init__`` and raises :class:`~camt_mpc.errors.ConfigError`
naming the field as ``section.key`` (``controller.alpha``); :class:`ScenarioConfig` checks what
involves two sections (``dt`` divides ``T``, reference steps and the horizon on the ``T`` grid,
the horizon within the drive cycle). Defaults are the paper's values and the errata note's
recommendations, all taken from :mod:`camt_mpc.paper`. ``dataclasses.replace`` validates again.

Reading TOML files, the shipped scenarios and ``base`` overrides live in
:mod:`camt_mpc.sim.loader`; ``load_scenario``, ``scenario_from_dict``, ``SHIPPED_SCENARIOS`` and
``shipped_path`` are available here too, for compatibility: the loader sets them on this module
when it is imported, which :mod:`camt_mpc.sim` does first (this module never imports the
loader, so the two do not import each other).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from numbers import Integral
from typing import Any

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import VEHICLE_RANGES, RoadSchedule, VehicleParams, check_real
from camt_mpc.online.solvers import DEFAULT_SOLVER, check_solver_name
from camt_mpc.paper import (
    ALPHA,
    ALPHA_RETRIES,
    BRYSON_L_DIAG,
    EPS,
    INITIAL_ESTIMATE,
    INITIAL_STATE,
    OBSERVER_REFINE_GAIN,
    OMEGA_W_REF_RAD_S,
    PAPER_K,
    Q_MIN,
    SAMPLING_PERIOD_S,
    SIM_DT_MAX_S,
    SIM_DT_S,
    SIM_T_END_S,
    STATE_SCALE,
    TIE_BREAK_REL_GAP,
    U_MAX_NM,
    W_MAX_NM,
)
from camt_mpc.sim.design_box import resolve_box
from camt_mpc.sim.driveline_config import DrivelineConfig, check_driveline
from camt_mpc.sim.names import safe_name

MAX_FALLBACK_FRACTION = 0.1
"""Default :attr:`ControllerConfig.max_fallback_fraction`: a run whose MPC kept F(k-1) for lack
of a verified gain at more than 10 % of its samples is reported (warning, exit code 3)."""

OBSERVER_GAINS = ("paper", "design", "explicit")
"""Sources of the observer gains (:attr:`ObserverConfig.gains`)."""

EPS_WORDS = ("design", "none")
"""Words allowed for :attr:`ControllerConfig.eps` besides a number."""

# ----------------------------------------------------------------------------- field checks
def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _is_seq(value: Any) -> bool:
    """A list, tuple or array (not a string or a mapping)."""
    return (not isinstance(value, str | bytes | Mapping) and hasattr(value, "__len__")
            and hasattr(value, "__getitem__"))


def _vector(name: str, value: Any, length: int,
            ranges: tuple[float, float, str] | Sequence[tuple[float, float, str]] | None = None
            ) -> tuple[float, ...]:
    """A sequence of ``length`` finite reals (each within its range ``(lo, hi, unit)``, one
    for all or one per entry), as a tuple of float. A complex or non-finite entry, or a
    numpy array of another shape, is an error naming the entry."""
    shape = getattr(value, "shape", None)
    if (not _is_seq(value) or len(value) != length
            or (shape is not None and tuple(shape) != (length,))):
        raise ConfigError(name, value, f"a list of {length} real numbers")
    if ranges is None:
        per = [(None, None, "")] * length
    elif isinstance(ranges[0], tuple):
        per = list(ranges)
    else:
        per = [ranges] * length
    return tuple(check_real(f"{name}[{k}]", v, lo=lo, hi=hi, unit=unit)
                 for k, (v, (lo, hi, unit)) in enumerate(zip(value, per, strict=True)))


def _int(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or not lo <= value <= hi:
        raise ConfigError(name, value, f"an integer in [{lo}, {hi}]")
    return int(value)


def _bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(name, value, "true or false")
    return value


NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
"""The ASCII subset of the accepted scenario names (:mod:`camt_mpc.sim.names` accepts letters
and digits of any script as well). A name names folders (``results/simulate/<name>``,
``compare/<name>/``), so it can never contain a path separator, ``..``, a NUL byte or a
leading dot."""

OMEGA_W_MAX_RAD_S = 500.0
"""Largest wheel-speed reference (rad/s) of a step."""

SPEED_MAX_MPS = 100.0
"""Largest vehicle speed ``omega_w* r_w`` of a reference (m/s, 360 km/h)."""

MAX_RK4_STEPS = 4_000_000
"""Largest number of RK4 steps ``t_end_s / dt_s`` of a run (about 0.7 GB of trajectory)."""

NOISE_MAX_FRACTION = 0.1
"""``simulation.noise_std`` may be at most this fraction of the largest reference wheel speed
(floor 1 rad/s): more noise than that is no longer a measurement."""

STATE_RANGES = ((-2000.0, 2000.0, "rad/s"), (-500.0, 500.0, "rad/s"), (-1.0, 1.0, "rad"))
"""Plausible ranges of ``[omega_m, omega_w, phi]`` (initial state and, as errors, estimate)."""


def check_name(name: Any, field_name: str = "scenario.name") -> str:
    """``name`` (NFC) if a safe folder name in any script (:func:`names.safe_name`)."""
    return safe_name(name, field_name)


def on_grid(t: float, step: float) -> bool:
    """Whether ``t`` is an integer multiple of ``step`` (relative tolerance 1e-6)."""
    r = t / step
    return abs(r - round(r)) < 1e-6


# ----------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class ReferenceConfig:
    """Wheel-speed reference omega_w*(t).

    Either piecewise-constant ``steps`` (the paper's scenarios; TOML key ``omega_w``), or a
    drive ``cycle`` (an extension): ``omega_w*(t) = speed_scale v(t + cycle_offset_s) / r_w``.

    Attributes
    ----------
    steps : tuple of (float, float)
        ``(t_start_s, omega_w_ref_rad_s)`` pairs; the first starts at 0, times increase and
        lie before ``simulation.t_end_s``; values in (0, 500] rad/s and at most 100 m/s
        (``omega_w* r_w``; both checked by :class:`ScenarioConfig`).
    cycle : str or None
        Name of a shipped drive cycle (:data:`camt_mpc.model.cycles.CYCLES`).
    cycle_offset_s : float
        Where in the cycle the simulation starts (s), in [0, 1e5] and before the cycle's end;
        only with a cycle.
    speed_scale : float
        Factor on the cycle's speeds (-), in (0, 5]; only with a cycle.
    accel_feedforward : bool
        Add the acceleration term to T_m* and phi* (:func:`camt_mpc.model.lpv.steady_state`).
    wheel_radius_m : float
        r_w used to turn speed into wheel speed (the loader takes it from ``[vehicle]``).
    """

    steps: tuple[tuple[float, float], ...] = ((0.0, OMEGA_W_REF_RAD_S),)
    cycle: str | None = None
    cycle_offset_s: float = 0.0
    speed_scale: float = 1.0
    accel_feedforward: bool = True
    wheel_radius_m: float = VehicleParams.r_w

    def __post_init__(self) -> None:
        _set(self, "steps", _steps(self.steps))
        _set(self, "cycle_offset_s", check_real("reference.cycle_offset_s", self.cycle_offset_s,
                                                lo=0.0, hi=1e5, unit="s"))
        _set(self, "speed_scale", check_real("reference.speed_scale", self.speed_scale,
                                             lo=0.0, hi=5.0, lo_open=True))
        _bool("reference.accel_feedforward", self.accel_feedforward)
        lo, hi, unit, _ = VEHICLE_RANGES["r_w"]
        _set(self, "wheel_radius_m", check_real("reference.wheel_radius_m", self.wheel_radius_m,
                                                lo=lo, hi=hi, unit=unit))
        if self.cycle is None:
            for key, default in (("cycle_offset_s", 0.0), ("speed_scale", 1.0),
                                 ("accel_feedforward", True)):
                if getattr(self, key) != default:
                    raise ConfigError(f"reference.{key}", getattr(self, key),
                                      "only with reference.cycle")
            return
        from camt_mpc.model.cycles import CYCLES

        if self.cycle not in CYCLES:
            raise ConfigError("reference.cycle", self.cycle, f"one of {', '.join(CYCLES)}",
                              choices=CYCLES)

    def _cycle(self):
        from camt_mpc.model.cycles import load_cycle

        return _cached_cycle(self.cycle, load_cycle)

    def at(self, t: float) -> float:
        """Reference omega_w* (rad/s) in force at time t (s)."""
        if self.cycle is not None:
            v = self._cycle().speed(t + self.cycle_offset_s)
            return self.speed_scale * v / self.wheel_radius_m
        val = self.steps[0][1]
        for t_k, v in self.steps:
            if t >= t_k - 1e-12:
                val = v
        return val

    def accel_at(self, t: float) -> float:
        """Reference acceleration (rad/s^2) used for feed-forward (0 for steps)."""
        if self.cycle is None or not self.accel_feedforward:
            return 0.0
        a = self._cycle().acceleration(t + self.cycle_offset_s)
        return self.speed_scale * a / self.wheel_radius_m

    @property
    def last_change_s(self) -> float:
        """Time of the last step (0 for a cycle, which changes all the time)."""
        return 0.0 if self.cycle is not None else self.steps[-1][0]

    @property
    def final_value(self) -> float:
        """Last step value (rad/s); for a cycle, the reference at the cycle's end."""
        if self.cycle is not None:
            return self.at(self._cycle().duration_s - self.cycle_offset_s)
        return self.steps[-1][1]

    @property
    def cycle_left_s(self) -> float:
        """Duration (s) of the cycle after the offset (``inf`` for steps)."""
        if self.cycle is None:
            return math.inf
        return self._cycle().duration_s - self.cycle_offset_s


def _steps(raw: Any) -> tuple[tuple[float, float], ...]:
    if not _is_seq(raw) or len(raw) == 0:
        raise ConfigError("reference.omega_w", raw,
                          "a number (rad/s) or a list of [t_start_s, omega_w_rad_s] pairs")
    steps = []
    t_prev = -math.inf
    for k, item in enumerate(raw):
        if not _is_seq(item) or len(item) != 2:
            raise ConfigError(f"reference.omega_w[{k}]", item, "a pair [t_start_s, omega_w]")
        t = check_real(f"reference.omega_w[{k}][0]", item[0], lo=0.0, hi=3600.0, unit="s")
        w = check_real(f"reference.omega_w[{k}][1]", item[1], lo=0.0, hi=OMEGA_W_MAX_RAD_S,
                       unit="rad/s", lo_open=True)
        if k == 0 and t != 0:
            raise ConfigError("reference.omega_w[0][0]", t, "0 (the first step starts at t = 0)")
        if not t > t_prev:
            raise ConfigError(f"reference.omega_w[{k}][0]", t, "strictly increasing times")
        t_prev = t
        steps.append((t, w))
    return tuple(steps)


_CYCLE_CACHE: dict[str, Any] = {}


def _cached_cycle(name: str, loader: Any) -> Any:
    if name not in _CYCLE_CACHE:
        _CYCLE_CACHE[name] = loader(name)
    return _CYCLE_CACHE[name]


@dataclass(frozen=True)
class InitialConfig:
    """Initial conditions.

    Attributes
    ----------
    state : tuple of float
        Absolute plant state ``[omega_m (rad/s), omega_w (rad/s), phi (rad)]`` (note: absolute),
        within ``[+-2000 rad/s, +-500 rad/s, +-1 rad]`` (:data:`STATE_RANGES`).
    estimate : tuple of float
        Initial observer estimate of the *error* state ``xhat(0)``, within the same ranges.
    """

    state: tuple[float, float, float] = INITIAL_STATE
    estimate: tuple[float, float, float] = INITIAL_ESTIMATE

    def __post_init__(self) -> None:
        _set(self, "state", _vector("initial.state", self.state, 3, STATE_RANGES))
        _set(self, "estimate", _vector("initial.estimate", self.estimate, 3, STATE_RANGES))


@dataclass(frozen=True)
class ControllerConfig:
    """Online MPC settings (Theorem 1 + (50)); physical units.

    Attributes
    ----------
    T : float
        Sampling period (s), in [1e-4, 1].
    u_max : float
        Input bound ub on ``u = T_m - T_m*`` (N m), in [0.1, 1e4].
    w_max : float
        Disturbance bound for ``Eb = T E w_max`` (N m), in [1e-3, 1e5].
    L_weight_diag : tuple of float
        Diagonal of the state weight L (Bryson: 1/50^2, 1/5^2, 1/0.01^2), each in [0, 1e12].
    R_weight : float or None
        Input weight R (1/(N m)^2), in [1e-12, 1e12]; ``None`` means Bryson ``1/u_max^2``.
    alpha : float
        Fixed S-procedure multiplier of (16), in (0, 1).
    alpha_retries : int
        On a failed or unverified solve, retry with alpha/2, alpha/4, ... this many times
        (0 to 10), then keep F(k-1) (the documented fallback).
    eps : float or str or None
        Decay rate of (50) (1/s), in [-1000, 0); ``"design"`` takes the offline GEVP value;
        ``None`` (or the string ``"none"``, stored as ``None``) drops (50).
    q_min : float
        Floor ``Q >= q_min I`` in scaled coordinates, in [0, 10].
    state_scale : tuple of float
        State scaling S (rad/s, rad/s, rad), each in [1e-6, 1e6].
    gain_hold : bool
        Shortcut (off by default): keep F(k-1) without solving while
        ``xhat^T Q(k-1)^-1 xhat <= 1``; turns the MPC into a piecewise-constant gain.
    tie_break : float or None
        delta of the tie-break: the applied point is the analytic centre of the points with
        ``gamma <= (1 + delta) gamma_min`` (:mod:`camt_mpc.online.tiebreak`); ``None`` (TOML
        ``"none"``) applies the minimum-gamma point as the solver returns it.
    solver : str
        A name of :data:`camt_mpc.online.solvers.SOLVER_NAMES` (``"ipm"`` by default).
    time_budget_ms : float or None
        Optional per-solve time budget (ms), in (0, 1e6]; exceeding it keeps F(k-1).
    max_fallback_fraction : float
        Health threshold of a run, in [0, 1]: when the MPC kept F(k-1) for lack of a verified
        gain (fallback, NaN guard) at more than this fraction of its samples, the run ends with
        a one-line warning and the command exits with code 3 (``docs/failure-policy.md``).
    """

    T: float = SAMPLING_PERIOD_S
    u_max: float = U_MAX_NM
    w_max: float = W_MAX_NM
    L_weight_diag: tuple[float, ...] = BRYSON_L_DIAG
    R_weight: float | None = None
    alpha: float = ALPHA
    alpha_retries: int = ALPHA_RETRIES
    eps: float | str | None = EPS
    q_min: float = Q_MIN
    state_scale: tuple[float, ...] = STATE_SCALE
    gain_hold: bool = False
    tie_break: float | None = TIE_BREAK_REL_GAP
    solver: str = DEFAULT_SOLVER
    time_budget_ms: float | None = None
    max_fallback_fraction: float = MAX_FALLBACK_FRACTION

    def __post_init__(self) -> None:
        c = "controller"
        _set(self, "T", check_real(f"{c}.T", self.T, lo=1e-4, hi=1.0, unit="s"))
        _set(self, "u_max", check_real(f"{c}.u_max", self.u_max, lo=0.1, hi=1e4, unit="N m"))
        _set(self, "w_max", check_real(f"{c}.w_max", self.w_max, lo=1e-3, hi=1e5, unit="N m"))
        _set(self, "L_weight_diag", _vector(f"{c}.L_weight_diag", self.L_weight_diag, 3,
                                            (0.0, 1e12, "")))
        _set(self, "R_weight", None if self.R_weight is None else check_real(
            f"{c}.R_weight", self.R_weight, lo=1e-12, hi=1e12, unit="1/(N m)^2"))
        alpha = check_real(f"{c}.alpha", self.alpha, lo=0.0, hi=1.0, lo_open=True)
        if not alpha < 1:
            raise ConfigError(f"{c}.alpha", alpha, "a number in (0, 1)")
        _set(self, "alpha", alpha)
        _set(self, "alpha_retries", _int(f"{c}.alpha_retries", self.alpha_retries, 0, 10))
        _set(self, "eps", _eps(self.eps))
        _set(self, "q_min", check_real(f"{c}.q_min", self.q_min, lo=0.0, hi=10.0))
        _set(self, "state_scale", _vector(f"{c}.state_scale", self.state_scale, 3,
                                          (1e-6, 1e6, "")))
        _bool(f"{c}.gain_hold", self.gain_hold)
        tb = self.tie_break
        if isinstance(tb, str) and tb == "none":
            tb = None
        if tb is not None:
            tb = check_real(f"{c}.tie_break", tb, lo=0.0, hi=1.0, lo_open=True)
        _set(self, "tie_break", tb)
        check_solver_name(self.solver, f"{c}.solver")
        _set(self, "time_budget_ms", None if self.time_budget_ms is None else check_real(
            f"{c}.time_budget_ms", self.time_budget_ms, lo=0.0, hi=1e6, unit="ms",
            lo_open=True))
        _set(self, "max_fallback_fraction", check_real(
            f"{c}.max_fallback_fraction", self.max_fallback_fraction, lo=0.0, hi=1.0))


def _eps(eps: Any) -> float | str | None:
    if isinstance(eps, str):
        if eps not in EPS_WORDS:
            raise ConfigError("controller.eps", eps, "a number < 0, \"design\" or \"none\"",
                              choices=EPS_WORDS)
        return None if eps == "none" else eps
    if eps is None:
        return None
    allowed = "a number in [-1000, 0) (1/s), \"design\" or \"none\""
    if isinstance(eps, bool) or not isinstance(eps, int | float):
        raise ConfigError("controller.eps", eps, allowed)
    eps = check_real("controller.eps", eps)
    if not -1000.0 <= eps < 0:
        raise ConfigError("controller.eps", eps, allowed)
    return eps


@dataclass(frozen=True)
class ObserverConfig:
    """Observer (28) settings.

    Attributes
    ----------
    gains : str
        ``"paper"`` (eq. (51), the reproduction default), ``"design"`` (recomputed by Theorem 2)
        or ``"explicit"`` (use ``L``).
    L : tuple of tuple of float or None
        Explicit gains, one 3-vector per vertex, exactly when ``gains = "explicit"``.
    theta_bounds : tuple of float or "auto"
        Box ``[theta_lo, theta_hi]`` (N m s/rad) of the polytope, hi > lo, each in
        [-1e4, 1e4]; the paper's is +-0.58. ``"auto"`` (default): computed from the scenario
        (:mod:`camt_mpc.sim.design_box`, with ``theta_margin`` in [0, 1]);
        ``theta_auto`` records that it was.
    refine_gain : float or None
        For ``gains = "design"``: the second Theorem 2 stage picks the smallest gains with
        ``gamma <= refine_gain * gamma_min`` (in (1, 100]; the minimum-gamma point is
        degenerate, note 6.1); ``None`` (TOML: ``"none"``) keeps the plain minimum-gamma point.

    Explicit gains ``L`` have entries in [-1e7, 1e7].
    """

    gains: str = "paper"
    L: tuple[tuple[float, ...], ...] | None = None
    theta_bounds: tuple[float, float] | str = "auto"
    refine_gain: float | None = OBSERVER_REFINE_GAIN
    theta_margin: float = 0.1
    theta_auto: bool = False

    def __post_init__(self) -> None:
        if self.gains not in OBSERVER_GAINS:
            raise ConfigError("observer.gains", self.gains, "\"paper\", \"design\" or \"explicit\"",
                              choices=OBSERVER_GAINS)
        if self.L is not None:
            if not _is_seq(self.L) or len(self.L) != 2:
                raise ConfigError("observer.L", self.L, "a list of two gain vectors [L_1, L_2]")
            _set(self, "L", tuple(_vector(f"observer.L[{j}]", v, 3, (-1e7, 1e7, ""))
                                  for j, v in enumerate(self.L)))
        if self.gains == "explicit" and self.L is None:
            raise ConfigError("observer.L", None, "gain vectors when observer.gains = \"explicit\"")
        if self.gains != "explicit" and self.L is not None:
            raise ConfigError("observer.gains", self.gains, "\"explicit\" when observer.L is given")
        _set(self, "theta_margin", check_real("observer.theta_margin", self.theta_margin,
                                              lo=0.0, hi=1.0))
        if self.theta_bounds == "auto":
            tb = "auto"
        elif not (tb := _vector("observer.theta_bounds", self.theta_bounds, 2,
                                (-1e4, 1e4, "N m s/rad")))[1] > tb[0]:
            raise ConfigError("observer.theta_bounds", list(tb), "[lo, hi] with hi > lo")
        _set(self, "theta_bounds", tb)
        rg = self.refine_gain
        if rg == "none":
            rg = None
        elif rg is not None:
            rg = check_real("observer.refine_gain", rg, hi=100.0)
            if not rg > 1:
                raise ConfigError("observer.refine_gain", rg, "a number in (1, 100], or \"none\"")
        _set(self, "refine_gain", rg)


@dataclass(frozen=True)
class BaselineConfig:
    """Baseline [4]: ``u = sat(+K x~)`` on the true full state.

    Attributes
    ----------
    K : tuple of float
        Gain (53), entries in [-1e7, 1e7].
    period_s : float
        Sampling period (s) of the baseline, in [0, 1] (and <= ``simulation.t_end_s``); 0 means
        continuous-time feedback.
    u_max : float or None
        Saturation bound (N m), in [0.1, 1e4]; ``None`` uses the controller's u_max.
    """

    K: tuple[float, ...] = PAPER_K
    period_s: float = 0.0
    u_max: float | None = None

    def __post_init__(self) -> None:
        _set(self, "K", _vector("baseline.K", self.K, 3, (-1e7, 1e7, "")))
        _set(self, "period_s", check_real("baseline.period_s", self.period_s, lo=0.0, hi=1.0,
                                          unit="s"))
        _set(self, "u_max", None if self.u_max is None else check_real(
            "baseline.u_max", self.u_max, lo=0.1, hi=1e4, unit="N m"))


@dataclass(frozen=True)
class SimulationConfig:
    """Simulation settings.

    Attributes
    ----------
    t_end_s : float
        Horizon (s), in (0, 3600]; a multiple of T and at most :data:`MAX_RK4_STEPS` steps of
        ``dt_s`` (checked by :class:`ScenarioConfig`).
    dt_s : float
        Fixed RK4 step (s) of the joint plant + observer integration, in [1e-6, 0.002]; must
        divide T and resolve the fastest mode of the loop (checked when the loop is built,
        :mod:`camt_mpc.sim.stepcheck`).
    noise_std : float
        Standard deviation of white measurement noise on y (rad/s), in [0, 10], 0 for none;
        at most :data:`NOISE_MAX_FRACTION` of the largest reference wheel speed.
    seed : int
        Seed of the noise generator (recorded with every result), in [0, 2^32 - 1].
    """

    t_end_s: float = SIM_T_END_S
    dt_s: float = SIM_DT_S
    noise_std: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        _set(self, "t_end_s", check_real("simulation.t_end_s", self.t_end_s, lo=0.0,
                                         hi=3600.0, unit="s", lo_open=True))
        _set(self, "dt_s", check_real("simulation.dt_s", self.dt_s, lo=1e-6, hi=SIM_DT_MAX_S,
                                      unit="s"))
        _set(self, "noise_std", check_real("simulation.noise_std", self.noise_std, lo=0.0,
                                           hi=10.0, unit="rad/s"))
        _set(self, "seed", _int("simulation.seed", self.seed, 0, 2**32 - 1))


_SECTION_TYPES = (("vehicle", VehicleParams), ("road", RoadSchedule),
                  ("reference", ReferenceConfig), ("initial", InitialConfig),
                  ("controller", ControllerConfig), ("observer", ObserverConfig),
                  ("baseline", BaselineConfig), ("simulation", SimulationConfig))


@dataclass(frozen=True)
class ScenarioConfig:
    """A complete, validated scenario.

    Besides the sections' own checks, ``__post_init__`` checks what ties sections together
    (each message names both fields): ``simulation.dt_s`` divides ``controller.T``;
    ``simulation.t_end_s`` and the reference steps are multiples of T; every reference step
    lies before ``t_end_s`` (a later one would never act, and the settling time is measured
    from it); a reference speed ``omega_w* r_w`` is at most 100 m/s; the horizon fits in what
    is left of a drive cycle (and the offset lies before its end); the run has at most
    :data:`MAX_RK4_STEPS` steps; a sampled baseline's period is a multiple of ``dt_s`` and at
    most ``t_end_s``; the noise is at most :data:`NOISE_MAX_FRACTION` of the largest reference
    wheel speed; a cycle's wheel radius is the vehicle's. ``name`` is a safe slug
    (:data:`NAME_PATTERN`); ``description`` a string of at most 2000 characters. A road
    segment may start after ``t_end_s`` (it is then not used: short runs of a shipped scenario
    need no edit).
    """

    name: str = "custom"
    description: str = ""
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    road: RoadSchedule = field(default_factory=RoadSchedule.constant)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    plant: VehicleParams | None = None
    transmission: Any = None
    """A :class:`camt_mpc.sim.transmission.TransmissionConfig` (multi-speed), or None."""
    driveline: DrivelineConfig = field(default_factory=DrivelineConfig)  # docs/driveline.md

    def __post_init__(self) -> None:
        _set(self, "name", check_name(self.name))
        if self.observer.theta_bounds == "auto":    # computed from the scenario (design_box)
            _set(self, "observer", resolve_box(self).observer)
        if not isinstance(self.description, str) or len(self.description) > 2000:
            raise ConfigError("scenario.description", self.description,
                              "a string of at most 2000 characters")
        for name, cls in _SECTION_TYPES:
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(name, getattr(self, name), f"a {cls.__name__}")
        if self.plant is not None and not isinstance(self.plant, VehicleParams):
            raise ConfigError("plant", self.plant, "a VehicleParams or None")
        self._check_grids()
        self._check_reference()
        self._check_noise()
        check_driveline(self)

    def _check_grids(self) -> None:
        T, sim, ref = self.controller.T, self.simulation, self.reference
        if not on_grid(T, sim.dt_s):
            raise ConfigError("simulation.dt_s", sim.dt_s,
                              f"a divisor of the sampling period controller.T = {T} s")
        if not on_grid(sim.t_end_s, T):
            raise ConfigError("simulation.t_end_s", sim.t_end_s,
                              f"a multiple of controller.T = {T} s")
        if sim.t_end_s / sim.dt_s > MAX_RK4_STEPS + 0.5:
            raise ConfigError("simulation.t_end_s", sim.t_end_s,
                              f"<= {MAX_RK4_STEPS * sim.dt_s:g} s with simulation.dt_s = "
                              f"{sim.dt_s:g} s (at most {MAX_RK4_STEPS:.0e} RK4 steps per run)")
        if ref.cycle is not None:
            left = ref.cycle_left_s
            if left <= 0:
                raise ConfigError("reference.cycle_offset_s", ref.cycle_offset_s,
                                  f"< {ref.cycle_offset_s + left:g} s (the duration of cycle "
                                  f"{ref.cycle})")
            if sim.t_end_s > left + 1e-9:
                raise ConfigError("simulation.t_end_s", sim.t_end_s,
                                  f"<= {left:g} s (what is left of cycle {ref.cycle} after the "
                                  f"offset)")
            if not math.isclose(ref.wheel_radius_m, self.vehicle.r_w):
                raise ConfigError("reference.wheel_radius_m", ref.wheel_radius_m,
                                  f"the vehicle's r_w = {self.vehicle.r_w} m")
        else:
            for k, (t, _) in enumerate(ref.steps):
                if not on_grid(t, T):
                    raise ConfigError(f"reference.omega_w[{k}][0]", t,
                                      f"a multiple of the sampling period controller.T = {T} s")
                if not t < sim.t_end_s - 1e-9:
                    raise ConfigError(f"reference.omega_w[{k}][0]", t,
                                      f"a step time < simulation.t_end_s = {sim.t_end_s:g} s "
                                      "(a step at or after the end of the run never acts; "
                                      "shorten the steps or lengthen the run)")
        per = self.baseline.period_s
        if per > 0 and not on_grid(per, sim.dt_s):
            raise ConfigError("baseline.period_s", per,
                              f"0 (continuous) or a multiple of simulation.dt_s = {sim.dt_s} s")
        if per > sim.t_end_s:
            raise ConfigError("baseline.period_s", per,
                              f"<= simulation.t_end_s = {sim.t_end_s:g} s (0: continuous)")

    def _check_reference(self) -> None:
        """Reference speeds ``omega_w* r_w`` at most :data:`SPEED_MAX_MPS`."""
        ref, r_w = self.reference, self.vehicle.r_w
        w_max = SPEED_MAX_MPS / r_w
        if ref.cycle is None:
            for k, (_, w) in enumerate(ref.steps):
                if w > w_max:
                    raise ConfigError(f"reference.omega_w[{k}][1]", w,
                                      f"<= {w_max:.4g} rad/s ({SPEED_MAX_MPS:g} m/s with "
                                      f"vehicle.r_w = {r_w:g} m)")
        elif self.max_reference_rad_s() > w_max:
            raise ConfigError("reference.speed_scale", ref.speed_scale,
                              f"a scale keeping the cycle's speed <= {SPEED_MAX_MPS:g} m/s")

    def max_reference_rad_s(self) -> float:
        """Largest reference wheel speed (rad/s) over the run."""
        ref, t_end = self.reference, self.simulation.t_end_s
        if ref.cycle is None:
            return max(w for t, w in ref.steps if t < t_end + 1e-9)
        cyc = ref._cycle()
        t0 = ref.cycle_offset_s
        inside = [v for t, v in zip(cyc.time_s, cyc.speed_mps, strict=True)
                  if t0 - 1e-9 <= t <= t0 + t_end + 1e-9]
        v = max([*inside, cyc.speed(t0), cyc.speed(t0 + t_end)])
        return ref.speed_scale * float(v) / ref.wheel_radius_m

    def _check_noise(self) -> None:
        noise = self.simulation.noise_std
        if noise == 0:
            return
        bound = NOISE_MAX_FRACTION * max(self.max_reference_rad_s(), 10.0)
        if noise > bound:
            raise ConfigError("simulation.noise_std", noise,
                              f"<= {bound:.3g} rad/s ({NOISE_MAX_FRACTION:g} x the largest "
                              "reference wheel speed of reference.omega_w, floor 1 rad/s)")

    @property
    def true_vehicle(self) -> VehicleParams:
        """The simulated vehicle: ``plant`` when given (model mismatch), else ``vehicle``."""
        return self.plant if self.plant is not None else self.vehicle

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved configuration as plain data (JSON/TOML-able)."""
        out = {
            "scenario": {"name": self.name, "description": self.description},
            "vehicle": self.vehicle.to_dict(),
            "road": self.road.to_list(),
            "reference": _reference_dict(self.reference),
            "initial": {k: list(v) for k, v in asdict(self.initial).items()},
            "controller": _plain(asdict(self.controller)),
            "observer": _plain(asdict(self.observer)),
            "baseline": _plain(asdict(self.baseline)),
            "simulation": asdict(self.simulation),
        }
        if self.plant is not None:
            out["plant"] = self.plant.to_dict()
        if self.transmission is not None:   # the ratios where the TOML has them: [vehicle]
            out["transmission"] = self.transmission.to_dict()
            out["vehicle"]["gear_ratios"] = out["transmission"].pop("gear_ratios")
        if self.driveline.active:
            out["driveline"] = self.driveline.to_dict()
        return out


def _reference_dict(r: ReferenceConfig) -> dict[str, Any]:
    if r.cycle is None:
        return {"omega_w": [list(s) for s in r.steps]}
    return {"cycle": r.cycle, "cycle_offset_s": r.cycle_offset_s, "speed_scale": r.speed_scale,
            "accel_feedforward": r.accel_feedforward, "wheel_radius_m": r.wheel_radius_m}


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}
