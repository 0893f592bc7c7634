"""Shared fixtures: the paper's polytopic model and online problem (note section 5 defaults)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings

# strict mode: an unexpected exception in a controller step fails the test instead of being
# recorded as internal_error (camt_mpc.errors.strict_mode); subprocesses inherit it
os.environ["CAMT_MPC_STRICT"] = "1"

X0_ERR = np.array([-49.370668, -5.0, -0.0081216])
"""x~(0) of scenario 1 (absolute x(0) = [200, 13, 0], omega_w* = 18 rad/s)."""


def online_settings(ub: float = 100.0, alpha: float = 0.05, eps: float | None = -0.26,
                    q_min: float = 0.01, w_max: float = 10.0) -> OnlineProblemSettings:
    return OnlineProblemSettings(T=0.01, u_max=[ub], w_max=[w_max],
                                 L_weight=np.diag([1 / 50**2, 1 / 5**2, 1 / 0.01**2]),
                                 R_weight=np.array([[1 / ub**2]]), alpha=alpha, eps=eps,
                                 q_min=q_min)


@pytest.fixture(scope="session")
def paper_model() -> PolytopicErrorModel:
    return PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))


@pytest.fixture(scope="session")
def paper_problem(paper_model) -> OnlineProblem:
    return OnlineProblem.from_model(paper_model, online_settings())
