"""Sensitivity of the applied centre's torque to gamma* (docs/deploy.md, issue 24 item 2).

In the closed loop of a scenario with ``proposed``, at every sample where the centre was
applied, the analytic centre is recomputed (Newton to ``--newton-tol`` from the applied centre)
at the level ``(1 + delta) gamma*`` and at ``(1 + delta) gamma* (1 + eps)``; printed: the
median and largest ratio ``|du| / max(|u|, 1e-3 u_max) / eps`` of the unsaturated torque
``u = F x`` (F = Y Q^-1 of each centre), i.e. how much a relative error eps of gamma* moves
the torque relatively. Usage::

    python benchmarks/centre_sensitivity.py scenario2 --t-end 3 --vehicle k_f=4500,c_f=60
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import camt_mpc.online.tiebreak as tb
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--vehicle", default="")
    ap.add_argument("--eps", type=float, default=1e-6)
    ap.add_argument("--newton-tol", type=float, default=1e-11)
    a = ap.parse_args()
    cfg = load_scenario(a.scenario)
    if a.t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=a.t_end))
    if a.vehicle:
        kw = {k: float(v) for k, v in (p.split("=") for p in a.vehicle.split(","))}
        cfg = replace(cfg, vehicle=replace(cfg.vehicle, **kw))
    setup = build(cfg)
    floor = 1e-3 * cfg.controller.u_max
    ratios: list[float] = []
    orig = tb.AnalyticCentre.solve

    def solve(self, xs, Fs_prev, z_star, hint=None):
        sol = orig(self, xs, Fs_prev, z_star, hint)
        if sol.solved:
            us = []
            for f in (1.0, 1.0 + a.eps):
                H0 = self._h0(np.asarray(xs, float), np.asarray(Fs_prev, float),
                              (1.0 + self.rel_gap) * float(z_star[-2]) * f)
                out = np.zeros(self._N)
                code, _, _ = tb._centre_kernel(
                    self._N, self._bsz, self._o2, self._kptr, self._kvar, self._eptr,
                    self._er, self._ec, self._ev, self._dense, H0, sol.z.copy(), 50,
                    a.newton_tol, out)
                if code not in (0, 4):
                    return sol
                Q, Y = self.prob.unpack(out)[:2]
                us_ = np.ravel(Y @ np.linalg.solve(Q, np.asarray(xs, float)))[0]
                us.append(float(self.prob.scaling.input[0] * us_))   # N m
            ratios.append(abs(us[1] - us[0]) / max(abs(us[0]), floor) / a.eps)
        return sol

    tb.AnalyticCentre.solve = solve
    simulate(setup, setup.make_controller("proposed"))
    r = np.array(ratios)
    print(f"{a.scenario} {a.vehicle}: {len(r)} centres, relative torque change per relative "
          f"gamma* change: median {np.median(r):.2f}, p99 {np.quantile(r, 0.99):.2f}, "
          f"max {r.max():.2f}")


if __name__ == "__main__":
    main()
