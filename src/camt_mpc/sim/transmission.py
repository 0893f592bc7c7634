"""The ``[transmission]`` scenario table and ``[vehicle] gear_ratios`` (docs/shift.md).

A scenario with ``[vehicle] gear_ratios = [i_1, i_2, ...]`` (or a ``[transmission]`` table) is a
*shift scenario*: :func:`camt_mpc.sim.shift_loop.simulate_shift` runs it. Without either, nothing
changes: the scalar ``i_g`` is the one-speed case of the paper and the scenario is exactly what
it was. ``vehicle.i_g`` becomes the ratio of ``transmission.initial_gear`` (given, it
must be one of the ratios, e.g. inherited from a base), so every one-speed tool sees the gear the
run starts in.

Every field is validated here and a bad one is a :class:`~camt_mpc.errors.ConfigError` naming the
key (``vehicle.gear_ratios[1]``, ``transmission.map.downshift_kmh[0][1]``, ...).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import check_keys, check_real

_S = "transmission"


def _ratios(raw: Any) -> tuple[float, ...]:
    name = "vehicle.gear_ratios"
    if isinstance(raw, str | bytes | Mapping) or not hasattr(raw, "__len__") or len(raw) < 1:
        raise ConfigError(name, raw, "a list of gear ratios [i_1, i_2, ...], each > 0, decreasing")
    if len(raw) > 12:
        raise ConfigError(name, raw, "at most 12 gear ratios")
    out: list[float] = []
    for k, r in enumerate(raw):
        v = check_real(f"{name}[{k}]", r, lo=0.2, hi=20.0, lo_open=True)
        if out and not v < out[-1]:
            raise ConfigError(f"{name}[{k}]", r, f"a ratio < gear_ratios[{k - 1}] = {out[-1]:g} "
                              "(ratios in decreasing order: gear 1 is the lowest gear)")
        out.append(v)
    return tuple(out)


def _table(name: str, raw: Any, rows: int, cols: int) -> tuple[tuple[float, ...], ...]:
    if isinstance(raw, str | Mapping) or not hasattr(raw, "__len__") or len(raw) != rows:
        raise ConfigError(name, raw, f"{rows} row(s), one per gear boundary, of {cols} speeds "
                          "(km/h, one per demand breakpoint)")
    out = []
    for k, row in enumerate(raw):
        if isinstance(row, str | Mapping) or not hasattr(row, "__len__") or len(row) != cols:
            raise ConfigError(f"{name}[{k}]", row, f"{cols} speeds (km/h), one per demand "
                              "breakpoint")
        out.append(tuple(check_real(f"{name}[{k}][{j}]", v, lo=0.0, hi=360.0, unit="km/h")
                         for j, v in enumerate(row)))
    return tuple(out)


@dataclass(frozen=True)
class ShiftMapConfig:
    """Shift map (docs/shift.md, section 6).

    Attributes
    ----------
    demand : tuple of float
        Increasing demand breakpoints in [0, 1] (-).
    upshift_kmh, downshift_kmh : tuple of tuple of float
        One row per boundary k -> k+1 (N - 1 rows), one speed (km/h) per breakpoint.
    hysteresis_kmh : float
        Least ``upshift - downshift`` at every breakpoint (km/h), > 0.
    min_time_in_gear_s : float
        Least time in a gear before the next map shift (s), in [0, 60].
    """

    demand: tuple[float, ...] = (0.0, 1.0)
    upshift_kmh: tuple[tuple[float, ...], ...] = ((60.0, 80.0),)
    downshift_kmh: tuple[tuple[float, ...], ...] = ((40.0, 65.0),)
    hysteresis_kmh: float = 5.0
    min_time_in_gear_s: float = 1.0

    def check(self, n_gears: int) -> ShiftMapConfig:
        """Validated copy for ``n_gears`` gears."""
        s = f"{_S}.map"
        d = self.demand
        if isinstance(d, str | Mapping) or not hasattr(d, "__len__") or not 1 <= len(d) <= 20:
            raise ConfigError(f"{s}.demand", d, "1 to 20 increasing breakpoints in [0, 1]")
        dem = tuple(check_real(f"{s}.demand[{j}]", v, lo=0.0, hi=1.0) for j, v in enumerate(d))
        for j in range(1, len(dem)):
            if not dem[j] > dem[j - 1]:
                raise ConfigError(f"{s}.demand[{j}]", dem[j], "strictly increasing breakpoints")
        rows = max(n_gears - 1, 0)
        up = _table(f"{s}.upshift_kmh", self.upshift_kmh, rows, len(dem))
        down = _table(f"{s}.downshift_kmh", self.downshift_kmh, rows, len(dem))
        hyst = check_real(f"{s}.hysteresis_kmh", self.hysteresis_kmh, lo=0.0, hi=100.0,
                          unit="km/h", lo_open=True)
        for k in range(rows):
            for j in range(len(dem)):
                if not up[k][j] - down[k][j] >= hyst - 1e-9:
                    raise ConfigError(f"{s}.downshift_kmh[{k}][{j}]", down[k][j],
                                      f"<= upshift_kmh[{k}][{j}] - hysteresis_kmh = "
                                      f"{up[k][j] - hyst:g} km/h (thresholds must not overlap)")
            if k > 0:
                for j in range(len(dem)):
                    if not up[k][j] > up[k - 1][j]:
                        raise ConfigError(f"{s}.upshift_kmh[{k}][{j}]", up[k][j],
                                          f"> upshift_kmh[{k - 1}][{j}] = {up[k - 1][j]:g} km/h")
        mt = check_real(f"{s}.min_time_in_gear_s", self.min_time_in_gear_s, lo=0.0, hi=60.0,
                        unit="s")
        return ShiftMapConfig(dem, up, down, hyst, mt)


_POSITIVE = {
    # key: (lo, hi, unit)
    "J_in": (0.0, 10.0, "kg m^2"), "motor_torque_max_Nm": (1.0, 1e4, "N m"),
    "sleeve_mass_kg": (0.01, 20.0, "kg"), "servo_bandwidth_rad_s": (1.0, 2000.0, "rad/s"),
    "servo_force_max_N": (1.0, 1e5, "N"), "sleeve_damping_N_s_m": (0.0, 1e4, "N s/m"),
    "stroke_m": (1e-4, 0.05, "m"), "overlap_m": (1e-5, 0.05, "m"),
    "flank_friction": (0.0, 1.0, ""), "dog_radius_m": (0.005, 0.5, "m"),
    "speed_window_rad_s": (0.0, 100.0, "rad/s"), "jerk_limit_m_s3": (0.1, 1000.0, "m/s^3"),
    "jerk_margin": (0.05, 1.0, ""), "release_torque_Nm": (0.0, 1e4, "N m"),
    "engage_fraction": (0.01, 1.0, ""), "retract_fraction": (0.01, 1.0, ""),
    "sync_period_s": (1e-4, 0.1, "s"), "gap_share": (0.01, 1.0, ""),
    "timeout_unload_s": (0.0, 10.0, "s"), "timeout_disengage_s": (0.0, 10.0, "s"),
    "timeout_sync_s": (0.0, 10.0, "s"), "timeout_engage_s": (0.0, 10.0, "s"),
    "timeout_reload_s": (0.0, 10.0, "s"), "rejoin_time_s": (0.0, 100.0, "s"),
    "engage_slope_growth": (0.0, 10.0, ""), "engage_max_age_s": (0.0, 1.0, "s"),
}
_OPEN_LO = {"speed_window_rad_s", "release_torque_Nm", "timeout_unload_s",
            "timeout_disengage_s", "timeout_sync_s", "timeout_engage_s", "timeout_reload_s"}


@dataclass(frozen=True)
class TransmissionConfig:
    """Multi-speed transmission, shift plant constants, supervisor and map (docs/shift.md).

    Attributes (units in the names; defaults and sources: docs/shift.md, section 4)
    ----------
    gear_ratios : tuple of float
        ``[vehicle] gear_ratios``, decreasing, each in (0.2, 20].
    initial_gear : int
        Gear at t = 0 (1-based).
    shift_commands : tuple of (float, int)
        Commanded shifts ``(t_s, gear)`` besides the map (tests, scripted runs).
    accel_profile : tuple of (float, float) or None
        Driver acceleration demand ``(t_start_s, a_m_s2)`` (piecewise constant, first at 0): the
        wheel-speed reference integrates it from ``reference.omega_w`` (and is re-based on the
        actual speed after a shift). ``None`` (``[]`` in a file, e.g. to drop a base's
        profile): the scenario's reference (steps or cycle).
    sensor_fault_at_s : float or None
        Time of a speed-sensor fault (the output-shaft speed reads 0 from then on).
    map : ShiftMapConfig or None
        Shift map; ``None`` (``map = false`` in a file): only ``shift_commands`` shift. While
        a commanded shift runs, a map that asks for the other gear is a demand reversal.
    dwell_time_s : float or None
        Average dwell time the supervisor enforces (s): ``None`` (``"certified"`` in a file,
        the default) ``dwell_factor`` times the certified ``ln(mu)/lambda``
        (:func:`camt_mpc.sim.shift_design.dwell_time`); 0 switches the guard off.
    dwell_chatter : int
        Chatter bound N0 of the average-dwell-time condition: at most ``N0 + t / tau_a`` shifts
        start in any window of length t (a burst of N0 shifts is allowed).
    dwell_factor : float
        ``tau_a / tau_d`` (> 1: the bound then decays at ``lambda (1 - 1/dwell_factor)``).
    motor_sensor_counts_per_rev : int or None
        Counts per motor revolution of the motor's own position sensor (the resolver the
        supervisor and the synchroniser read, docs/shift.md section 17), 0 or in [1, 2^32];
        None: ``driveline.sensor_counts_per_rev``.
    motor_sensor_window_s : float or None
        Its counting window (s), in (0, 1], a multiple of ``simulation.dt_s``; None:
        ``driveline.sensor_window_s``.
    engage_guard : bool
        Decide the engagement on the speed difference predicted at tooth contact from
        time-stamped readings (docs/shift.md section 20); false: the check of section 5.
    engage_slope_growth : float
        kappa: the slope of the speed difference may grow by this fraction before contact
        (-, in [0, 10]).
    engage_max_age_s : float
        The guard holds (does not engage) on a frame older than this (s, in [0, 1]).
    """

    gear_ratios: tuple[float, ...] = (3.778, 1.889)
    initial_gear: int = 1
    J_in: float = 0.0
    motor_torque_max_Nm: float = 250.0
    sleeve_mass_kg: float = 0.6
    servo_bandwidth_rad_s: float = 120.0
    servo_force_max_N: float = 400.0
    sleeve_damping_N_s_m: float = 5.0
    stroke_m: float = 0.008
    overlap_m: float = 0.004
    flank_friction: float = 0.1
    dog_radius_m: float = 0.045
    speed_window_rad_s: float = 0.94
    jerk_limit_m_s3: float = 10.0
    jerk_margin: float = 0.8
    release_torque_Nm: float = 40.0
    engage_fraction: float = 0.5
    retract_fraction: float = 0.8
    sync_period_s: float = 0.002
    gap_share: float = 0.5
    timeout_unload_s: float = 0.4
    timeout_disengage_s: float = 0.2
    timeout_sync_s: float = 0.5
    timeout_engage_s: float = 0.2
    timeout_reload_s: float = 0.4
    rejoin_time_s: float = 2.0
    shift_commands: tuple[tuple[float, int], ...] = ()
    accel_profile: tuple[tuple[float, float], ...] | None = None
    sensor_fault_at_s: float | None = None
    map: ShiftMapConfig | None = field(default_factory=ShiftMapConfig)
    dwell_time_s: float | None = None
    dwell_chatter: int = 2
    dwell_factor: float = 1.1
    motor_sensor_counts_per_rev: int | None = None
    motor_sensor_window_s: float | None = None
    engage_guard: bool = True
    engage_slope_growth: float = 0.5
    engage_max_age_s: float = 0.005

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.engage_guard, bool):
            raise ConfigError(f"{_S}.engage_guard", self.engage_guard, "true or false")
        _check_dwell(self)
        _check_motor_sensor(self)
        set_(self, "gear_ratios", _ratios(self.gear_ratios))
        n = len(self.gear_ratios)
        ig = self.initial_gear
        if isinstance(ig, bool) or not isinstance(ig, int) or not 1 <= ig <= n:
            raise ConfigError(f"{_S}.initial_gear", ig, f"an integer gear in [1, {n}]")
        for key, (lo, hi, unit) in _POSITIVE.items():
            set_(self, key, check_real(f"{_S}.{key}", getattr(self, key), lo=lo, hi=hi,
                                       unit=unit, lo_open=key in _OPEN_LO))
        if not self.overlap_m < self.stroke_m:
            raise ConfigError(f"{_S}.overlap_m", self.overlap_m,
                              f"< stroke_m = {self.stroke_m:g} m (the teeth overlap inside the "
                              "stroke)")
        if self.engage_fraction > self.retract_fraction:
            raise ConfigError(f"{_S}.engage_fraction", self.engage_fraction,
                              f"<= retract_fraction = {self.retract_fraction:g}")
        cmds = []
        for k, c in enumerate(self.shift_commands):
            if isinstance(c, str | Mapping) or not hasattr(c, "__len__") or len(c) != 2:
                raise ConfigError(f"{_S}.shift_commands[{k}]", c, "a pair [t_s, gear]")
            t = check_real(f"{_S}.shift_commands[{k}][0]", c[0], lo=0.0, hi=3600.0, unit="s")
            g = c[1]
            if isinstance(g, bool) or not isinstance(g, int) or not 1 <= g <= n:
                raise ConfigError(f"{_S}.shift_commands[{k}][1]", g, f"a gear in [1, {n}]")
            cmds.append((t, g))
        set_(self, "shift_commands", tuple(sorted(cmds)))
        if self.accel_profile is not None and len(self.accel_profile) == 0:
            set_(self, "accel_profile", None)   # [] in a file: the scenario's reference
        if self.accel_profile is not None:
            prof = []
            for k, c in enumerate(self.accel_profile):
                if isinstance(c, str | Mapping) or not hasattr(c, "__len__") or len(c) != 2:
                    raise ConfigError(f"{_S}.accel_profile[{k}]", c, "a pair [t_start_s, a]")
                t = check_real(f"{_S}.accel_profile[{k}][0]", c[0], lo=0.0, hi=3600.0, unit="s")
                if (k == 0 and t != 0) or (prof and not t > prof[-1][0]):
                    raise ConfigError(f"{_S}.accel_profile[{k}][0]", t,
                                      "increasing start times, the first at 0")
                prof.append((t, check_real(f"{_S}.accel_profile[{k}][1]", c[1], lo=-10.0,
                                           hi=10.0, unit="m/s^2")))
            if not prof:
                raise ConfigError(f"{_S}.accel_profile", self.accel_profile, "at least one pair")
            set_(self, "accel_profile", tuple(prof))
        if self.sensor_fault_at_s is not None:
            set_(self, "sensor_fault_at_s", check_real(f"{_S}.sensor_fault_at_s",
                                                       self.sensor_fault_at_s, lo=0.0, hi=3600.0))
        if self.map is not None:
            m = self.map if isinstance(self.map, ShiftMapConfig) else _map(self.map)
            set_(self, "map", m.check(n))

    @property
    def n_gears(self) -> int:
        """Number of gears."""
        return len(self.gear_ratios)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON/TOML-able)."""
        d = asdict(self)
        d["map"] = False if self.map is None else asdict(self.map)   # false: no map (TOML)
        return _plain(d)


