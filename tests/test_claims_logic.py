"""Every claim of :mod:`camt_mpc.study.claims` on synthetic runs whose verdict is known by hand
(no simulation, a few seconds): each claim on both sides of its threshold (on the threshold
where the arithmetic is exact), the runs and windows it reads, and the numbers it reports.
The fast fixture of the claims' mutation testing (docs/testing.md); the claims on the real
reproduction runs are in tests/test_claims.py (slow).

The model is a hand-made 3-state polytope (diagonal or one rotation block), so that every
eigenvalue and every zero-order-hold spectral radius the claims compute is a closed form.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from importlib import resources
from types import SimpleNamespace

import numpy as np
import pytest

from camt_mpc.control.mpc import Branch, MPCStepRecord
from camt_mpc.errors import ConfigError
from camt_mpc.sim.closed_loop import _RECORD_FIELDS
from camt_mpc.sim.config import scenario_from_dict
from camt_mpc.sim.results import SimulationResult
from camt_mpc.study import claim_support as S
from camt_mpc.study import claims as C

DT = 0.002
RATIO = 13.85          # omega_m / omega_w of the synthetic runs (only x1 is read)
B1 = np.array([[1.0], [0.0], [0.0]])
C2 = np.array([[0.0, 1.0, 0.0]])
STABLE = SimpleNamespace(A_vertices=[np.diag([-1.0, -2.0, -3.0]), np.diag([-0.5, -2.0, -3.0])],
                         B=B1, C=C2)
"""Vertices of A + B K with K = [k, 0, 0]: eigenvalues -1 + k (or -0.5 + k), -2, -3."""


def _arr(v, t):
    v = v(t) if callable(v) else v
    return np.broadcast_to(np.asarray(v, dtype=float), t.shape).copy()


def run(kind="proposed", scenario="scenario1", t_end=3.0, *, x1=0.0, x2=0.0, x3=0.0, u=0.0,
        theta=None, est=None, T_road=45.0, w_eff=0.0, records=(), cfg=None, **info):
    """A synthetic run: the reference of the scenario, the error states, u and the
    estimation-error norm given (constants, arrays or functions of t)."""
    c = {"scenario": {"base": scenario}, "simulation": {"t_end_s": t_end, "dt_s": DT}}
    config = scenario_from_dict({**c, **(cfg or {})})
    t = np.arange(round(t_end / DT) + 1) * DT
    d = {k: np.zeros_like(t) for k in _RECORD_FIELDS}
    ref = np.full_like(t, config.reference.steps[0][1])
    for ts, v in config.reference.steps[1:]:
        ref[t >= ts - 1e-12] = v
    d.update(t=t, omega_w_ref=ref, omega_m_ref=RATIO * ref, x1=_arr(x1, t), x2=_arr(x2, t),
             x3=_arr(x3, t), u=_arr(u, t), T_m_ref=np.full_like(t, 50.0),
             T_road=_arr(T_road, t), w_eff=_arr(w_eff, t))
    d["omega_w"] = ref + d["x2"]
    d["omega_m"] = RATIO * ref + d["x1"]
    d["phi"] = d["x3"]
    d["T_m"] = d["T_m_ref"] + d["u"]
    lo, hi = config.observer.theta_bounds
    d["theta"] = _arr(0.5 * (lo + hi) if theta is None else theta, t)
    d["theta_hat"] = d["theta"].copy()
    d["est_err_norm"] = _arr((lambda s: 10 * np.exp(-5 * s)) if est is None else est, t)
    meta = {"u_max": 100.0, "estimator": "lpv-observer" if kind != "baseline" else None,
            "observer_L": [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0]], "baseline_K": [[0.0, 0.0, 0.0]],
            **info}
    return SimulationResult(config, kind, d, mpc_records=list(records), info=meta)


def rec(k, branch=Branch.SOLVED, status="optimal", attempts=1, ipm=10, tb=0, u_unsat=0.0,
        wall=1.0, cpu=0.5):
    return MPCStepRecord(k=k, t=0.01 * k, branch=branch, status=status, attempts=attempts,
                         alpha=0.05, iterations=ipm, solve_time_ms=wall, gamma=float("nan"),
                         beta=0.1, max_violation=0.0, coupling_active=False, u_unsat=u_unsat,
                         u=u_unsat, F=(0.0, 0.0, 0.0), tie_break_iterations=tb,
                         ipm_iterations_total=ipm, cpu_time_ms=cpu)


def claim(cid, runs, model=STABLE, cert=None):
    """The claim ``cid`` evaluated on ``runs`` (only this claim's function runs, as
    :func:`~camt_mpc.study.claims.evaluate_claims` runs it, so that a mutant of one claim runs
    only the tests of that claim)."""
    spec = next(s for s in C.CLAIM_TABLE if s.id == cid)
    ctx = S.ClaimContext(S.ReproductionRuns.from_mapping(runs), model, cert)
    have = set(ctx.runs.available()) | ({S.CERTIFICATE} if cert is not None else set())
    assert all(set(n.split("|")) & have for n in spec.needs), spec.needs
    res = spec.measure(ctx)
    return S.Claim(spec.id, spec.statement, spec.criterion, spec.why, res.proposed,
                   res.baseline, bool(res.passed))


def decay(t):
    return -5.0 * np.exp(-10.0 * t)


# ----------------------------------------------------------------------------- the table
def test_every_row_is_bound_to_its_module_function():
    names = {"G-1": "_g1", "G-2a": "_g2a", "G-2b": "_g2b", "S1-1": "_s1_1", "S1-2": "_s1_2",
             "S1-3": "_s1_3", "S1-4": "_s1_4", "S1-5": "_s1_5", "S1-6": "_s1_6",
             "S1-7": "_s1_7", "S1-8": "_s1_8", "S1-9": "_s1_9", "S2-1": "_s2_1",
             "S2-2": "_s2_2", "S2-3": "_s2_3", "S2-4": "_s2_4", "S2-5": "_s2_5",
             "S2-6": "_s2_6"}
    assert [s.id for s in C.CLAIM_TABLE] == list(names)
    for spec in C.CLAIM_TABLE:
        assert spec.measure is getattr(C, names[spec.id])
    assert not C._PENDING
    with pytest.raises(RuntimeError, match=r"^claim function not bound \(camt_mpc\.study"):
        C._unbound(None)


def test_claim_registers_by_decorator_and_by_name():
    n = len(C.CLAIM_TABLE)
    try:
        fn = C.claim("X-1", "s", ["s1_proposed"], "c", "w")(C._s1_4)
        assert fn is C._s1_4
        C.claim("X-2", "s2", ("s1_baseline",), "c2", "w2", measure="_s1_9")
        assert C._PENDING == {n + 1: "_s1_9"}
        assert C.CLAIM_TABLE[n + 1].measure is C._unbound        # until bound
        C._bind_measures()
        assert not C._PENDING
        a, b = C.CLAIM_TABLE[n:]
        assert (a.id, a.statement, a.needs, a.criterion, a.why, a.measure) == (
            "X-1", "s", ("s1_proposed",), "c", "w", C._s1_4)
        assert (b.id, b.statement, b.needs, b.criterion, b.why, b.measure) == (
            "X-2", "s2", ("s1_baseline",), "c2", "w2", C._s1_9)
    finally:
        del C.CLAIM_TABLE[n:]
        C._PENDING.clear()


def test_evaluate_reads_a_mapping_or_the_typed_set_and_returns_plain_bools():
    r = run("baseline", x1=0.5)
    rp = run(x1=1.0)
    for runs in ({"s1_proposed": rp, "s1_baseline": r},
                 S.ReproductionRuns(s1_proposed=rp, s1_baseline=r)):
        out = {c.id: c for c in C.evaluate_claims(runs, STABLE)}
        assert out["S1-4"].passed is True and out["S1-4"].evaluated
        assert out["S1-4"].statement == C.CLAIM_TABLE[6].statement
        assert out["S1-4"].criterion == C.CLAIM_TABLE[6].criterion
        assert out["S1-4"].why == C.CLAIM_TABLE[6].why
        assert out["S1-4"].proposed == {"iae_motor_speed": pytest.approx(3.0),
                                        "settling_time_motor_speed_s": 0.0}
        assert out["S1-4"].baseline["iae_motor_speed"] == pytest.approx(1.5)
        assert out["S1-9"].passed is True
        assert out["G-1"].evaluated is False and out["G-1"].passed is False
        assert out["G-1"].missing == ("observer_certificate",)
        spec = C.CLAIM_TABLE[0]
        assert (out["G-1"].statement, out["G-1"].criterion, out["G-1"].why) == (
            spec.statement, spec.criterion, spec.why)
        assert out["S1-3"].missing == ("s1_proposed_no_aero",)
    # a certificate makes G-1 evaluable with the proposed run present, and it is read
    c = {x.id: x for x in C.evaluate_claims({"s1_proposed": rp}, STABLE, {"certified": True})}
    assert c["G-1"].evaluated and c["G-1"].missing == () and c["G-1"].passed is True
    assert c["G-1"].proposed["lmi39_certified"] is True


# ----------------------------------------------------------------------------- G
G1_MODEL = SimpleNamespace(A_vertices=[np.diag([-1.0, -2.0, -3.0]), np.diag([-1.0, 0.5, -3.0])],
                           B=B1, C=C2)
"""A_i - L_j C with L_j = [0, l_j, 0]: eigenvalues -1, a_i - l_j, -3 (a = -2, 0.5)."""


def test_g1_error_poles_and_certificate():
    def g1(l2, cert=None, runs=None):
        r = run(observer_L=[[0.0, 1.0, 0.0], [0.0, l2, 0.0]])
        cert = {"certified": True, "max_eig_41": -0.1} if cert is None else cert
        return claim("G-1", runs or {"s1_proposed": r}, G1_MODEL, cert)

    ok = g1(2.0)                      # worst pair (A_2, L_1): 0.5 - 1 = -0.5
    assert ok.passed is True
    assert ok.proposed == {"max_re_eig_Ai_minus_LjC": pytest.approx(-0.5, abs=1e-12),
                           "lmi39_certified": True, "lmi39_max_eig_41": -0.1}
    assert ok.baseline == {}
    assert not g1(0.5).passed          # (A_2, L_2): exactly 0, not < 0
    assert g1(0.5).proposed["max_re_eig_Ai_minus_LjC"] == 0.0
    assert not g1(0.25).passed         # 0.25 > 0
    assert not g1(2.0, cert={"certified": False}).passed
    assert not g1(2.0, cert={"max_eig_41": -1.0}).passed      # no verdict: not certified
    # the run read: s1 first, else s2
    bad = run(observer_L=[[0.0, 1.0, 0.0], [0.0, 0.25, 0.0]])
    good = run(observer_L=[[0.0, 1.0, 0.0], [0.0, 2.0, 0.0]])
    assert g1(2.0, runs={"s2_proposed": good}).passed
    assert not g1(2.0, runs={"s2_proposed": bad}).passed
    assert g1(2.0, runs={"s1_proposed": good, "s2_proposed": bad}).passed


def _zoh_rho(a, k, T):
    """|e^{aT} + (e^{aT} - 1) / a k|: the ZOH loop of x' = a x + u, u = k x(kT)."""
    e = math.exp(a * T)
    return abs(e + (e - 1.0) / a * k)


