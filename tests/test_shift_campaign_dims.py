"""Driveline dimensions of the shift campaign and the per-dimension summary (docs/shift.md 18)."""

from __future__ import annotations

import pytest

from camt_mpc.errors import ConfigError
from camt_mpc.sim.loader import load_scenario
from camt_mpc.study.shift_campaign import (
    DRIVELINE_DIMS,
    ShiftCampaignSpec,
    draw_shift,
)
from camt_mpc.study.shift_campaign_dims import format_by_dimension, summarise_by_dimension


@pytest.mark.parametrize("key,value,name", [
    ("lash_rad", (0.02, 0.01), "campaign.lash_rad[1]"),
    ("lash_rad", (0.0, 0.9), "campaign.lash_rad[1]"),
    ("motor_time_constant_s", (0.0, 0.01), "campaign.motor_time_constant_s[0]"),
    ("motor_rate_limit_Nm_per_s", "fast", "campaign.motor_rate_limit_Nm_per_s"),
    ("motor_rate_limit_Nm_per_s", (1000.0, float("nan")), "campaign.motor_rate_limit_Nm_per_s[1]"),
])
def test_bad_driveline_ranges_name_the_field(key, value, name):
    with pytest.raises(ConfigError) as e:
        ShiftCampaignSpec(**{key: value})
    assert e.value.field == name


def test_driveline_draws_are_seeded_in_range_and_reach_the_plant():
    spec = ShiftCampaignSpec(base="upshift-lash", runs=4, seed=3)
    base = load_scenario("upshift-lash")
    for k in range(4):
        cfg, drawn = draw_shift(spec, base, k)
        cfg2, drawn2 = draw_shift(spec, base, k)
        assert drawn == drawn2
        for d in DRIVELINE_DIMS:
            lo, hi = getattr(spec, d)
            assert lo <= drawn[d] <= hi
            if d == "can_delay_s":      # one delay for both directions of the link
                assert cfg.driveline.measurement_delay_s == drawn[d]
                assert cfg.driveline.command_delay_s == drawn[d]
            else:
                assert getattr(cfg.driveline, d) == drawn[d]
        assert cfg.driveline.sensor_counts_per_rev == base.driveline.sensor_counts_per_rev
        # the run starts with the lash closed on the loaded side
        phi = cfg.initial.state[2]
        assert abs(phi) >= 0.5 * drawn["lash_rad"]


def test_ideal_base_draws_no_driveline_and_keeps_the_other_draws():
    spec = ShiftCampaignSpec(base="upshift", runs=2, seed=0)
    base = load_scenario("upshift")
    cfg, drawn = draw_shift(spec, base, 1)
    assert all(drawn[d] is None for d in DRIVELINE_DIMS)
    assert not cfg.driveline.active
    dl = load_scenario("upshift-lash")
    _, drawn_dl = draw_shift(ShiftCampaignSpec(base="upshift-lash", seed=0), dl, 1)
    for k in ("direction", "speed_kmh", "accel_m_s2", "m_v", "grade_rad"):
        assert drawn[k] == drawn_dl[k]      # the driveline values come after in the stream


def _row(c, lash, done, aborted=False, eng=1, out=0, dur=0.5):
    return {"controller": c, "lash_rad": lash, "m_v": 1000.0 + 100 * lash,
            "completed": done, "aborted": aborted, "engagements": eng,
            "engagements_outside_window": out, "shift_duration_s": dur if done else None,
            "torque_gap_s": 0.3, "engagement_speed_diff_rad_s": 0.1, "peak_jerk_m_s3": 12.0,
            "time_sync_s": 0.1}


def test_summary_by_dimension_counts_every_run_once_per_dimension():
    rows = [_row("a", x / 10, done=x < 7, aborted=x >= 7, eng=int(x < 7)) for x in range(10)]
    rows += [_row("b", x / 10, done=True, dur=0.4 + x / 100) for x in range(10)]
    s = summarise_by_dimension(rows, bins=5)
    assert set(s) == {"a", "b"}
    assert set(s["a"]) == {"lash_rad", "m_v"}      # only the drawn dimensions
    bins = s["a"]["lash_rad"]
    assert sum(b["runs"] for b in bins) == 10
    assert bins[-1]["completed_rate"] == 0.0 and bins[-1]["abort_rate"] == 1.0
    assert bins[0]["completed_rate"] == 1.0 and bins[0]["inside_window_share"] == 1.0
    assert s["b"]["lash_rad"][-1]["shift_duration_s"]["max"] == pytest.approx(0.49)
    assert "a by lash_rad" in format_by_dimension(s)
