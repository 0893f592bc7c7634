"""The load-independent measure of claim S1-8 (issue 20, item 3)."""

from __future__ import annotations

import math

import numpy as np

from camt_mpc.study.compute_cost import (
    CostModel,
    fit_cost_model,
    load_cost_model,
    write_cost_model,
)


def test_fit_recovers_costs_and_bounds_every_sample():
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(300):
        a, n, m = int(rng.integers(1, 4)), int(rng.integers(1, 40)), int(rng.integers(0, 25))
        cpu = (0.2 * a + 0.1 * n + 0.05 * m) * (1.0 + 0.05 * rng.random())
        rows.append({"attempts": a, "ipm": n, "tb": m, "cpu_ms": cpu})
    model = fit_cost_model(rows)
    assert model.bound_factor >= 1.0
    assert math.isclose(model.c_ipm_ms, 0.1, rel_tol=0.1)
    assert all(model.predict_ms(r["attempts"], r["ipm"], r["tb"]) >= r["cpu_ms"] * (1 - 1e-12)
               for r in rows)


def test_prediction_is_a_function_of_the_counts_only(tmp_path):
    """The verdict's measure: counts in, ms out; no clock is read."""
    m = CostModel(0.3, 0.15, 0.05, 1.2, "cpu", "2026-01-01", "cmd", 10, 0.5)
    assert m.predict_ms(2, 41, 22) == 0.3 * 2 + 0.15 * 41 + 0.05 * 22
    path = write_cost_model(m, tmp_path / "c.json")
    assert load_cost_model(path) == m


def test_shipped_model_is_stored_with_its_origin():
    m = load_cost_model()
    assert m.c_ipm_ms > 0 and m.bound_factor >= 1 and m.command.startswith("python benchmarks")
