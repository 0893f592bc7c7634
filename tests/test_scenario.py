"""Scenario files: shipped values, overrides, and clear errors (issue 3, item 5)."""

from __future__ import annotations

import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.paper import PAPER_L
from camt_mpc.sim.config import load_scenario, scenario_from_dict
from camt_mpc.study.reproduce import paper_box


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
        assert s.observer.theta_auto     # computed from the scenario; reproduce: +-0.58
        assert paper_box(s).observer.theta_bounds == (-0.58, 0.58)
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


def test_unknown_name_lists_the_shipped_scenarios():
    with pytest.raises(ConfigError) as exc:
        load_scenario("scenario3")
    assert exc.value.field == "scenario"
    msg = str(exc.value)
    assert "scenario1, scenario2, udds" in msg and "did you mean 'scenario" in msg


def test_unknown_key_suggests_the_closest():
    with pytest.raises(ConfigError, match="did you mean 'solver'") as exc:
        scenario_from_dict({"controller": {"solvr": "ipm"}})
    assert exc.value.field == "controller.solvr"
    with pytest.raises(ConfigError, match="did you mean 'controller'"):
        scenario_from_dict({"controler": {}})
    with pytest.raises(ConfigError, match="did you mean 'ipm'"):
        scenario_from_dict({"controller": {"solver": "ipn"}})


def test_any_shipped_scenario_is_a_base():
    cfg = scenario_from_dict({"scenario": {"base": "udds", "name": "udds-short"},
                              "simulation": {"t_end_s": 10.0}})
    udds = load_scenario("udds")
    assert cfg.name == "udds-short" and cfg.simulation.t_end_s == 10.0
    assert cfg.reference == udds.reference and cfg.observer == udds.observer
    assert cfg.simulation.dt_s == udds.simulation.dt_s
    with pytest.raises(ConfigError, match="did you mean 'udds'") as exc:
        scenario_from_dict({"scenario": {"base": "uds"}})
    assert exc.value.field == "scenario.base"


def test_sections_validate_themselves_on_replace():
    from dataclasses import replace

    from camt_mpc.sim.config import ControllerConfig, ObserverConfig, ScenarioConfig

    cfg = load_scenario("scenario1")
    with pytest.raises(ConfigError) as exc:
        replace(cfg.controller, alpha=1.0)
    assert exc.value.field == "controller.alpha"
    with pytest.raises(ConfigError) as exc:
        ObserverConfig(gains="explicit")
    assert exc.value.field == "observer.L"
    with pytest.raises(ConfigError) as exc:   # cross-section: T on the dt grid
        replace(cfg, controller=replace(cfg.controller, T=0.0105))
    assert exc.value.field == "simulation.dt_s"
    with pytest.raises(ConfigError) as exc:
        replace(cfg, simulation=replace(cfg.simulation, t_end_s=1.005))
    assert exc.value.field == "simulation.t_end_s"
    assert ControllerConfig(eps="none").eps is None
    # integers become floats, on construction and on replace (200 == 200.0 would not see it)
    assert type(ControllerConfig(u_max=200).u_max) is float
    assert type(replace(cfg.controller, u_max=150, alpha=0.5).u_max) is float
    assert type(replace(cfg.controller, q_min=1).q_min) is float
    assert type(replace(cfg.simulation, t_end_s=2).t_end_s) is float
    assert type(replace(cfg.vehicle, m_v=1200).m_v) is float
    assert all(type(v) is float for v in replace(cfg.controller,
                                                  state_scale=(50, 5, 1)).state_scale)
    assert ScenarioConfig().to_dict()["controller"]["solver"] == "ipm"


def test_to_dict_round_trips():
    for name in ("scenario1", "scenario2", "udds"):
        cfg = load_scenario(name)
        d = cfg.to_dict()
        ref = d["reference"]
        ref.pop("wheel_radius_m", None)
        assert scenario_from_dict(d) == cfg
