"""The Section IV claims of the paper as measurable statements (note section 7), evaluated on runs.

The claims form a table (:data:`CLAIM_TABLE`): each row has an id, the paper's statement, the
runs it needs, the criterion in words, why that criterion and threshold are a fair reading of
the paper's sentence, and one small function that measures the runs and decides.
:func:`evaluate_claims` runs the table over a :class:`ReproductionRuns`; a claim whose runs (or
certificate) are missing is reported as not evaluated, with what is missing, never dropped.
Every number is computed from the runs and the model matrices; nothing is a literal.

Shared metrics come from :mod:`camt_mpc.sim.metrics`; claim-specific computations live in the
claim functions below.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from camt_mpc.control.baseline import sampled_loop_spectral_radius
from camt_mpc.model.lpv import observer_error_poles
from camt_mpc.online.solvers import DEFAULT_SOLVER
from camt_mpc.sim.metrics import SETTLING_BAND
from camt_mpc.sim.results import SimulationResult
from camt_mpc.study.claim_support import (
    CERTIFICATE,
    INITIAL_SKIP_S,
    RUN_DESCRIPTIONS,
    Claim,
    ClaimContext,
    ClaimSpec,
    Outcome,
    ReproductionRuns,
    amplitudes,
    band,
    baseline_K,
    extrema_count,
    format_claims_table,
    saturated_fraction,
    settles,
    solves,
    steady,
    time_to_fraction,
    tone_amplitude,
    window,
)

CLAIM_TABLE: list[ClaimSpec] = []
"""The claims, in the note's order (filled by :func:`claim`)."""

ClaimFn = Callable[[ClaimContext], Outcome]


def claim(id: str, statement: str, needs: tuple[str, ...], criterion: str, why: str,
          measure: str | None = None) -> Callable[[ClaimFn], ClaimFn]:
    """Register a claim as a row of :data:`CLAIM_TABLE`.

    Used as a decorator (``@claim(...)`` above the claim function) or, with ``measure``, as a
    call naming a function of this module defined below it (resolved by
    :func:`_bind_measures` when the module has been read). The package's claims use the call:
    mutation testing (docs/testing.md) skips decorated functions, and the claim functions are
    what it must reach.
    """
    if measure is not None:
        _PENDING[len(CLAIM_TABLE)] = measure
        CLAIM_TABLE.append(ClaimSpec(id, statement, tuple(needs), criterion, why, _unbound))

    def register(fn: ClaimFn) -> ClaimFn:
        CLAIM_TABLE.append(ClaimSpec(id, statement, tuple(needs), criterion, why, fn))
        return fn
    return register


_PENDING: dict[int, str] = {}
"""Rows of :data:`CLAIM_TABLE` registered with ``measure=name``, bound at import's end."""


def _unbound(ctx: ClaimContext) -> Outcome:
    raise RuntimeError("claim function not bound (camt_mpc.study.claims._bind_measures)")


def _bind_measures() -> None:
    """Replace each pending row's placeholder by the module function it names."""
    for row, name in _PENDING.items():
        CLAIM_TABLE[row] = replace(CLAIM_TABLE[row], measure=globals()[name])
    _PENDING.clear()


BAND_PCT = f"{100 * SETTLING_BAND:g} %"
CONVERGED_FRACTION = 0.01
"""The observer has converged once ||x - xhat|| stays below 1 % of its initial value."""

RATIO_ABOUT_TWICE = (1.5, 2.5)
"""'About twice': 2 within +-25 %, the resolution of comparing two traces by eye."""

TONE_SEPARATION = 10.0
"""'Oscillates' against 'does not': a tone amplitude ratio of 10 (20 dB)."""

EVENT_TO_NOISE = 10.0
"""A jump counts as caused by an event when it is 10x the largest one-step change before it."""


# ----------------------------------------------------------------------------- general
claim("G-1", "The observer gains (51) give a stable estimation error for all vertex pairs, "
      "and (39) is feasible with them.", ("s1_proposed|s2_proposed", CERTIFICATE),
      "max Re eig(A_i - L_j C) < 0 over the 4 pairs (gains of the proposed run) and the numpy "
      "recheck of (39)/(41) with those gains certifies",
      "Re < 0 at every frozen vertex pair is the definition of a stable error at that pair; "
      "(39) is the paper's own certificate for the whole polytope, rechecked by eigenvalues "
      "rather than trusting a solver status; no margin is claimed, so none is required.",
      measure="_g1")
