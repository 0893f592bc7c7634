"""Figures, the cycle metric group and trajectory decimation, on synthetic runs (fast)."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from camt_mpc.sim.closed_loop import _RECORD_FIELDS
from camt_mpc.sim.config import scenario_from_dict
from camt_mpc.sim.metrics import compute_metrics
from camt_mpc.sim.results import SimulationResult


def fake_run(kind: str, cycle: bool = False, t_end: float = 2.0, dt: float = 0.001,
             speed_offset: float = 0.0) -> SimulationResult:
    """A synthetic run with every recorded field (no simulation)."""
    if cycle:
        cfg = scenario_from_dict({"scenario": {"base": "scenario1", "name": "cyc"},
                                  "reference": {"cycle": "udds"},
                                  "simulation": {"t_end_s": t_end, "dt_s": dt}})
    else:
        cfg = scenario_from_dict({"scenario": {"base": "scenario1"},
                                  "simulation": {"t_end_s": t_end, "dt_s": dt}})
    t = np.arange(int(round(t_end / dt)) + 1) * dt
    d = {k: np.zeros_like(t) for k in _RECORD_FIELDS}
    d["t"] = t
    d["omega_w_ref"] = 10.0 + t
    d["omega_w"] = d["omega_w_ref"] + speed_offset
    d["x2"] = d["omega_w"] - d["omega_w_ref"]
    d["omega_m"] = 13.85 * d["omega_w"]
    d["T_m"] = 50.0 + 10 * np.sin(7 * t) + (5.0 if kind == "baseline" else 0.0)
    d["T_m_ref"] = np.full_like(t, 50.0)
    d["u"] = d["T_m"] - d["T_m_ref"]
    d["T_road"] = 45.0 + 0.01 * d["omega_w"] ** 2
    d["est_err_norm"] = 50 * np.exp(-20 * t)
    info = {"u_max": 100.0, "estimator": "lpv_observer" if kind != "baseline" else None}
    return SimulationResult(cfg, kind, d, info=info)


def test_cycle_metric_group_applies_to_cycles_only():
    m = compute_metrics(fake_run("proposed", cycle=True, t_end=20.0, speed_offset=1.0))
    assert "cycle" in m["metric_groups"]
    r_w = 0.281
    assert m["cycle_rms_speed_err_kmh"] == pytest.approx(3.6 * r_w, rel=1e-9)
    assert m["cycle_max_speed_err_kmh"] == pytest.approx(3.6 * r_w, rel=1e-9)
    assert m["cycle_time_outside_band_s"] == 0.0  # 1.01 km/h < 2 km/h
    dist = np.trapezoid(r_w * (11.0 + np.arange(20001) * 1e-3), dx=1e-3) / 1e3
    assert m["cycle_distance_km"] == pytest.approx(dist, rel=1e-6)
    assert m["cycle_motor_energy_pos_kWh"] >= m["cycle_motor_energy_net_kWh"] > 0
    assert m["cycle_motor_energy_net_Wh_per_km"] == pytest.approx(
        1e3 * m["cycle_motor_energy_net_kWh"] / dist)
    assert m["cycle_peak_jerk_mps3"] == pytest.approx(0.0, abs=1e-6)  # linear speed
    far = compute_metrics(fake_run("proposed", cycle=True, t_end=20.0, speed_offset=3.0))
    assert far["cycle_time_outside_band_s"] == pytest.approx(20.0)
    assert "cycle" not in compute_metrics(fake_run("proposed"))["metric_groups"]


def test_cycle_summary_line_drops_settling():
    from camt_mpc.cli import summary_line

    line = summary_line("proposed", compute_metrics(fake_run("proposed", cycle=True,
                                                                t_end=20.0)))
    assert "km/h" in line and "Wh/km" in line and "settling" not in line
    assert "settling" in summary_line("proposed", compute_metrics(fake_run("proposed")))


def test_save_decimates_long_runs(tmp_path):
    short = fake_run("baseline", t_end=2.0)
    assert short.decimation() == 1
    long = fake_run("baseline", cycle=True, t_end=12.0, dt=0.002)
    assert long.decimation() == 5  # one row per T = 10 ms
    long.save(tmp_path / "dec")
    long.save(tmp_path / "full", decimate=None)
    n_dec = len((tmp_path / "dec" / "trajectory.csv").read_text().splitlines()) - 1
    n_full = len((tmp_path / "full" / "trajectory.csv").read_text().splitlines()) - 1
    assert (n_dec, n_full) == (1201, 6001)
    cfg = json.loads((tmp_path / "dec" / "config.json").read_text())
    assert cfg["trajectory_decimation"] == 5


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    return struct.unpack(">II", head[16:24])


@pytest.mark.slow
def test_figures_use_one_colour_per_controller(tmp_path):
    import matplotlib.colors as mcolors

    from camt_mpc.plotting import (
        CONTROLLER_COLOURS,
        PNG_DPI,
        comparison_figure,
        cycle_figure,
        figure5,
        figure7,
        save_figure,
    )

    prop, base = fake_run("proposed", t_end=0.5), fake_run("baseline", t_end=0.5)
    red = mcolors.to_rgba(CONTROLLER_COLOURS["proposed"])
    green = mcolors.to_rgba(CONTROLLER_COLOURS["baseline"])
    fig7 = figure7(prop, base)
    road = fig7.axes[0].get_lines()
    assert [mcolors.to_rgba(line.get_color()) for line in road] == [red, green]
    labels = [line.get_label() for line in fig7.axes[2].get_lines()]
    assert any("u_{max}" in lab for lab in labels)  # the saturation band is drawn
    fig5 = figure5(prop, base)
    assert fig5.axes[-1].get_yscale() == "log"  # estimation-error panel
    for fig in (fig5, comparison_figure([prop, base, fake_run("lqr", t_end=0.5)], "x"),
                cycle_figure([fake_run("proposed", cycle=True, t_end=50.0, dt=0.002)], "c")):
        for ax in fig.axes:
            for line in ax.get_lines():
                if line.get_label() == "proposed":
                    assert mcolors.to_rgba(line.get_color()) == red
                if line.get_label() in ("ref. [4]", "baseline"):
                    assert mcolors.to_rgba(line.get_color()) == green
    fig = prop.plot()
    assert "scenario1" in fig._suptitle.get_text() and "proposed" in fig._suptitle.get_text()
    paths = save_figure(fig, tmp_path, "one")
    assert {p.suffix for p in paths} == {".png", ".pdf"}
    w, h = _png_size(tmp_path / "one.png")
    assert PNG_DPI >= 200 and w >= 7 * 200 and h >= 9 * 200
    prop.save(tmp_path / "run", figure=True)
    assert (tmp_path / "run" / "figure.png").exists()


@pytest.mark.slow
def test_plotting_does_not_switch_backend_at_import():
    import subprocess
    import sys

    code = ("import matplotlib; matplotlib.use('svg'); import camt_mpc.plotting; "
            "print(matplotlib.get_backend())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "svg"