def test_g2a_continuous_and_sampled():
    def g2a(k, period=0.0, model=STABLE, name="s1_baseline"):
        r = run("baseline", baseline_K=[[k, 0.0, 0.0]], cfg={"baseline": {"period_s": period}})
        return claim("G-2a", {name: r}, model)

    c = g2a(0.4)
    assert c.passed is True and c.proposed == {}
    assert c.baseline == {"period_s": 0.0, "max_re_eig_continuous": pytest.approx(-0.1)}
    assert not g2a(0.5).passed and g2a(0.5).baseline["max_re_eig_continuous"] == 0.0
    assert not g2a(0.6, name="s2_baseline").passed
    assert g2a(0.4, name="s2_baseline").passed
    s = g2a(0.0, period=0.1)
    assert s.passed and s.proposed == {} and s.baseline == {"period_s": 0.1,
                                       "spectral_radius": pytest.approx(math.exp(-0.05))}
    s = g2a(1.0, period=0.1)          # the vertex a = -0.5 leaves the unit circle
    assert not s.passed
    assert s.baseline["spectral_radius"] == pytest.approx(_zoh_rho(-0.5, 1.0, 0.1), rel=1e-12)
    integ = SimpleNamespace(A_vertices=[np.diag([0.0, -2.0, -3.0])] * 2, B=B1, C=C2)
    assert g2a(0.0, period=0.1, model=integ).baseline["spectral_radius"] == 1.0
    assert not g2a(0.0, period=0.1, model=integ).passed      # rho = 1 exactly: not < 1


def test_g2b_spectral_radius_at_the_mpc_period():
    def g2b(k, model=STABLE, name="s1_baseline"):
        return claim("G-2b", {name: run("baseline", baseline_K=[[k, 0.0, 0.0]])}, model)

    c = g2b(1.0)
    assert c.passed is True and c.proposed == {}
    assert c.baseline == {"T_s": 0.01,
                          "spectral_radius_at_T": pytest.approx(_zoh_rho(-0.5, 1.0, 0.01)),
                          "spectral_radius_at_2ms": pytest.approx(_zoh_rho(-0.5, 1.0, 0.002))}
    assert not g2b(0.0).passed
    assert g2b(1.0, name="s2_baseline").passed
    integ = SimpleNamespace(A_vertices=[np.diag([0.0, -2.0, -3.0])] * 2, B=B1, C=C2)
    assert g2b(0.0, model=integ).baseline["spectral_radius_at_T"] == 1.0
    assert not g2b(0.0, model=integ).passed                  # rho = 1: not > 1