def _g1(ctx: ClaimContext) -> Outcome:
    m = ctx.model
    L = np.asarray(ctx.run("s1_proposed|s2_proposed").info["observer_L"], dtype=float)
    max_re = float(np.max(observer_error_poles(m, L).real))
    cert = dict(ctx.certificate or {})
    prop = {"max_re_eig_Ai_minus_LjC": max_re, **{f"lmi39_{k}": v for k, v in cert.items()}}
    return Outcome(prop, {}, max_re < 0 and bool(cert.get("certified", False)))


def _baseline_rho(ctx: ClaimContext, K: np.ndarray, period: float) -> float:
    return float(max(sampled_loop_spectral_radius(A, ctx.model.B, K, period)
                     for A in ctx.A_vertices))


claim("G-2a", "The baseline gain K (53), applied as the run applies it (u = +K x~, continuous "
      "unless baseline.period_s > 0), stabilises every vertex.", ("s1_baseline|s2_baseline",),
      "continuous: max Re eig(A_j + B K) < 0; sampled: spectral radius of the ZOH loop < 1 at "
      "the period the run used",
      "stability of the loop that was actually simulated is what makes the comparison "
      "meaningful; vertices bound the frozen-theta range since A is affine in theta.",
      measure="_g2a")
def _g2a(ctx: ClaimContext) -> Outcome:
    rb = ctx.run("s1_baseline|s2_baseline")
    K, per = baseline_K(rb), rb.config.baseline.period_s
    if per == 0:
        val = float(max(np.max(np.linalg.eigvals(A + ctx.model.B @ K).real)
                        for A in ctx.A_vertices))
        return Outcome({}, {"period_s": 0.0, "max_re_eig_continuous": val}, val < 0)
    val = _baseline_rho(ctx, K, per)
    return Outcome({}, {"period_s": per, "spectral_radius": val}, val < 1)


claim("G-2b", "(note 6.3, not the paper) Sampled with zero-order hold at the MPC period T, the "
      "same K is NOT stabilising, so [4] must run as continuous feedback (or T <= 2 ms).",
      ("s1_baseline|s2_baseline",),
      "spectral radius rho of the ZOH loop u = +K x~(kT) at the MPC period T: rho > 1 "
      "(PASS confirms the note's finding); rho at 2 ms given for contrast",
      "a separate fact from G-2a, reported on its own so that one PASS does not mix 'stable "
      "as run' with 'unstable as the paper's discrete-time [4] would be run'; rho > 1 is the "
      "exact instability test of a linear sampled loop.",
      measure="_g2b")
def _g2b(ctx: ClaimContext) -> Outcome:
    rb = ctx.run("s1_baseline|s2_baseline")
    K, T = baseline_K(rb), rb.config.controller.T
    rho_T = _baseline_rho(ctx, K, T)
    return Outcome({}, {"T_s": T, "spectral_radius_at_T": rho_T,
                        "spectral_radius_at_2ms": _baseline_rho(ctx, K, 0.002)}, rho_T > 1)


# ----------------------------------------------------------------------------- scenario 1
def _s11(m: Mapping[str, Any]) -> dict[str, Any]:
    return {"final_abs_x1": m["final_abs_motor_speed_err"],
            "final_abs_x2": m["final_abs_wheel_speed_err"],
            "final_abs_x3": m["final_abs_twist_err"],
            "settling_time_wheel_speed_s": m["settling_time_wheel_speed_s"],
            "settling_time_motor_speed_s": m["settling_time_motor_speed_s"]}


claim("S1-1", "The proposed loop tracks the reference omega_w* = 18 rad/s.",
      ("s1_proposed", "s1_baseline"),
      f"proposed: w_w settles in the {BAND_PCT} band and the final |x2| is inside it",
      "the paper shows tracking in Fig. 5(b) without a number; the 2 % band is the usual "
      "settling definition; zero error cannot be asked for since there is no integral action "
      "(the note expects a small offset after t = 1 s from the 1.74 N m road mismatch).",
      measure="_s1_1")
