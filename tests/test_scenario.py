"""Scenario files: shipped values, overrides, and clear errors (issue 3, item 5)."""

from __future__ import annotations

import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.paper import PAPER_L
from camt_mpc.sim.config import load_scenario, scenario_from_dict


def test_shipped_scenarios_hold_the_paper_values():
    s1, s2 = load_scenario("scenario1"), load_scenario("scenario2")
    assert s1.reference.steps == ((0.0, 18.0),)
    assert s2.reference.steps == ((0.0, 18.0), (2.0, 25.0))
    for s in (s1, s2):
        assert s.initial.state == (200.0, 13.0, 0.0)
        assert s.road.switch_times == (1.0,)
        assert s.road.at(1.0).rho_air == 1.4 and s.road.at(1.0).C_d == 0.4
        assert s.road.at(1.0).A_f == 2.6 and s.road.at(0.5).A_f == 2.7
        assert s.controller.T == 0.01 and s.controller.u_max == 100.0
        assert s.observer.theta_bounds == (-0.58, 0.58)
        assert s.observer.gains == "paper"
    assert PAPER_L[0] == (135.2528, 483.3522, -0.0569)


def test_override_from_base():
    cfg = scenario_from_dict({"scenario": {"base": "scenario2", "name": "mine"},
                              "controller": {"u_max": 200.0}})
    assert cfg.name == "mine" and cfg.controller.u_max == 200.0
    assert cfg.reference.steps[-1] == (2.0, 25.0)


@pytest.mark.parametrize("data,field", [
    ({"controler": {}}, "scenario file.controler"),
    ({"controller": {"alpha": 1.5}}, "controller.alpha"),
    ({"controller": {"u_max": -1}}, "controller.u_max"),
    ({"controller": {"solver": "scs"}}, "controller.solver"),
    ({"controller": {"eps": 0.3}}, "controller.eps"),
    ({"vehicle": {"k_f": 0}}, "vehicle.k_f"),
    ({"simulation": {"dt_s": 0.003}}, "simulation.dt_s"),
    ({"reference": {"omega_w": [[0.0, 18.0], [2.005, 25.0]]}}, "reference.omega_w[1][0]"),
    ({"observer": {"theta_bounds": [0.5, 0.1]}}, "observer.theta_bounds"),
    ({"road": [{"t_start_s": 0.0, "rho_air": "dense"}]}, "road[0].rho_air"),
    ({"scenario": {"base": "scenario9"}}, "scenario.base"),
])
def test_bad_values_name_the_field(data, field):
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict(data)
    assert exc.value.field == field


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="scenario file"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller\nT = 0.01\n")
    with pytest.raises(ConfigError, match="valid TOML"):
        load_scenario(bad)
