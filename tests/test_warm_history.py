"""Warm start from the nearest kept solution (IPMSettings.warm_history, docs/solver.md section
2): data that move back and forth between a few values (a quantised or held measurement) reuse
the older solution of the same data; a transient's (slow) solutions and small changes keep the
last solution, so smooth loops run the iterates of the last-solution policy."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.verify import verify
from camt_mpc.settings import DEFAULT_TOLERANCES, IPMSettings

FS = np.array([[-0.4, -1.7, 0.0]])
LAST_ONLY = dataclasses.replace(DEFAULT_TOLERANCES,
                                ipm=dataclasses.replace(DEFAULT_TOLERANCES.ipm, warm_history=1))


def _alternate(prob, tol, xa, xb, n=16):
    """Solve xa, xb, xa, ... warm-started; the solver and the solutions."""
    s = InteriorPointSolver(prob, tol)
    sols = [s.solve(np.asarray(xa if k % 2 == 0 else xb, dtype=float), FS) for k in range(n)]
    return s, sols


def test_alternating_data_reuse_the_kept_solution_of_the_same_data(paper_problem):
    """Two data sets 14 % apart in turn (each change a jump): from the third solve on, the
    solution two samples back (same data) is the start, with the light blend once it was
    quick; fewer iterations than from the last solution, the same verified optima."""
    xa, xb = [0.02, -0.05, 0.06], [0.02, 0.01, 0.06]
    hist, sols = _alternate(paper_problem, DEFAULT_TOLERANCES, xa, xb)
    last, sols1 = _alternate(paper_problem, LAST_ONLY, xa, xb)
    assert last.n_history_starts == 0 and last.n_warm_starts["jump"] == 15
    assert hist.n_history_starts >= 10 and hist.n_warm_starts["light"] > 0
    its, its1 = [r.iterations for r in sols], [r.iterations for r in sols1]
    assert its[:3] == its1[:3]                 # nothing older than the last to reuse yet
    assert sum(its) < sum(its1) - 20
    for k, (r, r1) in enumerate(zip(sols, sols1, strict=True)):
        xs = np.asarray(xa if k % 2 == 0 else xb, dtype=float)
        assert r.status == r1.status == "optimal"
        assert verify(paper_problem, xs, FS, r.z).ok
        assert r.z[-2] == pytest.approx(r1.z[-2], rel=1e-5)


def test_a_slow_solves_solution_is_not_reused(paper_problem):
    """The data of the first test with warm_history_max_iter = 2 (each solve takes 3-9
    iterations): no kept solution qualifies, the iterates are those of the last-solution
    policy."""
    xa, xb = [0.02, -0.05, 0.06], [0.02, 0.01, 0.06]
    strict = dataclasses.replace(DEFAULT_TOLERANCES, ipm=dataclasses.replace(
        DEFAULT_TOLERANCES.ipm, warm_history_max_iter=2))
    hist, sols = _alternate(paper_problem, strict, xa, xb)
    _, sols1 = _alternate(paper_problem, LAST_ONLY, xa, xb)
    assert min(r.iterations for r in sols1) > 2
    assert hist.n_history_starts == 0
    assert [r.iterations for r in sols] == [r.iterations for r in sols1]
    assert all(np.array_equal(r.z, r1.z) for r, r1 in zip(sols, sols1, strict=True))


def test_a_small_change_starts_from_the_last_solution(paper_problem):
    s, _ = _alternate(paper_problem, DEFAULT_TOLERANCES, [0.02, -0.05, 0.06],
                      [0.02, 0.01, 0.06], n=6)
    near_last = s._h0(np.array([0.02, 0.0101, 0.06]), FS)      # the last data, almost
    near_older = s._h0(np.array([0.02, -0.05, 0.06]), FS)      # the data of two solves back
    assert s.warm_start_for(near_last) is s._prev
    start = s.warm_start_for(near_older)
    assert start is not s._prev and start is s._history[-2]
    fixed = InteriorPointSolver(paper_problem, adaptive_warm=False)
    fixed._prev, fixed._history = s._prev, list(s._history)
    assert fixed.warm_start_for(near_older) is s._prev
    s.reset()
    assert s._history == [] and s._prev is None


@pytest.mark.parametrize("field, value", [("warm_history", 0), ("warm_history", 2.0),
                                          ("warm_history", True), ("warm_history_ratio", 0.0),
                                          ("warm_history_ratio", 1.5),
                                          ("warm_history_max_iter", -1),
                                          ("warm_history_max_iter", True)])
def test_bad_history_settings_are_rejected(field, value):
    with pytest.raises(ValueError, match=f"IPMSettings.{field}"):
        IPMSettings(**{field: value})
