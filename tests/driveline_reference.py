"""The driveline loop as it was before the per-sample work moved into the kernel (commit
465bdbd): a test oracle for :mod:`camt_mpc.sim.driveline_engine` (the optimised loop must give
the same trajectories bit for bit). Not part of the package."""


from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError, check_interrupt
from camt_mpc.model.driveline import encoder_speed
from camt_mpc.model.plant import plant_constants
from camt_mpc.sim import driveline_kernel as dk
from camt_mpc.sim.driveline_engine import Measurement
from camt_mpc.sim.engine import (
    _CONT,
    _DT,
    _HI,
    _KNOM,
    _KSS,
    _LO,
    _PC,
    _TM,
    _UMAX,
    _WN,
    _Z0,
    RECORD_FIELDS,
    ReferenceTracker,
    compiled_gain,
    initial_estimate,
    observer_of,
    road_tables,
)
from camt_mpc.sim.network import COMMAND, LOST, MEASUREMENT, Link, winners

FIELDS = RECORD_FIELDS + dk.EXTRA_FIELDS
"""Rows of the driveline loop's record."""

MAX_EVENTS = 20_000
"""Events kept in the log (more are counted, not stored)."""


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


class _Path:
    """Sensor and links of one run: the measurement the observer and controller see and the
    input the inverter holds, per grid step of a sample interval."""

    def __init__(self, setup: Any, n_steps: int, per_ctrl: int,
                 rng: np.random.Generator) -> None:
        cfg = setup.config
        dl = cfg.driveline
        self.dt = dt = cfg.simulation.dt_s
        self.noise = cfg.simulation.noise_std
        self.rng = rng
        self.per_ctrl = max(per_ctrl, 1)
        self.enc = dl.encoder(cfg.controller.T)
        self.n_w = int(round(self.enc.window_s / dt))
        self._ppr = float(self.enc.counts_per_rev)
        self._res = self.enc.resolution if self._ppr > 0 else 0.0
        self._row_theta = len(RECORD_FIELDS)
        self.sampled = dl.sensor_counts_per_rev > 0 or dl.has_network
        self.net = dl.has_network
        self.command_delay_s = dl.command_delay_s
        n_frames = (n_steps - 1) // self.per_ctrl + 1 if self.net else 0   # n < n_steps
        t_send = np.arange(n_frames) * self.per_ctrl * dt
        seed = cfg.simulation.seed
        self.meas_arr = Link(dl.measurement_delay_s, dl.measurement_jitter_s, dl.frame_loss,
                             dt, seed, MEASUREMENT).schedule(t_send)
        self.cmd_arr = Link(dl.command_delay_s, dl.command_jitter_s, dl.frame_loss, dt, seed,
                            COMMAND).schedule(t_send)
        self._win = {MEASUREMENT: winners(self.meas_arr), COMMAND: winners(self.cmd_arr)}
        self.held_meas = _held(self._win[MEASUREMENT][0], n_steps)
        self.held_cmd = _held(self._win[COMMAND][0], n_steps)
        self.meas_vals = np.full(n_frames + 1, math.nan)   # last slot: nothing received yet
        self.cmd_vals = np.zeros((n_frames + 1, setup.model.m))
        self.y_abs = math.nan
        self.stamp = -math.inf

    def reading(self, n: int, s: np.ndarray, rec: np.ndarray) -> float:
        """The sensor's wheel speed (rad/s) at grid point ``n`` (plus one noise draw)."""
        if self._ppr > 0:
            if n == 0:
                y = math.floor(s[1] / self._res) * self._res
            else:
                back = self.n_w if n >= self.n_w else n
                y = encoder_speed(s[3], rec[self._row_theta, n - back], self._ppr,
                                  back * self.dt)
        else:
            y = float(s[1])
        if self.noise > 0:
            y += float(self.rng.normal(0.0, self.noise))
        return y

    def measurement_steps(self, n: int, nxt: int, y_none: float) -> np.ndarray:
        """Held measurement on the steps ``n .. nxt - 1`` (``y_none`` before any frame); the
        one in force at ``n`` becomes the controller's."""
        if not self.net:
            return np.full(1, self.y_abs)
        self.meas_vals[-1] = y_none
        k0 = int(self.held_meas[n])
        self.y_abs = float(self.meas_vals[k0])
        self.stamp = k0 * self.per_ctrl * self.dt if k0 >= 0 else -math.inf
        if nxt - 1 <= n or self.held_meas[nxt - 1] == k0:
            return np.full(1, self.y_abs)
        return self.meas_vals[self.held_meas[n:nxt]]

    def command_steps(self, n: int, nxt: int) -> np.ndarray:
        """Input the inverter holds on the steps ``n .. nxt - 1`` (0 before any frame)."""
        k0 = self.held_cmd[n]
        if nxt - 1 <= n or self.held_cmd[nxt - 1] == k0:
            return self.cmd_vals[k0:k0 + 1] if k0 >= 0 else self.cmd_vals[-1:]
        return self.cmd_vals[self.held_cmd[n:nxt]]

    def counts(self) -> dict[str, dict[str, int]]:
        """Frames sent, lost and discarded per direction."""
        out = {}
        for name, d, arr in (("measurement", MEASUREMENT, self.meas_arr),
                             ("command", COMMAND, self.cmd_arr)):
            out[name] = {"sent": int(len(arr)), "lost": int(np.sum(arr == LOST)),
                         "late": int(self._win[d][1])}
        return out


