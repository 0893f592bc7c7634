"""Scenario configuration: TOML files -> validated dataclasses (the do-mpc "settings" style).

A scenario file has the sections ``[scenario]``, ``[vehicle]`` (fields of
:class:`~camt_mpc.model.params.VehicleParams`: the nominal vehicle the design uses), an optional
``[plant]`` (the same fields, overriding ``[vehicle]`` for the simulated plant only: model
mismatch), ``[[road]]`` (piecewise-constant
:class:`~camt_mpc.model.params.RoadConditions` with ``t_start_s``), ``[reference]``, ``[initial]``,
``[controller]``, ``[observer]``, ``[baseline]`` and ``[simulation]``. Every key is optional
(the defaults are the paper's values and the errata note's recommendations); unknown keys are
errors. ``[scenario] base = "scenario1"`` starts from a shipped scenario and overrides it
(tables key by key; ``[reference]`` and the ``[[road]]`` list are replaced as a whole).

Shipped scenarios live in ``camt_mpc/data/scenarios``: ``scenario1`` (cruise at 18 rad/s),
``scenario2`` (step 18 -> 25 rad/s at t = 2 s) and ``udds`` (first 300 s of the UDDS drive
cycle, an extension).
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import RoadSchedule, VehicleParams, check_keys, check_real
from camt_mpc.paper import (
    ALPHA,
    BRYSON_L_DIAG,
    EPS,
    PAPER_K,
    Q_MIN,
    SAMPLING_PERIOD_S,
    STATE_SCALE,
    THETA_BOX,
    U_MAX_NM,
    W_MAX_NM,
)

SHIPPED_SCENARIOS = ("scenario1", "scenario2", "udds")



@dataclass(frozen=True)
class ReferenceConfig:
    """Wheel-speed reference omega_w*(t).

    Either piecewise-constant ``steps`` (the paper's scenarios), or a drive ``cycle`` (an
    extension): ``omega_w*(t) = speed_scale v(t + cycle_offset_s) / r_w``.

    Attributes
    ----------
    steps : tuple of (float, float)
        ``(t_start_s, omega_w_ref_rad_s)`` pairs.
    cycle : str or None
        Name of a shipped drive cycle (:data:`camt_mpc.model.cycles.CYCLES`).
    cycle_offset_s : float
        Where in the cycle the simulation starts (s).
    speed_scale : float
        Factor on the cycle's speeds (-).
    accel_feedforward : bool
        Add the acceleration term to T_m* and phi* (:func:`camt_mpc.model.lpv.steady_state`).
    wheel_radius_m : float
        r_w used to turn speed into wheel speed (taken from ``[vehicle]``).
    """

    steps: tuple[tuple[float, float], ...] = ((0.0, 18.0),)
    cycle: str | None = None
    cycle_offset_s: float = 0.0
    speed_scale: float = 1.0
    accel_feedforward: bool = True
    wheel_radius_m: float = 0.281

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
        Absolute plant state ``[omega_m (rad/s), omega_w (rad/s), phi (rad)]`` (note: absolute).
    estimate : tuple of float
        Initial observer estimate of the *error* state ``xhat(0)``.
    """

    state: tuple[float, float, float] = (200.0, 13.0, 0.0)
    estimate: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ControllerConfig:
    """Online MPC settings (Theorem 1 + (50)); physical units.

    Attributes
    ----------
    T : float
        Sampling period (s).
    u_max : float
        Input bound ub on ``u = T_m - T_m*`` (N m).
    w_max : float
        Disturbance bound for ``Eb = T E w_max`` (N m).
    L_weight_diag : tuple of float
        Diagonal of the state weight L (Bryson: 1/50^2, 1/5^2, 1/0.01^2).
    R_weight : float or None
        Input weight R; ``None`` means Bryson ``1/u_max^2``.
    alpha : float
        Fixed S-procedure multiplier of (16), in (0, 1).
    alpha_retries : int
        On a failed or unverified solve, retry with alpha/2, alpha/4, ... this many times,
        then keep F(k-1) (the documented fallback).
    eps : float or str or None
        Decay rate of (50) (1/s, < 0); ``"design"`` takes the offline GEVP value; ``None`` (or
        the string ``"none"``) drops (50).
    q_min : float
        Floor ``Q >= q_min I`` in scaled coordinates.
    state_scale : tuple of float
        State scaling S.
    gain_hold : bool
        Keep F(k-1) without solving while ``xhat^T Q(k-1)^-1 xhat <= 1``.
    solver : str
        ``"ipm"`` (tailored, default), ``"reference"`` (CVXPY + Clarabel) or ``"clarabel"``.
    time_budget_ms : float or None
        Optional per-solve time budget; exceeding it keeps F(k-1).
    """

    T: float = SAMPLING_PERIOD_S
    u_max: float = U_MAX_NM
    w_max: float = W_MAX_NM
    L_weight_diag: tuple[float, ...] = BRYSON_L_DIAG
    R_weight: float | None = None
    alpha: float = ALPHA
    alpha_retries: int = 2
    eps: float | str | None = EPS
    q_min: float = Q_MIN
    state_scale: tuple[float, ...] = STATE_SCALE
    gain_hold: bool = True
    solver: str = "ipm"
    time_budget_ms: float | None = None


