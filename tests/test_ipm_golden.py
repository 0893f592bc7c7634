"""The interior-point kernel against ``tests/data/ipm_golden.json``.

The golden file (``benchmarks/make_ipm_golden.py``) holds the exact outputs (float.hex) of the
kernel on the recorded post-step problems and on a synthetic closed-loop sequence of the paper
problem, warm-started in sequence (the fixed standard blend, ``adaptive_warm=False``) and cold,
and the arithmetic fingerprint of the machine that made it
(:func:`camt_mpc.fingerprint.arithmetic_fingerprint`: the BLAS/LAPACK libraries and the kernel
each chose, the CPU target numba compiles for, the versions).

* **Bit for bit** (:func:`exact_mismatches`), only where the fingerprint is the same
  (:func:`~camt_mpc.fingerprint.same_arithmetic`): a restructuring of the kernel that keeps the
  order of the floating-point operations reproduces every output. Elsewhere that test is
  skipped, and the same comparison checks that the kernel is deterministic on this machine
  (two runs in one process), so the exact comparison runs everywhere.
* **Portable** (:func:`portable_mismatches`), on every machine: what rounding cannot change.
  Another BLAS kernel rounds differently, so only these must hold: the same status, except that
  ``optimal`` and ``optimal_inaccurate`` are one outcome when the point of each passes the a
  posteriori verification (:func:`~camt_mpc.online.verify.verify`; the controller treats them
  alike, :func:`test_the_controller_treats_optimal_inaccurate_as_optimal`; which of the two a
  near-infeasible problem gets is decided by a bound at its rounding floor, docs/solver.md
  section 3b); gamma to 1e-6 relative; the cold-started points to 1e-5 of max |z| (the
  minimiser of min gamma is not unique, so a warm-started sequence may drift along the optimal
  face); the iteration counts within 1 (cold) or 3 (warm).
  Rounding may also change *which test ends a solve* (``reduced``: the full tolerances, the
  reduced-accuracy fallback or the relaxed acceptance) when an iterate sits at a tolerance
  edge, and then the solve returns another iterate: gamma is then compared to the accuracy
  that the less accurate of the two endings certifies (``subopt_tol`` = 1e-5 after the
  reduced-accuracy fallback, ``relaxed_gap_tol`` = 5e-5 after the relaxed acceptance, instead
  of 1e-6), and the iteration counts are not compared (a fallback's count includes the
  iterations after its best iterate, up to the stop on lost accuracy). Measured with
  ``benchmarks/ipm_status_edge.py --mode cold``: under OpenBLAS's Sandybridge kernel the cold
  recorded problem 6 ends at the reduced-accuracy fallback (31 iterations, gamma 1.7e-6 from the
  SkylakeX kernel's full-accuracy answer at 30).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from camt_mpc.fingerprint import same_arithmetic
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.verify import verify
from camt_mpc.settings import DEFAULT_TOLERANCES

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "ipm_golden.json"
sys.path.insert(0, str(ROOT / "benchmarks"))
from make_ipm_golden import (  # noqa: E402
    build_problem,
    fingerprint,
    fromhex,
    hexlist,
    problem_sets,
    run_sequence,
)

#: statuses that come with a point; one outcome when both points verify
POINT_STATUSES = ("optimal", "optimal_inaccurate")
#: relative tolerance of gamma (z[-2]) in the portable comparison (both at full accuracy)
GAMMA_REL = 1e-6
#: relative accuracy of gamma certified by the test that ended a solve (``reduced``: 0 full
#: tolerances, 1 reduced-accuracy fallback, 2 relaxed acceptance), IPMSettings' tolerances
ACCURACY = {0.0: GAMMA_REL, 1.0: DEFAULT_TOLERANCES.ipm.subopt_tol,
            2.0: DEFAULT_TOLERANCES.ipm.relaxed_gap_tol}
#: tolerance of the cold-started points, relative to max |z|
COLD_POINT_REL = 1e-5
#: allowed difference of the iteration counts (warm, cold)
ITER_SLACK = {"warm": 3, "cold": 1}
EXACT_FIELDS = ("status", "detail", "iterations", "reduced", "z", "S", "Z", "info")


def exact_mismatches(got: list[dict], want: list[dict]) -> list[tuple]:
    """``(problem, field)`` of every output of :func:`run_sequence` that is not bit-identical."""
    if len(got) != len(want):
        return [("length", len(got), len(want))]
    return [(k, f) for k, (g, w) in enumerate(zip(got, want, strict=True))
            for f in EXACT_FIELDS if g[f] != w[f]]


def portable_mismatches(got: list[dict], want: list[dict], prob, seq, mode: str) -> list[tuple]:
    """``(problem, what)`` of every difference that rounding cannot explain (module docstring).

    Parameters
    ----------
    got, want : list of dict
        Rows of :func:`run_sequence`.
    prob : OnlineProblem
        The problem of the set (for the verification of the points).
    seq : list of (xs, Fs)
        The data of each solve.
    mode : str
        ``"warm"`` or ``"cold"`` (iteration slack; the cold points are compared).
    """
    if len(got) != len(want):
        return [("length", len(got), len(want))]
    bad = []
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        if g["status"] != w["status"]:
            both_points = g["status"] in POINT_STATUSES and w["status"] in POINT_STATUSES
            if not (both_points and all(verify(prob, *seq[k], fromhex(r["z"])).ok
                                        for r in (g, w))):
                bad.append((k, "status", g["status"], w["status"]))
                continue
        same_end = g.get("reduced") == w.get("reduced")
        if same_end and abs(g["iterations"] - w["iterations"]) > ITER_SLACK[mode]:
            bad.append((k, "iterations", g["iterations"], w["iterations"]))
        if (g["z"] is None) != (w["z"] is None):
            bad.append((k, "point"))
        if g["z"] is None or w["z"] is None:
            continue
        zg, zw = fromhex(g["z"]), fromhex(w["z"])
        gtol = max(ACCURACY.get(g.get("reduced"), GAMMA_REL),
                   ACCURACY.get(w.get("reduced"), GAMMA_REL))
        if not abs(zg[-2] - zw[-2]) <= gtol * abs(zw[-2]):
            bad.append((k, "gamma", zg[-2], zw[-2]))
        if mode == "cold" and not np.max(np.abs(zg - zw)) <= COLD_POINT_REL * np.max(np.abs(zw)):
            bad.append((k, "cold point", float(np.max(np.abs(zg - zw)))))
    return bad


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.fixture(scope="module")
def problems(golden) -> dict:
    return problem_sets(golden)


@pytest.fixture(scope="module")
def probs() -> dict:
    return {}


@pytest.fixture(scope="module")
def runs() -> dict:
    """{(set, mode): rows of run_sequence}, each sequence solved once per module."""
    return {}


def _prob(probs: dict, name: str):
    if name not in probs:
        probs[name] = build_problem(name)
    return probs[name]


def _run(problems, probs, runs, key: str, mode: str) -> list[dict]:
    if (key, mode) not in runs:
        pname, seq = problems[key]
        solver = InteriorPointSolver(_prob(probs, pname), warm_start=(mode == "warm"),
                                     reuse_certificates=False, adaptive_warm=False)
        runs[key, mode] = run_sequence(solver, seq)
    return runs[key, mode]


def _differing(a: dict, b: dict) -> list[str]:
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


@pytest.mark.parametrize("mode", ["warm", "cold"])
@pytest.mark.parametrize("key", ["recorded", "synthetic"])
def test_iterates_match_the_golden_file(golden, problems, probs, runs, key, mode):
    """Bit for bit, where the arithmetic fingerprint is the golden file's."""
    here = fingerprint()
    if not same_arithmetic(golden.get("machine"), here):
        pytest.skip("arithmetic fingerprint differs from the golden file's in "
                    f"{_differing(golden.get('machine') or {}, here)}: portable comparison only")
    got = _run(problems, probs, runs, key, mode)
    assert exact_mismatches(got, golden["sets"][key][mode]) == []


