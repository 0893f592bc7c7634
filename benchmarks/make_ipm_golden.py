"""Generate ``tests/data/ipm_golden.json``: exact outputs of the interior-point kernel.

The golden file pins every floating-point output of :class:`InteriorPointSolver` (solution
vector, iteration counts, statuses, the final normalised S and Z, the info vector) on

* ``recorded``: the recorded scenario-2 problems of ``tests/test_ipm.py`` (``RECORDED``), with
  the scenario problem,
* ``synthetic``: ``synthetic_problems(paper_problem(), 60, seed=1)`` (generated once with the
  CVXPY reference; the problems are stored in the file),

each as a warm-started sequence (as the controller uses the solver) and as a cold-start pass.
``tests/test_ipm_golden.py`` replays the stored problems and asserts equality of the hex
strings where the arithmetic fingerprint (``machine``, :mod:`camt_mpc.fingerprint`) is this
file's, so any change of the order of floating-point operations in the kernel shows up; on
other machines it checks what rounding cannot change (``docs/solver.md`` section 3b).
Regenerate only deliberately (an intended change of the iterates)::

    python benchmarks/make_ipm_golden.py                 # the package's kernel
    python benchmarks/make_ipm_golden.py --legacy        # the pre-split kernel, from git
    python benchmarks/make_ipm_golden.py --reuse-problems  # keep the stored problem data
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "ipm_golden.json"


def hexlist(a) -> list[str]:
    """float.hex() of every entry of ``a`` (flattened)."""
    return [float(v).hex() for v in np.asarray(a, dtype=float).ravel()]


def fromhex(h: list[str], shape=None) -> np.ndarray:
    a = np.array([float.fromhex(v) for v in h])
    return a if shape is None else a.reshape(shape)


def digest(a: np.ndarray) -> str:
    """sha256 of the raw float64 bytes (an exact fingerprint of a long vector)."""
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()


def fingerprint() -> dict:
    """What bit identity depends on besides the kernel's code
    (:func:`camt_mpc.fingerprint.arithmetic_fingerprint`): the BLAS/LAPACK libraries and the
    kernel each chose, the CPU target numba compiles for, and the versions."""
    from camt_mpc.fingerprint import arithmetic_fingerprint

    return arithmetic_fingerprint()


def build_problem(name: str):
    """The online problem of a problem set: ``"scenario"`` (scenario 1/2) or ``"paper"``."""
    if name == "scenario":
        from camt_mpc.online.problem import OnlineProblem
        from camt_mpc.sim.closed_loop import build
        from camt_mpc.sim.config import load_scenario
        from camt_mpc.study.reproduce import paper_box
        setup = build(paper_box(load_scenario("scenario1")))    # the paper's +-0.58 box
        return OnlineProblem.from_model(setup.model, setup.online_settings())
    from camt_mpc.online.problem import paper_problem
    return paper_problem()


def run_sequence(solver, problems) -> list[dict]:
    """Solve ``problems`` in order with ``solver``; one record of exact outputs per solve.

    ``reduced`` is the kernel's ``last_info["reduced"]``: which test ended the solve (0 the
    full tolerances, 1 the reduced-accuracy fallback, 2 the relaxed acceptance; None without a
    kernel run), read by the portable comparison of ``tests/test_ipm_golden.py``."""
    rows = []
    for xs, Fs in problems:
        r = solver.solve(xs, Fs)
        rows.append({"status": str(r.status), "detail": r.detail, "iterations": int(r.iterations),
                     "reduced": solver.last_info.get("reduced"),
                     "z": None if r.z is None else hexlist(r.z),
                     "S": digest(solver._S_out), "Z": digest(solver._Z_out),
                     "info": hexlist([solver.last_info[k] for k in sorted(solver.last_info)])})
    return rows


def problem_sets(stored: dict | None) -> dict:
    """{set name: (problem name, [(xs, Fs)])}; from the stored file when given."""
    if stored is not None:
        return {k: (v["problem"], [(fromhex(p["xs"]), fromhex(p["Fs"], tuple(p["Fs_shape"])))
                                   for p in v["problems"]])
                for k, v in stored["sets"].items()}
    sys.path.insert(0, str(ROOT / "tests"))
    from test_ipm import RECORDED

    from camt_mpc.study.bench import synthetic_problems
    recorded = [(np.asarray(xs, float), np.asarray(Fs, float)[None, :]) for _, xs, Fs in RECORDED]
    synthetic = synthetic_problems(build_problem("paper"), 60, seed=1)
    return {"recorded": ("scenario", recorded), "synthetic": ("paper", synthetic)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--legacy", action="store_true",
                    help="run the pre-split kernel (benchmarks/legacy_kernel.py, read from git) "
                    "instead of the package's kernel")
    ap.add_argument("--reuse-problems", action="store_true",
                    help="keep the problem data of the existing golden file (tests/data)")
    ap.add_argument("--out", default=str(GOLDEN))
    args = ap.parse_args()
    if args.legacy:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from legacy_kernel import load_legacy

        InteriorPointSolver = load_legacy().InteriorPointSolver
    else:
        from camt_mpc.online.solvers.ipm import InteriorPointSolver
    stored = json.loads(GOLDEN.read_text()) if args.reuse_problems else None
    sets = problem_sets(stored)
    out = {"kernel": "legacy" if args.legacy else "package", "machine": fingerprint(),
           "sets": {}}
    probs = {}
    for key, (pname, problems) in sets.items():
        if pname not in probs:
            probs[pname] = build_problem(pname)
        prob = probs[pname]
        # the kernel's iterates: no certificate reuse (it skips the kernel on repeated
        # infeasible problems) and the fixed standard blend (the per-solve choice of the blend
        # is the front end's policy, tested on its own; fixed, an iteration count that rounds
        # differently elsewhere cannot change the next start)
        extra = {} if args.legacy else {"reuse_certificates": False, "adaptive_warm": False}
        warm = run_sequence(InteriorPointSolver(prob, **extra), problems)
        cold = run_sequence(InteriorPointSolver(prob, warm_start=False, **extra), problems)
        out["sets"][key] = {
            "problem": pname,
            "problems": [{"xs": hexlist(xs), "Fs": hexlist(Fs), "Fs_shape": list(Fs.shape)}
                         for xs, Fs in problems],
            "warm": warm, "cold": cold}
        its = [r["iterations"] for r in warm]
        print(f"{key}: {len(problems)} problems, warm iterations {sum(its)}, cold "
              f"{sum(r['iterations'] for r in cold)}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
