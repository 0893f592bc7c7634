"""Nonlinear CAMT drivetrain plant, eqs. (2)-(3) of the paper (with erratum E1: J_mg).

State ``z = [omega_m, omega_w, phi]``: motor speed (rad/s), wheel speed (rad/s) and drive-shaft
twist ``phi = theta_m / i - theta_w`` (rad). Input: motor torque ``T_m`` (N m).

    J_mg domega_m/dt = T_m - T_f / i - c_m omega_m
    J_v  domega_w/dt = T_f - T_road
    dphi/dt          = omega_m / i - omega_w
    T_f    = c_f (omega_m / i - omega_w) + k_f phi
    T_road = k_a omega_w^2 + w,  k_a = 0.5 rho A_f C_d r_w^3,  w = m_v g r_w (C_r cos a + sin a)

The air-drag term is written ``k_a omega_w |omega_w|`` so that it opposes motion in reverse too;
for forward driving (the paper's case) it equals ``k_a omega_w^2``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from camt_mpc.jit import jit
from camt_mpc.model.params import RoadConditions, RoadSchedule, VehicleParams


@dataclass(frozen=True)
class CAMTPlant:
    """The nonlinear drivetrain (2)-(3) under a road schedule.

    Parameters
    ----------
    vehicle : VehicleParams
        Powertrain constants (Table 1).
    road : RoadSchedule
        Time-varying aerodynamic and road conditions (eq. (52) switches them at t = 1 s).
    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    road: RoadSchedule = field(default_factory=RoadSchedule.constant)

    def road_torque(self, t: float, omega_w: float) -> float:
        """Road load ``T_road`` (N m) at time ``t`` (s) and wheel speed ``omega_w`` (rad/s)."""
        cond = self.road.at(t)
        return self.vehicle.k_a(cond) * omega_w * abs(omega_w) + self.vehicle.w_load(cond)

    def shaft_torque(self, z: np.ndarray) -> float:
        """Drive-shaft torque ``T_f`` (N m) of state ``z``."""
        v = self.vehicle
        return v.c_f * (z[0] / v.i - z[1]) + v.k_f * z[2]

    def rhs(self, t: float, z: np.ndarray, T_m: float) -> np.ndarray:
        """Time derivative of the state, eq. (2).

        Parameters
        ----------
        t : float
            Time (s).
        z : ndarray, shape (3,)
            ``[omega_m (rad/s), omega_w (rad/s), phi (rad)]``.
        T_m : float
            Motor torque (N m).

        Returns
        -------
        ndarray, shape (3,)
            ``[domega_m/dt (rad/s^2), domega_w/dt (rad/s^2), dphi/dt (rad/s)]``.
        """
        v = self.vehicle
        cond = self.road.at(t)
        return rhs_with_conditions(v, cond, z, T_m)

    def theta(self, t: float, omega_w: float, omega_w_ref: float) -> float:
        """True scheduling parameter ``theta = k_a (omega_w + omega_w*)`` (N m s/rad), eq. (8)."""
        return self.vehicle.k_a(self.road.at(t)) * (omega_w + omega_w_ref)


def rhs_with_conditions(v: VehicleParams, cond: RoadConditions, z: np.ndarray,
                        T_m: float) -> np.ndarray:
    """Right-hand side of (2) for fixed road conditions (see :meth:`CAMTPlant.rhs`)."""
    return np.array(plant_rhs(float(z[0]), float(z[1]), float(z[2]), float(T_m),
                              *plant_constants(v), v.k_a(cond), v.w_load(cond)))


def plant_constants(v: VehicleParams) -> tuple[float, float, float, float, float, float]:
    """``(i, J_mg, J_v, c_m, c_f, k_f)``: the constants :func:`plant_rhs` takes, in order."""
    return (v.i, v.J_mg, v.J_v, v.c_m, v.c_f, v.k_f)


@jit
def plant_rhs(omega_m, omega_w, phi, T_m, i, J_mg, J_v, c_m, c_f, k_f, k_a, w_load):
    """Eq. (2) as a compiled kernel: the one definition of the plant's equations.

    Parameters
    ----------
    omega_m, omega_w, phi : float
        State: motor speed (rad/s), wheel speed (rad/s), shaft twist (rad).
    T_m : float
        Motor torque (N m).
    i, J_mg, J_v, c_m, c_f, k_f : float
        Total ratio (-), inertias (kg m^2), motor and shaft damping (N m s/rad), shaft
        stiffness (N m/rad); see :func:`plant_constants`.
    k_a, w_load : float
        Road conditions in force: aerodynamic coefficient (N m s^2/rad^2) and rolling + grade
        torque (N m).

    Returns
    -------
    tuple of float
        ``(domega_m/dt (rad/s^2), domega_w/dt (rad/s^2), dphi/dt (rad/s))``.
    """
    T_f = c_f * (omega_m / i - omega_w) + k_f * phi
    T_road = k_a * omega_w * abs(omega_w) + w_load
    return ((T_m - T_f / i - c_m * omega_m) / J_mg, (T_f - T_road) / J_v, omega_m / i - omega_w)
