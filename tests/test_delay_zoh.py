"""The delay-aware controller's zero-order-hold transition (control.delay_aware.zoh_expm):
SciPy's matrix exponential to rounding on the scenario's error model over the parameter box
and segment lengths from one step to a second, and on a matrix that is not the model's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, matrix_balance

from camt_mpc.control.delay_aware import zoh_expm
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams


@pytest.mark.parametrize("theta_at", [0.0, 0.5, 1.0])
def test_zoh_expm_equals_scipy_on_the_error_model(theta_at):
    m = PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))
    M0 = np.zeros((4, 4))
    M0[:3, :3], M0[:3, 3:] = m.A0, m.B
    scale = matrix_balance(M0, permute=False, separate=True)[1][0]
    theta = m.box.lo[0] + theta_at * (m.box.hi[0] - m.box.lo[0])
    M = M0.copy()
    M[:3, :3] += theta * m.A_theta[0]
    for h in (0.0, 0.001, 0.0037, 0.01, 0.02, 0.05, 0.2, 1.0):
        E, ref = zoh_expm(M, scale, h), expm(M * h)
        assert np.max(np.abs(E - ref)) <= 1e-12 * np.max(np.abs(ref)), h


def test_zoh_expm_without_balancing_and_with_a_defective_matrix():
    J = np.array([[-2.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, 0.0]])   # a Jordan block
    for h in (1e-3, 0.3, 4.0):
        E, ref = zoh_expm(J, np.ones(3), h), expm(J * h)
        np.testing.assert_allclose(E, ref, rtol=1e-13, atol=1e-15)