# ----------------------------------------------------------------------------- scenario 1
def test_s1_1_settles_and_ends_inside_the_band():
    bd = 0.02 * 18.0
    base = run("baseline", x1=0.7, x2=0.3, x3=0.01)
    c = claim("S1-1", {"s1_proposed": run(x1=decay, x2=decay, x3=decay), "s1_baseline": base})
    assert c.passed is True
    settle = 0.264   # first grid point with 5 exp(-10 t) <= 0.36: t >= ln(5/0.36)/10 = 0.2631
    assert c.proposed == {"final_abs_x1": pytest.approx(5 * math.exp(-30)),
                          "final_abs_x2": pytest.approx(5 * math.exp(-30)),
                          "final_abs_x3": pytest.approx(5 * math.exp(-30)),
                          "settling_time_wheel_speed_s": pytest.approx(settle),
                          "settling_time_motor_speed_s": pytest.approx(DT),  # 5 > 2 % of 249.3
                          "band_rad_s": bd}
    assert c.baseline == {"final_abs_x1": 0.7, "final_abs_x2": pytest.approx(0.3),
                          "final_abs_x3": 0.01, "settling_time_wheel_speed_s": 0.0,
                          "settling_time_motor_speed_s": 0.0}
    at_band = claim("S1-1", {"s1_proposed": run(x2=bd), "s1_baseline": base})
    assert math.isfinite(at_band.proposed["settling_time_wheel_speed_s"])
    assert not at_band.passed                                # |x2| = band: not < band
    blip = claim("S1-1", {"s1_proposed": run(x2=lambda t: np.where(
        (t > 2.8) & (t < 2.9), 1.0, 0.0)), "s1_baseline": base})
    assert blip.proposed["settling_time_wheel_speed_s"] == math.inf and not blip.passed


def test_s1_2_observer_convergence():
    def theta(t):
        return np.full_like(t, 0.45)

    r = run(theta=theta)
    r.data["theta_hat"] = np.where(r.data["t"] > 1.0, 0.43, 0.45)
    c = claim("S1-2", {"s1_proposed": r})
    e = r.data["est_err_norm"]
    t1 = r.data["t"][np.nonzero(e > 0.01 * e[0])[0][-1] + 1]
    assert t1 == pytest.approx(0.922)            # ln(100)/5 = 0.921 s, the next grid point
    assert c.passed is True and c.baseline == {}
    assert c.proposed == {"time_to_1pct_s": pytest.approx(0.922),
                          "peak_err_1_to_1p5_s": pytest.approx(10 * math.exp(-5)),
                          "final_err": pytest.approx(10 * math.exp(-15)),
                          "max_abs_theta_minus_theta_hat": pytest.approx(0.02)}
    bump = claim("S1-2", {"s1_proposed": run(est=lambda t: 10 * np.exp(-5 * t) + np.where(
        (t > 1.6) & (t < 1.7), 1.0, 0.0))})           # after 1.5 s: not in the peak
    assert bump.proposed["peak_err_1_to_1p5_s"] == pytest.approx(10 * math.exp(-5))
    assert bump.proposed["time_to_1pct_s"] == pytest.approx(1.7) and bump.passed
    stuck = claim("S1-2", {"s1_proposed": run(est=lambda t: 10 * np.exp(-5 * t) + 0.2)})
    assert stuck.proposed["time_to_1pct_s"] == math.inf and not stuck.passed


def test_time_to_fraction_rules():
    t = np.arange(5) * 0.1

    def ttf(e, frac=0.01):
        return S.time_to_fraction(SimpleNamespace(data={"t": t, "est_err_norm": np.array(e)}),
                                  frac)

    assert ttf([1.0, 0.5, 0.2, 0.005, 0.001]) == pytest.approx(0.3)
    assert ttf([1.0, 0.5, 0.01, 0.005, 0.001]) == pytest.approx(0.2)   # = 1 %: below
    assert ttf([1.0, 0.5, 0.005, 0.2, 0.001]) == pytest.approx(0.4)    # the last exit counts
    assert ttf([1.0, 0.005, 0.005, 0.005, 0.5]) == math.inf            # above at the end
    assert ttf([0.0, 0.0, 0.0, 0.0, 0.0]) == 0.0
    assert ttf([0.0, 0.005, 0.0, 0.0, 0.0]) == 0.0      # e(0) = 0: threshold = frac itself
    assert ttf([0.0, 0.02, 0.0, 0.0, 0.0]) == pytest.approx(0.2)
    assert ttf([1.0, 0.5, 0.2, 0.05, 0.001], frac=0.1) == pytest.approx(0.3)
    assert ttf([0.5, 0.008, 0.004, 0.001, 0.001]) == pytest.approx(0.2)   # 1 % of 0.5


def test_s1_3_effect_of_the_change_against_the_run_without_it():
    bd = 0.02 * 18.0
    rn = run(x2=decay)

    def s13(delta, rn=rn, t_end=3.0):
        rw = run(x2=lambda t: decay(t) + delta(t), t_end=t_end)
        return claim("S1-3", {"s1_proposed": rw, "s1_proposed_no_aero": rn})

    c = s13(lambda t: np.where(t >= 1.0, 0.3, 0.0))
    assert c.passed is True and c.baseline == {}
    assert c.proposed == {"max_abs_x2_diff_after_1s": pytest.approx(0.3),
                          "steady_x2_with": pytest.approx(0.3),
                          "steady_x2_without": pytest.approx(0.0, abs=1e-10),
                          "steady_error_change": pytest.approx(0.3),
                          "max_abs_x2_after_1s_with": pytest.approx(0.3),
                          "band_rad_s": bd}
    assert not s13(lambda t: np.where(t >= 1.0, 0.4, 0.0)).passed
    before = s13(lambda t: np.where(t < 1.0 - 1e-9, 3.0, 0.0))    # before 1 s: not read
    assert before.passed and before.proposed["max_abs_x2_diff_after_1s"] < 1e-12
    pulse = s13(lambda t: np.where((t > 1.2) & (t < 1.3), 1.0, 0.0))
    assert not pulse.passed and pulse.proposed["steady_error_change"] == pytest.approx(0.0)
    assert pulse.proposed["max_abs_x2_after_1s_with"] == pytest.approx(1.0, abs=1e-4)
    at_band = s13(lambda t: np.where((t > 1.2) & (t < 1.3), bd, 0.0))
    assert at_band.proposed["max_abs_x2_diff_after_1s"] == pytest.approx(bd)
    assert not claim("S1-3", {"s1_proposed": run(x2=lambda t: np.where((t > 1.2) & (t < 1.3),
                                                                         bd, 0.0)),
                              "s1_proposed_no_aero": run()}).passed    # d_max = band exactly
    first = s13(lambda t: np.where(np.arange(len(t)) == 500, 1.0, 0.0))   # t = 1 s: read
    assert first.proposed["max_abs_x2_diff_after_1s"] == pytest.approx(1.0)
    same = claim("S1-3", {"s1_proposed": run(x2=0.2), "s1_proposed_no_aero": run(x2=0.2)})
    assert same.passed and same.proposed["steady_error_change"] == 0.0
    # a run without the change that ends at 2.5 s: the difference is taken up to 2.5 s, the
    # steady values each over its own run's last 0.5 s
    short = run(x2=decay, t_end=2.5)
    late = s13(lambda t: np.where(t > 2.5 + 1e-9, -0.5, 0.0), rn=short)
    assert late.proposed["max_abs_x2_diff_after_1s"] < 1e-12
    assert late.proposed["steady_x2_with"] == pytest.approx(-0.5 * 250 / 251)
    assert late.proposed["steady_error_change"] == pytest.approx(-0.5 * 250 / 251)
    assert not late.passed                               # |change| = 0.498 > band
    last = s13(lambda t: np.where(np.arange(len(t)) == 1250, 1.0, 0.0), rn=short)  # t = 2.5 s
    assert last.proposed["max_abs_x2_diff_after_1s"] == pytest.approx(1.0)
    ok_late = s13(lambda t: np.where(t > 2.5 + 1e-9, -0.3, 0.0), rn=short)
    assert ok_late.passed