@dataclass(frozen=True)
class ObserverConfig:
    """Observer (28) settings.

    Attributes
    ----------
    gains : str
        ``"paper"`` (eq. (51), the reproduction default), ``"design"`` (recomputed by Theorem 2)
        or ``"explicit"`` (use ``L``).
    L : tuple of tuple of float or None
        Explicit gains, one per vertex, when ``gains = "explicit"``.
    theta_bounds : tuple of float
        Box ``[theta_lo, theta_hi]`` (N m s/rad) of the polytope; the paper's is +-0.58.
    refine_gain : float or None
        For ``gains = "design"``: the second Theorem 2 stage picks the smallest gains with
        ``gamma <= refine_gain * gamma_min`` (the minimum-gamma point is degenerate, note 6.1);
        ``None`` (TOML: ``"none"``) keeps the plain minimum-gamma point.
    """

    gains: str = "paper"
    L: tuple[tuple[float, ...], ...] | None = None
    theta_bounds: tuple[float, float] = THETA_BOX
    refine_gain: float | None = 1.1


@dataclass(frozen=True)
class BaselineConfig:
    """Baseline [4]: ``u = sat(+K x~)`` on the true full state.

    Attributes
    ----------
    K : tuple of float
        Gain (53).
    period_s : float
        Sampling period (s) of the baseline; 0 means continuous-time feedback.
    u_max : float or None
        Saturation bound (N m); ``None`` uses the controller's u_max.
    """

    K: tuple[float, ...] = PAPER_K
    period_s: float = 0.0
    u_max: float | None = None