@pytest.mark.parametrize("mode", ["warm", "cold"])
@pytest.mark.parametrize("key", ["recorded", "synthetic"])
def test_iterates_agree_with_the_golden_file_on_any_machine(golden, problems, probs, runs, key,
                                                           mode):
    """The portable comparison, run on every machine (also where the exact one runs)."""
    pname, seq = problems[key]
    got = _run(problems, probs, runs, key, mode)
    assert portable_mismatches(got, golden["sets"][key][mode], _prob(probs, pname), seq,
                               mode) == []


def test_the_kernel_is_deterministic_on_this_machine(golden, problems, probs, runs):
    """The exact comparison on every machine: a second run in this process, bit for bit."""
    pname, seq = problems["recorded"]
    again = run_sequence(InteriorPointSolver(_prob(probs, pname), reuse_certificates=False,
                                             adaptive_warm=False), seq)
    assert exact_mismatches(again, _run(problems, probs, runs, "recorded", "warm")) == []


def test_the_comparisons_can_fail(golden, problems, probs):
    """Each comparison rejects what it must: one ulp (exact); another status, gamma off by
    2e-6, a cold point off by 2e-5, an unverified point relabelled, 2 more cold iterations
    (portable); and accepts gamma off by 5e-7, optimal relabelled optimal_inaccurate with both
    points verified, and, where the other solve ended at the reduced-accuracy fallback, gamma
    off by 5e-6 (not 2e-5) and 2 more iterations."""
    import copy
    pname, seq = problems["recorded"]
    prob = _prob(probs, pname)
    want = golden["sets"]["recorded"]["cold"]
    k = next(i for i, r in enumerate(want) if r["status"] == "optimal" and r["reduced"] == 0.0)
    kinf = next(i for i, r in enumerate(want) if r["status"] == "infeasible")

    def edited(mode, i, **kw):
        rows = copy.deepcopy(golden["sets"]["recorded"][mode])
        rows[i].update(kw)
        return rows

    def scaled(i, factor, entry=-2, mode="cold", **kw):
        z = fromhex(want[i]["z"])
        z[entry] *= factor
        return edited(mode, i, z=hexlist(z), **kw)

    def found(rows):
        return [b[:2] for b in portable_mismatches(rows, want, prob, seq, "cold")]

    z = fromhex(want[k]["z"])
    assert exact_mismatches(scaled(k, 1.0 + 2.0 ** -52), want) == [(k, "z")]
    assert portable_mismatches(copy.deepcopy(want), want, prob, seq, "cold") == []
    assert portable_mismatches(scaled(k, 1 + 5e-7), want, prob, seq, "cold") == []
    assert [b[:2] for b in portable_mismatches(scaled(k, 1 + 2e-6), want, prob, seq, "cold")] \
        == [(k, "gamma")]
    big = int(np.argmax(np.abs(z)))
    assert [b[:2] for b in portable_mismatches(scaled(k, 1 + 2e-5, big), want, prob, seq,
                                               "cold")] == [(k, "cold point")]
    relabel = edited("cold", k, status="optimal_inaccurate")
    assert portable_mismatches(relabel, want, prob, seq, "cold") == []
    assert exact_mismatches(relabel, want) == [(k, "status")]
    # an optimal_inaccurate point that fails the verification is not the same outcome
    zbad = z.copy()
    zbad[0] = -abs(zbad[0]) - 1.0     # Q[0, 0] < 0: Q not positive definite
    assert not verify(prob, *seq[k], zbad).ok
    unverified = edited("cold", k, status="optimal_inaccurate", z=hexlist(zbad))
    assert (k, "status", "optimal_inaccurate", "optimal") in portable_mismatches(
        unverified, want, prob, seq, "cold")
    # iterations: within 1 (cold) where both solves ended by the same test
    assert found(edited("cold", k, iterations=want[k]["iterations"] + 2)) == [(k, "iterations")]
    # another ending (the reduced-accuracy fallback): gamma to its accuracy, no count check
    fallback = {"reduced": 1.0, "iterations": want[k]["iterations"] + 2}
    assert found(scaled(k, 1 + 5e-6, **fallback)) == []
    assert found(scaled(k, 1 + 2e-5, **fallback)) == [(k, "gamma")]
    # any other pair of statuses
    swapped = edited("cold", kinf, status="max_iter")
    assert portable_mismatches(swapped, want, prob, seq, "cold") == [
        (kinf, "status", "max_iter", "infeasible")]


