"""Recorded problems replayed through the exported C alone, for profiling (issue 24).

For every scenario named (udds: its first ``--udds-seconds``), the Python closed loop of
``proposed`` records its online problems (``problem_log``, as in ``bench_export.py``); this
writes into ``OUT/<scenario>/`` the exported C package, ``problems.bin`` (the scaled states
and previous gains, in order) and ``replay`` (``benchmarks/c/replay_main.c`` built with the
package at the strict flags plus ``--flags``, default ``-O3 -g``), and runs it: the per-problem
thread CPU time of ``camt_solve_problem`` with no Python between the calls (minimum over
``--passes``), per scenario and over all the problems of the scenarios named (the "all" line:
the whole-sample median / p90 / p99 / max of docs/deploy.md). The directory stays,
so that a profiler can be run on it, e.g.::

    python benchmarks/c_replay.py --out /tmp/replay --scenarios scenario2
    cd /tmp/replay/scenario2 && perf record ./replay problems.bin 3 && perf report
    ./replay problems.bin 1 --per-sample       # one line per problem

The official whole-sample numbers are those of ``bench_export.py`` (the same problems through
ctypes, alternating with numba); this is the profiling bench. Usage::

    python benchmarks/c_replay.py --out DIR [--scenarios scenario1,scenario2,udds]
        [--udds-seconds 60] [--passes 3] [--flags "-O3 -g"]
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
from pathlib import Path

import numpy as np
from bench_export import recorded_run

from camt_mpc.export.package import CFLAGS, package_files, write_package

MAIN = Path(__file__).resolve().parent / "c" / "replay_main.c"


def write_replay(name: str, udds_s: float, out: Path, flags: list[str]) -> Path:
    """Record ``name``'s problems, write the package and the driver into ``out``, build it."""
    setup, ctrl = recorded_run(name, udds_s)
    out.mkdir(parents=True, exist_ok=True)
    write_package(package_files(setup), out)
    rows = [np.concatenate([np.ravel(xs), np.ravel(fp)]) for xs, fp in ctrl.problem_log]
    np.asarray(rows, dtype="<f8").tofile(out / "problems.bin")
    (out / "replay_main.c").write_text(MAIN.read_text())
    srcs = sorted(str(p) for p in out.glob("camt_*.c"))
    cflags = [f for f in CFLAGS if f != "-pedantic"]       # clock_gettime needs POSIX
    subprocess.run(["gcc", *cflags, *flags, "-I", str(out), "-o", str(out / "replay"),
                    str(out / "replay_main.c"), *srcs, "-lm"], check=True)
    return out / "replay"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--scenarios", default="scenario1,scenario2,udds")
    ap.add_argument("--udds-seconds", type=float, default=60.0)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--flags", default="-O3 -g")
    a = ap.parse_args()
    every: list[np.ndarray] = []
    for name in a.scenarios.split(","):
        exe = write_replay(name, a.udds_seconds, a.out / name, shlex.split(a.flags))
        times = exe.parent / "times.txt"
        r = subprocess.run([str(exe), str(exe.parent / "problems.bin"), str(a.passes),
                            "--times", str(times)], capture_output=True, text=True, check=True)
        print(f"{name}: {r.stdout.strip()}")
        every.append(np.loadtxt(times, ndmin=1))
    t = np.concatenate(every)
    q = [np.median(t), np.percentile(t, 90), np.percentile(t, 99), t.max()]
    print(f"all: {t.size} problems: CPU ms median {q[0]:.3f} p90 {q[1]:.3f} p99 {q[2]:.3f} "
          f"max {q[3]:.3f}")


if __name__ == "__main__":
    main()