def _s1_1(ctx: ClaimContext) -> Outcome:
    mp, mb = ctx.metrics("s1_proposed"), ctx.metrics("s1_baseline")
    bd = band(ctx.run("s1_proposed"))
    ok = bool(np.isfinite(mp["settling_time_wheel_speed_s"])
              and mp["final_abs_wheel_speed_err"] < bd)
    return Outcome({**_s11(mp), "band_rad_s": bd}, _s11(mb), ok)


claim("S1-2", "The observer converges from xhat(0) = 0 using only y = x2 and an inexact "
      "theta-hat.", ("s1_proposed",),
      "||x - xhat|| falls below 1 % of its initial value and stays there before t_end",
      "two orders of magnitude is convergence on the scale of a plot like Fig. 5; exact "
      "convergence is not expected because theta-hat differs from theta after t = 1 s.",
      measure="_s1_2")
def _s1_2(ctx: ClaimContext) -> Outcome:
    rp = ctx.run("s1_proposed")
    t1 = time_to_fraction(rp, CONVERGED_FRACTION)
    return Outcome({"time_to_1pct_s": t1,
                    "peak_err_1_to_1p5_s": float(np.max(window(rp, "est_err_norm", 1.0, 1.5))),
                    "final_err": ctx.metrics("s1_proposed")["estimation_error_final"],
                    "max_abs_theta_minus_theta_hat":
                        float(np.max(np.abs(rp.data["theta"] - rp.data["theta_hat"])))}, {},
                   bool(np.isfinite(t1)))


claim("S1-3", "Tracking is robust to the aerodynamic change at t = 1 s.",
      ("s1_proposed", "s1_proposed_no_aero"),
      f"the change's own effect, against the same run without it: max |x2(with) - "
      f"x2(without)| on [1 s, t_end] and the change of the steady error (last 0.5 s) both "
      f"below the {BAND_PCT} band",
      "comparing with the run without the change isolates its effect from the leftover "
      "initial transient; 'robust' is read as 'tracking stays within the tolerance used for "
      "tracking itself' (S1-1's band), not as 'no effect' (there is no integral action).",
      measure="_s1_3")
def _s1_3(ctx: ClaimContext) -> Outcome:
    rw, rn = ctx.run("s1_proposed"), ctx.run("s1_proposed_no_aero")
    t = rw.data["t"]
    after = (t >= 1.0 - 1e-12) & (t <= rn.data["t"][-1] + 1e-12)
    diff = rw.data["x2"][after] - np.interp(t[after], rn.data["t"], rn.data["x2"])
    d_max = float(np.max(np.abs(diff)))
    ss_with, ss_without = steady(rw), steady(rn)
    bd = band(rw)
    return Outcome({"max_abs_x2_diff_after_1s": d_max, "steady_x2_with": ss_with,
                    "steady_x2_without": ss_without, "steady_error_change": ss_with - ss_without,
                    "max_abs_x2_after_1s_with": float(np.max(np.abs(window(rw, "x2", 1.0)))),
                    "band_rad_s": bd}, {},
                   d_max < bd and abs(ss_with - ss_without) < bd)


claim("S1-4", "[4] tracks the motor speed better than the proposed method.",
      ("s1_proposed", "s1_baseline"), "IAE of x1 (rad): baseline < proposed",
      "Fig. 5(a) compares whole transients; the integral of |x1| weighs the whole run; the "
      "paper gives no number, so 'better' is read as a strictly smaller integral.",
      measure="_s1_4")
def _s1_4(ctx: ClaimContext) -> Outcome:
    mp, mb = ctx.metrics("s1_proposed"), ctx.metrics("s1_baseline")

    def part(m: Mapping[str, Any]) -> dict[str, Any]:
        return {"iae_motor_speed": m["iae_motor_speed"],
                "settling_time_motor_speed_s": m["settling_time_motor_speed_s"]}
    return Outcome(part(mp), part(mb), mb["iae_motor_speed"] < mp["iae_motor_speed"])