def test_same_arithmetic_needs_every_part():
    """The bit-for-bit comparison needs equal and complete fingerprints: an old-style one
    (CPU model name and versions only) or one without the BLAS kernel never matches."""
    import copy
    here = fingerprint()
    assert same_arithmetic(here, copy.deepcopy(here))
    old = {k: here.get(k) for k in ("cpu", "processor", "numpy", "numba", "scipy")}
    assert not same_arithmetic(old, dict(old))
    if here["blas"] is not None:
        other = copy.deepcopy(here)
        other["blas"][0]["kernel"] = "Haswell" if here["blas"][0]["kernel"] != "Haswell" \
            else "SkylakeX"
        assert not same_arithmetic(here, other)
    nokernel = dict(here, blas=None)
    assert not same_arithmetic(nokernel, dict(nokernel))
    target = dict(here, numba_target={"cpu_name": "generic", "features_sha256": ""})
    assert not same_arithmetic(here, target)


class _Relabel:
    """Returns the inner solver's answers with every ``optimal`` relabelled
    ``optimal_inaccurate`` (same point, same iterations)."""

    name = "relabel"

    def __init__(self, inner, counter: list[int]) -> None:
        self.inner, self.counter = inner, counter

    def solve(self, xs, Fs_prev):
        from dataclasses import replace

        from camt_mpc.online.solvers import SolverStatus
        raw = self.inner.solve(xs, Fs_prev)
        if raw.status is SolverStatus.OPTIMAL:
            self.counter[0] += 1
            return replace(raw, status=SolverStatus.OPTIMAL_INACCURATE)
        return raw

    def reset(self) -> None:
        self.inner.reset()

    def warmup(self) -> float:
        return 0.0


