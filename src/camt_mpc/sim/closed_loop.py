"""Hybrid closed loop: continuous plant and observer, sampled controller with zero-order hold.

The nonlinear plant (2)-(3) and the observer (28) are integrated *together* with fixed-step RK4
(step ``dt_s``, 1 ms by default). The MPC samples ``xhat(kT)`` every ``T``, applies
``u(k) = sat(F(k-1) xhat(k))`` over ``[kT, (k+1)T)`` and computes ``F(k)`` for the next sample,
as in (14). The baseline [4] acts continuously on the true state (or sampled with its own
period). The motor torque is ``T_m = T_m* + u``. A ``[plant]`` section of the scenario makes the
simulated vehicle differ from the nominal one the controller and observer are built on (model
mismatch, for robustness studies).

A reference change at a sample instant switches ``(omega_w*, T_m*, z*)`` and shifts the
observer's error coordinates ``xhat <- xhat - (z*_new - z*_old)``, so that the estimated
absolute state is continuous. Road conditions are constant over each RK4 step (their switch
times are on the grid). Optional white measurement noise on y uses a seeded generator.

Two integrators give the same trajectories (to rounding): the compiled loop of
:mod:`camt_mpc.sim.engine` (default; numba between samples, the controller called from Python
once per sample) and the pure-Python loop below (``engine="python"``; one Python call per RK4
stage). Both evaluate the one definition of the equations,
:func:`camt_mpc.model.plant.plant_rhs` and :func:`camt_mpc.control.observer.observer_rhs`.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from camt_mpc.control.observer import LPVObserver
from camt_mpc.errors import CamtMpcError, ConfigError, check_interrupt
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel, SteadyState
from camt_mpc.model.plant import CAMTPlant, rhs_with_conditions
from camt_mpc.online.problem import OnlineProblemSettings
from camt_mpc.paper import PAPER_L
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
from camt_mpc.sim.config import ScenarioConfig
from camt_mpc.sim.design_inputs import design_input_error
from camt_mpc.sim.engine import (
    RECORD_FIELDS,
    ReferenceTracker,
    compiled_gain,
    compiled_loop,
    initial_estimate,
    observer_of,
)
from camt_mpc.sim.engine import warmup as warmup_engine
from camt_mpc.sim.registry import get_controller
from camt_mpc.sim.results import SimulationResult
from camt_mpc.sim.stepcheck import check_integration_step

ProgressFn = Callable[[float], None]

CONTROLLER_KINDS = ("proposed", "proposed-of", "baseline", "lqr", "pi", "linear-mpc", "nmpc")
"""The package's own controllers (every registered name:
:func:`camt_mpc.sim.registry.controller_names`)."""

ENGINES = ("compiled", "python")
"""Closed-loop integrators of :func:`simulate`."""


class Controller(Protocol):
    """The interface every controller offers to the simulator (MPC, baseline, peers).

    ``period_s > 0``: :meth:`control` is called at the sample instants and its output held
    (zero-order hold); ``period_s == 0``: it is called at every RK4 stage (continuous feedback,
    ``k = -1``). Optional attributes ``records`` (per-sample log) and ``problem_log`` are
    collected into the result when present. A continuous controller whose law is saturated
    linear feedback on the true error state exposes ``continuous_gain = (K, u_max)`` (``K`` of
    shape (1, 3), ``u = clip(K x~, -u_max, u_max)``) so that the compiled loop evaluates it
    itself; other continuous controllers run in the Python loop.

    One measurement path (docs/driveline.md section 5): the wheel-speed entry ``x[1]`` of the
    ``x`` given to :meth:`control` (and to a continuous gain) is the *measured* output ``y`` (noise,
    and a scenario's ``[driveline]`` sensor and network), the same signal the observer runs on;
    ``x[0]`` and ``x[2]`` are the true motor speed and twist. An optional method
    ``receive(measurement)`` is called before :meth:`control` in the driveline loop with a
    :class:`camt_mpc.sim.driveline_engine.Measurement` (time stamp, age, known command delay).
    """

    name: str
    period_s: float
    u_max: float | np.ndarray
    """Input bound (N m) the controller saturates at (used by the saturation metrics)."""
    estimator: str | None
    """Name of the state estimator whose output the law uses (``None``: the law uses the true
    state or the measurement only); the estimation metrics are reported only when set."""

    def control(self, k: int, t: float, xhat: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Input u (N m) from the estimate ``xhat`` and the true error state ``x``."""
        ...

    def reset(self) -> None:
        """Return to the initial internal state."""
        ...

    def shift_reference(self, dx: np.ndarray) -> None:
        """The error coordinates jumped by ``-dx`` (reference change)."""
        ...


@dataclass
class ClosedLoopSetup:
    """Everything a run needs, built from a scenario (see :func:`build`).

    Attributes
    ----------
    config : ScenarioConfig
    plant : CAMTPlant
    model : PolytopicErrorModel
    observer : LPVObserver
    observer_source : str
        ``"paper (51)"``, ``"theorem2"`` or ``"explicit"``.
    eps : float or None
        The epsilon used in (50).
    design : object or None
        The offline :class:`camt_mpc.design.ObserverDesign` when one was computed.
    """

    config: ScenarioConfig
    plant: CAMTPlant
    model: PolytopicErrorModel
    observer: LPVObserver
    observer_source: str
    eps: float | None
    design: object | None = None

    def online_settings(self) -> OnlineProblemSettings:
        """Online problem settings of the scenario."""
        c = self.config.controller
        R = c.R_weight if c.R_weight is not None else 1.0 / c.u_max**2
        return OnlineProblemSettings(
            T=c.T, u_max=[c.u_max], w_max=[c.w_max], L_weight=np.diag(c.L_weight_diag),
            R_weight=np.array([[R]]), alpha=c.alpha, eps=self.eps, q_min=c.q_min,
            state_scale=c.state_scale)

    def make_controller(self, kind: str, solver: str | None = None,
                        tol: Tolerances = DEFAULT_TOLERANCES) -> Controller:
        """The registered controller ``kind`` built for this scenario
        (:mod:`camt_mpc.sim.registry`; the package's own: ``"proposed"``, ``"proposed-of"``,
        ``"baseline"``, ``"lqr"``, ``"pi"``, ``"linear-mpc"``, ``"nmpc"``). An unknown name is
        a :class:`~camt_mpc.errors.ConfigError` listing the registered ones."""
        return get_controller(kind).factory(self, solver, tol)


def build(config: ScenarioConfig, tol: Tolerances = DEFAULT_TOLERANCES) -> ClosedLoopSetup:
    """Build plant, polytopic model, observer and epsilon from a scenario.

    Parameters
    ----------
    config : ScenarioConfig
        A validated scenario (:func:`camt_mpc.load_scenario`).
    tol : Tolerances
        Numerical tolerances of the offline designs (Theorem 2 gains when
        ``observer.gains = "design"``, the epsilon GEVP when ``controller.eps = "design"``).

    Returns
    -------
    ClosedLoopSetup
        Plant, polytopic model on the theta box (N m s/rad), observer and epsilon, ready for
        :func:`simulate`.

    Raises
    ------
    ConfigError
        A design failed; the message names the input that differs from the paper's.
    """
    plant = CAMTPlant(config.true_vehicle, config.road)
    box = ParameterBox(*config.observer.theta_bounds)
    model = PolytopicErrorModel.from_vehicle(config.vehicle, box)
    k_a_nom = config.vehicle.k_a(config.road.nominal)
    design = None
    obs = config.observer
    if obs.gains == "paper":
        L, source = np.array(PAPER_L), "paper (51)"
    elif obs.gains == "explicit":
        L, source = np.array(obs.L), "explicit"
    else:
        from camt_mpc.design import theorem2

        try:
            design = theorem2(model, tol, refine_gain=obs.refine_gain)
        except CamtMpcError as err:
            raise design_input_error(config, "Theorem 2 observer design", err) from None
        L, source = np.asarray(design.L), "theorem2"
    if obs.theta_auto and obs.gains != "design":   # the computed box must be certified
        from camt_mpc.sim.design_box import check_box_certified
        check_box_certified(config, model, L)
    check_integration_step(config, L, observer_model=model)
    eps = config.controller.eps
    if eps == "design":
        from camt_mpc.design import design_epsilon

        try:
            eps_res = design_epsilon(model, np.asarray(L), tol=tol)
        except CamtMpcError as err:
            raise design_input_error(config, "epsilon GEVP design", err) from None
        eps = float(eps_res.epsilon)
    return ClosedLoopSetup(config, plant, model, LPVObserver(model, L, k_a_nom), source,
                           eps, design)


def simulate(setup: ClosedLoopSetup, kind: str | Controller = "proposed",
             solver: str | None = None,
             progress: ProgressFn | None = None, tol: Tolerances = DEFAULT_TOLERANCES,
             engine: str = "compiled") -> SimulationResult:
    """Run one closed loop and return its :class:`~camt_mpc.sim.results.SimulationResult`.

    Parameters
    ----------
    setup : ClosedLoopSetup
        From :func:`build`.
    kind : str or Controller
        ``"proposed"``, ``"baseline"``, or any object implementing :class:`Controller`.
    solver : str, optional
        Override the scenario's online solver (``"ipm"``, ``"reference"``, ``"clarabel"``).
    progress : callable, optional
        Called with the completed fraction in [0, 1] now and then.
    tol : Tolerances
        Numerical tolerances of the controller built from a name.
    engine : {"compiled", "python"}
        ``"compiled"`` integrates plant and observer between samples in numba
        (:mod:`camt_mpc.sim.engine`); ``"python"`` is the pure-Python RK4 loop (one Python call
        per stage). A continuous-time controller without ``continuous_gain`` always runs in
        the Python loop. ``info["engine"]`` records the loop used.

    Returns
    -------
    SimulationResult
        Trajectories (SI units: rad/s, rad, N m, s), the MPC's per-sample log, metrics.
    """
    if engine not in (*ENGINES, "driveline"):   # "driveline": the event loop, forced
        raise ConfigError("engine", engine, f"one of {', '.join(ENGINES)}")
    cfg = setup.config
    sim = cfg.simulation
    if isinstance(kind, str):
        ctrl = setup.make_controller(kind, solver, tol)
    else:
        ctrl, kind = kind, kind.name
    ctrl.reset()
    model = setup.model
    obs = observer_of(setup, ctrl)
    dt = sim.dt_s
    n_steps = int(round(sim.t_end_s / dt))
    per_sample = int(round(cfg.controller.T / dt))
    continuous = ctrl.period_s == 0
    per_ctrl = 0 if continuous else int(round(ctrl.period_s / dt))
    if not continuous and abs(per_ctrl * dt - ctrl.period_s) > 1e-9:
        raise ConfigError("controller period", ctrl.period_s,
                          f"a multiple of simulation.dt_s = {dt} s")
    K = compiled_gain(ctrl)[0] if continuous and compiled_gain(ctrl) is not None else None
    if K is not None or obs is not setup.observer:
        # the step must resolve A + B K and the modes of an observer the controller brings
        check_integration_step(cfg, np.asarray(obs.L), K, observer_model=obs.model)
    if engine == "compiled" and continuous and compiled_gain(ctrl) is None:
        engine = "python"
    engine_warm_s = 0.0
    if engine == "compiled":
        engine_warm_s = warmup_engine()  # numba cache load / compile, once per process, not
        # counted as wall time (0 after the first run of the process)
    dl_info = None
    if cfg.driveline.active or engine == "driveline":   # docs/driveline.md
        from camt_mpc.sim.driveline_engine import run_driveline
        from camt_mpc.sim.driveline_engine import warmup as warmup_driveline
        engine = "driveline"
        engine_warm_s += warmup_driveline()   # its kernel's compile / cache load, not timed
    t0_wall, t0_cpu = time.perf_counter(), time.thread_time()
    if engine == "driveline":
        rec, compute_times, dl_info = run_driveline(setup, ctrl, n_steps, per_sample, per_ctrl,
                                                    progress)
    elif engine == "compiled":
        rec, compute_times = compiled_loop(setup, ctrl, n_steps, per_sample, per_ctrl, progress)
    else:
        rec, compute_times = _python_loop(setup, ctrl, n_steps, per_sample, per_ctrl, progress)
    if progress is not None:
        progress(1.0)
    wall = time.perf_counter() - t0_wall
    cpu = time.thread_time() - t0_cpu   # this thread's CPU time: not the other jobs' load
    records = list(getattr(ctrl, "records", []))
    info = {
        "controller": kind,
        "solver": getattr(ctrl, "solver_name", None),
        "observer_gains": ("augmented (OF4)" if obs is not setup.observer
                           else setup.observer_source),
        "observer_L": np.asarray(obs.L)[:, :, 0].tolist(),
        "eps": setup.eps,
        "theta_bounds": list(model.box.lo + model.box.hi),
        "baseline_K": (ctrl.K[0].tolist() if hasattr(ctrl, "K") else None),
        "u_max": float(np.max(ctrl.u_max)),
        "estimator": getattr(ctrl, "estimator", None),
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "engine": engine,
        "solver_setup_s": getattr(ctrl, "setup_time_s", None),
        "warmup_ms": getattr(ctrl, "warmup_ms", None),   # kernels' first calls, before the loop
        "engine_warmup_ms": 1e3 * engine_warm_s,
    }
    if dl_info is not None:
        info["driveline"] = dl_info
    if callable(getattr(ctrl, "result_info", None)):
        info.update(ctrl.result_info())
    result = SimulationResult(config=cfg, controller=kind, data=rec, mpc_records=records,
                              info=info, problem_log=list(getattr(ctrl, "problem_log", [])),
                              compute_times_s=np.asarray(compute_times))
    result.check_finite()  # a non-finite run is an error, never a metric
    n_bug = sum(1 for x in records if getattr(x, "branch", "") == "internal_error")
    if n_bug:   # a bug, warned about apart from the numerical fallbacks (mpc.Branch)
        warnings.warn(f"{kind}: {n_bug} sample(s) ended in internal_error (an unexpected "
                      "exception; F(k-1) kept): see SimulationResult.warnings()",
                      RuntimeWarning, stacklevel=2)
    return result


def _python_loop(setup: ClosedLoopSetup, ctrl: Controller, n_steps: int, per_sample: int,
                 per_ctrl: int, progress: ProgressFn | None
                 ) -> tuple[dict[str, np.ndarray], list[float]]:
    """The pure-Python RK4 loop (reference for :func:`camt_mpc.sim.engine.compiled_loop`,
    same arguments and returns); it calls the plant and observer right-hand sides once per
    RK4 stage and a continuous controller at every stage."""
    cfg = setup.config
    sim = cfg.simulation
    vp = setup.plant.vehicle   # what the plant is (differs under a [plant] override)
    road = setup.plant.road
    obs = observer_of(setup, ctrl)
    dt = sim.dt_s
    rng = np.random.default_rng(sim.seed)
    noise = sim.noise_std
    tracker = ReferenceTracker(cfg)
    ss = tracker.ss
    z = np.array(cfg.initial.state, dtype=float)
    xhat = initial_estimate(cfg, obs)
    u_hold = np.zeros(setup.model.m)
    rec = {name: np.empty(n_steps + 1) for name in RECORD_FIELDS}
    compute_times: list[float] = []
    last_report = -1.0
    continuous = per_ctrl == 0

    def u_at(zz: np.ndarray, xh: np.ndarray) -> np.ndarray:
        if continuous:
            x_meas = zz - ss.z
            x_meas[1] += y_noise   # one measurement path: x[1] is the measured output
            return ctrl.control(-1, t, xh, x_meas)
        return u_hold

    def total_rhs(s: np.ndarray) -> np.ndarray:
        zz, xh = s[:3], s[3:]
        u = u_at(zz, xh)
        dz = rhs_with_conditions(vp, cond, zz, ss.T_m + float(u[0]))
        y = np.array([zz[1] - ss.omega_w + y_noise])
        return np.concatenate([dz, obs.rhs(xh, u, y, ss.omega_w)])

    for n in range(n_steps + 1):
        t = n * dt
        if n % per_sample == 0:
            xhat = tracker.update(t, xhat, ctrl)
            ss = tracker.ss
        y_noise = float(rng.normal(0.0, noise)) if noise > 0 else 0.0
        if not continuous and n % per_ctrl == 0 and n < n_steps:
            x_meas = z - ss.z
            x_meas[1] += y_noise   # one measurement path: x[1] is the measured output
            tc = time.perf_counter()
            u_hold = ctrl.control(n // per_ctrl, t, xhat, x_meas)
            check_interrupt()   # a signal whose exception compiled code swallowed
            compute_times.append(time.perf_counter() - tc)
        cond = road.at(t + 0.5 * dt)
        _record(rec, n, t, z, xhat, ss, u_at(z, xhat), vp, road.at(t), obs)
        if n == n_steps:
            break
        s = np.concatenate([z, xhat])
        k1 = total_rhs(s)
        k2 = total_rhs(s + 0.5 * dt * k1)
        k3 = total_rhs(s + 0.5 * dt * k2)
        k4 = total_rhs(s + dt * k3)
        s = s + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        z, xhat = s[:3], s[3:]
        if progress is not None and (n / n_steps) - last_report >= 0.05:
            last_report = n / n_steps
            progress(last_report)
    return rec, compute_times


_RECORD_FIELDS = RECORD_FIELDS

def _record(rec: dict[str, np.ndarray], n: int, t: float, z: np.ndarray, xhat: np.ndarray,
            ss: SteadyState, u: np.ndarray, v, cond, obs: LPVObserver) -> None:
    x = z - ss.z
    ka = v.k_a(cond)
    rec["t"][n] = t
    rec["omega_m"][n], rec["omega_w"][n], rec["phi"][n] = z
    rec["omega_m_ref"][n], rec["omega_w_ref"][n], rec["phi_ref"][n] = ss.z[0], ss.z[1], ss.z[2]
    rec["x1"][n], rec["x2"][n], rec["x3"][n] = x
    rec["xhat1"][n], rec["xhat2"][n], rec["xhat3"][n] = xhat[:3]
    rec["u"][n] = float(u[0])
    rec["T_m"][n] = ss.T_m + float(u[0])
    rec["T_m_ref"][n] = ss.T_m
    rec["theta"][n] = ka * (z[1] + ss.omega_w)
    rec["theta_hat"][n] = obs.theta_hat(x[1], ss.omega_w)
    rec["w_eff"][n] = (v.w_load(cond) - ss.w_nominal) + (ka - ss.k_a) * ss.omega_w**2
    rec["T_road"][n] = ka * z[1] * abs(z[1]) + v.w_load(cond)
    e = x - xhat[:3]
    rec["est_err_norm"][n] = math.sqrt(float(e @ e))


__all__ = ["CONTROLLER_KINDS", "ENGINES", "ClosedLoopSetup", "Controller", "build", "simulate"]
