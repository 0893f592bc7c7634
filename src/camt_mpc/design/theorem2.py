"""Offline observer design: Theorem 2, eqs. (39)-(42), corrected, and the epsilon of (45)-(46).

Sign convention ``u = +F x`` (note section 2.4). With ``x_cl = [xhat; e]`` (observer state and
estimation error), vertex pair ``(i, j)`` (``i`` = vertex of the true theta, ``j`` = vertex of the
measured theta-hat) and ``X = diag(X1, X2)``, the true bounded-real condition (41) is

    A_cl,ij = [[A_j + B F, L_j C], [A_i - A_j, A_i - L_j C]],
    E_cl = [0; E],   C_cl = [C, C],   D = 0,

    [[A_cl,ij X + X A_cl,ij^T, E_cl, X C_cl^T],
     [E_cl^T,              -gamma^2 I,  0     ],
     [C_cl X,                   0,     -I     ]]  < 0,                            (41)

i.e. the L2 gain from the disturbance w~ (N m) to the tracking output y = C x (rad/s) is below
gamma ((rad/s)/(N m)). It is affine in ``A_cl``, which is jointly affine in the weights
``rho_i(theta) rho_j(thetahat)``, so the ``p^2`` pairs are necessary and sufficient for the whole
box (note 3.4). Errata applied (note section 3): E7 (``+ X2 C^T L_j^T`` in the (2, 1) block, so
``+ C^T Z_j^T`` in (39)), E8 (``E^T`` not ``B^T`` in row 3) and E9 (``Xbar2 = U S X11 S^-1 U^T``).
With ``M = F X1`` and the SVD change of variables ``C = U [S 0] V^T``,
``X2 = V diag(X11, X22) V^T`` (so that ``C X2 = Xbar2 C``) and ``Z_j = L_j Xbar2``, the corrected
(39) reads, for every pair (i, j),

    [[A_j X1 + X1 A_j^T + B M + M^T B^T,      *,                               *,   *],
     [(A_i - A_j) X1 + C^T Z_j^T,  A_i X2 + X2 A_i^T - Z_j C - C^T Z_j^T,      *,   *],
     [0,                           E^T,                          -gamma^2 I,        *],
     [C X1,                        C X2,                               0,          -I]] < 0 (39)

and ``L_j = Z_j Xbar2^-1`` (40), ``F* = M X1^-1``.

Numerics
--------
* **Scaling.** Every LMI is posed in scaled state coordinates ``x = S xs``, ``S = diag(s)``
  (default :data:`camt_mpc.paper.STATE_SCALE` = (50, 5, 0.01) rad/s, rad/s, rad -- the error
  scales of x~(0), the same scaling as the online MPC -- for a 3-state model, else a power-of-2
  balancing of the mean vertex matrix). Input, output and disturbance are not scaled, so gamma is
  the same number in scaled and physical units. The scaled data are
  ``A_s = S^-1 A S, B_s = S^-1 B, E_s = S^-1 E, C_s = C S``; the SVD is taken of ``C_s``.
  Results are mapped back: ``L = S L_s``, ``F = F_s S^-1``, ``X = S X_s S``.
* **Strictness.** ``< 0`` becomes ``<= -tol.lmi_margin I`` and ``> 0`` becomes
  ``>= tol.lmi_margin I``, in the scaled coordinates.
* **Solver.** CVXPY with ``solver=cp.CLARABEL`` (explicitly; chordal decomposition off) and the
  Clarabel tolerances of :class:`~camt_mpc.settings.Tolerances`; the status is checked.
* **Certificate.** Never read from the solver: ``L_j``, ``F`` and ``X`` are rebuilt from the
  returned variables and (41) is formed in numpy for all ``p^2`` pairs; its largest eigenvalue per
  pair is :attr:`ObserverDesign.certificate_max_eig`. It is evaluated **in the scaled
  coordinates** (the matrix is congruent to the physical one by ``diag(S^-1, S^-1, I, I)``, so the
  sign is coordinate-free, while the magnitude is comparable with ``lmi_margin``); a relative
  measure ``max eig / ||(41)||_2`` is reported alongside. ``X1 > 0`` and ``X2 > 0`` are checked as
  well. A design is certified when every value is ``< -tol.certify_tol`` and ``X > 0``.

The minimum-gamma problem is degenerate (note 6.1): gamma -> 0 needs F* -> infinity, the optimum
sits against the strictness margins, and L_j is not unique. The returned L therefore depends on
the coordinates in which the margins are imposed and on the solver path (see
:func:`theorem2`); every returned L is nevertheless certified by (41).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import cvxpy as cp
import numpy as np

from camt_mpc.design.certificate import ScaledModel
from camt_mpc.design.lmi39 import (
    SOLVED_STATUSES,
    extract_point,
    lmi39,
    lmi_variables,
    make_design,
    no_point,
    size39,
    solve_clarabel,
    x_bounds,
)
from camt_mpc.design.results import ObserverDesign
from camt_mpc.errors import ConfigError, UncertifiedDesignError
from camt_mpc.model.lpv import PolytopicErrorModel
from camt_mpc.paper import NOTE_GAMMA
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances


def theorem2(model: PolytopicErrorModel, tol: Tolerances = DEFAULT_TOLERANCES, *,
             state_scale: Sequence[float] | None = None,
             max_gamma: float | None = None,
             refine_gain: float | None = None,
             centre: float | None = None) -> ObserverDesign:
    """Observer design by the corrected Theorem 2: minimise gamma^2 s.t. (39) at all p^2 pairs.

    Variables (scaled coordinates): ``X1 > 0``, ``X11 > 0``, ``X22 > 0``, ``M`` (``= F X1``,
    u = +F x), ``Z_j`` (``= L_j Xbar2``) and ``gamma^2``. Every strict inequality carries the
    margin ``tol.lmi_margin``. ``L_j = Z_j Xbar2^-1`` (40) and ``F* = M X1^-1``; the result is
    certified a posteriori in numpy by the true (41) (module docstring).

    Parameters
    ----------
    model : PolytopicErrorModel
        Continuous-time polytopic error model (9)-(10); C must have full row rank.
    tol : Tolerances
        Margins, certificate tolerance and Clarabel settings.
    state_scale : sequence of float, optional
        Diagonal of the state scaling S (state units); default :func:`default_state_scale`.
        Since the minimum-gamma optimum is degenerate (note 6.1), the scaling selects *which*
        certified L is returned (see Notes); with ``(1, 1, 1)`` (margins in
        physical units, as in the note) Clarabel stops with a solver error when chordal
        decomposition is off.
    max_gamma : float, optional
        Additionally require ``gamma <= max_gamma`` ((rad/s)/(N m)); an unattainable value makes
        the design fail (``gamma^2 >= lmi_margin`` is implied by (39)).
    refine_gain : float, optional
        If given (> 1, e.g. 1.1), a second, well-posed stage picks L: minimise
        ``sum_j ||Z_j||_F`` subject to the same constraints, ``gamma <= refine_gain * gamma*``
        (gamma* from the first stage) and ``X11 >= 1e-3 I``. This removes the arbitrariness of
        the degenerate minimum-gamma point and gives moderate gains with the structure of (51)
        (CAMT, [-0.58, 0.58], 1.1: L ~ [59, 564, 0], fast pole ~ -565, driveline pair
        ~ -11.5 +- 42.5j). The default ``None`` returns the plain minimum-gamma point, whose fast
        observer pole is solver-path dependent (~ -2.7e3 with the defaults).
    centre : float, optional
        If given (> 0, e.g. 0.01, the online tie-break's width), return a strictly feasible
        point instead of the boundary point: the same L_j, the maximal uniform margin s of
        ``(39) <= -s I`` with ``X1, X11, X22 >= 1e-3 I`` at ``gamma = (1 + centre) gamma*``
        (:func:`certify_observer_gains`, fixed-gamma mode; ``margin_s`` holds s), certified a
        posteriori in numpy like every design (:mod:`camt_mpc.design.margin`).

    Notes
    -----
    With the defaults on the corrected CAMT model and [-0.58, 0.58]: gamma ~ 0.00213,
    L_1 ~ [13126, 2742, 67.5], poles ~ -12.31 +- 42.68j and -2740 (note 6.1: 0.0030198, -439.6;
    the note solved the same degenerate problem unscaled, i.e. with the margins in physical units,
    and its point is just another point of the degenerate optimal set).

    Returns
    -------
    ObserverDesign
        Certified design (physical units), ``method = "theorem2"``.

    Raises
    ------
    UncertifiedDesignError
        If Clarabel returns no usable point, or the numpy certificate of (41) fails at some pair
        (the error carries the largest eigenvalue, or ``nan``).
    """
    sc = ScaledModel.build(model, state_scale)
    v = lmi_variables(sc, None, None)
    mg = tol.lmi_margin
    cons = x_bounds(v, mg, None)
    N = size39(sc)
    cons += [lmi39(sc, v, i, j) << -mg * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
    if max_gamma is not None:
        if not (isinstance(max_gamma, int | float) and max_gamma > 0):
            raise ConfigError("design.max_gamma", max_gamma, "a number > 0 or None")
        cons.append(v.g2 <= float(max_gamma) ** 2)
    prob = cp.Problem(cp.Minimize(v.g2), cons)
    t0 = time.perf_counter()
    status = solve_clarabel(prob, tol)
    dt = time.perf_counter() - t0
    if status not in SOLVED_STATUSES:
        raise UncertifiedDesignError("Theorem 2 (39): the solver returned no point", math.nan,
                                     status)
    Ls, Fs, X1s, X2s, gamma = extract_point(sc, v, None)
    if refine_gain is not None:
        if not (isinstance(refine_gain, int | float) and refine_gain >= 1):
            raise ConfigError("design.refine_gain", refine_gain, "a number >= 1 or None")
        cons2 = cons + [v.g2 <= (float(refine_gain) * gamma) ** 2,
                        v.X11 >> 1e-3 * np.eye(sc.ny)]
        prob2 = cp.Problem(cp.Minimize(sum(cp.norm(Z, "fro") for Z in v.Z)), cons2)
        t0 = time.perf_counter()
        status = solve_clarabel(prob2, tol)
        dt += time.perf_counter() - t0
        if status not in SOLVED_STATUSES:
            raise UncertifiedDesignError("Theorem 2, gain refinement: the solver returned no "
                                         "point", math.nan, status)
        Ls, Fs, X1s, X2s, gamma = extract_point(sc, v, None)
    des = make_design(model, sc, status, Ls, Fs, X1s, X2s, gamma, tol, "theorem2", dt)
    if max_gamma is not None and not gamma <= float(max_gamma) * (1.0 + 1e-6):
        raise UncertifiedDesignError(
            f"Theorem 2: the solver point has gamma = {gamma:.6g} > max_gamma = {max_gamma:.6g}",
            des.certificate_margin, status)
    if not des.certified:
        margin = max(des.certificate_margin if math.isfinite(des.certificate_margin) else math.inf,
                     -des.x_min_eig)
        raise UncertifiedDesignError(
            "Theorem 2: the solver point fails the true condition (41) or X > 0", margin, status)
    if centre is not None:
        if not (isinstance(centre, int | float) and 0 < centre < 1):
            raise ConfigError("design.centre", centre, "a number in (0, 1) or None")
        cen = certify_observer_gains(model, des.L, (1.0 + float(centre)) * des.gamma, tol,
                                     state_scale=state_scale)
        if not (cen.certified and cen.margin_s is not None and cen.margin_s > 0):
            raise UncertifiedDesignError("Theorem 2, centred point: not certified",
                                         cen.certificate_margin, cen.status)
        des = dataclasses.replace(cen, method="theorem2", solve_time_s=des.solve_time_s
                                  + cen.solve_time_s)
    return des


def theorem2_printed(model: PolytopicErrorModel, tol: Tolerances = DEFAULT_TOLERANCES, *,
                     state_scale: Sequence[float] | None = None) -> ObserverDesign:
    """For comparison only: (39) exactly as printed (E7 and E8 not corrected), min gamma^2.

    The (2, 1) block has ``-C^T Z_j^T`` and row 3 has ``B^T`` (so column 3 has B and the
    gamma^2 block is m x m). The returned point is then checked with the **true** (41) (with
    ``E_cl = [0; E]``); with the corrected CAMT model the solver reports "optimal" but the point
    fails (41). Never raises on a failing certificate: inspect ``certified`` and
    ``certificate_max_eig``; ``method = "theorem2_printed"``.
    """
    sc = ScaledModel.build(model, state_scale)
    v = lmi_variables(sc, None, None)
    mg = tol.lmi_margin
    cons = x_bounds(v, mg, None)
    N = size39(sc, printed=True)
    cons += [lmi39(sc, v, i, j, printed=True) << -mg * np.eye(N)
             for i in range(sc.p) for j in range(sc.p)]
    prob = cp.Problem(cp.Minimize(v.g2), cons)
    t0 = time.perf_counter()
    status = solve_clarabel(prob, tol)
    dt = time.perf_counter() - t0
    if status not in SOLVED_STATUSES:
        return no_point(model, sc, status, "theorem2_printed", dt)
    Ls, Fs, X1s, X2s, gamma = extract_point(sc, v, None, printed=True)
    return make_design(model, sc, status, Ls, Fs, X1s, X2s, gamma, tol, "theorem2_printed", dt)


def check_gains(model: PolytopicErrorModel, L: np.ndarray) -> np.ndarray:
    L = np.asarray(L, dtype=float)
    ny = model.C.shape[0]
    if L.ndim == 2 and ny == 1:
        L = L[:, :, None]
    if L.shape != (model.p, model.n, ny) or not np.all(np.isfinite(L)):
        raise ConfigError("observer.L", np.asarray(L).tolist(),
                          f"finite gains of shape ({model.p}, {model.n}, {ny})"
                          + (f" or ({model.p}, {model.n})" if ny == 1 else ""))
    return L


def certify_observer_gains(model: PolytopicErrorModel, L: np.ndarray, gamma: float | None = None,
                           tol: Tolerances = DEFAULT_TOLERANCES, *,
                           state_scale: Sequence[float] | None = None,
                           x_min: float = 1e-3) -> ObserverDesign:
    """Check fixed observer gains L_j (e.g. the paper's (51)) with the corrected Theorem 2.

    With L_j fixed, ``Z_j = L_j Xbar2`` is affine in X11, so (39) is still an LMI in
    ``X1, X11, X22, M`` (and gamma^2). Two documented modes:

    * ``gamma`` given (the note's consistency test, gamma = 0.05): maximise the uniform margin s
      with ``(39) <= -s I`` at all pairs and ``X1, X11, X22 >= x_min I`` (scaled coordinates).
      ``s > 0`` means feasible. The -gamma^2 and -I blocks cap s at ``min(gamma^2, 1)``, so
      ``s ~ gamma^2`` just means "comfortably feasible".
    * ``gamma=None``: minimise gamma^2 with the margins ``tol.lmi_margin`` (as :func:`theorem2`).
      If that problem has no solution, the fixed-gamma margin problem at :data:`NOTE_GAMMA` is
      solved instead, to report how far from feasible the gains are (``gamma`` is then 0.05).

    In both cases the point is certified a posteriori with the true (41) in numpy.

    Parameters
    ----------
    model : PolytopicErrorModel
    L : ndarray (p, n, ny), or (p, n) for a single output
        Vertex gains in physical units, ``L_1`` at ``box.lo``.
    gamma : float, optional
        Fixed L2-gain bound ((rad/s)/(N m)), or None to minimise it.
    tol : Tolerances
    state_scale : sequence of float, optional
        As in :func:`theorem2`.
    x_min : float
        Lower bound on X1, X11, X22 in the margin mode (scaled coordinates); 1e-3 as in the note.

    Returns
    -------
    ObserverDesign
        ``method = "certify_fixed_L"``; ``certified`` is the verdict, ``margin_s`` the margin
        (fixed-gamma mode). A negative verdict is returned, not raised.

    Raises
    ------
    ConfigError
        On misuse: wrong shape or non-finite L, gamma <= 0, x_min <= 0.
    """
    Lp = check_gains(model, L)
    if gamma is not None and not (isinstance(gamma, int | float) and math.isfinite(gamma)
                                  and gamma > 0):
        raise ConfigError("design.gamma", gamma, "a number > 0 or None")
    if not x_min > 0:
        raise ConfigError("design.x_min", x_min, "a number > 0")
    sc = ScaledModel.build(model, state_scale)
    Ls = sc.L_scaled(Lp)
    if gamma is None:
        v = lmi_variables(sc, Ls, None)
        mg = tol.lmi_margin
        N = size39(sc)
        cons = x_bounds(v, mg, None)
        cons += [lmi39(sc, v, i, j) << -mg * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
        prob = cp.Problem(cp.Minimize(v.g2), cons)
        t0 = time.perf_counter()
        status = solve_clarabel(prob, tol)
        dt = time.perf_counter() - t0
        if status in SOLVED_STATUSES:
            _, Fs, X1s, X2s, g = extract_point(sc, v, Ls)
            des = make_design(model, sc, status, Ls, Fs, X1s, X2s, g, tol, "certify_fixed_L", dt)
            if des.certified:
                return des
        fallback = certify_observer_gains(model, Lp, NOTE_GAMMA, tol, state_scale=state_scale,
                                          x_min=x_min)
        return dataclasses.replace(fallback, status=f"min_gamma: {status}; "
                                   f"margin at gamma={NOTE_GAMMA}: {fallback.status}")
    v = lmi_variables(sc, Ls, float(gamma))
    s = cp.Variable(name="s")
    N = size39(sc)
    cons = x_bounds(v, x_min, None)
    cons += [lmi39(sc, v, i, j) << -s * np.eye(N) for i in range(sc.p) for j in range(sc.p)]
    prob = cp.Problem(cp.Maximize(s), cons)
    t0 = time.perf_counter()
    status = solve_clarabel(prob, tol)
    dt = time.perf_counter() - t0
    if status not in SOLVED_STATUSES:
        return no_point(model, sc, status, "certify_fixed_L", dt, L=Lp)
    _, Fs, X1s, X2s, g = extract_point(sc, v, Ls)
    return make_design(model, sc, status, Ls, Fs, X1s, X2s, g, tol, "certify_fixed_L", dt,
                        margin_s=float(s.value))
