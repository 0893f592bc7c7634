"""Closed loop with the real driveline: lash events, motor dynamics, sensor, network.

The orchestration of :func:`camt_mpc.sim.engine.compiled_loop` with the kernel of
:mod:`camt_mpc.sim.driveline_kernel`, plus the measurement path of docs/driveline.md:

* the sensor (:class:`~camt_mpc.model.driveline.EncoderModel`) is read at every controller
  sample from the wheel angle over its window, plus one noise draw per reading;
* the measurement and command frames pass the links of :mod:`camt_mpc.sim.network`
  (newest frame wins, a lost frame holds the last value), and the integration is split at
  every arrival on the grid;
* the observer runs on the held received measurement and the commanded input; the plant on
  the inverter's input through the motor's lag, rate limit and envelope;
* every controller gets the same measured wheel speed in ``x[1]`` and, through its optional
  ``receive(measurement)`` hook, the time stamp of the frame.

With every element off (``force=True``, used by the tests) the measurement is the continuous
one with per-step noise of the ideal loop, the segments are the ideal loop's, and the
trajectories are bit-identical to it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError, check_interrupt
from camt_mpc.model.plant import plant_constants
from camt_mpc.sim import driveline_kernel as dk
from camt_mpc.sim.engine import (
    _CONT,
    _DT,
    _HI,
    _KNOM,
    _LO,
    _PC,
    _UMAX,
    RECORD_FIELDS,
    ReferenceTracker,
    initial_estimate,
    load_steady_state,
    loop_inputs,
    next_stop,
)
from camt_mpc.sim.network import COMMAND, LOST, MEASUREMENT, Link, held_frames

FIELDS = RECORD_FIELDS + dk.EXTRA_FIELDS
"""Rows of the driveline loop's record."""

MAX_EVENTS = 20_000
"""Events kept in the log (more are counted, not stored)."""


@dataclass(frozen=True)
class Measurement:
    """What a controller receives at a sample (``Controller.receive``, optional hook).

    Attributes
    ----------
    t_stamp : float
        Time (s) the measurement was taken (the sensor's sample instant).
    omega_w : float
        Measured wheel speed (rad/s, absolute).
    age_s : float
        ``t - t_stamp`` at the controller's sample (s).
    command_delay_s : float
        The link's fixed command delay (s), known to the controller.
    """

    t_stamp: float
    omega_w: float
    age_s: float
    command_delay_s: float


def _params(setup: Any, obs: Any, cont: bool, K_umax: tuple) -> np.ndarray:
    cfg = setup.config
    dl = cfg.driveline
    k_nom, lo, hi = obs.kernel_args()[:3]
    par = np.zeros(dk.NPAR)
    par[[_DT, _KNOM, _LO, _HI, _UMAX, _CONT]] = (cfg.simulation.dt_s, k_nom, lo, hi,
                                                 K_umax[1][0], float(cont))
    par[_PC:_PC + 6] = plant_constants(setup.plant.vehicle)
    m = dl.motor
    par[dk._A] = dl.backlash.half
    par[dk._LASH] = float(dl.lash_rad > 0)
    par[dk._TAU] = m.time_constant_s if m.has_lag else 1.0
    par[dk._RATE] = m.rate_limit_Nm_per_s
    par[dk._TPK] = m.peak_torque_Nm
    par[dk._PPK] = m.peak_power_W
    par[dk._LAG] = float(m.has_lag)
    par[dk._ENV] = float(dl.has_envelope)
    return par


def _sensor_params(par: np.ndarray, path: _Path) -> None:
    """Let the kernel take the sensor's reading (:func:`~camt_mpc.sim.driveline_kernel.run_span`
    writes it at each controller sample): counts per revolution, window and period in steps."""
    par[dk._PPR] = path._ppr if path._ppr > 0 else 0.0
    par[dk._NW] = float(path.n_w)
    par[dk._PER] = float(path.per_ctrl)


