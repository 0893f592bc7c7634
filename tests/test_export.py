"""The exported C99 controller: strict compilation, static memory, bad input, and software in
the loop against the Python controller (``proposed-c`` vs ``proposed``)."""

from __future__ import annotations

import re
import shutil
from dataclasses import replace
from importlib import resources

import numpy as np
import pytest
from c_sanitize import run_sanitized

from camt_mpc.settings import DEFAULT_TOLERANCES
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

MAX_REL = 1e-6
"""Issue 24: the torque of proposed-c equals that of the default proposed to 1e-6 relative."""

U_FLOOR = 1e-3
"""Relative torque differences are taken against max(|u|, U_FLOOR u_max) (0.1 N m here)."""


def _short(name: str, t_end: float | None = None, **vehicle):
    cfg = load_scenario(name)
    if t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end))
    if vehicle:
        cfg = replace(cfg, vehicle=replace(cfg.vehicle, **vehicle))
    return build(cfg)


def _torques(setup, kind: str, tol=DEFAULT_TOLERANCES):
    ctrl = setup.make_controller(kind, tol=tol)
    simulate(setup, ctrl)
    return np.array([r.u for r in ctrl.records]), ctrl


def _max_rel(u_c, u_p, u_max):
    return float(np.max(np.abs(u_c - u_p) / np.maximum(np.abs(u_p), U_FLOOR * u_max)))


@pytest.fixture(scope="module")
def scenario1():
    return _short("scenario1")


def test_package_is_c99_static_and_compiles_strict(scenario1, tmp_path):
    from camt_mpc.export.package import CFLAGS, compile_shared, package_files, write_package

    files = package_files(scenario1)
    out = write_package(files, tmp_path / "pkg")
    assert "-Werror" in CFLAGS and "-std=c99" in CFLAGS and "-pedantic" in CFLAGS
    compile_shared(out, out / "libcamt_mpc.so")
    assert (out / "libcamt_mpc.so").exists() and (out / "Makefile").exists()
    for name, text in files.items():
        if name.endswith((".c", ".h")):
            code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
            assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", code), name
            incs = set(re.findall(r"#include\s*<([^>]+)>", code))
            assert incs <= {"math.h", "string.h"}, (name, incs)


def test_package_data_shipped():
    src = resources.files("camt_mpc.export") / "c"
    for name in ("camt_mpc.h", "camt_solver.c", "camt_ctrl.c", "Makefile"):
        assert (src / name).is_file()


def _same_iterations(c, p) -> float:
    """Fraction of samples at which the C and the Python record the same interior-point and
    tie-break iteration counts (the same iterates up to rounding)."""
    same = [(a.iterations, a.tie_break_iterations) == (b.iterations, b.tie_break_iterations)
            for a, b in zip(c.records, p.records, strict=True)]
    return float(np.mean(same))


def test_sil_equals_default_proposed_scenario1(scenario1):
    """proposed-c follows the iterates of the default proposed: same iteration counts, torque
    equal to 1e-6 relative at every sample."""
    u_p, p = _torques(scenario1, "proposed")
    u_c, c = _torques(scenario1, "proposed-c")
    assert len(u_c) == len(u_p) == 500
    assert _max_rel(u_c, u_p, 100.0) <= MAX_REL
    assert all(r.branch == "solved" for r in c.records[1:])
    assert [r.branch for r in c.records] == [r.branch for r in p.records]
    assert _same_iterations(c, p) >= 0.99


def test_sil_equals_default_proposed_other_vehicle():
    setup = _short("scenario2", 3.0, m_v=1500.0, J_w=6.0)
    u_p, p = _torques(setup, "proposed")
    u_c, c = _torques(setup, "proposed-c")
    assert _max_rel(u_c, u_p, 100.0) <= MAX_REL
    assert [r.branch for r in c.records] == [r.branch for r in p.records]
    # Rounding decides a termination test at its tolerance edge now and then (docs/solver.md
    # 3b): on the scenario's computed design box, sample 4 ends at 33 iterations in numba
    # (optimal_inaccurate) and 34 in C, and the reference step's transient (k = 220-227)
    # differs by one iteration at 7 samples, 8 of 300 in all; the torque still agrees to 1e-6.
    assert _same_iterations(c, p) >= 0.95


