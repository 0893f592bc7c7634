"""The Section IV claims of the paper as measurable statements (note section 7), evaluated on runs.

Every claim is computed from simulation results and model matrices; nothing is a literal. A
claim that fails is reported as failing. Each :class:`Claim` carries the measured quantities
for the proposed controller and the baseline, the criterion in words, and the verdict.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from camt_mpc.control.baseline import sampled_loop_spectral_radius
from camt_mpc.sim.metrics import SETTLING_BAND, compute_metrics
from camt_mpc.sim.results import SimulationResult


@dataclass(frozen=True)
class Claim:
    """One checked claim.

    Attributes
    ----------
    id : str
        Identifier of the note (G-1, S1-1, ...).
    statement : str
        What the paper claims.
    criterion : str
        How PASS is decided.
    proposed, baseline : dict
        Measured quantities (SI units) for each controller (empty when not applicable).
    passed : bool
    """

    id: str
    statement: str
    criterion: str
    proposed: dict[str, Any] = field(default_factory=dict)
    baseline: dict[str, Any] = field(default_factory=dict)
    passed: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON)."""
        d = asdict(self)
        d["verdict"] = "PASS" if self.passed else "FAIL"
        return d


def _window(r: SimulationResult, key: str, t0: float, t1: float = np.inf) -> np.ndarray:
    t = r.data["t"]
    return r.data[key][(t >= t0 - 1e-12) & (t <= t1 + 1e-12)]


def _time_to_fraction(r: SimulationResult, frac: float) -> float:
    e = r.data["est_err_norm"]
    t = r.data["t"]
    thr = frac * e[0] if e[0] > 0 else frac
    above = np.nonzero(e > thr)[0]
    if len(above) == 0:
        return 0.0
    if above[-1] == len(e) - 1:
        return float("inf")
    return float(t[above[-1] + 1])