claim("S1-5", "[4] oscillates in all states; the proposed method does not.",
      ("s1_proposed", "s1_baseline"),
      "amplitude of the baseline's closed-loop tone (f from eig(A + B K)) in every x_i on "
      "[1.5 s, t_end]: baseline > 10 x proposed",
      "the tone of the baseline's lightly damped pair is the oscillation Fig. 5 shows; 10x "
      "(20 dB) separates 'oscillates' from 'does not' robustly to leakage; starting at 1.5 s "
      "leaves out the initial transient and the aerodynamic step.",
      measure="_s1_5")
def _s1_5(ctx: ClaimContext) -> Outcome:
    rp, rb = ctx.run("s1_proposed"), ctx.run("s1_baseline")
    A = ctx.A_vertices[-1]
    f_osc = float(np.max(np.abs(np.linalg.eigvals(A + ctx.model.B @ baseline_K(rb)).imag))
                  / (2 * np.pi))

    def osc(r: SimulationResult) -> dict[str, Any]:
        d: dict[str, Any] = {"frequency_Hz": f_osc}
        t = window(r, "t", 1.5)
        for i in (1, 2, 3):
            x = window(r, f"x{i}", 1.5)
            d[f"amp_x{i}_at_f"] = tone_amplitude(t, x, f_osc)
            d[f"p2p_x{i}_after_1p5s"] = float(np.ptp(x))
            d[f"extrema_x{i}_after_1p5s"] = extrema_count(x)
        return d
    op, ob = osc(rp), osc(rb)
    return Outcome(op, ob, all(ob[f"amp_x{i}_at_f"] > TONE_SEPARATION * op[f"amp_x{i}_at_f"]
                               for i in (1, 2, 3)))


def _ratio(a: float, b: float) -> float:
    """``a / b`` of two amplitudes (>= 0); a zero ``b`` gives inf (``a > 0``) or nan (both 0),
    which fail any range test, instead of a ZeroDivisionError (a flat proposed torque)."""
    if b == 0:
        return float("inf") if a > 0 else float("nan")
    return a / b


def _input_amplitudes(r: SimulationResult) -> dict[str, Any]:
    """The deciding reading (peak-to-peak of T_m after 0.1 s) first, then the others."""
    late = window(r, "T_m", INITIAL_SKIP_S)
    d: dict[str, Any] = {
        "p2p_T_m_after_0p1s": float(np.ptp(late)),
        "rms_u_after_0p1s": float(np.sqrt(np.mean(window(r, "u", INITIAL_SKIP_S) ** 2))),
        "u_saturated_fraction_after_0p1s": saturated_fraction(r)}
    d.update(amplitudes(r, "u"))
    d.update(amplitudes(r, "T_m"))
    return d


claim("S1-6", "The control amplitude of [4] is about twice the proposed one.",
      ("s1_proposed", "s1_baseline"),
      "peak-to-peak of T_m after the first 0.1 s, baseline / proposed, in [1.5, 2.5]; peak and "
      "RMS of u and T_m reported",
      "Fig. 5(d) compares the two T_m traces over the run; the extent of a trace is what "
      "'amplitude' means when one trace oscillates about T_m* and the other is a one-sided "
      "transient; skipping 0.1 s keeps the saturated initial samples (u(0) = K x~(0)) from "
      "deciding; the peaks alone (both at the bound) cannot tell the controllers apart; "
      "'about twice' is 2 +- 25 %.",
      measure="_s1_6")
def _s1_6(ctx: ClaimContext) -> Outcome:
    ap, ab = _input_amplitudes(ctx.run("s1_proposed")), _input_amplitudes(ctx.run("s1_baseline"))
    ratio = _ratio(ab["p2p_T_m_after_0p1s"], ap["p2p_T_m_after_0p1s"])
    ratios = {"ratio_p2p_T_m_after_0p1s": ratio, "ratio_rms_u": _ratio(ab["rms_u"], ap["rms_u"]),
              "ratio_peak_T_m_after_0p1s": _ratio(ab["peak_T_m_after_0p1s"],
                                                  ap["peak_T_m_after_0p1s"])}
    lo, hi = RATIO_ABOUT_TWICE
    return Outcome(ap, {**ratios, **ab}, lo <= ratio <= hi)


