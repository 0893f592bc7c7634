"""Vehicle and road parameters of the CAMT drivetrain (Table 1 of the paper), validated.

:class:`VehicleParams` holds the constant powertrain data; :class:`RoadConditions` the
aerodynamic and road values that may change in time; :class:`RoadSchedule` a piecewise-constant
sequence of them (the paper switches the aerodynamic values at t = 1 s, eq. (52)).

Every constructor validates its fields and raises :class:`camt_mpc.errors.ConfigError` naming the
field, the value and what is allowed.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError

Range = tuple[float, float, str, bool]
"""A plausible range ``(lo, hi, unit, lo_open)`` of a physical field."""

ROAD_RANGES: dict[str, Range] = {
    "rho_air": (0.5, 2.0, "kg/m^3", False),
    "C_d": (0.05, 2.0, "", False),
    "A_f": (0.3, 20.0, "m^2", False),
    "C_r": (0.0, 0.1, "", False),
    "grade_rad": (-0.6, 0.6, "rad", False),
}
"""Plausible range of every :class:`RoadConditions` field (checked when it is built)."""

VEHICLE_RANGES: dict[str, Range] = {
    "J_m": (1e-4, 10.0, "kg m^2", False),
    "J_g": (1e-4, 100.0, "kg m^2", False),
    "J_w": (0.01, 1000.0, "kg m^2", False),
    "c_m": (0.0, 10.0, "N m s/rad", False),
    "c_f": (0.01, 1e5, "N m s/rad", False),
    "k_f": (100.0, 1e7, "N m/rad", False),
    "i_g": (0.2, 20.0, "", False),
    "i_o": (0.5, 20.0, "", False),
    "m_v": (100.0, 60000.0, "kg", False),
    "r_w": (0.1, 1.5, "m", False),
    "g": (9.0, 10.5, "m/s^2", False),
}
"""Plausible range of every :class:`VehicleParams` field (checked when it is built): from a
light vehicle to a heavy truck. Values outside are refused at load time (a mass of 1e308 or
1e-300 is a typo, and the design and the integration would fail on it later, less clearly)."""


def check_real(field: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
               lo: float | None = None, hi: float | None = None, unit: str = "",
               lo_open: bool = False) -> float:
    """Validate one real scalar and return it as ``float``.

    Parameters
    ----------
    field : str
        Dotted field name used in the error message.
    value : object
        Candidate value: a Python or numpy real number. ``bool``, complex numbers, strings and
        integers too large for a float are rejected.
    positive, nonnegative : bool
        Require ``value > 0`` / ``value >= 0``.
    lo, hi : float, optional
        Bounds of the plausible range (inclusive; ``lo`` exclusive with ``lo_open``); the
        message states the whole range ``[lo, hi]`` with ``unit``.
    unit : str
        Unit shown in the message.
    lo_open : bool
        ``lo`` itself is not allowed.

    Raises
    ------
    ConfigError
        If the value is not a finite real number satisfying the requirements.
    """
    rng = _range_text(lo, hi, unit, lo_open, positive, nonnegative)
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        cplx = isinstance(value, numbers.Complex) and not isinstance(value, numbers.Real)
        what = "a real number, not a complex one" if cplx else "a real number"   # not bools
        raise ConfigError(field, value, what + (f" {rng}" if rng else ""))
    try:
        v = float(value)
    except (OverflowError, ValueError, TypeError):
        v = math.inf
    if not math.isfinite(v):
        raise ConfigError(field, value, "a finite real number" + (f" {rng}" if rng else ""))
    bad = ((positive and not v > 0) or (nonnegative and not v >= 0)
           or (lo is not None and (v <= lo if lo_open else v < lo))
           or (hi is not None and v > hi))
    if bad:
        raise ConfigError(field, value, f"a number {rng}")
    return v


def _range_text(lo: float | None, hi: float | None, unit: str, lo_open: bool, positive: bool,
                nonnegative: bool) -> str:
    """``"in [lo, hi] unit"``, ``"> 0"``... (the allowed part of a range message)."""
    u = f" {unit}" if unit else ""
    if lo is None and (positive or nonnegative):
        lo, lo_open = 0.0, positive
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]{u}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}{u}"
    if hi is not None:
        return f"<= {hi:g}{u}"
    return ""


def check_keys(section: str, data: Mapping[str, Any], allowed: Sequence[str]) -> None:
    """Raise :class:`ConfigError` for the first key of ``data`` not in ``allowed``.

    The error's value is the unknown key, so the message suggests the closest allowed key
    ("did you mean ...?").
    """
    if not isinstance(data, Mapping):
        raise ConfigError(section, data, "a table (mapping)")
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{section}.{key}", key,
                              f"a known key; allowed keys are {', '.join(allowed)}",
                              choices=list(allowed))


@dataclass(frozen=True)
class RoadConditions:
    """Aerodynamic and road values acting on the vehicle, eq. (3).

    Attributes
    ----------
    rho_air : float
        Air density (kg/m^3), in [0.5, 2.0].
    C_d : float
        Aerodynamic drag coefficient (-), in [0.05, 2.0].
    A_f : float
        Frontal area (m^2), in [0.3, 20].
    C_r : float
        Rolling-resistance coefficient (-), in [0, 0.1].
    grade_rad : float
        Road grade angle alpha (rad), in [-0.6, 0.6] (about +-34 degrees); positive uphill.

    The ranges are :data:`ROAD_RANGES`.
    """

    rho_air: float = 1.2
    C_d: float = 0.3
    A_f: float = 2.7
    C_r: float = 0.015
    grade_rad: float = 0.0

    def __post_init__(self) -> None:
        _validate(self, "road", ROAD_RANGES)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], section: str = "road") -> RoadConditions:
        """Build from a mapping (e.g. a TOML table); unknown keys are errors."""
        return _from_dict(cls, data, section)


@dataclass(frozen=True)
class VehicleParams:
    """Constant powertrain parameters, Table 1 of the paper (defaults from Table 1).

    Attributes
    ----------
    J_m : float
        Motor inertia (kg m^2), in [1e-4, 10].
    J_g : float
        Gearbox inertia (kg m^2), referred to the gearbox input, in [1e-4, 100].
    J_w : float
        Wheel inertia (kg m^2), in [0.01, 1000].
    c_m : float
        Motor viscous damping (N m s/rad), in [0, 10].
    c_f : float
        Drive-shaft damping (N m s/rad), in [0.01, 1e5].
    k_f : float
        Drive-shaft torsional stiffness (N m/rad; Table 1 prints N m s/rad, a typo), in
        [100, 1e7].
    i_g : float
        Gear ratio (-), in [0.2, 20].
    i_o : float
        Final-drive ratio (-), in [0.5, 20].
    m_v : float
        Vehicle mass (kg), in [100, 60000].
    r_w : float
        Wheel radius (m), in [0.1, 1.5].
    g : float
        Gravitational acceleration (m/s^2), in [9, 10.5].

    The ranges are :data:`VEHICLE_RANGES` (checked when the object is built). Whether the RK4
    step resolves the resulting dynamics is checked when a closed loop is built
    (:mod:`camt_mpc.sim.stepcheck`).
    """

    J_m: float = 0.01
    J_g: float = 1.1828
    J_w: float = 5.38
    c_m: float = 0.15
    c_f: float = 42.0
    k_f: float = 6000.0
    i_g: float = 3.778
    i_o: float = 3.667
    m_v: float = 1094.0
    r_w: float = 0.281
    g: float = 9.81

    def __post_init__(self) -> None:
        _validate(self, "vehicle", VEHICLE_RANGES)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], section: str = "vehicle") -> VehicleParams:
        """Build from a mapping (e.g. a TOML table); missing keys take Table 1 values."""
        return _from_dict(cls, data, section)

    @property
    def i(self) -> float:
        """Total ratio ``i = i_g i_o`` (-)."""
        return self.i_g * self.i_o

    @property
    def J_mg(self) -> float:
        """Motor-side inertia ``J_m + J_g / i^2`` (kg m^2), erratum E1."""
        return self.J_m + self.J_g / self.i**2

    @property
    def J_v(self) -> float:
        """Vehicle-side inertia ``J_w + m_v r_w^2`` (kg m^2)."""
        return self.J_w + self.m_v * self.r_w**2

    def k_a(self, road: RoadConditions) -> float:
        """Aerodynamic coefficient ``0.5 rho A_f C_d r_w^3`` (N m s^2/rad^2), eq. (3)."""
        return 0.5 * road.rho_air * road.A_f * road.C_d * self.r_w**3

    def w_load(self, road: RoadConditions) -> float:
        """Rolling plus grade torque ``w = m_v g r_w (C_r cos a + sin a)`` (N m), eq. (4)."""
        a = road.grade_rad
        return self.m_v * self.g * self.r_w * (road.C_r * math.cos(a) + math.sin(a))

    def to_dict(self) -> dict[str, float]:
        """Plain mapping of the fields (for JSON)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class RoadSchedule:
    """Piecewise-constant road conditions in time.

    ``segments[k] = (t_k, conditions_k)`` holds on ``[t_k, t_{k+1})``; ``t_0`` must be 0 and the
    times strictly increasing (s).
    """

    segments: tuple[tuple[float, RoadConditions], ...]

    def __post_init__(self) -> None:
        if not self.segments:
            raise ConfigError("road", self.segments, "at least one segment")
        t_prev = -math.inf
        for k, (t, cond) in enumerate(self.segments):
            check_real(f"road[{k}].t_start_s", t, nonnegative=True)
            if k == 0 and t != 0:
                raise ConfigError("road[0].t_start_s", t, "0 (the first segment starts at t = 0)")
            if not t > t_prev:
                raise ConfigError(f"road[{k}].t_start_s", t, "times strictly increasing")
            if not isinstance(cond, RoadConditions):
                raise ConfigError(f"road[{k}]", cond, "a RoadConditions")
            t_prev = t

    @classmethod
    def constant(cls, conditions: RoadConditions | None = None) -> RoadSchedule:
        """A schedule with one segment for all time."""
        return cls(((0.0, conditions or RoadConditions()),))

    @property
    def nominal(self) -> RoadConditions:
        """Conditions of the first segment: what the controller assumes (t < first switch)."""
        return self.segments[0][1]

    @property
    def switch_times(self) -> tuple[float, ...]:
        """Times (s) at which the conditions change."""
        return tuple(t for t, _ in self.segments[1:])

    def with_grade(self, grade_rad: float, from_s: float) -> RoadSchedule:
        """The schedule with the road grade set to ``grade_rad`` (rad) from ``from_s`` (s) on
        (a held-out grade step); a segment is split at ``from_s`` when no segment starts
        there. The other conditions are kept."""
        segs = list(self.segments)
        if all(t != from_s for t, _ in segs):
            segs = sorted([*segs, (float(from_s), self.at(from_s))], key=lambda s: s[0])
        return RoadSchedule(tuple((t, replace(c, grade_rad=grade_rad) if t >= from_s else c)
                                  for t, c in segs))

    def at(self, t: float) -> RoadConditions:
        """Conditions in force at time ``t`` (s)."""
        cond = self.segments[0][1]
        for t_k, c_k in self.segments:
            if t >= t_k:
                cond = c_k
            else:
                break
        return cond

    def to_list(self) -> list[dict[str, float]]:
        """Plain list of segment dicts (for JSON)."""
        out = []
        for t, c in self.segments:
            d = {"t_start_s": t}
            d.update({f.name: getattr(c, f.name) for f in fields(c)})
            out.append(d)
        return out

    @classmethod
    def from_list(cls, data: Sequence[Mapping[str, Any]], section: str = "road") -> RoadSchedule:
        """Build from a list of tables with ``t_start_s`` and :class:`RoadConditions` keys.

        Keys missing in segment k > 0 are inherited from segment k - 1.
        """
        if isinstance(data, Mapping) or not isinstance(data, Sequence) or not data:
            raise ConfigError(section, data, "a non-empty list of tables")
        segs: list[tuple[float, RoadConditions]] = []
        prev: dict[str, Any] = {}
        for k, item in enumerate(data):
            name = f"{section}[{k}]"
            allowed = ["t_start_s"] + [f.name for f in fields(RoadConditions)]
            check_keys(name, item, allowed)
            if "t_start_s" not in item:
                raise ConfigError(f"{name}.t_start_s", None, "a start time (s) for every segment")
            merged = {**prev, **{key: v for key, v in item.items() if key != "t_start_s"}}
            cond = RoadConditions.from_dict(merged, name)
            segs.append((check_real(f"{name}.t_start_s", item["t_start_s"], nonnegative=True),
                         cond))
            prev = {f.name: getattr(cond, f.name) for f in fields(cond)}
        return cls(tuple(segs))


def _validate(obj: Any, section: str, ranges: Mapping[str, Range]) -> None:
    for f in fields(obj):
        lo, hi, unit, lo_open = ranges[f.name]
        v = check_real(f"{section}.{f.name}", getattr(obj, f.name), lo=lo, hi=hi, unit=unit,
                       lo_open=lo_open)
        object.__setattr__(obj, f.name, v)


def _from_dict(cls: Any, data: Mapping[str, Any], section: str) -> Any:
    """Construct ``cls`` from a mapping, naming fields as ``section.key`` in errors."""
    check_keys(section, data, [f.name for f in fields(cls)])
    default_section = "vehicle" if cls is VehicleParams else "road"
    try:
        return cls(**dict(data))
    except ConfigError as err:
        name = err.field.replace(default_section, section, 1)
        raise ConfigError(name, err.value, err.allowed, choices=err.choices) from None