def _held(win: dict[int, int], n_steps: int) -> np.ndarray:
    """Frame in force at every grid point from the winners (newest frame wins; -1: none)."""
    held = np.full(n_steps + 1, -1, dtype=np.int64)
    for n, k in win.items():
        if n <= n_steps:
            held[n] = k
    return np.maximum.accumulate(held)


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
    obs = observer_of(setup, ctrl)
    _, _, _, A0, Ath, B, C, L = obs.kernel_args()
    road = np.ascontiguousarray(np.vstack(road_tables(setup, n_steps, dt)))
    cont = per_ctrl == 0
    gain = compiled_gain(ctrl) if cont else None
    if cont and gain is None:
        raise ValueError("a continuous controller needs continuous_gain for the compiled loop")
    if cont and (dl.has_network or dl.sensor_counts_per_rev > 0):
        raise ConfigError("baseline.period_s", cfg.baseline.period_s,
                          "> 0 (a sampled law) with a sensor or a network in [driveline]: a "
                          "continuous-time law has no samples to send")
    K, u_max = gain if gain is not None else (np.zeros((1, 3)), np.zeros(1))
    par = _params(setup, obs, cont, (K, u_max))
    rng = np.random.default_rng(sim.seed)
    path = _Path(setup, n_steps, per_ctrl, rng)
    hook = getattr(ctrl, "receive", None)
    path.hook = hook if callable(hook) else None
    no_noise = np.zeros(max(per_sample, per_ctrl, 1))
    nan_y = np.full(1, math.nan)
    tracker = ReferenceTracker(cfg)
    ss_in_par = None
    z0 = np.array(cfg.initial.state, dtype=float)
    T0 = tracker.ss.T_m   # the lag starts at the steady torque of the first reference
    s = np.concatenate([z0, [0.0, T0], initial_estimate(cfg, obs)])
    st = np.array([float(dk_region(z0[2], dl.backlash.half))])
    events = np.empty((MAX_EVENTS, len(dk.EVENT_FIELDS)))
    acc = np.zeros(3)
    u_hold = np.zeros(m)
    u_pls = np.zeros((1, m))
    y_abss = nan_y
    rec = np.empty((len(FIELDS), n_steps + 1))
    compute_times: list[float] = []
    last_report = -1.0
    n = 0
    while True:
        t = n * dt
        if n % per_sample == 0:
            s[dk.NP:] = tracker.update(t, s[dk.NP:], ctrl)
        ss = tracker.ss
        if ss is not ss_in_par:
            zref = ss.z
            par[[_TM, _WN, _KSS]] = ss.T_m, ss.w_nominal, ss.k_a
            par[_Z0:_Z0 + 3] = zref
            ss_in_par = ss
        if n == n_steps:
            nxt = n
        else:
            nxt = min(n_steps, (n // per_sample + 1) * per_sample)
            if not cont:
                nxt = min(nxt, (n // per_ctrl + 1) * per_ctrl)
        steps = nxt - n
        w = (rng.normal(0.0, sim.noise_std, size=max(steps, 1))
             if sim.noise_std > 0 and not path.sampled else no_noise)
        if not cont and n % per_ctrl == 0 and n < n_steps:
            u_hold = _sample(ctrl, path, n, t, s, rec, zref, w, compute_times)
        if path.net:
            y_abss = path.measurement_steps(n, nxt, float(zref[1]))
            u_pls = path.command_steps(n, nxt)
        else:
            y_abss = np.full(1, path.y_abs) if path.sampled else nan_y
            u_pls = u_hold.reshape(1, m)
        dk.run_segment(n, nxt, n == n_steps, s, u_hold, u_pls, y_abss, par, K, road, w, st,
                       A0, Ath, B, C, L, rec, events, acc)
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
    if path.sampled:
        y = path.reading(n, s, rec)
        if path.net:
            path.meas_vals[k] = y
            path.measurement_steps(n, n + 1, float(zref[1]))
        else:
            path.y_abs, path.stamp = y, t
        x_meas[1] = path.y_abs - zref[1]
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
    if path.net:
        path.cmd_vals[k] = u_hold
    return u_hold


