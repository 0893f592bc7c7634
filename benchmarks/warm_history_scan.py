"""Why a quantised measurement costs interior-point iterations, and what the warm start from
the nearest kept solution (``IPMSettings.warm_history``, docs/solver.md section 2) recovers.

For a scenario with a ``[driveline]`` (default ``tipin-can``) and the same scenario without it
(the ideal loop), the proposed controller runs once with the default settings. Reported:

* the motion of the scaled estimate per sample (median ``|xs|`` and ``|xs(k) - xs(k-1)|``) and
  the relative change of the LMI data ``d`` that the blend rule reads, with the share of
  samples at or above ``warm_jump_rel`` (a "jump");
* a replay of the recorded problem sequence (``problem_log``) from the previous sample's
  solution with each fixed blend omega, and the best blend per sample (an oracle);
* the closed loop with ``warm_history = 1`` (the last solution only) against the default:
  interior-point and tie-break iterations per sample, older starts taken, the largest torque
  difference.

Usage::

    python benchmarks/warm_history_scan.py [SCENARIO] [--json]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from camt_mpc.online.solvers.ipm.solver import InteriorPointSolver
from camt_mpc.serialize import versions
from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.sim.driveline_config import DrivelineConfig

OMEGAS = (0.9, 0.99, 0.999, 0.9999, 1.0 - 1e-7)
LAST_ONLY = replace(DEFAULT_TOLERANCES, ipm=replace(DEFAULT_TOLERANCES.ipm, warm_history=1))


def _replay(slv: InteriorPointSolver, log) -> dict:
    """Mean iterations over the recorded sequence for each fixed blend (each sample from the
    previous sample's solution of the last-solution policy) and the best per sample."""
    orig = slv.warm_weight_for
    force: list[float | None] = [None]

    def fixed(H0, start=None):
        return (force[0], "standard") if force[0] is not None else orig(H0, start)

    slv.warm_weight_for = fixed
    slv.reset()
    rows = []
    for xs, Fs in log:
        prev = slv._prev
        its = []
        for om in OMEGAS:
            if prev is None:
                break
            slv._prev, slv._history, force[0] = prev, [prev], om
            sol = slv.solve(xs, Fs)
            its.append(sol.iterations if sol.solved else 99)
        slv._prev, slv._history, force[0] = prev, [] if prev is None else [prev], None
        sol = slv.solve(xs, Fs)
        if its:
            rows.append([sol.iterations, *its])
    slv.warm_weight_for = orig
    R = np.array(rows, dtype=float)
    return {"policy": float(R[:, 0].mean()),
            "fixed": {str(om): float(v) for om, v in zip(OMEGAS, R[:, 1:].mean(0), strict=True)},
            "best_per_sample": float(R[:, 1:].min(1).mean())}


def _loop(setup, tol) -> tuple:
    c = setup.make_controller("proposed", None, tol=tol)
    simulate(setup, c)
    return c, np.array([r.u for r in c.records])


def study(cfg) -> dict:
    """The rows of one scenario (see the module docstring)."""
    setup = build(cfg)
    c, u = _loop(setup, DEFAULT_TOLERANCES)
    c1, u1 = _loop(setup, LAST_ONLY)
    log = c1.problem_log
    X = np.array([p[0] for p in log])
    slv = c1._attempts[0].solver
    H = np.array([slv._h0(x, f) for x, f in log])
    d = np.linalg.norm(np.diff(H, axis=0), axis=1) / np.maximum(
        1.0, np.linalg.norm(H[1:], axis=1))
    out = {"xs_median": float(np.median(np.linalg.norm(X, axis=1))),
           "dxs_median": float(np.median(np.linalg.norm(np.diff(X, axis=0), axis=1))),
           "d_median": float(np.median(d)),
           "jump_share": float(np.mean(d >= DEFAULT_TOLERANCES.ipm.warm_jump_rel)),
           "replay": _replay(slv, log)}
    for name, ctrl in (("last", c1), ("history", c)):
        out[name] = {"ipm_per_sample": float(np.mean([r.ipm_iterations_total
                                                       for r in ctrl.records])),
                     "tie_break_per_sample": float(np.mean([r.tie_break_iterations
                                                             for r in ctrl.records])),
                     "history_starts": sum(a.solver.n_history_starts for a in ctrl._attempts),
                     "solved": sum(r.branch == "solved" for r in ctrl.records)}
    out["max_abs_du_Nm"] = float(np.max(np.abs(u - u1)))
    return out


def main() -> None:
    """Run both loops of the scenario and print the rows (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="tipin-can")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    full = load_scenario(args.scenario)
    out = {"versions": versions(True), "scenario": args.scenario,
           "ideal": study(replace(full, driveline=DrivelineConfig())),
           "driveline": study(full)}
    if args.json:
        print(json.dumps(out, indent=1))
        return
    for name in ("ideal", "driveline"):
        r = out[name]
        print(f"{name}: |xs| median {r['xs_median']:.3f}, |dxs| median {r['dxs_median']:.4f}, "
              f"data change d median {r['d_median']:.4f}, jumps {100 * r['jump_share']:.0f} %")
        rp = r["replay"]
        print(f"  replay, mean iterations: policy {rp['policy']:.2f}, "
              + ", ".join(f"omega {k} {v:.2f}" for k, v in rp["fixed"].items())
              + f", best per sample {rp['best_per_sample']:.2f}")
        for pol in ("last", "history"):
            p = r[pol]
            print(f"  closed loop, {pol:7s}: IPM {p['ipm_per_sample']:.2f} + tie-break "
                  f"{p['tie_break_per_sample']:.2f} iterations per sample, older starts "
                  f"{p['history_starts']}, solved {p['solved']}")
        print(f"  largest torque difference {r['max_abs_du_Nm']:.2e} N m")


if __name__ == "__main__":
    main()
