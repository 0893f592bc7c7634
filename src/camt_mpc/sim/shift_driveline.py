"""The ``[driveline]`` table of a shift scenario in the shift loop (docs/shift.md, section 8.1).

:func:`shift_driveline` returns None when the table is off and the noise is 0 (the loop then
runs :mod:`camt_mpc.sim.shift_kernel` unchanged, bit for bit); otherwise a
:class:`ShiftDriveline` whose ``run_batch`` / ``record_point`` have the signatures of the ones
of :mod:`camt_mpc.sim.shift_kernel` and drive :mod:`camt_mpc.sim.shift_dl_kernel` (lash with
contact events, motor lag, rate limit and envelope), and whose :meth:`ShiftDriveline.measure`
is the one sensor model of the loop: the motor, output-shaft and wheel speeds that the
supervisor, the phase controllers and the observer read (counting sensors of
docs/driveline.md section 3 plus seeded white noise).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.driveline import EncoderModel, encoder_speed, lash_region
from camt_mpc.sim.shift_dl_kernel import (
    DA,
    DHELD,
    DLM,
    DNEV,
    DY,
    ID,
    ITM,
    ITO,
    ITW,
    NX,
    record_point_dl,
    run_batch_dl,
)

NOISE_STREAM = 22
"""Second entry of the noise generator's seed ``default_rng((simulation.seed, 22))``."""
MAX_LASH_EVENTS = 100_000
"""Lash events stored per run (more are counted)."""
EXTRA_FIELDS = ("T_delivered", "lash_mode", "theta_w", "theta_m", "theta_o")
"""Recorded rows of the driveline kernel (N m, -, rad, rad, rad)."""
MEAS_FIELDS = ("omega_m_meas", "omega_w_meas", "omega_o_meas")
"""Measured speeds (rad/s) as the ECU reads them (held between readings)."""