def test_s1_4_iae_of_x1():
    def s14(xp, xb):
        return claim("S1-4", {"s1_proposed": run(x1=xp), "s1_baseline": run("baseline", x1=xb)})

    c = s14(1.0, 0.5)
    assert c.passed is True
    assert c.proposed == {"iae_motor_speed": pytest.approx(3.0), "settling_time_motor_speed_s":
                          0.0}
    assert c.baseline == {"iae_motor_speed": pytest.approx(1.5), "settling_time_motor_speed_s":
                          0.0}
    assert not s14(1.0, 1.0).passed and not s14(0.5, 1.0).passed


OSC = SimpleNamespace(A_vertices=[np.diag([-1.0, -2.0, -3.0]), np.diag([-1.0, -2.0, -3.0]),
                                  np.array([[-1.1, 4 * np.pi, 0.0], [-4 * np.pi, -0.1, 0.0],
                                            [0.0, 0.0, -1.0]])], B=B1, C=C2)
"""The last vertex (the one S1-5 reads) with the baseline's K = [1, 0, 0] has the pair
-0.1 +- j 4 pi: a 2 Hz tone (A - B K would have another frequency, the other vertices none)."""


def test_s1_5_tone_of_the_baseline_in_every_state():
    def sine(a, early=0.0):
        return lambda t: np.where(t < 1.5 - 1e-9, early, a * np.sin(4 * np.pi * t))

    def s15(amp_p=(0.05, 0.05, 0.05), early=0.0):
        rp = run(**{f"x{i}": sine(a, early) for i, a in zip((1, 2, 3), amp_p, strict=True)})
        rb = run("baseline", x1=sine(1.0), x2=sine(1.0), x3=sine(1.0),
                 baseline_K=[[1.0, 0.0, 0.0]])
        return claim("S1-5", {"s1_proposed": rp, "s1_baseline": rb}, OSC)

    c = s15(early=5.0)                  # before 1.5 s: not read
    assert c.passed is True
    for who, amp in ((c.proposed, 0.05), (c.baseline, 1.0)):
        assert who["frequency_Hz"] == pytest.approx(2.0)
        for i in (1, 2, 3):
            assert who[f"amp_x{i}_at_f"] == pytest.approx(amp, rel=1e-9)
            assert who[f"p2p_x{i}_after_1p5s"] == pytest.approx(2 * amp, rel=1e-3)
            assert who[f"extrema_x{i}_after_1p5s"] == 6          # 3 periods on [1.5, 3]
        assert len(who) == 10
    for i in range(3):                  # one state whose tone is only 5x the proposed one
        amps = [0.05, 0.05, 0.05]
        amps[i] = 0.2
        assert not s15(tuple(amps)).passed
    flat = claim("S1-5", {"s1_proposed": run(), "s1_baseline": run(
        "baseline", baseline_K=[[1.0, 0.0, 0.0]])}, OSC)     # no tone at all: 0 > 10 x 0 fails
    assert flat.baseline["amp_x1_at_f"] == 0.0 and not flat.passed


def _pulse(a):
    return lambda t: np.where((t >= 0.5) & (t < 1.0), a, np.where((t >= 1.0) & (t < 1.5), -a,
                                                                  0.0))


def test_s1_6_ratio_of_the_torque_amplitudes():
    def early(a):
        return lambda t: np.where(t < 0.05, 100.0, _pulse(a)(t))

    def s16(a):
        return claim("S1-6", {"s1_proposed": run(u=_pulse(10.0)),
                              "s1_baseline": run("baseline", u=early(a))})

    c = s16(20.0)
    assert c.passed is True
    assert c.baseline["ratio_p2p_T_m_after_0p1s"] == 2.0
    ub = run("baseline", u=early(20.0)).data["u"]
    up = run(u=_pulse(10.0)).data["u"]
    assert c.baseline["ratio_rms_u"] == pytest.approx(np.sqrt(np.mean(ub**2) / np.mean(up**2)))
    assert c.baseline["ratio_peak_T_m_after_0p1s"] == pytest.approx(70.0 / 60.0)
    n = len(up)
    late = n - 50                                   # samples at or after 0.1 s
    assert c.proposed == {"p2p_T_m_after_0p1s": 20.0,
                          "rms_u_after_0p1s": pytest.approx(np.sqrt(500 * 100.0 / late)),
                          "u_saturated_fraction_after_0p1s": 0.0,
                          "peak_u": 10.0, "peak_u_after_0p1s": 10.0, "p2p_u": 20.0,
                          "rms_u": pytest.approx(np.sqrt(500 * 100.0 / n)),
                          "peak_T_m": 60.0, "peak_T_m_after_0p1s": 60.0, "p2p_T_m": 20.0,
                          "rms_T_m": pytest.approx(np.sqrt(np.mean((50.0 + up) ** 2)))}
    assert c.baseline["peak_u"] == 100.0 and c.baseline["peak_u_after_0p1s"] == 20.0
    assert c.baseline["p2p_T_m"] == 120.0 and c.baseline["p2p_T_m_after_0p1s"] == 40.0
    assert s16(15.0).passed and s16(25.0).passed     # 1.5 and 2.5 are inside
    assert not s16(14.0).passed and not s16(26.0).passed
    flat = claim("S1-6", {"s1_proposed": run(), "s1_baseline": run("baseline", u=_pulse(5.0))})
    assert flat.baseline["ratio_p2p_T_m_after_0p1s"] == math.inf and not flat.passed
    assert flat.baseline["ratio_rms_u"] == math.inf
    assert flat.baseline["ratio_peak_T_m_after_0p1s"] == pytest.approx(55.0 / 50.0)
    assert C._ratio(0.5, 0.0) == math.inf and C._ratio(3.0, 2.0) == 1.5
    assert math.isnan(C._ratio(0.0, 0.0))
    both = claim("S1-6", {"s1_proposed": run(), "s1_baseline": run("baseline")})
    assert math.isnan(both.baseline["ratio_p2p_T_m_after_0p1s"]) and not both.passed


def test_s1_7_unsaturated_law_never_above_the_bound():
    def s17(values):
        recs = [rec(k, u_unsat=v) for k, v in enumerate(values)]
        return claim("S1-7", {"s1_proposed": run(u=30.0, records=recs)})

    c = s17([0.0, 50.0, -100.0, float("nan")])       # |u| = ub is within the bound
    assert c.passed is True and c.baseline == {}
    assert c.proposed == {"exceed_samples": 0, "samples": 3, "exceed_fraction": 0.0,
                          "exceed_times_s": [], "max_abs_u_unsat_Nm": 100.0,
                          "max_abs_u_applied_Nm": 30.0, "u_max_Nm": 100.0}
    c = s17([0.0, 100.5, -150.0, 120.0, 130.0, 140.0, 150.0, float("nan")])
    assert not c.passed
    assert c.proposed["exceed_samples"] == 6 and c.proposed["samples"] == 7
    assert c.proposed["exceed_fraction"] == pytest.approx(6 / 7)
    assert c.proposed["exceed_times_s"] == pytest.approx([0.01, 0.02, 0.03, 0.04, 0.05])
    assert c.proposed["max_abs_u_unsat_Nm"] == 150.0
    assert not s17([-100.5]).passed and s17([-100.5]).proposed["exceed_fraction"] == 1.0
    empty = s17([])
    assert empty.passed and empty.proposed["samples"] == 0
    assert empty.proposed["exceed_fraction"] == 0.0 and empty.proposed["max_abs_u_unsat_Nm"] == 0