claim("S1-7", "The input constraint |u| <= ub holds at every sample (by the design, Theorem "
      "1's input LMI).", ("s1_proposed",),
      "the unsaturated law F(k-1) xhat(k) never exceeds ub (count of samples = 0); the "
      "applied u is clipped and so <= ub by construction (reported, not used)",
      "the paper claims the bound holds at every k through the LMI, without a clip; any "
      "sample where the law itself exceeds ub means the clip, not the design, enforced it, so "
      "zero is the only threshold the sentence allows; the fraction and the times show how "
      "far it is from holding.",
      measure="_s1_7")
def _s1_7(ctx: ClaimContext) -> Outcome:
    rp = ctx.run("s1_proposed")
    ub = float(rp.info["u_max"])
    recs = [x for x in rp.mpc_records if np.isfinite(x.u_unsat)]
    over = [x for x in recs if abs(x.u_unsat) > ub]
    return Outcome({"exceed_samples": len(over), "samples": len(recs),
                    "exceed_fraction": len(over) / max(len(recs), 1),
                    "exceed_times_s": [float(x.t) for x in over[:5]],
                    "max_abs_u_unsat_Nm": float(max((abs(x.u_unsat) for x in recs), default=0)),
                    "max_abs_u_applied_Nm": ctx.metrics("s1_proposed")["max_abs_u_Nm"],
                    "u_max_Nm": ub}, {}, len(over) == 0)


claim("S1-8", "The online LMI problem is feasible at every step and solved within one "
      "sample.", ("s1_proposed", "s2_proposed"),
      "over every solve of both scenarios: no infeasible, fallback or time-limit step, and "
      "the largest modelled compute time (counted iterations x per-iteration cost measured "
      "once, camt_mpc.study.compute_cost) < T; wall-clock and CPU times reported, not used",
      "'every step' makes the worst solve decide, so the max is compared with T; the work "
      "is counted (iterations of every attempt and of the tie-break), which does not change "
      "with the machine's load, and priced by a cost model measured once (bounding every "
      "sample of its benchmark); wall-clock times change with other processes (the verdict "
      "flipped with three CPU-bound processes running) and are information only; compile "
      "time is outside the measure (warmup() before the loop).",
      measure="_s1_8")
def _s1_8(ctx: ClaimContext) -> Outcome:
    from camt_mpc.control.mpc import Branch
    from camt_mpc.online.solvers import SolverStatus
    from camt_mpc.study.compute_cost import load_cost_model

    runs = [ctx.run("s1_proposed"), ctx.run("s2_proposed")]
    recs = [x for r in runs for x in solves(r)]
    T_ms = 1e3 * runs[0].config.controller.T
    times = np.array([x.solve_time_ms for x in recs], dtype=float)
    cpu = np.array([x.cpu_time_ms for x in recs], dtype=float)
    cost = load_cost_model()
    model = np.array([cost.predict_ms(x.attempts, x.ipm_iterations_total,
                                      x.tie_break_iterations) for x in recs], dtype=float)
    verdicts = {str(s) for s in SolverStatus if s.is_infeasible}
    infeasible = sum(1 for x in recs if x.status in verdicts)
    fallback = sum(1 for r in runs for x in r.mpc_records if x.branch == Branch.FALLBACK)
    limit = sum(1 for x in recs if x.status == SolverStatus.TIME_LIMIT)

    def pct(a: np.ndarray, q: float) -> float:
        a = a[np.isfinite(a)]
        return float(np.percentile(a, q)) if len(a) else float("nan")

    mx = pct(model, 100)
    worst = int(np.argmax(model)) if len(model) else -1
    prop = {"solves": len(recs), "infeasible": infeasible, "fallback": fallback,
            "time_limit": limit, "retries": sum(1 for x in recs if x.attempts > 1),
            "max_model_ms": mx, "median_model_ms": pct(model, 50),
            "worst_sample_ipm_iterations": (recs[worst].ipm_iterations_total
                                            if worst >= 0 else 0),
            "worst_sample_tie_break_iterations": (recs[worst].tie_break_iterations
                                                  if worst >= 0 else 0),
            "max_ipm_iterations": int(max((x.ipm_iterations_total for x in recs), default=0)),
            "T_ms": T_ms,
            "cost_model": (f"{cost.c_attempt_ms * 1e3:.3g} us/attempt + "
                           f"{cost.c_ipm_ms * 1e3:.3g} us/IPM iteration + "
                           f"{cost.c_tb_ms * 1e3:.3g} us/tie-break iteration, measured "
                           f"{cost.date} on {cost.processor or 'unknown CPU'}"),
            "compile_time_in_measure": False,
            "warmup_ms_before_loops": round(sum(sum((r.info.get("warmup_ms") or {}).values())
                                                + float(r.info.get("engine_warmup_ms") or 0.0)
                                                for r in runs), 3),
            "info_max_wall_ms": pct(times, 100), "info_p99_wall_ms": pct(times, 99),
            "info_median_wall_ms": pct(times, 50), "info_max_cpu_ms": pct(cpu, 100),
            "info_p99_cpu_ms": pct(cpu, 99), "info_over_T_wall_solves": int(np.sum(times >= T_ms)),
            "solver": sorted({str(r.info.get("solver")) for r in runs}),
            "default_solver": DEFAULT_SOLVER}
    ok = len(recs) > 0 and infeasible == 0 and fallback == 0 and limit == 0 and mx < T_ms
    return Outcome(prop, {}, ok)


