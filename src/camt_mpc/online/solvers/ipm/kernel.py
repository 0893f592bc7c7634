"""The interior-point kernel: homogeneous self-dual embedding, NT scaling, Mehrotra steps.

Solves ``min c'x s.t. H0 + sum x_i F_i >= 0`` (blocks stored as in :mod:`.structure`); the
loop below calls the stages of :mod:`.stages`, :mod:`.scaling` and :mod:`.termination` in the
order of the algorithm in ``docs/solver.md`` section 2.
"""

from __future__ import annotations

import time

import numba
import numpy as np

from camt_mpc.online.solvers.ipm.codes import (
    MAX_ITER,
    RUNNING,
    SCALING_FAILED,
    SINGULAR_SCHUR,
    STALL,
    TIME_LIMIT,
    WORK_TOO_SMALL,
)
from camt_mpc.online.solvers.ipm.linalg import jit, vv
from camt_mpc.online.solvers.ipm.scaling import (
    centred_kappa,
    initial_scaling,
    scaling_update,
    unscale,
)
from camt_mpc.online.solvers.ipm.stages import (
    predictor_corrector,
    residuals,
    scaled_data,
    schur_complement,
    start_point,
    tau_column,
)
from camt_mpc.online.solvers.ipm.structure import (
    KernelSettings,
    Structure,
    structure_views,
    work_len,
    workspace,
    workspace_fits,
)
from camt_mpc.online.solvers.ipm.termination import (
    candidate_len,
    certificate_candidates,
    fallback,
    progress,
    residual_scales,
    termination,
)

__all__ = ["ipm_kernel"]


@jit
def _clock():
    """time.perf_counter() from compiled code (an objmode call, ~0.4 us)."""
    with numba.objmode(now="float64"):
        now = time.perf_counter()
    return now


@jit
def ipm_kernel(st_fields, cfg_fields, H0, omega, x_prev, S_prev, Z_prev, deadline, work, xs,
               S_out, Z_out, info):
    """Homogeneous self-dual NT interior-point method for min c'x, H0 + sum x_i F_i >= 0.

    Parameters
    ----------
    st_fields, cfg_fields : tuple
        The fields of the problem structure and of the settings records (:mod:`.structure`),
        as plain tuples (``tuple(record)``): numba types a plain tuple argument several
        microseconds faster than a namedtuple; the records are rebuilt here.
    H0 : ndarray
        F0 of every block (flat, block-major).
    omega : float
        Warm-start weight in [0, 1) of the previous solution (x_prev, S_prev, Z_prev); 0 =
        cold start (tau = kappa = 1); a warm start has tau = 1 and (``cfg.centred_kappa``)
        the centred kappa of :func:`~.scaling.centred_kappa`.
    deadline : float
        ``time.perf_counter()`` limit, checked before every iteration (<= 0: none).
    work : ndarray
        Flat work buffer of >= :func:`~.structure.work_len` entries (contents irrelevant).
        When it is longer by :func:`~.termination.candidate_len`, the tail receives the
        best infeasibility certificate candidates of the run
        (:func:`~.termination.certificate_candidates`).
    xs, S_out, Z_out, info : ndarray
        Output arrays (N, T2n, T2n, 9), returned.

    Returns
    -------
    tuple
        ``(code, x, iterations, info, S, Z)``: a :mod:`.codes` value, the solution, the final
        normalised slack and dual iterates (for warm starts) and info = [pres, dres, gap,
        relgap, pinfres, tau, kappa, reduced, subopt].
    """
    st = structure_views(Structure(*st_fields))
    cfg = KernelSettings(*cfg_fields)
    if not workspace_fits(st, work, xs, S_out, Z_out, info):
        return WORK_TOO_SMALL, xs, 0, info, S_out, Z_out
    ws = workspace(st, work, xs, S_out, Z_out, info)
    wl = work_len(st)
    keep = work.shape[0] >= wl + candidate_len(st)
    rec = vv(work, wl, candidate_len(st)) if keep else vv(work, 0, 1)
    if keep:
        for i in range(st.T2n + st.N, candidate_len(st)):
            rec[i] = 0.0
    for i in range(st.N):
        xs[i] = 0.0
    for i in range(info.shape[0]):
        info[i] = np.nan
    info[7] = 0.0
    # starting point (cold, or blended with the previous solution) and its NT scaling
    shift = start_point(st, ws, H0, omega)
    if not initial_scaling(st, ws, omega, shift, x_prev, S_prev, Z_prev):
        return SCALING_FAILED, xs, 0, info, S_out, Z_out
    tau = 1.0
    kappa = centred_kappa(st, ws) if omega > 0.0 and cfg.centred_kappa else 1.0
    resx0, resz0 = residual_scales(st, H0)

    code = MAX_ITER
    it = 0
    have_best = False
    best_meas = np.inf
    have_rel = False
    rel_meas = np.inf
    x = ws.x
    dx = ws.dx
    for it in range(cfg.max_iter + 1):
        if deadline > 0.0 and _clock() > deadline:
            code = TIME_LIMIT
            break
        unscale(st, ws, 1.0)
        cx, hz, nhrx, nrx, nhrz, nrz = residuals(st, ws, H0, tau)
        pres, dres, gap, relgap, pinfres, pcost, mu, rt = progress(
            st, cfg, ws, it, cx, hz, nhrx, nrx, nrz, tau, kappa, resx0, resz0)
        code, have_best, best_meas, have_rel, rel_meas = termination(
            st, cfg, ws, H0, it, pres, dres, gap, relgap, pinfres, pcost, cx, nhrz, nrx, tau,
            resz0, have_best, best_meas, have_rel, rel_meas)
        if keep:
            certificate_candidates(st, ws, rec, it, tau, kappa, hz, nhrx, cx, nhrz)
        if code != RUNNING:
            break
        scaled_data(st, ws, H0)
        if not schur_complement(st, ws):
            code = SINGULAR_SCHUR
            break
        nz1 = tau_column(st, ws)
        step, sigma, dtau, dkap = predictor_corrector(st, cfg, ws, mu, rt, tau, kappa, nz1)
        if cfg.verbose:
            print("   step", step, "sigma", sigma)
        if not (step > 1e-10):
            code = STALL
            break
        for i in range(st.N):
            x[i] += step * dx[i]
        tau += step * dtau
        kappa += step * dkap
        if not scaling_update(st, ws, step):
            code = SCALING_FAILED
            break
    # fallback: the best iterate at reduced accuracy, else the best relaxed one, if it passes
    # the acceptance test
    code = fallback(st, cfg, ws, H0, code, have_best, have_rel)
    unscale(st, ws, tau)   # final normalised iterates (for warm starts)
    return code, xs, it, info, S_out, Z_out
