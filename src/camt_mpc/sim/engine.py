"""Compiled closed loop: the plant (2) and the observer (28) integrated in numba between samples.

The sampled controller is still called from Python once per sample (zero-order hold); the
kernel :func:`run_interval` then integrates the RK4 steps up to the next event (a sample of the
controller or a reference check) with ``u`` held, writing every RK4 grid point into the record
array. It evaluates the *same* compiled right-hand sides the Python classes call
(:func:`camt_mpc.model.plant.plant_rhs`, :func:`camt_mpc.control.observer.observer_rhs`), so
there is one definition of the equations. A continuous-time controller that exposes
``continuous_gain = (K, u_max)`` (saturated linear feedback ``u = sat(K x~)`` on the true error
state, evaluated at every RK4 stage) is evaluated inside the kernel too; any other continuous
controller needs the Python loop (:func:`camt_mpc.sim.closed_loop.simulate` with
``engine="python"``, chosen automatically).

Road conditions are piecewise constant with switch times on the grid: they are tabulated per
RK4 step (at mid-step for the integration, at the grid point for the record). Measurement noise
keeps the Python loop's random stream: one ``rng.normal(0, noise)`` per RK4 step, drawn per
interval as an array in the same order.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from camt_mpc.control.observer import observer_rhs
from camt_mpc.errors import check_interrupt
from camt_mpc.jit import jit
from camt_mpc.model.lpv import SteadyState, steady_state, theta_hat_clipped
from camt_mpc.model.plant import plant_constants, plant_rhs

RECORD_FIELDS = (
    "t", "omega_m", "omega_w", "phi", "omega_m_ref", "omega_w_ref", "phi_ref",
    "x1", "x2", "x3", "xhat1", "xhat2", "xhat3", "u", "T_m", "T_m_ref", "theta", "theta_hat",
    "w_eff", "T_road", "est_err_norm",
)
"""Fields recorded at every RK4 grid point (rows of the kernel's record array, in order)."""


class ReferenceTracker:
    """The steady-state reference in force and its switches at sample instants.

    A change of ``(omega_w*, domega_w*/dt)`` switches ``(omega_w*, T_m*, z*)`` and shifts the
    observer's error coordinates by ``-(z*_new - z*_old)`` (see :mod:`camt_mpc.sim.closed_loop`).
    """

    def __init__(self, config: Any) -> None:
        self.vehicle = config.vehicle
        self.nominal = config.road.nominal
        self.ref = config.reference
        self.a_cur = self.ref.accel_at(0.0)
        self.ss: SteadyState = steady_state(self.vehicle, self.nominal, self.ref.at(0.0),
                                            self.a_cur)

    def update(self, t: float, xhat: np.ndarray, ctrl: Any) -> np.ndarray:
        """Apply a reference change at time ``t`` (s); return the (shifted) estimate."""
        w_ref, a_ref = self.ref.at(t), self.ref.accel_at(t)
        if w_ref != self.ss.omega_w or a_ref != self.a_cur:
            new = steady_state(self.vehicle, self.nominal, w_ref, a_ref)
            self.a_cur = a_ref
            shift = new.z - self.ss.z
            xhat = np.array(xhat, dtype=float)
            xhat[:shift.size] -= shift   # an augmented estimate keeps its extra states
            ctrl.shift_reference(shift)
            self.ss = new
        return xhat


def road_tables(setup: Any, n_steps: int, dt: float) -> tuple[np.ndarray, ...]:
    """``(k_a, w_load)`` of the true plant per grid point, at mid-step and at the point.

    Returns
    -------
    ka_mid, wl_mid, ka_rec, wl_rec : ndarray (n_steps + 1,)
        N m s^2/rad^2 and N m; ``*_mid[n]`` holds on step ``[n dt, (n + 1) dt)``.
    """
    vp, road = setup.plant.vehicle, setup.plant.road
    starts = np.array([t for t, _ in road.segments])
    ka = np.array([vp.k_a(c) for _, c in road.segments])
    wl = np.array([vp.w_load(c) for _, c in road.segments])
    t = np.arange(n_steps + 1) * dt
    i_mid = np.searchsorted(starts, t + 0.5 * dt, side="right") - 1
    i_rec = np.searchsorted(starts, t, side="right") - 1
    return ka[i_mid], wl[i_mid], ka[i_rec], wl[i_rec]


# indices into the parameter vector ``par`` of the kernels
_DT, _TM, _WN, _KSS, _Z0, _KNOM, _LO, _HI, _PC, _UMAX, _CONT = 0, 1, 2, 3, 4, 7, 8, 9, 10, 16, 17
_NPAR = 18


@jit
def _stage(s, u_hold, par, K, ka, wl, y_noise, A0, Ath, B, C, L, out, u, y, zref):
    """Derivative of the joint state ``[z, xhat]`` at one RK4 stage (into ``out``)."""
    m = u.shape[0]
    if par[_CONT] != 0.0:   # on the measured wheel speed (one measurement path)
        for r in range(m):
            acc = 0.0
            for j in range(3):
                acc += K[r, j] * (s[j] - zref[j] + (y_noise if j == 1 else 0.0))
            u[r] = min(max(acc, -par[_UMAX]), par[_UMAX])
    else:
        for r in range(m):
            u[r] = u_hold[r]
    d0, d1, d2 = plant_rhs(s[0], s[1], s[2], par[_TM] + u[0], par[_PC], par[_PC + 1],
                           par[_PC + 2], par[_PC + 3], par[_PC + 4], par[_PC + 5], ka, wl)
    out[0] = d0
    out[1] = d1
    out[2] = d2
    y[0] = s[1] - zref[1] + y_noise
    observer_rhs(s[3:], u, y, zref[1], par[_KNOM], par[_LO], par[_HI], A0, Ath, B, C, L,
                 out[3:])


@jit
def _record_point(rec, n, s, u0, par, zref, ka, wl):
    """Write grid point ``n`` into the record array (rows as :data:`RECORD_FIELDS`)."""
    x0, x1, x2 = s[0] - zref[0], s[1] - zref[1], s[2] - zref[2]
    T_m_ref = par[_TM]
    rec[0, n] = n * par[_DT]
    rec[1, n] = s[0]
    rec[2, n] = s[1]
    rec[3, n] = s[2]
    rec[4, n] = zref[0]
    rec[5, n] = zref[1]
    rec[6, n] = zref[2]
    rec[7, n] = x0
    rec[8, n] = x1
    rec[9, n] = x2
    rec[10, n] = s[3]
    rec[11, n] = s[4]
    rec[12, n] = s[5]
    rec[13, n] = u0
    rec[14, n] = T_m_ref + u0
    rec[15, n] = T_m_ref
    rec[16, n] = ka * (s[1] + zref[1])
    rec[17, n] = theta_hat_clipped(x1, zref[1], par[_KNOM], par[_LO], par[_HI])
    rec[18, n] = (wl - par[_WN]) + (ka - par[_KSS]) * zref[1] ** 2
    rec[19, n] = ka * s[1] * abs(s[1]) + wl
    e0, e1, e2 = x0 - s[3], x1 - s[4], x2 - s[5]
    rec[20, n] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)


