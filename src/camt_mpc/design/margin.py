"""How much margin the offline certificate has (issue 20, item 2).

Three numbers, all recomputed in numpy from the design's point ``(X1, X2, L_j, F, gamma)``:

* **block margins**: for every LMI block of the certificate -- the true bounded-real matrix
  (41) of each vertex pair (i, j) (negative definite), ``X1 > 0`` and ``X2 > 0`` -- the
  smallest eigenvalue of the block that must be positive (``-W`` for (41)) divided by the
  block's spectral norm. The target is >= 1e-6.
* **a strictly feasible point**: the minimum-gamma design sits on the boundary of the LMI set
  (its (41) eigenvalues are the solver's margin, -1e-6 absolute, 3e-11 relative). The centred
  point keeps the design's L_j and maximises the uniform margin s of (39) (``(39) <= -s I``,
  ``X >= 1e-3 I``) at ``gamma = (1 + delta) gamma_design`` (delta = 0.01, the online
  tie-break's width): :func:`~camt_mpc.design.theorem2.certify_observer_gains` in its margin
  mode, i.e. the Chebyshev centre of the slice of the LMI set within 1 % of the design's gamma
  (not the analytic centre: the margin is the quantity reported).
* **a perturbation radius**: the largest relative change ``d`` of the plant parameters k_f,
  c_f and J_v (each alone, and all together at the 2^3 corners ``(1 +- d)``) for which the
  same X, L_j, F still certify (41) at every vertex pair of the same theta box (the numpy
  check of :func:`~camt_mpc.design.certificate.is_certified`), by bisection on ``log d`` in
  ``[1e-9, 0.9]`` to 0.1 % (relative). (41) is not affine in these parameters (1/J_v,
  1/J_mg), so the corners are a check, not a proof, for the joint radius, and a one-parameter
  radius assumes the set of certified changes is an interval (checked at both signs).

**Normalised coordinates.** The relative margin is not invariant under congruence: for an
invertible T, ``T^T W T < 0`` iff ``W < 0`` (Sylvester's law of inertia), so every T gives the
same certificate but a different ratio lambda/||.||. In the design's scaled coordinates the
ratio is capped far below 1e-6: the diagonal of ``-W`` holds ``gamma^2`` (so ``lambda_min(-W)
<= gamma^2 ~ 5.5e-6``) while ``||W||`` is set by ``A_cl X`` with X's eigenvalues spread over
~1e-6 .. 5e3. :func:`normalised_block_margins` therefore also reports the ratio after the
block-diagonal congruence

    T = diag(D, gamma^-1 I_nw, I_ny),   D = diag(X)^-1/2   (X = diag(X1, X2), scaled),

i.e. (a) the diagonal change of state coordinates ``x' = D x`` (the same kind of operation as
``state_scale``: ``A' = D A D^-1``, ``E' = D E``, ``C' = C D^-1``, ``X' = D X D`` with unit
diagonal -- Jacobi equilibration, within sqrt(2n) of the best diagonal scaling, van der Sluis)
and (b) the disturbance measured in units of the bound, ``w' = gamma w`` (the (2, 2) block
becomes ``-I`` like the output block: the normalised gain ``||y|| / ||w'|| < 1``). X1, X2 get the
same state congruence (``D_1 X1 D_1``). Same X, L, F, gamma, same verdict; only the ratio that
is reported changes, and both ratios are reported. A perturbation radius is
coordinate-free and remains the robustness number.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import numpy as np

from camt_mpc.design.certificate import ScaledModel, certificate41, is_certified
from camt_mpc.model.lpv import PolytopicErrorModel
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

__all__ = ["PERTURBED", "TARGET_REL_MARGIN", "block_margins", "centred_design",
           "margin_report", "normalised_block_margins", "perturbation_radius"]

#: the target of the relative block margin
TARGET_REL_MARGIN = 1e-6
#: the plant parameters perturbed by :func:`perturbation_radius` (J_v: J_w and m_v together)
PERTURBED = ("k_f", "c_f", "J_v")


def _rel_min(M: np.ndarray) -> float:
    ev = np.linalg.eigvalsh(0.5 * (M + M.T))
    return float(ev[0] / max(np.abs(ev).max(), np.finfo(float).tiny))


def block_margins(design, normalised: bool = False) -> dict[str, float]:
    """Relative margin of every certificate block of ``design`` (module docstring), in scaled
    coordinates: ``{"(41)_ij": -lambda_max(W_ij)/||W_ij||, "X1": ..., "X2": ...}``; with
    ``normalised`` after the congruence T of the module docstring (same certificate)."""
    from camt_mpc.design.certificate import condition41

    sc = ScaledModel.build(design.model, design.state_scale)
    Ls, Fs = sc.L_scaled(np.asarray(design.L)), np.asarray(design.F_star) * sc.S[None, :]
    X1s = design.X1 / np.outer(sc.S, sc.S)
    X2s = design.X2 / np.outer(sc.S, sc.S)
    n, nw, ny = sc.n, sc.E.shape[1], sc.C.shape[0]
    d = np.ones(2 * n)
    t = np.ones(2 * n + nw + ny)
    if normalised:
        d = np.concatenate([np.diag(X1s), np.diag(X2s)]) ** -0.5
        t = np.concatenate([d, np.full(nw, 1.0 / design.gamma), np.ones(ny)])
    out = {}
    for i in range(sc.p):
        for j in range(sc.p):
            W = condition41(sc.A[i], sc.A[j], sc.B, sc.E, sc.C, Fs, Ls[j], X1s, X2s,
                            design.gamma)
            out[f"(41)_{i + 1}{j + 1}"] = _rel_min(-(t[:, None] * W * t[None, :]))
    d1, d2 = d[:n], d[n:]
    out["X1"] = _rel_min(d1[:, None] * X1s * d1[None, :])
    out["X2"] = _rel_min(d2[:, None] * X2s * d2[None, :])
    return out


def normalised_block_margins(design) -> dict[str, float]:
    """:func:`block_margins` after the congruence ``T = diag(diag(X)^-1/2, I/gamma, I)`` of the
    module docstring (the same certificate in equilibrated coordinates)."""
    return block_margins(design, normalised=True)


def centred_design(design, tol: Tolerances = DEFAULT_TOLERANCES, delta: float = 0.01):
    """The strictly feasible point of the module docstring for ``design`` (same L_j); the
    point ``theorem2(..., centre=delta)`` returns."""
    from camt_mpc.design.theorem2 import certify_observer_gains

    return certify_observer_gains(design.model, np.asarray(design.L),
                                  (1.0 + delta) * design.gamma, tol,
                                  state_scale=design.state_scale)


def _perturbed_model(model: PolytopicErrorModel, vehicle, scale: dict[str, float]):
    kw = {}
    for name, f in scale.items():
        if name == "J_v":
            kw["J_w"], kw["m_v"] = vehicle.J_w * f, vehicle.m_v * f
        else:
            kw[name] = getattr(vehicle, name) * f
    return PolytopicErrorModel.from_vehicle(dataclasses.replace(vehicle, **kw), model.box)


def _certifies(design, vehicle, scale, tol) -> bool:
    try:
        model = _perturbed_model(design.model, vehicle, scale)
    except Exception:  # noqa: BLE001 - a perturbed vehicle outside the allowed ranges
        return False
    sc = ScaledModel.build(model, design.state_scale)
    Ls, Fs = sc.L_scaled(np.asarray(design.L)), np.asarray(design.F_star) * sc.S[None, :]
    S2 = np.outer(sc.S, sc.S)
    cert, _rel, x_min = certificate41(sc, Ls, Fs, design.X1 / S2, design.X2 / S2,
                                      design.gamma)
    return is_certified(cert, x_min, tol)


def perturbation_radius(design, vehicle, tol: Tolerances = DEFAULT_TOLERANCES,
                        d_min: float = 1e-9, d_max: float = 0.9,
                        rtol: float = 1e-3) -> dict[str, float]:
    """Largest relative change of each of :data:`PERTURBED` (and of all together, at the
    corners) for which ``design``'s X, L, F still certify (41); ``vehicle`` is the nominal
    :class:`~camt_mpc.model.params.VehicleParams` of ``design.model``. Bisection on ``log d``
    in ``[d_min, d_max]`` to ``rtol`` (relative); 0 when even ``d_min`` fails (or the design
    itself does not certify), ``d_max`` when that still certifies."""
    def ok_at(d: float, names: tuple[str, ...]) -> bool:
        for signs in itertools.product((-1.0, 1.0), repeat=len(names)):
            if not _certifies(design, vehicle, {n: 1.0 + s * d for n, s in
                                                zip(names, signs, strict=True)}, tol):
                return False
        return True

    out = {}
    for key, names in [*((n, (n,)) for n in PERTURBED), ("joint", PERTURBED)]:
        if not ok_at(d_min, names):
            out[key] = 0.0          # below d_min (or the design does not certify)
            continue
        if ok_at(d_max, names):
            out[key] = d_max
            continue
        lo, hi = math.log(d_min), math.log(d_max)   # bisection on log d: radii span decades
        while hi - lo > rtol:
            mid = 0.5 * (lo + hi)
            if ok_at(math.exp(mid), names):
                lo = mid
            else:
                hi = mid
        out[key] = math.exp(lo)
    return out


def margin_report(design, vehicle, tol: Tolerances = DEFAULT_TOLERANCES) -> dict[str, Any]:
    """Block margins and perturbation radii of ``design`` and of its centred point, as a
    JSON-serialisable dict (``camt-mpc design --json``, key ``"margin"``)."""
    centre = centred_design(design, tol)
    rep: dict[str, Any] = {"target_rel_margin": TARGET_REL_MARGIN,
                           "normalisation": "T = diag(diag(X)^-1/2, I/gamma, I) (congruence)",
                           "design": {"block_rel_margin": block_margins(design),
                                      "block_rel_margin_normalised":
                                          normalised_block_margins(design),
                                      "perturbation_radius": perturbation_radius(design,
                                                                                 vehicle, tol)}}
    c = {"certified": bool(centre.certified), "gamma": float(centre.gamma),
         "uniform_margin_s": None if centre.margin_s is None else float(centre.margin_s)}
    if centre.certified:
        c["block_rel_margin"] = block_margins(centre)
        c["block_rel_margin_normalised"] = normalised_block_margins(centre)
        c["perturbation_radius"] = perturbation_radius(centre, vehicle, tol)
    rep["centre"] = c
    for part in (rep["design"], c):
        if "block_rel_margin" in part:
            worst = min(part["block_rel_margin"].values())
            part["min_block_rel_margin"] = worst
            part["meets_target"] = bool(worst >= TARGET_REL_MARGIN)
            worst_n = min(part["block_rel_margin_normalised"].values())
            part["min_block_rel_margin_normalised"] = worst_n
            part["meets_target_normalised"] = bool(worst_n >= TARGET_REL_MARGIN)
    return rep
