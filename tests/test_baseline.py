"""Baseline [4] (issue 3, item 4): stable in continuous time, unstable sampled at 10 ms."""

from __future__ import annotations

import numpy as np
import pytest

from camt_mpc.control.baseline import (
    StateFeedbackBaseline,
    largest_stabilising_period,
    sampled_loop_spectral_radius,
)
from camt_mpc.paper import PAPER_K

K = np.array([PAPER_K])


def test_continuous_loop_is_stable_with_plus_sign(paper_model):
    for A in paper_model.A_vertices:
        ev = np.linalg.eigvals(A + paper_model.B @ K)
        assert np.max(ev.real) < 0
        assert np.max(ev.real) == pytest.approx(-0.19, abs=0.02)
        ev_minus = np.linalg.eigvals(A - paper_model.B @ K)
        assert np.max(ev_minus.real) > 0  # u = -K x is unstable (note 6.3)


def test_sampled_at_10ms_is_unstable_and_1ms_stable(paper_model):
    A = paper_model.A(0.3882)
    rho10 = sampled_loop_spectral_radius(A, paper_model.B, K, 0.01)
    assert rho10 == pytest.approx(7.745, rel=2e-3)
    assert sampled_loop_spectral_radius(A, paper_model.B, K, 0.001) < 1.0
    assert sampled_loop_spectral_radius(A, paper_model.B, K, 0.002) < 1.0
    T_star = largest_stabilising_period(A, paper_model.B, K, T_max=0.005, n_grid=500)
    assert T_star == pytest.approx(2.045e-3, abs=2e-5)


def test_saturation():
    b = StateFeedbackBaseline(PAPER_K, 100.0)
    u0 = K @ np.array([-49.37, -5.0, -0.00812])
    assert b.law(np.array([-49.37, -5.0, -0.00812]))[0] == pytest.approx(np.clip(u0[0], -100, 100))
    u = b.law(np.array([0.0, 0.0, 1.0]))
    assert u[0] == pytest.approx(100.0)
    assert b.law(np.array([0.0, 0.0, -1.0]))[0] == pytest.approx(-100.0)   # both bounds
    assert abs(b.law(np.array([0.01, 0.0, 0.0]))[0]) < 1.0
