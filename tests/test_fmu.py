"""The FMI 2.0 co-simulation FMU of the ECU step (``camt-mpc export --fmu``): FMPy validation,
the model description, recompiling from ``sources/``, an FMPy closed loop with the Python plant
against the ctypes ECU step and the Python runs, bad input, and the FMI calling rules."""

from __future__ import annotations

import math
import shutil
import subprocess
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
fmpy = pytest.importorskip("fmpy", reason="fmpy is not installed (pip install camt-mpc[fmu])")

from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from camt_mpc.export.fmu import model_identifier, write_fmu  # noqa: E402
from camt_mpc.export.fmu_loop import FMPyECU, ecu_closed_loop  # noqa: E402

INTERP_TOL_NM = 0.1
"""|T_m| difference (N m) allowed between the FMU loop and the Python runs: the ECU sees the
measurement at the samples only and interpolates it linearly over the period, the Python loop
evaluates it at every RK4 stage (measured: 0.030 N m at most, benchmarks/fmu_equality.py)."""


def _setup(name: str, t_end: float | None = None):
    cfg = load_scenario(name)
    if t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end))
    return build(cfg)


@pytest.fixture(scope="module")
def scen2():
    return _setup("scenario2", 3.0)


@pytest.fixture(scope="module")
def fmu2(scen2, tmp_path_factory):
    return write_fmu(scen2, tmp_path_factory.mktemp("fmu"))


def test_fmu_validates_with_fmpy(fmu2):
    assert validate_fmu(str(fmu2)) == []


def test_model_description_units_causality_step(fmu2, scen2):
    md = fmpy.read_model_description(str(fmu2))
    ident = model_identifier("scenario2")
    assert md.fmiVersion == "2.0" and md.modelExchange is None
    cs = md.coSimulation
    assert cs.modelIdentifier == ident
    assert cs.canHandleVariableCommunicationStepSize is False
    assert cs.canBeInstantiatedOnlyOncePerProcess is True
    assert float(md.defaultExperiment.stepSize) == scen2.config.controller.T
    assert {u.name for u in md.unitDefinitions} >= {"N.m", "rad/s", "rad", "s"}
    v = {x.name: x for x in md.modelVariables}
    for name, caus, unit in [("omega_w", "input", "rad/s"), ("omega_w_ref", "input", "rad/s"),
                             ("T_m", "output", "N.m"), ("u", "output", "N.m"),
                             ("xhat[3]", "output", "rad"), ("xhat0[1]", "parameter", "rad/s"),
                             ("T_s", "local", "s")]:
        assert (v[name].causality, v[name].unit) == (caus, unit), name
    assert v["status"].type == "Integer" and v["status"].causality == "output"
    assert float(v["T_s"].start) == scen2.config.controller.T
    with zipfile.ZipFile(fmu2) as z:
        names = set(z.namelist())
    assert f"binaries/linux64/{ident}.so" in names
    srcs = {f for f in names if f.startswith("sources/") and f.endswith(".c")}
    files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert {f"sources/{f}" for f in files} == srcs
    assert "sources/camt_fmu.c" in srcs and "sources/fmi2Functions.h" in names


def test_sources_recompile_strict(fmu2, tmp_path):
    from camt_mpc.export.package import CFLAGS

    with zipfile.ZipFile(fmu2) as z:
        z.extractall(tmp_path)
    srcs = sorted(str(p) for p in (tmp_path / "sources").glob("*.c"))
    so = tmp_path / "again.so"
    res = subprocess.run(["gcc", *CFLAGS, "-fPIC", "-shared", "-o", str(so), *srcs, "-lm"],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                        text=True, check=False).stdout
    for fn in ("fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal",
               "fmi2FreeInstance", "fmi2GetTypesPlatform"):
        assert fn in nm, fn
    assert "malloc" not in (tmp_path / "sources" / "camt_fmu.c").read_text()