def _cost():
    return json.loads((resources.files("camt_mpc") / "data" / "compute_cost.json").read_text())


def test_s1_8_counted_work_below_the_period():
    c0 = _cost()

    def ms(attempts, ipm, tb):
        return c0["c_attempt_ms"] * attempts + c0["c_ipm_ms"] * ipm + c0["c_tb_ms"] * tb

    n_ok = int(9.0 / c0["c_ipm_ms"]) - 5          # well below T = 10 ms
    n_bad = int(10.0 / c0["c_ipm_ms"]) + 1        # above T with any attempt cost

    def s18(recs1, recs2=(), info2=None):
        r1 = run(records=recs1, solver="ipm", warmup_ms={"a": 1.5, "b": 2.0},
                 engine_warmup_ms=0.25)
        r2 = run(scenario="scenario2", records=recs2, **(info2 or {}))
        return claim("S1-8", {"s1_proposed": r1, "s2_proposed": r2})

    good = [rec(0, ipm=10, tb=3, wall=2.0, cpu=1.0), rec(1, ipm=n_ok, tb=5, wall=30.0, cpu=4.0),
            rec(2, branch=Branch.HELD, ipm=100 * n_bad, wall=50.0),
            rec(3, attempts=2, ipm=20, wall=4.0, cpu=2.0)]
    c = s18(good, [rec(0, ipm=12, wall=3.0, cpu=1.5)], {"solver": "clarabel"})
    assert c.passed is True and c.baseline == {}
    p = c.proposed
    model = [ms(1, 10, 3), ms(1, n_ok, 5), ms(2, 20, 0), ms(1, 12, 0)]
    assert (p["solves"], p["infeasible"], p["fallback"], p["time_limit"], p["retries"]) == (
        4, 0, 0, 0, 1)
    assert p["max_model_ms"] == pytest.approx(max(model), rel=1e-12)
    assert p["median_model_ms"] == pytest.approx(np.median(model), rel=1e-12)
    assert (p["worst_sample_ipm_iterations"], p["worst_sample_tie_break_iterations"]) == (n_ok, 5)
    assert p["max_ipm_iterations"] == n_ok and p["T_ms"] == 10.0
    assert p["compile_time_in_measure"] is False
    assert p["warmup_ms_before_loops"] == pytest.approx(3.75)
    walls, cpus = [2.0, 30.0, 4.0, 3.0], [1.0, 4.0, 2.0, 1.5]
    assert p["info_max_wall_ms"] == 30.0 and p["info_max_cpu_ms"] == 4.0
    assert p["info_p99_wall_ms"] == pytest.approx(np.percentile(walls, 99))
    assert p["info_median_wall_ms"] == pytest.approx(3.5)
    assert p["info_p99_cpu_ms"] == pytest.approx(np.percentile(cpus, 99))
    assert p["info_over_T_wall_solves"] == 1
    assert p["solver"] == ["clarabel", "ipm"] and p["default_solver"] == C.DEFAULT_SOLVER
    assert p["cost_model"].startswith(f"{c0['c_attempt_ms'] * 1e3:.3g} us/attempt + ")
    assert f"measured {c0['date']} on {c0['processor']}" in p["cost_model"]
    assert "us/IPM iteration" in p["cost_model"] and "us/tie-break" in p["cost_model"]
    assert len(p) == 22
    # each failure alone decides
    assert s18([rec(0, ipm=n_ok)]).passed                    # one solve is enough
    assert not s18([rec(0, ipm=n_bad)]).passed
    assert not s18([rec(0)], [rec(0, ipm=n_bad)]).passed     # scenario 2 counts too
    for bad in (rec(1, status="infeasible"), rec(1, status="infeasible_within_radius"),
                rec(1, branch=Branch.FALLBACK, status="max_iter"),
                rec(1, status="time_limit")):
        c = s18([rec(0), bad])
        assert not c.passed
    c = s18([rec(0), rec(1, branch=Branch.FALLBACK, status="infeasible")])
    assert (c.proposed["infeasible"], c.proposed["fallback"]) == (1, 1)
    assert s18([rec(0), rec(1, status="time_limit")]).proposed["time_limit"] == 1
    none = s18([rec(0, branch=Branch.HELD)])
    assert not none.passed and none.proposed["solves"] == 0
    assert none.proposed["worst_sample_ipm_iterations"] == 0
    assert none.proposed["max_ipm_iterations"] == 0
    assert none.proposed["worst_sample_tie_break_iterations"] == 0
    assert math.isnan(none.proposed["max_model_ms"])


def test_s1_8_with_a_cost_model_of_round_numbers(monkeypatch):
    """Costs of 1 ms per attempt, 0.5 ms per IPM and 0.25 ms per tie-break iteration: a
    sample of 1 attempt and 18 iterations costs exactly T = 10 ms (not below it); the cost
    text, the worst sample when it is the first, T of scenario 1, a wall time of exactly T."""
    from camt_mpc.study import compute_cost

    cost = replace(compute_cost.load_cost_model(), c_attempt_ms=0.999, c_ipm_ms=0.0999,
                   c_tb_ms=0.00999, processor="", date="2030-01-01")
    monkeypatch.setattr(compute_cost, "load_cost_model", lambda: cost)

    def s18(recs1, recs2=(), **info):
        r1 = run(records=recs1, **info)
        r2 = run(scenario="scenario2", records=recs2, cfg={"controller": {"T": 0.02}})
        return claim("S1-8", {"s1_proposed": r1, "s2_proposed": r2})

    c = s18([rec(0, ipm=30, tb=7, wall=10.0), rec(1, ipm=5, tb=1, wall=9.99)],
            [rec(0, ipm=3)], warmup_ms={"a": 1.23456})
    assert c.proposed["cost_model"] == ("999 us/attempt + 99.9 us/IPM iteration + 9.99 "
                                        "us/tie-break iteration, measured 2030-01-01 on "
                                        "unknown CPU")
    assert c.proposed["T_ms"] == 10.0                           # scenario 1's period
    assert (c.proposed["worst_sample_ipm_iterations"],
            c.proposed["worst_sample_tie_break_iterations"]) == (30, 7)
    assert c.proposed["info_over_T_wall_solves"] == 1           # 10.0 ms is not within T
    assert c.proposed["warmup_ms_before_loops"] == 1.235
    round_cost = replace(cost, c_attempt_ms=1.0, c_ipm_ms=0.5, c_tb_ms=0.25)
    monkeypatch.setattr(compute_cost, "load_cost_model", lambda: round_cost)
    at_T = s18([rec(0, ipm=18)])
    assert at_T.proposed["max_model_ms"] == 10.0 and not at_T.passed
    assert s18([rec(0, ipm=16, tb=3)]).passed                 # 9.75 ms


