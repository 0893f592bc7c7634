"""Can the offline certificate reach a relative margin of 1e-6 in the design's scaled coordinates
(issue 20, item 2)? For a grid of norm caps N and gamma levels: maximise s subject to
``-N I <= (39) <= -s I`` at every vertex pair, ``X1, X11, X22 >= x_min I``, with the design's L
fixed or L re-solved (Z free). A point with ``s > 0`` certifies (41) with ratio >= s / N; ``s <= 0``
at cap N means every certified point has ``||(41)|| > N``, so its ratio is below ``gamma^2 / N``
(the ``-gamma^2 I`` block caps the margin). Every point with ``s > 0`` is re-checked in numpy
(:func:`camt_mpc.design.margin.block_margins`).

    python benchmarks/margin_norm_cap.py              # paper box [-0.58, 0.58]
"""

from __future__ import annotations

import argparse

import cvxpy as cp
import numpy as np

from camt_mpc.design import theorem2
from camt_mpc.design.certificate import ScaledModel
from camt_mpc.design.lmi39 import (
    SOLVED_STATUSES,
    extract_point,
    lmi39,
    lmi_variables,
    make_design,
    size39,
    solve_clarabel,
    x_bounds,
)
from camt_mpc.design.margin import block_margins
from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
from camt_mpc.model.params import VehicleParams
from camt_mpc.settings import DEFAULT_TOLERANCES


def capped_margin(model, sc, Ls, gamma, N, x_min, tol=DEFAULT_TOLERANCES):
    """(status, s, design or None) of ``max s: -N I <= (39) <= -s I`` (module docstring)."""
    v = lmi_variables(sc, Ls, gamma)
    s = cp.Variable(name="s")
    K = size39(sc)
    cons = x_bounds(v, x_min, None)
    for i in range(sc.p):
        for j in range(sc.p):
            W = lmi39(sc, v, i, j)
            cons += [W << -s * np.eye(K), W >> -N * np.eye(K)]
    status = solve_clarabel(cp.Problem(cp.Maximize(s), cons), tol)
    if status not in SOLVED_STATUSES:
        return status, float("nan"), None
    Lo, Fs, X1s, X2s, g = extract_point(sc, v, Ls)
    des = make_design(model, sc, status, Lo, Fs, X1s, X2s, g, tol, "norm_cap", 0.0)
    return status, float(s.value), des


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--theta", type=float, default=0.58, help="box [-theta, theta]")
    args = ap.parse_args(argv)
    model = PolytopicErrorModel.from_vehicle(VehicleParams(),
                                             ParameterBox(-args.theta, args.theta))
    d = theorem2(model, refine_gain=1.1)
    sc = ScaledModel.build(model, d.state_scale)
    Ls_design = sc.L_scaled(np.asarray(d.L))
    print(f"gamma* (refined design) = {d.gamma:.6g}; gamma^2 = {d.gamma ** 2:.3g}")
    print("L         gamma/gamma*  N       status    s          s/N        numpy min ratio")
    for label, Ls, x_min in (("design", Ls_design, 1e-3), ("re-solved", None, 1e-6)):
        for f in (1.01, 1.1, 2.0, 10.0):
            for N in (10.0, 100.0, 1000.0):
                st, s, des = capped_margin(model, sc, Ls, f * d.gamma, N, x_min)
                ratio = "-"
                if des is not None and s > 0:
                    ratio = (f"{min(block_margins(des).values()):.2e}" if des.certified
                             else "not certified")
                print(f"{label:9s} {f:12.2f}  {N:6g}  {st:8s}  {s:10.3e} {s / N:10.2e} {ratio}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
