"""The controller registry from outside the package (issue 19, item 2).

``tests/camt_plugin_laws.py`` registers ``zero-torque`` and ``fixed-gain`` with
``camt_mpc.register_controller``, as a user's module would; they run through ``simulate``,
``compare``, a campaign (local process pool and dask workers, which import the plugin
themselves) and the command line (``--plugin``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import camt_mpc as cm
from camt_mpc.cli import main
from camt_mpc.errors import ConfigError
from camt_mpc.sim import registry
from camt_mpc.sim.closed_loop import CONTROLLER_KINDS

HERE = Path(__file__).resolve().parent
SHORT = '[scenario]\nbase = "scenario1"\nname = "short"\n[simulation]\nt_end_s = 0.1\n'


@pytest.fixture(scope="module")
def plugin():
    import camt_plugin_laws

    return camt_plugin_laws


@pytest.fixture()
def short(tmp_path) -> Path:
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    return p


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE.parent / "src"), str(HERE),
                                         env.get("PYTHONPATH", "")])
    return env


def test_builtins_are_registered_first_and_plugins_after(plugin):
    names = registry.controller_names()
    assert names[:len(CONTROLLER_KINDS)] == CONTROLLER_KINDS
    assert {"zero-torque", "fixed-gain"} <= set(names[len(CONTROLLER_KINDS):])
    entry = registry.get_controller("fixed-gain")
    assert entry.module == "camt_plugin_laws"
    assert entry.description.startswith("the baseline's constant gain")   # docstring line
    assert cm.controllers()["zero-torque"] == "no correction torque: u = 0 N m"
    assert registry.plugin_modules(["zero-torque", "proposed"])[-1] == "camt_plugin_laws"


def test_unknown_names_and_bad_registrations_are_clear_errors(plugin):
    with pytest.raises(ConfigError, match="did you mean 'zero-torque'"):
        registry.get_controller("zero-torqe")
    with pytest.raises(ConfigError, match="did you mean 'proposed'"):
        registry.check_controller_names(["proposd"])
    with pytest.raises(ConfigError, match="not yet registered"):
        cm.register_controller("zero-torque", lambda setup, solver=None, tol=None: None)
    for bad in ("", " x", "a,b", 3):
        with pytest.raises(ConfigError, match="controller name"):
            cm.register_controller(bad, lambda setup, solver=None, tol=None: None)
    with pytest.raises(ConfigError, match="a callable"):
        cm.register_controller("not-callable", 42)
    with pytest.raises(ConfigError, match="--plugin"):
        registry.load_plugin("camt_no_such_plugin_module")


def test_decorator_replace_and_unregister():
    def factory(setup, solver=None, tol=None):
        """first line\n\nmore"""

    assert cm.register_controller("tmp-law")(factory) is factory
    assert registry.get_controller("tmp-law").description == "first line"
    cm.register_controller("tmp-law", factory, "again", replace=True)
    assert registry.get_controller("tmp-law").description == "again"
    registry.unregister_controller("tmp-law")
    assert "tmp-law" not in registry.controller_names()


def test_plugin_controllers_run_in_simulate(plugin, short):
    setup = cm.build(cm.load_scenario(short))
    zero = cm.simulate(setup, "zero-torque")
    assert zero.controller == "zero-torque" and np.all(zero.data["u"] == 0.0)
    fixed = cm.simulate(setup, "fixed-gain")
    K, u_max = np.asarray(setup.config.baseline.K), setup.config.controller.u_max
    d = fixed.data
    # at every sample instant the held input is sat(K xhat) of that instant's estimate
    T, dt = setup.config.controller.T, setup.config.simulation.dt_s
    idx = np.arange(0, len(d["t"]) - 1, int(round(T / dt)))
    xhat = np.stack([d["xhat1"], d["xhat2"], d["xhat3"]])[:, idx]
    assert np.allclose(d["u"][idx], np.clip(K @ xhat, -u_max, u_max), rtol=1e-12, atol=1e-12)
    assert np.any(d["u"] != 0.0)


def test_plugin_controllers_run_in_compare(plugin, short, tmp_path):
    rows = cm.compare([str(short)], ["zero-torque", "baseline"], tmp_path / "cmp",
                      figures=False)
    assert [r["controller"] for r in rows] == ["zero-torque", "baseline"]
    assert rows[0]["peak_u_Nm"] == 0.0 and rows[1]["peak_u_Nm"] > 0.0


def test_plugin_controllers_run_in_a_local_campaign(plugin, short, tmp_path):
    from camt_mpc.study.campaign import CampaignSpec, run_campaign

    spec = CampaignSpec(base=str(short), runs=2, controllers=("zero-torque", "fixed-gain"))
    rows = run_campaign(spec, jobs=2)
    assert [(r["run"], r["controller"]) for r in rows] == [
        (0, "zero-torque"), (0, "fixed-gain"), (1, "zero-torque"), (1, "fixed-gain")]
    assert all(r["max_abs_u_Nm"] == 0.0 for r in rows if r["controller"] == "zero-torque")


@pytest.mark.slow
def test_plugin_controllers_run_on_dask_workers(plugin, short):
    """dask's LocalCluster workers are new processes: they import the plugin themselves."""
    pytest.importorskip("dask.distributed")
    from camt_mpc.study.campaign import CampaignSpec, run_campaign

    spec = CampaignSpec(base=str(short), runs=1, controllers=("zero-torque",))
    rows = run_campaign(spec, jobs=1, executor="dask")
    assert len(rows) == 1 and rows[0]["max_abs_u_Nm"] == 0.0


@pytest.mark.slow
def test_plugin_option_of_the_cli(short, tmp_path):
    """In a fresh process: the name is refused without --plugin (exit 2, one line), accepted
    with it (simulate and controllers)."""
    cmd = [sys.executable, "-m", "camt_mpc.cli"]
    out = tmp_path / "o"
    refused = subprocess.run([*cmd, "simulate", str(short), "--controllers", "zero-torque",
                              "--out", str(out), "--no-figures"],
                             capture_output=True, text=True, env=_env(), timeout=300)
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1
    assert "zero-torque" in refused.stderr and "Traceback" not in refused.stderr
    ok = subprocess.run([*cmd, "simulate", str(short), "--plugin", "camt_plugin_laws",
                         "--controllers", "zero-torque,baseline", "--out", str(out),
                         "--no-figures"], capture_output=True, text=True, env=_env(),
                        timeout=300)
    assert ok.returncode == 0, ok.stderr[-2000:]
    metrics = json.loads((out / "zero-torque" / "metrics.json").read_text())
    assert metrics["max_abs_u_Nm"] == 0.0
    listed = subprocess.run([*cmd, "controllers", "--plugin", "camt_plugin_laws"],
                            capture_output=True, text=True, env=_env(), timeout=300)
    assert listed.returncode == 0 and "zero-torque" in listed.stdout
    bad = subprocess.run([*cmd, "controllers", "--plugin", "camt_no_such_module"],
                         capture_output=True, text=True, env=_env(), timeout=300)
    assert bad.returncode == 2 and "--plugin" in bad.stderr and "Traceback" not in bad.stderr


def test_plugin_controllers_in_a_cli_campaign(plugin, short, tmp_path, capsys):
    code = main(["campaign", "--base", str(short), "--runs", "1", "--jobs", "1",
                 "--controllers", "zero-torque", "--plugin", "camt_plugin_laws",
                 "--out", str(tmp_path / "c"), "--no-figures", "--quiet"])
    assert code == 0
    assert "zero-torque" in capsys.readouterr().out
