"""Drive cycles as references (an extension): data, feed-forward, a short closed-loop slice."""

from __future__ import annotations

import numpy as np
import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.model.cycles import CYCLES, load_cycle
from camt_mpc.model.lpv import steady_state
from camt_mpc.model.params import RoadConditions, VehicleParams
from camt_mpc.model.plant import rhs_with_conditions
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario, scenario_from_dict


def test_cycles_load_with_documented_statistics():
    udds = load_cycle("udds")
    assert udds.duration_s == 1369
    v, t = udds.speed_mps, udds.time_s
    dist_km = float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t))) / 1e3
    assert dist_km == pytest.approx(11.99, abs=0.01)           # SOURCES.md
    for name in CYCLES:
        c = load_cycle(name)
        assert c.speed_mps.min() >= 0 and c.duration_s > 500


def test_acceleration_feedforward_is_the_rigid_body_motion():
    v, road = VehicleParams(), RoadConditions()
    a = 3.0  # rad/s^2 at the wheel
    ss = steady_state(v, road, 20.0, a)
    dz = rhs_with_conditions(v, road, ss.z, ss.T_m)
    assert dz == pytest.approx([v.i * a, a, 0.0], abs=1e-9)


def test_cycle_reference_and_validation():
    cfg = load_scenario("udds")
    assert cfg.reference.cycle == "udds"
    t = 30.0
    assert cfg.reference.at(t) == pytest.approx(load_cycle("udds").speed(t) / 0.281)
    with pytest.raises(ConfigError, match="simulation.t_end_s"):
        scenario_from_dict({"scenario": {"base": "scenario1"}, "reference": {"cycle": "udds"},
                            "simulation": {"t_end_s": 2000.0}})
    with pytest.raises(ConfigError, match="reference.cycle"):
        scenario_from_dict({"reference": {"cycle": "ftp99"}})
    with pytest.raises(ConfigError, match="reference.speed_scale"):
        scenario_from_dict({"reference": {"speed_scale": 2.0}})


def test_short_cycle_slice_tracks():
    cfg = scenario_from_dict({
        "scenario": {"base": "scenario1", "name": "udds-slice"},
        "road": [{"t_start_s": 0.0}],
        "reference": {"cycle": "udds", "cycle_offset_s": 20.0},
        "initial": {"state": [0.0, 0.0, 0.00754]},
        "observer": {"gains": "paper", "theta_bounds": [-0.58, 0.58]},
        "controller": {"solver": "ipm"},
        "simulation": {"t_end_s": 6.0, "dt_s": 0.002},
    })
    res = simulate(build(cfg), "proposed")
    d = res.data
    udds, t = load_cycle("udds"), d["t"]
    trace = np.interp(20.0 + t, udds.time_s, udds.speed_mps) / cfg.vehicle.r_w
    per = int(round(cfg.controller.T / cfg.simulation.dt_s))    # held between the samples
    assert np.allclose(d["omega_w_ref"][::per], trace[::per])    # the reference is the trace
    assert d["omega_w"][0] < 1.0 and d["omega_w"].max() > 5.0    # the vehicle pulls away
    err = d["omega_w"] - d["omega_w_ref"]                         # the plant's, not x2
    assert np.max(np.abs(err[t > 2.0])) < 0.1 * d["omega_w_ref"].max()
    assert np.ptp(d["T_m_ref"]) > 10.0                           # feed-forward follows the trace
