"""Scenario validation of the vehicle and the road (camt_mpc.model.params): every refusal is a
ConfigError naming the field as the user wrote it, the offending value and what is allowed;
the road schedule's rules (start at 0, strictly increasing, inheritance, the grade step) and
the load torque of eq. (4) by hand. Written against the surviving mutants of ``mutmut``
(docs/testing.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import (
    RoadConditions,
    RoadSchedule,
    VehicleParams,
    check_keys,
    check_real,
)


def test_unknown_key_names_the_key_lists_the_allowed_and_suggests():
    with pytest.raises(ConfigError) as e:
        check_keys("road[1]", {"grade_rad": 0.0, "C_dd": 0.3}, ["grade_rad", "C_d", "C_r"])
    err = e.value
    assert err.field == "road[1].C_dd" and err.value == "C_dd"
    assert err.allowed == "a known key; allowed keys are grade_rad, C_d, C_r"
    assert err.choices == ("grade_rad", "C_d", "C_r")
    assert "did you mean 'C_d'?" in str(err)


def test_a_section_error_names_the_section_the_user_wrote():
    """A range error raised inside the dataclass is renamed from its default section to the
    caller's (once, at the start), keeping the value, the rule and the choices."""
    with pytest.raises(ConfigError) as e:
        VehicleParams.from_dict({"m_v": -1.0}, section="fleet[2].vehicle")
    assert e.value.field == "fleet[2].vehicle.m_v" and e.value.value == -1.0
    assert "-1" in str(e.value) and e.value.allowed in str(e.value)
    with pytest.raises(ConfigError) as e:
        RoadConditions.from_dict({"C_r": -0.5}, section="scenario.road.road")
    assert e.value.field == "scenario.road.road.C_r" and e.value.value == -0.5
    with pytest.raises(ConfigError) as e:
        VehicleParams.from_dict({"m_vv": 1.0}, section="car")
    assert e.value.field == "car.m_vv" and e.value.choices is not None


def test_road_schedule_rules_name_the_segment():
    ok = RoadConditions()
    with pytest.raises(ConfigError) as e:
        RoadSchedule(((0.0, ok), (-1.0, ok)))
    assert e.value.field == "road[1].t_start_s" and e.value.value == -1.0
    assert e.value.allowed == "a number >= 0"          # refused as negative, not as unordered
    with pytest.raises(ConfigError) as e:
        RoadSchedule(((0.0, ok), (2.0, ok), (2.0, ok)))
    assert e.value.field == "road[2].t_start_s" and e.value.value == 2.0
    assert e.value.allowed == "times strictly increasing"
    with pytest.raises(ConfigError) as e:
        RoadSchedule.from_list([{"t_start_s": 0.0}, {"t_start_s": -3.0}], section="sc.road")
    assert e.value.field == "sc.road[1].t_start_s" and e.value.value == -3.0
    assert e.value.allowed == "a number >= 0"
    with pytest.raises(ConfigError) as e:
        RoadSchedule.from_list([{"t_start_s": 0.0}, {"t_start_s": 1.0, "gradee": 0.1}])
    assert e.value.field == "road[1].gradee"
    with pytest.raises(ConfigError) as e:
        RoadSchedule.from_list([{"t_start_s": 0.0}, {"t_start_s": 1.0, "C_r": -1.0}],
                               section="sc.road")
    assert e.value.field == "sc.road[1].C_r"
    for bad in ([], (), {"t_start_s": 0.0}, 3):
        with pytest.raises(ConfigError) as e:
            RoadSchedule.from_list(bad)
        assert e.value.field == "road" and e.value.allowed == "a non-empty list of tables"
        assert e.value.value == bad and f"road = {bad!r} is not allowed" in str(e.value)


