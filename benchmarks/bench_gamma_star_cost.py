"""CPU cost of the accuracy of gamma* (``Tolerances.gamma_star_rel_tol``) per sample, for
``proposed`` (numba) and ``proposed-c`` (the exported C), docs/deploy.md (issue 24 item 2).

The closed loops of scenario 1 and scenario 2 are run with each controller at each tolerance
(default ``1e-5,1e-6,1e-7``; 1e-7 is the default), the tolerances alternating within each of
``--repeats`` rounds so that the machine's load affects them alike. The controller call of
every sample (``control``: the ladder, minimum-gamma solve, tie-break, verification, gain) is
timed with the thread CPU clock (``time.thread_time``: the time the sample ran, not the time
it waited for a core). Printed per scenario, controller and tolerance: the median and p99 of
the per-sample CPU time (ms, pooled over the repeats), the mean CPU time per sample, the mean
interior-point iterations and tie-break Newton steps per sample, and the ratio of the mean and
median CPU time to those of the first tolerance. Usage::

    python benchmarks/bench_gamma_star_cost.py [--repeats 3] [--tols 1e-5,1e-6,1e-7] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from camt_mpc.serialize import versions
from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def _timed(ctrl) -> list[float]:
    """Wrap ``ctrl.control`` with the thread CPU clock; returns the list it appends to (s)."""
    times: list[float] = []
    fn = ctrl.control

    def control(*a, **k):
        t0 = time.thread_time()
        try:
            return fn(*a, **k)
        finally:
            times.append(time.thread_time() - t0)
    ctrl.control = control
    return times


def run(setup, kind: str, rel_tol: float) -> dict:
    """One closed loop; per-sample controller CPU times (ms) and iteration counts."""
    ctrl = setup.make_controller(kind, tol=replace(DEFAULT_TOLERANCES,
                                                   gamma_star_rel_tol=rel_tol))
    times = _timed(ctrl)
    simulate(setup, ctrl)
    return {"cpu_ms": 1e3 * np.asarray(times),
            "ipm": float(np.mean([r.iterations for r in ctrl.records])),
            "newton": float(np.mean([r.tie_break_iterations for r in ctrl.records]))}


def main() -> None:
    """Run the loops and print the table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--tols", default="1e-5,1e-6,1e-7")
    ap.add_argument("--scenarios", default="scenario1,scenario2")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    tols = [float(t) for t in a.tols.split(",")]
    out: dict = {"repeats": a.repeats, "versions": versions(True), "rows": []}
    for name in a.scenarios.split(","):
        setup = build(load_scenario(name))
        for kind in ("proposed", "proposed-c"):
            for r in tols:                      # warm-up: numba cache load, gcc build
                run(setup, kind, r)
            runs: dict[float, list[dict]] = {r: [] for r in tols}
            for _ in range(a.repeats):
                for r in tols:
                    runs[r].append(run(setup, kind, r))
            base = None
            for r in tols:
                ct = np.concatenate([x["cpu_ms"] for x in runs[r]])
                row = {"scenario": name, "controller": kind, "gamma_star_rel_tol": r,
                       "cpu_median_ms": float(np.median(ct)),
                       "cpu_p99_ms": float(np.percentile(ct, 99)),
                       "cpu_mean_ms": float(np.mean(ct)),
                       "ipm_iterations_mean": runs[r][0]["ipm"],
                       "newton_iterations_mean": runs[r][0]["newton"]}
                base = base or row
                row["mean_ratio"] = row["cpu_mean_ms"] / base["cpu_mean_ms"]
                row["median_ratio"] = row["cpu_median_ms"] / base["cpu_median_ms"]
                out["rows"].append(row)
    if a.json:
        print(json.dumps(out))
        return
    print(f"controller CPU time per sample (thread clock), {a.repeats} alternating repeats")
    print(f"{'scenario':10} {'controller':11} {'g* tol':>7} {'median':>7} {'p99':>7} "
          f"{'mean':>7} {'ipm it':>7} {'newton':>7} {'mean/1st':>8} {'med/1st':>8}")
    for w in out["rows"]:
        print(f"{w['scenario']:10} {w['controller']:11} {w['gamma_star_rel_tol']:7.0e} "
              f"{w['cpu_median_ms']:7.3f} {w['cpu_p99_ms']:7.3f} {w['cpu_mean_ms']:7.3f} "
              f"{w['ipm_iterations_mean']:7.2f} {w['newton_iterations_mean']:7.2f} "
              f"{w['mean_ratio']:8.3f} {w['median_ratio']:8.3f}")


if __name__ == "__main__":
    main()
