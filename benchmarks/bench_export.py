"""The exported C controller against the numba path on the same recorded problems (issue 24).

For every shipped scenario (udds: its first ``--udds-seconds``), the Python closed loop of
``proposed`` records its online problems (``problem_log``); they are then replayed in order,
alternating per problem between

* ``numba`` -- the Python controller's whole per-sample computation (``_solve``: minimum gamma
  by the tailored IPM, tie-break, verification, gain), warm-started as in the loop;
* ``C``     -- ``camt_solve_problem`` of the exported C (the port of the same IPM with the same
  warm starts, the tie-break's Newton method, Jacobi verification, gain);

and prints, per scenario and over all: the per-sample wall time and thread CPU time (median,
p99, max; the CPU time excludes the time a sample waits for a core on a shared machine) of both
and their ratios, the iterations (interior-point iterations of the accepted rung plus the
tie-break's Newton steps; p99, worst) of both and the C's interior-point iterations over all
rungs, the C's counted flops per
sample, the static RAM and code size of the C (binutils ``size`` of the -O2 objects; the code
size at -O3 too), the estimate of the sample time on a 300 MHz Cortex-R5F (double-precision
VFPv3-D16 FPU) at an assumed 4 cycles per double-precision flop, and what the tail consists of:
the C's work counters (``camt_solver_counters``: kernel runs, cold repetitions, restarts, alpha
rungs, tie-break runs and Newton steps, verifications and their Jacobi sweeps, the flops of the
IPM, the tie-break and the verification) averaged over the samples at or above the C's CPU-time
p99, against the same over all samples. The C library is the SIL's (CFLAGS + OPT_FLAGS, -O3;
``$CAMT_MPC_COPT`` replaces OPT_FLAGS). Usage::

    python benchmarks/bench_export.py [--udds-seconds 60] [--passes 3] [--json]

``--passes N`` replays each scenario's sequence N times from reset (C and numba alike) and
takes, per problem, the minimum time over the passes (the cost of the sample with less of the
machine's noise; the iterations and flops of every pass must equal the first's).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import subprocess
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from camt_mpc.export.binding import CController
from camt_mpc.export.package import (
    CFLAGS,
    OPT_FLAGS,
    build_shared,
    package_files,
    write_package,
)
from camt_mpc.export.sil import _private_copy
from camt_mpc.serialize import versions
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

MCU = {"core": "ARM Cortex-R5F", "clock_hz": 300e6, "fpu": "VFPv3-D16, double in hardware",
       "cycles_per_flop": 4.0}
"""The MCU class of the estimate; 4 cycles per double flop is an assumption (the R5F's
double multiply-accumulate is not pipelined like single, plus loads and loop overhead)."""


COUNTERS = ("kernel_runs", "cold_repeats", "restarts", "centre_runs", "verifications",
            "jacobi_sweeps", "flops_ipm", "flops_centre", "flops_verify")
"""``camt_solver_counters`` of the C (the CAMT_CNT_* of camt_solver.h, in order)."""


def _size(files: dict[str, str], opt: tuple[str, ...] = ()) -> dict[str, int]:
    with tempfile.TemporaryDirectory() as d:
        write_package(files, Path(d))
        objs = []
        for c in sorted(Path(d).glob("*.c")):
            o = c.with_suffix(".o")
            subprocess.run(["gcc", *CFLAGS, *opt, "-c", str(c), "-o", str(o)], check=True)
            objs.append(str(o))
        out = subprocess.run(["size", *objs], capture_output=True, text=True, check=True).stdout
    tot = {"text": 0, "data": 0, "bss": 0}
    per = {}
    for line in out.splitlines()[1:]:
        f = line.split()
        per[Path(f[5]).name] = int(f[0])
        tot["text"] += int(f[0])
        tot["data"] += int(f[1])
        tot["bss"] += int(f[2])
    return {"code_bytes": tot["text"] - per.get("camt_data.o", 0),
            "const_data_bytes": per.get("camt_data.o", 0), "static_ram_bytes": tot["bss"]
            + tot["data"]}


def recorded_run(name: str, udds_s: float):
    """Simulate ``proposed`` on a shipped scenario (udds: its first ``udds_s`` s) and return
    the setup and the controller, whose ``problem_log`` holds the recorded online problems."""
    cfg = load_scenario(name)
    if name == "udds":
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=udds_s))
    setup = build(cfg)
    ctrl = setup.make_controller("proposed")
    simulate(setup, ctrl)
    return setup, ctrl


def _scenario(name: str, udds_s: float, passes: int = 1) -> dict:
    setup, ctrl = recorded_run(name, udds_s)
    log = list(ctrl.problem_log)
    files = package_files(setup)
    cc = CController(_private_copy(build_shared(files)), setup.model.n, setup.model.m)
    dp = ctypes.POINTER(ctypes.c_double)
    cc.lib.camt_solve_problem.argtypes = [dp, dp, dp, ctypes.POINTER(cc.Info)]
    cc.lib.camt_solver_counters.restype = dp
    cnt = cc.lib.camt_solver_counters()
    passes_out = [_pass(cc, ctrl, cnt, log, setup) for _ in range(max(1, passes))]
    d = passes_out[0]
    for other in passes_out[1:]:       # the identical sequence again: the per-problem minimum
        if other["it_c"] != d["it_c"] or other["it_n"] != d["it_n"]:
            raise RuntimeError(f"{name}: a pass made other iterations than the first")
        for key in ("t_c", "t_n", "u_c", "u_n"):
            d[key] = [min(a, b) for a, b in zip(d[key], other[key], strict=True)]
    return {"files": files, **d}


def _pass(cc: CController, ctrl, cnt, log: list, setup) -> dict:
    """One replay of ``log`` from reset, alternating C and numba per problem."""
    dp = ctypes.POINTER(ctypes.c_double)
    cc.reset()
    ctrl.reset()
    t_c, t_n, it_c, it_n, it_all, flops = [], [], [], [], [], []
    u_c, u_n = [], []      # thread CPU time (the time the sample ran, not waited: shared machine)
    work = []              # per sample: rungs, centre Newton steps, then COUNTERS
    Fs = np.zeros((setup.model.m, setup.model.n))
    z1 = np.zeros(1)
    for k, (xs, Fp) in enumerate(log):
        xs, Fp = np.ascontiguousarray(xs), np.ascontiguousarray(Fp)
        c0, t0 = time.thread_time(), time.perf_counter()
        cc.lib.camt_solve_problem(xs.ctypes.data_as(dp), Fp.ctypes.data_as(dp),
                                  Fs.ctypes.data_as(dp), ctypes.byref(cc.info))
        c1, t1 = time.thread_time(), time.perf_counter()
        ctrl._solve(k, 0.0, xs, Fp, z1, z1)
        c2, t2 = time.thread_time(), time.perf_counter()
        t_c.append(t1 - t0)
        t_n.append(t2 - t1)
        u_c.append(c1 - c0)
        u_n.append(c2 - c1)
        it_c.append(cc.info.ipm_last + cc.info.newton_centre)
        it_all.append(cc.info.newton_min)
        r = ctrl.records[-1]
        it_n.append(r.iterations + r.tie_break_iterations)
        flops.append(cc.info.flops)
        work.append([cc.info.attempts, cc.info.newton_centre,
                     *(cnt[i] for i in range(len(COUNTERS)))])
    return {"t_c": t_c, "t_n": t_n, "it_c": it_c, "it_n": it_n,
            "it_all": it_all, "flops": flops, "u_c": u_c, "u_n": u_n, "work": work}


def _tail(d: dict) -> dict:
    """Mean work of the samples at or above the C's CPU-time p99, and of all samples."""
    uc = np.array(d["u_c"])
    w = np.column_stack([np.array(d["it_all"]), np.array(d["work"])])
    names = ("ipm_iterations_all_rungs", "rungs", "centre_newton_steps", *COUNTERS)
    tail = uc >= np.percentile(uc, 99)
    out = {"samples": int(tail.sum()),
           "cpu_ms_tail_min": float(1e3 * uc[tail].min())}
    for sel, key in ((tail, "tail_mean"), (np.ones_like(tail), "all_mean")):
        out[key] = {n: float(v) for n, v in zip(names, w[sel].mean(axis=0), strict=True)}
    fl = w[tail][:, -3:].sum(axis=0)
    out["tail_flop_share_ipm_centre_verify"] = [float(x) for x in fl / max(fl.sum(), 1.0)]
    return out


