"""Measure the per-iteration cost model of the proposed controller's online computation once,
on a quiet machine (issue 20, item 3), and optionally store it for claim S1-8.

The sample's thread CPU time is fitted (non-negative least squares) as

    t = c_attempt * attempts + c_ipm * (interior-point iterations of all attempts)
        + c_tb * (tie-break Newton iterations)

over every solved sample of scenarios 1 and 2 (repeated ``--repeats`` times, the minimum CPU
time per sample kept, which removes the interference a quiet machine still has), then the
coefficients are multiplied by the largest ratio measured / fitted over the samples (so the
model bounds every measured sample of the benchmark). Claim S1-8 evaluates the model on the
iteration counts of the runs: the verdict depends on the counts, not on the machine's load.

    python benchmarks/bench_compute_cost.py                 # print the fit
    python benchmarks/bench_compute_cost.py --write         # also store it (quiet machine!)
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.study.compute_cost import CostModel, fit_cost_model, write_cost_model


def collect(repeats: int) -> list[dict]:
    rows: dict[tuple[str, int], dict] = {}
    for _ in range(repeats):
        for name in ("scenario1", "scenario2"):
            res = simulate(build(load_scenario(name)), "proposed")
            for r in res.mpc_records:
                if r.attempts == 0:
                    continue
                key = (name, r.k)
                row = {"attempts": r.attempts, "ipm": r.ipm_iterations_total,
                       "tb": r.tie_break_iterations, "cpu_ms": r.cpu_time_ms,
                       "wall_ms": r.solve_time_ms}
                old = rows.get(key)
                if old is None or row["cpu_ms"] < old["cpu_ms"]:
                    rows[key] = row
    return list(rows.values())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--write", action="store_true", help="store the model for claim S1-8")
    args = ap.parse_args(argv)
    rows = collect(args.repeats)
    model: CostModel = fit_cost_model(rows, command="python benchmarks/bench_compute_cost.py "
                                      f"--repeats {args.repeats} --write")
    pred = np.array([model.predict_ms(r["attempts"], r["ipm"], r["tb"]) for r in rows])
    cpu = np.array([r["cpu_ms"] for r in rows])
    print(f"{len(rows)} samples, load average {os.getloadavg()[0]:.2f}")
    print(f"c_attempt = {model.c_attempt_ms * 1e3:.2f} us, c_ipm = {model.c_ipm_ms * 1e3:.2f} us"
          f" per iteration, c_tb = {model.c_tb_ms * 1e3:.2f} us per iteration "
          f"(bound factor {model.bound_factor:.3f} included)")
    print(f"measured CPU ms: median {np.median(cpu):.3f}, max {cpu.max():.3f}; "
          f"model: median {np.median(pred):.3f}, max {pred.max():.3f}")
    if args.write:
        path = write_cost_model(model)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
