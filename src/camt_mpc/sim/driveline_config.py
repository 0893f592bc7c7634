"""The scenario's ``[driveline]`` table: backlash, motor, sensor and network (docs/driveline.md).

Every element is off by default (:attr:`DrivelineConfig.active` is False), so a scenario without
the table runs the ideal loop of the paper unchanged.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from numbers import Integral
from typing import Any

from camt_mpc.errors import ConfigError
from camt_mpc.model.driveline import BacklashModel, EncoderModel, MotorTorqueModel
from camt_mpc.model.params import check_real

_S = "driveline"


def _real(key: str, value: Any, lo: float, hi: float, unit: str, lo_open: bool = False,
          inf_ok: bool = False) -> float:
    if inf_ok and isinstance(value, float) and value == math.inf:
        return math.inf
    return check_real(f"{_S}.{key}", value, lo=lo, hi=hi, unit=unit, lo_open=lo_open)


@dataclass(frozen=True)
class DrivelineConfig:
    """Driveline elements of a scenario (units in the names; docs/driveline.md section 6).

    Attributes
    ----------
    lash_rad : float
        Total backlash b in the twist coordinate (rad), in [0, 0.5]; 0: linear shaft.
    motor_time_constant_s : float
        Lag tau_m of the delivered torque (s), in [0, 1]; 0: no lag.
    motor_rate_limit_Nm_per_s : float
        Torque rate limit (N m/s), in (0, 1e7] or inf (none); needs a time constant.
    motor_peak_torque_Nm, motor_peak_power_W : float
        Torque-speed envelope (N m in (0, 1e5], W in (0, 1e8]) or inf (none).
    sensor_counts_per_rev : int
        Counts per wheel revolution of the speed sensor, 0 (ideal) or in [1, 2^32].
    sensor_window_s : float or None
        Counting window (s), in (0, 1]; None: the controller's T.
    measurement_delay_s, command_delay_s : float
        Fixed delay of the measurement and the command frames (s), in [0, 1].
    measurement_jitter_s, command_jitter_s : float
        Uniform jitter bound of each direction (s), in [0, 1].
    frame_loss : float
        Probability that a frame is lost, in [0, 1).
    """

    lash_rad: float = 0.0
    motor_time_constant_s: float = 0.0
    motor_rate_limit_Nm_per_s: float = math.inf
    motor_peak_torque_Nm: float = math.inf
    motor_peak_power_W: float = math.inf
    sensor_counts_per_rev: int = 0
    sensor_window_s: float | None = None
    measurement_delay_s: float = 0.0
    command_delay_s: float = 0.0
    measurement_jitter_s: float = 0.0
    command_jitter_s: float = 0.0
    frame_loss: float = 0.0

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "lash_rad", _real("lash_rad", self.lash_rad, 0.0, 0.5, "rad"))
        s(self, "motor_time_constant_s", _real("motor_time_constant_s",
                                               self.motor_time_constant_s, 0.0, 1.0, "s"))
        for key, hi, unit in (("motor_rate_limit_Nm_per_s", 1e7, "N m/s"),
                              ("motor_peak_torque_Nm", 1e5, "N m"),
                              ("motor_peak_power_W", 1e8, "W")):
            s(self, key, _real(key, getattr(self, key), 0.0, hi, unit, lo_open=True,
                               inf_ok=True))
        if self.motor_rate_limit_Nm_per_s < math.inf and self.motor_time_constant_s == 0:
            raise ConfigError(f"{_S}.motor_rate_limit_Nm_per_s", self.motor_rate_limit_Nm_per_s,
                              "inf unless driveline.motor_time_constant_s > 0 (the rate "
                              "limit bounds the lag's slope)")
        n = self.sensor_counts_per_rev
        if isinstance(n, bool) or not isinstance(n, Integral) or not (n == 0 or 1 <= n <= 2**32):
            raise ConfigError(f"{_S}.sensor_counts_per_rev", n,
                              "0 (ideal sensor) or an integer in [1, 4294967296]")
        s(self, "sensor_counts_per_rev", int(n))
        if self.sensor_window_s is not None:
            s(self, "sensor_window_s", _real("sensor_window_s", self.sensor_window_s, 0.0, 1.0,
                                             "s", lo_open=True))
        for key in ("measurement_delay_s", "command_delay_s", "measurement_jitter_s",
                    "command_jitter_s"):
            s(self, key, _real(key, getattr(self, key), 0.0, 1.0, "s"))
        loss = _real("frame_loss", self.frame_loss, 0.0, 1.0, "")
        if not loss < 1.0:
            raise ConfigError(f"{_S}.frame_loss", self.frame_loss, "a probability in [0, 1)")
        s(self, "frame_loss", loss)

    # -------------------------------------------------------------- elements
    @property
    def backlash(self) -> BacklashModel:
        """The shaft's lash model."""
        return BacklashModel(self.lash_rad)

    @property
    def motor(self) -> MotorTorqueModel:
        """The motor's torque model."""
        return MotorTorqueModel(self.motor_time_constant_s, self.motor_rate_limit_Nm_per_s,
                                self.motor_peak_torque_Nm, self.motor_peak_power_W)

    def encoder(self, T: float) -> EncoderModel:
        """The speed sensor with window ``sensor_window_s`` (default ``T``, s)."""
        return EncoderModel(self.sensor_counts_per_rev,
                            T if self.sensor_window_s is None else self.sensor_window_s)

    @property
    def has_envelope(self) -> bool:
        """Whether a torque-speed envelope is set."""
        return self.motor_peak_torque_Nm < math.inf or self.motor_peak_power_W < math.inf

    @property
    def has_network(self) -> bool:
        """Whether any frame is delayed or lost."""
        return any(v > 0 for v in (self.measurement_delay_s, self.command_delay_s,
                                   self.measurement_jitter_s, self.command_jitter_s,
                                   self.frame_loss))

    @property
    def active(self) -> bool:
        """Whether any element differs from the ideal driveline (then the event loop runs)."""
        return (self.lash_rad > 0 or self.motor_time_constant_s > 0 or self.has_envelope
                or self.sensor_counts_per_rev > 0 or self.has_network)

    def to_dict(self) -> dict[str, Any]:
        """The resolved table (``inf`` written as the string ``"inf"``)."""
        return {k: ("inf" if isinstance(v, float) and v == math.inf else v)
                for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DrivelineConfig:
        """From a TOML table (``"inf"`` accepted for the unbounded keys)."""
        kw = {k: (math.inf if v == "inf" else v) for k, v in d.items()}
        return cls(**kw)


def check_driveline(cfg: Any) -> None:
    """Checks that involve other sections: the sensor window and the lag against the grid."""
    dl = cfg.driveline
    if not isinstance(dl, DrivelineConfig):
        raise ConfigError(_S, dl, "a DrivelineConfig")
    dt = cfg.simulation.dt_s
    if dl.sensor_window_s is not None:
        r = dl.sensor_window_s / dt
        if abs(r - round(r)) > 1e-6:
            raise ConfigError(f"{_S}.sensor_window_s", dl.sensor_window_s,
                              f"a multiple of simulation.dt_s = {dt:g} s")
    tau = dl.motor_time_constant_s
    if 0 < tau < 0.5 * dt:
        raise ConfigError(f"{_S}.motor_time_constant_s", tau,
                          f">= simulation.dt_s / 2 = {0.5 * dt:g} s (RK4 must resolve the lag) "
                          "or 0 (no lag)")


__all__ = ["DrivelineConfig", "check_driveline"]
