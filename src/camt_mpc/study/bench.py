"""Benchmark of the online solvers on an identical sequence of online problems.

:func:`run_bench` replays a list of ``(xs, Fs_prev)`` problems through every available solver
path, interleaved per problem (reference, clarabel, ipm on problem k, then k + 1, ...) so that
machine drift affects all paths alike, and reports timing percentiles, status counts, failures
(neither a verified optimal point -- :func:`camt_mpc.online.verify.verify` -- nor an
infeasibility verdict that the reference shares), the worst verification violation and the
worst relative gamma error against the reference path.

:func:`synthetic_problems` generates a realistic closed-loop sequence by simulating the discrete
LPV error model under the gains of the reference solver; :func:`run_bench` does not care where
the problems come from (a recorder of the real hybrid loop can feed it the same way).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.solvers import SOLVER_NAMES, SolverStatus, make_solver
from camt_mpc.online.tiebreak import minimum_tolerances
from camt_mpc.online.verify import gain_from_solution, verify
from camt_mpc.serialize import finite_or_none as _num
from camt_mpc.serialize import versions
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
from camt_mpc.stats import summary

__all__ = ["ALL_PATHS", "format_bench_table", "run_bench", "synthetic_problems"]

#: Solver paths in replay order (the reference first: it defines the gamma errors).
ALL_PATHS = ("reference", *(s for s in SOLVER_NAMES if s != "reference"))
#: Which problems enter ``max_gamma_rel_err``.
GAMMA_ERR_RESTRICTION = ("problems where the path and the reference both return a verified "
                         "optimal point and the reference status is plain 'optimal'")


def run_bench(prob: OnlineProblem, problems: list[tuple[np.ndarray, np.ndarray]],
              paths: list[str] | None = None, repeats: int = 1,
              tol: Tolerances = DEFAULT_TOLERANCES,
              progress: Callable[[int, int], None] | None = None,
              tie_break: float | None = None) -> dict:
    """Replay ``problems`` through the solver paths, interleaved per problem.

    Parameters
    ----------
    prob : OnlineProblem
    problems : list of (xs, Fs_prev)
        Scaled states and previous scaled gains, in replay order.
    paths : list of str, optional
        Subset of :data:`ALL_PATHS` (default: all that can be constructed; the reference path is
        always included because it defines the gamma errors).
    repeats : int
        Number of timed solves of each problem per path (the median of the repeats is the time
        of that problem; the first repeat's solution is checked).
    progress : callable, optional
        Called as ``progress(done, total)`` after each replayed problem.
    tie_break : float, optional
        Also run the tie-break of the controller (the analytic centre of the points within
        ``1 + tie_break`` of the minimum, :mod:`camt_mpc.online.tiebreak`) after every verified
        minimum: the CVXPY ``log_det`` centre for the reference path, the numba Newton centre for
        the others. Each path then also reports ``centre_*_ms`` and ``sample_*_ms`` (both
        stages) and ``max_F_rel_diff`` (the largest ``||F - F_ref||_inf / ||F_ref||_inf`` of the
        applied gains against the reference path's, over the problems where both centres
        verify).

    Returns
    -------
    dict
        ``{"paths": {name: {"median_ms", "p90_ms", "p99_ms", "max_ms", "failures",
        "max_violation", "max_gamma_rel_err", ...}}, "speedup_median", "first_call_ms",
        "n_problems", "machine"}``. Times are wall times of ``solver.solve`` calls (Python
        overhead included).

        ``failures`` counts the problems whose outcome is neither a verified point (status
        ``"optimal"`` or ``"optimal_inaccurate"``, on every path, whose point passes
        :func:`~camt_mpc.online.problem.verify`, as the controller would accept it) nor an
        infeasibility verdict (plain or within a radius) that the reference also reports (for
        the reference itself its own verdict counts); ``n_optimal`` and
        ``n_agreed_infeasible`` count the two good outcomes and ``statuses`` the raw
        statuses. ``max_gamma_rel_err`` is over the problems where both the path and the
        reference return a verified optimal point *and* the reference status is
        plain ``"optimal"`` (:data:`GAMMA_ERR_RESTRICTION`); ``max_gamma_excess`` is the
        one-sided version (how much the path's gamma exceeds the reference's, relative; a lower
        gamma at a verified point means the reference was suboptimal) and
        ``max_gamma_rel_err_all`` includes the reference's ``"optimal_inaccurate"`` points.
        Undefined numbers are ``None`` (the dict is strict-JSON serialisable).
    """
    if repeats < 1:
        raise ValueError("repeats must be >= 1")
    # with the tie-break every path computes gamma* as the controller does (to
    # tol.gamma_star_rel_tol); the verification keeps the full tolerances
    tol_min = tol if tie_break is None else minimum_tolerances(tol)
    solvers, skipped, first_call_ms = _build_paths(prob, paths, tol_min)
    centres = None if tie_break is None else _build_centres(prob, solvers, tie_break, tol)
    rec = _replay(prob, problems, solvers, repeats, tol, progress, centres)
    ref = rec["reference"]
    out_paths = {p: _path_summary(rec[p], ref, prob) for p in solvers}
    ref_med = out_paths["reference"]["median_ms"]
    ipm_med = out_paths.get("ipm", {}).get("median_ms")
    return {
        "paths": out_paths,
        "speedup_median": (_num(ref_med / ipm_med) if ref_med is not None and ipm_med
                           else None),
        "n_agreed_infeasible": int(sum(o == "infeasible" for o in ref["outcome"])),
        "gamma_err_restriction": GAMMA_ERR_RESTRICTION,
        "first_call_ms": first_call_ms,
        "n_problems": len(problems),
        "repeats": repeats,
        "skipped_paths": skipped,
        "tie_break": tie_break,
        "machine": versions(machine=True),
    }


def _build_centres(prob: OnlineProblem, solvers: dict[str, object], rel_gap: float,
                   tol: Tolerances) -> dict[str, object]:
    """The tie-break of every path: CVXPY for the reference, the numba Newton centre else."""
    from camt_mpc.online.solvers.reference import CvxpyAnalyticCentre
    from camt_mpc.online.tiebreak import AnalyticCentre

    out: dict[str, object] = {}
    for p in solvers:
        if p == "reference":
            out[p] = CvxpyAnalyticCentre(prob, rel_gap, tol)
        else:
            centre = AnalyticCentre(prob, rel_gap, tol=tol)
            centre.warmup()
            out[p] = centre
    return out


def _build_paths(prob: OnlineProblem, paths: list[str] | None, tol: Tolerances
                 ) -> tuple[dict[str, object], dict[str, str], float | None]:
    """The solvers of the requested paths (the reference always), warmed up; the paths that
    could not be built, with why; the first-call time of the ipm path (ms)."""
    want = list(ALL_PATHS if paths is None else paths)
    for p in want:
        if p not in ALL_PATHS:
            raise ValueError(f"unknown solver path {p!r}; expected one of {ALL_PATHS}")
    if "reference" not in want:
        want.insert(0, "reference")
    solvers: dict[str, object] = {}
    skipped: dict[str, str] = {}
    first_call_ms = None
    for p in (q for q in ALL_PATHS if q in want):
        try:
            solver = make_solver(p, prob, tol)
            ms = solver.warmup()
            solver.reset()
            if p == "ipm":
                first_call_ms = ms
            solvers[p] = solver
        except Exception as err:  # noqa: BLE001 - an unavailable path is reported, not fatal
            if p == "reference":
                raise
            skipped[p] = f"{type(err).__name__}: {err}"
    return solvers, skipped, first_call_ms


def _replay(prob: OnlineProblem, problems: list[tuple[np.ndarray, np.ndarray]],
            solvers: dict[str, object], repeats: int, tol: Tolerances,
            progress: Callable[[int, int], None] | None,
            centres: dict[str, object] | None = None) -> dict[str, dict[str, list]]:
    """Solve every problem with every path in turn; per path the times (s), statuses,
    outcomes (``"optimal"`` verified, ``"infeasible"`` or ``"failure"``), violations, gammas,
    and with ``centres`` the tie-break times (s) and the applied (centre) points."""
    rec = {p: {"times": [], "statuses": [], "outcome": [], "viol": [], "gamma": [],
               "iterations": [], "centre_times": [], "centre_z": []} for p in solvers}
    for k_prob, (xs, Fs) in enumerate(problems):
        if progress is not None:
            progress(k_prob, len(problems))
        for p, solver in solvers.items():
            ts, raw = [], None
            for r in range(repeats):
                t0 = time.perf_counter()
                out = solver.solve(xs, Fs)
                ts.append(time.perf_counter() - t0)
                if r == 0:
                    raw = out
            # a point the controller would accept (verified below), on every path alike
            claims_opt = raw.status in (SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE)
            g, v, res = np.nan, np.nan, "failure"
            if claims_opt and raw.z is not None:
                ver = verify(prob, xs, Fs, raw.z, tol)
                v = float(ver.max_violation)
                if ver.ok:
                    res, g = "optimal", float(raw.z[-2])
            elif raw.status.is_infeasible:
                res = "infeasible"     # counted as a failure unless the reference agrees
            r_p = rec[p]
            if centres is not None:
                tc, zc = np.nan, None
                if res == "optimal":
                    t0 = time.perf_counter()
                    sol = centres[p].solve(xs, Fs, raw.z)
                    tc = time.perf_counter() - t0
                    if sol.solved and verify(prob, xs, Fs, sol.z, tol).ok:
                        zc = sol.z
                r_p["centre_times"].append(tc)
                r_p["centre_z"].append(zc)
            r_p["times"].append(float(np.median(ts)))
            r_p["statuses"].append(raw.status)
            r_p["iterations"].append(int(raw.iterations))
            r_p["outcome"].append(res)
            r_p["viol"].append(v)
            r_p["gamma"].append(g)
    if progress is not None:
        progress(len(problems), len(problems))
    return rec


def _centre_summary(r: dict[str, list], ref: dict[str, list], prob: OnlineProblem) -> dict:
    """Tie-break times, whole-sample times and the gain difference to the reference path."""
    tc = np.asarray(r["centre_times"], dtype=float)
    both = 1e3 * (np.asarray(r["times"]) + tc)
    qc, qs = summary(1e3 * tc), summary(both)
    diffs = []
    for za, zb in zip(r["centre_z"], ref["centre_z"], strict=True):
        if za is None or zb is None:
            continue
        Fa = prob.scaling.F_to_physical(gain_from_solution(prob, za))
        Fb = prob.scaling.F_to_physical(gain_from_solution(prob, zb))
        diffs.append(float(np.max(np.abs(Fa - Fb)) / max(np.max(np.abs(Fb)), 1e-300)))
    return {"centre_median_ms": qc["median"], "centre_p99_ms": qc["p99"],
            "sample_median_ms": qs["median"], "sample_p99_ms": qs["p99"],
            "sample_max_ms": qs["max"],
            "n_centres": int(sum(z is not None for z in r["centre_z"])),
            "max_F_rel_diff": max(diffs) if diffs else None,
            "n_F_compared": len(diffs)}


def _mean_iterations(r: dict[str, list]) -> dict[str, float]:
    """Mean solver iterations per status (iterations < 0, unknown, are left out)."""
    out: dict[str, list[int]] = {}
    for st, it in zip(r["statuses"], r["iterations"], strict=True):
        if it >= 0:
            out.setdefault(str(st), []).append(it)
    return {k: float(np.mean(v)) for k, v in sorted(out.items())}


def _path_summary(r: dict[str, list], ref: dict[str, list], prob: OnlineProblem) -> dict:
    """Timing quantiles, failures, violations and gamma errors of one path against the
    reference (definitions in :func:`run_bench`)."""
    ref_plain = np.array([st == "optimal" for st in ref["statuses"]], dtype=bool)
    ref_g = np.asarray(ref["gamma"], dtype=float)
    g = np.asarray(r["gamma"], dtype=float)
    agreed = [o == "infeasible" and q == "infeasible"
              for o, q in zip(r["outcome"], ref["outcome"], strict=True)]
    fails = sum(1 for o, a in zip(r["outcome"], agreed, strict=True) if not (o == "optimal" or a))
    both = np.isfinite(g) & np.isfinite(ref_g)
    rel_all = np.abs(g[both] - ref_g[both]) / np.maximum(np.abs(ref_g[both]), 1e-300)
    plain = both & ref_plain
    rel = np.abs(g[plain] - ref_g[plain]) / np.maximum(np.abs(ref_g[plain]), 1e-300)
    excess = (g[plain] - ref_g[plain]) / np.maximum(np.abs(ref_g[plain]), 1e-300)
    v = np.asarray(r["viol"], dtype=float)
    uniq, cnt = np.unique(np.asarray(r["statuses"], dtype=object).astype(str),
                          return_counts=True)
    q = summary(1e3 * np.asarray(r["times"]))
    return {
        "median_ms": q["median"], "p90_ms": q["p90"], "p99_ms": q["p99"], "max_ms": q["max"],
        "failures": int(fails),
        "n_optimal": int(sum(o == "optimal" for o in r["outcome"])),
        "n_agreed_infeasible": int(sum(agreed)),
        "max_violation": _num(np.nanmax(v)) if np.any(np.isfinite(v)) else None,
        "max_gamma_rel_err": _num(np.max(rel)) if rel.size else None,
        "max_gamma_excess": _num(max(0.0, float(np.max(excess)))) if excess.size else None,
        "max_gamma_rel_err_all": _num(np.max(rel_all)) if rel_all.size else None,
        "n_gamma_compared": int(plain.sum()),
        "statuses": {str(k): int(c) for k, c in zip(uniq, cnt, strict=True)},
        "mean_iterations": _mean_iterations(r),
        **(_centre_summary(r, ref, prob) if r["centre_times"] else {}),
    }


def format_bench_table(result: dict) -> str:
    """Plain-text table of a :func:`run_bench` result."""
    hdr = (f"{'path':<10} {'median ms':>10} {'p90 ms':>9} {'p99 ms':>9} {'max ms':>9} "
           f"{'fail':>5} {'max viol':>9} {'gamma err':>10} {'x ref':>7}")
    lines = [hdr, "-" * len(hdr)]
    ref = result["paths"].get("reference", {}).get("median_ms")
    for name, r in result["paths"].items():
        speed = ref / r["median_ms"] if ref is not None and r["median_ms"] else None
        lines.append(
            f"{name:<10} {_fmt(r['median_ms'], 10, '.3f')} {_fmt(r['p90_ms'], 9, '.3f')} "
            f"{_fmt(r['p99_ms'], 9, '.3f')} {_fmt(r['max_ms'], 9, '.3f')} {r['failures']:>5d} "
            f"{_fmt(r['max_violation'], 9, '.1e')} {_fmt(r['max_gamma_rel_err'], 10, '.1e')} "
            f"{_fmt(speed, 7, '.1f')}")
    for name, r in result["paths"].items():
        st = ", ".join(f"{k}: {v}" for k, v in sorted(r["statuses"].items()))
        lines.append(f"{name} statuses: {st}; verified optimal {r['n_optimal']}, agreed "
                     f"infeasible {r['n_agreed_infeasible']}, gamma excess "
                     f"{_fmt(r['max_gamma_excess'], 0, '.1e')}, gamma err incl. reference "
                     f"optimal_inaccurate {_fmt(r['max_gamma_rel_err_all'], 0, '.1e')}")
        if r.get("mean_iterations"):
            its = ", ".join(f"{k} {v:.1f}" for k, v in r["mean_iterations"].items())
            lines.append(f"{name} mean iterations by status: {its}")
    if result.get("tie_break") is not None:
        lines.append(f"with the tie-break (delta = {result['tie_break']}): centre and whole sample "
                     "(minimum + centre) per path")
        for name, r in result["paths"].items():
            if "sample_median_ms" not in r:
                continue
            lines.append(
                f"{name:<10} centre median {_fmt(r['centre_median_ms'], 0, '.3f')} ms, p99 "
                f"{_fmt(r['centre_p99_ms'], 0, '.3f')}; sample median "
                f"{_fmt(r['sample_median_ms'], 0, '.3f')} ms, p99 "
                f"{_fmt(r['sample_p99_ms'], 0, '.3f')}, max {_fmt(r['sample_max_ms'], 0, '.3f')}; "
                f"{r['n_centres']} centres; max |F - F_ref| / |F_ref| = "
                f"{_fmt(r['max_F_rel_diff'], 0, '.1e')} over {r['n_F_compared']}")
    fc = result.get("first_call_ms")
    sp = result.get("speedup_median")
    lines.append(f"n_problems = {result['n_problems']}, reference infeasible = "
                 f"{result.get('n_agreed_infeasible', 'n/a')}, speedup (median, ref/ipm) = "
                 f"{_fmt(sp, 0, '.1f')}, ipm first call = "
                 + (f"{fc:.0f} ms" if fc is not None else "n/a"))
    lines.append("gamma err: " + result.get("gamma_err_restriction", GAMMA_ERR_RESTRICTION))
    for name, why in result.get("skipped_paths", {}).items():
        lines.append(f"skipped {name}: {why}")
    return "\n".join(lines)


def _fmt(v, width: int, spec: str) -> str:
    return format(v, f">{width}{spec}") if v is not None else format("n/a", f">{width}")


def synthetic_problems(prob: OnlineProblem, steps: int, seed: int = 0,
                       x0_phys: Sequence[float] = (-49.37, -5.0, -0.00812),
                       w_scale: float = 0.2,
                       solver_factory: Callable[[OnlineProblem], object] | None = None
                       ) -> list[tuple[np.ndarray, np.ndarray]]:
    """A closed-loop-like sequence of ``(xs, Fs_prev)`` from the discrete LPV error model.

    Simulates ``x+ = Ab(theta) x + Bb sat(F_prev x) + Eb w`` in scaled coordinates with theta
    drawn uniformly in the box (random convex weights of the vertices), ``|w| <= w_scale``
    (``wb`` in the normalised disturbance units of Eb) and the gain updated from the reference
    solver's solution when it verifies, held otherwise. ``x0_phys`` is the physical initial
    error state (the CAMT start of the note by default; ignored when its length is not n).
    """
    rng = np.random.default_rng(seed)
    n, m, nw, p = prob.n, prob.m, prob.nw, prob.p
    if solver_factory is None:
        from camt_mpc.online.solvers.reference import CvxpyClarabelSolver
        solver = CvxpyClarabelSolver(prob)
    else:
        solver = solver_factory(prob)
    x = (prob.scaling.x_to_scaled(np.asarray(x0_phys, float)) if len(x0_phys) == n
         else rng.normal(size=n))
    F = np.zeros((m, n))
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(steps):
        out.append((x.copy(), F.copy()))
        raw = solver.solve(x, F)
        F_new = F
        if (raw.status is SolverStatus.OPTIMAL and raw.z is not None
                and verify(prob, x, F, raw.z).ok):
            F_new = gain_from_solution(prob, raw.z)
        # apply u(k) = sat(F(k-1) x(k)) (scaled input bound 1), then F(k) from step k
        u = np.clip(F @ x, -1.0, 1.0)
        rho = rng.dirichlet(np.ones(p))
        A = np.tensordot(rho, prob.Ab, axes=1)
        w = rng.uniform(-w_scale, w_scale, size=nw)
        x = A @ x + prob.Bb @ u + prob.Eb @ w
        F = F_new
    return out