def test_sil_equals_default_proposed_without_tie_break():
    """tie_break = none: the applied point is the minimum-gamma point of the same iterates."""
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, controller=replace(cfg.controller, tie_break=None),
                  simulation=replace(cfg.simulation, t_end_s=2.0))
    setup = build(cfg)
    u_p, p = _torques(setup, "proposed")
    u_c, c = _torques(setup, "proposed-c")
    assert _max_rel(u_c, u_p, 100.0) <= MAX_REL
    assert [r.iterations for r in c.records] == [r.iterations for r in p.records]


def test_sil_equals_default_proposed_vehicle_with_an_ill_conditioned_tie_break():
    """r_w 0.3, i_g 3.2: at k = 4 the infeasible start of the tie-break drives its slacks
    towards the boundary and the Jacobi-scaled Newton system reaches condition 1e15-1e17
    (``benchmarks/tiebreak_conditioning.py scenario2 --t-end 3 --vehicle r_w=0.3,i_g=3.2``);
    without the damping of that phase (``tiebreak.INFEASIBLE_DAMPING``) its Cholesky succeeded
    or failed by rounding and the C applied the centre where Python applied the minimum-gamma
    point (4.8e-5). With it both take the same decision and the torque agrees to 1e-6."""
    setup = _short("scenario2", 3.0, r_w=0.3, i_g=3.2)
    u_p, p = _torques(setup, "proposed")
    u_c, c = _torques(setup, "proposed-c")
    assert _max_rel(u_c, u_p, 100.0) <= MAX_REL
    assert [r.tie_break for r in c.records] == [r.tie_break for r in p.records]
    assert [r.branch for r in c.records] == [r.branch for r in p.records]


# k_f 4500, c_f 60 (where gamma* to 1e-5 gave 3.5e-6): tests/test_sil_vehicles.py


@pytest.mark.slow
@pytest.mark.parametrize("name", ["scenario2", "udds"])
def test_sil_equals_default_proposed_shipped(name):
    setup = _short(name, 20.0 if name == "udds" else None)
    u_p, p = _torques(setup, "proposed")
    u_c, c = _torques(setup, "proposed-c")
    assert _max_rel(u_c, u_p, 100.0) <= MAX_REL
    assert _same_iterations(c, p) >= 0.98


_SANITIZE_MAIN = r"""
#include <math.h>
#include <stdio.h>
#include "camt_mpc.h"
int main(void)
{
    double x[3] = {-40.0, -4.0, -0.005}, u[1];
    camt_info_t info;
    int k, st, bad = 0;
    st = camt_init();
    for (k = 0; k < 60; ++k) {
        x[0] = -40.0 + k; x[1] = -4.0 + 0.05 * k;
        if (k == 20) x[0] = NAN;
        if (k == 21) x[1] = INFINITY;
        if (k == 22) { x[0] = 1e300; x[1] = -1e300; x[2] = 1e300; }
        if (k == 30) camt_set_budget(2, -1);
        if (k == 45) camt_set_budget(0, 0);
        st = camt_mpc_step(x, u, &info);
        if (!isfinite(u[0]) || fabs(u[0]) > 100.0) bad = 1;
        x[2] = -0.005;
    }
    {
        camt_input_t in = {13.0, 18.0, 0.0};
        camt_output_t out;
        camt_reset();
        for (k = 0; k < 30; ++k) {
            in.omega_w = (k == 5) ? NAN : 13.0 + 0.1 * k;
            in.omega_w_ref = (k == 7) ? 1e9 : 18.0;
            st = camt_step(&in, &out, &info);
            if (!isfinite(out.T_m)) bad = 1;
        }
    }
    printf("done status %d bad %d\n", st, bad);
    return bad;
}
"""