claim("S1-9", "The scheduling parameter respects the bounds (8).", ("s1_proposed", "s1_baseline"),
      "proposed: theta(t) within the design box for the whole run (time outside = 0)",
      "(8) is an assumption of the polytopic design, so any time outside voids its guarantee; "
      "no tolerance is stated (the note predicts 0.5815 > 0.58 after t = 1 s, marginal).",
      measure="_s1_9")
def _s1_9(ctx: ClaimContext) -> Outcome:
    def part(m: Mapping[str, Any]) -> dict[str, Any]:
        return {"theta_min": m["theta_min"], "theta_max": m["theta_max"],
                "time_outside_box_s": m["theta_outside_box_s"]}
    mp = ctx.metrics("s1_proposed")
    return Outcome(part(mp), part(ctx.metrics("s1_baseline")), mp["theta_outside_box_s"] == 0)


# ----------------------------------------------------------------------------- scenario 2
claim("S2-1", "The proposed loop tracks the new reference 25 rad/s.",
      ("s2_proposed", "s2_baseline"),
      f"proposed: w_w settles in the {BAND_PCT} band after the step and the final |x2| is "
      f"inside it", "as S1-1, after the reference step (Fig. 6(b)).",
      measure="_s2_1")
def _s2_1(ctx: ClaimContext) -> Outcome:
    mp, mb = ctx.metrics("s2_proposed"), ctx.metrics("s2_baseline")
    bd = band(ctx.run("s2_proposed"))
    ok = bool(np.isfinite(mp["settling_time_wheel_speed_s"])
              and mp["final_abs_wheel_speed_err"] < bd)
    return Outcome({**settles(mp), "band_rad_s": bd}, settles(mb), ok)


claim("S2-2", "The proposed method gives a smaller shaft-twist deviation (comfort) than [4].",
      ("s2_proposed", "s2_baseline"),
      "max |x3| on [t_step, t_step + 1.5 s]: proposed < baseline (RMS twist rate reported)",
      "x3, the shaft-twist deviation, is the comfort quantity the paper names (Fig. 6(c)); "
      "1.5 s holds the step's transient (about two periods of the baseline's 1.24 Hz "
      "pair); the paper states no margin, so strictly smaller.",
      measure="_s2_2")
def _s2_2(ctx: ClaimContext) -> Outcome:
    rp, rb = ctx.run("s2_proposed"), ctx.run("s2_baseline")
    t_step = rp.config.reference.last_change_s

    def part(r: SimulationResult) -> dict[str, float]:
        x = window(r, "x3", t_step, t_step + 1.5)
        rate = np.diff(x) / r.config.simulation.dt_s
        return {"peak_abs_x3_rad": float(np.max(np.abs(x))),
                "rms_twist_rate_rad_s": float(np.sqrt(np.mean(rate**2)))}
    pp, pb = part(rp), part(rb)
    return Outcome(pp, pb, pp["peak_abs_x3_rad"] < pb["peak_abs_x3_rad"])