@jit
def run_interval(n_a, n_b, record_end, s, u_hold, par, K, road, noise, A0, Ath, B, C, L, rec):
    """Record and integrate the RK4 steps ``n_a .. n_b - 1`` with ``u`` held (or the linear
    continuous law ``sat(K x~)`` when ``par[_CONT]`` is set); with ``record_end`` also record
    grid point ``n_b``.

    Parameters
    ----------
    s : ndarray (3 + n_obs,)
        Joint state ``[z, xhat]``, advanced in place (``xhat`` of the observer's dimension).
    u_hold : ndarray (m,)
        Held input (N m).
    par : ndarray (_NPAR,)
        ``dt``, ``T_m*``, ``w*``, ``k_a`` of the reference, ``z*`` (3), ``k_a,nom``,
        ``theta_lo``, ``theta_hi``, the plant constants (6, :func:`plant_constants`), ``u_max``
        of the continuous law and its flag.
    K : ndarray (1, 3)
        Gain of the continuous law.
    road : ndarray (4, n_steps + 1)
        ``k_a`` and ``w_load`` at mid-step, then at the grid point (:func:`road_tables`).
    noise : ndarray
        ``noise[n - n_a]`` is the measurement noise (rad/s) of step n.
    A0, Ath, B, C, L : ndarray
        Observer data (:meth:`LPVObserver.kernel_args`).
    rec : ndarray (len(RECORD_FIELDS), n_steps + 1)
    """
    m = u_hold.shape[0]
    ns = s.shape[0]
    u = np.empty(m)
    y = np.empty(1)
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    tmp = np.empty(ns)
    zref = par[_Z0:_Z0 + 3].copy()
    dt = par[_DT]
    h = 0.5 * dt
    cont = par[_CONT] != 0.0
    for n in range(n_a, n_b + 1):
        if n == n_b and not record_end:
            break
        if cont:
            acc = 0.0
            for j in range(3):
                acc += K[0, j] * (s[j] - zref[j] + (noise[n - n_a] if j == 1 else 0.0))
            u0 = min(max(acc, -par[_UMAX]), par[_UMAX])
        else:
            u0 = u_hold[0]
        _record_point(rec, n, s, u0, par, zref, road[2, n], road[3, n])
        if n == n_b:
            break
        ka, wl, yn = road[0, n], road[1, n], noise[n - n_a]
        _stage(s, u_hold, par, K, ka, wl, yn, A0, Ath, B, C, L, k1, u, y, zref)
        for j in range(ns):
            tmp[j] = s[j] + h * k1[j]
        _stage(tmp, u_hold, par, K, ka, wl, yn, A0, Ath, B, C, L, k2, u, y, zref)
        for j in range(ns):
            tmp[j] = s[j] + h * k2[j]
        _stage(tmp, u_hold, par, K, ka, wl, yn, A0, Ath, B, C, L, k3, u, y, zref)
        for j in range(ns):
            tmp[j] = s[j] + dt * k3[j]
        _stage(tmp, u_hold, par, K, ka, wl, yn, A0, Ath, B, C, L, k4, u, y, zref)
        for j in range(ns):
            s[j] = s[j] + (dt / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


_WARM = False


def warmup() -> float:
    """Load (or compile) the kernels once per process with the argument types of a run, so that
    this cost is not counted in a run's wall time; returns the time it took (s)."""
    global _WARM
    if _WARM:
        return 0.0
    t0 = time.perf_counter()
    z33 = np.zeros((3, 3))
    run_interval(0, 0, False, np.zeros(6), np.zeros(1), np.zeros(_NPAR), np.zeros((1, 3)),
                 np.zeros((4, 1)), np.zeros(1), z33, z33, np.zeros((3, 1)), np.zeros((1, 3)),
                 np.zeros((2, 3, 1)), np.zeros((len(RECORD_FIELDS), 1)))
    _WARM = True
    return time.perf_counter() - t0


def observer_of(setup: Any, ctrl: Any) -> Any:
    """The observer integrated with the plant: the controller's ``own_observer`` when it has
    one (an :class:`~camt_mpc.control.observer.LPVObserver` of any state dimension whose first
    three states estimate the error state, e.g. the disturbance-augmented observer of
    ``proposed-of``), else the scenario's."""
    own = getattr(ctrl, "own_observer", None)
    return setup.observer if own is None else own


def initial_estimate(cfg: Any, obs: Any) -> np.ndarray:
    """``xhat(0)``: the scenario's estimate, extra (augmented) states at 0."""
    x0 = np.zeros(obs.model.n)
    x0[:3] = np.asarray(cfg.initial.estimate, dtype=float)
    return x0


def compiled_gain(ctrl: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """``(K (m, 3), u_max (m,))`` of a continuous controller the kernel can evaluate, else None."""
    desc = getattr(ctrl, "continuous_gain", None)
    if desc is None:
        return None
    K, u_max = desc
    K = np.ascontiguousarray(np.atleast_2d(np.asarray(K, dtype=float)))
    if K.shape != (1, 3):
        return None
    return K, np.ascontiguousarray(np.broadcast_to(np.asarray(u_max, dtype=float), (1,)))


def next_stop(n: int, n_steps: int, per_sample: int, per_ctrl: int) -> int:
    """The next grid index at which a compiled loop returns to Python: the next sample of the
    reference and observer (every ``per_sample`` steps) or of a sampled controller (every
    ``per_ctrl`` steps, 0: continuous), ``n`` itself at the last grid point."""
    if n == n_steps:
        return n
    nxt = min(n_steps, (n // per_sample + 1) * per_sample)
    if per_ctrl:
        nxt = min(nxt, (n // per_ctrl + 1) * per_ctrl)
    return nxt


def load_steady_state(par: np.ndarray, ss: Any) -> np.ndarray:
    """Write the steady state (5) of the current reference (T_m*, nominal load, k_a, z*) into
    the kernel parameters ``par``; returns z*."""
    par[[_TM, _WN, _KSS]] = ss.T_m, ss.w_nominal, ss.k_a
    par[_Z0:_Z0 + 3] = ss.z
    return ss.z


def loop_inputs(setup: Any, ctrl: Any, n_steps: int,
                per_ctrl: int) -> tuple[Any, np.ndarray, bool, tuple[np.ndarray, np.ndarray]]:
    """What the ideal and the driveline compiled loops both read before they start: the
    observer that runs in the loop, the road tables on the RK4 grid (one row per table), whether
    the law is continuous (``per_ctrl == 0``) and its compiled gain ``(K, u_max)`` (zeros for a
    sampled law, which is called per sample instead).

    Raises
    ------
    ValueError
        A continuous controller without ``continuous_gain``.
    """
    obs = observer_of(setup, ctrl)
    dt = setup.config.simulation.dt_s
    road = np.ascontiguousarray(np.vstack(road_tables(setup, n_steps, dt)))
    cont = per_ctrl == 0
    gain = compiled_gain(ctrl) if cont else None
    if cont and gain is None:
        raise ValueError("a continuous controller needs continuous_gain for the compiled loop")
    return obs, road, cont, (gain if gain is not None else (np.zeros((1, 3)), np.zeros(1)))


def compiled_loop(setup: Any, ctrl: Any, n_steps: int, per_sample: int, per_ctrl: int,
                  progress: Callable[[float], None] | None = None
                  ) -> tuple[dict[str, np.ndarray], list[float]]:
    """Run the closed loop with the compiled integrator.

    Parameters
    ----------
    setup : ClosedLoopSetup
    ctrl : Controller
        Sampled (``per_ctrl > 0``), or continuous with a :func:`compiled_gain`.
    n_steps, per_sample, per_ctrl : int
        RK4 steps of the horizon, of a reference-check period ``T`` and of the controller
        period (0: continuous).
    progress : callable, optional
        Called with the completed fraction now and then.

    Returns
    -------
    rec : dict of ndarray
        The recorded fields (:data:`RECORD_FIELDS`) on the RK4 grid.
    compute_times : list of float
        Wall time (s) of every call of a sampled controller.
    """
    cfg = setup.config
    sim = cfg.simulation
    dt = sim.dt_s
    m = setup.model.m
    obs, road, cont, (K, u_max) = loop_inputs(setup, ctrl, n_steps, per_ctrl)
    k_nom, lo, hi, A0, Ath, B, C, L = obs.kernel_args()
    par = np.zeros(_NPAR)
    par[[_DT, _KNOM, _LO, _HI, _UMAX, _CONT]] = dt, k_nom, lo, hi, u_max[0], float(cont)
    par[_PC:_PC + 6] = plant_constants(setup.plant.vehicle)
    rng = np.random.default_rng(sim.seed)
    noise = sim.noise_std
    no_noise = np.zeros(max(per_sample, per_ctrl, 1))
    tracker = ReferenceTracker(cfg)
    ss_in_par = None
    s = np.concatenate([np.array(cfg.initial.state, dtype=float),
                        initial_estimate(cfg, obs)])
    u_hold = np.zeros(m)
    rec = np.empty((len(RECORD_FIELDS), n_steps + 1))
    compute_times: list[float] = []
    last_report = -1.0
    n = 0
    while True:
        t = n * dt
        if n % per_sample == 0:
            s[3:] = tracker.update(t, s[3:], ctrl)
        ss = tracker.ss
        if ss is not ss_in_par:
            zref, ss_in_par = load_steady_state(par, ss), ss
        nxt = next_stop(n, n_steps, per_sample, per_ctrl)
        steps = nxt - n
        # one draw per step, and one for the last grid point (as the Python loop draws)
        w = rng.normal(0.0, noise, size=max(steps, 1)) if noise > 0 else no_noise
        if not cont and n % per_ctrl == 0 and n < n_steps:
            x_meas = s[:3] - zref
            x_meas[1] += w[0]   # one measurement path: x[1] is the measured output
            tc = time.perf_counter()
            u = ctrl.control(n // per_ctrl, t, s[3:].copy(), x_meas)
            compute_times.append(time.perf_counter() - tc)
            check_interrupt()   # a signal whose exception compiled code swallowed
            u_hold = np.ascontiguousarray(u, dtype=float).reshape(-1)
        run_interval(n, nxt, n == n_steps, s, u_hold, par, K, road, w, A0, Ath, B, C, L, rec)
        if n == n_steps:
            break
        n = nxt
        if progress is not None and n / n_steps - last_report >= 0.05:
            last_report = n / n_steps
            progress(last_report)
    return dict(zip(RECORD_FIELDS, rec, strict=True)), compute_times


__all__ = ["RECORD_FIELDS", "ReferenceTracker", "compiled_gain", "compiled_loop",
           "initial_estimate", "load_steady_state", "next_stop", "observer_of", "road_tables",
           "run_interval", "warmup"]