def test_schedule_lookup_inheritance_and_grade_step():
    a, b = RoadConditions(C_r=0.01), RoadConditions(C_r=0.02, grade_rad=0.05)
    s = RoadSchedule(((0.0, a), (1.0, b)))
    assert s.at(-1.0) == a and s.at(0.5) == a and s.at(1.0) == b and s.at(9.0) == b
    assert s.nominal == a and s.switch_times == (1.0,)
    lst = s.to_list()
    assert lst[0] == {"t_start_s": 0.0, **{k: getattr(a, k) for k in
                                           ("rho_air", "C_d", "A_f", "C_r", "grade_rad")}}
    assert RoadSchedule.from_list(lst) == s
    # keys missing in a later segment are inherited from the one before
    s2 = RoadSchedule.from_list([{"t_start_s": 0.0, "C_r": 0.03}, {"t_start_s": 2.0,
                                                                    "grade_rad": 0.1}])
    assert s2.at(3.0) == RoadConditions(C_r=0.03, grade_rad=0.1)
    # a grade step inside the first segment splits it; the segments stay sorted
    g = s.with_grade(0.2, 0.5)
    assert [t for t, _ in g.segments] == [0.0, 0.5, 1.0]
    assert g.at(0.2) == a and g.at(0.7) == RoadConditions(C_r=0.01, grade_rad=0.2)
    assert g.at(1.5) == RoadConditions(C_r=0.02, grade_rad=0.2)
    assert s.with_grade(0.2, 1.0).segments[0] == (0.0, a)


def test_load_torque_eq4_by_hand():
    v = VehicleParams()
    for grade in (0.0, 0.1, -0.05):
        road = RoadConditions(C_r=0.012, grade_rad=grade)
        rolling = 0.012 * math.cos(grade)
        assert v.w_load(road) == pytest.approx(v.m_v * v.g * v.r_w * (rolling + math.sin(grade)),
                                               rel=1e-12)


def _allowed(value, **rule):
    with pytest.raises(ConfigError) as e:
        check_real("sec.f", value, **rule)
    assert e.value.field == "sec.f"
    return e.value.allowed


def test_check_real_states_the_rule_it_applies():
    """The message of every refusal is the rule, exactly: the range with its open or closed
    lower end, the sign rules, the unit; the kind of value refused (not a number, a complex
    number, not finite) with the range when there is one and nothing after it otherwise."""
    assert _allowed(0.5, lo=0.5, hi=1.0, lo_open=True) == "a number in (0.5, 1]"
    assert check_real("sec.f", 0.5, lo=0.5, hi=1.0) == 0.5            # a closed end is allowed
    assert _allowed(0.4, lo=0.5, hi=1.0) == "a number in [0.5, 1]"
    assert _allowed(3.0, lo=1.0, hi=2.0, unit="m") == "a number in [1, 2] m"
    assert _allowed(0.5, lo=0.5, lo_open=True, unit="s") == "a number > 0.5 s"
    assert _allowed(0.4, lo=0.5) == "a number >= 0.5"
    assert _allowed(2.0, hi=1.0) == "a number <= 1"
    assert _allowed(0.0, positive=True) == "a number > 0"
    assert check_real("sec.f", 1e-300, positive=True) == 1e-300
    assert _allowed(-1e-300, nonnegative=True) == "a number >= 0"
    assert check_real("sec.f", 0.0, nonnegative=True) == 0.0
    assert _allowed(-1.0, nonnegative=True, hi=2.0) == "a number in [0, 2]"
    assert _allowed(0.0, positive=True, hi=2.0) == "a number in (0, 2]"
    assert _allowed("abc") == "a real number"
    assert _allowed("abc", lo=0.0, hi=1.0) == "a real number in [0, 1]"
    assert _allowed(1 + 2j) == "a real number, not a complex one"
    assert _allowed(1 + 2j, positive=True) == "a real number, not a complex one > 0"
    assert _allowed(True) == _allowed(np.bool_(False)) == "a real number"   # not "complex"
    assert _allowed(math.inf) == "a finite real number"
    assert _allowed(10**400) == "a finite real number"                # too large for a float
    assert _allowed(math.nan, lo=0.0, hi=1.0) == "a finite real number in [0, 1]"


def test_a_range_with_an_open_lower_end_is_honoured_by_the_section_check():
    """``_validate`` passes each range's ``lo_open`` on (the shipped ranges are all closed)."""
    from dataclasses import dataclass

    from camt_mpc.model.params import ROAD_RANGES, VEHICLE_RANGES, _validate

    assert not any(r[3] for r in (*ROAD_RANGES.values(), *VEHICLE_RANGES.values()))

    @dataclass
    class Gap:
        a: float = 0.0

    with pytest.raises(ConfigError) as e:
        _validate(Gap(), "gap", {"a": (0.0, 1.0, "m", True)})
    assert e.value.field == "gap.a" and e.value.allowed == "a number in (0, 1] m"
    g = Gap(1)
    _validate(g, "gap", {"a": (0.0, 1.0, "m", True)})
    assert g.a == 1.0 and isinstance(g.a, float)
