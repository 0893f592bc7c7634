"""Per-gear certified designs and the dwell time of the switched loop (docs/shift.md, sec. 10).

For each gear g of a shift scenario:

* **box** -- the scheduling parameter ``theta = k_a (omega_w + omega_w*)`` over the wheel-speed
  range the gear is used in (:func:`gear_speed_range`): the same equations as the one-speed
  computed box (``theta_lo = (1 - m) k_lo (w_lo + r_lo)``, ``theta_hi = (1 + m) k_hi (w_hi +
  r_hi)``, margin ``m = 0.1``) with ``w`` and ``r`` both over the gear's range;
* **observer** -- Theorem 2 on that gear's polytopic model (7) over that box, certified by the
  true (41) at every vertex pair, then the epsilon GEVP (45)-(46);
* **margins** -- the relative margin of every certificate block (``-lambda_max(W)/||W||`` of
  each (41) pair at the epsilon point, ``lambda_min/||.||`` of X1, X2, scaled coordinates);
* **online problem** -- the gear's Theorem-1 problem (15)-(18)+(50) solved and verified at the
  state-scale point (the MPC's F(-1)); a gear whose F(-1) has no verified solution is not
  certified;
* **Lyapunov certificate** -- ``V_g = xi^T X_g^-1 xi`` with ``xi = (x, e)`` (error state and
  observer error) and ``X_g = diag(X1, X2)`` of the epsilon point: (41) at every pair gives
  ``dV_g/dt <= -lambda_g V_g`` (w = 0) with ``lambda_g`` of :func:`decay_rate`.

:func:`dwell_time` combines them: ``mu = max_{g != h} lambda_max(X_g^1/2 X_h^-1 X_g^1/2)``
(``V_h <= mu V_g`` at a switch), ``lambda = min_g lambda_g`` and the average-dwell-time bound
``tau_d = ln(mu) / lambda`` (Hespanha and Morse 1999). A gear without a certified design is
reported and not used: the supervisor does not shift into it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from camt_mpc.errors import CamtMpcError

THETA_MARGIN = 0.1
"""Relative margin of the per-gear box (the one-speed computed box uses the same default)."""

_CACHE: dict[tuple, GearCertificate] = {}


@dataclass
class GearCertificate:
    """The certified design of one gear (module docstring); JSON via :meth:`to_dict`."""

    gear: int
    ratio: float
    speed_kmh: tuple[float, float]
    box: tuple[float, float]
    certified: bool
    reason: str = ""
    L: Any = None
    eps: float | None = None
    gamma: float | None = None
    block_margins: dict[str, float] = field(default_factory=dict)
    min_margin: float | None = None
    online_verified: bool = False
    F_init: Any = None
    decay_rate: float | None = None
    X: Any = None
    S: Any = None
    design_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the ``X`` matrix is omitted; its decay rate is reported)."""
        def f(v):
            return None if v is None or not math.isfinite(v) else float(v)
        return {"gear": self.gear, "ratio": self.ratio, "speed_kmh": list(self.speed_kmh),
                "theta_box": list(self.box), "certified": self.certified, "reason": self.reason,
                "observer_L": None if self.L is None else np.asarray(self.L).tolist(),
                "epsilon": f(self.eps), "gamma": f(self.gamma),
                "block_margins": {k: f(v) for k, v in self.block_margins.items()},
                "min_margin": f(self.min_margin), "online_verified": self.online_verified,
                "F_init": None if self.F_init is None else np.asarray(self.F_init).tolist(),
                "decay_rate_1_s": f(self.decay_rate), "design_time_s": self.design_time_s}


def run_speed_range(config) -> tuple[float, float]:
    """Smallest and largest wheel speed (rad/s) the driver's reference asks for over the run
    (accel profile integrated, steps or cycle sampled every 0.05 s), with the initial speed."""
    from camt_mpc.sim.shift_loop import Driver

    drv = Driver(config)
    t_end = config.simulation.t_end_s
    ws = [float(config.initial.state[1])]
    ws += [drv.at(t)[0] for t in np.linspace(0.0, t_end, max(2, int(t_end / 0.05) + 1))]
    return float(min(ws)), float(max(ws))