claim("S2-3", "[4] reaches its input bound; the proposed input has a lower amplitude.",
      ("s2_proposed", "s2_baseline"),
      "after the first 0.1 s: baseline |u| at ub for a fraction > 0, and peak-to-peak of "
      "T_m proposed < baseline; peak and RMS of u and T_m reported",
      "Fig. 7(b) compares the T_m traces; the same reading of 'amplitude' as S1-6; the first "
      "0.1 s (initial error, u(0) = K x~(0) saturated) is left out so that reaching the bound "
      "means during the run, not at the initial sample; 'lower' has no stated margin.",
      measure="_s2_3")
def _s2_3(ctx: ClaimContext) -> Outcome:
    rp, rb = ctx.run("s2_proposed"), ctx.run("s2_baseline")
    ap, ab = _input_amplitudes(rp), _input_amplitudes(rb)
    ok = (ab["u_saturated_fraction_after_0p1s"] > 0
          and ap["p2p_T_m_after_0p1s"] < ab["p2p_T_m_after_0p1s"])
    return Outcome(ap, ab, ok)


def _road_torque_events(r: SimulationResult, t_switch: float, t_step: float) -> dict[str, float]:
    t, T = r.data["t"], r.data["T_road"]
    i = int(np.searchsorted(t, t_switch - 1e-9))
    jump = float(T[i] - T[i - 1])
    quiet = np.diff(window(r, "T_road", t_switch - 0.5, t_switch - 1e-9))
    noise = float(np.max(np.abs(quiet))) if len(quiet) else 0.0
    before = window(r, "T_road", t_step - 0.5, t_step - 1e-9)
    return {"T_road_jump_at_switch_Nm": jump, "max_one_step_change_before_switch_Nm": noise,
            "T_road_before_step_Nm": float(np.mean(before)),
            "p2p_T_road_before_step_Nm": float(np.ptp(before)),
            "T_road_change_over_step_Nm": steady(r, "T_road") - float(np.mean(before))}


claim("S2-4", "The disturbance depends on the aerodynamic parameters and the speed (Fig. 7a).",
      ("s2_proposed", "s2_baseline"),
      "road torque T_road(t) = k_a(t) w_w|w_w| + w along each controller's own speed, for "
      "both: its one-step jump at the switch > 10x its largest one-step change in the 0.5 s "
      "before (parameters), and its steady change over the reference step > 0 and larger "
      "than its peak-to-peak in the 0.5 s before the step (speed)",
      "T_road is the torque the road puts on each vehicle, so it depends on the run and not "
      "only on the schedule (w_eff, also reported, does not); w_w is continuous, so a jump in "
      "one step at the switch can only come from k_a; a speed effect must stand out of the "
      "controller's own fluctuation (the baseline oscillates).",
      measure="_s2_4")
def _s2_4(ctx: ClaimContext) -> Outcome:
    rp, rb = ctx.run("s2_proposed"), ctx.run("s2_baseline")
    sw = rp.config.road.switch_times
    t_switch = sw[0] if sw else float("nan")
    t_step = rp.config.reference.last_change_s
    if not sw or t_step <= 0:
        return Outcome({"switch_times": list(sw), "t_step": t_step}, {}, False)
    ep, eb = (_road_torque_events(r, t_switch, t_step) for r in (rp, rb))
    eb["max_abs_T_road_proposed_minus_baseline_Nm"] = float(np.max(np.abs(
        rp.data["T_road"] - np.interp(rp.data["t"], rb.data["t"], rb.data["T_road"]))))
    w, t = rp.data["w_eff"], rp.data["t"]
    i = int(np.searchsorted(t, t_switch - 1e-9))
    ep["w_eff_jump_at_switch_Nm_schedule_only"] = float(w[i] - w[i - 1])

    def ok(e: Mapping[str, float]) -> bool:
        return (abs(e["T_road_jump_at_switch_Nm"])
                > EVENT_TO_NOISE * e["max_one_step_change_before_switch_Nm"]
                and e["T_road_change_over_step_Nm"] > e["p2p_T_road_before_step_Nm"]
                and e["T_road_change_over_step_Nm"] > 0)
    return Outcome(ep, eb, ok(ep) and ok(eb))


def _converged(ctx: ClaimContext, name: str) -> dict[str, Any]:
    r, m = ctx.run(name), ctx.metrics(name)
    return {**settles(m), "time_outside_box_s": m["theta_outside_box_s"],
            "theta_max": m["theta_max"], "estimation_error_final": m["estimation_error_final"],
            "time_to_1pct_est_err_s": time_to_fraction(r, CONVERGED_FRACTION)}


