"""Python front end of the tailored interior-point solver of the online LMI problem.

The per-step problem of :mod:`camt_mpc.online.problem` is a small SDP in LMI ("dual") form

    min c^T x   s.t.   G_b(x) = F0_b + sum_i x_i Fi_b  >= 0   for every block b,

with 12 variables and blocks of orders 11, 11, 5, 5, 4, 1, 3, 3, 3 for the CAMT (p = 2, n = 3,
m = 1, nw = 1); any p, n, m, nw work. Only F0 of the (17) blocks changes from step to step.

Algorithm (``docs/solver.md`` has the derivation and references): the homogeneous self-dual
embedding of CVXOPT's ``conelp`` (Andersen, Dahl & Vandenberghe), restricted to semidefinite
cones, with the Nesterov-Todd scaling, the Mehrotra predictor-corrector, and a dense N x N Schur
complement ``M_ij = <W^-T Fi W^-1, W^-T Fj W^-1>`` assembled block by block from the sparse,
constant Fi, solved by Cholesky. Infeasibility is declared on an (approximate) Farkas
certificate. Before "optimal" is returned, the point is checked in the kernel with the
acceptance test of :func:`camt_mpc.online.verify.verify` (tolerance times
``IPMSettings.verify_safety``), so the solver never returns a point that the numpy verification
rejects.

Infeasibility verdicts carry a Farkas certificate recomputed in numpy
(:mod:`camt_mpc.online.solvers.certificate`); its radius decides between ``infeasible`` and
``infeasible_within_radius``. At construction the problem of the data ``xs = 0`` (whose
feasible set contains that of every state) is solved once: when it is infeasible with a plain
certificate, every solve returns that certificate at once.

Warm start: the starting point is a blend ``omega * previous solution + (1 - omega) * cold
start of the base data`` (Skajaa, Andersen & Ye 2013; the cold partner is computed once at
construction) with tau = 1 and a centred kappa; omega is chosen per solve from how far the data
moved and how quickly the previous solve converged (:meth:`InteriorPointSolver.warm_weight_for`,
``docs/solver.md`` section 2). A warm-started solve that gives up (no point at full or relaxed
accuracy, no infeasibility verdict, no time limit) is repeated cold.

Everything numeric runs in numba ``@njit(cache=True)`` code without LAPACK: the kernel
(:mod:`.kernel`) calls the stages of :mod:`.stages`, :mod:`.scaling` and :mod:`.termination`,
built on the small dense routines of :mod:`.linalg`; the records it takes are in
:mod:`.structure`, its return codes in :mod:`.codes`.
"""

from __future__ import annotations

import time

import numpy as np

from camt_mpc.errors import NUMERICAL_ERRORS, is_numerical_error
from camt_mpc.online.problem import OnlineProblem, real_array
from camt_mpc.online.solvers.base import Solution, SolverStatus
from camt_mpc.online.solvers.certificate import CertificateChecker, FarkasCertificate
from camt_mpc.online.solvers.ipm import codes
from camt_mpc.online.solvers.ipm.kernel import ipm_kernel
from camt_mpc.online.solvers.ipm.structure import (
    DataSlots,
    build_structure,
    kernel_settings,
    sparse_structure,
    work_len,
)
from camt_mpc.online.solvers.ipm.termination import CANDIDATE_TAU_KAPPA, candidate_len
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

__all__ = ["STATUS_OF_CODE", "InteriorPointSolver", "warmup"]