class _Path:
    """Sensor and links of one run: the measurement the observer and controller see and the
    input the inverter holds.

    ``held[0, n]`` / ``held[1, n]`` is the measurement / command frame in force at grid point
    ``n`` (-1: none yet), drawn for the whole run at the start; ``vals[k]`` holds frame ``k``'s
    measurement (column 0, rad/s absolute) and command (columns 1:, N m), its last row the
    values before any frame (the reference speed, zero input). Without a network there is one
    frame, rewritten at every sample (``held`` all 0); without a sensor its measurement is NaN
    (the kernel then takes the true wheel speed plus the per-step noise).
    """

    def __init__(self, setup: Any, n_steps: int, per_ctrl: int,
                 rng: np.random.Generator) -> None:
        cfg = setup.config
        dl = cfg.driveline
        m = setup.model.m
        self.dt = dt = cfg.simulation.dt_s
        self.noise = cfg.simulation.noise_std
        self.rng = rng
        self.per_ctrl = max(per_ctrl, 1)
        self.enc = dl.encoder(cfg.controller.T)
        self.n_w = int(round(self.enc.window_s / dt))
        self._ppr = float(self.enc.counts_per_rev)
        self._res = self.enc.resolution if self._ppr > 0 else 0.0
        self.sampled = dl.sensor_counts_per_rev > 0 or dl.has_network
        self.net = dl.has_network
        self.command_delay_s = dl.command_delay_s
        self.y_abs = math.nan
        self.stamp = -math.inf
        n_frames = (n_steps - 1) // self.per_ctrl + 1   # samples (frames sent) at n < n_steps
        if self.sampled and self.noise > 0:   # the run's only draws from ``rng``
            self.sensor_noise = rng.normal(0.0, self.noise, size=n_frames).tolist()
        if not self.net:
            self.held = np.zeros((2, n_steps + 1), dtype=np.int64)
            self.vals = np.zeros((1, 1 + m))
            self.vals[0, 0] = math.nan
            return
        t_send = np.arange(n_frames) * self.per_ctrl * dt
        seed = cfg.simulation.seed
        self.meas_arr = Link(dl.measurement_delay_s, dl.measurement_jitter_s, dl.frame_loss,
                             dt, seed, MEASUREMENT).schedule(t_send)
        self.cmd_arr = Link(dl.command_delay_s, dl.command_jitter_s, dl.frame_loss, dt, seed,
                            COMMAND).schedule(t_send)
        held_m, self._late_m = held_frames(self.meas_arr, n_steps)
        held_c, self._late_c = held_frames(self.cmd_arr, n_steps)
        self.held = np.ascontiguousarray(np.vstack([held_m, held_c]))
        self.vals = np.zeros((n_frames + 1, 1 + m))
        self.vals[:, 0] = math.nan
        # the same on the Python side (list look-ups, no numpy scalars per sample)
        self.held_meas = held_m.tolist()
        self.meas = self.vals[:, 0].tolist()

    def reading(self, n: int, s: np.ndarray, acc: np.ndarray) -> float:
        """The sensor's wheel speed (rad/s) at grid point ``n`` (a sample instant), plus its
        noise draw (drawn for every sample at the start, in the order of the samples). After
        the first sample the count difference over the window is the kernel's
        (``acc[ACC_READING]``, written at the end of the span that ends at ``n``)."""
        if self._ppr > 0:
            if n == 0:
                y = math.floor(s[1] / self._res) * self._res
            else:
                y = float(acc[dk.ACC_READING])
        else:
            y = float(s[1])
        if self.noise > 0:
            y += self.sensor_noise[n // self.per_ctrl]
        return y

    def counts(self) -> dict[str, dict[str, int]]:
        """Frames sent, lost and discarded per direction."""
        return {name: {"sent": int(len(arr)), "lost": int(np.sum(arr == LOST)), "late": late}
                for name, arr, late in (("measurement", self.meas_arr, self._late_m),
                                        ("command", self.cmd_arr, self._late_c))}


def driveline_loop(setup: Any, ctrl: Any, n_steps: int, per_sample: int, per_ctrl: int,
                   progress: Callable[[float], None] | None = None
                   ) -> tuple[dict[str, np.ndarray], list[float], dict[str, Any]]:
    """Run the closed loop with the driveline of ``setup.config.driveline``.

    Arguments and the first two returns as :func:`camt_mpc.sim.engine.compiled_loop` (the
    record has the extra rows :data:`camt_mpc.sim.driveline_kernel.EXTRA_FIELDS`); the third is
    the driveline log: the events (:data:`~camt_mpc.sim.driveline_kernel.EVENT_FIELDS`), time
    in the gap, frame counts.
    """
    cfg = setup.config
    dl = cfg.driveline
    sim = cfg.simulation
    dt = sim.dt_s
    m = setup.model.m
    obs, road, cont, (K, u_max) = loop_inputs(setup, ctrl, n_steps, per_ctrl)
    _, _, _, A0, Ath, B, C, L = obs.kernel_args()
    if cont and (dl.has_network or dl.sensor_counts_per_rev > 0):
        raise ConfigError("baseline.period_s", cfg.baseline.period_s,
                          "> 0 (a sampled law) with a sensor or a network in [driveline]: a "
                          "continuous-time law has no samples to send")
    par = _params(setup, obs, cont, (K, u_max))
    rng = np.random.default_rng(sim.seed)
    path = _Path(setup, n_steps, per_ctrl, rng)
    if not cont:
        _sensor_params(par, path)
    hook = getattr(ctrl, "receive", None)
    path.hook = hook if callable(hook) else None
    no_noise = np.zeros(max(per_sample, per_ctrl, 1))
    ideal_noise = sim.noise_std > 0 and not path.sampled
    held, vals = path.held, path.vals
    tracker = ReferenceTracker(cfg)
    ss_in_par = None
    z0 = np.array(cfg.initial.state, dtype=float)
    T0 = tracker.ss.T_m   # the lag starts at the steady torque of the first reference
    s = np.concatenate([z0, [0.0, T0], initial_estimate(cfg, obs)])
    st = np.array([float(dk_region(z0[2], dl.backlash.half))])
    events = np.empty((MAX_EVENTS, len(dk.EVENT_FIELDS)))
    acc = np.zeros(4)
    path.acc = acc
    u_hold = np.zeros(m)
    rec = np.empty((len(FIELDS), n_steps + 1))
    work = np.empty(dk.work_size(s.shape[0], m))
    compute_times: list[float] = []
    last_report = -1.0
    n = 0
    while True:
        t = n * dt
        if n % per_sample == 0:
            s[dk.NP:] = tracker.update(t, s[dk.NP:], ctrl)
        ss = tracker.ss
        if ss is not ss_in_par:
            zref, ss_in_par = load_steady_state(par, ss), ss
            path.zref1 = float(zref[1])
            if path.net:   # what the observer sees before the first frame
                vals[-1, 0] = path.meas[-1] = float(zref[1])
        nxt = next_stop(n, n_steps, per_sample, per_ctrl)
        w = (rng.normal(0.0, sim.noise_std, size=max(nxt - n, 1)) if ideal_noise
             else no_noise)
        if not cont and n % per_ctrl == 0 and n < n_steps:
            u_hold = _sample(ctrl, path, n, t, s, rec, zref, w, compute_times)
        dk.run_span(n, nxt, n == n_steps, s, u_hold, held, vals, par, K, road, w, st,
                    A0, Ath, B, C, L, rec, events, acc, work)
        if n == n_steps:
            break
        n = nxt
        if progress is not None and n / n_steps - last_report >= 0.05:
            last_report = n / n_steps
            progress(last_report)
    n_ev = int(acc[0])
    log = {"events": events[:min(n_ev, MAX_EVENTS)].copy(), "n_events": n_ev,
           "time_in_lash_s": float(acc[1]), "capped_steps": int(acc[2]),
           "frames": path.counts() if path.net else None}
    return dict(zip(FIELDS, rec, strict=True)), compute_times, log


def dk_region(phi: float, a: float) -> int:
    """Contact mode of the initial twist (0 when there is no lash)."""
    if a <= 0:
        return 0
    return 1 if phi > a else (-1 if phi < -a else 0)


def _sample(ctrl: Any, path: _Path, n: int, t: float, s: np.ndarray, rec: np.ndarray,
            zref: np.ndarray, w: np.ndarray, times: list[float]) -> np.ndarray:
    """One controller sample: sensor reading, measurement frame, control, command frame.
    Returns the new commanded input."""
    k = n // path.per_ctrl
    x_meas = s[:3] - zref
    vals = path.vals
    if path.sampled:
        if path._ppr > 0 and n > 0:   # the kernel's count difference (Path.reading)
            y = float(path.acc[dk.ACC_READING])
            if path.noise > 0:
                y += path.sensor_noise[k]
        else:
            y = path.reading(n, s, path.acc)
        if path.net:
            vals[k, 0] = path.meas[k] = y
            k0 = path.held_meas[n]   # the frame in force now (maybe this one, delay 0)
            path.y_abs = path.meas[k0]
            path.stamp = k0 * path.per_ctrl * path.dt if k0 >= 0 else -math.inf
        else:
            path.y_abs, path.stamp = y, t
            vals[0, 0] = y
        x_meas[1] = path.y_abs - path.zref1
        age = t - path.stamp
    else:
        x_meas[1] += w[0]
        age = 0.0
    hook = path.hook
    if hook is not None:
        hook(Measurement(path.stamp if path.sampled else t, float(x_meas[1] + zref[1]), age,
                         path.command_delay_s))
    tc = time.perf_counter()
    u = ctrl.control(k, t, s[dk.NP:].copy(), x_meas)
    times.append(time.perf_counter() - tc)
    check_interrupt()
    u_hold = np.ascontiguousarray(u, dtype=float).reshape(-1)
    if u_hold.shape[0] == 1:
        vals[k if path.net else 0, 1] = u_hold[0]
    else:
        vals[k if path.net else 0, 1:] = u_hold
    return u_hold


EVENTS_IN_INFO = 2000
"""Events listed in the result's ``info["driveline"]["events"]`` (all are counted)."""


def run_driveline(setup: Any, ctrl: Any, n_steps: int, per_sample: int, per_ctrl: int,
                  progress: Callable[[float], None] | None = None
                  ) -> tuple[dict[str, np.ndarray], list[float], dict[str, Any]]:
    """:func:`driveline_loop` after the kernel's warm-up, with the log as plain data for the
    result's ``info["driveline"]``: the configuration, the events (list of dicts, at most
    :data:`EVENTS_IN_INFO`), their number, the time in the gap (s), the capped steps and the
    frame counts."""
    warmup()
    rec, times, log = driveline_loop(setup, ctrl, n_steps, per_sample, per_ctrl, progress)
    ev = log.pop("events")
    contact = np.abs(ev[:, 1]) == 1
    log["n_contacts"] = int(np.sum(contact))
    log["n_separations"] = int(np.sum(np.abs(ev[:, 1]) == 2))
    log["impact_velocity_max_rad_s"] = float(np.max(np.abs(ev[contact, 2]), initial=0.0))
    log["events"] = [dict(zip(dk.EVENT_FIELDS, map(float, row), strict=True))
                     for row in ev[:EVENTS_IN_INFO]]
    log["config"] = setup.config.driveline.to_dict()
    return rec, times, log


_WARM = False


def warmup() -> float:
    """Compile (or load) the driveline kernel once per process; returns the time it took (s)."""
    global _WARM
    if _WARM:
        return 0.0
    t0 = time.perf_counter()
    z33 = np.zeros((3, 3))
    ns = dk.NP + 3
    dk.run_span(0, 0, False, np.zeros(ns), np.zeros(1), np.zeros((2, 1), dtype=np.int64),
                np.zeros((1, 2)), np.zeros(dk.NPAR), np.zeros((1, 3)), np.zeros((4, 1)),
                np.zeros(1), np.zeros(1), z33, z33, np.zeros((3, 1)), np.zeros((1, 3)),
                np.zeros((2, 3, 1)), np.zeros((len(FIELDS), 1)),
                np.zeros((1, len(dk.EVENT_FIELDS))), np.zeros(4), np.zeros(dk.work_size(ns, 1)))
    _WARM = True
    return time.perf_counter() - t0


__all__ = ["FIELDS", "Measurement", "driveline_loop", "run_driveline", "warmup"]