class ShiftDriveline:
    """Lash, motor torque model and sensors of one shift run (see the module docstring).

    Parameters
    ----------
    config : ScenarioConfig
        The shift scenario; its ``driveline`` table and ``simulation.noise_std``/``seed``.
    gb : GearboxParams
        The plant's gearbox (ratios, final drive).
    """

    def __init__(self, config, gb) -> None:
        dl = config.driveline
        sim = config.simulation
        self.cfg, self.gb, self.config = dl, gb, config
        self.dt = sim.dt_s
        self.n_steps = int(round(sim.t_end_s / self.dt))
        self.enc = dl.encoder(config.controller.T)
        self.nw = max(1, int(round(self.enc.window_s / self.dt)))
        self.enc_m = motor_sensor(config)      # the motor's own resolver (section 17)
        self.nw_m = max(1, int(round(self.enc_m.window_s / self.dt)))
        self.noise_std = float(sim.noise_std)
        self.seed = sim.seed
        m = dl.motor
        self.D = np.array([dl.backlash.half, m.time_constant_s, m.rate_limit_Nm_per_s,
                           m.peak_torque_Nm, m.peak_power_W, 0.0, 0.0, 0.0, 0.0])
        self.D[DHELD] = float(self.enc.counts_per_rev > 0 or self.noise_std > 0)
        if self.enc_m.counts_per_rev > 0 and self.nw_m * self.dt > self.n_steps * self.dt:
            raise ConfigError("transmission.motor_sensor_window_s", self.enc_m.window_s,
                              f"<= simulation.t_end_s = {sim.t_end_s:g} s")
        rng = np.random.default_rng((self.seed, NOISE_STREAM))
        self.noise = (rng.normal(0.0, 1.0, size=(3, self.n_steps + 1)) * self.noise_std
                      if self.noise_std > 0 else np.zeros((3, self.n_steps + 1)))
        self.rx = np.zeros((len(EXTRA_FIELDS), self.n_steps + 1))
        self.meas = np.full((3, self.n_steps + 1), math.nan)
        self.lev = np.zeros((MAX_LASH_EVENTS, 4))
        self.T_c = 0.0

    # ----------------------------------------------------------------- state
    def initial_state(self, s: np.ndarray, mode: int) -> np.ndarray:
        """The joint state ``s`` (9) extended by the delivered torque (steady: the torque that
        holds the initial twist, ``T_f / i + c_m omega_m``) and the three angles (0)."""
        x = np.zeros(NX)
        x[:s.size] = s
        a = self.D[DA]
        self.D[DLM] = float(lash_region(float(s[2]), a)) if a > 0 else 0.0
        phi = float(s[2])
        T_f = self.gb.k_f * ((phi - a if phi > a else phi + a if phi < -a else 0.0)
                             if a > 0 else phi)
        if mode > 0:
            x[ID] = T_f / self.gb.total_ratio(mode) + self.gb.c_m * float(s[0])
        lim = self.cfg.motor.limit(float(s[0]))
        x[ID] = min(max(x[ID], -lim), lim)
        self.T_c = float(x[ID])
        return x

    # ----------------------------------------------------------------- sensor
    def measure(self, n: int, s: np.ndarray) -> tuple[float, float, float]:
        """``(omega_m, omega_w, omega_o)`` (rad/s) as read at grid point ``n`` from the state
        ``s``: counts of an ``N``-count sensor on the wheel and the output shaft (``i_o
        omega_o``) over the window ending at ``t_n`` (docs/driveline.md section 3; ``N = 0``:
        exact) and of the motor's own resolver (its counts and window, docs/shift.md section
        17), plus ``noise_std`` white noise per reading (seeded)."""
        v = [self._count(n, float(s[ITM]), float(s[0]), 3, self.enc_m, self.nw_m),
             self._count(n, float(s[ITW]), float(s[1]), 2, self.enc, self.nw),
             self._count(n, self.gb.i_o * float(s[ITO]), self.gb.i_o * float(s[3]), 4, self.enc,
                         self.nw) / self.gb.i_o]
        v = [v[j] + float(self.noise[j, n]) for j in range(3)]
        self.meas[:, n] = v
        return v[0], v[1], v[2]

    def _count(self, n: int, theta: float, omega: float, row: int, enc, nw: int) -> float:
        """Speed (rad/s) of one counting sensor at grid point ``n``: angle ``theta`` now (rad),
        the recorded angle row ``row`` of ``rx`` (times ``i_o`` for the output shaft) at the
        window's start, ``omega`` the exact speed (``N = 0``, and the quantised one at n = 0)."""
        N = enc.counts_per_rev
        if N == 0:
            return omega
        if n == 0:
            return math.floor(omega / enc.resolution) * enc.resolution
        m = max(0, n - nw)
        th0 = float(self.rx[row, m]) if m > 0 else 0.0
        if row == 4:
            th0 *= self.gb.i_o
        return encoder_speed(theta, th0, float(N), (n - m) * self.dt)

    def hold(self, omega_w: float) -> None:
        """The wheel speed (rad/s) the observer sees until the next controller sample."""
        self.D[DY] = omega_w

    # ----------------------------------------------------------------- kernels
    def run_batch(self, n_a, n_b, dt, s, mode, sel, tgt, T_m, x_ref, road, P, ratios, obs_on,
                  u, wref, ok, lo, hi, A0, Ath, B, C, L, r_w, rec, ev):
        """:func:`camt_mpc.sim.shift_kernel.run_batch` with the driveline (``T_m`` is the
        command to the inverter)."""
        self.T_c = T_m
        return run_batch_dl(n_a, n_b, dt, s, mode, sel, tgt, T_m, x_ref, road, P, ratios,
                            self.D, obs_on, u, wref, ok, lo, hi, A0, Ath, B, C, L, r_w, rec,
                            self.rx, ev, self.lev)

    def record_point(self, rec, n, s, mode, tgt, P, ratios, ka, wl, r_w):
        """:func:`camt_mpc.sim.shift_kernel.record_point` with the driveline rows."""
        record_point_dl(rec, self.rx, n, s, mode, tgt, P, ratios, ka, wl, r_w, self.D, self.T_c)

    # ----------------------------------------------------------------- results
    def events(self) -> list[dict[str, Any]]:
        """Lash contacts and separations as rows of the run's event list."""
        k = min(int(self.D[DNEV]), MAX_LASH_EVENTS)
        out = []
        for t, r, rate, g in self.lev[:k]:
            out.append({"t": float(t), "kind": "contact" if r != 0 else "separation",
                        "gear": int(g), "d_omega_rad_s": math.nan, "impulse_Nms": math.nan,
                        "energy_J": math.nan, "inside_window": True,
                        "impact_velocity_rad_s": float(rate), "lash_side": int(r)})
        return out

    def data(self) -> dict[str, np.ndarray]:
        """Recorded driveline rows and the measured speeds (held between readings)."""
        out = {k: self.rx[j].copy() for j, k in enumerate(EXTRA_FIELDS)}
        for j, k in enumerate(MEAS_FIELDS):
            v = self.meas[j].copy()
            idx = np.where(np.isfinite(v), np.arange(v.size), 0)
            np.maximum.accumulate(idx, out=idx)
            out[k] = v[idx]
        return out

    def info(self) -> dict[str, Any]:
        """The resolved elements for ``run.info``."""
        return {"table": self.cfg.to_dict(), "noise_std": self.noise_std,
                "noise_seed": [self.seed, NOISE_STREAM], "sensor_window_s": self.enc.window_s,
                "lash_events": int(self.D[DNEV]),
                "envelope_below_command_limit_above_rad_s": envelope_speed(
                    self.config, self.config.transmission.motor_torque_max_Nm)}


