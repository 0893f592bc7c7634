"""Settling that means settled (issue 20, item 4): the last entry into the band, held for
max(0.5 s, 10 % of the run) before the run ends; otherwise not settled (inf, null in JSON)."""

from __future__ import annotations

import math

import numpy as np

from camt_mpc.sim.metrics import INF_ALLOWED, json_metrics, settling_hold_s, settling_time


def _grid(t_end: float) -> np.ndarray:
    return np.round(np.arange(0.0, t_end + 1e-9, 0.001), 9)


def test_hold_time_is_the_longer_of_half_a_second_and_a_tenth_of_the_run():
    assert settling_hold_s(_grid(2.0)) == 0.5
    assert math.isclose(settling_hold_s(_grid(14.0)), 1.4)


def test_entry_just_before_the_end_is_not_settling():
    """The case of the issue: out of the band until 39 ms before the end of a 6 s run."""
    t = _grid(6.0)
    ref = np.full_like(t, 25.0)
    y = np.where(t < 6.0 - 0.039, 25.0 * 1.05, 25.0)
    assert settling_time(t, y, ref, 2.0) == math.inf


def test_last_entry_held_long_enough_counts_from_the_step():
    t = _grid(6.0)
    ref = np.full_like(t, 25.0)
    y = np.full_like(t, 25.0)
    y[(t > 2.5) & (t < 3.0)] = 26.0     # out (4 % > 2 %)
    y[(t > 3.5) & (t < 4.2)] = 24.0     # out again, last exit at 4.2 s
    assert math.isclose(settling_time(t, y, ref, 2.0), 4.2 - 2.0, abs_tol=2e-3)
    # the same with a hold longer than what is left (1.8 s): not settled
    assert settling_time(t, y, ref, 2.0, hold_s=1.9) == math.inf


def test_never_leaving_the_band_is_zero_and_nan_is_outside():
    t = _grid(3.0)
    ref = np.full_like(t, 18.0)
    assert settling_time(t, ref.copy(), ref, 0.0) == 0.0
    y = ref.copy()
    y[-1] = np.nan
    assert settling_time(t, y, ref, 0.0) == math.inf


def test_not_settled_is_null_in_metrics_json():
    m = {k: math.inf for k in INF_ALLOWED} | {"other": 1.5}
    out = json_metrics(m)
    assert all(out[k] is None for k in INF_ALLOWED) and out["other"] == 1.5
