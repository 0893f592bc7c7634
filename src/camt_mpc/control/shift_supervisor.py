"""Shift supervisor: the state machine of a clutchless gear change (docs/shift.md, section 5).

Phases ``in_gear -> unload -> disengage -> sync -> engage -> reload -> in_gear`` with timeouts
and aborts (sync not reached in time, demand reversal, speed-sensor fault); an aborted shift
always returns to a gear, and the sleeve is only sent towards the teeth inside the speed window
(with the speed difference predicted at tooth contact inside it too). Every transition is logged
with its time and reason (:class:`Transition`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from camt_mpc.control.engage_guard import EngageGuard, reading_time


class Phase(enum.StrEnum):
    """Phases of a gear change."""

    IN_GEAR = "in_gear"
    UNLOAD = "unload"
    DISENGAGE = "disengage"
    SYNC = "sync"
    ENGAGE = "engage"
    RELOAD = "reload"


RAMP_TIMEOUT_FACTOR = 1.25
"""The unload and reload timeouts are at least this many times the jerk-limited ramp time of
the demand (a timeout shorter than the physics allows would abort every high-demand shift)."""

PHASES = tuple(Phase)
PHASE_CODE = {p: k for k, p in enumerate(PHASES)}
"""Integer code of each phase (recorded per step)."""


@dataclass(frozen=True)
class Transition:
    """One logged transition: time (s), phases, gears and the reason."""

    t: float
    source: str
    target_phase: str
    gear: int
    target_gear: int
    reason: str
    shift: int


@dataclass
class Measurements:
    """What the supervisor sees at a step.

    Attributes
    ----------
    mode : int
        Engaged gear from the gear-position sensor (0: neutral).
    x_s, v_s : float
        Sleeve depth (m) and velocity (m/s) into the selected gear.
    omega_m : float
        Motor speed (rad/s, resolver).
    omega_o : float
        Output-node speed (rad/s, output-shaft sensor; after a sensor fault ``omega_m / i`` in
        gear and, in neutral, the shaft model ``J_g omega_o' = -T_f`` driven by the wheel speed).
    sensor_ok : bool
        Whether the output-shaft speed sensor is healthy.
    shaft_torque_hat : float
        Estimated shaft torque (N m, wheel side).
    unload_done, reload_done : bool
        The phase controller's torque reference reached zero / the demand.
    map_gear : int
        The gear the map (or a command) asks for now.
    demand : float
        Signed driver demand (-, docs/shift.md section 6).
    ramp_time_s : float
        Time the jerk limit needs to take the wheel torque from the demand to zero (s): the
        unload and reload timeouts are at least 1.25 times it.
    t_frame : float
        Time (s) the speed readings were sampled at (the CAN frame's time stamp; NaN: now).
    """

    mode: int
    x_s: float
    v_s: float
    omega_m: float
    omega_o: float
    sensor_ok: bool
    shaft_torque_hat: float
    unload_done: bool
    reload_done: bool
    map_gear: int
    demand: float
    ramp_time_s: float = 0.0
    t_frame: float = math.nan


@dataclass
class Commands:
    """The supervisor's outputs: phase, gear the sleeve works on, sleeve reference (m)."""

    phase: Phase
    sel: int
    x_ref: float
    target: int


@dataclass
class ShiftRecord:
    """Book-keeping of one gear change (for the per-shift metrics)."""

    index: int
    t_start: float
    gear_from: int
    gear_to: int
    demand_start: float
    t_end: float = math.nan
    completed: bool = False
    aborted: bool = False
    abort_reasons: list[str] = field(default_factory=list)
    phase_times: dict[str, float] = field(default_factory=dict)
    retracts: int = 0
    engaged_gear: int = 0


class ShiftSupervisor:
    """State machine over the phases (called every integration step).

    Parameters
    ----------
    tr : TransmissionConfig
    gb : GearboxParams
    """

    def __init__(self, tr, gb) -> None:
        self.tr, self.gb = tr, gb
        w = tr.servo_bandwidth_rad_s
        frac = tr.overlap_m / tr.stroke_m   # critically damped step reaches s_c at tau w_s:
        tau = 1.0                           # 1 - (1 + tau) e^-tau = frac (Newton)
        for _ in range(50):
            f = 1.0 - (1.0 + tau) * math.exp(-tau) - frac
            tau -= f / (tau * math.exp(-tau))
        self.t_contact = tau / w
        """Time (s) from a commanded stroke at rest to tooth contact."""
        self._windows = (0.0, 0.0)
        self.reset()

    def set_sensor_windows(self, window_m_s: float, window_o_s: float) -> None:
        """Counting windows (s) of the motor and output-shaft readings (0: exact), for the
        engagement guard's ages (docs/shift.md section 20). Call before the run."""
        self._windows = (float(window_m_s), float(window_o_s))
        self.engage_guard = self._new_guard()

    def _new_guard(self) -> EngageGuard | None:
        tr = self.tr
        if not getattr(tr, "engage_guard", False):
            return None
        return EngageGuard(tr.engage_slope_growth, tr.engage_max_age_s, self.t_contact,
                           *self._windows)

    def reset(self) -> None:
        """Start in the initial gear, no shift."""
        self.phase = Phase.IN_GEAR
        self.gear = self.tr.initial_gear
        self.target = self.gear
        self.sel = self.gear
        self.x_ref = self.tr.stroke_m
        self.t_phase = 0.0
        self.t_gear = 0.0
        self.log: list[Transition] = []
        self.shifts: list[ShiftRecord] = []
        self._dw_prev: float | None = None
        self._dw_rate = 0.0
        self._sync_timeouts = 0
        self.tokens = float(getattr(self, "dwell_chatter", 1))
        self._t_tok = 0.0
        self.held = ""
        self.holds = 0
        self.pending_cmd: int | None = None
        self.engage_guard = self._new_guard()

    def configure_guard(self, tau_a: float, chatter: int, allowed: set[int] | None = None
                        ) -> None:
        """Enforce the average dwell time ``tau_a`` (s, 0: off) with chatter bound ``chatter``
        (at most ``chatter + t / tau_a`` shifts start in any window of length t: a token bucket
        of ``chatter`` tokens refilled at ``1 / tau_a``) and shift only into ``allowed`` gears
        (the gears with a certified design; ``None``: all). Call before the run."""
        self.tau_a, self.dwell_chatter = float(tau_a), int(chatter)
        self.allowed = allowed
        self.tokens = float(chatter)
        self._t_tok = 0.0

    def _guard(self, t: float, target: int) -> str:
        """Why a shift to ``target`` may not start now ('' if it may); refills the tokens."""
        tau = getattr(self, "tau_a", 0.0)
        n0 = getattr(self, "dwell_chatter", 1)
        if tau > 0:
            self.tokens = min(float(n0), self.tokens + (t - self._t_tok) / tau)
        self._t_tok = t
        allowed = getattr(self, "allowed", None)
        if allowed is not None and target not in allowed:
            return f"gear {target} has no certified design"
        if tau > 0 and self.tokens < 1.0 - 1e-12:
            wait = (1.0 - self.tokens) * tau
            return f"average dwell time {tau:.3g} s (next shift allowed in {wait:.3g} s)"
        return ""

    # ------------------------------------------------------------------ helpers
    @property
    def current(self) -> ShiftRecord | None:
        """The shift in progress (None in gear)."""
        return self.shifts[-1] if self.shifts and not math.isfinite(self.shifts[-1].t_end) \
            else None

    def _go(self, t: float, phase: Phase, reason: str) -> None:
        rec = self.current
        if rec is not None:
            rec.phase_times[self.phase.value] = (rec.phase_times.get(self.phase.value, 0.0)
                                                 + t - self.t_phase)
        self.log.append(Transition(t, self.phase.value, phase.value, self.gear, self.target,
                                   reason, rec.index if rec is not None else -1))
        self.phase = phase
        self.t_phase = t

    def _abort(self, t: float, reason: str) -> None:
        rec = self.current
        if rec is not None:
            rec.aborted = True
            rec.abort_reasons.append(reason)

    def speed_difference(self, m: Measurements, gear: int) -> float:
        """Sleeve speed difference (rad/s) towards ``gear``."""
        return m.omega_m / self.gb.ratios[gear - 1] - self.gb.i_o * m.omega_o

    def timeout(self, phase: Phase) -> float:
        """Timeout (s) of ``phase``."""
        return getattr(self.tr, f"timeout_{phase.value}_s", math.inf)

    # ------------------------------------------------------------------ the machine
    def step(self, t: float, m: Measurements, dt: float) -> Commands:
        """One supervisor step at time ``t`` (s)."""
        tr = self.tr
        elapsed = t - self.t_phase
        ph = self.phase
        if ph is Phase.IN_GEAR:
            self.gear = m.mode if m.mode > 0 else self.gear
            if self.pending_cmd == self.gear:
                self.pending_cmd = None
            why = self._guard(t, m.map_gear) if m.map_gear != self.gear else ""
            if why and why.split(" (")[0] != self.held.split(" (")[0]:
                self.holds += 1
                self.log.append(Transition(t, ph.value, ph.value, self.gear, m.map_gear,
                                           f"held: {why}", -1))
            self.held = why
            if m.map_gear != self.gear and not why:
                self.tokens -= 1.0
                self.pending_cmd = None
                self.target = m.map_gear
                self.shifts.append(ShiftRecord(len(self.shifts), t, self.gear, self.target,
                                               m.demand))
                self.t_phase = t    # the time in gear before the request is not the shift's
                self._go(t, Phase.UNLOAD, f"shift {self.gear}->{self.target} requested")
        elif ph is Phase.UNLOAD:
            if not m.sensor_ok:
                self._back_to_gear(t, "speed-sensor fault during unload")
            elif m.map_gear == self.gear:
                self._back_to_gear(t, "demand reversal during unload")
            elif elapsed > max(tr.timeout_unload_s, RAMP_TIMEOUT_FACTOR * m.ramp_time_s):
                self._back_to_gear(t, f"unload timeout ({elapsed:.3g} s)")
            elif m.unload_done and abs(m.shaft_torque_hat) <= tr.release_torque_Nm:
                self.x_ref = 0.0
                self._go(t, Phase.DISENGAGE, f"shaft torque {m.shaft_torque_hat:.3g} N m <= "
                         f"{tr.release_torque_Nm:g} N m")
        elif ph is Phase.DISENGAGE:
            if m.mode == 0:
                self._dw_prev = None
                if self.engage_guard is not None:
                    self.engage_guard.restart()
                self._go(t, Phase.SYNC, "sleeve left the teeth (disengage event)")
            elif elapsed > tr.timeout_disengage_s:
                self.x_ref = tr.stroke_m
                self._back_to_gear(t, f"sleeve stuck: disengage timeout "
                                   f"({tr.timeout_disengage_s:g} s)")
            elif not m.sensor_ok or m.map_gear == self.gear:
                self.x_ref = tr.stroke_m
                self._back_to_gear(t, "speed-sensor fault during disengage" if not m.sensor_ok
                                   else "demand reversal during disengage")
        elif ph in (Phase.SYNC, Phase.ENGAGE):
            self._neutral(t, m, dt, elapsed)
        elif ph is Phase.RELOAD:
            late = elapsed > max(tr.timeout_reload_s, RAMP_TIMEOUT_FACTOR * m.ramp_time_s)
            if m.reload_done or late:
                rec = self.current
                self._go(t, Phase.IN_GEAR, "torque back on the demand" if m.reload_done
                         else f"reload timeout ({elapsed:.3g} s)")
                if rec is not None:
                    rec.t_end = t
                    rec.completed = rec.engaged_gear == rec.gear_to and not rec.aborted
                self.t_gear = t
        return Commands(self.phase, self.sel, self.x_ref, self.target)

    def _back_to_gear(self, t: float, reason: str) -> None:
        """Abort before the sleeve has left: reload the current gear."""
        self._abort(t, reason)
        self.target = self.gear
        self.x_ref = self.tr.stroke_m
        rec = self.current
        if rec is not None:
            rec.engaged_gear = self.gear
        self._go(t, Phase.RELOAD, f"abort: {reason}")

    def _neutral(self, t: float, m: Measurements, dt: float, elapsed: float) -> None:
        tr = self.tr
        rec = self.current
        if m.mode > 0:      # the teeth locked (engage event): that gear is engaged, whatever
            if rec is not None:     # was decided since
                rec.engaged_gear = m.mode
            self.gear = self.target = self.sel = m.mode
            self.x_ref = tr.stroke_m
            self._go(t, Phase.RELOAD, f"engaged gear {m.mode} (engage event)")
            return
        if not m.sensor_ok and rec is not None and self.target != rec.gear_from \
                and "sensor" not in " ".join(rec.abort_reasons):
            self._abort(t, "speed-sensor fault in neutral")
            self.target = rec.gear_from
            self._log_retarget(t, "abort: speed-sensor fault, back to the original gear")
        elif m.sensor_ok and m.map_gear != self.target and self.phase is Phase.SYNC:
            self._abort(t, "demand reversal in neutral")
            self.target = m.map_gear
            self._log_retarget(t, f"abort: demand reversal, synchronise to gear {self.target}")
        if self.sel != self.target:     # cross neutral to the target's side first
            self.x_ref = 0.0
            if abs(m.x_s) < 0.05 * tr.overlap_m:
                self.sel = self.target
            return
        dw = self.speed_difference(m, self.target)
        if self._dw_prev is not None:
            a = min(1.0, dt / 0.005)          # 5 ms filter of the rate
            self._dw_rate += a * ((dw - self._dw_prev) / dt - self._dw_rate)
        self._dw_prev = dw
        win = tr.speed_window_rad_s
        guard, t_f = self.engage_guard, reading_time(t, m.t_frame)
        ratio = self.gb.ratios[self.target - 1]
        if guard is not None:
            guard.update(t_f, m.omega_m, self.gb.i_o * m.omega_o)
        if self.phase is Phase.SYNC:
            origin = rec.gear_from if rec is not None else self.target
            if elapsed > tr.timeout_sync_s and self.target != origin:
                # the way back to the original gear keeps trying (it never engages outside
                # the window, so neutral is held until it can)
                self._sync_timeouts += 1
                self._abort(t, f"sync timeout ({tr.timeout_sync_s:g} s)")
                self.target = origin
                self._go(t, Phase.SYNC, f"abort: sync timeout, synchronise to gear {self.target}")
                return
            pred = dw + self._dw_rate * self.t_contact
            if guard is not None:   # the prediction at contact (docs/shift.md section 20)
                go = m.x_s < tr.overlap_m and guard.may_engage(t, t_f, dw, ratio,
                                                               tr.engage_fraction * win)
            else:                   # section 5
                go = (abs(dw) <= tr.engage_fraction * win
                      and abs(pred) <= tr.engage_fraction * win and m.x_s < tr.overlap_m)
            if go:
                self.x_ref = tr.stroke_m
                self._go(t, Phase.ENGAGE, f"|d_omega| = {abs(dw):.3g} rad/s inside "
                         f"{tr.engage_fraction:g} x window")
        else:   # ENGAGE
            if guard is not None:   # the reading carried to now
                dw = guard.current(t, t_f, dw, ratio)
            if m.x_s < tr.overlap_m and (abs(dw) > tr.retract_fraction * win
                                           or elapsed > tr.timeout_engage_s):
                self.x_ref = 0.0
                if rec is not None:
                    rec.retracts += 1
                self._go(t, Phase.SYNC, f"retract: |d_omega| = {abs(dw):.3g} rad/s" if
                         abs(dw) > tr.retract_fraction * win else "retract: engage timeout")

    def _log_retarget(self, t: float, reason: str) -> None:
        rec = self.current
        self.log.append(Transition(t, self.phase.value, self.phase.value, self.gear, self.target,
                                   reason, rec.index if rec is not None else -1))
        if self.phase is Phase.ENGAGE and self.x_ref > 0:
            self.x_ref = 0.0
            self._go(t, Phase.SYNC, "retract: target changed")

    def finish(self, t: float) -> None:
        """Close the books at the end of the run (a shift still running is not completed)."""
        rec = self.current
        if rec is not None:
            rec.phase_times[self.phase.value] = (rec.phase_times.get(self.phase.value, 0.0)
                                                 + t - self.t_phase)
            rec.t_end = t
            rec.completed = False


__all__ = ["Commands", "Measurements", "PHASES", "PHASE_CODE", "Phase", "ShiftRecord",
           "ShiftSupervisor", "Transition"]
