"""Conditioning of the tie-break's Newton system at one sample of a closed loop (docs/deploy.md).

Replays :func:`camt_mpc.online.tiebreak._centre_kernel` in Python (its jitted pieces) at the
``--call``-th call of :meth:`AnalyticCentre.solve` and prints per Newton iteration: the phase
(feasible or infeasible start), whether the (damped, in the infeasible phase) system factors,
and the extreme eigenvalues and condition numbers of H and of its Jacobi scaling
``D^-1/2 H D^-1/2`` (numpy's eigvalsh). Usage::

    python benchmarks/tiebreak_conditioning.py scenario2 --t-end 3 --vehicle r_w=0.3,i_g=3.2
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np
from tiebreak_starts import kernel_workspace  # the same work arrays as that replay

import camt_mpc.online.tiebreak as tb
from camt_mpc.online.solvers.ipm.linalg import chol, cholsolve
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def _replay(ac, H0, z0, max_iter):
    (N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, S, dS, Wall, Mall, Uall, P, Ft, Hb, A, L,
     R, T1, H, LH, a, dz) = kernel_workspace(ac)
    z = z0.copy()
    feas = tb._initial_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A, T1, L)
    for it in range(max_iter):
        tb._inverse_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, feas, Wall, Mall,
                           Uall, A, L, R, T1)
        tb._newton_system(N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, Wall, Mall, Uall, P,
                          Ft, Hb, H, a)
        e = np.linalg.eigvalsh(H)
        d = np.sqrt(np.diag(H))
        es = np.linalg.eigvalsh(H / np.outer(d, d))
        ok = chol(H, LH, N)
        if not ok and not feas:
            H[np.diag_indices(N)] += tb.INFEASIBLE_DAMPING * np.diag(H)
            ok = chol(H, LH, N)
        print(f"  it {it:2d} {'feasible  ' if feas else 'infeasible'} factors {ok!s:5} "
              f"cond(H) {e[-1] / abs(e[0]):.2e}  scaled eig [{es[0]:.2e}, {es[-1]:.2e}] "
              f"cond {es[-1] / abs(es[0]):.2e}")
        if not ok:
            return 2, it
        dz[:] = a
        cholsolve(LH, dz, N)
        lam = math.sqrt(max(float(a @ dz), 0.0))
        if feas and lam <= ac.newton_tol:
            return 0, it
        tb._slack_step(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, dz, S, dS, A)
        t = 1.0 / (1.0 + lam) if feas and lam > 0.25 else 1.0
        for _ in range(60):
            if tb._slacks_pd(S, dS, t, o2, bsz, A, L):
                break
            t *= 0.5
        z += t * dz
        if feas or t == 1.0:
            feas = True
            tb._set_slacks_to_blocks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A)
        else:
            S += t * dS
    return 1, max_iter


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--vehicle", default="")
    ap.add_argument("--call", type=int, default=8, help="which solve call (1-based; warm-up "
                    "calls of the three alpha rungs included)")
    a = ap.parse_args()
    cfg = load_scenario(a.scenario)
    if a.t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=a.t_end))
    if a.vehicle:
        kw = {k: float(v) for k, v in (p.split("=") for p in a.vehicle.split(","))}
        cfg = replace(cfg, vehicle=replace(cfg.vehicle, **kw))
    setup = build(cfg)
    calls = [0]
    orig = tb.AnalyticCentre.solve

    def solve(self, xs, Fs_prev, z_star, hint=None):
        calls[0] += 1
        if calls[0] == a.call:
            warm = next((w for w in (self._prev, hint, self.home) if w is not None), None)
            H0 = self._h0(xs, Fs_prev, (1.0 + self.rel_gap) * float(z_star[-2]))
            starts = [("star", z_star, tb.MAX_NEWTON)]
            if warm is not None:
                starts = [("warm", warm, tb.WARM_NEWTON),
                          ("blend", tb.BLEND * warm + (1 - tb.BLEND) * z_star, tb.MAX_NEWTON),
                          *starts]
            for kind, z0, cap in starts:
                print(kind)
                code, it = _replay(self, H0, np.array(z0, dtype=float), cap)
                print(f"{kind}: code {code} after {it} iterations")
                if code == 0:
                    break
        return orig(self, xs, Fs_prev, z_star, hint)

    tb.AnalyticCentre.solve = solve
    simulate(setup, setup.make_controller("proposed"))


if __name__ == "__main__":
    main()