def gear_speed_range(config, g: int) -> tuple[float, float]:
    """Wheel-speed range (rad/s) gear ``g`` is used in.

    Lower end: the lowest downshift speed of boundary g-1 -> g over the demand breakpoints (gear
    1: the run's lowest speed); upper end: the highest upshift speed of boundary g -> g+1
    (top gear: the run's highest speed, at least the highest upshift speed into it plus the
    hysteresis). Without a map (commanded shifts only) every gear gets the run's range.
    """
    tr = config.transmission
    r_w = config.vehicle.r_w
    lo_run, hi_run = run_speed_range(config)
    if tr.map is None:
        return lo_run, hi_run
    mp = tr.map
    lo = max(lo_run, 0.0) if g == 1 else min(mp.downshift_kmh[g - 2]) / 3.6 / r_w
    if g == tr.n_gears:
        hi = max(hi_run, (max(mp.upshift_kmh[g - 2]) + mp.hysteresis_kmh) / 3.6 / r_w
                 if g > 1 else hi_run)
    else:
        hi = max(mp.upshift_kmh[g - 1]) / 3.6 / r_w
    return float(min(lo, hi)), float(hi)


def gear_box(config, g: int, margin: float = THETA_MARGIN) -> tuple[float, float]:
    """``[theta_lo, theta_hi]`` (N m s/rad) of gear ``g`` (module docstring), over the nominal
    and the true vehicle and every road segment of the run."""
    w_lo, w_hi = gear_speed_range(config, g)
    vehicles = [config.vehicle] + ([config.plant] if config.plant is not None else [])
    t_end = config.simulation.t_end_s
    ks = [v.k_a(c) for v in vehicles for t, c in config.road.segments if t < t_end - 1e-12]
    lo = (1.0 - margin) * min(ks) * 2.0 * w_lo
    hi = (1.0 + margin) * max(ks) * 2.0 * w_hi
    if not hi > lo:
        lo, hi = lo - 5e-7, hi + 5e-7
    return float(lo), float(hi)


def _rel_min(M: np.ndarray) -> float:
    ev = np.linalg.eigvalsh(0.5 * (M + M.T))
    return float(ev[0] / max(np.abs(ev).max(), np.finfo(float).tiny))


def _closed_loops(model, L, F, S):
    """Scaled composite closed-loop matrices of every pair (i, j) (the A_cl of (41))."""
    from camt_mpc.design.certificate import ScaledModel

    sc = ScaledModel.build(model, S)
    Ls, Fs = sc.L_scaled(np.asarray(L)), np.asarray(F) * sc.S[None, :]
    out = []
    for i in range(sc.p):
        for j in range(sc.p):
            out.append((i, j, np.block([[sc.A[j] + sc.B @ Fs, Ls[j] @ sc.C],
                                        [sc.A[i] - sc.A[j], sc.A[i] - Ls[j] @ sc.C]])))
    return sc, Ls, Fs, out


def decay_rate(X: np.ndarray, A_cls: list[np.ndarray]) -> float:
    """Largest lambda (1/s) with ``A X + X A^T <= -lambda X`` for every ``A`` of ``A_cls``, i.e.
    ``dV/dt <= -lambda V`` for ``V = xi^T X^-1 xi``: ``min_A lambda_min(-X^-1/2 (A X + X A^T)
    X^-1/2)``."""
    Xh = np.real(scipy.linalg.sqrtm(X))
    Xhi = np.linalg.inv(Xh)
    rates = [float(np.linalg.eigvalsh(-Xhi @ (A @ X + X @ A.T) @ Xhi)[0]) for A in A_cls]
    return min(rates)


def _margins(model, L, eps_info, S) -> tuple[dict[str, float], float]:
    """Relative block margins of the epsilon point (module docstring) and the decay rate."""
    from camt_mpc.design.certificate import condition41

    sc, Ls, Fs, loops = _closed_loops(model, L, eps_info.F_star, S)
    X1s = eps_info.X1 / np.outer(sc.S, sc.S)
    X2s = eps_info.X2 / np.outer(sc.S, sc.S)
    out = {}
    for i in range(sc.p):
        for j in range(sc.p):
            W = condition41(sc.A[i], sc.A[j], sc.B, sc.E, sc.C, Fs, Ls[j], X1s, X2s,
                            eps_info.gamma)
            out[f"(41)_{i + 1}{j + 1}"] = _rel_min(-W)
    out["X1"], out["X2"] = _rel_min(X1s), _rel_min(X2s)
    rate = decay_rate(scipy.linalg.block_diag(X1s, X2s), [A for _, _, A in loops])
    return out, rate


