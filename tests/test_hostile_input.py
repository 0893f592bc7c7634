"""Hostile and broken input, interrupts and output folders (issue 13, docs/failure-policy.md).

One test (or one parametrised group) per category: silent garbage (integration step, non-finite
runs, runs without verified gains), scenario files, plausible ranges, cross-field checks, safe
names, truncated messages, signals, output folders. Fast: no run longer than 0.1 s of
simulated time.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.cli import main
from camt_mpc.control.mpc import Branch
from camt_mpc.errors import (
    EXIT_CODES,
    ConfigError,
    Interrupted,
    NonFiniteResultError,
    short_repr,
)
from camt_mpc.model.params import ROAD_RANGES, VEHICLE_RANGES, RoadConditions, VehicleParams
from camt_mpc.outputs import check_output_dir, output_folder, sweep_stale
from camt_mpc.serialize import atomic_write_text
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import (
    NAME_PATTERN,
    InitialConfig,
    ScenarioConfig,
    load_scenario,
    scenario_from_dict,
)
from camt_mpc.sim.design_inputs import design_input_error
from camt_mpc.sim.metrics import compute_metrics, settling_time
from camt_mpc.sim.results import SimulationResult
from camt_mpc.sim.stepcheck import RK4_LAMBDA_DT_MAX, check_scenario_step, fastest_modes

SOFT = {"scenario": {"base": "scenario1", "name": "soft"},
        "vehicle": {"J_m": 1e-4, "J_g": 1e-3}, "simulation": {"t_end_s": 0.05}}
"""Tiny motor and gearbox inertias: a -3419 1/s mode, too fast for the 1 ms RK4 step."""


def _lines(text: str) -> list[str]:
    return [ln for ln in text.strip().splitlines() if ln]


# ----------------------------------------------------------------------------- silent garbage
def test_step_check_refuses_a_stiff_plant_and_names_dt_and_the_mode():
    assert max(m.magnitude for m in fastest_modes(load_scenario("scenario1"))) * 1e-3 < 1
    with pytest.raises(ConfigError) as exc:
        build(scenario_from_dict(SOFT))
    msg = str(exc.value)
    assert exc.value.field == "simulation.dt_s" and "0.001" in msg
    assert "-3419 1/s" in msg and "plant linearisation" in msg and "dt_s = 0.000714286" in msg
    ok = scenario_from_dict({**SOFT, "simulation": {"t_end_s": 0.05, "dt_s": 0.0005}})
    check_scenario_step(ok, ("proposed",))  # the suggested kind of step passes


def test_step_check_covers_the_continuous_baseline_closed_loop():
    cfg = scenario_from_dict({"scenario": {"base": "scenario1"}, "simulation": {"t_end_s": 0.05},
                              "baseline": {"K": [-2000.0, 11.0, 444.0]}})
    check_scenario_step(cfg, ("proposed",))  # the proposed loop does not use K
    with pytest.raises(ConfigError, match=r"closed loop A \+ B K"):
        check_scenario_step(cfg, ("baseline",))
    with pytest.raises(ConfigError, match="simulation.dt_s"):
        simulate(build(cfg), "baseline")
    assert RK4_LAMBDA_DT_MAX < 2.61


def _fake(cfg: ScenarioConfig, x2: np.ndarray, records=()) -> SimulationResult:
    t = np.arange(len(x2)) * cfg.simulation.dt_s
    d = {k: np.zeros_like(t) for k in ("u", "T_m", "x1", "x3", "theta", "est_err_norm",
                                       "omega_m", "omega_m_ref")}
    d.update(t=t, x2=x2, omega_w_ref=np.full_like(t, 18.0), omega_w=18.0 + x2)
    return SimulationResult(cfg, "proposed", d, mpc_records=list(records), info={"u_max": 100.0})


def test_nan_is_never_settled_and_a_non_finite_run_is_an_error():
    t = np.linspace(0, 1, 11)
    y = np.full_like(t, np.nan)
    assert settling_time(t, y, np.full_like(t, 18.0), 0.0) == np.inf
    cfg = replace(load_scenario("scenario1"),
                  simulation=replace(load_scenario("scenario1").simulation, t_end_s=0.01))
    x2 = np.zeros(11)
    x2[7] = np.nan
    with pytest.raises(NonFiniteResultError, match=r"'x2' is not finite from t = 0.007 s"):
        compute_metrics(_fake(cfg, x2))


class _Rec:
    def __init__(self, branch: Branch) -> None:
        self.branch = branch


def test_a_run_without_verified_gains_warns_and_exits_3(tmp_path, capsys):
    cfg = load_scenario("scenario1")
    res = _fake(cfg, np.zeros(5), [_Rec(Branch.FALLBACK)] * 9 + [_Rec(Branch.SOLVED)])
    assert res.fallback_fraction() == 0.9 and res.degraded
    ok = _fake(cfg, np.zeros(5), [_Rec(Branch.FALLBACK)] + [_Rec(Branch.SOLVED)] * 19)
    assert not ok.degraded  # 5 % <= controller.max_fallback_fraction = 10 %
    scen = tmp_path / "heavy.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\nname = "heavy"\n[vehicle]\nm_v = 40000.0\n'
                    '[simulation]\nt_end_s = 0.05\n')
    code = main(["simulate", str(scen), "--controllers", "proposed", "--no-figures",
                 "--out", str(tmp_path / "o")])
    captured = capsys.readouterr()
    assert code == 3 and "fallbacks=4/5" in captured.out
    warn = [ln for ln in _lines(captured.err) if "warning" in ln]
    assert len(warn) == 1 and "controller.max_fallback_fraction" in warn[0]
    assert json.loads((tmp_path / "o" / "proposed" / "metrics.json").read_text())[
        "mpc_fallback_fraction"] == 0.8
    assert set(EXIT_CODES) == {0, 1, 2, 3, 130, 143}


# ----------------------------------------------------------------------------- scenario files
@pytest.mark.parametrize("name, data, needle", [
    ("binary.toml", bytes(range(256)) * 4, "is not UTF-8"),
    ("utf16.toml", '[scenario]\nname = "x"\n'.encode("utf-16"), "is not UTF-8"),
    ("utf16le.toml", '[scenario]\nname = "x"\n'.encode("utf-16-le"), "NUL bytes"),
    ("latin1.toml", '[scenario]\nname = "caf\xe9"\n'.encode("latin-1"), "is not UTF-8"),
    ("deep_array.toml", b"a = " + b"[" * 50000 + b"]" * 50000, "nested"),
    ("deep_inline.toml", b"a = " + b"{b = " * 3000 + b"1" + b"}" * 3000, "nested"),
    ("deep_tables.toml", b"[" + b".".join([b"a"] * 3000) + b"]\nx = 1\n", "nested"),
    ("empty.toml", b"", "empty"),
    ("comments.toml", b"# only a comment\n\n", "empty"),
    ("big.toml", b"# " + b"x" * 1_100_000 + b"\n", "1000 kB"),
])
def test_unreadable_scenario_files_are_one_clear_error(tmp_path, name, data, needle):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert needle in msg and len(msg) < 400 and "\n" not in msg
    assert name in msg or "nested" in msg


def test_a_folder_or_binary_file_at_the_cli_exits_2_with_one_line(tmp_path, capsys):
    (tmp_path / "bin.toml").write_bytes(b"\x00\xff\xfe" * 100)
    for arg in (str(tmp_path / "bin.toml"), str(tmp_path)):
        assert main(["simulate", arg, "--out", str(tmp_path / "o")]) == 2
        err = _lines(capsys.readouterr().err)
        assert len(err) == 1 and "scenario file" in err[0] and "TOML" in err[0]
    assert main(["design", "--config", str(tmp_path / "bin.toml")]) == 2
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- ranges
@pytest.mark.parametrize("section, key, value, needle", [
    ("vehicle", "m_v", 1e308, "[100, 60000] kg"),
    ("vehicle", "m_v", 1e-300, "[100, 60000] kg"),
    ("vehicle", "k_f", 1e308, "N m/rad"),
    ("vehicle", "J_m", 0.0, "kg m^2"),
    ("vehicle", "r_w", 10**400, "finite"),
    ("road", "rho_air", 1e9, "kg/m^3"),
    ("controller", "u_max", 1e308, "[0.1, 10000] N m"),
    ("controller", "T", 1e-9, "s"),
    ("controller", "eps", -1e308, "[-1000, 0)"),
    ("controller", "state_scale", [1.0, 1e300, 1.0], "[1e-06, 1e+06]"),
    ("baseline", "K", [1e308, 0.0, 0.0], "[-1e+07, 1e+07]"),
    ("simulation", "noise_std", 1e6, "rad/s"),
    ("simulation", "dt_s", 1e-300, "[1e-06, 0.002] s"),
    ("initial", "state", [1e300, 13.0, 0.0], "rad/s"),
])
def test_absurd_magnitudes_are_refused_at_load_time(section, key, value, needle):
    data = {"scenario": {"base": "scenario1"}, section: {key: value}}
    if section == "road":
        data["road"] = [{"t_start_s": 0.0, key: value}]
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(data)
    assert exc.value.field.startswith(f"{section}") and key in exc.value.field
    assert needle in str(exc.value)


def test_every_physical_range_is_documented_and_complex_or_nan_arrays_refused():
    import re

    for cls, ranges in ((VehicleParams, VEHICLE_RANGES), (RoadConditions, ROAD_RANGES)):
        doc = " ".join(cls.__doc__.split())
        for name, (lo, hi, _, _) in ranges.items():
            m = re.search(rf"\b(?<!_){name} : float .*? in \[([^,\]]+), ([^\]]+)\]", doc)
            assert m and (float(m[1]), float(m[2])) == (lo, hi), name
    with pytest.raises(ConfigError, match="not a complex one"):
        InitialConfig(state=np.array([200.0, 13.0 + 1j, 0.0]))
    with pytest.raises(ConfigError, match=r"initial.state\[0\].*finite"):
        InitialConfig(state=np.array([np.nan, 13.0, 0.0]))
    with pytest.raises(ConfigError, match="3 real numbers"):
        InitialConfig(state=np.zeros((3, 1)))
    assert InitialConfig(state=np.array([200, 13, 0], dtype=np.int64)).state == (200, 13, 0)


def test_a_failed_design_names_the_input_that_differs_from_the_paper():
    cfg = scenario_from_dict({"vehicle": {"m_v": 50000.0, "c_f": 40.0}})
    err = design_input_error(cfg, "Theorem 2 observer design", RuntimeError("solver: infeasible"))
    assert isinstance(err, ConfigError) and err.field == "vehicle.m_v"
    assert "1094" in str(err) and "vehicle.c_f" in str(err) and "infeasible" in str(err)
    plain = RuntimeError("x")
    from camt_mpc.study.reproduce import paper_box
    assert design_input_error(paper_box(ScenarioConfig()), "design", plain) is plain


# ----------------------------------------------------------------------------- cross-field
@pytest.mark.parametrize("data, field, needle", [
    ({"scenario": {"base": "scenario2"}, "simulation": {"t_end_s": 0.5}},
     "reference.omega_w[1][0]", "simulation.t_end_s = 0.5"),
    ({"scenario": {"base": "scenario1"}, "simulation": {"noise_std": 5.0}},
     "simulation.noise_std", "reference wheel speed"),
    ({"scenario": {"base": "scenario1"}, "baseline": {"period_s": 0.5},
      "simulation": {"t_end_s": 0.2}}, "baseline.period_s", "simulation.t_end_s"),
    ({"scenario": {"base": "scenario1"}, "reference": {"omega_w": 400.0}},
     "reference.omega_w[0][1]", "vehicle.r_w"),
    ({"scenario": {"base": "udds"}, "reference": {"cycle": "udds", "cycle_offset_s": 5000.0}},
     "reference.cycle_offset_s", "duration of cycle udds"),
    ({"scenario": {"base": "scenario1"}, "controller": {"T": 1.0},
      "simulation": {"dt_s": 1e-6, "t_end_s": 3600.0}}, "simulation.t_end_s", "RK4 steps"),
])
def test_cross_field_inconsistencies_name_both_fields(data, field, needle):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(data)
    assert exc.value.field == field and needle in str(exc.value)


# ----------------------------------------------------------------------------- names, messages
@pytest.mark.parametrize("name", ["../x", "a/b", "a\\b", "a\x00b", ".hidden", "", "x" * 101,
                                  "..", "a b", 7])
def test_scenario_names_must_be_safe_slugs(name):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict({"scenario": {"base": "scenario1", "name": name}})
    assert exc.value.field == "scenario.name" and "\x00" not in str(exc.value)


def test_derived_folder_names_are_slugs_and_long_values_are_truncated(tmp_path, capsys):
    from camt_mpc.study.campaign import CampaignSpec, draw

    base = scenario_from_dict({"scenario": {"base": "scenario2", "name": "my-run_1.0"}})
    assert NAME_PATTERN.fullmatch(draw(CampaignSpec(), base, 12345)[0].name)
    err = ConfigError("scenario.name", "x" * 100_000, "a safe name")
    assert len(str(err)) < 250 and "(100002 chars)" in str(err)
    assert len(short_repr(list(range(100_000)))) < 150
    scen = tmp_path / "long.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\n[controller]\nsolver = "' + "q" * 100_000
                    + '"\n')
    assert main(["simulate", str(scen), "--out", str(tmp_path / "o")]) == 2
    err_lines = _lines(capsys.readouterr().err)
    assert len(err_lines) == 1 and len(err_lines[0]) < 600


# ----------------------------------------------------------------------------- output folders
def test_unwritable_out_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    import camt_mpc.sim.closed_loop as closed_loop
    import camt_mpc.study.reproduce as reproduce

    with pytest.raises(ConfigError, match="a folder camt-mpc can write"):
        check_output_dir("/proc/camt-mpc-test/out")

    def no_work(*args, **kwargs):
        raise AssertionError("work started before the output folder was checked")

    for mod, name in ((reproduce, "simulate_file"), (reproduce, "build"),
                      (closed_loop, "build")):
        monkeypatch.setattr(mod, name, no_work)
    assert main(["simulate", "scenario1", "--out", "/proc/camt-mpc-test/out"]) == 2
    assert "a folder camt-mpc can write" in capsys.readouterr().err


def test_failed_swap_is_all_or_nothing_and_stale_folders_are_swept(tmp_path, monkeypatch):
    out = tmp_path / "res"
    with output_folder(out) as stage:
        (stage / "old.txt").write_text("old")
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(src)
        if len(calls) == 2:  # out -> trash done; stage -> out fails
            raise OSError(13, "Permission denied", str(dst))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OSError), output_folder(out) as stage:
        (stage / "new.txt").write_text("new")
    monkeypatch.setattr(os, "replace", real)
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "old.txt"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    (tmp_path / f".res.staging-{dead}-abcd").mkdir()
    os.rename(out, tmp_path / f".res.old-{dead}-ef01")   # a swap killed between its renames
    sweep_stale(out)
    assert (out / "old.txt").read_text() == "old"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_sigterm_in_the_write_phase_leaves_no_staging_and_umask_is_respected(tmp_path):
    out = tmp_path / "res"
    with pytest.raises(Interrupted), output_folder(out) as stage:
        (stage / "a.txt").write_text("a")
        raise Interrupted(signal.SIGTERM)
    assert list(tmp_path.iterdir()) == []
    old = os.umask(0o027)
    try:
        with output_folder(out) as stage:
            atomic_write_text(stage / "f.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((out / "f.txt").stat().st_mode) == 0o640
    assert stat.S_IMODE(out.stat().st_mode) == 0o750


_SIGINT_DRIVER = """
import os, signal, sys
import camt_mpc.design as design
from camt_mpc.control.mpc import LPVMPCController
from camt_mpc.cli import main

