"""Steady-state references, the polytopic LPV tracking-error model, scheduling, discretisation.

Equations (5)-(10) of the paper, with errata E2 (phi* contains w*/k_f) and E3 (a11 sign):

    x' = A(theta) x + B u + E (w - w*),   x = z - z*,   u = T_m - T_m*
    theta = k_a (2 omega_w* + x2) = k_a (omega_w + omega_w*)

``A(theta)`` is affine in theta, so on a box ``[theta_lo, theta_hi]`` it is the convex
combination ``sum_l rho_l(theta) A_l`` of its vertex matrices (eq. (9)-(10)). The classes here
are general in the number of scheduling parameters q (p = 2^q vertices, multilinear weights) and
in the output matrix C.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from camt_mpc.errors import ConfigError
from camt_mpc.jit import jit
from camt_mpc.model.params import RoadConditions, VehicleParams, check_real


@dataclass(frozen=True)
class SteadyState:
    """Steady-state reference of eq. (5) (corrected by erratum E2).

    Attributes
    ----------
    omega_w : float
        Wheel-speed reference omega_w* (rad/s).
    omega_m : float
        Motor-speed reference ``i omega_w*`` (rad/s).
    phi : float
        Twist reference ``(k_a omega_w*^2 + w*) / k_f`` (rad).
    T_m : float
        Feed-forward torque ``c_m i omega_w* + k_a omega_w*^2 / i + w*/i`` (N m).
    w_nominal : float
        Nominal rolling + grade torque w* used (N m).
    k_a : float
        Aerodynamic coefficient used (N m s^2/rad^2).
    """

    omega_w: float
    omega_m: float
    phi: float
    T_m: float
    w_nominal: float
    k_a: float

    @property
    def z(self) -> np.ndarray:
        """Reference state ``[omega_m*, omega_w*, phi*]``."""
        return np.array([self.omega_m, self.omega_w, self.phi])


def steady_state(vehicle: VehicleParams, road: RoadConditions, omega_w_ref: float,
                 accel_ref: float = 0.0) -> SteadyState:
    """Steady state (5) for wheel-speed reference ``omega_w_ref`` (rad/s), corrected phi* (E2).

    ``road`` supplies the (nominal) k_a and w* the controller assumes. ``accel_ref``
    (rad/s^2, default 0 as in the paper) adds the rigid-body acceleration feed-forward used for
    drive cycles (an extension, not in the paper): ``T_m* += (J_mg i + J_v / i) accel`` and
    ``phi* += J_v accel / k_f`` (the shaft transmits the vehicle's inertial torque).
    """
    check_real("reference.omega_w_ref", omega_w_ref)
    check_real("reference.accel_ref", accel_ref)
    k_a = vehicle.k_a(road)
    w_star = vehicle.w_load(road)
    i = vehicle.i
    drag = k_a * omega_w_ref * abs(omega_w_ref)
    inertial = vehicle.J_v * accel_ref
    return SteadyState(
        omega_w=float(omega_w_ref),
        omega_m=i * omega_w_ref,
        phi=(drag + w_star + inertial) / vehicle.k_f,
        T_m=(vehicle.c_m * i * omega_w_ref + (drag + inertial) / i + w_star / i
             + vehicle.J_mg * i * accel_ref),
        w_nominal=w_star,
        k_a=k_a,
    )


def error_matrices(vehicle: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray, np.ndarray]:
    """Matrices of the error model (6)-(7), corrected a11 (E3).

    Returns
    -------
    A0 : ndarray (3, 3)
        ``A(theta)`` at theta = 0 (1/s and mixed units).
    A_theta : ndarray (3, 3)
        ``dA/dtheta``: ``A(theta) = A0 + theta A_theta``; only entry (2, 2) = -1/J_v.
    B : ndarray (3, 1)
        Input matrix ``[1/J_mg, 0, 0]^T`` (1/(kg m^2)).
    E : ndarray (3, 1)
        Disturbance matrix ``[0, -1/J_v, 0]^T``.
    C : ndarray (1, 3)
        Output matrix ``[0, 1, 0]`` (wheel-speed error measured).
    """
    v = vehicle
    i, Jmg, Jv = v.i, v.J_mg, v.J_v
    A0 = np.array([
        [-(v.c_f + i**2 * v.c_m) / (Jmg * i**2), v.c_f / (Jmg * i), -v.k_f / (Jmg * i)],
        [v.c_f / (Jv * i), -v.c_f / Jv, v.k_f / Jv],
        [1.0 / i, -1.0, 0.0],
    ])
    A_theta = np.zeros((3, 3))
    A_theta[1, 1] = -1.0 / Jv
    B = np.array([[1.0 / Jmg], [0.0], [0.0]])
    E = np.array([[0.0], [-1.0 / Jv], [0.0]])
    C = np.array([[0.0, 1.0, 0.0]])
    return A0, A_theta, B, E, C


def printed_a11(vehicle: VehicleParams) -> float:
    """The a11 entry as printed in (7)/(10), ``(c_f - i^2 c_m)/(J_mg i^2)``: kept for comparison."""
    i = vehicle.i
    return (vehicle.c_f - i**2 * vehicle.c_m) / (vehicle.J_mg * i**2)


@dataclass(frozen=True)
class ParameterBox:
    """A box of scheduling parameters ``lo <= theta <= hi`` (eq. (8) and Fig. 2).

    Parameters
    ----------
    lo, hi : sequence of float
        Lower and upper bounds, one per scheduling parameter (N m s/rad for the CAMT theta).
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def __init__(self, lo: float | Sequence[float], hi: float | Sequence[float]) -> None:
        lo_t = tuple(np.atleast_1d(np.asarray(lo, dtype=float)).tolist())
        hi_t = tuple(np.atleast_1d(np.asarray(hi, dtype=float)).tolist())
        if len(lo_t) != len(hi_t) or not lo_t:
            raise ConfigError("theta_bounds", (lo, hi), "lo and hi of equal, non-zero length")
        for k, (a, b) in enumerate(zip(lo_t, hi_t, strict=True)):
            check_real(f"theta_bounds.lo[{k}]", a)
            check_real(f"theta_bounds.hi[{k}]", b)
            if not b > a:
                raise ConfigError(f"theta_bounds.hi[{k}]", b, f"a number > lo = {a}")
        object.__setattr__(self, "lo", lo_t)
        object.__setattr__(self, "hi", hi_t)

    @property
    def q(self) -> int:
        """Number of scheduling parameters."""
        return len(self.lo)

    @property
    def p(self) -> int:
        """Number of vertices ``2^q``."""
        return 2**self.q

    def vertices(self) -> np.ndarray:
        """Vertex coordinates, shape (p, q); vertex 0 is ``lo`` (so rho_1 = 1 at theta_lo)."""
        corners = itertools.product(*[(a, b) for a, b in zip(self.lo, self.hi, strict=True)])
        return np.array(list(corners), dtype=float)

    def clip(self, theta: float | Sequence[float]) -> np.ndarray:
        """Project a measured parameter onto the box (Regions 2 and 3 of Fig. 2)."""
        return np.clip(np.atleast_1d(np.asarray(theta, dtype=float)), self.lo, self.hi)

    def contains(self, theta: float | Sequence[float], tol: float = 0.0) -> bool:
        """Whether ``theta`` lies in the box (with absolute tolerance ``tol``)."""
        t = np.atleast_1d(np.asarray(theta, dtype=float))
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        return bool(np.all(t >= lo - tol) and np.all(t <= hi + tol))

    def weights(self, theta: float | Sequence[float]) -> np.ndarray:
        """Scheduling weights ``rho_l(theta)`` of (10), multilinear for q > 1.

        ``theta`` is clipped to the box first, so the weights are >= 0 and sum to 1. For q = 1,
        ``rho_1 = (hi - theta)/(hi - lo)`` and ``rho_2 = 1 - rho_1``.
        """
        t = self.clip(theta)
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        s = (t - lo) / (hi - lo)  # fraction towards hi, per coordinate
        w = np.ones(1)
        for k in range(self.q):
            w = np.concatenate([w * (1.0 - s[k]), w * s[k]]).reshape(2, -1).T.reshape(-1)
        return w

    def to_list(self) -> list[list[float]]:
        """``[[lo...], [hi...]]`` for JSON."""
        return [list(self.lo), list(self.hi)]


def envelope_box(vehicle: VehicleParams, omega_w_range: tuple[float, float],
                 roads: Sequence[RoadConditions], margin: float = 0.0) -> ParameterBox:
    """Bounds of ``theta = k_a (omega_w + omega_w*)`` over an operating envelope.

    Parameters
    ----------
    vehicle : VehicleParams
    omega_w_range : (float, float)
        Range (rad/s) covering both the wheel speed and its reference, ``0 <= lo < hi``.
    roads : sequence of RoadConditions
        Aerodynamic conditions that may occur (k_a ranges over their min and max).
    margin : float
        Relative margin added on both sides of the interval (e.g. 0.05 for 5 %).
    """
    lo_w, hi_w = (check_real("envelope.omega_w_min", omega_w_range[0], nonnegative=True),
                  check_real("envelope.omega_w_max", omega_w_range[1], positive=True))
    if not hi_w > lo_w:
        raise ConfigError("envelope.omega_w_max", hi_w, f"a number > omega_w_min = {lo_w}")
    if not roads:
        raise ConfigError("envelope.roads", roads, "at least one RoadConditions")
    ka = [vehicle.k_a(r) for r in roads]
    t_lo, t_hi = min(ka) * 2 * lo_w, max(ka) * 2 * hi_w
    width = t_hi - t_lo
    return ParameterBox(t_lo - margin * width, t_hi + margin * width)


@dataclass(frozen=True)
class PolytopicErrorModel:
    """Polytopic LPV tracking-error model (9)-(10): ``x' = sum rho_l(theta) A_l x + B u + E w``.

    Attributes
    ----------
    A_vertices : tuple of ndarray (n, n)
        Vertex matrices A_l, l = 1..p (continuous time), ordered as ``box.vertices()``.
    B : ndarray (n, m)
    E : ndarray (n, nw)
    C : ndarray (ny, n)
    box : ParameterBox
    A0, A_theta : ndarray
        Affine description ``A(theta) = A0 + sum_k theta_k A_theta[k]`` (A_theta has shape
        (q, n, n)); used for exactness checks.
    """

    A_vertices: tuple[np.ndarray, ...]
    B: np.ndarray
    E: np.ndarray
    C: np.ndarray
    box: ParameterBox
    A0: np.ndarray = field(repr=False)
    A_theta: np.ndarray = field(repr=False)

    @classmethod
    def from_vehicle(cls, vehicle: VehicleParams, box: ParameterBox) -> PolytopicErrorModel:
        """Build the CAMT error model (corrected (7)/(10)) on the scalar box ``box``."""
        if box.q != 1:
            raise ConfigError("theta_bounds", box.to_list(), "one scheduling parameter for CAMT")
        A0, A_th, B, E, C = error_matrices(vehicle)
        return cls.from_affine(A0, A_th[None], B, E, C, box)

    @classmethod
    def from_affine(cls, A0: np.ndarray, A_theta: np.ndarray, B: np.ndarray, E: np.ndarray,
                    C: np.ndarray, box: ParameterBox) -> PolytopicErrorModel:
        """Build from an affine parameter dependence ``A0 + sum_k theta_k A_theta[k]``."""
        A_theta = np.asarray(A_theta, dtype=float).reshape(box.q, *np.shape(A0))
        verts = tuple(A0 + np.tensordot(v, A_theta, axes=1) for v in box.vertices())
        return cls(verts, np.atleast_2d(B).astype(float), np.atleast_2d(E).astype(float),
                   np.atleast_2d(C).astype(float), box, np.asarray(A0, float), A_theta)

    @property
    def n(self) -> int:
        """State dimension."""
        return self.B.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self.B.shape[1]

    @property
    def p(self) -> int:
        """Number of vertices."""
        return len(self.A_vertices)

    def A(self, theta: float | Sequence[float]) -> np.ndarray:
        """Exact ``A(theta)`` (not clipped; may lie outside the polytope)."""
        t = np.atleast_1d(np.asarray(theta, dtype=float))
        return self.A0 + np.tensordot(t, self.A_theta, axes=1)

    def A_scheduled(self, theta: float | Sequence[float]) -> np.ndarray:
        """Polytopic ``sum_l rho_l(theta) A_l`` with theta clipped to the box."""
        w = self.box.weights(theta)
        return np.tensordot(w, np.asarray(self.A_vertices), axes=1)



@jit
def theta_hat_clipped(y, omega_w_ref, k_a_nominal, theta_lo, theta_hi):
    """``clip(k_a,nom (2 omega_w* + y), theta_lo, theta_hi)`` (N m s/rad), Fig. 2 (compiled; the
    one definition, used by the observer kernel and by :func:`theta_hat`)."""
    th = k_a_nominal * (2.0 * omega_w_ref + y)
    return min(max(th, theta_lo), theta_hi)


def theta_hat(y: float, omega_w_ref: float, k_a_nominal: float, box: ParameterBox) -> float:
    """Measured scheduling parameter ``clip(k_a,nom (2 omega_w* + y))`` (Fig. 2, note sec. 5).

    ``y = omega_w - omega_w*`` is measured exactly; the inexactness is the nominal k_a.
    """
    if box.q != 1:
        raise ConfigError("theta_bounds", box.to_list(), "one scheduling parameter")
    return float(theta_hat_clipped(float(y), float(omega_w_ref), float(k_a_nominal),
                                   box.lo[0], box.hi[0]))


def scheduled_gain(box: ParameterBox, L: np.ndarray, theta_hat: float | Sequence[float]
                   ) -> np.ndarray:
    """``L(thetahat) = sum_j rho_j(thetahat) L_j`` (Fig. 2, (28)), thetahat clipped to the box.

    Parameters
    ----------
    box : ParameterBox
    L : ndarray (p, n, ny)
        Vertex gains (L_1 at ``box.lo``).
    theta_hat : float or sequence
    """
    return np.tensordot(box.weights(theta_hat), np.asarray(L, dtype=float), axes=1)


def observer_error_poles(model: PolytopicErrorModel, L: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``A_i - L_j C`` for every vertex pair (i true, j estimated), shape
    (p, p, n), indexed [i, j] (1/s). ``L`` is (p, n, ny), or (p, n) for one output."""
    L = np.asarray(L, dtype=float)
    if L.ndim == 2:
        L = L[:, :, None]
    return np.array([[np.linalg.eigvals(Ai - Lj @ model.C) for Lj in L]
                     for Ai in model.A_vertices])


def discretize_euler(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward-Euler discretisation ``(I + T A, T B)`` with period ``T`` (s).

    This is the paper's "first-order Euler" model (11). Because ``I + T A(theta)`` is affine in
    theta, the discretised vertices span exactly the discretised LPV model: the polytope is kept
    exact. Accuracy is first order in ``T |lambda|``.
    """
    T = check_real("T", T, positive=True)
    return np.eye(A.shape[0]) + T * A, T * np.asarray(B, dtype=float)


def discretize_zoh(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation ``(e^{A T}, int_0^T e^{A s} ds B)``.

    Exact for a frozen theta and piecewise-constant input, but ``e^{A(theta) T}`` is not affine in
    theta, so the ZOH images of the vertices do not bound the ZOH model of interior theta
    exactly (the polytope is only approximate); use Euler when a vertex argument is needed.
    """
    T = check_real("T", T, positive=True)
    n, m = A.shape[0], np.atleast_2d(B).shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    Md = scipy.linalg.expm(M * T)
    return Md[:n, :n], Md[:n, n:]