def certify_gear(config, g: int, tol=None) -> GearCertificate:
    """The certified design of gear ``g`` (module docstring); never raises on an uncertified
    design (the reason is recorded), cached per vehicle, ratio, box and controller settings."""
    import time

    from camt_mpc.control.shift_control import gear_vehicle
    from camt_mpc.design import design_epsilon
    from camt_mpc.design.theorem2 import theorem2
    from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
    from camt_mpc.settings import DEFAULT_TOLERANCES

    tol = tol or DEFAULT_TOLERANCES
    tr = config.transmission
    ratio = tr.gear_ratios[g - 1]
    box = gear_box(config, g)
    w_lo, w_hi = gear_speed_range(config, g)
    kmh = (3.6 * config.vehicle.r_w * w_lo, 3.6 * config.vehicle.r_w * w_hi)
    c = config.controller
    key = (g, tuple(sorted(config.vehicle.to_dict().items())), ratio, tr.J_in, box,
           config.observer.refine_gain, c.T, c.u_max, c.w_max, tuple(c.L_weight_diag), c.alpha,
           c.eps, c.R_weight, c.q_min, tuple(c.state_scale or ()))
    if key in _CACHE:
        return _CACHE[key]
    t0 = time.perf_counter()
    cert = GearCertificate(g, ratio, kmh, box, False)
    veh = gear_vehicle(config.vehicle, ratio, tr.J_in)
    model = PolytopicErrorModel.from_vehicle(veh, ParameterBox(*box))
    try:
        des = design_epsilon(model, theorem2(model, tol, refine_gain=config.observer.refine_gain),
                             tol=tol)
    except CamtMpcError as err:
        cert.reason = f"Theorem 2 / epsilon GEVP on the box: {err}"
    else:
        info = des.epsilon_info
        cert.L, cert.gamma = np.asarray(des.L), float(info.gamma)
        cert.eps = float(info.epsilon) if c.eps == "design" else float(c.eps)
        if not (des.certified and info.verified and info.X1 is not None):
            cert.reason = "the epsilon point did not pass (41) at every pair"
        else:
            S = des.state_scale
            cert.block_margins, cert.decay_rate = _margins(model, des.L, info, S)
            cert.min_margin = min(cert.block_margins.values())
            cert.X = scipy.linalg.block_diag(info.X1, info.X2)
            cert.S = np.asarray(S if S is not None else np.ones(3))
            cert.online_verified, cert.F_init = _online_check(config, veh, model, cert, tol)
            ok = cert.min_margin > 0 and cert.decay_rate > 0 and cert.online_verified
            cert.certified = ok
            if not ok:
                cert.reason = ("a block margin or the decay rate is not positive"
                               if cert.online_verified else
                               "the online problem has no verified solution at x = S 1")
    cert.design_time_s = time.perf_counter() - t0
    _CACHE[key] = cert
    return cert


def _online_check(config, veh, model, cert, tol) -> tuple[bool, Any]:
    """Solve and verify the gear's Theorem-1 problem at the state-scale point (F(-1))."""
    from camt_mpc.control.mpc import Branch, LPVMPCController
    from camt_mpc.sim.shift_controllers import gear_settings

    class _G:
        eps = cert.eps

    class _S:
        pass

    st = _S()
    st.config = config
    c = config.controller
    try:
        mpc = LPVMPCController(model, gear_settings(st, _G), c.solver, tol=tol,
                               tie_break=c.tie_break)
        mpc.initial_gain()
    except CamtMpcError:
        return False, None
    ok = bool(mpc.records) and mpc.records[-1].branch == Branch.SOLVED
    return ok, mpc.F_init.tolist() if ok else None


def dwell_time(certs: list[GearCertificate]) -> dict[str, Any]:
    """Average dwell time of the switched loop over the certified gears (module docstring).

    Returns ``{"mu", "lambda_1_s", "tau_d_s", "pairs"}``; ``tau_d_s`` is 0 with one certified
    gear (nothing to switch between) and ``None`` when no gear is certified.
    """
    ok = [c for c in certs if c.certified]
    if not ok:
        return {"mu": None, "lambda_1_s": None, "tau_d_s": None, "pairs": {}}
    lam = min(c.decay_rate for c in ok)
    pairs = {}
    for a in ok:
        Sa = np.concatenate([a.S, a.S])
        Xa = a.X / np.outer(Sa, Sa)
        Xah = np.real(scipy.linalg.sqrtm(Xa))
        for b in ok:
            if b is a:
                continue
            Sb = np.concatenate([b.S, b.S])
            Xb = b.X / np.outer(Sb, Sb)
            M = Xah @ np.linalg.inv(Xb) @ Xah      # V_b <= mu V_a
            pairs[f"{a.gear}->{b.gear}"] = float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])
    mu = max(pairs.values()) if pairs else 1.0
    tau = math.log(mu) / lam if mu > 1.0 else 0.0
    return {"mu": float(mu), "lambda_1_s": float(lam), "tau_d_s": float(tau), "pairs": pairs}


def gear_certificates(config, tol=None) -> list[GearCertificate]:
    """:func:`certify_gear` of every gear of the scenario."""
    return [certify_gear(config, g, tol) for g in range(1, config.transmission.n_gears + 1)]


__all__ = ["GearCertificate", "THETA_MARGIN", "certify_gear", "decay_rate", "dwell_time",
           "gear_box", "gear_certificates", "gear_speed_range", "run_speed_range"]
