"""Controllers of the shift phases (docs/shift.md, section 7): the proposed one and the peer.

Both share the reference generator: in gear the driver's wheel-speed reference with its
acceleration; in unload the reference acceleration moves at the jerk limit (times the margin)
from the demand to the coasting value ``-(k_a omega_w*^2 + w)/J_v`` and the wheel-speed reference
integrates it, so that the steady state (5) gives a twist reference ``phi*`` that reaches 0; in
reload the way back to the demand. A reference change shifts the observer's error coordinates
by ``-(z*_new - z*_old)``, as in the paper's loop.

* :class:`ProposedShiftController` - the paper's LPV-MPC (one per gear) on the observer (28) of
  the engaged gear in every shaft-connected phase, and a Theorem-1 MPC of the 1-state motor-side
  model in neutral.
* :class:`ConventionalShiftController` - PI on the wheel-speed error in gear, open-loop motor
  torque ramps to and from the zero-shaft-torque torque, PI speed synchroniser in neutral.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from camt_mpc.control.shift_supervisor import Phase
from camt_mpc.model.lpv import steady_state


@dataclass
class PhaseOutput:
    """What a controller returns at a sample: motor torque (N m), MPC input u (N m, for the
    observer), whether the observer runs, its reference wheel speed (rad/s), the torque-phase
    flags and the estimated shaft torque (N m)."""

    T_m: float
    u: float
    obs_on: bool
    omega_w_ref: float
    unload_done: bool
    reload_done: bool
    shaft_torque_hat: float
    T_f_ref: float


class _Base:
    """Reference generator and per-gear bookkeeping shared by both controllers.

    Parameters
    ----------
    gears : list of GearSetup
        Per-gear vehicle, model, observer (built by :func:`camt_mpc.sim.shift_loop.build_shift`).
    tr : TransmissionConfig
    gb : GearboxParams
    road : RoadConditions
        Nominal road the controller assumes.
    T : float
        Sampling period of the in-gear law (s).
    """

    name = "shift"

    def __init__(self, gears, tr, gb, road, T: float) -> None:
        self.gears, self.tr, self.gb, self.road, self.T = gears, tr, gb, road, T
        v = gears[0].vehicle
        self.J_v, self.r_w = v.J_v, v.r_w
        self.jerk_rate = tr.jerk_margin * tr.jerk_limit_m_s3 / v.r_w   # rad/s^3 at the wheel
        self.T_max = tr.motor_torque_max_Nm
        self.planner = None
        self.reset()

    def reset(self) -> None:
        """Fresh state (start of a run)."""
        self.ss = None
        self.w_ref = math.nan
        self.a_ref = 0.0
        self.phase = Phase.IN_GEAR
        self.xhat = np.zeros(3)
        self.last = None
        self.unload_ramped = False
        self.T_hat_last = math.nan
        self.T_last = 0.0
        self.plan_live = False
        if self.planner is not None:
            self.planner.reset(0.0, 0.0)

    def configure_sync(self, motor, window_s: float) -> None:
        """Give the synchroniser the controller's model of the motor (``MotorTorqueModel``:
        lag, rate limit, envelope) and the counting window (s) of the motor speed sensor: with a
        finite rate limit it plans its reference with :class:`~camt_mpc.control.sync_plan.
        SyncPlanner` (docs/shift.md section 17); otherwise the reference of section 7."""
        from camt_mpc.control.sync_plan import SyncPlanner

        self.planner = None
        if motor is not None and math.isfinite(motor.rate_limit_Nm_per_s):
            self.planner = SyncPlanner(self.gb.J_n, self.gb.c_m, self.tr.sync_period_s,
                                       self.T_max, motor.rate_limit_Nm_per_s,
                                       motor.time_constant_s, motor.peak_torque_Nm,
                                       motor.peak_power_W, window_s)

    def _plan(self, t: float, target: int, omega_m: float, omega_o: float
              ) -> tuple[float, float]:
        """With the planner: ``(x, T_ff)``, the measured error to the windowed reference
        (rad/s) and the feed-forward (N m) of this sample."""
        pl = self.planner
        if not self.plan_live:
            pl.reset(t, omega_m, self.T_last - self.gb.c_m * omega_m)
            self.plan_live = True
        x = omega_m - pl.windowed(t)
        T_ff = pl.step(t, self.gb.synchronous_speed(target, omega_o))
        return x, T_ff

    def a_coast(self, gear: int, w: float) -> float:
        """Coasting wheel acceleration (rad/s^2) at wheel speed ``w``: zero shaft torque."""
        v = self.gears[gear - 1].vehicle
        return -(v.k_a(self.road) * w * abs(w) + v.w_load(self.road)) / self.J_v

    def _ramp(self, a_to: float) -> bool:
        """Move ``a_ref`` towards ``a_to`` at the jerk rate over one sample; True when there."""
        step = self.jerk_rate * self.T
        if abs(a_to - self.a_ref) <= step:
            self.a_ref = a_to
            return True
        self.a_ref += math.copysign(step, a_to - self.a_ref)
        return False

    def reference(self, gear: int, phase: Phase, w_drv: float, a_drv: float, omega_w: float
                  ) -> tuple[bool, bool]:
        """Advance the reference for one sample; returns ``(unload_done, reload_done)``."""
        if self.ss is None or math.isnan(self.w_ref):
            self.w_ref, self.a_ref = w_drv, a_drv
        unload = reload = False
        if phase is not Phase.UNLOAD and phase is not Phase.DISENGAGE:
            self.unload_ramped = False
        if phase is Phase.IN_GEAR:
            self.w_ref, self.a_ref = w_drv, a_drv
        elif phase in (Phase.UNLOAD, Phase.DISENGAGE):
            a_to = self.a_coast(gear, self.w_ref)
            if self.unload_ramped and math.isfinite(self.T_hat_last):
                # the nominal coasting value did not unload the shaft (road or mass unlike
                # the model): aim at the acceleration of zero *estimated* shaft torque
                a_to = self.a_ref - self.T_hat_last / self.J_v
            unload = self._ramp(a_to)
            self.unload_ramped = self.unload_ramped or unload
            self.w_ref += self.a_ref * self.T
        elif phase is Phase.RELOAD:
            reload = self._ramp(a_drv)
            self.w_ref += self.a_ref * self.T
        return unload, reload

    def _steady(self, gear: int, xhat: np.ndarray) -> np.ndarray:
        """Steady state of the current reference in ``gear``; shifts ``xhat`` (error coords)."""
        new = steady_state(self.gears[gear - 1].vehicle, self.road, self.w_ref, self.a_ref)
        if self.ss is not None and self.ss_gear == gear:
            xhat = xhat - (new.z - self.ss.z)
        self.ss, self.ss_gear = new, gear
        return xhat

    def enter_gear(self, gear: int, z: np.ndarray, phi_est: float) -> np.ndarray:
        """After an engagement: the reference restarts at the measured wheel speed with zero
        shaft torque; returns the observer's initial error estimate ``z_est - z*``."""
        self.w_ref = float(z[1])
        self.a_ref = self.a_coast(gear, self.w_ref)
        self.ss = None
        self._steady(gear, np.zeros(3))
        est = np.array([z[0], z[1], phi_est])
        return est - self.ss.z

    def shaft_torque_hat(self, gear: int, xhat: np.ndarray) -> float:
        """Estimated shaft torque (N m) from the estimate of the error state."""
        v = self.gears[gear - 1].vehicle
        z = xhat + self.ss.z
        return v.c_f * (z[0] / v.i - z[1]) + v.k_f * z[2]


