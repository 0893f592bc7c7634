"""Variants of the exported C solver against each other on the same recorded problems (issue 24).

Each variant is ``REF:FLAGS``: the fixed C sources (``camt_solver.c/.h``, ``camt_ctrl.c``,
``camt_mpc.h``) of the git revision REF (``.`` = the working tree) compiled with the strict
flags plus FLAGS (e.g. ``HEAD~3:-O2``, ``.:-O3``, ``.:-O3 -march=native``), all with the data
(``camt_data.c/.h``) the working tree generates. The recorded problems of ``proposed`` (the
Python closed loop's ``problem_log``, as in ``bench_export.py``) are replayed through every
variant, alternating per problem in one process (the order rotated per problem), ``--reps``
passes (``camt_reset`` between passes; the per-sample time is the minimum over the passes, which
filters a shared machine's preemption), thread CPU time. Prints per variant the median / p90 /
p99 / max per sample, the ratios to the first variant, whether the gains (all 17 digits),
statuses, rungs and iteration counts equal the first variant's at every problem, and, for a
variant whose arithmetic differs, how far it is from the first: the largest relative gain
difference ``max_k |Fs_v(k) - Fs_0(k)|_inf / max(|Fs_0(k)|_inf, 1e-12)`` (scaled gains), the
fraction of problems with the same status, and the fraction with the same interior-point
iterations (all rungs) and tie-break Newton steps. Usage::

    python benchmarks/c_variants.py "HEAD~3:-O2" ".:-O3" [--scenarios scenario1,scenario2,udds]
        [--udds-seconds 60] [--reps 2]
"""

from __future__ import annotations

import argparse
import ctypes
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_export import recorded_run  # the same recorded problems as bench_export.py

from camt_mpc.export.binding import CController
from camt_mpc.export.package import CFLAGS, package_files, write_package

FIXED = ("camt_solver.c", "camt_solver.h", "camt_ctrl.c", "camt_mpc.h")
ROOT = Path(__file__).resolve().parents[1]


def _sources(ref: str) -> dict[str, str]:
    if ref == ".":
        return {f: (ROOT / "src/camt_mpc/export/c" / f).read_text() for f in FIXED}
    return {f: subprocess.run(["git", "-C", str(ROOT), "show",
                               f"{ref}:src/camt_mpc/export/c/{f}"], capture_output=True,
                              text=True, check=True).stdout for f in FIXED}


def _build(files: dict[str, str], flags: list[str], d: Path) -> Path:
    write_package(files, d)
    lib = d / "lib.so"
    subprocess.run(["gcc", *CFLAGS, *flags, "-fPIC", "-shared", "-o", str(lib),
                    *sorted(str(p) for p in d.glob("*.c")), "-lm"], check=True)
    return lib


def _run(name: str, udds_s: float, variants: list[str], reps: int, tmp: Path) -> list[dict]:
    setup, ctrl = recorded_run(name, udds_s)
    log = [(np.ascontiguousarray(a), np.ascontiguousarray(b)) for a, b in ctrl.problem_log]
    data = {k: v for k, v in package_files(setup).items() if k.startswith("camt_data")}
    ccs = []
    for i, spec in enumerate(variants):
        ref, _, flags = spec.partition(":")
        lib = _build({**data, **_sources(ref)}, flags.split(), tmp / f"{name}-{i}")
        cc = CController(lib, setup.model.n, setup.model.m)
        dp = ctypes.POINTER(ctypes.c_double)
        cc.lib.camt_solve_problem.argtypes = [dp, dp, dp, ctypes.POINTER(cc.Info)]
        ccs.append(cc)
    nv, n = len(ccs), len(log)
    t = np.full((nv, n), np.inf)
    rec = [[None] * n for _ in range(nv)]
    Fs = np.zeros((setup.model.m, setup.model.n))
    dp = ctypes.POINTER(ctypes.c_double)
    for r in range(reps):
        for cc in ccs:
            cc.reset()
        for k, (xs, Fp) in enumerate(log):
            for j in range(nv):
                v = (j + k + r) % nv
                cc = ccs[v]
                c0 = time.thread_time()
                st = cc.lib.camt_solve_problem(xs.ctypes.data_as(dp), Fp.ctypes.data_as(dp),
                                               Fs.ctypes.data_as(dp), ctypes.byref(cc.info))
                t[v, k] = min(t[v, k], time.thread_time() - c0)
                i = cc.info
                rec[v][k] = (st, i.attempts, i.newton_min, i.ipm_last, i.newton_centre,
                             *Fs.ravel().tolist())
    return [{"t": t[v], "rec": rec[v]} for v in range(nv)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("variants", nargs="+", help="REF:FLAGS, e.g. HEAD~3:-O2 or .:-O3")
    ap.add_argument("--scenarios", default="scenario1,scenario2,udds")
    ap.add_argument("--udds-seconds", type=float, default=60.0)
    ap.add_argument("--reps", type=int, default=2)
    a = ap.parse_args()
    res: list[dict] = [{"t": [], "rec": []} for _ in a.variants]
    with tempfile.TemporaryDirectory() as d:
        for name in a.scenarios.split(","):
            for v, r in enumerate(_run(name, a.udds_seconds, a.variants, a.reps, Path(d))):
                res[v]["t"] += list(r["t"])
                res[v]["rec"] += r["rec"]
    t0 = 1e3 * np.array(res[0]["t"])
    q0 = [np.median(t0), np.percentile(t0, 90), np.percentile(t0, 99), t0.max()]
    print(f"{len(t0)} problems ({a.scenarios}; udds {a.udds_seconds:g} s), CPU ms per sample, "
          f"minimum of {a.reps} passes")
    for spec, r in zip(a.variants, res, strict=True):
        t = 1e3 * np.array(r["t"])
        q = [np.median(t), np.percentile(t, 90), np.percentile(t, 99), t.max()]
        same = r["rec"] == res[0]["rec"]
        d = _difference(r["rec"], res[0]["rec"])
        print(f"{spec:28s} med/p90/p99/max {'/'.join(f'{x:.3f}' for x in q)}  ratio to first "
              f"{'/'.join(f'{x / y:.3f}' for x, y in zip(q, q0, strict=True))}  "
              f"identical to first: {same}  max rel gain diff {d['gain']:.2e}  same status "
              f"{d['status']:.4f}  same iterations {d['iterations']:.4f}")


def _difference(rec: list, ref: list) -> dict[str, float]:
    """How far the records ``rec`` of a variant are from the first variant's ``ref``."""
    gain, st, it = 0.0, 0, 0
    for a, b in zip(rec, ref, strict=True):
        fa, fb = np.array(a[5:]), np.array(b[5:])
        gain = max(gain, float(np.max(np.abs(fa - fb)) / max(np.max(np.abs(fb)), 1e-12)))
        st += a[0] == b[0]
        it += a[2] == b[2] and a[4] == b[4]
    return {"gain": gain, "status": st / len(ref), "iterations": it / len(ref)}


if __name__ == "__main__":
    main()