def _ok(d: Mapping[str, Any]) -> bool:
    return bool(np.isfinite(d["settling_time_wheel_speed_s"])
                and np.isfinite(d["time_to_1pct_est_err_s"]))


claim("S2-5", "The same observer gains and aerodynamic values work without redesign; (51) and "
      "the recomputed L both work.", ("s2_proposed", "s2_proposed_design_L"),
      "with L = (51) and with the Theorem 2 L: w_w settles after the step and the estimation "
      "error converges (1 % of its initial value); peak |x3| and saturation reported",
      "'work' is read with the thresholds of S1-2 and S2-1, so the two gains are judged as "
      "the paper's own gains are.",
      measure="_s2_5")
def _s2_5(ctx: ClaimContext) -> Outcome:
    dp, dd = _converged(ctx, "s2_proposed"), _converged(ctx, "s2_proposed_design_L")
    for d, name in ((dp, "s2_proposed"), (dd, "s2_proposed_design_L")):
        d["peak_abs_twist_dev_rad"] = ctx.metrics(name)["peak_abs_twist_dev_rad"]
        d["u_saturated_fraction"] = ctx.metrics(name)["u_saturated_fraction"]
    dd["L"] = ctx.run("s2_proposed_design_L").info["observer_L"]
    return Outcome({"L51": dp, "L_theorem2": dd}, {}, _ok(dp) and _ok(dd))


claim("S2-6", "theta leaves the +-0.58 box (up to about 0.81) yet the estimate and tracking "
      "converge; repeated with the box [0, 0.9].", ("s2_proposed", "s2_proposed_box09"),
      "with both boxes: w_w settles after the step and the estimation error converges (1 % "
      "of its initial value); the time theta spends outside each box reported",
      "the same convergence thresholds as S1-2 and S2-1; the premise (theta outside the "
      "+-0.58 box) is reported, not required, since the claim is about convergence.",
      measure="_s2_6")
def _s2_6(ctx: ClaimContext) -> Outcome:
    d58, d09 = _converged(ctx, "s2_proposed"), _converged(ctx, "s2_proposed_box09")
    return Outcome({"box_058": d58, "box_0_09": d09}, {}, _ok(d58) and _ok(d09))


# ----------------------------------------------------------------------------- evaluation
def evaluate_claims(runs: ReproductionRuns | Mapping[str, SimulationResult], model,
                    observer_certificate: Mapping[str, Any] | None = None) -> list[Claim]:
    """Evaluate every claim of :data:`CLAIM_TABLE`.

    Parameters
    ----------
    runs : ReproductionRuns or mapping
        The runs; a mapping is converted with :meth:`ReproductionRuns.from_mapping` (unknown
        names raise :class:`~camt_mpc.errors.ConfigError`).
    model : PolytopicErrorModel
        The paper's polytopic model (box +-0.58).
    observer_certificate : mapping, optional
        Result of certifying the paper's gains (51) with (39): key ``certified`` (and any
        margins). G-1 is not evaluated without it.

    Returns
    -------
    list of Claim
        One per row of the table, in order; rows whose inputs are missing have
        ``evaluated = False`` and list what is missing.
    """
    if not isinstance(runs, ReproductionRuns):
        runs = ReproductionRuns.from_mapping(runs)
    ctx = ClaimContext(runs, model, observer_certificate)
    present = set(runs.available())
    if observer_certificate is not None:
        present.add(CERTIFICATE)
    out = []
    for spec in CLAIM_TABLE:
        missing = tuple(n for n in spec.needs if not set(n.split("|")) & present)
        if missing:
            out.append(Claim(spec.id, spec.statement, spec.criterion, spec.why,
                             evaluated=False, missing=missing))
            continue
        res = spec.measure(ctx)
        out.append(Claim(spec.id, spec.statement, spec.criterion, spec.why, res.proposed,
                         res.baseline, bool(res.passed)))
    return out


_bind_measures()

__all__ = ["CLAIM_TABLE", "Claim", "ClaimSpec", "RUN_DESCRIPTIONS", "ReproductionRuns", "claim",
           "evaluate_claims", "format_claims_table"]