def _tone_amplitude(t: np.ndarray, x: np.ndarray, f: float) -> float:
    """Least-squares amplitude of a tone at ``f`` (Hz) in ``x(t)`` beside a quadratic trend."""
    tt = t - t[0]
    w = 2 * np.pi * f
    basis = np.column_stack([np.ones_like(tt), tt, tt**2, np.sin(w * tt), np.cos(w * tt)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return float(np.hypot(coef[3], coef[4]))


def _extrema_count(x: np.ndarray) -> int:
    dx = np.diff(x)
    dx = dx[np.abs(dx) > 1e-9 * max(1.0, float(np.max(np.abs(x))))]
    return int(np.sum(np.sign(dx[1:]) != np.sign(dx[:-1])))


def evaluate_claims(runs: Mapping[str, SimulationResult], model, observer_certificate:
                    Mapping[str, Any] | None = None) -> list[Claim]:
    """Evaluate every claim of the note's section 7 that the given runs allow.

    Parameters
    ----------
    runs : mapping
        Keys ``"s1_proposed"``, ``"s1_baseline"``, ``"s2_proposed"``, ``"s2_baseline"`` and
        optionally ``"s2_proposed_design_L"`` (recomputed observer gains) and
        ``"s2_proposed_box09"`` (box [0, 0.9]). Claims whose runs are missing are skipped.
    model : PolytopicErrorModel
        The paper's polytopic model (box +-0.58).
    observer_certificate : mapping, optional
        Result of certifying the paper's gains (51) with (39): keys ``certified`` and
        ``margin``.
    """
    out: list[Claim] = []
    met = {k: compute_metrics(v) for k, v in runs.items()}
    # ------------------------------------------------------------------ G-1
    some = next(iter(runs.values()))
    L = np.asarray(some.info["observer_L"]) if "s1_proposed" not in runs else \
        np.asarray(runs["s1_proposed"].info["observer_L"])
    poles = [np.linalg.eigvals(Ai - L[j][:, None] @ model.C)
             for Ai in model.A_vertices for j in range(model.p)]
    max_re = float(max(np.max(p.real) for p in poles))
    prop = {"max_re_eig_Ai_minus_LjC": max_re}
    ok = max_re < 0
    if observer_certificate is not None:
        prop.update({f"lmi39_{k}": v for k, v in observer_certificate.items()})
        ok = ok and bool(observer_certificate.get("certified", False))
    out.append(Claim("G-1", "The observer gains (51) give a stable estimation error for all "
                     "vertex pairs, and (39) is feasible with them.",
                     "max Re eig(A_i - L_j C) < 0 over the 4 pairs and (39) certified",
                     prop, {}, ok))
    # ------------------------------------------------------------------ G-2
    if "s1_baseline" in runs:
        rb = runs["s1_baseline"]
        K = np.atleast_2d(rb.info["baseline_K"])
        per = rb.config.baseline.period_s
        if per == 0:
            val = float(max(np.max(np.linalg.eigvals(A + model.B @ K).real)
                            for A in model.A_vertices))
            base = {"period_s": 0.0, "max_re_eig_continuous": val}
            ok = val < 0
        else:
            val = float(max(sampled_loop_spectral_radius(A, model.B, K, per)
                            for A in model.A_vertices))
            base = {"period_s": per, "spectral_radius": val}
            ok = val < 1
        base["spectral_radius_if_sampled_at_T"] = float(max(
            sampled_loop_spectral_radius(A, model.B, K, rb.config.controller.T)
            for A in model.A_vertices))
        out.append(Claim("G-2", "The baseline gain K (53) is stabilising.",
                         "continuous: max Re eig(A_j + B K) < 0; sampled: spectral radius < 1, "
                         "at the period actually used", {}, base, ok))
    # ------------------------------------------------------------------ scenario 1
    if "s1_proposed" in runs and "s1_baseline" in runs:
        rp, rb = runs["s1_proposed"], runs["s1_baseline"]
        mp, mb = met["s1_proposed"], met["s1_baseline"]
        band = SETTLING_BAND * rp.config.reference.final_value
        t_end = rp.data["t"][-1]

        def s11(m: dict) -> dict:
            return {"final_abs_x1": m["final_abs_motor_speed_err"],
                    "final_abs_x2": m["final_abs_wheel_speed_err"],
                    "final_abs_x3": m["final_abs_twist_err"],
                    "settling_time_wheel_speed_s": m["settling_time_wheel_speed_s"],
                    "settling_time_motor_speed_s": m["settling_time_motor_speed_s"]}
        out.append(Claim("S1-1", "The proposed loop tracks the reference omega_w* = 18 rad/s.",
                         f"proposed: w_w settles in the 2 % band and final |x2| < {band:.3g} rad/s",
                         s11(mp), s11(mb),
                         np.isfinite(mp["settling_time_wheel_speed_s"])
                         and mp["final_abs_wheel_speed_err"] < band))
        t1 = _time_to_fraction(rp, 0.01)
        peak = float(np.max(_window(rp, "est_err_norm", 1.0, 1.5)))
        out.append(Claim("S1-2", "The observer converges from xhat(0) = 0 using only y = x2 and "
                         "an inexact theta-hat.",
                         "||x - xhat|| falls below 1 % of its initial value before t_end",
                         {"time_to_1pct_s": t1, "peak_err_1_to_1p5_s": peak,
                          "final_err": mp["estimation_error_final"]}, {},
                         bool(np.isfinite(t1))))
        pre = float(np.mean(np.abs(_window(rp, "x2", 0.9, 1.0))))
        post = float(np.mean(np.abs(_window(rp, "x2", t_end - 0.5))))
        mx = float(np.max(np.abs(_window(rp, "x2", 1.0))))
        out.append(Claim("S1-3", "Tracking is robust to the aerodynamic change at t = 1 s.",
                         f"proposed: max |x2| on [1, t_end] < {band:.3g} rad/s (2 % band)",
                         {"max_abs_x2_after_1s": mx, "mean_abs_x2_0p9_1s": pre,
                          "mean_abs_x2_last_0p5s": post, "steady_error_change": post - pre},
                         {"max_abs_x2_after_1s": float(np.max(np.abs(_window(rb, "x2", 1.0))))},
                         mx < band))
        out.append(Claim("S1-4", "[4] tracks the motor speed better than the proposed method.",
                         "IAE of x1 (rad) baseline < proposed",
                         {"iae_motor_speed": mp["iae_motor_speed"],
                          "settling_time_motor_speed_s": mp["settling_time_motor_speed_s"]},
                         {"iae_motor_speed": mb["iae_motor_speed"],
                          "settling_time_motor_speed_s": mb["settling_time_motor_speed_s"]},
                         mb["iae_motor_speed"] < mp["iae_motor_speed"]))

        K = np.atleast_2d(rb.info["baseline_K"])
        f_osc = float(np.max(np.abs(np.linalg.eigvals(model.A_vertices[-1] + model.B @ K).imag))
                      / (2 * np.pi))

        def osc(r: SimulationResult) -> dict:
            d: dict[str, Any] = {"frequency_Hz": f_osc}
            t = _window(r, "t", 1.5)
            for i in (1, 2, 3):
                x = _window(r, f"x{i}", 1.5)
                d[f"amp_x{i}_at_f"] = _tone_amplitude(t, x, f_osc)
                d[f"p2p_x{i}_after_1p5s"] = float(np.ptp(x))
                d[f"extrema_x{i}_after_1p5s"] = _extrema_count(x)
            return d
        op, ob = osc(rp), osc(rb)
        out.append(Claim("S1-5", "[4] oscillates in all states; the proposed method does not.",
                         "amplitude of the baseline's closed-loop tone (f from eig(A + B K)) in "
                         "every x_i on [1.5 s, t_end]: baseline > 10 x proposed",
                         op, ob, all(ob[f"amp_x{i}_at_f"] > 10 * op[f"amp_x{i}_at_f"]
                                     for i in (1, 2, 3))))
        ratio = mb["max_abs_Tm_Nm"] / mp["max_abs_Tm_Nm"]
        u0 = float((np.atleast_2d(rb.info["baseline_K"]) @ np.array(
            [rb.data["x1"][0], rb.data["x2"][0], rb.data["x3"][0]]))[0])
        out.append(Claim("S1-6", "The control amplitude of [4] is about twice the proposed one.",
                         "max |T_m| ratio baseline / proposed in [1.5, 2.5]",
                         {"max_abs_Tm_Nm": mp["max_abs_Tm_Nm"], "max_abs_u_Nm": mp["max_abs_u_Nm"]},
                         {"max_abs_Tm_Nm": mb["max_abs_Tm_Nm"], "max_abs_u_Nm": mb["max_abs_u_Nm"],
                          "unsaturated_u0_Nm": u0, "ratio_Tm": ratio},
                         1.5 <= ratio <= 2.5))
        ub = rp.config.controller.u_max
        out.append(Claim("S1-7", "The input constraint |u| <= ub holds at every sample.",
                         "proposed: max |u| <= ub",
                         {"max_abs_u_Nm": mp["max_abs_u_Nm"], "u_max_Nm": ub,
                          "steps_F_prev_xhat_exceeding_ub": mp["u_unsat_exceed_steps"]}, {},
                         mp["max_abs_u_Nm"] <= ub * (1 + 1e-12)))
        T_ms = 1e3 * rp.config.controller.T
        st = mp["solve_time_ms"]
        ok8 = (mp["mpc_infeasible_steps"] == 0 and mp["mpc_fallback_steps"] == 0
               and st["max"] is not None and st["max"] < T_ms)
        out.append(Claim("S1-8", "The online LMI problem is feasible at every step and solved "
                         "within one sample.",
                         f"no infeasible or fallback step and max solve time < T = {T_ms:g} ms",
                         {"infeasible_steps": mp["mpc_infeasible_steps"],
                          "fallback_steps": mp["mpc_fallback_steps"],
                          "retry_steps": mp["mpc_retry_steps"],
                          "solved_steps": mp["mpc_solved_steps"],
                          "held_steps": mp["mpc_held_steps"],
                          "solve_time_ms": st, "solver": rp.info.get("solver")}, {}, ok8))
        lo, hi = rp.config.observer.theta_bounds
        out.append(Claim("S1-9", "The scheduling parameter respects the bounds (8).",
                         f"theta(t) within [{lo}, {hi}] for the whole run",
                         {"theta_min": mp["theta_min"], "theta_max": mp["theta_max"],
                          "time_outside_box_s": mp["theta_outside_box_s"]},
                         {"theta_min": mb["theta_min"], "theta_max": mb["theta_max"],
                          "time_outside_box_s": mb["theta_outside_box_s"]},
                         mp["theta_outside_box_s"] == 0))
    # ------------------------------------------------------------------ scenario 2
    if "s2_proposed" in runs and "s2_baseline" in runs:
        rp, rb = runs["s2_proposed"], runs["s2_baseline"]
        mp, mb = met["s2_proposed"], met["s2_baseline"]
        t_step = rp.config.reference.last_change_s

        def s21(m: dict) -> dict:
            return {"settling_time_wheel_speed_s": m["settling_time_wheel_speed_s"],
                    "final_abs_x2": m["final_abs_wheel_speed_err"]}
        out.append(Claim("S2-1", "The proposed loop tracks the new reference 25 rad/s.",
                         "proposed: w_w settles in the 2 % band after the step",
                         s21(mp), s21(mb), bool(np.isfinite(mp["settling_time_wheel_speed_s"]))))
        pk_p = float(np.max(np.abs(_window(rp, "x3", t_step, t_step + 1.5))))
        pk_b = float(np.max(np.abs(_window(rb, "x3", t_step, t_step + 1.5))))

        def rms_rate(r: SimulationResult) -> float:
            x = _window(r, "x3", t_step, t_step + 1.5)
            return float(np.sqrt(np.mean((np.diff(x) / r.config.simulation.dt_s) ** 2)))
        out.append(Claim("S2-2", "The proposed method gives a smaller shaft-twist deviation "
                         "(comfort) than [4].",
                         "max |x3| on [t_step, t_step + 1.5 s]: proposed < baseline",
                         {"peak_abs_x3_rad": pk_p, "rms_twist_rate_rad_s": rms_rate(rp)},
                         {"peak_abs_x3_rad": pk_b, "rms_twist_rate_rad_s": rms_rate(rb)},
                         pk_p < pk_b))
        out.append(Claim("S2-3", "[4] reaches its input bound; the proposed input has a lower "
                         "amplitude.",
                         "baseline saturated fraction > 0 and max |u| proposed < baseline",
                         {"u_saturated_fraction": mp["u_saturated_fraction"],
                          "max_abs_u_Nm": mp["max_abs_u_Nm"]},
                         {"u_saturated_fraction": mb["u_saturated_fraction"],
                          "max_abs_u_Nm": mb["max_abs_u_Nm"]},
                         mb["u_saturated_fraction"] > 0
                         and mp["max_abs_u_Nm"] < mb["max_abs_u_Nm"]))
        t = rp.data["t"]
        w = rp.data["w_eff"]

        def jump(at: float) -> float:
            i = int(np.searchsorted(t, at - 1e-9))
            return float(w[min(i + 1, len(w) - 1)] - w[max(i - 1, 0)])
        j1, j2 = jump(1.0), jump(t_step)
        out.append(Claim("S2-4", "The disturbance depends on the aerodynamic parameters and the "
                         "speed (Fig. 7a).",
                         "w_eff = (w - w*) + (k_a - k_a,nom) w_w*^2 (plotted) jumps at t = 1 s and "
                         "at the reference step",
                         {"jump_at_1s_Nm": j1, "jump_at_step_Nm": j2,
                          "w_eff_final_Nm": float(w[-1])}, {}, abs(j1) > 1e-6 and abs(j2) > 1e-6))
        if "s2_proposed_design_L" in runs:
            rd = runs["s2_proposed_design_L"]
            md = compute_metrics(rd)
            out.append(Claim("S2-5", "The same observer gains and aerodynamic values work without "
                             "redesign; (51) and the recomputed L both work.",
                             "proposed settles after the step with L = (51) and with the "
                             "Theorem 2 L",
                             {"L51": s21(mp), "L_theorem2": s21(md),
                              "L_theorem2_values": rd.info["observer_L"]}, {},
                             bool(np.isfinite(mp["settling_time_wheel_speed_s"])
                                  and np.isfinite(md["settling_time_wheel_speed_s"]))))
        if "s2_proposed_box09" in runs:
            rx = runs["s2_proposed_box09"]
            mx_ = compute_metrics(rx)
            out.append(Claim("S2-6", "theta leaves the +-0.58 box (up to about 0.81) yet the "
                             "estimate and tracking converge; repeated with the box [0, 0.9].",
                             "with both boxes: w_w settles after the step and the final "
                             "estimation error < 1e-2",
                             {"box_058": {"time_outside_box_s": mp["theta_outside_box_s"],
                                          "theta_max": mp["theta_max"], **s21(mp),
                                          "estimation_error_final": mp["estimation_error_final"]},
                              "box_0_09": {"time_outside_box_s": mx_["theta_outside_box_s"],
                                           "theta_max": mx_["theta_max"], **s21(mx_),
                                           "estimation_error_final":
                                               mx_["estimation_error_final"]}}, {},
                             all(np.isfinite(m["settling_time_wheel_speed_s"])
                                 and m["estimation_error_final"] < 1e-2 for m in (mp, mx_))))
    return out


def format_claims_table(claims: list[Claim]) -> str:
    """A plain-text table: id, verdict, key measurement, criterion."""
    lines = [f"{'claim':6} {'verdict':7} criterion", "-" * 100]
    for c in claims:
        lines.append(f"{c.id:6} {'PASS' if c.passed else 'FAIL':7} {c.criterion}")
        for who, d in (("proposed", c.proposed), ("baseline", c.baseline)):
            if d:
                items = ", ".join(f"{k}={_fmt(v)}" for k, v in list(d.items())[:6])
                lines.append(f"{'':15}{who}: {items}")
    n_pass = sum(c.passed for c in claims)
    lines.append("-" * 100)
    lines.append(f"{n_pass} of {len(claims)} claims pass")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items()) + "}"
    return str(v)
