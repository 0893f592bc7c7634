"""Shift campaign throughput: N shift runs (pairs of a draw and a controller) on J workers.

    PYTHONPATH=src python benchmarks/bench_shift_campaign.py [--runs 50] [--jobs 2]
        [--base upshift-lash] [--can-delay-ms LO HI] [--no-guard] [--out DIR]

``--runs`` draws on the base (default ``upshift-lash``: mass, grade, shift speed, demand and the
driveline's lash, motor lag and rate limit drawn, docs/shift.md section 18),
each run by proposed-shift and conventional-shift (2 x runs shift runs), into a
fresh temporary folder (the resumable store of the campaign); ``--no-guard`` runs the base with
``transmission.engage_guard = false`` (the engage check of docs/shift.md section 5, for the
comparison of section 20; the same seed gives the same draws). Prints the wall time, the
per-controller mean wall time of one run, the 1-minute load average before and after (the
machine is shared), the extrapolation to 1,000 shift runs at the measured mix, and the CPU time
of every pair in its worker (set-up included): their sum over ``--jobs`` is the wall time on
that many otherwise idle cores.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

from camt_mpc.study.shift_campaign import (
    ShiftCampaignSpec,
    format_shift_summary,
    run_shift_campaign,
    summarise_shifts,
)
from camt_mpc.study.shift_campaign_dims import format_by_dimension, summarise_by_dimension


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=50)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="keep the campaign folder here (fresh)")
    p.add_argument("--base", default="upshift-lash", help="base shift scenario")
    p.add_argument("--can-delay-ms", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="range of the drawn CAN delay (default the spec's, 0-10 ms)")
    p.add_argument("--no-guard", action="store_true",
                   help="without the engagement guard (docs/shift.md section 20)")
    a = p.parse_args()
    extra = {} if a.can_delay_ms is None else {"can_delay_s": tuple(v / 1e3 for v in
                                                                      a.can_delay_ms)}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        base = a.base
        if a.no_guard:      # a scenario on the base with the guard off
            base = os.path.join(tmp, "no-guard.toml")
            with open(base, "w") as f:
                f.write(f'[scenario]\nbase = "{a.base}"\nname = "{a.base}-no-guard"\n\n'
                        "[transmission]\nengage_guard = false\n")
        spec = ShiftCampaignSpec(base=base, runs=a.runs, seed=a.seed, **extra)
        t0 = time.perf_counter()
        rows = run_shift_campaign(spec, jobs=a.jobs, out_dir=a.out or os.path.join(tmp, "c"))
        wall = time.perf_counter() - t0
    load1 = os.getloadavg()[0]
    n = len(rows)
    per = {c: sum(r["wall_time_s"] for r in rows if r["controller"] == c)
           / max(1, sum(r["controller"] == c for r in rows)) for c in spec.controllers}
    out = {"shift_runs": n, "jobs": a.jobs, "wall_s": wall, "per_run_wall_s": per,
           "load_1min_before": load0, "load_1min_after": load1, "cpus": os.cpu_count(),
           "extrapolated_1000_runs_s": wall / n * 1000,
           "cpu_s_sum": sum(r["cpu_time_s"] for r in rows),
           "cpu_bound_wall_s_on_jobs": sum(r["cpu_time_s"] for r in rows) / a.jobs,
           "cpu_per_run_s": {c: sum(r["cpu_time_s"] for r in rows if r["controller"] == c)
                             / max(1, sum(r["controller"] == c for r in rows))
                             for c in spec.controllers}}
    fb = [r["mpc_fallback_fraction"] for r in rows if r["mpc_fallback_fraction"] is not None]
    out["max_mpc_fallback_fraction"] = max(fb, default=None)
    print(json.dumps(out, indent=1))
    print(format_shift_summary(summarise_shifts(rows)))
    dims = summarise_by_dimension(rows)
    print(format_by_dimension(dims))
    if a.out:
        from pathlib import Path

        from camt_mpc.plotting import save_figure
        from camt_mpc.plotting_shift import shift_campaign_dims_figure, shift_campaign_figure
        from camt_mpc.serialize import atomic_write_json

        atomic_write_json(Path(a.out) / "bench.json", out)
        atomic_write_json(Path(a.out) / "by_dimension.json", dims)
        save_figure(shift_campaign_figure(rows), a.out, "shift_campaign")
        save_figure(shift_campaign_dims_figure(rows), a.out, "shift_campaign_dims")


if __name__ == "__main__":
    main()