def test_fmu_loop_equals_the_c_ecu_step(fmu2, scen2):
    """FMPy stepping the FMU gives the torque of camt_step called through ctypes: the FMU
    wraps the same C (same compiler flags, same machine)."""
    with FMPyECU(fmu2) as ecu:
        t, T_fmu, z_fmu = ecu_closed_loop(scen2, ecu)
        samples, fallbacks = ecu.get("samples", "fallbacks")
    t_c, T_c, _ = ecu_closed_loop(scen2)
    assert samples == len(t) == len(t_c) == 300 and fallbacks == 0
    assert np.all(np.isfinite(T_fmu))
    assert np.max(np.abs(T_fmu - T_c)) <= 1e-9 * scen2.config.controller.u_max


@pytest.mark.parametrize("kind", ["proposed-c", pytest.param("proposed", marks=pytest.mark.slow)])
def test_fmu_loop_reproduces_the_python_run(fmu2, scen2, kind):
    """The FMPy loop with the Python plant against the Python closed loop (its observer sees
    the plant at every RK4 stage): within the interpolation of the sampled measurement."""
    with FMPyECU(fmu2) as ecu:
        t, T_fmu, z_fmu = ecu_closed_loop(scen2, ecu)
    d = simulate(scen2, scen2.make_controller(kind)).data
    T_py = np.interp(t, d["t"], d["T_m"])
    err = np.abs(T_fmu - T_py)
    assert np.max(err) <= INTERP_TOL_NM
    assert np.max(np.abs(z_fmu[:, 1] - np.interp(t, d["t"], d["omega_w"]))) <= 1e-3


def test_bad_input_gives_safe_torque_status_and_a_log(fmu2, scen2):
    ref = float(scen2.config.reference.at(0.0))
    T = scen2.config.controller.T
    log: list = []
    with FMPyECU(fmu2, log) as ecu:
        w = float(scen2.config.initial.state[1])
        for k in range(5):
            ecu(k * T, w, ref, 0.0)
        for k, (wm, r) in enumerate([(math.nan, ref), (math.inf, ref), (w, math.nan),
                                     (w, 1e6), (-math.inf, -math.inf)], start=5):
            n_warn = sum(1 for s, c, _ in log if c == "logStatusWarning")
            T_m = ecu(k * T, wm, r, 0.0)
            status, T_ref, u_max, bad = ecu.get("status", "T_m_ref", "u_max", "bad_inputs")
            assert math.isfinite(T_m) and abs(T_m - T_ref) <= u_max
            if not math.isfinite(wm):
                assert status & 8 and T_m == T_ref          # u = 0: the feed-forward alone
            if not (math.isfinite(r) and r < 1e5):
                assert status & 16
            assert bad == k - 4
            assert sum(1 for s, c, _ in log if c == "logStatusWarning" and s == 1) == n_warn + 1
        assert ecu(10 * T, w, ref, 0.0) == pytest.approx(ecu.get("T_m")[0])
        assert ecu.get("status")[0] & 24 == 0               # recovers on good input


def test_fixed_step_one_instance_guid_and_parameters(fmu2, scen2):
    from fmpy.fmi2 import FMU2Slave

    T = scen2.config.controller.T
    log: list = []
    with FMPyECU(fmu2, log) as ecu:
        with pytest.raises(FMICallException):
            ecu.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=T / 2)
        assert any(c == "logStatusError" and "communicationStepSize" in m for _, c, m in log)
        md = fmpy.read_model_description(str(fmu2))
        second = FMU2Slave(guid=md.guid, unzipDirectory=ecu._dir, instanceName="b",
                           modelIdentifier=md.coSimulation.modelIdentifier)
        with pytest.raises(Exception, match="instantiate"):
            second.instantiate()                            # static memory: one instance
    ext = fmpy.extract(str(fmu2))
    wrong = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=ext,
                      instanceName="w", modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception, match="instantiate"):
        wrong.instantiate()
    shutil.rmtree(ext, ignore_errors=True)