def test_no_undefined_behaviour_under_sanitizers(scenario1, tmp_path):
    """The package under gcc's AddressSanitizer and UndefinedBehaviorSanitizer (abort on the
    first report): MPC steps with NaN, Inf and 1e300 estimates, a budget switched on and off,
    ECU steps with a NaN measurement and an out-of-range reference; every torque finite."""
    from camt_mpc.export.package import package_files, write_package

    out = write_package(package_files(scenario1), tmp_path / "pkg")
    res = run_sanitized(out, _SANITIZE_MAIN)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "bad 0" in res.stdout


def test_iteration_budget_falls_back_to_the_last_verified_gain(scenario1):
    """The MCU option: with a budget of 3 interior-point iterations per sample most solves
    stop early; those samples keep F(k-1) (status fallback), every torque stays finite and
    saturated."""
    from camt_mpc.export.binding import CController
    from camt_mpc.export.package import build_shared, package_files
    from camt_mpc.export.sil import _private_copy

    c = CController(_private_copy(build_shared(package_files(scenario1))), 3, 1)
    c.reset()
    c.mpc_step(np.array([-41.0, -4.0, -0.005]))      # a verified gain without a budget
    F_prev = c.gain()
    c.lib.camt_set_budget(3, 0)
    n_fb = 0
    for k in range(30):
        u, st = c.mpc_step(np.array([-40.0 + k, -4.0, -0.005]))
        assert np.isfinite(u).all() and abs(u[0]) <= 100.0
        if st & 2:
            n_fb += 1
            assert np.array_equal(c.gain(), F_prev)
        F_prev = c.gain()
    assert n_fb > 0
    c.lib.camt_set_budget(0, 0)


def test_centre_budget_spreads_the_centring_over_samples():
    """The MCU option's centre budget: a centring that reaches it leaves its iterate as the next
    sample's warm start. Scenario 2's first samples need 9-11 Newton steps from the
    minimum-gamma point; with 8 steps a sample, a tie-break that restarted from there at every
    sample failed at every sample (299 of 300 before); continued, it converges again after
    the start-up and on most samples (49 failed). Every applied point is still verified (no
    fallback: the interior-point method has no budget here)."""
    from camt_mpc.export.sil import CMPCController

    setup = _short("scenario2", 3.0)
    ctrl = CMPCController(setup)
    ctrl.c.lib.camt_set_budget(0, 8)
    simulate(setup, ctrl)
    recs = ctrl.records
    failed = sum("failed" in r.tie_break for r in recs)
    assert len(recs) == 300 and all(r.branch == "solved" for r in recs[1:])
    assert failed <= len(recs) // 3, failed


def test_bad_measurement_gives_status_and_safe_torque(scenario1):
    from camt_mpc.export.binding import CController
    from camt_mpc.export.package import build_shared, package_files
    from camt_mpc.export.sil import _private_copy

    files = package_files(scenario1)
    c = CController(_private_copy(build_shared(files)), 3, 1)
    assert c.init_status == 0
    c.reset()
    u, st = c.mpc_step(np.array([-40.0, -4.0, -0.005]))
    assert st == 0 and np.isfinite(u).all() and abs(u[0]) <= 100.0
    for bad in ([np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0, -np.inf]):
        u, st = c.mpc_step(np.array(bad))
        assert st & 8 and u[0] == 0.0
    u, st = c.mpc_step(np.array([1e300, -1e300, 1e300]))   # finite but absurd
    assert np.isfinite(u).all() and abs(u[0]) <= 100.0
    # the ECU step: NaN measurement, out-of-range and NaN reference
    c.reset()
    out, st = c.step(13.0, 18.0)
    assert np.isfinite(out.T_m) and abs(out.u) <= 100.0
    out, st = c.step(float("nan"), 18.0)
    assert st & 8 and out.u == 0.0 and np.isfinite(out.T_m) and out.T_m == out.T_m_ref
    for ref in (float("nan"), 1e9, -1e9):
        out, st = c.step(13.5, ref)
        assert st & 16 and np.isfinite(out.T_m) and abs(out.u) <= 100.0
    out, st = c.step(13.5, 18.0, accel_ref=float("inf"))
    assert st & 16 and np.isfinite(out.T_m)