_INFO_KEYS = ("pres", "dres", "gap", "relgap", "pinfres", "tau", "kappa", "reduced", "subopt")
#: kernel return code -> (status, detail)
STATUS_OF_CODE: dict[int, tuple[SolverStatus, str]] = {
    codes.OPTIMAL: (SolverStatus.OPTIMAL, ""),
    codes.OPTIMAL_INACCURATE: (SolverStatus.OPTIMAL_INACCURATE,
                               "relaxed acceptance (dual residual, gap)"),
    codes.INFEASIBLE: (SolverStatus.INFEASIBLE, ""),
    codes.MAX_ITER: (SolverStatus.MAX_ITER, ""),
    codes.TIME_LIMIT: (SolverStatus.TIME_LIMIT, ""),
    codes.SINGULAR_SCHUR: (SolverStatus.NUMERICAL_ERROR, "singular Schur complement"),
    codes.STALL: (SolverStatus.NUMERICAL_ERROR, "numerical stall"),
    codes.DUAL_INFEASIBLE: (SolverStatus.NUMERICAL_ERROR, "dual infeasible (problem unbounded)"),
    codes.NONFINITE: (SolverStatus.NUMERICAL_ERROR, "non-finite iterate"),
    codes.SCALING_FAILED: (SolverStatus.NUMERICAL_ERROR, "scaling update failed"),
    codes.WORK_TOO_SMALL: (SolverStatus.NUMERICAL_ERROR, "work buffer too small"),
}
#: codes after which a warm-started solve is not repeated cold
_FINAL = (codes.OPTIMAL, codes.OPTIMAL_INACCURATE, codes.INFEASIBLE, codes.TIME_LIMIT)
#: codes that come with a point
_POINT = (codes.OPTIMAL, codes.OPTIMAL_INACCURATE)
#: codes after which a cold solve is restarted with another centring exponent
_RESTART = (codes.STALL, codes.SINGULAR_SCHUR, codes.SCALING_FAILED, codes.NONFINITE)
#: codes of a run that ended without a verdict: its certificate candidates are checked in numpy
_GIVE_UP = (codes.MAX_ITER, codes.STALL, codes.SINGULAR_SCHUR, codes.SCALING_FAILED,
            codes.NONFINITE, codes.DUAL_INFEASIBLE)
#: the centring exponents of the restarts (docs/solver.md section 3, "failure policy")
_RESTART_EXPONENTS = (2, 1)


