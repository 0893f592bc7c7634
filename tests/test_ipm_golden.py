"""Bit-identical iterates of the interior-point kernel against ``tests/data/ipm_golden.json``.

The golden file (``benchmarks/make_ipm_golden.py``) holds the exact outputs (float.hex) of the
kernel on the recorded post-step problems and on a synthetic closed-loop sequence of the paper
problem, warm-started in sequence and cold. A restructuring of the kernel that keeps the
order of the floating-point operations reproduces every one of them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from camt_mpc.online.solvers.ipm import InteriorPointSolver

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "ipm_golden.json"
sys.path.insert(0, str(ROOT / "benchmarks"))
from make_ipm_golden import build_problem, problem_sets, run_sequence  # noqa: E402


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.fixture(scope="module")
def problems(golden) -> dict:
    return problem_sets(golden)


@pytest.fixture(scope="module")
def probs() -> dict:
    return {}


@pytest.mark.parametrize("mode", ["warm", "cold"])
@pytest.mark.parametrize("key", ["recorded", "synthetic"])
def test_iterates_are_bit_identical(golden, problems, probs, key, mode):
    pname, seq = problems[key]
    if pname not in probs:
        probs[pname] = build_problem(pname)
    solver = InteriorPointSolver(probs[pname], warm_start=(mode == "warm"))
    got = run_sequence(solver, seq)
    want = golden["sets"][key][mode]
    assert len(got) == len(want)
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g["status"] == w["status"], (key, mode, k)
        assert g["iterations"] == w["iterations"], (key, mode, k)
        assert g["z"] == w["z"], (key, mode, k)
        assert g["S"] == w["S"] and g["Z"] == w["Z"], (key, mode, k)
        assert g["info"] == w["info"], (key, mode, k)


def test_status_map_covers_every_code():
    from camt_mpc.online.solvers.ipm import STATUS_OF_CODE, codes
    names = [k for k in dir(codes) if k.isupper() and k != "RUNNING"]
    assert sorted(STATUS_OF_CODE) == sorted(getattr(codes, k) for k in names)
    assert codes.RUNNING not in STATUS_OF_CODE


def test_settings_come_from_tol_ipm(probs):
    """max_iter, warm_weight (None = tol.ipm's) and the tolerances are read from tol.ipm."""
    import dataclasses

    import numpy as np

    from camt_mpc.settings import DEFAULT_TOLERANCES, IPMSettings
    if "paper" not in probs:
        probs["paper"] = build_problem("paper")
    prob = probs["paper"]
    tol = dataclasses.replace(DEFAULT_TOLERANCES, ipm=IPMSettings(max_iter=2, warm_weight=0.5))
    solver = InteriorPointSolver(prob, tol, warm_start=False)
    assert solver.warm_weight == 0.5
    assert InteriorPointSolver(prob, tol, warm_weight=0.25).warm_weight == 0.25
    r = solver.solve(np.zeros(prob.n), np.zeros((prob.m, prob.n)))
    assert r.status == "max_iter" and r.iterations == 2 and r.z is None
    with pytest.raises(ValueError):
        InteriorPointSolver(prob, warm_weight=1.0)