def test_s1_9_theta_inside_the_box():
    r = run()
    lo, hi = r.config.observer.theta_bounds

    def s19(theta):
        return claim("S1-9", {"s1_proposed": run(theta=theta),
                              "s1_baseline": run("baseline", theta=hi + 0.1)})

    c = s19(0.5 * (lo + hi))
    assert c.passed is True
    assert c.proposed == {"theta_min": pytest.approx(0.5 * (lo + hi)),
                          "theta_max": pytest.approx(0.5 * (lo + hi)), "time_outside_box_s": 0.0}
    assert c.baseline["time_outside_box_s"] == pytest.approx(3.0)
    assert s19(hi).passed                                       # on the bound is inside
    out = s19(lambda t: np.where((t > 1.0) & (t < 1.02), hi + 0.01, hi))
    assert not out.passed and out.proposed["time_outside_box_s"] == pytest.approx(9 * DT)


# ----------------------------------------------------------------------------- scenario 2
def after_step(f):
    return lambda t: np.where(t >= 2.0, f(t - 2.0), 0.0)


def test_s2_1_settles_after_the_step():
    bd = 0.02 * 25.0
    base = run("baseline", "scenario2", x2=0.3)
    c = claim("S2-1", {"s2_proposed": run(scenario="scenario2", x2=after_step(decay)),
                       "s2_baseline": base})
    assert c.passed is True
    assert c.proposed == {"settling_time_wheel_speed_s": pytest.approx(0.232),  # ln(10)/10 = 0.2303
                          "final_abs_x2": pytest.approx(5 * math.exp(-10)), "band_rad_s": bd}
    assert c.baseline == {"settling_time_wheel_speed_s": 0.0, "final_abs_x2": pytest.approx(0.3)}
    at_band = claim("S2-1", {"s2_proposed": run(scenario="scenario2", x2=bd),
                             "s2_baseline": base})
    assert math.isfinite(at_band.proposed["settling_time_wheel_speed_s"])
    assert not at_band.passed
    late = claim("S2-1", {"s2_proposed": run(scenario="scenario2", x2=lambda t: np.where(
        (t > 2.8) & (t < 2.9), 1.0, 0.0)), "s2_baseline": base})
    assert late.proposed["settling_time_wheel_speed_s"] == math.inf and not late.passed


def test_s2_2_peak_twist_after_the_step():
    def ramp(slope, spike=0.0):
        return lambda t: np.where((t >= 2.0) & (t <= 3.5 + 1e-9), slope * (t - 2.0),
                                  np.where((t < 1.9) | (t > 3.6), spike, 0.0))

    def s22(xp, xb):
        return claim("S2-2", {"s2_proposed": run(scenario="scenario2", t_end=4.0, x3=xp),
                              "s2_baseline": run("baseline", "scenario2", t_end=4.0, x3=xb)})

    c = s22(ramp(0.01, spike=1.0), ramp(0.02))    # outside [2, 3.5] s: not read
    assert c.passed is True
    assert c.proposed == {"peak_abs_x3_rad": pytest.approx(0.015),
                          "rms_twist_rate_rad_s": pytest.approx(0.01, rel=1e-6)}
    assert c.baseline == {"peak_abs_x3_rad": pytest.approx(0.03),
                          "rms_twist_rate_rad_s": pytest.approx(0.02, rel=1e-6)}
    assert not s22(ramp(0.02), ramp(0.02)).passed
    assert not s22(ramp(-0.03), ramp(0.02)).passed     # |x3| is compared


def test_s2_3_baseline_at_the_bound_and_a_lower_proposed_amplitude():
    def sat(t):
        return np.where((t >= 0.5) & (t < 0.6), 100.0, _pulse(20.0)(t))

    def s23(ub, up=None):
        up = _pulse(10.0) if up is None else up
        return claim("S2-3", {"s2_proposed": run(scenario="scenario2", u=up),
                              "s2_baseline": run("baseline", "scenario2", u=ub)})

    c = s23(sat)
    assert c.passed is True
    assert c.baseline["u_saturated_fraction_after_0p1s"] == pytest.approx(50 / (1501 - 50))
    assert c.baseline["p2p_T_m_after_0p1s"] == 120.0 and c.proposed["p2p_T_m_after_0p1s"] == 20.0
    assert c.proposed["u_saturated_fraction_after_0p1s"] == 0.0
    only_early = s23(lambda t: np.where(t < 0.05, 100.0, _pulse(20.0)(t)))
    assert only_early.baseline["u_saturated_fraction_after_0p1s"] == 0.0
    assert not only_early.passed
    assert not s23(sat, up=lambda t: np.where(t > 0.5, 70.0, -50.0)).passed   # p2p equal


def _road(noise=0.0, osc=0.0, change=3.0, offset=0.0):
    """T_road: 40 N m, +5 at the switch (1 s), +change at the step (2 s); alternating noise of
    +-noise on [0.5, 0.9) s and +-osc on [1.5, 2) s."""
    def f(t):
        k = np.arange(len(t))
        sign = np.where(k % 2 == 0, 1.0, -1.0)
        T = np.where(t < 1.0 - 1e-9, 40.0, np.where(t < 2.0 - 1e-9, 45.0, 45.0 + change))
        T = T + np.where((t >= 0.5 - 1e-12) & (t < 0.9), noise * sign, 0.0)
        T = T + np.where((t >= 1.5 - 1e-12) & (t < 2.0 - 1e-9), osc * sign, 0.0)
        return T + offset
    return f


def test_s2_4_road_torque_jumps_at_the_switch_and_changes_with_the_speed():
    def s24(rp_road=None, rb_road=None, scenario="scenario2", cfg=None):
        rp = run(scenario=scenario, T_road=rp_road or _road(),
                 w_eff=lambda t: np.where(t >= 1.0 - 1e-9, 2.0, 0.0), cfg=cfg)
        rb = run("baseline", scenario, T_road=rb_road or _road(offset=0.1), cfg=cfg)
        key = "s1" if scenario == "scenario1" else "s2"
        return claim("S2-4", {f"{key}_proposed": rp, f"{key}_baseline": rb}) if key == "s2" \
            else C._s2_4(S.ClaimContext(S.ReproductionRuns(s2_proposed=rp, s2_baseline=rb),
                                        STABLE))

    c = s24()
    assert c.passed is True
    expect = {"T_road_jump_at_switch_Nm": pytest.approx(5.0),
              "max_one_step_change_before_switch_Nm": 0.0,
              "T_road_before_step_Nm": pytest.approx(45.0),
              "p2p_T_road_before_step_Nm": 0.0,
              "T_road_change_over_step_Nm": pytest.approx(3.0)}
    assert c.proposed == {**expect, "w_eff_jump_at_switch_Nm_schedule_only": 2.0}
    assert c.baseline == {**expect, "T_road_before_step_Nm": pytest.approx(45.1),
                          "max_abs_T_road_proposed_minus_baseline_Nm": pytest.approx(0.1)}
    noisy = s24(_road(noise=0.25))                        # 10 x 0.5 = 5: not above the jump
    assert noisy.proposed["max_one_step_change_before_switch_Nm"] == 0.5 and not noisy.passed
    assert s24(_road(noise=0.2)).passed
    assert not s24(rb_road=_road(noise=0.25, offset=0.1)).passed     # the baseline's too
    osc = s24(_road(osc=1.5))                             # p2p 3 = the change: not above it
    assert osc.proposed["p2p_T_road_before_step_Nm"] == 3.0
    assert osc.proposed["T_road_change_over_step_Nm"] == pytest.approx(3.0)
    assert not osc.passed and s24(_road(osc=1.4)).passed
    assert not s24(rb_road=_road(osc=1.5, offset=0.1)).passed
    assert not s24(_road(change=-3.0)).passed and not s24(_road(change=0.0)).passed
    no_step = s24(scenario="scenario1")                   # no reference step in scenario 1
    assert no_step.passed is False
    assert no_step.proposed == {"switch_times": [1.0], "t_step": 0.0} and no_step.baseline == {}
    r = run(scenario="scenario2")
    one = replace(r.config, road=replace(r.config.road, segments=r.config.road.segments[:1]))
    flat = replace(r, config=one)
    c = C._s2_4(S.ClaimContext(S.ReproductionRuns(s2_proposed=flat, s2_baseline=flat), STABLE))
    assert c.passed is False and c.proposed == {"switch_times": [], "t_step": 2.0}