def test_initial_estimate_parameter(fmu2, scen2):
    """xhat0 (a fixed parameter) is the estimate of the first sample: no INITIAL branch."""
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(fmu2))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ext = fmpy.extract(str(fmu2))
    s = FMU2Slave(guid=md.guid, unzipDirectory=ext, instanceName="x",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    try:
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        x0 = [2.0, -0.5, 0.01]
        s.setReal([vr[f"xhat0[{i}]"] for i in (1, 2, 3)], x0)
        s.exitInitializationMode()
        with pytest.raises(FMICallException):               # fixed after initialisation
            s.setReal([vr["xhat0[1]"]], [0.0])
        s.setReal([vr["omega_w"], vr["omega_w_ref"]],
                  [float(scen2.config.initial.state[1]), 18.0])
        s.doStep(currentCommunicationPoint=0.0,
                 communicationStepSize=scen2.config.controller.T)
        assert s.getReal([vr[f"xhat[{i}]"] for i in (1, 2, 3)]) == x0
        assert s.getInteger([vr["status"]])[0] & 4 == 0
        s.terminate()
        s.freeInstance()
    finally:
        shutil.rmtree(ext, ignore_errors=True)


@pytest.mark.slow
def test_cli_export_fmu(tmp_path):
    from camt_mpc.cli import main

    assert main(["export", "scenario1", "--fmu", "--out", str(tmp_path), "--quiet"]) == 0
    fmu = tmp_path / f"{model_identifier('scenario1')}.fmu"
    assert validate_fmu(str(fmu)) == []
    assert validate_fmu(str(tmp_path / "camt_plant_scenario1.fmu")) == []
    from camt_mpc.export.package import package_files

    data = package_files(_setup("scenario1"))["camt_data.c"]      # the scenario's data
    assert (tmp_path / "camt_data.c").read_text() == data
    with zipfile.ZipFile(fmu) as z:
        assert z.read("sources/camt_data.c").decode() == data


def test_fmpy_simulate_fmu_default_experiment(fmu2, scen2):
    """FMPy's own master runs the FMU with the default experiment (step T, open loop on the
    start inputs); a communication step other than T is refused."""
    T = scen2.config.controller.T
    r = fmpy.simulate_fmu(str(fmu2), stop_time=0.5, output=["T_m", "status", "samples"])
    assert len(r) == 51 and r["samples"][-1] == 50
    assert np.all(np.isfinite(r["T_m"])) and r["status"][0] == 128
    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(str(fmu2), stop_time=0.1, output_interval=T / 2)


@pytest.mark.parametrize("name, ident", [("scenario2", "camt_mpc_scenario2"),
                                         ("/x/my test-2.toml", "camt_mpc_my_test_2"),
                                         ("2nd", "camt_mpc_2nd")])
def test_model_identifier_is_a_c_identifier(name, ident):
    assert model_identifier(name) == ident


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", [{"m_v": 1500.0, "J_w": 6.0}, {"k_f": 4500.0, "c_f": 60.0}])
def test_fmu_other_vehicle(vehicle, tmp_path):
    """Another vehicle (the data are generated for it): valid FMU, FMPy loop = ctypes loop, and
    within the interpolation tolerance of the Python proposed-c run."""
    cfg = load_scenario("scenario2")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=2.5),
                  vehicle=replace(cfg.vehicle, **vehicle))
    setup = build(cfg)
    fmu = write_fmu(setup, tmp_path)
    assert validate_fmu(str(fmu)) == []
    with FMPyECU(fmu) as ecu:
        t, T_fmu, _ = ecu_closed_loop(setup, ecu)
    _, T_c, _ = ecu_closed_loop(setup)
    assert np.max(np.abs(T_fmu - T_c)) <= 1e-9 * cfg.controller.u_max
    d = simulate(setup, setup.make_controller("proposed-c")).data
    assert np.max(np.abs(T_fmu - np.interp(t, d["t"], d["T_m"]))) <= INTERP_TOL_NM