@dataclass(frozen=True)
class SimulationConfig:
    """Simulation settings.

    Attributes
    ----------
    t_end_s : float
        Horizon (s).
    dt_s : float
        Fixed RK4 step (s) of the joint plant + observer integration; must divide T.
    noise_std : float
        Standard deviation of white measurement noise on y (rad/s), 0 for none.
    seed : int
        Seed of the noise generator (recorded with every result).
    """

    t_end_s: float = 5.0
    dt_s: float = 0.001
    noise_std: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class ScenarioConfig:
    """A complete, validated scenario."""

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

    @property
    def true_vehicle(self) -> VehicleParams:
        """The simulated vehicle: ``plant`` when given (model mismatch), else ``vehicle``."""
        return self.plant if self.plant is not None else self.vehicle

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved configuration as plain data (JSON/TOML-able)."""
        out = self._to_dict()
        if self.plant is not None:
            out["plant"] = self.plant.to_dict()
        return out

    def _to_dict(self) -> dict[str, Any]:
        return {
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


SECTIONS = ("scenario", "vehicle", "plant", "road", "reference", "initial", "controller",
            "observer", "baseline", "simulation")


def shipped_path(name: str) -> Path:
    """Path of a shipped scenario file (``scenario1`` or ``scenario2``)."""
    if name not in SHIPPED_SCENARIOS:
        raise ConfigError("scenario", name, f"one of {', '.join(SHIPPED_SCENARIOS)}")
    return Path(str(resources.files("camt_mpc") / "data" / "scenarios" / f"{name}.toml"))


def load_scenario(source: str | Path) -> ScenarioConfig:
    """Load a scenario by shipped name (``"scenario1"``) or from a TOML file path."""
    if isinstance(source, str) and source in SHIPPED_SCENARIOS:
        path = shipped_path(source)
    else:
        path = Path(source)
        if not path.exists() and path.suffix != ".toml":
            raise ConfigError("scenario", str(source), "neither a file nor a shipped scenario; "
                              f"shipped: {', '.join(SHIPPED_SCENARIOS)}",
                              choices=SHIPPED_SCENARIOS)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError("scenario file", str(path), f"a readable TOML file ({err.strerror})")\
            from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("scenario file", str(path), f"valid TOML ({err})") from None
    return scenario_from_dict(data)


def scenario_from_dict(data: Mapping[str, Any], _depth: int = 0) -> ScenarioConfig:
    """Validate a scenario mapping (parsed TOML) and build a :class:`ScenarioConfig`."""
    check_keys("scenario file", data, SECTIONS)
    head = data.get("scenario", {})
    check_keys("scenario", head, ("name", "description", "base"))
    if "base" in head:
        if _depth > 0:
            raise ConfigError("scenario.base", head["base"], "a shipped scenario (no chains)")
        base_name = head["base"]
        if base_name not in ("scenario1", "scenario2"):
            raise ConfigError("scenario.base", base_name, "scenario1 or scenario2")
        base = tomllib.loads(shipped_path(base_name).read_text(encoding="utf-8"))
        merged = _deep_merge(base, {k: v for k, v in data.items()})
        merged["scenario"] = {k: v for k, v in merged.get("scenario", {}).items() if k != "base"}
        merged["scenario"].setdefault("name", f"{base_name}-custom")
        return scenario_from_dict(merged, _depth + 1)

    name = head.get("name", "custom")
    if not isinstance(name, str) or not name or "/" in name:
        raise ConfigError("scenario.name", name, "a non-empty string without '/'")
    desc = head.get("description", "")
    if not isinstance(desc, str):
        raise ConfigError("scenario.description", desc, "a string")
    vehicle = VehicleParams.from_dict(data.get("vehicle", {}), "vehicle")
    plant = None
    if "plant" in data:
        check_keys("plant", data["plant"], [f.name for f in fields(VehicleParams)])
        plant = VehicleParams.from_dict({**vehicle.to_dict(), **data["plant"]}, "plant")
    road = (RoadSchedule.from_list(data["road"], "road") if "road" in data
            else RoadSchedule.constant())
    ref = _reference(data.get("reference", {}), vehicle.r_w)
    ini = _initial(data.get("initial", {}))
    ctrl = _controller(data.get("controller", {}))
    obs = _observer(data.get("observer", {}))
    base = _baseline(data.get("baseline", {}))
    sim = _simulation(data.get("simulation", {}), ctrl.T)
    if ref.cycle is not None:
        from camt_mpc.model.cycles import load_cycle

        left = load_cycle(ref.cycle).duration_s - ref.cycle_offset_s
        if sim.t_end_s > left + 1e-9:
            raise ConfigError("simulation.t_end_s", sim.t_end_s,
                              f"<= {left:g} s (what is left of cycle {ref.cycle} after the "
                              f"offset)")
    for k, (t, _) in enumerate(ref.steps):
        if not _on_grid(t, ctrl.T):
            raise ConfigError(f"reference.omega_w[{k}][0]", t,
                              f"a multiple of the sampling period T = {ctrl.T} s")
    if base.period_s > 0 and not _on_grid(base.period_s, sim.dt_s):
        raise ConfigError("baseline.period_s", base.period_s,
                          f"0 (continuous) or a multiple of simulation.dt_s = {sim.dt_s} s")
    return ScenarioConfig(name, desc, vehicle, road, ref, ini, ctrl, obs, base, sim, plant)


# ----------------------------------------------------------------------------- sections
def _reference(d: Mapping[str, Any], r_w: float) -> ReferenceConfig:
    check_keys("reference", d, ("omega_w", "cycle", "cycle_offset_s", "speed_scale",
                                "accel_feedforward"))
    if "cycle" in d:
        from camt_mpc.model.cycles import CYCLES

        if "omega_w" in d:
            raise ConfigError("reference.omega_w", d["omega_w"],
                              "absent when reference.cycle is given (one or the other)")
        if d["cycle"] not in CYCLES:
            raise ConfigError("reference.cycle", d["cycle"], f"one of {', '.join(CYCLES)}",
                              choices=CYCLES)
        off = check_real("reference.cycle_offset_s", d.get("cycle_offset_s", 0.0),
                         nonnegative=True)
        scale = check_real("reference.speed_scale", d.get("speed_scale", 1.0), positive=True)
        ff = d.get("accel_feedforward", True)
        if not isinstance(ff, bool):
            raise ConfigError("reference.accel_feedforward", ff, "true or false")
        return ReferenceConfig(cycle=d["cycle"], cycle_offset_s=off, speed_scale=scale,
                               accel_feedforward=ff, wheel_radius_m=r_w)
    for key in ("cycle_offset_s", "speed_scale", "accel_feedforward"):
        if key in d:
            raise ConfigError(f"reference.{key}", d[key], "only with reference.cycle")
    raw = d.get("omega_w", [[0.0, 18.0]])
    if isinstance(raw, int | float) and not isinstance(raw, bool):
        raw = [[0.0, raw]]
    if not isinstance(raw, list) or not raw:
        raise ConfigError("reference.omega_w", raw,
                          "a number (rad/s) or a list of [t_start_s, omega_w_rad_s] pairs")
    steps = []
    t_prev = -math.inf
    for k, item in enumerate(raw):
        if not isinstance(item, list) or len(item) != 2:
            raise ConfigError(f"reference.omega_w[{k}]", item, "a pair [t_start_s, omega_w]")
        t = check_real(f"reference.omega_w[{k}][0]", item[0], nonnegative=True)
        w = check_real(f"reference.omega_w[{k}][1]", item[1], positive=True)
        if k == 0 and t != 0:
            raise ConfigError("reference.omega_w[0][0]", t, "0 (the first step starts at t = 0)")
        if not t > t_prev:
            raise ConfigError(f"reference.omega_w[{k}][0]", t, "strictly increasing times")
        t_prev = t
        steps.append((t, w))
    return ReferenceConfig(tuple(steps), wheel_radius_m=r_w)


def _initial(d: Mapping[str, Any]) -> InitialConfig:
    check_keys("initial", d, ("state", "estimate"))
    out = {}
    for key, default in (("state", InitialConfig.state), ("estimate", InitialConfig.estimate)):
        out[key] = _vector(f"initial.{key}", d.get(key, list(default)), 3)
    return InitialConfig(**out)


def _controller(d: Mapping[str, Any]) -> ControllerConfig:
    names = [f.name for f in fields(ControllerConfig)]
    check_keys("controller", d, names)
    c = ControllerConfig()
    kw: dict[str, Any] = {}
    kw["T"] = check_real("controller.T", d.get("T", c.T), positive=True, hi=1.0)
    kw["u_max"] = check_real("controller.u_max", d.get("u_max", c.u_max), positive=True)
    kw["w_max"] = check_real("controller.w_max", d.get("w_max", c.w_max), positive=True)
    Ld = _vector("controller.L_weight_diag", d.get("L_weight_diag", list(c.L_weight_diag)), 3)
    if any(v < 0 for v in Ld):
        raise ConfigError("controller.L_weight_diag", list(Ld), "three numbers >= 0")
    kw["L_weight_diag"] = Ld
    r = d.get("R_weight", None)
    kw["R_weight"] = None if r is None else check_real("controller.R_weight", r, positive=True)
    kw["alpha"] = check_real("controller.alpha", d.get("alpha", c.alpha), positive=True)
    if not kw["alpha"] < 1:
        raise ConfigError("controller.alpha", kw["alpha"], "a number in (0, 1)")
    kw["alpha_retries"] = _int("controller.alpha_retries", d.get("alpha_retries", c.alpha_retries),
                               0, 10)
    eps = d.get("eps", c.eps)
    if isinstance(eps, str):
        if eps not in ("design", "none"):
            raise ConfigError("controller.eps", eps, "a number < 0, \"design\" or \"none\"")
        eps = None if eps == "none" else eps
    elif eps is not None:
        eps = check_real("controller.eps", eps)
        if not eps < 0:
            raise ConfigError("controller.eps", eps, "a number < 0 (1/s), \"design\" or \"none\"")
    kw["eps"] = eps
    kw["q_min"] = check_real("controller.q_min", d.get("q_min", c.q_min), nonnegative=True)
    sc = _vector("controller.state_scale", d.get("state_scale", list(c.state_scale)), 3)
    if any(not v > 0 for v in sc):
        raise ConfigError("controller.state_scale", list(sc), "three numbers > 0")
    kw["state_scale"] = sc
    gh = d.get("gain_hold", c.gain_hold)
    if not isinstance(gh, bool):
        raise ConfigError("controller.gain_hold", gh, "true or false")
    kw["gain_hold"] = gh
    solver = d.get("solver", c.solver)
    if solver not in ("ipm", "reference", "clarabel"):
        raise ConfigError("controller.solver", solver, "\"ipm\", \"reference\" or \"clarabel\"",
                          choices=("ipm", "reference", "clarabel"))
    kw["solver"] = solver
    tb = d.get("time_budget_ms", None)
    kw["time_budget_ms"] = None if tb is None else check_real("controller.time_budget_ms", tb,
                                                              positive=True)
    return ControllerConfig(**kw)


def _observer(d: Mapping[str, Any]) -> ObserverConfig:
    check_keys("observer", d, ("gains", "L", "theta_bounds", "refine_gain"))
    gains = d.get("gains", "paper")
    if gains not in ("paper", "design", "explicit"):
        raise ConfigError("observer.gains", gains, "\"paper\", \"design\" or \"explicit\"")
    L = None
    if "L" in d:
        raw = d["L"]
        if not isinstance(raw, list) or len(raw) != 2:
            raise ConfigError("observer.L", raw, "a list of two gain vectors [L_1, L_2]")
        L = tuple(_vector(f"observer.L[{j}]", v, 3) for j, v in enumerate(raw))
    if gains == "explicit" and L is None:
        raise ConfigError("observer.L", None, "gain vectors when observer.gains = \"explicit\"")
    if gains != "explicit" and L is not None:
        raise ConfigError("observer.gains", gains, "\"explicit\" when observer.L is given")
    tb = _vector("observer.theta_bounds", d.get("theta_bounds", list(THETA_BOX)), 2)
    if not tb[1] > tb[0]:
        raise ConfigError("observer.theta_bounds", list(tb), "[lo, hi] with hi > lo")
    rg = d.get("refine_gain", ObserverConfig.refine_gain)
    if rg == "none":
        rg = None
    elif rg is not None:
        rg = check_real("observer.refine_gain", rg)
        if not rg > 1:
            raise ConfigError("observer.refine_gain", rg, "a number > 1, or \"none\"")
    return ObserverConfig(gains, L, (tb[0], tb[1]), rg)


def _baseline(d: Mapping[str, Any]) -> BaselineConfig:
    check_keys("baseline", d, ("K", "period_s", "u_max"))
    K = _vector("baseline.K", d.get("K", list(PAPER_K)), 3)
    per = check_real("baseline.period_s", d.get("period_s", 0.0), nonnegative=True)
    um = d.get("u_max", None)
    um = None if um is None else check_real("baseline.u_max", um, positive=True)
    return BaselineConfig(K, per, um)


def _simulation(d: Mapping[str, Any], T: float) -> SimulationConfig:
    check_keys("simulation", d, ("t_end_s", "dt_s", "noise_std", "seed"))
    s = SimulationConfig()
    t_end = check_real("simulation.t_end_s", d.get("t_end_s", s.t_end_s), positive=True, hi=3600)
    dt = check_real("simulation.dt_s", d.get("dt_s", s.dt_s), positive=True)
    if dt > 0.002:
        raise ConfigError("simulation.dt_s", dt, "a step <= 0.002 s (observer poles ~ -480 1/s)")
    if not _on_grid(T, dt):
        raise ConfigError("simulation.dt_s", dt, f"a divisor of the sampling period T = {T} s")
    if not _on_grid(t_end, T):
        raise ConfigError("simulation.t_end_s", t_end, f"a multiple of T = {T} s")
    noise = check_real("simulation.noise_std", d.get("noise_std", 0.0), nonnegative=True)
    seed = _int("simulation.seed", d.get("seed", 0), 0, 2**32 - 1)
    return SimulationConfig(t_end, dt, noise, seed)


# ----------------------------------------------------------------------------- helpers
def _vector(name: str, value: Any, length: int) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != length:
        raise ConfigError(name, value, f"a list of {length} numbers")
    return tuple(check_real(f"{name}[{k}]", v) for k, v in enumerate(value))


def _int(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ConfigError(name, value, f"an integer in [{lo}, {hi}]")
    return int(value)


def _on_grid(t: float, step: float) -> bool:
    r = t / step
    return abs(r - round(r)) < 1e-6


_REPLACED_WHOLE = ("reference",)
"""Tables an override replaces as a whole (a step list and a cycle exclude each other)."""


def _deep_merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict) and k not in _REPLACED_WHOLE:
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _reference_dict(r: ReferenceConfig) -> dict[str, Any]:
    if r.cycle is None:
        return {"omega_w": [list(s) for s in r.steps]}
    return {"cycle": r.cycle, "cycle_offset_s": r.cycle_offset_s, "speed_scale": r.speed_scale,
            "accel_feedforward": r.accel_feedforward, "wheel_radius_m": r.wheel_radius_m}


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}