def _check_dwell(tr: TransmissionConfig) -> None:
    """Validate (and normalise) the dwell-time fields of ``tr`` (issue 23)."""
    set_ = object.__setattr__
    if tr.dwell_time_s == "certified":
        set_(tr, "dwell_time_s", None)
    if tr.dwell_time_s is not None:
        set_(tr, "dwell_time_s", check_real(f"{_S}.dwell_time_s", tr.dwell_time_s, lo=0.0,
                                            hi=3600.0, unit="s"))
    n0 = tr.dwell_chatter
    if isinstance(n0, bool) or not isinstance(n0, int) or not 1 <= n0 <= 100:
        raise ConfigError(f"{_S}.dwell_chatter", n0, "an integer in [1, 100]")
    set_(tr, "dwell_factor", check_real(f"{_S}.dwell_factor", tr.dwell_factor, lo=1.0,
                                        hi=100.0, lo_open=True))


def _check_motor_sensor(tr: TransmissionConfig) -> None:
    """Validate the motor speed sensor fields of ``tr`` (docs/shift.md section 17)."""
    n = tr.motor_sensor_counts_per_rev
    if n is not None and (isinstance(n, bool) or not isinstance(n, int)
                          or not (n == 0 or 1 <= n <= 2**32)):
        raise ConfigError(f"{_S}.motor_sensor_counts_per_rev", n,
                          "0 (ideal), an integer in [1, 4294967296] or absent")
    if tr.motor_sensor_window_s is not None:
        object.__setattr__(tr, "motor_sensor_window_s", check_real(
            f"{_S}.motor_sensor_window_s", tr.motor_sensor_window_s, lo=0.0, hi=1.0, unit="s",
            lo_open=True))


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    return v


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def _map(d: Any) -> ShiftMapConfig:
    check_keys(f"{_S}.map", d, [f.name for f in fields(ShiftMapConfig)])
    return ShiftMapConfig(**{k: _tuples(v) for k, v in d.items()})