class ProposedShiftController(_Base):
    """The proposed MPC in every phase (docs/shift.md, section 7).

    ``gears[k].mpc`` is the :class:`~camt_mpc.control.mpc.LPVMPCController` of gear k + 1 and
    ``sync_mpc`` the one of the motor-side model in neutral.
    """

    name = "proposed"

    def __init__(self, gears, tr, gb, road, T, sync_mpc) -> None:
        self.sync_mpc = sync_mpc
        self.sync_every = 1       # the MPC's period in synchroniser samples (section 17.3)
        self.sync_lag_cert = None
        super().__init__(gears, tr, gb, road, T)

    def reset(self) -> None:
        super().reset()
        for g in self.gears:
            g.mpc.reset()
        self.sync_mpc.reset()
        self.w_r = math.nan
        self.k_sync = 0
        self.n_sub = 0
        self.u_sync = 0.0

    def in_gear(self, k: int, t: float, gear: int, phase: Phase, xhat: np.ndarray,
                w_drv: float, a_drv: float, omega_w: float) -> tuple[PhaseOutput, np.ndarray]:
        """One sample of a shaft-connected phase; returns the output and the shifted estimate."""
        unload, reload = self.reference(gear, phase, w_drv, a_drv, omega_w)
        xhat = self._steady(gear, xhat)
        mpc = self.gears[gear - 1].mpc
        u = float(mpc.step(k, t, xhat)[0])
        T_m = min(max(self.ss.T_m + u, -self.T_max), self.T_max)
        That = self.shaft_torque_hat(gear, xhat)
        self.T_hat_last = That
        self.w_r = math.nan
        self.T_last, self.plan_live = T_m, False
        return PhaseOutput(T_m, T_m - self.ss.T_m, True, self.ss.omega_w, unload, reload, That,
                           self.gb.k_f * self.ss.phi), xhat

    def neutral(self, t: float, target: int, omega_m: float, omega_o: float, dt: float
                ) -> float:
        """One sample of the synchroniser (period ``dt``): motor torque (N m)."""
        gb = self.gb
        if self.planner is not None:   # rate-limited motor (section 17)
            if not self.plan_live:
                self.n_sub = 0
            x, T_ff = self._plan(t, target, omega_m, omega_o)
            self.w_r = self.planner.w_r
            if self.n_sub % self.sync_every == 0:   # the MPC at its own (certified) period
                self.u_sync = float(self.sync_mpc.step(self.k_sync, t, np.array([x]))[0])
                self.k_sync += 1
            self.n_sub += 1
            return min(max(T_ff + self.u_sync, -self.T_max), self.T_max)
        w_sync = gb.synchronous_speed(target, omega_o)
        if math.isnan(self.w_r):
            self.w_r = omega_m
        r_max = max(0.8 * self.T_max - abs(gb.c_m * omega_m), 0.1 * self.T_max) / gb.J_n
        rate = min(max((w_sync - self.w_r) / 0.01, -r_max), r_max)
        self.w_r += rate * dt
        T_ff = gb.J_n * rate + gb.c_m * self.w_r
        u = float(self.sync_mpc.step(self.k_sync, t, np.array([omega_m - self.w_r]))[0])
        self.k_sync += 1
        return min(max(T_ff + u, -self.T_max), self.T_max)


