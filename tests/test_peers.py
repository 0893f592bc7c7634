"""Peer controllers (LQR on the estimate, speed PI) behind the common controller interface."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.control.peers import ObserverLQR, SpeedPI
from camt_mpc.errors import ConfigError
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def test_lqr_gain_stabilises_the_euler_model(paper_model):
    lqr = ObserverLQR(paper_model, np.diag([4e-4, 4e-2, 1e4]), np.array([[1e-4]]), 0.01, 100.0)
    for A in paper_model.A_vertices:
        Ad = np.eye(3) + 0.01 * A
        rho = np.max(np.abs(np.linalg.eigvals(Ad + 0.01 * paper_model.B @ lqr.K)))
        assert rho < 1.0
    assert abs(lqr.control(0, 0.0, np.array([0.0, 0.0, 1.0]), np.zeros(3))[0]) == 100.0


def test_pi_removes_the_offset_a_grade_causes():
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=4.0))
    road = cfg.road.segments
    hill = replace(road[1][1], grade_rad=0.01)        # 1 % grade after t = 1 s, unknown to both
    cfg = replace(cfg, road=type(cfg.road)(((0.0, road[0][1]), (1.0, hill))))
    setup = build(cfg)
    pi = simulate(setup, "pi").metrics()
    prop = simulate(setup, "proposed", solver="reference").metrics()
    assert pi["final_abs_wheel_speed_err"] < 0.05
    assert prop["final_abs_wheel_speed_err"] > 2 * pi["final_abs_wheel_speed_err"]


def test_unknown_controller_kind():
    setup = build(load_scenario("scenario1"))
    with pytest.raises(ConfigError, match="controller"):
        setup.make_controller("fuzzy")
    with pytest.raises(ConfigError):
        SpeedPI(setup.config.vehicle, 0.01, 100.0, omega_n=-1.0)
