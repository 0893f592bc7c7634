"""What warmup costs and reports (issue 20, item 8): build the proposed controller of a
scenario, print every kernel's measured first call (the run info's ``warmup_ms``), the
controller's setup time and the first solves of the run.

    python benchmarks/bench_warmup.py                              # the numba cache as it is
    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/bench_warmup.py  # an empty cache: compile
"""

from __future__ import annotations

import argparse
import time

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="scenario2")
    args = ap.parse_args(argv)
    setup = build(load_scenario(args.scenario))
    t0 = time.perf_counter()
    ctrl = setup.make_controller("proposed")
    made = time.perf_counter() - t0
    res = simulate(setup, ctrl)
    w = res.info["warmup_ms"]
    print(f"make_controller {made:.2f} s; warmup_ms: " + ", ".join(f"{k} {v:.1f}"
                                                                 for k, v in w.items())
          + f"; engine {res.info['engine_warmup_ms']:.1f} ms")
    first = [round(r.solve_time_ms, 2) for r in res.mpc_records if r.attempts > 0][:5]
    print(f"first solves of the loop (ms): {first}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
