"""Seeded generator of online problems outside the recorded closed-loop sequence (issue 13).

The online solvers are checked on the recorded scenario 1/2 problems (``camt-mpc bench``); this
module produces problems nobody recorded, reproducibly from a seed:

* ``vehicle``: the CAMT model of a vehicle with every parameter of
  :class:`~camt_mpc.model.params.VehicleParams` (except g) and the +-0.58 N m s/rad box scaled by
  a factor in [0.5, 1.5]; u_max log-uniform in [10, 1000] N m (Bryson weights of that u_max),
  w_max in [5, 15] N m, alpha in [0.01, 0.3], q_min 0 (one case in three) or in [0, 0.1],
  eps in [-0.39, -0.13] 1/s or (50) dropped (one case in three);
* ``synthetic``: random LPV models with n in 2..10, p in 2..8 vertices, m in 1..2 inputs,
  nw in 1..2, built directly in scaled coordinates (:func:`random_synthetic_problem`);
* states: every component ``+-10^U(-4, 2)`` (scaled), previous gains zero or random;
* ``edge``: a state moved toward the edge of feasibility: ``fraction * t_lo * d`` with
  ``fraction`` in [0.97, 0.999] and ``t_lo`` the largest scale of the direction d at which a
  solver returned a *verified* point (bisection, :func:`feasible_edge`). The feasible set of
  (z, t) is convex and contains t = 0, so every edge case is certified feasible.

:func:`generate` returns a list of :class:`FuzzCase`; :func:`cvxopt_reference` solves a case with
CVXOPT's SDP solver at tight tolerances (the reference of ``tests/test_ipm_fuzz.py``;
``benchmarks/bench_ipm_fuzz.py`` is the large run).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams
from camt_mpc.online.problem import OnlineProblem, OnlineProblemSettings, Scaling
from camt_mpc.paper import bryson_weights

__all__ = ["FuzzCase", "cvxopt_reference", "feasible_edge", "generate", "random_gain",
           "random_state", "random_synthetic_problem", "random_vehicle_problem"]


@dataclass(frozen=True)
class FuzzCase:
    """One online problem instance.

    Attributes
    ----------
    kind : str
        ``"vehicle"``, ``"synthetic"`` or ``"edge"``.
    prob : OnlineProblem
    xs : ndarray (n,)
        Scaled state estimate.
    Fs_prev : ndarray (m, n)
        Scaled previous gain.
    label : str
        The parameters that define the problem (for failure messages).
    fraction : float
        For ``edge`` cases, the fraction of the verified feasible scale (nan otherwise).
    feasible : bool
        True when a verified point is known to exist (edge cases).
    """

    kind: str
    prob: OnlineProblem
    xs: np.ndarray
    Fs_prev: np.ndarray
    label: str
    fraction: float = float("nan")
    feasible: bool = False


def _loguniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def random_vehicle_problem(rng: np.random.Generator) -> tuple[OnlineProblem, str]:
    """A CAMT online problem of a random vehicle and random tuning (see the module docstring)."""
    base = VehicleParams()
    kw = {f.name: getattr(base, f.name) * rng.uniform(0.5, 1.5)
          for f in dataclasses.fields(base) if f.name != "g"}
    veh = VehicleParams(**kw)
    th = 0.58 * rng.uniform(0.5, 1.5)
    model = PolytopicErrorModel.from_vehicle(veh, ParameterBox(-th, th))
    u_max = _loguniform(rng, 10.0, 1000.0)
    L, R = bryson_weights(u_max)
    alpha = rng.uniform(0.01, 0.3)
    q_min = 0.0 if rng.random() < 1 / 3 else rng.uniform(0.0, 0.1)
    eps = None if rng.random() < 1 / 3 else -0.26 * rng.uniform(0.5, 1.5)
    w_max = 10.0 * rng.uniform(0.5, 1.5)
    st = OnlineProblemSettings(T=0.01, u_max=[u_max], w_max=[w_max], L_weight=L, R_weight=R,
                               alpha=alpha, eps=eps, q_min=q_min)
    label = (f"vehicle({', '.join(f'{k}={v:.4g}' for k, v in kw.items())}, theta=+-{th:.3g}, "
             f"u_max={u_max:.4g}, w_max={w_max:.3g}, alpha={alpha:.3g}, q_min={q_min:.3g}, "
             f"eps={eps})")
    return OnlineProblem.from_model(model, st), label


def random_synthetic_problem(rng: np.random.Generator, n: int | None = None,
                             p: int | None = None, m: int | None = None,
                             coupling: bool | None = None) -> tuple[OnlineProblem, str]:
    """A random online problem in scaled coordinates (unit scaling, cost scale 1).

    ``Ac_l = A0 + D_l`` with ``A0`` a random matrix shifted so that its rightmost eigenvalue
    is in [-1, 0.5], vertex spreads ``D_l`` of norm ~0.3, ``B`` and ``E`` random, the Euler
    discretisation with T = 0.1 (``Ab_l = I + T Ac_l``), diagonal weights in [0.1, 1], alpha
    in [0.01, 0.3], q_min 0 or in [0, 0.1], (50) with eps in [-0.4, -0.05] or dropped.
    """
    n = int(rng.integers(2, 11)) if n is None else n
    p = int(rng.integers(2, 9)) if p is None else p
    m = int(rng.integers(1, 3)) if m is None else m
    nw = int(rng.integers(1, 3))
    coupling = bool(rng.random() < 0.5) if coupling is None else coupling
    T = 0.1
    A0 = rng.normal(size=(n, n)) / np.sqrt(n)
    A0 -= (np.max(np.linalg.eigvals(A0).real) - rng.uniform(-1.0, 0.5)) * np.eye(n)
    Ac = np.stack([A0 + 0.3 * rng.normal(size=(n, n)) / np.sqrt(n) for _ in range(p)])
    Bc = rng.normal(size=(n, m))
    E = 0.5 * rng.normal(size=(n, nw))
    Ab = np.eye(n)[None] + T * Ac
    alpha = float(rng.uniform(0.01, 0.3))
    q_min = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.0, 0.1))
    eps = float(rng.uniform(-0.4, -0.05)) if coupling else float("nan")
    prob = OnlineProblem(Ab=Ab, Bb=T * Bc, Eb=T * E, Ac=Ac, Bc=Bc,
                         Lh=np.diag(rng.uniform(0.1, 1.0, size=n)),
                         Rh=np.diag(rng.uniform(0.1, 1.0, size=m)), alpha=alpha, eps=eps,
                         q_min=q_min, scaling=Scaling(np.ones(n), np.ones(m), 1.0))
    label = (f"synthetic(n={n}, p={p}, m={m}, nw={nw}, alpha={alpha:.3g}, q_min={q_min:.3g}, "
             f"eps={eps:.3g})")
    return prob, label


def random_state(rng: np.random.Generator, n: int) -> np.ndarray:
    """A scaled state estimate with components ``+-10^U(-4, 2)``."""
    return rng.choice([-1.0, 1.0], size=n) * 10.0 ** rng.uniform(-4.0, 2.0, size=n)


def random_gain(rng: np.random.Generator, m: int, n: int) -> np.ndarray:
    """A scaled previous gain: zero (one case in three) or normal with scale 10^U(-2, 0.5)."""
    if rng.random() < 1 / 3:
        return np.zeros((m, n))
    return 10.0 ** rng.uniform(-2.0, 0.5) * rng.normal(size=(m, n))


def _verified(solver, prob: OnlineProblem, xs: np.ndarray, Fs: np.ndarray) -> bool | None:
    """True: a verified point; False: a solver infeasibility verdict; None: undecided."""
    from camt_mpc.online.solvers.base import SolverStatus
    from camt_mpc.online.verify import verify

    solver.reset()
    r = solver.solve(xs, Fs)
    if r.solved:
        return bool(verify(prob, xs, Fs, r.z).ok) or None
    if r.status in (SolverStatus.INFEASIBLE, SolverStatus.INFEASIBLE_WITHIN_RADIUS):
        return False
    return None


def feasible_edge(prob: OnlineProblem, d: np.ndarray, Fs: np.ndarray, solver,
                  rtol: float = 1e-4, max_doublings: int = 40) -> float | None:
    """Largest scale t (to relative ``rtol``) such that ``solver`` returns a verified point for
    the state ``t d``; None when none was found (infeasible at t = 0 or never decided)."""
    lo = 0.0
    if not _verified(solver, prob, 0.0 * d, Fs):
        return None
    hi = 1.0
    for _ in range(max_doublings):
        ok = _verified(solver, prob, hi * d, Fs)
        if not ok:
            break
        lo, hi = hi, 2.0 * hi
    else:
        return None
    if lo == 0.0:   # shrink until feasible
        for _ in range(max_doublings):
            hi *= 0.5
            if _verified(solver, prob, hi * d, Fs):
                lo, hi = hi, 2.0 * hi
                break
        else:
            return None
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        if _verified(solver, prob, mid * d, Fs):
            lo = mid
        else:
            hi = mid
    return lo


def generate(seed: int, n_vehicle: int = 20, n_synthetic: int = 20, n_edge: int = 10,
             states: int = 3, edge_solver: Callable[[OnlineProblem], object] | None = None
             ) -> list[FuzzCase]:
    """A seeded list of cases: ``states`` random states for each of ``n_vehicle`` vehicle and
    ``n_synthetic`` synthetic problems, plus ``n_edge`` edge cases (alternately vehicle and
    synthetic problems; the edge is found with ``edge_solver`` (default: the cold
    interior-point solver), which only needs to return verified points)."""
    rng = np.random.default_rng(seed)
    cases: list[FuzzCase] = []
    for kind, count in (("vehicle", n_vehicle), ("synthetic", n_synthetic)):
        for _ in range(count):
            prob, label = (random_vehicle_problem(rng) if kind == "vehicle"
                           else random_synthetic_problem(rng))
            for _ in range(states):
                cases.append(FuzzCase(kind, prob, random_state(rng, prob.n),
                                      random_gain(rng, prob.m, prob.n), label))
    if edge_solver is None:
        from camt_mpc.online.solvers.ipm import InteriorPointSolver

        def edge_solver(prob):
            return InteriorPointSolver(prob, warm_start=False)
    made, tries = 0, 0
    while made < n_edge and tries < 20 * max(n_edge, 1):
        tries += 1
        prob, label = (random_vehicle_problem(rng) if tries % 2 else
                       random_synthetic_problem(rng))
        d = random_state(rng, prob.n)
        d /= np.linalg.norm(d)
        Fs = random_gain(rng, prob.m, prob.n)
        t = feasible_edge(prob, d, Fs, edge_solver(prob), rtol=1e-3)
        if t is None:
            continue
        frac = float(rng.uniform(0.97, 0.999))
        cases.append(FuzzCase("edge", prob, frac * t * d, Fs, label, frac, True))
        made += 1
    return cases


def cvxopt_reference(prob: OnlineProblem, xs: np.ndarray, Fs_prev: np.ndarray,
                     tol: float = 1e-9, max_iter: int = 200) -> dict:
    """Solve a case with CVXOPT's ``solvers.sdp`` at tight tolerances.

    Returns ``{"status": "optimal" | "infeasible" | <cvxopt status>, "z": ndarray or None,
    "gamma": float}``; the CVXOPT problem is ``min c'z s.t. -sum z_i F_i + S = F0, S >= 0``
    (every block of :meth:`OnlineProblem.lmi_form` one semidefinite constraint).
    """
    import cvxopt
    from cvxopt import solvers

    F0, Fi = prob.lmi_form(xs, Fs_prev)
    c = cvxopt.matrix(prob.objective().astype(float))
    Gs, hs = [], []
    for f0, fb in zip(F0, Fi, strict=True):
        s = f0.shape[0]
        # column i = vec(-F_i) (column-major; the blocks are symmetric)
        Gs.append(cvxopt.matrix(-fb.reshape(fb.shape[0], s * s).T.copy()))
        hs.append(cvxopt.matrix(0.5 * (f0 + f0.T)))
    opts = {"show_progress": False, "abstol": tol, "reltol": tol, "feastol": tol,
            "maxiters": max_iter}
    try:
        sol = solvers.sdp(c, Gs=Gs, hs=hs, options=opts)
    except (ValueError, ArithmeticError) as err:
        return {"status": f"error: {err}", "z": None, "gamma": float("nan")}
    status = sol["status"]
    if status == "optimal":
        z = np.asarray(sol["x"]).ravel()
        return {"status": "optimal", "z": z, "gamma": float(z[-2])}
    if status == "primal infeasible":
        return {"status": "infeasible", "z": None, "gamma": float("nan")}
    z = np.asarray(sol["x"]).ravel() if sol["x"] is not None else None
    return {"status": status, "z": z, "gamma": float("nan") if z is None else float(z[-2])}
