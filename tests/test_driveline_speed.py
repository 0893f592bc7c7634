"""The driveline loop after its speed-up (issue 21 item 8, docs/driveline.md section 10) gives
the trajectories, events and frame counts of the loop before it (tests/driveline_reference.py)
bit for bit: the link's hold resolved in the kernel, the hold arrays drawn vectorised."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from driveline_reference import driveline_loop as reference_loop

from camt_mpc.sim.closed_loop import build
from camt_mpc.sim.config import load_scenario
from camt_mpc.sim.driveline_engine import driveline_loop, warmup
from camt_mpc.sim.network import Link, held_frames, winners


def _cut(cfg, t_end: float):
    steps = tuple(s for s in cfg.reference.steps if s[0] < t_end - 1e-9)
    return replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end),
                   reference=replace(cfg.reference, steps=steps))


def _runs(cfg, kind: str):
    setup = build(cfg)
    dt = cfg.simulation.dt_s
    out = []
    for loop in (driveline_loop, reference_loop):
        ctrl = setup.make_controller(kind, None)
        ctrl.reset()
        n_steps = int(round(cfg.simulation.t_end_s / dt))
        out.append(loop(setup, ctrl, n_steps, int(round(cfg.controller.T / dt)),
                        int(round(ctrl.period_s / dt))))
    return out


@pytest.mark.parametrize("name, t_end, edit", [
    ("tipin-can", 3.0, {}),                                   # every element on, events
    ("tipin-can", 1.5, {"noise": 0.05}),                      # sensor noise drawn ahead
    ("tipin-can", 0.6, {"command_delay_s": 0.0, "frame_loss": 0.3}),   # same-instant frames
    ("tipin", 3.0, {}),                                       # sensor without a network
    ("tipin", 1.5, {"sensor_counts_per_rev": 0}),             # ideal measurement, lash on
])
def test_optimised_loop_equals_the_previous_one_bit_for_bit(name, t_end, edit):
    warmup()
    cfg = _cut(load_scenario(name), t_end)
    edit = dict(edit)
    noise = edit.pop("noise", cfg.simulation.noise_std)
    cfg = replace(cfg, driveline=replace(cfg.driveline, **edit),
                  simulation=replace(cfg.simulation, noise_std=noise))
    (rec, times, log), (rec0, times0, log0) = _runs(cfg, "lqr")
    assert len(times) == len(times0)
    for key in rec0:
        assert np.array_equal(rec[key], rec0[key], equal_nan=True), key
    assert np.array_equal(log["events"], log0["events"])
    assert log["n_events"] == log0["n_events"] > 0
    assert log["time_in_lash_s"] == log0["time_in_lash_s"]
    assert log["frames"] == log0["frames"]


def test_vectorised_hold_equals_the_winners():
    rng = np.random.default_rng(3)
    for trial in range(200):
        n_steps = int(rng.integers(1, 150))
        link = Link(float(rng.uniform(0, 0.03)), float(rng.uniform(0, 0.02)),
                    float(rng.uniform(0, 0.5)), 1e-3, trial, trial % 2)
        arrival = link.schedule(np.arange(int(rng.integers(0, 50))) * 1e-3
                                * int(rng.integers(1, 12)))
        win, late = winners(arrival)
        expect = np.full(n_steps + 1, -1)
        for n, k in win.items():
            if n <= n_steps:
                expect[n] = k
        held, late2 = held_frames(arrival, n_steps)
        assert np.array_equal(held, np.maximum.accumulate(expect)) and late2 == late
