"""The acceptance check of the per-sample MPC: the tailored path and the reference path in the
closed loop give the same gain at every solved sample.

Runs a scenario (scenario 1 by default, 5 s) with the proposed controller twice, with
``--solver ipm`` (IPM + numba Newton centre) and with ``--solver reference`` (CVXPY + Clarabel
for both stages; slow: about 0.5 s per sample), and prints the largest relative difference of
the applied gains ``max_k ||F_ipm(k) - F_ref(k)||_inf / ||F_ref(k)||_inf`` over the samples
both solved, the largest ``gamma / gamma_min`` of each path, the tie-break outcomes and the
largest relative difference of the trajectories. Usage::

    python benchmarks/compare_solver_paths.py [--scenario scenario1] [--t-end T] [--json]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from dataclasses import replace

import numpy as np

from camt_mpc.serialize import versions
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def main() -> None:
    """Run both paths and print the comparison (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenario1")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = load_scenario(args.scenario)
    if args.t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=args.t_end))
    setup = build(cfg)
    runs = {s: simulate(setup, "proposed", solver=s) for s in ("ipm", "reference")}
    ra, rb = runs["ipm"].mpc_records, runs["reference"].mpc_records
    both = [(a, b) for a, b in zip(ra, rb, strict=True)
            if a.branch == "solved" and b.branch == "solved"]
    rel = [float(np.max(np.abs(np.subtract(a.F, b.F))) / max(np.max(np.abs(b.F)), 1e-300))
           for a, b in both]
    traj = {k: float(np.max(np.abs(runs["ipm"].data[k] - runs["reference"].data[k]))
                     / max(np.max(np.abs(runs["reference"].data[k])), 1e-300))
            for k in ("omega_m", "omega_w", "phi")}
    out = {
        "scenario": cfg.name, "t_end_s": cfg.simulation.t_end_s, "samples": len(ra),
        "solved_by_both": len(both), "max_rel_gain_difference": max(rel) if rel else None,
        "max_gamma_over_gamma_min": {
            s: max((x.gamma / x.gamma_min for x in r.mpc_records if x.branch == "solved"),
                   default=None) for s, r in runs.items()},
        "tie_break": {s: dict(Counter(x.tie_break for x in r.mpc_records if x.branch == "solved"))
                      for s, r in runs.items()},
        "max_rel_trajectory_difference": traj, "versions": versions(True)}
    if args.json:
        print(json.dumps(out))
        return
    print(f"{out['scenario']}, {out['t_end_s']} s: {out['solved_by_both']} of {out['samples']} "
          f"samples solved by both paths")
    print(f"max |F_ipm - F_ref| / |F_ref| = {out['max_rel_gain_difference']:.2e}")
    print("max gamma / gamma_min: " + ", ".join(
        f"{s} {v:.6f}" for s, v in out["max_gamma_over_gamma_min"].items()))
    print("tie-break outcomes: " + "; ".join(f"{s} {v}" for s, v in out["tie_break"].items()))
    print("max relative trajectory difference: " + ", ".join(
        f"{k} {v:.1e}" for k, v in traj.items()))


if __name__ == "__main__":
    main()