_KEYS = [f.name for f in fields(TransmissionConfig) if f.name != "gear_ratios"]


def split_transmission(data: Mapping[str, Any]) -> tuple[dict[str, Any], Any]:
    """The scenario mapping without ``vehicle.gear_ratios`` and ``[transmission]``, and the
    :class:`TransmissionConfig` they describe (``None`` for a one-speed scenario).

    ``vehicle.i_g`` is set to the initial gear's ratio (when given, it must be one of them).
    """
    data = dict(data)
    veh = dict(data.get("vehicle", {})) if isinstance(data.get("vehicle", {}), Mapping) else None
    if veh is None or ("gear_ratios" not in veh and _S not in data):
        return data, None
    tr = data.pop(_S, {})
    check_keys(_S, tr, _KEYS)
    kw = {k: ((None if v is False else _map(v)) if k == "map" else _tuples(v))
          for k, v in tr.items()}
    if "gear_ratios" in veh:
        kw["gear_ratios"] = _tuples(veh.pop("gear_ratios"))
    cfg = TransmissionConfig(**kw)
    i_first = cfg.gear_ratios[cfg.initial_gear - 1]
    if "i_g" in veh and check_real("vehicle.i_g", veh["i_g"]) not in cfg.gear_ratios:
        raise ConfigError("vehicle.i_g", veh["i_g"], "absent or one of vehicle.gear_ratios "
                          f"{list(cfg.gear_ratios)} (it becomes the initial gear's)")
    veh["i_g"] = i_first
    data["vehicle"] = veh
    return data, cfg


__all__ = ["ShiftMapConfig", "TransmissionConfig", "split_transmission"]
