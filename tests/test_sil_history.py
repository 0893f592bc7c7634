"""The exported C takes the warm starts of the nearest kept solution (IPMSettings.warm_history,
docs/solver.md section 2, docs/deploy.md): on a quantised-sensor loop (tipin-can: a 12-bit
resolver behind a CAN-like link) the estimate moves back and forth, the numba solver starts
from an older kept solution after most data jumps, and proposed-c must take the same starts to
follow its iterates (the same iteration counts, the same torque to 1e-6)."""

from __future__ import annotations

import ctypes
import shutil
from dataclasses import replace

import numpy as np
import pytest
from c_sanitize import run_sanitized

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

MAX_REL = 1e-6
"""Issue 24: the torque of proposed-c equals that of the default proposed to 1e-6 relative
(docs/deploy.md: against max(|u|, 1e-3 u_max))."""


@pytest.fixture(scope="module")
def tipin_can():
    cfg = load_scenario("tipin-can")          # the tip-out at 1 s, not the tip-in at 2.5 s
    return build(replace(cfg, simulation=replace(cfg.simulation, t_end_s=1.5),
                         reference=replace(cfg.reference, steps=cfg.reference.steps[:2])))


def _history_starts_py(ctrl) -> int:
    return sum(att.solver.n_history_starts for att in ctrl._attempts)


def _history_starts_c(ctrl) -> int:
    f = getattr(ctrl.c.lib, "camt_solver_history_starts", None)
    if f is None:                       # a C without the rule never takes a history start
        return 0
    f.restype = ctypes.c_double
    return int(f())


@pytest.mark.slow
def test_sil_takes_the_history_starts_of_proposed_on_a_quantised_loop(tipin_can):
    """tipin-can, 1.5 s (cruise and tip-out): both sides start from an older kept solution
    equally often (78 times), record the same interior-point iterations at (nearly) every
    sample and apply the same torque to 1e-6 at every sample. A C without the port starts from
    the last solution after every jump (0 history starts; the same iterations at 52 % of the
    samples)."""
    p = tipin_can.make_controller("proposed")
    c = tipin_can.make_controller("proposed-c")
    n_p0, n_c0 = _history_starts_py(p), _history_starts_c(c)
    simulate(tipin_can, p)
    simulate(tipin_can, c)
    n_p, n_c = _history_starts_py(p) - n_p0, _history_starts_c(c) - n_c0
    same = np.mean([a.iterations == b.iterations
                    for a, b in zip(c.records, p.records, strict=True)])
    assert n_p >= 20                    # the loop exercises the rule
    assert n_c == n_p, f"history starts: C {n_c}, numba {n_p}; same iterations {same:.3f}"
    u_p = np.array([r.u for r in p.records])
    u_c = np.array([r.u for r in c.records])
    u_max = float(tipin_can.config.controller.u_max)
    rel = np.abs(u_c - u_p) / np.maximum(np.abs(u_p), 1e-3 * u_max)
    assert len(u_c) == len(u_p) == 150
    assert float(rel.max()) <= MAX_REL
    assert same >= 0.98


_SANITIZE_MAIN = r"""
#include <math.h>
#include <stdio.h>
#include "camt_mpc.h"
double camt_solver_history_starts(void);
int main(void)
{
    /* two estimates in turn (a quantised measurement), a third now and then, a budget switched
     * on and off, a reset: the ring of kept points fills, wraps, takes interrupted iterates */
    double xa[3] = {-40.0, -4.0, -0.005}, xb[3] = {-39.0, -4.0, -0.005}, u[1];
    camt_info_t info;
    int k, bad = 0;
    camt_init();
    for (k = 0; k < 80; ++k) {
        double x[3];
        int i;
        for (i = 0; i < 3; ++i) x[i] = (k % 2 == 0) ? xa[i] : xb[i];
        if (k % 7 == 3) x[0] += 1.5;
        if (k == 30) camt_set_budget(3, -1);
        if (k == 45) camt_set_budget(0, 0);
        if (k == 60) camt_reset();
        camt_mpc_step(x, u, &info);
        if (!isfinite(u[0]) || fabs(u[0]) > 1e4) bad = 1;
    }
    printf("history %g bad %d\n", camt_solver_history_starts(), bad);
    return bad;
}
"""


@pytest.mark.slow
def test_history_ring_is_clean_under_sanitizers(tipin_can, tmp_path):
    """The ring of kept points under gcc's AddressSanitizer and UndefinedBehaviorSanitizer
    (abort on the first report): alternating estimates take history starts, the ring wraps,
    a budget puts interrupted iterates into it, a reset empties it; every torque finite."""
    from camt_mpc.export.package import package_files, write_package

    out = write_package(package_files(tipin_can), tmp_path / "pkg")
    res = run_sanitized(out, _SANITIZE_MAIN)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "bad 0" in res.stdout
    assert float(res.stdout.split()[1]) > 0