def _s2_4_at(t_switch, t_step, road, w_eff=0.0):
    """S2-4 on two equal runs of scenario 2 with the road switch at ``t_switch`` and the
    reference step at ``t_step`` (s)."""
    from camt_mpc.model.params import RoadConditions, RoadSchedule

    cfg = {"reference": {"omega_w": [[0.0, 18.0], [t_step, 25.0]]}}
    r = run(scenario="scenario2", T_road=road, w_eff=w_eff, cfg=cfg)
    sched = RoadSchedule(((0.0, RoadConditions()), (t_switch, RoadConditions(C_d=0.4))))
    r = replace(r, config=replace(r.config, road=sched))
    return claim("S2-4", {"s2_proposed": r, "s2_baseline": r})


def test_s2_4_reads_the_samples_around_the_switch():
    def road(t_sw, t_step, change=3.0, pre=None, extra=None):
        def f(t):
            before = pre(t) if pre else np.full_like(t, 40.0)
            T = np.where(t < t_sw - 1e-9, before,
                         np.where(t < t_step - 1e-9, 45.0, 45.0 + change))
            return T + (extra(t) if extra else 0.0)
        return f

    # a ramp before the switch: the jump is from the sample just before it
    c = _s2_4_at(1.0, 2.0, road(1.0, 2.0, pre=lambda t: 40.0 + t),
                 w_eff=lambda t: np.where(t < 1.0 - 1e-9, 1.0 + t, 3.0))
    assert c.proposed["T_road_jump_at_switch_Nm"] == pytest.approx(45.0 - 40.998, rel=1e-9)
    assert c.proposed["max_one_step_change_before_switch_Nm"] == pytest.approx(DT, rel=1e-6)
    assert c.proposed["w_eff_jump_at_switch_Nm_schedule_only"] == pytest.approx(3.0 - 1.998)
    assert c.passed
    # a disturbance more than 0.5 s before the switch is not the switch's noise
    early = _s2_4_at(1.0, 2.0, road(1.0, 2.0, extra=lambda t: np.where(
        (t > 0.1) & (t < 0.4), 3.0 * np.sin(40 * t), 0.0)))
    assert early.proposed["max_one_step_change_before_switch_Nm"] == 0.0 and early.passed
    # a switch at the first step: nothing before it to measure the noise on
    first = _s2_4_at(0.002, 2.0, road(0.002, 2.0))
    assert first.proposed["max_one_step_change_before_switch_Nm"] == 0.0
    assert first.proposed["T_road_jump_at_switch_Nm"] == 5.0 and first.passed
    # a reference step within the first second is a step (only t_step <= 0 is none)
    assert _s2_4_at(0.5, 1.0, road(0.5, 1.0)).passed
    small = _s2_4_at(1.0, 2.0, road(1.0, 2.0, change=0.5))       # any positive change
    assert small.proposed["T_road_change_over_step_Nm"] == 0.5 and small.passed


def _converging(x2=None, est=None, **kw):
    return run(scenario="scenario2", x2=after_step(decay) if x2 is None else x2, est=est, **kw)


def never(t):
    return 10 * np.exp(-5 * t) + 0.2


def late_blip(t):
    return np.where((t > 2.8) & (t < 2.9), 1.0, 0.0)


@pytest.mark.parametrize(("cid", "other"), [("S2-5", "s2_proposed_design_L"),
                                            ("S2-6", "s2_proposed_box09")])
def test_s2_5_and_s2_6_both_runs_settle_and_converge(cid, other):
    def ev(a, b):
        return claim(cid, {"s2_proposed": a, other: b})

    L = [[0.0, 3.0, 0.0], [0.0, 4.0, 0.0]]
    c = ev(_converging(), _converging(observer_L=L))
    assert c.passed is True and c.baseline == {}
    k1, k2 = ("L51", "L_theorem2") if cid == "S2-5" else ("box_058", "box_0_09")
    assert set(c.proposed) == {k1, k2}
    d = c.proposed[k1]
    assert d["settling_time_wheel_speed_s"] == pytest.approx(0.232)
    assert d["final_abs_x2"] == pytest.approx(5 * math.exp(-10))
    assert d["time_outside_box_s"] == 0.0 and d["time_to_1pct_est_err_s"] == pytest.approx(0.922)
    assert d["estimation_error_final"] == pytest.approx(10 * math.exp(-15))
    lo, hi = run(scenario="scenario2").config.observer.theta_bounds
    assert d["theta_max"] == pytest.approx(0.5 * (lo + hi))
    if cid == "S2-5":
        assert set(d) == {"settling_time_wheel_speed_s", "final_abs_x2", "time_outside_box_s",
                          "theta_max", "estimation_error_final", "time_to_1pct_est_err_s",
                          "peak_abs_twist_dev_rad", "u_saturated_fraction"}
        assert c.proposed[k2]["L"] == L and "L" not in d
        tw = ev(_converging(x3=0.02, u=100.0), _converging(x3=-0.05))
        assert tw.proposed[k1]["peak_abs_twist_dev_rad"] == 0.02
        assert tw.proposed[k1]["u_saturated_fraction"] == 1.0
        assert tw.proposed[k2]["peak_abs_twist_dev_rad"] == 0.05
        assert tw.proposed[k2]["u_saturated_fraction"] == 0.0
    else:
        assert len(d) == 6
    for a, b in ((_converging(est=never), _converging()), (_converging(), _converging(est=never)),
                 (_converging(x2=late_blip), _converging()),
                 (_converging(), _converging(x2=late_blip))):
        assert not ev(a, b).passed


