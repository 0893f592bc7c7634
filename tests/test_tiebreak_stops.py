"""The early stops of the tie-break's warm start (``tiebreak.WARM_*``), in Python and in the C."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from conftest import X0_ERR, online_settings

import camt_mpc.online.tiebreak as tb
from camt_mpc.export.package import package_files
from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.sim.closed_loop import build
from camt_mpc.sim.config import load_scenario

FS = np.array([[-0.1, -16.0, 5.0]])


def _problem(paper_model):
    prob = OnlineProblem.from_model(paper_model, online_settings())
    return prob, prob.scaling.F_to_scaled(FS)


def _old_policy(monkeypatch):
    """The warm start before the stops: 8 steps, never given up early."""
    monkeypatch.setattr(tb, "WARM_NEWTON", 8)
    monkeypatch.setattr(tb, "WARM_MIN_STEP", 0.0)
    monkeypatch.setattr(tb, "WARM_INFEASIBLE", -1)
    monkeypatch.setattr(tb, "WARM_DECREMENT_RATIO", math.inf)


def _jump(prob, Fs, scale_from, scale_to):
    """A centre at ``scale_from * x~(0)``, then the data of ``scale_to * x~(0)``."""
    xa, xb = (s * prob.scaling.x_to_scaled(X0_ERR) for s in (scale_from, scale_to))
    centre = tb.AnalyticCentre(prob, 0.01)
    first = centre.solve(xa, Fs, InteriorPointSolver(prob).solve(xa, Fs).z)
    assert first.solved
    return centre, xb, InteriorPointSolver(prob).solve(xb, Fs).z


def test_kernel_gives_up_a_far_warm_start_at_once(paper_model):
    """From the centre of a state with a 2.3 times larger gamma* (a transient), the plain Newton
    kernel does not converge in MAX_NEWTON steps; with the warm start's stops it reports code 6
    (given up) within WARM_INFEASIBLE steps."""
    prob, Fs = _problem(paper_model)
    centre, xb, zb = _jump(prob, Fs, 1.0, 0.6)
    c = centre
    H0 = c._h0(xb, Fs, (1.0 + c.rel_gap) * zb[-2])
    args = (c._N, c._bsz, c._o2, c._kptr, c._kvar, c._eptr, c._er, c._ec, c._ev, c._dense, H0,
            centre._prev.copy())
    out = np.zeros(c._N)
    code, iters, _ = tb._centre_kernel(*args, tb.MAX_NEWTON, c.newton_tol, out)
    assert code not in (0, 4)
    code, iters, _ = tb._centre_kernel(*args, tb.WARM_NEWTON, c.newton_tol, out,
                                       tb.WARM_MIN_STEP, tb.WARM_INFEASIBLE,
                                       tb.WARM_DECREMENT_RATIO)
    assert code == 6 and 1 <= iters <= tb.WARM_INFEASIBLE


@pytest.mark.parametrize(("scale_from", "scale_to"), [(1.0, 0.8), (1.0, 0.6), (0.5, 1.0)])
def test_stops_save_steps_and_give_the_same_centre(paper_model, monkeypatch, scale_from,
                                                   scale_to):
    """After a jump of the data the stops save Newton steps against the old policy (warm start
    capped at 8 steps, then the blend), and the centre is the same unique centre (to 1e-7)."""
    prob, Fs = _problem(paper_model)
    centre, xb, zb = _jump(prob, Fs, scale_from, scale_to)
    prev = centre._prev.copy()
    new = centre.solve(xb, Fs, zb)
    _old_policy(monkeypatch)
    centre._prev = prev
    old = centre.solve(xb, Fs, zb)
    assert new.solved and old.solved
    assert new.iterations < old.iterations
    assert np.max(np.abs(new.z - old.z)) <= 1e-7 * np.max(np.abs(old.z))


def test_a_close_warm_start_is_not_stopped(paper_model, monkeypatch):
    """While the data change slowly (0.5 % in the state: gamma* falls, the previous centre is
    infeasible in the level block, the warm start passes the infeasible phase) the warm start
    converges as before: the same steps, the same centre, with and without the stops."""
    prob, Fs = _problem(paper_model)
    centre, xb, zb = _jump(prob, Fs, 1.0, 0.995)
    prev = centre._prev.copy()
    new = centre.solve(xb, Fs, zb)
    _old_policy(monkeypatch)
    centre._prev = prev
    old = centre.solve(xb, Fs, zb)
    assert new.solved and new.iterations == old.iterations <= 8
    assert np.array_equal(new.z, old.z)


def test_c_package_carries_the_stops_of_the_python_tie_break():
    """The exported C gives its warm start up on the constants of ``tiebreak`` (one algorithm,
    one setting)."""
    text = package_files(build(load_scenario("scenario1")))["camt_data.h"]
    for name, want in (("WARM_NEWTON", tb.WARM_NEWTON), ("WARM_MIN_STEP", tb.WARM_MIN_STEP),
                       ("WARM_INFEASIBLE", tb.WARM_INFEASIBLE),
                       ("WARM_DECREMENT_RATIO", tb.WARM_DECREMENT_RATIO),
                       ("BLEND_INFEASIBLE", tb.BLEND_INFEASIBLE)):
        got = re.search(rf"#define CAMT_CT_{name}\s+\(?([-+0-9.eE]+)", text)
        assert got is not None, name
        assert float(got.group(1)) == want, name