phase = sys.argv[1]
if phase == "design":
    real = design.theorem2

    def theorem2(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)   # Ctrl-C during the offline design
        return real(*args, **kwargs)
    design.theorem2 = theorem2
else:
    real = LPVMPCController.control
    calls = []

    def control(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:   # the third sample: the signal lands where compiled code
            try:              # would swallow its exception (the loop must re-raise it)
                os.kill(os.getpid(), signal.SIGINT)
            except KeyboardInterrupt:
                pass
        return real(self, *args, **kwargs)
    LPVMPCController.control = control
raise SystemExit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("phase", ["design", "loop"])
def test_sigint_during_simulate_exits_130_with_one_line(tmp_path, phase):
    """Ctrl-C in the offline design or inside the MPC loop (where the exception can land in a
    numba callback that swallows it: the loop re-raises it) exits 130 with one line. The
    signal is sent by the process itself at a chosen point (the design call, the third MPC
    sample), so the outcome does not depend on how fast the machine is."""
    scen = tmp_path / "theorem2.toml"
    scen.write_text('[scenario]\nbase = "scenario1"\nname = "t2"\n[simulation]\n'
                    't_end_s = 0.1\n[observer]\ngains = "design"\n')
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-c", _SIGINT_DRIVER, phase, "simulate", str(scen),
                           "--out", str(out), "--no-figures", "--controllers", "proposed"],
                          capture_output=True, text=True, timeout=300)
    err = proc.stderr
    assert proc.returncode == 130, err[-2000:]
    assert err.strip().splitlines()[-1] == ("camt-mpc: interrupted (SIGINT); no partial "
                                            "result and no staging folder were left")
    assert [p.name for p in tmp_path.iterdir()] == ["theorem2.toml"]


def test_a_signal_that_surfaces_as_systemerror_is_an_interrupt(monkeypatch, capsys):
    """A SIGINT whose exception was raised while numba code ran a Python callback reaches the
    command line as a SystemError; with the signal recorded by the handler it exits 130 with
    the interrupt's line, without one the SystemError is a bug and propagates."""
    import signal

    import camt_mpc.cli as cli
    from camt_mpc import errors

    def interrupted(argv):
        errors._PENDING_SIGNAL = int(signal.SIGINT)     # what raise_interrupt records
        raise SystemError("<built-in function f> returned a result with an exception set")

    monkeypatch.setattr(cli, "_main", interrupted)
    assert cli.main([]) == 130
    assert capsys.readouterr().err.strip() == ("camt-mpc: interrupted (SIGINT); no partial "
                                               "result and no staging folder were left")
    assert errors.pending_signal() == 0                 # reported, then forgotten

    def bug(argv):
        raise SystemError("a real bug")

    monkeypatch.setattr(cli, "_main", bug)
    with pytest.raises(SystemError, match="a real bug"):
        cli.main([])