def test_ecu_step_tracks_the_python_run():
    """The whole ECU step (observer RK4 on the sampled measurement + MPC) on the Python plant's
    wheel speed: the torque follows the Python closed loop (the observer sees the measurement
    at the samples only, interpolated linearly in between: a small, bounded difference)."""
    from camt_mpc.export.fmu_loop import ecu_closed_loop

    setup = _short("scenario2", 3.0)
    res_py = simulate(setup, setup.make_controller("proposed"))
    t, T_m, _ = ecu_closed_loop(setup)
    T_py = np.interp(t, res_py.data["t"], res_py.data["T_m"])
    assert np.max(np.abs(T_m - T_py)) <= 0.02 * 100.0


def test_cli_export_writes_and_builds(scenario1, tmp_path):
    """The folder holds the scenario's package (every file, its text) and a library built
    from it that loads and answers as the package's own build does."""
    from camt_mpc.cli import main
    from camt_mpc.export.binding import CController
    from camt_mpc.export.package import build_shared, package_files
    from camt_mpc.export.sil import _private_copy

    assert main(["export", "scenario1", "--out", str(tmp_path / "c"), "--quiet"]) == 0
    files = package_files(scenario1)
    for name, text in files.items():
        assert (tmp_path / "c" / name).read_text() == text, name
    got = CController(_private_copy(tmp_path / "c" / "libcamt_mpc.so"), 3, 1)
    ref = CController(_private_copy(build_shared(files)), 3, 1)
    assert got.init_status == ref.init_status == 0
    got.reset()
    ref.reset()
    for x in ([-41.0, -4.0, -0.005], [-30.0, -3.0, -0.004]):
        (u, st), (u_ref, st_ref) = got.mpc_step(np.array(x)), ref.mpc_step(np.array(x))
        assert st == st_ref == 0 and np.array_equal(u, u_ref) and abs(u[0]) <= 100.0
    assert main(["export", "nosuch", "--out", str(tmp_path / "d"), "--quiet"]) == 2


def test_cli_export_takes_a_gamma_star_tolerance(scenario1, tmp_path, capsys):
    """--gamma-star-rel-tol (the MCU build of docs/deploy.md): the package is the one of the
    controller with that tolerance (its CAMT_IPM_RELTOL); a value outside the allowed range is
    refused with exit 2, one line naming the option, nothing written."""
    from camt_mpc.cli import main
    from camt_mpc.export.package import package_files

    out = tmp_path / "c"
    assert main(["export", "scenario1", "--out", str(out), "--no-build", "--quiet",
                 "--gamma-star-rel-tol", "1e-5"]) == 0
    files = package_files(scenario1, replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=1e-5))
    for name, text in files.items():
        assert (out / name).read_text() == text, name
    assert "#define CAMT_IPM_RELTOL 1e-05" in files["camt_data.h"]
    assert "#define CAMT_IPM_RELTOL 1e-05" not in package_files(scenario1)["camt_data.h"]
    for bad in ("0.5", "0", "nan", "-1e-5"):
        dest = tmp_path / f"bad{bad}"
        assert main(["export", "scenario1", "--out", str(dest), "--no-build",
                     f"--gamma-star-rel-tol={bad}"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--gamma-star-rel-tol" in err[0], err
        assert not dest.exists()


def test_cli_export_refuses_a_shift_scenario(tmp_path, capsys):
    """A two-speed scenario's supervisor and per-gear controllers are not exported: exit 2,
    one line naming the scenario, nothing written."""
    from camt_mpc.cli import main

    out = tmp_path / "c"
    assert main(["export", "upshift", "--out", str(out), "--no-build"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario = 'upshift'" in err[0] and "one-speed" in err[0]
    assert not out.exists()