def test_reset_restarts_the_controller(fmu2, scen2):
    """fmi2Reset returns the static state to the instantiated one: the same inputs give the
    same torques again."""
    T = scen2.config.controller.T
    ref, w = float(scen2.config.reference.at(0.0)), float(scen2.config.initial.state[1])
    with FMPyECU(fmu2) as ecu:
        def run():
            return [ecu(k * T, w + 0.1 * k, ref, 0.0) for k in range(20)]
        first = run()
        ecu.slave.reset()
        ecu.slave.setupExperiment(startTime=0.0)
        ecu.slave.enterInitializationMode()
        ecu.slave.exitInitializationMode()
        assert ecu.get("samples", "status") == [0, 128]
        assert run() == first


def test_instantiate_returns_null_on_bad_arguments(fmu2):
    """fmi2Instantiate through ctypes: model exchange, an empty name, NULL callbacks and a
    wrong GUID give NULL; the correct call gives an instance."""
    import ctypes

    from camt_mpc.export.fmu_loop import _LOG_SINKS, _log_callbacks

    md = fmpy.read_model_description(str(fmu2))
    ext = fmpy.extract(str(fmu2))
    try:
        lib = ctypes.CDLL(f"{ext}/binaries/linux64/{md.coSimulation.modelIdentifier}.so")
        inst = lib.fmi2Instantiate
        inst.restype = ctypes.c_void_p
        inst.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                         ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
        cb = ctypes.addressof(_log_callbacks())
        guid = md.guid.encode()
        log: list = []
        _LOG_SINKS[0] = log
        try:
            assert inst(b"a", 0, guid, b"", cb, 0, 0) is None           # model exchange
            assert inst(b"", 1, guid, b"", cb, 0, 0) is None            # empty name
            assert inst(b"a", 1, guid, b"", None, 0, 0) is None         # no callbacks
            assert inst(b"a", 1, b"{x}", b"", cb, 0, 0) is None         # wrong GUID
            assert len(log) == 3 and all(c == "logStatusError" for _, c, _ in log)
            c = inst(b"a", 1, guid, b"", cb, 0, 0)
            assert c is not None
            lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
            lib.fmi2FreeInstance(c)
        finally:
            _LOG_SINKS[0] = None
    finally:
        shutil.rmtree(ext, ignore_errors=True)


def test_plant_fmu_makes_the_loop_portable(fmu2, scen2, tmp_path):
    """The plant (2) as a second FMU: valid, and the loop of the two FMUs stepped by FMPy
    equals the controller with the Python plant (same RK4, same expression order)."""
    from camt_mpc.export.fmu_loop import two_fmu_closed_loop
    from camt_mpc.export.plant_fmu import write_plant_fmu

    plant = write_plant_fmu(scen2, tmp_path)
    assert validate_fmu(str(plant)) == []
    md = fmpy.read_model_description(str(plant))
    v = {x.name: x for x in md.modelVariables}
    assert (v["T_m"].causality, v["T_m"].unit) == ("input", "N.m")
    assert (v["omega_w"].causality, v["omega_w"].unit) == ("output", "rad/s")
    t, T_m, z = two_fmu_closed_loop(scen2, fmu2, plant)
    t_c, T_c, z_c = ecu_closed_loop(scen2)
    assert len(t) == len(t_c) == 300
    assert np.max(np.abs(T_m - T_c)) <= 1e-9 * scen2.config.controller.u_max
    assert np.max(np.abs(z - z_c)) <= 1e-9 * np.max(np.abs(z_c))
    r = fmpy.simulate_fmu(str(plant), stop_time=0.05, output=["omega_w"])
    assert r["omega_w"][0] == scen2.config.initial.state[1]
    with pytest.raises(FMICallException):                # not a multiple of dt_s
        fmpy.simulate_fmu(str(plant), stop_time=0.01,
                          output_interval=1.5 * scen2.config.simulation.dt_s)
