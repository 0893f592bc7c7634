"""Per-sample cost of the online MPC in the closed loop, and where it goes.

Runs scenario 1 and scenario 2 with the proposed controller (ipm, solving at every sample, the
tie-break on) under four policies, alternating them on the same setup:

* ``current`` -- the defaults: gamma* to ``Tolerances.gamma_star_rel_tol`` (1e-7), the
  tie-break's Newton method to ``Tolerances.newton_tol`` (1e-7), the warm start's blend chosen
  per solve with a centred kappa (``IPMSettings.warm_adaptive``, ``warm_centred_kappa``);
* ``fixed``   -- the same with the fixed blend ``warm_weight`` and kappa = 1 (the warm start
  before the per-solve choice);
* ``g*=1e-5`` -- the defaults with gamma* to 1e-5 (the default before issue 24: the
  termination flips of the C and numba then moved the torque by up to 3.5e-6);
* ``tight``   -- gamma* to the solver's own tolerances (``gamma_star_rel_tol = 1e-6``, the
  solver's ``gap_tol``) and Newton to 1e-9: the accuracy before these two settings existed.

For each it prints the median / p90 / p99 of the per-sample controller time (the whole call:
solve, tie-break, verification and bookkeeping, ``compute_time_ms`` of metrics.json), the mean
interior-point and Newton iterations, the closed-loop ``wall_time_s``, and the largest relative
difference of the applied gains between the two policies. The split of the current policy's
time into minimum-gamma solve, tie-break, verification and the rest is measured by wrapping
those calls. Usage::

    python benchmarks/bench_per_sample.py [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace

import numpy as np

from camt_mpc.serialize import versions
from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

POLICIES = {
    "current": DEFAULT_TOLERANCES,
    "fixed": replace(DEFAULT_TOLERANCES, ipm=replace(DEFAULT_TOLERANCES.ipm, warm_adaptive=False,
                                                     warm_centred_kappa=False)),
    "g*=1e-5": replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=1e-5),
    "tight": replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=1e-6, newton_tol=1e-9),
}


def _wrap_times(ctrl) -> dict[str, float]:
    """Wrap the solve, tie-break and verification calls of every rung; returns the totals (s)."""
    acc = {"minimum": 0.0, "tie-break": 0.0, "verify": 0.0}

    def timed(obj, name, key):
        fn = getattr(obj, name)

        def call(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                acc[key] += time.perf_counter() - t0
        setattr(obj, name, call)

    for att in ctrl._attempts:
        timed(att.solver, "solve", "minimum")
        if att.centre is not None:
            timed(att.centre, "solve", "tie-break")
        timed(att.verifier, "check", "verify")
    return acc


def _run(setup, tol, split: bool) -> dict:
    ctrl = setup.make_controller("proposed", "ipm", tol=tol)
    acc = _wrap_times(ctrl) if split else None
    res = simulate(setup, ctrl)
    ct = 1e3 * np.asarray(res.compute_times_s)
    solved = [r for r in ctrl.records if r.branch == "solved"]
    out = {"compute_ms": ct, "wall_time_s": res.info["wall_time_s"],
           "ipm_iterations": float(np.mean([r.iterations for r in solved])),
           "newton_iterations": float(np.mean([r.tie_break_iterations for r in solved])),
           "F": np.array([r.F for r in ctrl.records]),
           "fallbacks": sum(r.branch == "fallback" for r in ctrl.records)}
    if acc is not None:
        n = len(ct)
        parts = {k: 1e3 * v / n for k, v in acc.items()}
        parts["rest"] = float(ct.mean()) - sum(parts.values())
        out["split_mean_ms"] = parts
    return out


def main() -> None:
    """Run the benchmark and print a table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out: dict = {"repeats": args.repeats, "versions": versions(True), "scenarios": {}}
    cfg1 = load_scenario("scenario1")
    short = build(replace(cfg1, simulation=replace(cfg1.simulation, t_end_s=0.05)))
    for tol in POLICIES.values():         # warm up: numba compile/cache load
        _run(short, tol, False)
    for name in ("scenario1", "scenario2"):
        setup = build(load_scenario(name))
        runs: dict[str, list[dict]] = {p: [] for p in POLICIES}
        for _ in range(args.repeats):
            for p, tol in POLICIES.items():
                runs[p].append(_run(setup, tol, split=(p == "current")))
        sc: dict = {}
        for p, rs in runs.items():
            ct = np.concatenate([r["compute_ms"] for r in rs])
            sc[p] = {"compute_median_ms": float(np.median(ct)),
                     "compute_p90_ms": float(np.percentile(ct, 90)),
                     "compute_p99_ms": float(np.percentile(ct, 99)),
                     "wall_time_s_median": statistics.median(r["wall_time_s"] for r in rs),
                     "ipm_iterations_mean": rs[0]["ipm_iterations"],
                     "newton_iterations_mean": rs[0]["newton_iterations"],
                     "fallbacks": rs[0]["fallbacks"]}
        split = [r["split_mean_ms"] for r in runs["current"]]
        sc["current"]["split_mean_ms"] = {k: statistics.median(s[k] for s in split)
                                          for k in split[0]}
        Fa = runs["current"][0]["F"]
        for p in POLICIES:
            if p == "current":
                continue
            Fb = runs[p][0]["F"]
            rel = np.linalg.norm(Fa - Fb, axis=1) / np.maximum(np.linalg.norm(Fb, axis=1),
                                                               1e-300)
            sc[p]["max_rel_gain_difference"] = float(rel.max())
            sc[p]["ratio_median_over_current"] = (sc[p]["compute_median_ms"]
                                                  / sc["current"]["compute_median_ms"])
        out["scenarios"][name] = sc
    if args.json:
        print(json.dumps(out))
        return
    print(f"per-sample controller time (ms), {args.repeats} alternating repeats per policy")
    print(f"{'scenario':10} {'policy':8} {'median':>7} {'p90':>7} {'p99':>7} {'wall s':>7} "
          f"{'ipm it':>7} {'newton it':>9}")
    for name, sc in out["scenarios"].items():
        for p in POLICIES:
            d = sc[p]
            print(f"{name:10} {p:8} {d['compute_median_ms']:7.3f} {d['compute_p90_ms']:7.3f} "
                  f"{d['compute_p99_ms']:7.3f} {d['wall_time_s_median']:7.3f} "
                  f"{d['ipm_iterations_mean']:7.2f} {d['newton_iterations_mean']:9.2f}")
        s = sc["current"]["split_mean_ms"]
        print(f"{'':10} current split (mean ms): " + ", ".join(f"{k} {v:.3f}"
                                                              for k, v in s.items()))
        for p in POLICIES:
            if p != "current":
                d = sc[p]
                print(f"{'':10} {p}/current median ratio {d['ratio_median_over_current']:.2f}; "
                      f"max relative gain difference {d['max_rel_gain_difference']:.1e}")


if __name__ == "__main__":
    main()
