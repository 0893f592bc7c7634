"""Which termination test decides the status of a solve, under several OpenBLAS kernels.

Replays the golden file's recorded sequence (``tests/data/ipm_golden.json``) warm-started in
sequence (the fixed standard blend, no certificate reuse, as ``tests/test_ipm_golden.py`` runs
it; ``--mode cold``: each problem cold) up to
problem ``--problem`` (default 6, the near-infeasible problem whose status differs between
kernels, issue 18) once per ``OPENBLAS_CORETYPE`` in a child process, with the kernel's
iteration log on for that problem, and prints per kernel the status, the iterations, gamma and,
for the last iterations, the measures of the termination test (``termination.py``; tolerances
of ``IPMSettings``) and which of its tests they pass::

    python benchmarks/ipm_status_edge.py
    python benchmarks/ipm_status_edge.py --coretypes SkylakeX,Haswell --last 4
    python benchmarks/ipm_status_edge.py --mode cold        # the same problem, cold-started

A coretype the CPU cannot run is ignored by OpenBLAS: the kernel it took is printed from the
child's arithmetic fingerprint. Each child compiles or loads numba's cache (``NUMBA_CACHE_DIR``
as set, else numba's default).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CORETYPES = "SkylakeX,Haswell,Sandybridge,Nehalem,Prescott"


def child(problem: int, mode: str) -> None:
    """Solve the recorded sequence up to ``problem`` (warm-started in sequence, or each cold),
    logging that solve's iterations."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from make_ipm_golden import GOLDEN, build_problem, problem_sets

    from camt_mpc.fingerprint import blas_libraries
    from camt_mpc.online.solvers.ipm import InteriorPointSolver

    pname, seq = problem_sets(json.loads(GOLDEN.read_text()))["recorded"]
    solver = InteriorPointSolver(build_problem(pname), reuse_certificates=False,
                                 adaptive_warm=False, warm_start=(mode == "warm"))
    for k, (xs, Fs) in enumerate(seq[:problem + 1]):
        solver.verbose = int(k == problem)
        if k == problem:
            print("BEGIN", flush=True)
        r = solver.solve(xs, Fs)
    kernels = sorted({str(b["kernel"]) for b in blas_libraries() or []})
    print("RESULT " + json.dumps({"status": str(r.status), "iterations": int(r.iterations),
                                  "gamma": None if r.z is None else float(r.z[-2]),
                                  "reduced": solver.last_info.get("reduced"),
                                  "kernels": kernels}), flush=True)


def parse(out: str) -> tuple[list[dict], dict]:
    """The iteration log (``progress`` and ``termination`` prints) and the result line."""
    rows: list[dict] = []
    result: dict = {}
    started = False
    for line in out.splitlines():
        if line.startswith("BEGIN"):
            started = True
        elif line.startswith("RESULT "):
            result = json.loads(line[7:])
        elif started and line.startswith("   subopt") and rows:
            rows[-1]["subopt"] = float(line.split()[1])
        elif started and line and not line.startswith(" "):
            v = line.split()
            it, pcost, dcost, gap, pres, dres = int(v[0]), *map(float, v[1:6])
            relgap = gap / -pcost if pcost < 0 else (gap / dcost if dcost > 0 else float("inf"))
            rows.append({"it": it, "pres": pres, "dres": dres, "gap": gap, "relgap": relgap})
    return rows, result


def verdicts(r: dict, ipm) -> str:
    """Which tests of ``termination`` the iterate passes (before the acceptance test)."""
    full = (r["pres"] <= ipm.feas_tol and r["dres"] <= ipm.dfeas_tol
            and (r["gap"] <= ipm.gap_tol_abs or r["relgap"] <= ipm.gap_tol))
    small_gap = r["gap"] <= ipm.gap_tol_abs or r["relgap"] <= ipm.reduced_tol
    red_d = r["pres"] <= ipm.reduced_tol and r["dres"] <= ipm.reduced_tol and small_gap
    red_s = r["pres"] <= ipm.reduced_tol and r.get("subopt", float("inf")) <= ipm.subopt_tol
    relaxed = (r["pres"] <= ipm.feas_tol and r["dres"] <= ipm.relaxed_dfeas_tol
               and (r["gap"] <= ipm.gap_tol_abs or r["relgap"] <= ipm.relaxed_gap_tol))
    names = [n for n, ok in (("full", full), ("reduced(dres)", red_d),
                             ("reduced(subopt)", red_s), ("relaxed", relaxed)) if ok]
    return ", ".join(names) or "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", type=int, default=6, help="index in the recorded sequence")
    ap.add_argument("--coretypes", default=DEFAULT_CORETYPES,
                    help=f"comma-separated OPENBLAS_CORETYPE values (default {DEFAULT_CORETYPES})")
    ap.add_argument("--mode", choices=("warm", "cold"), default="warm",
                    help="warm-started sequence (default) or cold solves")
    ap.add_argument("--last", type=int, default=5, help="iterations shown per kernel")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.problem, args.mode)
        return
    from camt_mpc.settings import DEFAULT_TOLERANCES

    ipm = DEFAULT_TOLERANCES.ipm
    gammas = {}
    for core in args.coretypes.split(","):
        env = dict(os.environ, OPENBLAS_CORETYPE=core)
        out = subprocess.run([sys.executable, __file__, "--child", "--problem",
                              str(args.problem), "--mode", args.mode], env=env, cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout
        rows, res = parse(out)
        gammas[core] = res["gamma"]
        print(f"OPENBLAS_CORETYPE={core} (kernel {'/'.join(res['kernels'])}): "
              f"{res['status']}, {res['iterations']} iterations, reduced={res['reduced']}, "
              f"gamma (scaled) {res['gamma']!r}")
        print("   it      pres      dres    relgap    subopt  subopt/tol  passes")
        for r in rows[-args.last:]:
            sub = r.get("subopt", float("nan"))
            print(f"  {r['it']:3d} {r['pres']:9.3g} {r['dres']:9.3g} {r['relgap']:9.3g} "
                  f"{sub:9.3g} {sub / ipm.subopt_tol:11.3g}  {verdicts(r, ipm)}")
    ref = next((g for g in gammas.values() if g is not None), None)
    if ref is not None:
        spread = max(abs(g - ref) for g in gammas.values() if g is not None) / abs(ref)
        print(f"largest relative difference of gamma between the kernels: {spread:.1e}")


if __name__ == "__main__":
    main()
