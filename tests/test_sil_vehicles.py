"""Software in the loop on vehicles other than the shipped ones (issue 24 item 2): the torque of
``proposed-c`` (the exported C through ctypes) equals that of the default ``proposed`` to 1e-6
relative at every sample.

"Relative" (docs/deploy.md): ``|u_c - u_py| / max(|u_py|, 1e-3 u_max)`` at every sample, u the
saturated MPC torque (N m); the floor 1e-3 u_max (0.1 N m for u_max = 100 N m) keeps samples
where the torque crosses zero from dividing by ~0.

The vehicles below are the two of the sweep ``benchmarks/sil_sweep.py`` (indices 2 and 8)
where the minimum-gamma solve to the former ``gamma_star_rel_tol = 1e-5`` broke 1e-6: a
termination test at its edge stopped the numba and the C iterations one iteration apart, and
the gamma* difference passed to the tie-break's level reached the torque (3.5e-6 and 2.5e-6 /
1.2e-6). With gamma* to 1e-7 (the default now) the sweep's largest difference is below 1e-7
(docs/deploy.md); these tests fail if the tolerance is loosened again or the C stops following
the Python's kernel settings.
"""

from __future__ import annotations

import re
import shutil
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.export.package import package_files
from camt_mpc.online.tiebreak import minimum_tolerances
from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

MAX_REL = 1e-6
"""Issue 24: proposed-c equals the default proposed to 1e-6 relative at every sample."""

U_FLOOR = 1e-3
"""Relative differences are taken against ``max(|u_py|, U_FLOOR u_max)``."""

SOFT_SHAFT = {"k_f": 4500.0, "c_f": 60.0}
"""Softer, more damped drive shaft than Table 1 (k_f 6000 N m/rad, c_f 42 N m s/rad)."""

HEAVY_LOW_GEAR = {"m_v": 1800.0, "k_f": 5000.0, "c_f": 50.0, "i_g": 4.0}
"""A heavier car (1094 kg in Table 1) with a softer shaft and a lower gear (3.778)."""


def _setup(name: str, t_end: float, vehicle: dict[str, float]):
    cfg = load_scenario(name)
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end),
                  vehicle=replace(cfg.vehicle, **vehicle))
    return build(cfg)


def _run(setup, kind: str):
    ctrl = setup.make_controller(kind, tol=DEFAULT_TOLERANCES)
    simulate(setup, ctrl)
    return np.array([r.u for r in ctrl.records]), ctrl.records


def relative_difference(u_c: np.ndarray, u_py: np.ndarray, u_max: float) -> np.ndarray:
    """``|u_c - u_py| / max(|u_py|, 1e-3 u_max)`` per sample."""
    return np.abs(u_c - u_py) / np.maximum(np.abs(u_py), U_FLOOR * u_max)


def test_c_package_takes_the_minimum_gamma_tolerances_of_the_controller():
    """The C's minimum-gamma solve stops on the gap the Python controller's does
    (``minimum_tolerances``: gamma* to ``gamma_star_rel_tol``), for the default and another
    value: both follow one algorithm with one setting."""
    setup = _setup("scenario1", 0.05, {})
    for r in (DEFAULT_TOLERANCES.gamma_star_rel_tol, 3e-6):
        tol = replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=r)
        text = package_files(setup, tol)["camt_data.h"]
        ipm = minimum_tolerances(tol).ipm
        for name, want in (("RELTOL", ipm.gap_tol), ("REDTOL", ipm.reduced_tol),
                           ("SUBTOL", ipm.subopt_tol)):
            got = re.search(rf"#define CAMT_IPM_{name}\s+\(?([-+0-9.eE]+)", text)
            assert got is not None, name
            assert float(got.group(1)) == pytest.approx(want, rel=1e-15), name


@pytest.mark.parametrize(("scenario", "vehicle"), [
    ("scenario2", SOFT_SHAFT), ("scenario2", HEAVY_LOW_GEAR),
    pytest.param("scenario1", HEAVY_LOW_GEAR, marks=pytest.mark.slow)],
    ids=["scenario2-soft-shaft", "scenario2-heavy-low-gear", "scenario1-heavy-low-gear"])
def test_sil_equals_default_proposed_on_other_vehicles(scenario, vehicle):
    """3 s (300 samples, the reference step of scenario 2 included): the torque of
    proposed-c within 1e-6 relative of proposed at every sample, the same branches."""
    setup = _setup(scenario, 3.0, vehicle)
    u_p, rec_p = _run(setup, "proposed")
    u_c, rec_c = _run(setup, "proposed-c")
    assert len(u_c) == len(u_p) == 300
    rel = relative_difference(u_c, u_p, float(setup.config.controller.u_max))
    assert float(rel.max()) <= MAX_REL, (int(np.argmax(rel)), float(rel.max()))
    assert [r.branch for r in rec_c] == [r.branch for r in rec_p]
