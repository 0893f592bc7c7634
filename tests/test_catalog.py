"""``camt-mpc scenarios``, ``scenarios --show`` and ``controllers`` (issue 19, item 3); the
printed TOML of a scenario loads back to an equal configuration."""

from __future__ import annotations

import json
import tomllib

import pytest

import camt_mpc as cm
from camt_mpc.cli import main
from camt_mpc.sim.closed_loop import CONTROLLER_KINDS
from camt_mpc.sim.config import ScenarioConfig
from camt_mpc.sim.loader import SHIPPED_SCENARIOS, load_scenario, scenario_from_dict
from camt_mpc.sim.scenario_toml import scenario_to_toml, toml_value

EDITED = """[scenario]
base = "scenario2"
name = "edited"
[plant]
m_v = 1300.0
[controller]
time_budget_ms = 5.0
R_weight = 2e-4
[observer]
gains = "explicit"
L = [[-1.0, 2.0, 30.0], [-1.5, 2.5, 31.0]]
[baseline]
u_max = 80.0
period_s = 0.01
[simulation]
noise_std = 0.01
seed = 7
"""


def test_scenarios_lists_every_shipped_name_with_its_description(capsys):
    assert main(["scenarios"]) == 0
    out, err = capsys.readouterr()
    lines = out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == list(SHIPPED_SCENARIOS)
    for name, line in zip(SHIPPED_SCENARIOS, lines, strict=True):
        assert load_scenario(name).description in line
    assert err == ""
    assert cm.scenarios()["scenario2"] == load_scenario("scenario2").description


def test_controllers_lists_the_registry(capsys):
    assert main(["controllers"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [ln.split()[0] for ln in lines]
    assert names[:len(CONTROLLER_KINDS)] == list(CONTROLLER_KINDS)
    assert all(len(ln.split(None, 1)) == 2 for ln in lines)    # one description each


@pytest.mark.parametrize("source", [*SHIPPED_SCENARIOS, "edited"])
def test_show_prints_every_key_and_loads_back_equal(source, tmp_path, capsys):
    if source == "edited":
        path = tmp_path / "edited.toml"
        path.write_text(EDITED)
        source = str(path)
    assert main(["scenarios", "--show", source]) == 0
    text = capsys.readouterr().out
    cfg = load_scenario(source)
    again = tmp_path / "again.toml"
    again.write_text(text)
    assert load_scenario(again) == cfg
    data = tomllib.loads(text)
    full = cfg.to_dict()
    for section, table in full.items():       # every key is there (None ones as comments)
        if isinstance(table, dict):
            for key, value in table.items():
                if value is None or (section, key) == ("reference", "wheel_radius_m"):
                    assert f"# {key} = " in text, (section, key)
                else:
                    assert data[section][key] == json.loads(json.dumps(value)), (section, key)


def test_defaults_are_written_too():
    """A scenario of pure defaults: every section and key is printed, and loads back."""
    cfg = ScenarioConfig()
    data = tomllib.loads(scenario_to_toml(cfg))
    assert set(data) >= {"scenario", "vehicle", "road", "reference", "initial", "controller",
                         "observer", "baseline", "simulation"}
    assert scenario_from_dict(data) == cfg


def test_toml_values():
    assert toml_value(True) == "true" and toml_value(3) == "3"
    assert toml_value(0.1) == "0.1" and toml_value(float("inf")) == "inf"
    assert toml_value('a "b"') == '"a \\"b\\""'
    assert tomllib.loads("x = " + toml_value([[1.0, 2.5e-300], [3, -4]]))["x"] == [
        [1.0, 2.5e-300], [3, -4]]
    with pytest.raises(TypeError):
        toml_value(None)


def test_show_of_a_bad_name_exits_2(capsys):
    assert main(["scenarios", "--show", "scenario3"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "did you mean 'scenario" in err