class InteriorPointSolver:
    """Tailored NT/HSDE interior-point solver of :class:`OnlineProblem` (numba).

    Parameters
    ----------
    prob : OnlineProblem
    tol : Tolerances
        ``tol.ipm`` (:class:`~camt_mpc.settings.IPMSettings`) holds the stopping tolerances,
        the iteration limit, the step fraction and the centering exponent;
        ``tol.verify_rel_tol`` defines the acceptance test of the returned point (applied in
        the kernel with the factor ``tol.ipm.verify_safety``).
    time_budget_s : float or None
        Wall-time budget of one :meth:`solve` call; when exceeded, the status is
        ``"time_limit"`` and no point is returned (checked once per iteration and at the end).
    warm_start : bool
        Start from a blend of the previous optimal point (default True).
    warm_weight : float or None
        Standard blend weight in [0, 1) of the previous point (None: ``tol.ipm.warm_weight``);
        the light and jump blends (``tol.ipm``) still apply unless ``adaptive_warm`` is False.
    adaptive_warm : bool or None
        Choose the blend per solve (:meth:`warm_weight_for`); False: always ``warm_weight``
        (None: ``tol.ipm.warm_adaptive``, default True).
    reuse_certificates : bool
        Try the previous sample's infeasibility certificate before iterating (a numpy
        re-check; default True). Off, every solve runs the kernel (the golden-file test of the
        kernel's iterates).
    """

    name = "ipm"

    clock = staticmethod(time.perf_counter)
    """The clock of the time budget (s): :meth:`solve` reads it at its start (the kernel's
    deadline is that reading plus the budget, compared with ``time.perf_counter`` before every
    iteration) and at its end ("answered late"). A test injects a fake clock on an instance
    (e.g. one far ahead of ``perf_counter``: no in-kernel stop, the end check decides) so that
    an outcome never depends on the machine's speed."""

    def __init__(self, prob: OnlineProblem, tol: Tolerances = DEFAULT_TOLERANCES,
                 time_budget_s: float | None = None, *, warm_start: bool = True,
                 warm_weight: float | None = None, reuse_certificates: bool = True,
                 adaptive_warm: bool | None = None) -> None:
        if time_budget_s is not None and not time_budget_s > 0:
            raise ValueError(f"time_budget_s must be > 0 or None, got {time_budget_s!r}")
        if warm_weight is None:
            warm_weight = tol.ipm.warm_weight
        if not 0.0 <= warm_weight < 1.0:
            raise ValueError(f"warm_weight must be in [0, 1), got {warm_weight!r}")
        self.prob = prob
        self.tol = tol
        self.time_budget_s = time_budget_s
        #: print the kernel's iteration log (read at every solve)
        self.verbose = 0
        #: warm start from the previous optimal point (blend weight ``warm_weight``)
        self.warm_start = bool(warm_start)
        self.warm_weight = float(warm_weight)
        #: choose the blend per solve (:meth:`warm_weight_for`)
        self.adaptive_warm = bool(tol.ipm.warm_adaptive if adaptive_warm is None
                                  else adaptive_warm)
        #: warm starts by kind: standard, light (after a quick solve), jump (after a data jump)
        self.n_warm_starts = {"standard": 0, "light": 0, "jump": 0}
        #: warm starts from an older kept solution than the last (:meth:`warm_start_for`)
        self.n_history_starts = 0
        #: number of warm-started solves that had to be repeated cold
        self.n_cold_retries = 0
        #: number of cold solves restarted with another centring exponent after a stall
        self.n_restarts = 0
        self.last_info: dict[str, float] = {}
        n = prob.n
        rng = np.random.default_rng(12345)
        xs0 = np.zeros(n)
        F0, Fi = prob.lmi_form(xs0, np.zeros((prob.m, n)))
        self._F0_base = F0
        ints, ev, H0 = sparse_structure(F0, Fi)
        self._o2 = ints[2]
        self._H0_base = H0
        self._c = prob.objective().astype(float)
        N = prob.n_vars
        self._slots = DataSlots(prob, self._o2)    # where the per-step data v_l enter F0
        self._fast_f0 = self._check_fast_f0(rng, Fi)
        # starting point data (constant): M0 = G^T G, z0 = argmin ||z|| s.t. G^T z + c = 0
        M0 = np.zeros((N, N))
        dense = [np.stack([0.5 * (F + F.T) for F in Fb]) for Fb in Fi]  # (N, s, s) per block
        for Db in dense:
            flat = Db.reshape(N, -1)
            M0 += flat @ flat.T
        try:
            L0 = np.linalg.cholesky(M0)
        except np.linalg.LinAlgError as err:
            raise ValueError("the LMI map x -> sum x_i F_i is not injective") from err
        w = np.linalg.solve(M0, self._c)  # z0 = G w with M0 w = -c, G w = -sum w_i F_i
        Zb = [np.tensordot(w, Db, axes=1) for Db in dense]
        tz = max(-np.linalg.eigvalsh(Z)[0] for Z in Zb)
        nrmz = float(np.sqrt(sum(np.sum(Z ** 2) for Z in Zb)))
        if tz >= -1e-8 * max(nrmz, 1.0):
            Zb = [Z + (1.0 + tz) * np.eye(Z.shape[0]) for Z in Zb]
        Z0 = np.concatenate([Z.ravel() for Z in Zb])
        self._L0 = np.ascontiguousarray(L0)
        self._Z0 = Z0
        self._zero_x = np.zeros(N)
        self._zero_S = np.zeros_like(H0)
        self._prev = None
        #: the last ``tol.ipm.warm_history`` solutions (oldest first; the last is ``_prev``)
        self._history: list[tuple] = []
        self._omega = 0.0
        # constant cold start of the base data (xs = 0), blended into warm starts
        x0c = np.linalg.solve(M0, -np.array([sum(float(np.sum(Db[i] * (0.5 * (f + f.T))))
                                                for Db, f in zip(dense, F0, strict=True))
                                            for i in range(N)]))
        S0b = [0.5 * (f + f.T) + np.tensordot(x0c, Db, axes=1) for Db, f in zip(dense, F0,
                                                                              strict=True)]
        ts = max(-np.linalg.eigvalsh(S)[0] for S in S0b)
        nrms = float(np.sqrt(sum(np.sum(S ** 2) for S in S0b)))
        if ts >= -1e-8 * max(nrms, 1.0):
            S0b = [S + (1.0 + ts) * np.eye(S.shape[0]) for S in S0b]
        self._x0c = np.ascontiguousarray(x0c)
        self._S0c = np.concatenate([S.ravel() for S in S0b])
        # the kernel's records; work and output buffers (allocated once; solve copies outputs)
        self._st = build_structure(ints, ev, prob.n, self._c, self._L0, self._Z0, self._x0c,
                                   self._S0c)
        self._cfg = kernel_settings(tol, self.verbose)
        self._st_fields = tuple(self._st)
        self._cfg_fields = tuple(self._cfg)
        self._cfg_warm_fields = self._warm_fields()
        self._wl = int(work_len(self._st))
        self._work = np.empty(self._wl + int(candidate_len(self._st)))   # + candidates
        self._xs_out = np.zeros(N)
        self._S_out = np.zeros(self._st.T2n)
        self._Z_out = np.zeros(self._st.T2n)
        self._info = np.zeros(9)
        #: numpy check of infeasibility certificates
        self.checker = CertificateChecker(prob)
        #: the certificate of the data xs = 0 when it is plain (holds for every state)
        self.global_certificate: FarkasCertificate | None = None
        #: status of the solve of the data xs = 0 at construction
        t_first = time.perf_counter()
        self.base_status = self._base_check()
        #: wall time (ms) of the kernel's first call, at construction (the numba compile or
        #: cache load when it is the first in the process): reported by :meth:`warmup`
        self.first_call_ms = 1e3 * (time.perf_counter() - t_first)
        self._warmed = False
        #: the plain certificate of the last solve, if it was infeasible (tried first next time)
        self._last_cert: FarkasCertificate | None = None
        self.reuse_certificates = bool(reuse_certificates)
        #: number of solves answered by re-checking the previous sample's certificate
        self.n_certificate_reuses = 0
        #: number of runs that ended without a verdict whose certificate candidate (dual
        #: iterate) passed the numpy check (:meth:`_give_up_verdict`)
        self.n_give_up_verdicts = 0
        #: the verified recession direction of the last give-up, if any (dual infeasibility)
        self.last_recession = None

    # ------------------------------------------------------------------ data
    def _check_fast_f0(self, rng: np.random.Generator, Fi_ref: list[np.ndarray]) -> bool:
        """Confirm that F0 = F0(0) + placement of v_l and that the F_i do not depend on the data."""
        prob = self.prob
        xs = rng.normal(size=prob.n)
        Fs = rng.normal(size=(prob.m, prob.n))
        F0, Fi = prob.lmi_form(xs, Fs)
        fast = self._h0(xs, Fs, force_fast=True)
        ok = np.allclose(fast, np.concatenate([f.ravel() for f in F0]), rtol=1e-13, atol=1e-13)
        ok = ok and all(np.array_equal(a, b) for a, b in zip(Fi, Fi_ref, strict=True))
        return bool(ok)

    def _h0(self, xs: np.ndarray, Fs_prev: np.ndarray, force_fast: bool = False) -> np.ndarray:
        prob = self.prob
        if not (force_fast or self._fast_f0):
            F0, _ = prob.lmi_form(xs, Fs_prev)
            return np.concatenate([(0.5 * (f + f.T)).ravel() for f in F0])
        return self._slots.fill(self._H0_base, xs, Fs_prev)

    def reset(self) -> None:
        """Forget the previous solution and certificate (the next solve starts cold)."""
        self._prev = None
        self._history = []
        self._last_cert = None

    def warm_start_for(self, H0: np.ndarray) -> tuple:
        """The kept solution a warm start for the data ``H0`` blends with the cold point.

        The last solution, unless the data changed by at least ``warm_jump_rel`` since it and
        one of the other ``warm_history`` kept solutions that took at most
        ``warm_history_max_iter`` iterations has data nearer than ``warm_history_ratio`` times
        the last one's (``||H0 - H0_j||``): then the nearest of those. A quantised or held
        measurement moves the estimate back and forth between a few values, so the data of an
        older sample are often much nearer than the last sample's; a slow solve's solution (a
        transient: the first samples of a run, a reference step) is not reused
        (docs/solver.md section 2). Needs a previous solution; only with ``adaptive_warm``.

        Returns
        -------
        tuple
            ``(x, S, Z, H0, iterations)`` of the chosen solution.
        """
        last = self._prev
        ipm = self.tol.ipm
        if not self.adaptive_warm or len(self._history) < 2:
            return last
        n_H = max(1.0, float(np.linalg.norm(H0)))
        d_last = float(np.linalg.norm(H0 - last[3]))
        if d_last < ipm.warm_jump_rel * n_H:
            return last
        best, d_best = last, ipm.warm_history_ratio * d_last
        for e in reversed(self._history[:-1]):          # the newest of equally near ones
            if e[4] <= ipm.warm_history_max_iter:       # not a transient's solution
                d = float(np.linalg.norm(H0 - e[3]))
                if d < d_best:
                    best, d_best = e, d
        return best

    def warm_weight_for(self, H0: np.ndarray,
                        start: tuple | None = None) -> tuple[float, str]:
        """The blend weight omega of a warm start for the data ``H0``, and its kind.

        With ``d = ||H0 - H0_prev|| / max(1, ||H0||)`` the relative change of the LMI data
        since the previous solution (tol.ipm's settings):

        * ``d >= warm_jump_rel``: ``warm_weight_jump`` ("jump"), a re-centring blend: the
          previous point is far from the new solution and a near-pure warm start would take
          short steps from near the boundary;
        * else, when the previous solve took at most ``warm_light_max_iter`` iterations:
          ``warm_weight_light`` ("light"), nearly the previous point (two iterations at rest);
        * else ``warm_weight`` ("standard"): after a slow solve (a transient, a near-infeasible
          problem), where the light start was measured to cost more than it saves.

        ``adaptive_warm = False``: always ``warm_weight``. Needs a previous solution.

        Parameters
        ----------
        H0 : ndarray
            The flat F0 data of the solve (:meth:`_h0`).
        start : tuple, optional
            The kept solution the blend starts from (:meth:`warm_start_for`; default the
            last solution).

        Returns
        -------
        omega : float
            The weight of the previous solution in the blend, in [0, 1).
        kind : str
            ``"jump"``, ``"light"`` or ``"standard"`` (counted in :attr:`n_warm_starts`).
        """
        ipm = self.tol.ipm
        if not self.adaptive_warm:
            return self.warm_weight, "standard"
        H_prev, iters_prev = (self._prev if start is None else start)[3:5]
        change = float(np.linalg.norm(H0 - H_prev)) / max(1.0, float(np.linalg.norm(H0)))
        if not change < ipm.warm_jump_rel:
            return float(ipm.warm_weight_jump), "jump"
        if iters_prev <= ipm.warm_light_max_iter:
            return float(ipm.warm_weight_light), "light"
        return self.warm_weight, "standard"

    def _reuse_certificate(self, xs: np.ndarray, Fs_prev: np.ndarray,
                           t0: float) -> Solution | None:
        """The previous sample's plain certificate, if it still proves infeasibility with a
        radius >= ``plain_radius`` for these data (a numpy re-check, no iteration): the data
        change little between samples, so an infeasible problem usually stays infeasible with
        the same certificate (e.g. the nominal-alpha rung on a loop whose retries succeed)."""
        if self._last_cert is None or not self.reuse_certificates:
            return None
        cert = self.checker.recheck(xs, Fs_prev, self._last_cert)
        if cert is None or cert.radius < self.tol.ipm.plain_radius:
            return None
        self.n_certificate_reuses += 1
        self._last_cert = cert
        return Solution(SolverStatus.INFEASIBLE, None, 0, self.clock() - t0,
                        "the previous sample's Farkas certificate holds: no feasible point "
                        f"with ||z|| < {cert.radius:.3g}", cert.radius, cert)

    def _base_check(self) -> SolverStatus:
        """Solve the data ``xs = 0`` once (cold): an infeasible verdict there holds for every
        state (docs/solver.md section 3); a plain certificate is kept."""
        zero_x, zero_F = np.zeros(self.prob.n), np.zeros((self.prob.m, self.prob.n))
        code, _z, _it, _info, _S, Z_out = self._run(self._H0_base.copy(), False, -1.0)
        if code != codes.INFEASIBLE:
            return STATUS_OF_CODE.get(int(code), (SolverStatus.NUMERICAL_ERROR, ""))[0]
        cert = self.checker.check(zero_x, zero_F, Z_out, decouple=True)
        if cert is None or not cert.state_independent:
            return SolverStatus.NUMERICAL_ERROR
        if cert.radius >= self.tol.ipm.plain_radius:
            self.global_certificate = cert
            return SolverStatus.INFEASIBLE
        return SolverStatus.INFEASIBLE_WITHIN_RADIUS

    def _infeasible(self, xs, Fs_prev, Z_out, iters, t0, detail="") -> Solution | None:
        cert = self.checker.check(xs, Fs_prev, Z_out)
        if cert is None:
            return None
        status = (SolverStatus.INFEASIBLE if cert.radius >= self.tol.ipm.plain_radius
                  else SolverStatus.INFEASIBLE_WITHIN_RADIUS)
        detail = detail or f"Farkas certificate, no feasible point with ||z|| < {cert.radius:.3g}"
        return Solution(status, None, iters, self.clock() - t0, detail, cert.radius, cert)

    def _give_up_verdict(self, code, infeas, xs, Fs_prev, Z_out, iters, t0):
        """After a run that ended without a verdict (``_GIVE_UP``): check the run's certificate
        candidates in numpy (issue 20, item 7).

        Candidates: the best Farkas candidate the kernel kept during the iteration
        (:func:`~.termination.certificate_candidates`) and the final dual iterate, both only
        from iterates with ``tau <= CANDIDATE_TAU_KAPPA * kappa`` (a feasible problem cut short
        has tau >> kappa; its dual iterate may exclude a small ball, but that is no verdict).
        When one passes :meth:`CertificateChecker.check` with a radius >= ``plain_radius`` the run's
        code becomes :data:`~.codes.INFEASIBLE` (a plain verdict: no retry needed); a smaller
        verified radius is kept in ``infeas`` and reported as ``infeasible_within_radius``
        if no later run of the same solve finds a point or a plain certificate. A kept
        primal candidate that passes :meth:`CertificateChecker.check_recession` is a verified
        dual infeasibility (recorded in :attr:`last_recession`; impossible for the online
        problem, whose blocks imply gamma >= 0).

        Returns
        -------
        code : int
            ``codes.INFEASIBLE`` or the run's code unchanged.
        infeas : Solution or None
            The best verified infeasibility verdict of the solve so far.
        """
        if code not in _GIVE_UP:
            return code, infeas
        T2n, N = self._st.T2n, self._st.N
        rec = self._work[self._wl:]
        best = None
        cands = []
        if rec[T2n + N] > 0.0:
            cands.append((rec[:T2n], int(rec[T2n + N + 1])))
        if self._info[5] <= CANDIDATE_TAU_KAPPA * self._info[6]:   # the final iterate too
            cands.append((Z_out, int(iters)))
        for Z, it in cands:
            cand = self._infeasible(xs, Fs_prev, Z.copy(), iters, t0)
            if cand is not None and (best is None or cand.radius > best.radius):
                best = cand
                how = STATUS_OF_CODE[int(code)]
                best.detail = (f"{how[0].value} ({how[1] or 'iteration limit'}), but the dual "
                               f"iterate of iteration {it} is a Farkas certificate: no "
                               f"feasible point with ||z|| < {cand.radius:.3g}")
        self.last_recession = None
        if rec[T2n + N + 2] > 0.0:
            self.last_recession = self.checker.check_recession(rec[T2n:T2n + N], self._c)
        if best is None:
            return code, infeas
        if infeas is None or best.radius > infeas.radius:
            infeas = best
        if infeas.status is SolverStatus.INFEASIBLE:
            self.n_give_up_verdicts += 1
            return codes.INFEASIBLE, infeas
        return code, infeas

    # ------------------------------------------------------------------ solve
    def solve(self, xs: np.ndarray, Fs_prev: np.ndarray) -> Solution:
        """Solve the problem for scaled state ``xs`` and scaled previous gain ``Fs_prev``.

        A warm-started solve that ends neither optimal nor infeasible is repeated from the cold
        starting point (within the time budget). "optimal" is only returned for a point that
        passed the in-kernel :func:`verify` test; "infeasible" only with a certificate checked
        in numpy (:attr:`Solution.certificate`). A complex ``xs`` or ``Fs_prev`` is a
        :class:`ValueError`.
        """
        t0 = self.clock()
        deadline = t0 + self.time_budget_s if self.time_budget_s is not None else -1.0
        xs = real_array("xs", xs, 1)
        Fs_prev = real_array("Fs_prev", Fs_prev, 2)
        try:
            if xs.shape != (self.prob.n,) or Fs_prev.shape != (self.prob.m, self.prob.n):
                return Solution(SolverStatus.INVALID_DATA, None, 0, self.clock() - t0,
                                "mis-shaped data")
            if not (np.isfinite(xs).all() and np.isfinite(Fs_prev).all()):
                return Solution(SolverStatus.INVALID_DATA, None, 0, self.clock() - t0,
                                "non-finite data")
            if self.global_certificate is not None:
                cert = self.global_certificate
                return Solution(SolverStatus.INFEASIBLE, None, 0, self.clock() - t0,
                                "infeasible for every state (certificate of xs = 0)",
                                cert.radius, cert)
            reused = self._reuse_certificate(xs, Fs_prev, t0)
            if reused is not None:
                return reused
            H0 = self._h0(xs, Fs_prev)
            warm = self.warm_start and self._prev is not None
            code, z, iters, info, S_out, Z_out = self._run(H0, warm, deadline)
            total = int(iters)
            infeas = None
            if code == codes.INFEASIBLE:
                infeas = self._infeasible(xs, Fs_prev, Z_out, total, t0)
                if infeas is None:
                    code = codes.STALL    # rejected by the numpy check
            code, infeas = self._give_up_verdict(code, infeas, xs, Fs_prev, Z_out, total, t0)
            weak = (infeas is not None and self.tol.ipm.strengthen_certificates
                    and infeas.status is SolverStatus.INFEASIBLE_WITHIN_RADIUS)
            if warm and (code not in _FINAL or weak):
                # a give-up, or a warm certificate with a small radius: repeat cold
                self.n_cold_retries += 1
                code, z, iters, info, S_out, Z_out = self._run(H0, False, deadline)
                total += int(iters)
                if code == codes.INFEASIBLE:
                    cold = self._infeasible(xs, Fs_prev, Z_out, total, t0)
                    if cold is not None and (infeas is None or cold.radius > infeas.radius):
                        infeas = cold
                    if infeas is None:
                        code = codes.STALL    # rejected by the numpy check: restart
                else:
                    code, infeas = self._give_up_verdict(code, infeas, xs, Fs_prev, Z_out,
                                                         total, t0)
                    if weak and code not in _POINT:
                        code = codes.INFEASIBLE     # keep the warm certificate
            for expon in _RESTART_EXPONENTS:
                if code not in _RESTART:
                    break
                self.n_restarts += 1
                code, z, iters, info, S_out, Z_out = self._run(H0, False, deadline, expon)
                total += int(iters)
                if code == codes.INFEASIBLE:
                    infeas = self._infeasible(xs, Fs_prev, Z_out, total, t0)
                    if infeas is None:
                        code = codes.STALL    # rejected by the numpy check: next restart
                code, infeas = self._give_up_verdict(code, infeas, xs, Fs_prev, Z_out, total,
                                                     t0)
        except NUMERICAL_ERRORS as err:   # the arithmetic failed: a status, not an exception
            if not is_numerical_error(err):
                raise                     # a programming error is never a numerical failure
            self._prev = None
            self._history = []
            return Solution(SolverStatus.NUMERICAL_ERROR, None, -1, self.clock() - t0,
                            f"{type(err).__name__}: {err}")
        dt = self.clock() - t0
        self.last_info = dict(zip(_INFO_KEYS, info.tolist(), strict=True))
        self.last_info["warm"] = float(warm)
        self.last_info["warm_weight"] = self._omega if warm else 0.0
        self._last_cert = None
        if code in _GIVE_UP and infeas is not None:
            code = codes.INFEASIBLE     # a give-up whose iterate is a (within-radius) certificate
            self.n_give_up_verdicts += 1
        if code == codes.INFEASIBLE:
            if infeas is not None:
                infeas.iterations = total
                infeas.solve_time_s = dt
                if infeas.status is SolverStatus.INFEASIBLE:
                    self._last_cert = infeas.certificate
                return infeas
            return Solution(SolverStatus.NUMERICAL_ERROR, None, total, dt,
                            "infeasibility certificate rejected by the numpy check")
        if code in _POINT:
            self._prev = (z.copy(), S_out.copy(), Z_out.copy(), H0, total)
            self._history = [*self._history[1 - self.tol.ipm.warm_history:], self._prev] \
                if self.tol.ipm.warm_history > 1 else [self._prev]
        status, detail = STATUS_OF_CODE.get(int(code),
                                            (SolverStatus.NUMERICAL_ERROR, f"code {code}"))
        if code in _POINT and self.time_budget_s is not None and dt > self.time_budget_s:
            return Solution(SolverStatus.TIME_LIMIT, None, total, dt, "answered late")
        return Solution(status, z.copy() if code in _POINT else None, total, dt, detail)

    def _run(self, H0: np.ndarray, warm: bool, deadline: float, expon: int | None = None):
        if warm:
            start = self.warm_start_for(H0)
            omega, kind = self.warm_weight_for(H0, start)   # kappa: cfg.centred_kappa
            self.n_warm_starts[kind] += 1
            self.n_history_starts += start is not self._prev
            self._omega = omega
            xp, Sp, Zp = start[:3]
        else:
            omega, xp, Sp, Zp = 0.0, self._zero_x, self._zero_S, self._zero_S
        if self._cfg.verbose != self.verbose:
            self._cfg = self._cfg._replace(verbose=int(self.verbose))
            self._cfg_fields = tuple(self._cfg)
            self._cfg_warm_fields = self._warm_fields()
        cfg = self._cfg_warm_fields if warm else self._cfg_fields
        if expon is not None:
            cfg = tuple(self._cfg._replace(expon=int(expon)))
        return ipm_kernel(self._st_fields, cfg, H0, omega, xp, Sp, Zp, float(deadline),
                          self._work, self._xs_out, self._S_out, self._Z_out, self._info)

    def _warm_fields(self) -> tuple:
        """The kernel settings of a warm-started solve (iteration limit ``warm_max_iter``)."""
        return tuple(self._cfg._replace(max_iter=min(self._cfg.max_iter,
                                                     int(self.tol.ipm.warm_max_iter))))

    def warmup(self) -> float:
        """Run every kernel path of a solve once and return the first-call time (ms).

        The kernel is first called at construction (the solve of the data ``xs = 0``, which
        pays the numba compile or cache load); warmup then solves a non-degenerate state cold
        and again warm-started (the warm path and the numpy certificate check of an
        infeasible answer use the same compiled kernel, no other). The first call returns
        :attr:`first_call_ms` plus the time of these solves (:attr:`warmup_report` has the
        parts); later calls return the time of their own solves. Forgets the solutions.
        """
        t0 = time.perf_counter()
        xs, Fs = np.ones(self.prob.n), np.zeros((self.prob.m, self.prob.n))
        self.reset()
        cold = self.solve(xs, Fs)
        self.solve(1.01 * xs, Fs)     # warm-started when the cold one had a point
        own = (time.perf_counter() - t0) * 1e3
        first = 0.0 if self._warmed else self.first_call_ms
        self._warmed = True
        #: ``{"kernel_first_call_ms", "warmup_solves_ms", "cold_status"}`` of the last warmup
        self.warmup_report = {"kernel_first_call_ms": first, "warmup_solves_ms": own,
                              "cold_status": str(cold.status)}
        self.reset()
        return first + own


def warmup(prob: OnlineProblem | None = None) -> float:
    """Compile (or load from the cache) the numba kernel; returns the first-call time in ms.

    Only the first call in a process pays the compile/cache-load cost; later calls return the
    time of an ordinary solve.
    """
    if prob is None:
        from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
        from camt_mpc.model.params import VehicleParams
        from camt_mpc.online.problem import OnlineProblemSettings
        model = PolytopicErrorModel.from_vehicle(VehicleParams(), ParameterBox(-0.58, 0.58))
        st = OnlineProblemSettings(T=0.01, u_max=[100.0], w_max=[10.0],
                                   L_weight=np.diag([1 / 50**2, 1 / 5**2, 1 / 0.01**2]),
                                   R_weight=np.array([[1e-4]]))
        prob = OnlineProblem.from_model(model, st)
    return InteriorPointSolver(prob).warmup()
