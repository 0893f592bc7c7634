"""Warm-start policies of the interior-point solver over a set of closed loops.

Runs the proposed controller (ipm, solving at every sample) on a set of closed loops that differ
in what makes a warm start hard, once per policy, and reports per loop the interior-point
iterations of the solved samples (mean, median, p90, max), the warm solves repeated cold, the
restarts, the fallback samples and the per-sample controller time:

* ``scenario1``, ``scenario2``: the shipped scenarios;
* ``umax10``: ``benchmarks/u_max10_qmin0.toml`` (the nominal alpha is infeasible at about 200
  samples, the alpha/2 and alpha/4 rungs solve near-infeasible problems);
* ``mc0``..``mc2``: campaign draws 0-2 of scenario 2 (``CampaignSpec(seed=7)``: plant and road
  mismatch, measurement noise up to 0.02 rad/s, so the data move at every sample);
* ``heavy-soft`` (m_v x 1.6, k_f x 0.5) and ``light-stiff`` (m_v x 0.7, k_f x 2, c_f x 1.5):
  other vehicles, i.e. other online problems;
* ``udds`` (``--udds``): the first 300 s of UDDS (30,000 samples, about 35 s per policy);
* ``--driveline``: loops with a quantised wheel-speed sensor (docs/driveline.md), where the
  estimate moves back and forth at every sample: ``tipin``, ``tipin-can``, ``tipin`` with a
  1024-count sensor and ``tipin`` with the heavy-soft vehicle.

Policies: ``current`` (the defaults: the blend chosen per solve, centred kappa, the nearest of
the last 8 solutions after a data jump), ``last`` (the same from the last solution only,
``warm_history = 1``, the policy before 2026-12-21) and ``fixed``
(``warm_adaptive = False``, ``warm_centred_kappa = False``: the fixed blend 0.9999 with kappa =
1, the warm start before the per-solve choice). Usage::

    python benchmarks/bench_warm_start.py [--udds] [--driveline] [--json] \
        [--gamma-star-rel-tol 1e-5] [--no-fixed]

``--gamma-star-rel-tol R[,R...]`` adds a policy ``g*=R`` per value (the defaults with
``Tolerances.gamma_star_rel_tol = R``); ``--no-fixed`` leaves out ``fixed``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from camt_mpc.serialize import versions
from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.study.campaign import CampaignSpec, draw

POLICIES = {
    "current": DEFAULT_TOLERANCES,
    "last": replace(DEFAULT_TOLERANCES, ipm=replace(DEFAULT_TOLERANCES.ipm, warm_history=1)),
    "fixed": replace(DEFAULT_TOLERANCES, ipm=replace(DEFAULT_TOLERANCES.ipm, warm_adaptive=False,
                                                     warm_centred_kappa=False)),
}


def cases(udds: bool, driveline: bool = False):
    """(name, ScenarioConfig) of the loops."""
    s1, s2 = load_scenario("scenario1"), load_scenario("scenario2")
    yield "scenario1", s1
    yield "scenario2", s2
    yield "umax10", load_scenario("benchmarks/u_max10_qmin0.toml")
    spec = CampaignSpec(base="scenario2", runs=3, seed=7)
    for k in range(3):
        yield f"mc{k}", draw(spec, s2, k)[0]
    v = s2.vehicle
    yield "heavy-soft", replace(s2, name="heavy-soft", plant=None,
                                vehicle=replace(v, m_v=1.6 * v.m_v, k_f=0.5 * v.k_f))
    yield "light-stiff", replace(s1, name="light-stiff", plant=None,
                                 vehicle=replace(v, m_v=0.7 * v.m_v, k_f=2.0 * v.k_f,
                                                 c_f=1.5 * v.c_f))
    if driveline:
        tip = load_scenario("tipin")
        yield "tipin", tip
        yield "tipin-can", load_scenario("tipin-can")
        yield "tipin-1024", replace(tip, name="tipin-1024", driveline=replace(
            tip.driveline, sensor_counts_per_rev=1024))
        yield "tipin-heavy", replace(tip, name="tipin-heavy", plant=None,
                                     vehicle=replace(v, m_v=1.6 * v.m_v, k_f=0.5 * v.k_f))
    if udds:
        cyc = load_scenario("udds")
        yield "udds", replace(cyc, simulation=replace(cyc.simulation, t_end_s=300.0))


def run(setup, tol) -> dict:
    """One closed loop with the policy ``tol``; the row of the table."""
    ctrl = setup.make_controller("proposed", "ipm", tol=tol)
    res = simulate(setup, ctrl)
    it = np.array([r.iterations for r in ctrl.records if r.branch == "solved"], dtype=float)
    ct = 1e3 * np.asarray(res.compute_times_s)
    return {"solved": int(it.size),
            "fallback": sum(r.branch == "fallback" for r in ctrl.records),
            "cold_retries": sum(a.solver.n_cold_retries for a in ctrl._attempts),
            "restarts": sum(a.solver.n_restarts for a in ctrl._attempts),
            "history_starts": sum(getattr(a.solver, "n_history_starts", 0)
                                  for a in ctrl._attempts),
            "it_mean": float(it.mean()), "it_median": float(np.median(it)),
            "it_p90": float(np.percentile(it, 90)), "it_max": float(it.max()),
            "compute_median_ms": float(np.median(ct)),
            "compute_p99_ms": float(np.percentile(ct, 99))}


def main() -> None:
    """Run every loop under every policy and print the table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--udds", action="store_true", help="add the first 300 s of UDDS")
    ap.add_argument("--driveline", action="store_true",
                    help="add the tip-in loops with a quantised sensor")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--gamma-star-rel-tol", default="", help="comma-separated extra policies")
    ap.add_argument("--no-fixed", action="store_true", help="leave out the fixed policy")
    args = ap.parse_args()
    policies = {p: t for p, t in POLICIES.items() if not (args.no_fixed and p == "fixed")}
    for r in filter(None, args.gamma_star_rel_tol.split(",")):
        policies[f"g*={r}"] = replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=float(r))
    out: dict = {"versions": versions(True), "loops": {}}
    for name, cfg in cases(args.udds, args.driveline):
        setup = build(cfg)
        out["loops"][name] = {p: run(setup, tol) for p, tol in policies.items()}
    if args.json:
        print(json.dumps(out))
        return
    print(f"{'loop':12} {'policy':9} {'solved':>6} {'fallb':>5} {'cold':>4} {'rest':>4} "
          f"{'hist':>4} {'it mean':>7} {'med':>4} {'p90':>4} {'max':>4} {'ms med':>7} "
          f"{'ms p99':>7}")
    for name, rows in out["loops"].items():
        for p, r in rows.items():
            print(f"{name:12} {p:9} {r['solved']:6d} {r['fallback']:5d} {r['cold_retries']:4d} "
                  f"{r['restarts']:4d} {r['history_starts']:4d} {r['it_mean']:7.2f} "
                  f"{r['it_median']:4.0f} "
                  f"{r['it_p90']:4.0f} {r['it_max']:4.0f} {r['compute_median_ms']:7.3f} "
                  f"{r['compute_p99_ms']:7.2f}")


if __name__ == "__main__":
    main()