# ----------------------------------------------------------------------------- support
def test_signal_helpers():
    r = run(x2=lambda t: t, u=lambda t: np.where(t < 0.1, 100.0, np.where(t > 2.9, -100.0,
                                                                             1.0)))
    t = r.data["t"]
    assert np.array_equal(S.window(r, "t", 1.0, 1.01), t[500:506])
    assert np.array_equal(S.window(r, "t", 2.99), t[-6:])
    assert S.band(r) == pytest.approx(0.36)
    assert S.steady(r) == pytest.approx(2.75)
    assert S.steady(r, "x2", 1.0) == pytest.approx(2.5)
    assert S.steady(r, span=0.002) == pytest.approx(2.999)
    n_late = int(np.sum(t >= 0.1 - 1e-12))
    assert S.saturated_fraction(r) == pytest.approx(np.sum(t > 2.9) / n_late)
    assert S.saturated_fraction(r, 0.0) == pytest.approx((np.sum(t > 2.9) + 50) / len(t))
    r.data["u"] = np.where(t < 0.1, 99.99999995, 0.0)         # 1e-9 below the bound: at it
    assert S.saturated_fraction(r, 0.0) == pytest.approx(50 / len(t))
    r.data["u"] = np.where(t < 0.1, 100.0 * (1 - 1e-9), 0.0)       # exactly on the threshold
    assert S.saturated_fraction(r, 0.0) == pytest.approx(50 / len(t))
    a = S.amplitudes(r, "x2")
    assert a == {"peak_x2": pytest.approx(3.0), "peak_x2_after_0p1s": pytest.approx(3.0),
                 "p2p_x2": pytest.approx(3.0),
                 "rms_x2": pytest.approx(np.sqrt(np.mean(t**2)))}
    neg = S.amplitudes(run(u=lambda t: np.where(t < 0.05, -80.0, 5.0 - t)), "u")
    assert neg["peak_u"] == 80.0 and neg["peak_u_after_0p1s"] == pytest.approx(4.9)
    assert S.baseline_K(run(baseline_K=[1.0, 2.0, 3.0])).shape == (1, 3)
    assert S.settles({"settling_time_wheel_speed_s": 1.0, "final_abs_wheel_speed_err": 2.0,
                      "other": 3}) == {"settling_time_wheel_speed_s": 1.0, "final_abs_x2": 2.0}
    recs = [rec(0), rec(1, branch=Branch.HELD), rec(2, branch=Branch.FALLBACK),
            rec(3, branch=Branch.INITIAL), rec(4, branch=Branch.NAN_GUARD)]
    assert [x.k for x in S.solves(run(records=recs))] == [0, 2]


def test_tone_and_extrema():
    t = np.arange(0.0, 2.0, 0.001)
    x = 0.3 + 2 * t - 0.5 * t**2 + 0.7 * np.sin(2 * np.pi * 3 * t + 0.4)
    assert S.tone_amplitude(t, x, 3.0) == pytest.approx(0.7, rel=1e-9)
    assert S.tone_amplitude(t + 5.0, x, 3.0) == pytest.approx(0.7, rel=1e-9)   # from t[0]
    assert S.tone_amplitude(t, x - 0.7 * np.sin(2 * np.pi * 3 * t + 0.4), 3.0) < 1e-9
    assert S.extrema_count(np.array([0.0, 1.0, 0.0, 1.0, 0.0])) == 3
    assert S.extrema_count(np.array([0.0, 1.0, 1.0, 2.0])) == 0      # a flat step: no extremum
    assert S.extrema_count(np.array([0.0, 1.0, 1.0 - 1e-10, 2.0])) == 0   # below 1e-9 |x|max
    assert S.extrema_count(np.array([0.0, 1.0, 1.0 - 1e-8, 2.0])) == 2
    assert S.extrema_count(np.array([0.0, 1e-10, 0.0])) == 0        # 1e-9 of max(1, |x|)
    assert S.extrema_count(np.array([0.0, 2e-9, 0.0])) == 1
    assert S.extrema_count(np.array([0.0, 1e-9, 0.0])) == 0         # on the threshold: flat
    assert S.extrema_count(np.array([0.0, 10.0, 10.0 - 5e-9, 20.0])) == 0   # 1e-9 x 20


def test_context_runs_and_metrics():
    rp, rb = run(), run("baseline")
    ctx = S.ClaimContext(S.ReproductionRuns(s2_proposed=rp, s1_baseline=rb), STABLE)
    assert ctx.run("s1_proposed|s2_proposed") is rp and ctx.run("s1_baseline") is rb
    with pytest.raises(KeyError, match="run 's1_proposed' is not in the set"):
        ctx.run("s1_proposed")
    m = ctx.metrics("s2_proposed")
    assert ctx.metrics("s2_proposed") is m and m["controller"] == "proposed"
    assert ctx.metrics("s1_baseline")["controller"] == "baseline"
    assert ctx.A_vertices == STABLE.A_vertices and ctx.certificate is None
    runs = S.ReproductionRuns(s1_baseline=rb, s2_proposed_box09=rp)
    assert runs.available() == ("s1_baseline", "s2_proposed_box09")
    assert S.ReproductionRuns.from_mapping({"s2_baseline": rb}).s2_baseline is rb
    with pytest.raises(ConfigError) as e:
        S.ReproductionRuns(s2_baseline=1.5)
    assert e.value.field == "runs.s2_baseline" and e.value.value == "float"
    assert e.value.allowed == "a SimulationResult or None"
    with pytest.raises(ConfigError, match="a run name: s1_proposed, s1_baseline, ") as e:
        S.ReproductionRuns.from_mapping({"s3": rb})
    assert e.value.field == "runs.s3" and e.value.value == "s3"
    assert e.value.choices == tuple(S.RUN_DESCRIPTIONS)


def test_claim_record_and_table_text():
    a = S.Claim("S9-1", "st", "crit", "because",
                {"x": 1.23456, "n": 3, "d": {"a": 0.5, "b": "s"}}, {"y": 2.0}, passed=True)
    b = S.Claim("S9-2", "st2", "crit2", "why2", passed=False)
    m = S.Claim("S9-3", "st3", "crit3", evaluated=False, missing=("s1_proposed", "c"))
    assert (a.verdict, b.verdict, m.verdict) == ("PASS", "FAIL", "NOT EVALUATED")
    assert S.Claim("S9-4", "s", "c", evaluated=False, passed=True).verdict == "NOT EVALUATED"
    assert m.to_dict() == {"id": "S9-3", "statement": "st3", "criterion": "crit3", "why": "",
                           "proposed": {}, "baseline": {}, "passed": False, "evaluated": False,
                           "missing": ["s1_proposed", "c"], "verdict": "NOT EVALUATED"}
    assert a.to_dict()["verdict"] == "PASS" and a.to_dict()["proposed"]["n"] == 3
    rule = "-" * 100
    pad = " " * 20
    expect = "\n".join([
        f"{'claim':6} {'verdict':13} criterion", rule,
        "S9-1   PASS          crit", f"{pad}why: because",
        f"{pad}proposed: x=1.235, n=3, d={{a: 0.5, b: s}}", f"{pad}baseline: y=2",
        "S9-2   FAIL          crit2", f"{pad}why: why2",
        "S9-3   NOT EVALUATED crit3", f"{pad}why: ", f"{pad}missing: s1_proposed, c",
        "S9-6   NOT EVALUATED c6", f"{pad}why: ", f"{pad}missing: x",
        rule, "1 of 2 evaluated claims pass", "not evaluated (2): S9-3, S9-6"])
    m2 = S.Claim("S9-6", "s", "c6", evaluated=False, missing=("x",))
    assert S.format_claims_table([a, b, m, m2]) == expect
    many = S.Claim("S9-5", "s", "c", "w", {f"k{i}": i for i in range(12)})
    line = S.format_claims_table([many]).split("\n")[4]
    assert line == pad + "proposed: " + ", ".join(f"k{i}={i}" for i in range(10))
    assert S.format_claims_table([b]).split("\n")[-1] == "0 of 1 evaluated claims pass"