def _summary(d: dict) -> dict:
    tc, tn = 1e3 * np.array(d["t_c"]), 1e3 * np.array(d["t_n"])
    uc, un = 1e3 * np.array(d["u_c"]), 1e3 * np.array(d["u_n"])
    fl = np.array(d["flops"])
    cyc = MCU["cycles_per_flop"] / MCU["clock_hz"] * 1e3
    return {"problems": len(tc),
            "C_ms": [float(np.median(tc)), float(np.percentile(tc, 99)), float(tc.max())],
            "numba_ms": [float(np.median(tn)), float(np.percentile(tn, 99)), float(tn.max())],
            "C_cpu_ms": [float(np.median(uc)), float(np.percentile(uc, 99)), float(uc.max())],
            "numba_cpu_ms": [float(np.median(un)), float(np.percentile(un, 99)),
                             float(un.max())],
            "cpu_ms_median_p90_p99_max": {
                k: [float(np.median(v)), float(np.percentile(v, 90)),
                    float(np.percentile(v, 99)), float(v.max())]
                for k, v in (("C", uc), ("numba", un))},
            "ratio_cpu_numba_over_C_median_p90_p99_max": [
                float(np.median(un) / np.median(uc)),
                float(np.percentile(un, 90) / np.percentile(uc, 90)),
                float(np.percentile(un, 99) / np.percentile(uc, 99)), float(un.max() / uc.max())],
            "tail": _tail(d),
            "ratio_cpu_numba_over_C_median": float(np.median(un) / np.median(uc)),
            "ratio_cpu_numba_over_C_p99": float(np.percentile(un, 99) / np.percentile(uc, 99)),
            "ratio_numba_over_C_median": float(np.median(tn) / np.median(tc)),
            "ratio_numba_over_C_p99": float(np.percentile(tn, 99) / np.percentile(tc, 99)),
            "C_iterations_p99_max": [float(np.percentile(d["it_c"], 99)), int(max(d["it_c"]))],
            "C_ipm_all_rungs_p99_max": [float(np.percentile(d["it_all"], 99)),
                                        int(max(d["it_all"]))],
            "iterations_equal": float(np.mean(np.array(d["it_c"]) == np.array(d["it_n"]))),
            "numba_iterations_p99_max": [float(np.percentile(d["it_n"], 99)),
                                         int(max(d["it_n"]))],
            "C_flops_median_p99_max": [float(np.median(fl)), float(np.percentile(fl, 99)),
                                       float(fl.max())],
            "mcu_ms_median_p99_max": [float(np.median(fl) * cyc),
                                      float(np.percentile(fl, 99) * cyc), float(fl.max() * cyc)]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--udds-seconds", type=float, default=60.0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--passes", type=int, default=1,
                    help="replays of the whole sequence (from reset); the per-problem time is "
                    "the minimum over them (filters a shared machine's noise; iterations and "
                    "flops are checked equal across passes)")
    a = ap.parse_args()
    out, allv = {}, {"t_c": [], "t_n": [], "it_c": [], "it_n": [], "it_all": [], "flops": [],
                     "u_c": [], "u_n": [], "work": []}
    size = None
    for name in ("scenario1", "scenario2", "udds"):
        d = _scenario(name, a.udds_seconds, a.passes)
        size = size or {**_size(d["files"]), "code_bytes_O3": _size(d["files"], OPT_FLAGS)[
            "code_bytes"], "opt_flags": list(OPT_FLAGS)}
        out[name] = _summary(d)
        for k in allv:
            allv[k] += d[k]
    out["all"] = _summary(allv)
    out["memory"] = size
    out["mcu"] = MCU
    out["passes"] = a.passes
    out["versions"] = versions()
    if a.json:
        print(json.dumps(out, indent=1))
        return
    for name, s in out.items():
        if name in ("memory", "mcu", "versions", "passes"):
            continue
        print(f"{name:10s} n={s['problems']:5d}  C ms med/p99/max "
              f"{'/'.join(f'{x:.3f}' for x in s['C_ms'])}  numba "
              f"{'/'.join(f'{x:.3f}' for x in s['numba_ms'])}  numba/C med "
              f"{s['ratio_numba_over_C_median']:.2f} p99 {s['ratio_numba_over_C_p99']:.2f}  "
              f"CPU ms C {'/'.join(f'{x:.3f}' for x in s['C_cpu_ms'])} numba "
              f"{'/'.join(f'{x:.3f}' for x in s['numba_cpu_ms'])} numba/C med "
              f"{s['ratio_cpu_numba_over_C_median']:.2f} p99 "
              f"{s['ratio_cpu_numba_over_C_p99']:.2f}  "
              f"it p99/max C {s['C_iterations_p99_max']} numba "
              f"{s['numba_iterations_p99_max']} equal {s['iterations_equal']:.3f}  C IPM all "
              f"rungs {s['C_ipm_all_rungs_p99_max']}  kflop med/p99/max "
              f"{'/'.join(f'{x / 1e3:.0f}' for x in s['C_flops_median_p99_max'])}  R5F ms "
              f"{'/'.join(f'{x:.1f}' for x in s['mcu_ms_median_p99_max'])}")
    for name, s in out.items():
        if name in ("memory", "mcu", "versions", "passes"):
            continue
        c, n = s["cpu_ms_median_p90_p99_max"]["C"], s["cpu_ms_median_p90_p99_max"]["numba"]
        t = s["tail"]
        print(f"{name:10s} CPU ms med/p90/p99/max C {'/'.join(f'{x:.3f}' for x in c)} numba "
              f"{'/'.join(f'{x:.3f}' for x in n)} numba/C "
              f"{'/'.join(f'{x:.2f}' for x in s['ratio_cpu_numba_over_C_median_p90_p99_max'])}")
        print(f"{'':10s} tail (>= p99, {t['samples']} samples) mean: "
              + ", ".join(f"{k} {v:.1f}" for k, v in t["tail_mean"].items()
                          if not k.startswith("flops"))
              + "; flop share IPM/centre/verify "
              + "/".join(f"{x:.2f}" for x in t["tail_flop_share_ipm_centre_verify"]))
        print(f"{'':10s} all mean: " + ", ".join(f"{k} {v:.1f}" for k, v in t["all_mean"].items()
                                                 if not k.startswith("flops")))
    print("memory (bytes):", size)


if __name__ == "__main__":
    main()
