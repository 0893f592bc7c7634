"""Compiled closed loop (issue 10): same trajectories as the pure-Python RK4 loop."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.control.baseline import StateFeedbackBaseline
from camt_mpc.errors import ConfigError
from camt_mpc.model.params import RoadConditions, VehicleParams
from camt_mpc.model.plant import CAMTPlant, rhs_with_conditions
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def _setup(t_end: float, noise: float = 0.0, gain_hold: bool = False):
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, controller=replace(cfg.controller, gain_hold=gain_hold),
                  simulation=replace(cfg.simulation, t_end_s=t_end, noise_std=noise, seed=7))
    return build(cfg)


def _max_rel_diff(a: dict, b: dict) -> float:
    assert set(a) == set(b)
    # relative difference, with values below 1e-6 compared absolutely against 1e-6
    return max(float(np.max(np.abs(a[k] - b[k]) / np.maximum(np.abs(a[k]), 1e-6))) for k in a)


@pytest.mark.parametrize("kind", ["proposed", "baseline"])
def test_compiled_matches_python_loop(kind):
    setup = _setup(1.2, noise=0.01)     # crosses the road switch at 1 s; noisy measurement
    py = simulate(setup, kind, engine="python")
    cc = simulate(setup, kind, engine="compiled")
    assert py.info["engine"] == "python" and cc.info["engine"] == "compiled"
    assert len(cc.data["t"]) == 1201
    assert _max_rel_diff(py.data, cc.data) < 1e-9
    assert len(py.compute_times_s) == len(cc.compute_times_s)
    if kind == "proposed":
        assert [r.u for r in py.mpc_records] == pytest.approx([r.u for r in cc.mpc_records],
                                                              rel=1e-9, abs=1e-12)


def test_other_continuous_controllers_use_python_loop():
    class Wrapped(StateFeedbackBaseline):
        continuous_gain = None

    setup = _setup(0.05)
    K = setup.config.baseline.K
    res = simulate(setup, Wrapped(K, 100.0))
    ref = simulate(setup, StateFeedbackBaseline(K, 100.0))
    assert res.info["engine"] == "python" and ref.info["engine"] == "compiled"
    assert _max_rel_diff(res.data, ref.data) < 1e-9
    with pytest.raises(ConfigError, match="engine"):
        simulate(setup, "baseline", engine="fortran")


def test_classes_call_the_compiled_equations():
    v, c = VehicleParams(), RoadConditions()
    z = np.array([200.0, 13.0, 0.01])
    T_f = v.c_f * (z[0] / v.i - z[1]) + v.k_f * z[2]
    want = [(50.0 - T_f / v.i - v.c_m * z[0]) / v.J_mg,
            (T_f - v.k_a(c) * z[1] ** 2 - v.w_load(c)) / v.J_v, z[0] / v.i - z[1]]
    assert np.allclose(rhs_with_conditions(v, c, z, 50.0), want, rtol=1e-14)
    assert np.array_equal(CAMTPlant(v).rhs(0.0, z, 50.0), rhs_with_conditions(v, c, z, 50.0))
    obs = _setup(0.01).observer
    xh, u, y = np.array([1.0, -0.5, 1e-3]), np.array([3.0]), np.array([0.2])
    th = obs.theta_hat(0.2, 18.0)
    want = (obs.model.A(th) @ xh + obs.model.B @ u + obs.gain(th) @ (y - obs.model.C @ xh))
    assert np.allclose(obs.rhs(xh, u, y, 18.0), want, rtol=1e-12)
