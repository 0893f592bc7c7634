"""Multi-speed clutchless gearbox: the shift plant, its phases and its events (docs/shift.md).

State ``s = [omega_m, omega_w, phi, omega_o, x_s, v_s]``: motor speed, wheel speed (rad/s),
drive-shaft twist (rad), speed of the output node that carries ``J_g`` (rad/s, wheel side of the
final drive), sleeve engagement depth into the selected gear (m) and its velocity (m/s). The
engaged gear ``mode`` (0 = neutral, 1..N) changes only at the events of :func:`advance`.

In gear the right-hand side is the paper's (2) with the ratio of the engaged gear
(:func:`camt_mpc.model.plant.plant_rhs`, the one definition of those equations); in neutral the
motor side is free (``J_n omega_m' = T_m - c_m omega_m``) and ``J_g`` stays on the shaft. The
sleeve is a critically damped position servo with a force limit, held by flank friction while
the loaded teeth overlap. Disengagement and engagement are events (the RK4 step, the event location
and the observer integrated alongside are in :mod:`camt_mpc.sim.shift_kernel`); the engagement
is a plastic impact that conserves the angular momentum (:func:`engagement_impact`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camt_mpc.jit import jit
from camt_mpc.model.plant import plant_rhs

NS = 6
"""Plant states of the shift plant."""

EV_NONE, EV_DISENGAGE, EV_ENGAGE = 0, 1, 2
"""Event codes returned by :func:`advance`."""

# indices of the constant parameter vector of the kernels (see GearboxParams.kernel_vector)
JN, JG, JV, CM, CF, KF, IO, MS, WS, CS, FMAX, SE, SC, MU, RD = range(15)
_JN, _JG, _JV, _CM, _CF, _KF, _IO, _MS, _WS, _CS, _FMAX, _SE, _SC, _MU, _RD = range(15)
_NP = 15
_V_EPS = 1e-4
"""Sleeve speed (m/s) below which the friction-held sleeve sticks."""


@dataclass(frozen=True)
class GearboxParams:
    """Constants of the shift plant (defaults and sources: docs/shift.md, section 4).

    Attributes
    ----------
    ratios : tuple of float
        Gear ratios ``i_1 > i_2 > ...`` (-).
    i_o : float
        Final-drive ratio (-).
    J_m, J_in, J_g, J_v : float
        Motor, input-side gearbox, output-node (paper's J_g) and vehicle inertias (kg m^2).
    c_m, c_f, k_f : float
        Motor loss (N m s/rad), shaft damping (N m s/rad), shaft stiffness (N m/rad).
    m_s, w_s, c_s, F_max : float
        Sleeve mass (kg), servo bandwidth (rad/s), viscous damping (N s/m), force limit (N).
    s_e, s_c : float
        Full engagement depth and tooth-overlap point (m), ``0 < s_c < s_e``.
    mu, r_d : float
        Flank friction coefficient (-) and dog pitch radius (m).
    """

    ratios: tuple[float, ...]
    i_o: float
    J_m: float
    J_in: float
    J_g: float
    J_v: float
    c_m: float
    c_f: float
    k_f: float
    m_s: float = 0.6
    w_s: float = 120.0
    c_s: float = 5.0
    F_max: float = 400.0
    s_e: float = 0.008
    s_c: float = 0.004
    mu: float = 0.1
    r_d: float = 0.045

    @property
    def J_n(self) -> float:
        """Motor-side inertia in neutral ``J_m + J_in`` (kg m^2)."""
        return self.J_m + self.J_in

    def total_ratio(self, gear: int) -> float:
        """``i_g i_o`` of gear ``gear`` (1-based)."""
        return self.ratios[gear - 1] * self.i_o

    def J_mg(self, gear: int) -> float:
        """In-gear motor-side inertia ``J_m + J_in + J_g / (i_g i_o)^2`` (kg m^2)."""
        return self.J_n + self.J_g / self.total_ratio(gear) ** 2

    def synchronous_speed(self, gear: int, omega_o: float) -> float:
        """Motor speed (rad/s) at which gear ``gear`` turns with the output node ``omega_o``."""
        return self.total_ratio(gear) * omega_o

    def release_torque(self, force: float) -> float:
        """Largest shaft torque (N m, wheel side) the sleeve can be pulled out under with the
        actuator force ``force`` (N): ``force r_d i_o / mu``."""
        return force * self.r_d * self.i_o / self.mu

    def kernel_vector(self) -> tuple[np.ndarray, np.ndarray]:
        """``(par, ratios)`` float arrays for the kernels."""
        par = np.array([self.J_n, self.J_g, self.J_v, self.c_m, self.c_f, self.k_f, self.i_o,
                        self.m_s, self.w_s, self.c_s, self.F_max, self.s_e, self.s_c, self.mu,
                        self.r_d], dtype=float)
        return par, np.asarray(self.ratios, dtype=float)


def engagement_impact(J_n: float, J_g: float, i: float, omega_m: float, omega_o: float
                      ) -> tuple[float, float, float, float]:
    """Plastic engagement (docs/shift.md, section 3): ``(omega_m+, omega_o+, P, dE)``.

    ``H = J_g omega_o + i J_n omega_m`` is conserved, ``omega_m+ = i omega_o+``; ``P`` is the
    impulse at the output node (N m s) and ``dE >= 0`` the dissipated energy (J).
    """
    H = J_g * omega_o + i * J_n * omega_m
    wo = H / (J_g + i * i * J_n)
    P = J_g * (wo - omega_o)
    rel = omega_m / i - omega_o
    dE = 0.5 * (J_g * i * i * J_n / (J_g + i * i * J_n)) * rel * rel
    return i * wo, wo, P, dE


impact_kernel = jit(engagement_impact)
"""Compiled :func:`engagement_impact` (for the kernels)."""


@jit
def shaft_torque(s, mode, P, ratios):
    """Drive-shaft torque ``T_f`` (N m) of state ``s`` in ``mode`` (hook of the lash model)."""
    if mode > 0:
        rate = s[0] / (ratios[mode - 1] * P[_IO]) - s[1]
    else:
        rate = s[3] - s[1]
    return P[_CF] * rate + P[_KF] * s[2]


@jit
def _sleeve_acc(x, v, x_ref, loaded, T_f, P):
    """Sleeve acceleration (m/s^2): servo force, damping, flank friction when ``loaded``."""
    m, w = P[_MS], P[_WS]
    Fa = m * w * w * (x_ref - x) - 2.0 * m * w * v
    Fa = min(max(Fa, -P[_FMAX]), P[_FMAX])
    F = Fa - P[_CS] * v
    if loaded:
        Fl = P[_MU] * abs(T_f / P[_IO]) / P[_RD]
        if v < -_V_EPS:
            F += Fl
        elif v > _V_EPS:
            F -= Fl
        elif abs(F) <= Fl:
            return 0.0
        else:
            F -= Fl if F > 0 else -Fl
    return F / m


@jit
def gearbox_rhs(s, mode, T_m, x_ref, ka, wl, P, ratios, out):
    """Derivative of the plant state ``s`` (6) in ``mode`` into ``out`` (docs/shift.md, sec. 2)."""
    T_f = shaft_torque(s, mode, P, ratios)
    if mode > 0:
        i = ratios[mode - 1] * P[_IO]
        J_mg = P[_JN] + P[_JG] / (i * i)
        d0, d1, d2 = plant_rhs(s[0], s[1], s[2], T_m, i, J_mg, P[_JV], P[_CM], P[_CF], P[_KF],
                               ka, wl)
        out[0] = d0
        out[1] = d1
        out[2] = d2
        out[3] = d0 / i
    else:
        out[0] = (T_m - P[_CM] * s[0]) / P[_JN]
        out[1] = (T_f - ka * s[1] * abs(s[1]) - wl) / P[_JV]
        out[2] = s[3] - s[1]
        out[3] = -T_f / P[_JG]
    out[4] = s[5]
    out[5] = _sleeve_acc(s[4], s[5], x_ref, mode > 0 and s[4] > P[_SC], T_f, P)


def sleeve_speed_difference(p: GearboxParams, gear: int, omega_m: float, omega_o: float
                            ) -> float:
    """``d_omega = omega_m / i_g - i_o omega_o`` (rad/s at the output shaft) for ``gear``."""
    return omega_m / p.ratios[gear - 1] - p.i_o * omega_o


__all__ = ["EV_DISENGAGE", "EV_ENGAGE", "EV_NONE", "GearboxParams", "NS", "engagement_impact",
           "gearbox_rhs", "impact_kernel", "shaft_torque", "sleeve_speed_difference"]
