"""Certificate margins (issue 20, item 2): block margins, the centred point, radii, and the
per-sample margin of the online solutions."""

from __future__ import annotations

import numpy as np
import pytest

from camt_mpc.design import theorem2
from camt_mpc.design.margin import block_margins, centred_design, perturbation_radius
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams


@pytest.fixture(scope="module")
def design():
    v = VehicleParams()
    m = PolytopicErrorModel.from_vehicle(v, ParameterBox(-0.58, 0.58))
    return v, theorem2(m, refine_gain=1.1)


def test_centred_point_has_more_margin_and_the_same_gains(design):
    v, d = design
    c = centred_design(d)
    assert c.certified and np.allclose(c.L, d.L)
    assert c.gamma == pytest.approx(1.01 * d.gamma, rel=1e-6)
    bd, bc = block_margins(d), block_margins(c)
    assert min(bd.values()) > 0 and min(bc.values()) > 10 * min(bd.values())


def test_radius_is_where_the_certificate_stops(design):
    """Bisection: the same X, L, F certify at the radius and fail just beyond it."""
    from camt_mpc.design.margin import _certifies
    from camt_mpc.settings import DEFAULT_TOLERANCES as tol
    v, d = design
    r = perturbation_radius(d, v, rtol=1e-3)
    for name in ("k_f", "c_f", "J_v"):
        assert 0 < r[name] < 0.9
        assert _certifies(d, v, {name: 1 + r[name]}, tol)
        assert _certifies(d, v, {name: 1 - r[name]}, tol)
        bad = [_certifies(d, v, {name: 1 + s * r[name] * 1.02}, tol) for s in (-1, 1)]
        assert not all(bad)
    assert r["joint"] <= min(r["k_f"], r["c_f"], r["J_v"]) * 1.001


def test_online_margin_per_sample_and_minimum_in_metrics(monkeypatch):
    """Each solved sample's lmi_margin is min_b lambda_min(G_b) / max(1, ||G_b||_2) of the
    applied point, recomputed here with numpy from the LMI blocks (not the verifier's numbers);
    the metrics report the minimum."""
    from camt_mpc.control.mpc import LPVMPCController
    from camt_mpc.online.problem import lmi_blocks
    from camt_mpc.sim.closed_loop import build, simulate
    from camt_mpc.sim.config import scenario_from_dict

    applied = []
    inner = LPVMPCController._applied_point

    def spy(self, att, xs, Fs_prev, z_star):
        out = inner(self, att, xs, Fs_prev, z_star)
        if out[0] is not None:
            applied.append((att.prob, xs.copy(), Fs_prev.copy(), out[0].copy()))
        return out

    monkeypatch.setattr(LPVMPCController, "_applied_point", spy)
    cfg = scenario_from_dict({"scenario": {"base": "scenario1"}, "simulation": {"t_end_s": 0.3}})
    res = simulate(build(cfg), "proposed")
    m = [x.lmi_margin for x in res.mpc_records if x.branch == "solved"]
    assert m and all(x > 0 for x in m)
    assert len(applied) == len(m) + 1                 # the first is the solve of F(-1)
    for x, (prob, xs, Fs, z) in zip(m, applied[1:], strict=True):
        blocks = [0.5 * (G + G.T) for G in lmi_blocks(prob, xs, Fs, z)]
        ref = min(np.linalg.eigvalsh(G)[0] / max(1.0, np.linalg.norm(G, 2)) for G in blocks)
        assert x == pytest.approx(ref, rel=1e-6, abs=1e-12)
    assert res.metrics()["lmi_margin_min"] == pytest.approx(min(m))
    r = [x.lmi_radius for x in res.mpc_records if x.branch == "solved"]
    assert all(x > 0 for x in r)
    assert res.metrics()["lmi_radius_min"] == pytest.approx(min(r))


def test_theorem2_can_return_the_centred_point(design):
    """theorem2(centre=0.01) returns the strictly feasible point itself: same L, gamma within
    1 %, a positive uniform margin, certified (numpy (41))."""
    v, d = design
    c = theorem2(d.model, refine_gain=1.1, centre=0.01)
    assert c.certified and c.margin_s > 0 and np.allclose(c.L, d.L)
    assert c.gamma == pytest.approx(1.01 * d.gamma, rel=1e-6)


def test_normalised_margin_is_the_same_certificate_better_conditioned(design):
    """The congruence T = diag(diag(X)^-1/2, I/gamma, I) keeps every block's sign (Sylvester)
    and lifts the relative margin of the centred point above the 1e-6 target, which the scaled
    coordinates cannot reach (lambda_min(-W) <= gamma^2 there)."""
    from camt_mpc.design.margin import TARGET_REL_MARGIN, normalised_block_margins
    v, d = design
    c = centred_design(d)
    raw, nrm = block_margins(c), normalised_block_margins(c)
    assert raw.keys() == nrm.keys()
    assert all((raw[k] > 0) == (nrm[k] > 0) for k in raw)
    assert min(raw.values()) < TARGET_REL_MARGIN <= min(nrm.values())
