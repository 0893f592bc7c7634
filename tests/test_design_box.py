"""The design box computed from the scenario (issue 20, item 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.sim.closed_loop import build
from camt_mpc.sim.config import load_scenario, scenario_from_dict
from camt_mpc.sim.design_box import computed_box


def test_box_follows_the_equations():
    """theta_lo = (1 - m) k_lo (omega_lo + r_lo), theta_hi = (1 + m) k_hi (omega_hi + r_hi)."""
    cfg = load_scenario("scenario2")
    v = cfg.vehicle
    k = [v.k_a(c) for _, c in cfg.road.segments]
    lo, hi = computed_box(cfg, 0.1)
    assert math.isclose(lo, 0.9 * min(k) * (13.0 + 18.0))
    assert math.isclose(hi, 1.1 * max(k) * (25.0 + 25.0))
    assert cfg.observer.theta_auto and cfg.observer.theta_bounds == (lo, hi)


def test_explicit_box_is_kept_and_margin_is_checked():
    cfg = scenario_from_dict({"scenario": {"base": "scenario2"},
                              "observer": {"theta_bounds": [-0.58, 0.58]}})
    assert cfg.observer.theta_bounds == (-0.58, 0.58) and not cfg.observer.theta_auto
    with pytest.raises(ConfigError, match="observer.theta_margin"):
        scenario_from_dict({"observer": {"theta_margin": 2.0}})


def test_scenario2_stays_inside_its_computed_box():
    from camt_mpc.sim.closed_loop import simulate
    cfg = scenario_from_dict({"scenario": {"base": "scenario2"},
                              "simulation": {"t_end_s": 4.0}})
    res = simulate(build(cfg), "baseline")
    m = res.metrics()
    assert m["theta_outside_box_s"] == 0.0 and m["theta_max"] < cfg.observer.theta_bounds[1]
    # theta = k_a(road at t) (omega_w + omega_w*) recomputed from the trajectory (eq. (4))
    d, v = res.data, cfg.true_vehicle
    theta = np.array([v.k_a(cfg.road.at(t)) for t in d["t"]]) * (d["omega_w"]
                                                                 + d["omega_w_ref"])
    lo, hi = cfg.observer.theta_bounds
    assert np.allclose(d["theta"], theta, rtol=1e-9)
    assert lo < theta.min() and theta.max() < hi and m["theta_max"] == pytest.approx(theta.max())


def test_uncertified_computed_box_is_refused_with_the_box_and_the_lmi(monkeypatch):
    """No certified design for the box: a ConfigError naming the box and the failing (41)
    pair, never a silent fallback to another box."""
    import camt_mpc.sim.design_box as db

    class Failed:
        certified = False
        certificate_max_eig = np.array([[-1e-3, 0.25], [-1e-3, -1e-3]])

    monkeypatch.setattr(db, "_CERTIFIED", {})
    monkeypatch.setattr("camt_mpc.design.certify_observer_gains", lambda *a, **k: Failed())
    with pytest.raises(ConfigError) as err:
        build(load_scenario("scenario1"))
    msg = str(err.value)
    assert "observer.theta_bounds" in msg and "auto = [0.3009, 0.6397]" in msg
    assert "(i = 1, j = 2)" in msg and "+0.25" in msg