def test_the_controller_treats_optimal_inaccurate_as_optimal(paper_model):
    """The same answers labelled optimal_inaccurate instead of optimal give the same branch,
    gain, input, gamma and tie-break at every sample: only the recorded status differs (so
    the portable comparison may count the two as one outcome)."""
    from dataclasses import replace

    from conftest import X0_ERR, online_settings

    from camt_mpc.control.mpc import LPVMPCController
    from camt_mpc.online.solvers.ipm import codes, solver

    assert codes.OPTIMAL in solver._POINT and codes.OPTIMAL_INACCURATE in solver._POINT
    assert codes.OPTIMAL in solver._FINAL and codes.OPTIMAL_INACCURATE in solver._FINAL
    plain = LPVMPCController(paper_model, online_settings(), solver="ipm")
    relabelled = LPVMPCController(paper_model, online_settings(), solver="ipm")
    counter = [0]
    for att in relabelled._attempts:
        att.solver = _Relabel(att.solver, counter)
    states = [X0_ERR * f for f in (1.0, 0.8, 0.6, 0.3, -0.2)]
    for k, xhat in enumerate(states):
        ua = plain.step(k + 1, 0.01 * (k + 1), xhat)
        ub = relabelled.step(k + 1, 0.01 * (k + 1), xhat)
        assert np.array_equal(ua, ub)
        assert np.array_equal(plain.F, relabelled.F)
    assert counter[0] >= 3 and sum(r.status == "optimal" for r in plain.records) >= 3
    for ra, rb in zip(plain.records, relabelled.records, strict=True):
        assert ra.branch == "solved"
        assert rb.status == ("optimal_inaccurate" if ra.status == "optimal" else ra.status)
        # the status differs by construction; the timings are the clock's, not the answer's
        untimed = {"status": "", "solve_time_ms": 0.0, "cpu_time_ms": 0.0}
        assert replace(ra, **untimed) == replace(rb, **untimed)


def test_status_map_covers_every_code():
    from camt_mpc.online.solvers.ipm import STATUS_OF_CODE, codes
    names = [k for k in dir(codes) if k.isupper() and k != "RUNNING"]
    assert sorted(STATUS_OF_CODE) == sorted(getattr(codes, k) for k in names)
    assert codes.RUNNING not in STATUS_OF_CODE


def test_settings_come_from_tol_ipm(probs):
    """max_iter, warm_weight (None = tol.ipm's) and the tolerances are read from tol.ipm."""
    import dataclasses

    from camt_mpc.settings import DEFAULT_TOLERANCES, IPMSettings
    prob = _prob(probs, "paper")
    tol = dataclasses.replace(DEFAULT_TOLERANCES, ipm=IPMSettings(max_iter=2, warm_weight=0.5))
    solver = InteriorPointSolver(prob, tol, warm_start=False)
    assert solver.warm_weight == 0.5
    assert InteriorPointSolver(prob, tol, warm_weight=0.25).warm_weight == 0.25
    r = solver.solve(np.zeros(prob.n), np.zeros((prob.m, prob.n)))
    assert r.status == "max_iter" and r.iterations == 2 and r.z is None
    with pytest.raises(ValueError):
        InteriorPointSolver(prob, warm_weight=1.0)


def test_blas_fingerprint_ignores_later_environment_changes(monkeypatch):
    """The BLAS part of the fingerprint describes this process's libraries: an environment
    variable set after they started (dask's nannies leak OPENBLAS_NUM_THREADS=1 into the
    parent process) must not change it, or the bit-for-bit comparison is skipped for nothing
    (it was, in the full suite, after a dask campaign test)."""
    from camt_mpc import fingerprint as fp

    fp.blas_libraries.cache_clear()
    before = fp.blas_libraries()
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Prescott")
    fp.blas_libraries.cache_clear()
    try:
        assert before is not None and fp.blas_libraries() == before
    finally:
        fp.blas_libraries.cache_clear()
