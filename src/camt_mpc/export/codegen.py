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

from camt_mpc.export.ipm_data import ipm_export
from camt_mpc.online.problem import OnlineProblem
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances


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
    sizes = [f.shape[0] for f in p0.lmi_form(np.zeros(p0.n), np.zeros((p0.m, p0.n)))[0]]
    k_nom, lo, hi, A0, Ath, Bo, Co, Lo = setup.observer.kernel_args()
    vp, road = cfg.vehicle, cfg.road.nominal
    dt = cfg.simulation.dt_s
    substeps = int(round(c.T / dt))
    if not math.isclose(substeps * dt, c.T, rel_tol=1e-9):
        raise ConfigError("simulation.dt_s", dt, f"a divisor of controller.T = {c.T} s")
    defines = {
        "CAMT_N": p0.n, "CAMT_M": p0.m, "CAMT_NW": p0.nw, "CAMT_P": p0.p,
        "CAMT_NY": Co.shape[0], "CAMT_NV": p0.n_vars, "CAMT_NA": len(probs),
        "CAMT_SMAX": max(sizes),
        "CAMT_T_S": float(c.T), "CAMT_DT_S": float(dt), "CAMT_SUBSTEPS": substeps,
        "CAMT_GAIN_HOLD": int(bool(c.gain_hold)),
        "CAMT_TIE_BREAK": float(c.tie_break) if c.tie_break is not None else 0.0,
        "CAMT_VERIFY_REL_TOL": float(tol.verify_rel_tol),
        "CAMT_REF_MIN": float(lo / (2 * k_nom)), "CAMT_REF_MAX": float(hi / (2 * k_nom)),
        "CAMT_ACCEL_MAX": float(vp.g / vp.r_w),
    }
    arrays = [
        ("double", "camt_alpha", (len(probs),), alphas),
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
    ipm_defines, ipm_arrays = ipm_export(probs, tol, c.tie_break)
    defines.update(ipm_defines)
    arrays += ipm_arrays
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
