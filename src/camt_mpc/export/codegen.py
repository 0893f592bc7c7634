"""Code generation of the C99 controller: the scenario's data as const arrays (``camt_data.h``,
``camt_data.c``) next to the fixed sources of ``camt_mpc/export/c``.

The data are those of the Python controller (:class:`camt_mpc.control.mpc.LPVMPCController`)
built for the scenario: one LMI form ``G_b(z) = F0_b + sum_i z_i F_bi`` per rung of the alpha
ladder (:meth:`camt_mpc.online.problem.OnlineProblem.lmi_form`, the one definition of the
problem), the scaling, the saturation, the observer (28) and the steady state (5) of the
nominal road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

GAMMA_REL_TOL = 1e-7
"""Relative duality gap ``nu / t`` at which the C barrier method stops: gamma* to ~1e-7 (the
centre moves by about 0.1 of a relative change of gamma*; beyond about 1e-9 the Newton steps
of a primal barrier method stall at the rounding of ``t c + grad``)."""

PATH_TOL2 = 0.1
"""Squared Newton decrement of the intermediate centring steps (the last one: 1e-10; the Newton
steps stop earlier at the rounding floor of the gradient)."""

BARRIER_MU = 30.0
"""Factor by which the barrier parameter t grows between centring steps."""

CENTRE_TOL2 = 1e-18
"""Squared Newton decrement at which the centre is converged (to rounding)."""


@dataclass(frozen=True)
class ExportData:
    """Everything the generated data files contain (numbers in the C's units).

    Attributes
    ----------
    problems : list of OnlineProblem
        One per rung of the alpha ladder (alpha, alpha/2, ...).
    defines : dict
        ``#define`` name -> value of ``camt_data.h``.
    arrays : list of (ctype, name, shape, values)
        The const arrays of ``camt_data.c``.
    """

    problems: list
    defines: dict
    arrays: list


def _alphas(alpha: float, retries: int) -> list[float]:
    out = [alpha]
    for _ in range(retries):
        out.append(out[-1] / 2)
    return out


def _sparse(prob: OnlineProblem) -> tuple[list, list, list, list, np.ndarray, list[int]]:
    """Column-compressed coefficients of every (block, variable), the phase-I identity last.

    Returns ``(col_ptr, col_idx, ent_ptr, (ent_row, ent_val)), F0_flat, sizes``.
    """
    F0, Fi = prob.lmi_form(np.zeros(prob.n), np.zeros((prob.m, prob.n)))
    nv = prob.n_vars
    col_ptr, col_idx, ent_ptr, ent_row, ent_val = [0], [], [0], [], []
    for f0, fb in zip(F0, Fi, strict=True):
        s = f0.shape[0]
        for i in range(nv + 1):
            M = np.eye(s) if i == nv else fb[i]
            for c in range(s):
                rows = np.flatnonzero(M[:, c])
                if rows.size == 0:
                    continue
                col_idx.append(c)
                ent_row.extend(int(r) for r in rows)
                ent_val.extend(float(M[r, c]) for r in rows)
                ent_ptr.append(len(ent_row))
            col_ptr.append(len(col_idx))
    F0_flat = np.concatenate([f.reshape(-1) for f in F0])
    return [col_ptr, col_idx, ent_ptr, ent_row, ent_val], F0_flat, [f.shape[0] for f in F0]


def export_data(setup, tol: Tolerances = DEFAULT_TOLERANCES) -> ExportData:
    """The data of the scenario's proposed controller for the C package.

    Parameters
    ----------
    setup : ClosedLoopSetup
        A built scenario (:func:`camt_mpc.sim.closed_loop.build`).
    tol : Tolerances
        ``verify_rel_tol`` is the verification margin of the C, as of the Python verifier.
    """
    from camt_mpc.errors import ConfigError

    cfg = setup.config
    c = cfg.controller
    settings = setup.online_settings()
    if setup.model.box.q != 1:
        raise ConfigError("observer.theta_bounds", setup.model.box.to_list(),
                          "one scheduling parameter (the C observer has a scalar thetahat)")
    alphas = _alphas(settings.alpha, c.alpha_retries)
    probs = [OnlineProblem.from_model(setup.model, replace(settings, alpha=a)) for a in alphas]
    p0 = probs[0]
    sp = [_sparse(p) for p in probs]
    sizes = sp[0][2]
    names = p0.block_names()
    nb = len(sizes)
    offs = np.concatenate([[0], np.cumsum([s * s for s in sizes])[:-1]]).astype(int)
    n_ent = max(len(x[0][3]) for x in sp)
    n_col = max(len(x[0][1]) for x in sp)
    n_cptr = nb * (p0.n_vars + 1) + 1
    n_eptr = n_col + 1

    def pad(seq, n, fill=0):
        return list(seq) + [fill] * (n - len(seq))

    k_nom, lo, hi, A0, Ath, Bo, Co, Lo = setup.observer.kernel_args()
    vp, road = cfg.vehicle, cfg.road.nominal
    dt = cfg.simulation.dt_s
    substeps = int(round(c.T / dt))
    if not math.isclose(substeps * dt, c.T, rel_tol=1e-9):
        raise ConfigError("simulation.dt_s", dt, f"a divisor of controller.T = {c.T} s")
    defines = {
        "CAMT_N": p0.n, "CAMT_M": p0.m, "CAMT_NW": p0.nw, "CAMT_P": p0.p,
        "CAMT_NY": Co.shape[0], "CAMT_NV": p0.n_vars, "CAMT_NB": nb, "CAMT_NA": len(probs),
        "CAMT_SMAX": max(sizes), "CAMT_GLEN": int(sum(s * s for s in sizes)),
        "CAMT_NENT_MAX": n_ent, "CAMT_NCOL_MAX": n_col, "CAMT_V_COL": 1 + p0.nw,
        "CAMT_T_S": float(c.T), "CAMT_DT_S": float(dt), "CAMT_SUBSTEPS": substeps,
        "CAMT_GAIN_HOLD": int(bool(c.gain_hold)),
        "CAMT_TIE_BREAK": float(c.tie_break) if c.tie_break is not None else 0.0,
        "CAMT_VERIFY_REL_TOL": float(tol.verify_rel_tol),
        "CAMT_GAMMA_REL_TOL": GAMMA_REL_TOL, "CAMT_BARRIER_MU": BARRIER_MU,
        "CAMT_CENTRE_TOL2": CENTRE_TOL2, "CAMT_PATH_TOL2": PATH_TOL2,
        "CAMT_REF_MIN": float(lo / (2 * k_nom)), "CAMT_REF_MAX": float(hi / (2 * k_nom)),
        "CAMT_ACCEL_MAX": float(vp.g / vp.r_w),
    }
    v_block = [names.index(f"(17)_{l + 1}") for l in range(p0.p)]
    arrays = [
        ("int", "camt_bsize", (nb,), sizes),
        ("int", "camt_boff", (nb,), offs.tolist()),
        ("int", "camt_v_block", (p0.p,), v_block),
        ("double", "camt_alpha", (len(probs),), alphas),
        ("double", "camt_F0", (len(probs), defines["CAMT_GLEN"]), [x[1] for x in sp]),
        ("int", "camt_col_ptr", (len(probs), n_cptr), [x[0][0] for x in sp]),
        ("int", "camt_col_idx", (len(probs), n_col), [pad(x[0][1], n_col) for x in sp]),
        ("int", "camt_ent_ptr", (len(probs), n_eptr),
         [pad(x[0][2], n_eptr, x[0][2][-1]) for x in sp]),
        ("int", "camt_ent_row", (len(probs), n_ent), [pad(x[0][3], n_ent) for x in sp]),
        ("double", "camt_ent_val", (len(probs), n_ent), [pad(x[0][4], n_ent, 0.0) for x in sp]),
        ("double", "camt_Ab", (p0.p, p0.n, p0.n), p0.Ab),
        ("double", "camt_Bb", (p0.n, p0.m), p0.Bb),
        ("double", "camt_S", (p0.n,), p0.scaling.state),
        ("double", "camt_U", (p0.m,), p0.scaling.input),
        ("double", "camt_u_max", (p0.m,), np.broadcast_to(np.asarray(c.u_max, float), (p0.m,))),
        ("double", "camt_obs_A0", A0.shape, A0), ("double", "camt_obs_Ath", Ath.shape, Ath),
        ("double", "camt_obs_B", Bo.shape, Bo), ("double", "camt_obs_C", Co.shape, Co),
        ("double", "camt_obs_L", Lo.shape, Lo),
        ("double", "camt_xhat0", (p0.n,), np.asarray(cfg.initial.estimate, float)),
    ]
    scalars = {
        "camt_cost_scale": p0.scaling.cost_scale, "camt_obs_ka_nom": k_nom,
        "camt_obs_theta_lo": lo, "camt_obs_theta_hi": hi,
        "camt_ss_k_a": vp.k_a(road), "camt_ss_w": vp.w_load(road), "camt_ss_i": vp.i,
        "camt_ss_k_f": vp.k_f, "camt_ss_c_m": vp.c_m, "camt_ss_J_v": vp.J_v,
        "camt_ss_J_mg": vp.J_mg, "camt_ref0": float(cfg.reference.at(0.0)),
    }
    arrays += [("double", k, (), [v]) for k, v in scalars.items()]
    return ExportData(probs, defines, arrays)


def _fmt(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else "0.0"


def _c_init(values, ctype: str, shape: tuple) -> str:
    arr = np.asarray(values, dtype=float if ctype == "double" else np.int64)
    if shape == ():
        return _fmt(arr.reshape(-1)[0]) if ctype == "double" else str(int(arr.reshape(-1)[0]))
    arr = arr.reshape(shape)

    def rec(a):
        if a.ndim == 1:
            items = [(_fmt(x) if ctype == "double" else str(int(x))) for x in a]
            lines = [", ".join(items[i:i + 6]) for i in range(0, len(items), 6)]
            return "{" + ",\n ".join(lines) + "}"
        return "{" + ",\n".join(rec(x) for x in a) + "}"
    return rec(arr)


def data_sources(data: ExportData, scenario: str) -> tuple[str, str]:
    """Text of ``camt_data.h`` and ``camt_data.c``."""
    head = [f"/* camt_data.h -- generated by camt-mpc export for scenario {scenario!r}. */",
            "#ifndef CAMT_DATA_H", "#define CAMT_DATA_H", ""]
    for k, v in data.defines.items():
        head.append(f"#define {k} {_fmt(v) if isinstance(v, float) else v}")
    head.append("")
    body = [f"/* camt_data.c -- generated by camt-mpc export for scenario {scenario!r}:",
            " * the online problem data (LMI form per alpha, scaled), the observer (28) and",
            " * the steady state (5). Do not edit. */", '#include "camt_data.h"', ""]
    for ctype, name, shape, values in data.arrays:
        dims = "".join(f"[{d}]" for d in shape)
        head.append(f"extern const {ctype} {name}{dims};")
        body.append(f"const {ctype} {name}{dims} = {_c_init(values, ctype, shape)};")
        body.append("")
    head += ["", "#endif /* CAMT_DATA_H */", ""]
    return "\n".join(head), "\n".join(body)
