"""The C's a posteriori verification (``camt_verify``: Householder tridiagonalisation and
implicit QL eigenvalues of every block) against the Python ``Verifier.check`` (LAPACK
``eigvalsh``): the same verdict and the same largest relative violation, on solutions of
recorded problems and on points moved off them into and across the margin."""

from __future__ import annotations

import ctypes
import shutil
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def _c_verify(lib, a: int, xs, Fs_prev, z, n_slots: int, t2n: int):
    dp = ctypes.POINTER(ctypes.c_double)
    v = np.zeros(n_slots)
    H0 = np.zeros(t2n)
    xs, Fs_prev, z = (np.ascontiguousarray(q, dtype=float) for q in (xs, Fs_prev, z))
    lib.camt_vertex_images(xs.ctypes.data_as(dp), Fs_prev.ctypes.data_as(dp),
                           v.ctypes.data_as(dp))
    lib.camt_h0(ctypes.c_int(a), v.ctypes.data_as(dp), H0.ctypes.data_as(dp))
    viol = ctypes.c_double(0.0)
    lib.camt_verify.restype = ctypes.c_int
    ok = lib.camt_verify(ctypes.c_int(a), H0.ctypes.data_as(dp), z.ctypes.data_as(dp),
                         ctypes.byref(viol))
    return bool(ok), float(viol.value)


def test_c_verification_gives_the_python_verdict_and_violation():
    from camt_mpc.export.sil import CMPCController

    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.1))
    setup = build(cfg)
    py = setup.make_controller("proposed")
    simulate(setup, py)
    att = py._attempts[0]
    cc = CMPCController(setup)
    lib = cc.c.lib
    t2n = int(att.verifier._H0_base.size)
    n_slots = att.prob.p * att.prob.n      # the vertex images (p x n)
    rng = np.random.default_rng(24)
    tol = att.verifier.tol.verify_rel_tol
    seen = {"accepted": 0, "rejected": 0, "violated": 0}
    for xs, Fs_prev in py.problem_log[:6]:
        sol = att.solver.solve(xs, Fs_prev)
        assert sol.solved
        d = rng.standard_normal(sol.z.size)
        for t in (0.0, 1e-9, 1e-7, 1e-5, 1e-3, 1e-1):
            z = sol.z + t * np.linalg.norm(sol.z) * d / np.linalg.norm(d)
            rep = att.verifier.check(xs, Fs_prev, z)
            ok, viol = _c_verify(lib, 0, xs, Fs_prev, z, n_slots, t2n)
            near = abs(rep.max_violation - tol) <= 1e-9 * tol
            if not near:
                assert ok == rep.ok, (t, rep.reason, viol)
            assert viol == pytest.approx(rep.max_violation, rel=1e-8, abs=1e-14), t
            seen["accepted" if rep.ok else "rejected"] += 1
            seen["violated"] += rep.max_violation > 0.0
    assert seen["accepted"] > 0 and seen["rejected"] > 0 and seen["violated"] > 0, seen