def motor_sensor(config) -> EncoderModel:
    """The motor speed sensor of a shift run: ``transmission.motor_sensor_counts_per_rev`` and
    ``motor_sensor_window_s`` where given, else the ``[driveline]`` sensor's (docs/shift.md
    section 17); a window that is not a multiple of ``simulation.dt_s`` is a ConfigError."""
    tr, dl = config.transmission, config.driveline
    base = dl.encoder(config.controller.T)
    N = base.counts_per_rev if tr.motor_sensor_counts_per_rev is None else (
        tr.motor_sensor_counts_per_rev)
    w = base.window_s if tr.motor_sensor_window_s is None else tr.motor_sensor_window_s
    dt = config.simulation.dt_s
    if tr.motor_sensor_window_s is not None and abs(w / dt - round(w / dt)) > 1e-6:
        raise ConfigError("transmission.motor_sensor_window_s", w,
                          f"a multiple of simulation.dt_s = {dt:g} s")
    return EncoderModel(int(N), float(w) if N > 0 else 0.0)


def check_shift_driveline(config) -> None:
    """Checks of the ``[driveline]`` table that concern the shift loop only: none left (the
    CAN link runs in the shift loop since docs/shift.md section 19); kept as the hook
    :func:`camt_mpc.sim.shift_loop.build_shift` calls."""
    return None


def shift_driveline(config, gb) -> ShiftDriveline | None:
    """The driveline of a shift run, or None (ideal driveline, no noise: the unchanged loop)."""
    check_shift_driveline(config)
    if (not config.driveline.active and config.simulation.noise_std == 0
            and not config.transmission.motor_sensor_counts_per_rev):
        return None
    return ShiftDriveline(config, gb)


def envelope_speed(config, T_max: float) -> float:
    """Motor speed (rad/s) above which the envelope ``P_peak / |omega_m|`` is below the
    controllers' torque limit ``T_max`` (N m): there the plant's envelope wins."""
    dl = config.driveline
    if dl.motor_peak_power_W == math.inf:
        return math.inf
    if dl.motor_peak_torque_Nm < T_max:
        return 0.0
    return dl.motor_peak_power_W / T_max


def driveline_shift_metrics(run, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``driveline`` group of a shift run's ``metrics.json``; adds to every per-shift row
    ``lash_contacts``, ``impact_velocity_max_rad_s`` (largest ``|dphi/dt|`` at a contact during
    the shift, rad/s) and ``engage_d_omega_measured_rad_s`` (the sleeve speed difference the
    ECU read at the last grid point before the engage event, against the true one at the
    event, ``engagement_speed_diff_rad_s``)."""
    ev = run.events
    contacts = [e for e in ev if e["kind"] == "contact"]
    d, gb = run.data, run.setup.gb_plant
    t = d["t"]
    for row in rows:
        t0, t1 = row["t_start_s"], row["t_end_s"]
        c = [e for e in contacts if t0 <= e["t"] <= t1 + 1e-9]
        row["lash_contacts"] = len(c)
        row["impact_velocity_max_rad_s"] = max((abs(e["impact_velocity_rad_s"]) for e in c),
                                               default=0.0)
        eng = [e for e in ev if e["kind"] == "engage" and t0 <= e["t"] <= t1 + 1e-9]
        row["engage_d_omega_measured_rad_s"] = math.nan
        if eng:   # the last reading before the teeth lock (what the ECU believed at contact)
            j = max(0, int(np.searchsorted(t, eng[-1]["t"])) - 1)
            g = int(eng[-1]["gear"])
            row["engage_d_omega_measured_rad_s"] = abs(
                d["omega_m_meas"][j] / gb.ratios[g - 1] - gb.i_o * d["omega_o_meas"][j])
    return {"lash_contacts": len(contacts),
            "lash_separations": sum(e["kind"] == "separation" for e in ev),
            "impact_velocity_max_rad_s": max((abs(e["impact_velocity_rad_s"]) for e in contacts),
                                             default=0.0),
            "time_in_lash_s": float(np.sum(d["lash_mode"] == 0) * (t[1] - t[0]))
            if run.info["driveline"]["table"]["lash_rad"] > 0 else 0.0,
            "delivered_torque_below_command_s": float(np.sum(
                np.abs(d["T_delivered"] - d["T_m"]) > 1.0) * (t[1] - t[0])),
            **run.info["driveline"]}


__all__ = ["EXTRA_FIELDS", "MEAS_FIELDS", "NOISE_STREAM", "ShiftDriveline",
           "check_shift_driveline", "driveline_shift_metrics", "envelope_speed", "motor_sensor",
           "shift_driveline"]
