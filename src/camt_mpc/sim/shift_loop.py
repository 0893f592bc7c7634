"""The shift loop: multi-speed plant, supervisor, map and phase controllers (docs/shift.md).

:func:`build_shift` builds, per gear, the vehicle, the polytopic error model (7), the observer
(28) (Theorem 2 per gear, or the paper's (51) for the paper's ratio and box) and epsilon;
:func:`simulate_shift` runs one controller: every integration step (``simulation.dt_s``) the
supervisor is stepped on the measurements, the phase controller is sampled (``controller.T``
in gear, ``transmission.sync_period_s`` in neutral; the first sample of a phase is taken at the
step after the event), and :func:`camt_mpc.sim.shift_kernel.advance` integrates plant and
observer over the step, locating the disengage and engage events inside it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from camt_mpc.control.observer import LPVObserver
from camt_mpc.control.shift_control import gear_vehicle
from camt_mpc.control.shift_map import ShiftMap
from camt_mpc.control.shift_supervisor import PHASE_CODE, Measurements, Phase, ShiftSupervisor
from camt_mpc.errors import CamtMpcError, ConfigError, check_interrupt
from camt_mpc.model.gearbox import EV_DISENGAGE, EV_ENGAGE, GearboxParams
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel, steady_state
from camt_mpc.paper import PAPER_L, THETA_BOX
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
from camt_mpc.sim.design_inputs import design_input_error
from camt_mpc.sim.shift_driveline import check_shift_driveline, shift_driveline
from camt_mpc.sim.shift_kernel import PLANT_FIELDS, record_point, run_batch
from camt_mpc.sim.shift_network import shift_link

_XHAT3 = PLANT_FIELDS.index("xhat3")

RECORD = ("t", "phase", "mode", "sel", "omega_m", "omega_w", "phi", "omega_o", "x_s", "v_s",
          "x_ref", "T_m", "T_f", "T_road", "accel", "omega_sync", "d_omega", "omega_w_ref",
          "T_f_ref", "T_demand", "demand", "xhat1", "xhat2", "xhat3", "phi_hat")
"""Recorded fields per integration step (units in docs/shift.md; phase as
:data:`~camt_mpc.control.shift_supervisor.PHASE_CODE`)."""


@dataclass
class GearSetup:
    """One gear: its vehicle (ratio), error model, observer and epsilon."""

    gear: int
    vehicle: Any
    model: PolytopicErrorModel
    observer: LPVObserver
    eps: float | None
    mpc: Any = None


@dataclass
class ShiftSetup:
    """Everything a shift run needs (see :func:`build_shift`)."""

    config: Any
    tr: Any
    gb: GearboxParams
    gb_plant: GearboxParams
    gears: list[GearSetup]
    shift_map: ShiftMap | None
    tol: Tolerances = field(default=DEFAULT_TOLERANCES)
    certificates: list = field(default_factory=list)
    dwell: dict = field(default_factory=dict)
    tau_a: float = 0.0
    allowed_gears: set[int] | None = None
    neutral_observer: Any = None
    ctrl_motor: Any = None
    motor_window_s: float = 0.0


def gearbox_params(vehicle, tr) -> GearboxParams:
    """:class:`GearboxParams` of a vehicle and a transmission table."""
    return GearboxParams(
        ratios=tuple(tr.gear_ratios), i_o=vehicle.i_o, J_m=vehicle.J_m, J_in=tr.J_in,
        J_g=vehicle.J_g, J_v=vehicle.J_v, c_m=vehicle.c_m, c_f=vehicle.c_f, k_f=vehicle.k_f,
        m_s=tr.sleeve_mass_kg, w_s=tr.servo_bandwidth_rad_s, c_s=tr.sleeve_damping_N_s_m,
        F_max=tr.servo_force_max_N, s_e=tr.stroke_m, s_c=tr.overlap_m, mu=tr.flank_friction,
        r_d=tr.dog_radius_m)


def build_shift(config, tol: Tolerances = DEFAULT_TOLERANCES, certs: list | None = None,
                ctrl_motor: Any = None) -> ShiftSetup:
    """Per-gear models, observers and epsilon of a shift scenario (``config.transmission``);
    ``certs``: the per-gear certificates to use (default: computed for ``config``; a campaign
    passes its base scenario's, the nominal design every draw keeps); ``ctrl_motor``: the
    controllers' model of the motor (``MotorTorqueModel``; default the scenario's
    ``[driveline]`` motor; a campaign passes its base's)."""
    tr = config.transmission
    if tr is None:
        raise ConfigError("transmission", None, "a [transmission] table or vehicle.gear_ratios "
                          "(a shift scenario)")
    check_shift_driveline(config)   # the [driveline] table and the noise: sim/shift_driveline
    from camt_mpc.sim.shift_design import dwell_time, gear_certificates

    certs = gear_certificates(config, tol) if certs is None else certs
    per_gear = config.observer.gains == "design"
    k_a_nom = config.vehicle.k_a(config.road.nominal)
    gears = []
    for g, ratio in enumerate(tr.gear_ratios, start=1):
        veh = gear_vehicle(config.vehicle, ratio, tr.J_in)
        cert = certs[g - 1]
        if per_gear and cert.certified:     # the gear's certified design on its own box
            model = PolytopicErrorModel.from_vehicle(veh, ParameterBox(*cert.box))
            L, eps = np.asarray(cert.L), cert.eps
        else:
            model = PolytopicErrorModel.from_vehicle(
                veh, ParameterBox(*(cert.box if per_gear else config.observer.theta_bounds)))
            try:
                L, eps = gear_design(config, g, veh, model, tol)
            except CamtMpcError:
                if g == tr.initial_gear:
                    raise
                L, eps = np.zeros_like(np.asarray(PAPER_L)), config.controller.eps  # never used
        gears.append(GearSetup(g, veh, model, LPVObserver(model, L, k_a_nom), eps))
    smap = None if tr.map is None else ShiftMap(tr.map, tr.n_gears)
    dw = dwell_time(certs)
    if tr.dwell_time_s is not None:
        tau_a = tr.dwell_time_s
    else:
        tau_a = tr.dwell_factor * dw["tau_d_s"] if dw["tau_d_s"] is not None else 0.0
    allowed = {c.gear for c in certs if c.certified} | {tr.initial_gear}
    from camt_mpc.control.neutral_observer import NeutralObserver

    gbn = gearbox_params(config.vehicle, tr)
    try:
        nobs = NeutralObserver.design(gbn.k_f, gbn.c_f, gbn.J_g, config.simulation.dt_s)
    except CamtMpcError as err:
        raise ConfigError("simulation.dt_s", config.simulation.dt_s,
                          f"a step the neutral observer is certified for ({err})") from None
    from camt_mpc.sim.shift_driveline import motor_sensor

    return ShiftSetup(config, tr, gearbox_params(config.vehicle, tr),
                      gearbox_params(config.true_vehicle, tr), gears, smap, tol, certs, dw,
                      float(tau_a), allowed, nobs,
                      config.driveline.motor if ctrl_motor is None else ctrl_motor,
                      motor_sensor(config).window_s)


def gear_design(config, g: int, veh, model: PolytopicErrorModel, tol: Tolerances
                ) -> tuple[np.ndarray, float | None]:
    """Observer gains and epsilon of gear ``g`` (the seam for per-gear certified designs):
    explicit gains, the paper's (51) for the paper's ratio and box, else Theorem 2 on the
    gear's model; epsilon the scenario's number or, with ``"design"``, the gear's GEVP value."""
    obs = config.observer
    if obs.gains == "explicit":
        L = np.array(obs.L)
    elif (obs.gains == "paper" and math.isclose(veh.i_g, 3.778)
          and tuple(obs.theta_bounds) == tuple(THETA_BOX)):
        L = np.array(PAPER_L)
    else:
        from camt_mpc.design import theorem2

        try:
            L = np.asarray(theorem2(model, tol, refine_gain=obs.refine_gain).L)
        except CamtMpcError as err:
            raise design_input_error(config, f"Theorem 2 observer design of gear {g}",
                                     err) from None
    eps = config.controller.eps
    if eps == "design":
        from camt_mpc.design import design_epsilon

        try:
            eps = float(design_epsilon(model, L, tol=tol).epsilon)
        except CamtMpcError as err:
            raise design_input_error(config, f"epsilon GEVP design of gear {g}", err) from None
    return L, eps


class Driver:
    """The driver's wheel-speed reference and acceleration (rad/s, rad/s^2).

    With ``transmission.accel_profile`` the reference integrates the acceleration demand from
    ``reference.omega_w`` and is re-based on the speed reached after a shift (the driver asks
    for acceleration, not for the speed lost in the gap). Otherwise it is the scenario's
    reference (steps or cycle) plus an offset that decays to 0 over ``rejoin_time_s``.
    """

    def __init__(self, config) -> None:
        self.ref = config.reference
        self.tr = config.transmission
        self.r_w = config.vehicle.r_w
        self.prof = self.tr.accel_profile
        self.t_base, self.w_base = 0.0, self.ref.at(0.0)
        self.off0, self.t_off = 0.0, 0.0

    def _integral(self, t0: float, t1: float) -> float:
        acc = 0.0
        starts = [p[0] for p in self.prof] + [math.inf]
        for k, (ts, a) in enumerate(self.prof):
            lo, hi = max(ts, t0), min(starts[k + 1], t1)
            if hi > lo:
                acc += a * (hi - lo)
        return acc / self.r_w

    def _accel(self, t: float) -> float:
        a = self.prof[0][1]
        for ts, ak in self.prof:
            if t >= ts:
                a = ak
        return a / self.r_w

    def at(self, t: float) -> tuple[float, float]:
        """``(omega_w*, domega_w*/dt)`` at ``t`` (s)."""
        if self.prof is not None:
            return self.w_base + self._integral(self.t_base, t), self._accel(t)
        rj = self.tr.rejoin_time_s
        frac = max(0.0, 1.0 - (t - self.t_off) / rj) if rj > 0 else 0.0
        slope = -self.off0 / rj if frac > 0 else 0.0
        return self.ref.at(t) + self.off0 * frac, self.ref.accel_at(t) + slope

    def rebase(self, t: float, w_now: float) -> None:
        """Continue from the wheel-speed reference ``w_now`` (rad/s) at ``t`` (s)."""
        if self.prof is not None:
            self.t_base, self.w_base = t, w_now
        else:
            self.off0, self.t_off = w_now - self.ref.at(t), t


def wheel_torque_demand(setup: ShiftSetup, w: float, a: float) -> float:
    """Wheel torque (N m) the reference ``(w, a)`` asks for: ``k_a w|w| + w* + J_v a``."""
    v, road = setup.gears[0].vehicle, setup.config.road.nominal
    return v.k_a(road) * w * abs(w) + v.w_load(road) + v.J_v * a


def demand_share(setup: ShiftSetup, T_w: float) -> float:
    """Signed demand (-): wheel torque over the largest wheel torque of gear 1."""
    return T_w / (setup.tr.motor_torque_max_Nm * setup.gb.total_ratio(1))


@dataclass
class ShiftRun:
    """Raw outcome of :func:`simulate_shift` (metrics: :mod:`camt_mpc.sim.shift_metrics`)."""

    setup: ShiftSetup
    controller: str
    data: dict[str, np.ndarray]
    events: list[dict[str, float]]
    transitions: list[Any]
    shifts: list[Any]
    info: dict[str, Any]


def _map_gear(setup, sup, cmds, t, gear, v_kmh, d) -> int:
    """The gear the map or a pending command asks for (reversal logic during a shift)."""
    if sup.phase is Phase.IN_GEAR:
        if cmds and cmds[0][0] <= t + 1e-12:
            sup.pending_cmd = cmds.pop(0)[1]
        if sup.pending_cmd is not None:     # a command held by the guard stays pending
            return sup.pending_cmd
        if setup.shift_map is None:
            return gear
        return setup.shift_map.target(gear, v_kmh, d, t - sup.t_gear)
    rec = sup.current
    if rec is not None and rec.demand_start * d < 0 and abs(d) > 0.02:
        return rec.gear_from
    if setup.shift_map is None or not setup.tr.map:
        return sup.target
    return setup.shift_map.desired(sup.target, v_kmh, d)


def _road_tables(config, n_steps: int, dt: float) -> np.ndarray:
    """``k_a, w_load`` of the true plant at mid-step and at the grid point (4, n_steps + 1)."""
    vp, road = config.true_vehicle, config.road
    starts = np.array([t for t, _ in road.segments])
    ka = np.array([vp.k_a(c) for _, c in road.segments])
    wl = np.array([vp.w_load(c) for _, c in road.segments])
    t = np.arange(n_steps + 1) * dt
    i_mid = np.searchsorted(starts, t + 0.5 * dt, side="right") - 1
    i_rec = np.searchsorted(starts, t, side="right") - 1
    return np.ascontiguousarray(np.vstack([ka[i_mid], wl[i_mid], ka[i_rec], wl[i_rec]]))


@dataclass
class _Loop:
    """Mutable state of one run of :func:`simulate_shift`."""

    s: np.ndarray
    mode: int
    sel: int
    T_m: float = 0.0
    obs_on: bool = True
    wref: float = 0.0
    out: Any = None
    next_n: int = 0
    phi_est: float = 0.0
    w_o_hat: float = 0.0
    nx: Any = None


def simulate_shift(setup: ShiftSetup, ctrl, progress=None) -> ShiftRun:
    """Run the shift loop with the phase controller ``ctrl`` (see the module docstring).

    While a gear is engaged and no shift is under way, the steps between two controller
    samples are integrated by one compiled call (:func:`camt_mpc.sim.shift_kernel.run_batch`;
    the map is evaluated at the samples); during a shift the supervisor is stepped at every
    integration step.
    """
    cfg, tr, gb = setup.config, setup.tr, setup.gb_plant
    dt = cfg.simulation.dt_s
    n_steps = int(round(cfg.simulation.t_end_s / dt))
    per_T = int(round(cfg.controller.T / dt))
    per_s = max(1, int(round(tr.sync_period_s / dt)))
    P, ratios = gb.kernel_vector()
    road = _road_tables(cfg, n_steps, dt)
    r_w = cfg.true_vehicle.r_w
    torque_rate = tr.jerk_margin * tr.jerk_limit_m_s3 * setup.gb.J_v / cfg.vehicle.r_w
    sup = ShiftSupervisor(tr, setup.gb)
    sup.configure_guard(setup.tau_a, tr.dwell_chatter, setup.allowed_gears)
    ctrl.reset()
    drv = Driver(cfg)
    cmds = list(tr.shift_commands)
    z0 = np.asarray(cfg.initial.state, dtype=float)
    lp = _Loop(np.zeros(9), tr.initial_gear, tr.initial_gear)
    lp.s[:3] = z0
    lp.s[3] = z0[0] / gb.total_ratio(lp.mode)
    lp.s[4] = tr.stroke_m
    lp.s[6:9] = np.asarray(cfg.initial.estimate, dtype=float)
    lp.wref = float(z0[1])
    dl = shift_driveline(cfg, gb)   # None: the ideal driveline (the kernel of shift_kernel)
    rb, rp = (run_batch, record_point) if dl is None else (dl.run_batch, dl.record_point)
    if dl is not None:
        lp.s = dl.initial_state(lp.s, lp.mode)
    net = shift_link(cfg, dl)   # None: no CAN link (section 19)
    if dl is not None:          # the readings' counting windows (docs/shift.md section 20)
        sup.set_sensor_windows(dl.enc_m.window_s if dl.enc_m.counts_per_rev > 0 else 0.0,
                               dl.enc.window_s if dl.enc.counts_per_rev > 0 else 0.0)
    rec_p = np.empty((len(PLANT_FIELDS), n_steps + 1))
    rec = {k: np.empty(n_steps + 1) for k in RECORD if k not in PLANT_FIELDS}
    rec["t"] = np.arange(n_steps + 1) * dt
    rec["phi_hat"][:] = math.nan
    events: list[dict[str, float]] = []
    ev = np.zeros(5)
    u_arr = np.zeros(1)
    fault_t = tr.sensor_fault_at_s if tr.sensor_fault_at_s is not None else math.inf
    compute: dict[str, list[float]] = {p.value: [] for p in Phase}
    t0 = time.perf_counter()
    last_rep = -1.0
    n = 0
    while True:
        t = n * dt
        s = lp.s
        sensor_ok = t < fault_t
        wm, ww, wo = (s[0], s[1], s[3]) if dl is None else dl.measure(n, s)   # ECU's reading
        t_frame = t
        if net is not None:         # the reading that has arrived over the link
            wm, ww, wo = net.receive(n, (wm, ww, wo))
            t_frame = net.frame_time(n)
        if sensor_ok:
            lp.w_o_hat = wo
        elif lp.mode > 0:           # in gear the output node turns with the motor
            lp.w_o_hat = wm / gb.total_ratio(lp.mode)
        w_o_meas = lp.w_o_hat
        w_d, a_d = drv.at(t)
        T_dem = wheel_torque_demand(setup, w_d, a_d)
        d = demand_share(setup, T_dem)
        gear_now = lp.mode if lp.mode > 0 else sup.gear
        mg = _map_gear(setup, sup, cmds, t, gear_now, 3.6 * r_w * ww, d)
        prev_phase = sup.phase
        o = lp.out
        m = Measurements(lp.mode, s[4], s[5], wm, w_o_meas, sensor_ok,
                         o.shaft_torque_hat if o is not None else math.inf,
                         o.unload_done if o is not None else False,
                         o.reload_done if o is not None else False, mg, d,
                         abs(T_dem) / torque_rate, t_frame)
        cmd = sup.step(t, m, dt)
        if prev_phase is not Phase.IN_GEAR and cmd.phase is Phase.IN_GEAR:
            drv.rebase(t, ctrl.w_ref)
            w_d, a_d = drv.at(t)
        if cmd.sel != lp.sel:       # the sleeve crosses neutral: same physical position
            s[4], s[5], lp.sel = -s[4], -s[5], cmd.sel
        if n < n_steps and n >= lp.next_n:
            _sample(lp, ctrl, cmd, n, t, per_T, per_s, dt, w_d, a_d, w_o_meas, u_arr, compute,
                    wm, ww)
            if dl is not None:
                dl.hold(ww)
        batch = cmd.phase is Phase.IN_GEAR and lp.mode > 0 and net is None
        n_b = min(max(lp.next_n, n + 1), n_steps) if batch else min(n + 1, n_steps)
        for k, v in (("phase", PHASE_CODE[cmd.phase]), ("mode", lp.mode), ("sel", lp.sel),
                     ("x_ref", cmd.x_ref), ("T_m", lp.T_m), ("T_demand", T_dem), ("demand", d),
                     ("omega_w_ref", ctrl.w_ref if ctrl.ss is not None else math.nan),
                     ("T_f_ref", o.T_f_ref if o is not None else math.nan)):
            rec[k][n:max(n_b, n + 1)] = v
        if n == n_steps:
            rp(rec_p, n, s, lp.mode, cmd.target, P, ratios, road[2, n], road[3, n], r_w)
            break
        og = setup.gears[gear_now - 1].observer
        mode0 = lp.mode
        T_inv = lp.T_m if net is None else net.command(n, lp.T_m)   # at the inverter
        n_new, new_mode = rb(n, n_b, dt, s, lp.mode, lp.sel, cmd.target, T_inv,
                                    cmd.x_ref, road, P, ratios, lp.obs_on, u_arr, lp.wref,
                                    *og.kernel_args(), r_w, rec_p, ev)
        if mode0 == 0:
            rec["phi_hat"][n] = lp.phi_est
        elif ctrl.ss is not None:   # in gear: the observer's twist estimate (28)
            rec["phi_hat"][n:n_new] = rec_p[_XHAT3, n:n_new] + ctrl.ss.z[2]
        if mode0 == 0 and sensor_ok:    # neutral: the certified shaft observer
            lp.nx = setup.neutral_observer.step(lp.nx, w_o_meas, ww)
            lp.phi_est = float(lp.nx[0])
        elif mode0 == 0:            # sensor fault: the shaft model driven by the wheel speed
            T_hat = setup.gb.c_f * (lp.w_o_hat - ww) + setup.gb.k_f * lp.phi_est
            lp.w_o_hat -= T_hat / setup.gb.J_g * dt
            lp.phi_est += (lp.w_o_hat - ww) * dt
        t_ev = (n_new - 1 + ev[1]) * dt
        if ev[0] == EV_DISENGAGE:
            lp.phi_est = float(s[8] + ctrl.ss.z[2])
            lp.nx = np.array([lp.phi_est, s[3]])
            events.append(_event(t_ev, "disengage", mode0, ev, tr))
            lp.next_n = n_new
        elif ev[0] == EV_ENGAGE:
            events.append(_event(t_ev, "engage", int(new_mode), ev, tr))
            s[6:9] = ctrl.enter_gear(int(new_mode), s[:3], lp.phi_est)
            mpc = setup.gears[int(new_mode) - 1].mpc
            if mpc is not None:
                mpc.reset()
            lp.next_n = n_new
        lp.mode = int(new_mode)
        if not np.all(np.isfinite(s)):
            raise CamtMpcError(f"the shift plant state is not finite at t = {t:.4g} s")
        n = n_new
        if progress is not None and n / n_steps - last_rep >= 0.05:
            last_rep = n / n_steps
            progress(last_rep)
    sup.finish(n_steps * dt)
    rec.update(zip(PLANT_FIELDS, rec_p, strict=True))
    data = {k: rec[k] for k in RECORD}
    if dl is not None:          # the driveline's rows, lash events and resolved table
        data.update(dl.data())
        events = sorted(events + dl.events(), key=lambda e: e["t"])
    info = _run_info(setup, ctrl, sup, compute, time.perf_counter() - t0, dl, net, n_steps)
    return ShiftRun(setup, ctrl.name, data, events, list(sup.log), list(sup.shifts), info)


def _run_info(setup: ShiftSetup, ctrl, sup: ShiftSupervisor, compute: dict[str, list[float]],
              wall_s: float, dl, net, n_steps: int) -> dict:
    """The run's ``info``: the controller's compute per phase, the certificates and gains used,
    the dwell-time holds, the engagement guard's counts and the driveline's (and the CAN
    link's frame counts) when present."""
    info = {"controller": ctrl.name, "wall_time_s": wall_s, "engine": "shift",
            "compute_per_phase_ms": {k: (1e3 * float(np.mean(v)) if v else None)
                                     for k, v in compute.items()},
            "samples_per_phase": {k: len(v) for k, v in compute.items()},
            "observer_L": {g.gear: np.asarray(g.observer.L)[:, :, 0].tolist()
                           for g in setup.gears},
            "eps": {g.gear: g.eps for g in setup.gears},
            "mpc_fallbacks": _fallbacks(ctrl),
            "dwell": dict(setup.dwell, tau_a_s=setup.tau_a, chatter=setup.tr.dwell_chatter,
                          holds=sup.holds),
            "gears_certified": sorted(c.gear for c in setup.certificates if c.certified),
            "sync_F_range": _sync_gains(ctrl),
            "sync_lag_certificate": getattr(ctrl, "sync_lag_cert", None),
            "engage_guard": (None if sup.engage_guard is None
                             else sup.engage_guard.counts.as_dict())}
    if dl is not None:
        info["driveline"] = dl.info()
    if net is not None:
        info["driveline"]["frames"] = net.counts(n_steps)
    return info


def _sample(lp: _Loop, ctrl, cmd, n, t, per_T, per_s, dt, w_d, a_d, w_o_meas, u_arr,
            compute, w_m_meas, w_w_meas) -> None:
    """One controller sample: the in-gear law (mode > 0) or the synchroniser (neutral), on
    the measured motor and wheel speeds (rad/s)."""
    tc = time.perf_counter()
    s = lp.s
    if lp.mode > 0:
        ph = cmd.phase if cmd.phase not in (Phase.SYNC, Phase.ENGAGE) else Phase.RELOAD
        lp.out, xh = ctrl.in_gear(n // per_T, t, lp.mode, ph, s[6:9].copy(), w_d, a_d,
                                  w_w_meas)
        s[6:9] = xh
        lp.T_m, lp.obs_on, lp.wref = lp.out.T_m, True, lp.out.omega_w_ref
        u_arr[0] = lp.out.u
        lp.next_n = n + per_T
    else:
        lp.T_m = ctrl.neutral(t, cmd.target, w_m_meas, w_o_meas, per_s * dt)
        lp.obs_on = False
        lp.next_n = n + per_s
    compute[cmd.phase.value].append(time.perf_counter() - tc)
    check_interrupt()


def _fallbacks(ctrl) -> dict[str, list[int]]:
    """``[fallback samples, samples]`` of every online MPC of the controller (per gear, sync)."""
    out = {}
    mpcs = [(f"gear{g.gear}", g.mpc) for g in getattr(ctrl, "gears", []) if g.mpc is not None]
    if getattr(ctrl, "sync_mpc", None) is not None:
        mpcs.append(("sync", ctrl.sync_mpc))
    for name, mpc in mpcs:
        out[name] = [sum(r.branch == "fallback" for r in mpc.records), len(mpc.records)]
    return out


def _sync_gains(ctrl) -> list[float] | None:
    """(min, max) of the synchroniser MPC's applied gains F(k-1) (None without one)."""
    mpc = getattr(ctrl, "sync_mpc", None)
    if mpc is None or not mpc.records:
        return None
    F = [float(mpc.F_init[0, 0])] + [r.F[0] for r in mpc.records[:-1]]
    return [min(F), max(F)]


def _event(t: float, kind: str, gear: int, ev: np.ndarray, tr) -> dict[str, float]:
    return {"t": float(t), "kind": kind, "gear": gear, "d_omega_rad_s": float(ev[2]),
            "impulse_Nms": float(ev[3]), "energy_J": float(ev[4]),
            "inside_window": bool(kind != "engage" or abs(ev[2]) <= tr.speed_window_rad_s)}


__all__ = ["Driver", "GearSetup", "RECORD", "ShiftRun", "ShiftSetup", "build_shift",
           "demand_share", "gear_design", "gearbox_params", "simulate_shift", "steady_state",
           "wheel_torque_demand"]