class ConventionalShiftController(_Base):
    """Open-loop torque ramps + PI speed synchroniser; PI on the wheel speed in gear."""

    name = "conventional-shift"

    def __init__(self, gears, tr, gb, road, T, u_max: float) -> None:
        self.u_max = u_max
        super().__init__(gears, tr, gb, road, T)

    def reset(self) -> None:
        super().reset()
        self.i_w = 0.0
        self.i_s = 0.0
        self.T_hold = math.nan
        self.T_cmd = 0.0

    def _pi_gains(self, gear: int) -> tuple[float, float]:
        v = self.gears[gear - 1].vehicle
        J_eq = v.J_v / v.i + v.J_mg * v.i       # N m per (rad/s^2) of wheel acceleration
        wc = 4.0                                # rad/s speed-loop bandwidth
        return J_eq * wc, J_eq * wc * wc / 4.0

    def in_gear(self, k: int, t: float, gear: int, phase: Phase, xhat: np.ndarray,
                w_drv: float, a_drv: float, omega_w: float) -> tuple[PhaseOutput, np.ndarray]:
        """One sample: PI in gear, open-loop motor-torque ramps in unload and reload."""
        v = self.gears[gear - 1].vehicle
        rate = self.tr.jerk_margin * self.tr.jerk_limit_m_s3 * self.J_v / (self.r_w * v.i)
        step = rate * self.T                    # motor-torque change per sample (N m)
        unload = reload = False
        if phase is Phase.IN_GEAR:
            self.reference(gear, phase, w_drv, a_drv, omega_w)
            xhat = self._steady(gear, xhat)
            kp, ki = self._pi_gains(gear)
            e = omega_w - self.ss.omega_w
            self.i_w = min(max(self.i_w + e * self.T, -self.u_max / ki), self.u_max / ki)
            u = min(max(-(kp * e + ki * self.i_w), -self.u_max), self.u_max)
            self.T_cmd = self.ss.T_m + u
            self.T_hold = math.nan
        else:
            self.reference(gear, phase, w_drv, a_drv, omega_w)
            xhat = self._steady(gear, xhat)
            if phase in (Phase.UNLOAD, Phase.DISENGAGE):
                w_m = v.i * omega_w
                goal = v.c_m * w_m + v.J_mg * v.i * self.a_coast(gear, omega_w)
            else:
                goal = steady_state(v, self.road, self.w_ref, a_drv).T_m
            d = goal - self.T_cmd
            if abs(d) <= step:
                self.T_cmd = goal
                unload = phase in (Phase.UNLOAD, Phase.DISENGAGE)
                reload = phase is Phase.RELOAD
            else:
                self.T_cmd += math.copysign(step, d)
            self.T_hold = self.T_cmd
            if reload:
                self.i_w = 0.0
        T_m = min(max(self.T_cmd, -self.T_max), self.T_max)
        self.T_last, self.plan_live = T_m, False
        return PhaseOutput(T_m, T_m - self.ss.T_m, True, self.ss.omega_w, unload, reload,
                           0.0 if unload else math.inf, self.gb.k_f * self.ss.phi), xhat

    def neutral(self, t: float, target: int, omega_m: float, omega_o: float, dt: float
                ) -> float:
        """PI speed synchroniser on ``omega_m - i_target i_o omega_o`` (anti-windup clamp)."""
        gb = self.gb
        kp = gb.J_n * 100.0
        ki = kp * 100.0 / 4.0
        if self.planner is not None:   # rate-limited motor (section 17)
            e, T_ff = self._plan(t, target, omega_m, omega_o)
            self.i_s = min(max(self.i_s + e * dt, -self.T_max / ki), self.T_max / ki)
            return min(max(T_ff - kp * e - ki * self.i_s, -self.T_max), self.T_max)
        e = omega_m - gb.synchronous_speed(target, omega_o)
        self.i_s = min(max(self.i_s + e * dt, -self.T_max / ki), self.T_max / ki)
        return min(max(gb.c_m * omega_m - kp * e - ki * self.i_s, -self.T_max), self.T_max)

    def enter_gear(self, gear: int, z: np.ndarray, phi_est: float) -> np.ndarray:
        x = super().enter_gear(gear, z, phi_est)
        v = self.gears[gear - 1].vehicle
        self.T_cmd = v.c_m * z[0] + v.J_mg * v.i * self.a_coast(gear, z[1])
        self.T_hold = self.T_cmd
        self.i_s = 0.0
        return x


def gear_vehicle(vehicle, ratio: float, J_in: float):
    """The :class:`VehicleParams` of one gear: ratio ``ratio``, motor inertia ``J_m + J_in``."""
    return replace(vehicle, i_g=ratio, J_m=vehicle.J_m + J_in)


__all__ = ["ConventionalShiftController", "PhaseOutput", "ProposedShiftController",
           "gear_vehicle"]
