"""Robustness campaigns: Monte Carlo over plant and road mismatch, proposed vs baseline.

Each run draws a *true* vehicle (mass, drive-shaft stiffness and damping) and *true* road
conditions after the first switch (air density, drag coefficient, frontal area, rolling
resistance, grade) around the nominal values of a base scenario, plus a measurement-noise level.
The controller and observer keep the nominal design (they only know the base scenario's first
road segment and its ``[vehicle]``), so every draw is a model-mismatch test. Both controllers see
the identical draws. The output is one CSV row per (run, controller) with the drawn values and the
run's metrics, and a JSON summary with the spec, seed, versions and per-controller statistics.

This is a long job: it is run by ``camt-mpc campaign`` (or ``benchmarks/``), not by the tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import RoadSchedule, check_real
from camt_mpc.sim.config import ScenarioConfig, load_scenario


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign draws (uniform distributions; relative spreads are +- fractions).

    Attributes
    ----------
    base : str
        Base scenario (shipped name or TOML path).
    runs : int
        Number of draws.
    seed : int
        Seed of the draws (and of each run's noise: seed + run index).
    mass_rel, stiffness_rel, damping_rel : float
        Spread of m_v, k_f, c_f of the true plant.
    aero_rel : float
        Spread of rho_air, C_d and A_f of every road segment after the first.
    C_r_range : tuple of float
        Range of the true rolling-resistance coefficient after the first segment.
    grade_range_rad : tuple of float
        Range of the true road grade (rad) after the first segment.
    noise_std_max : float
        Measurement noise std on y is drawn from [0, noise_std_max] (rad/s).
    t_end_s : float or None
        Horizon override (s).
    controllers : tuple of str
        Controller kinds run on every draw (``proposed``, ``baseline``, ``lqr``, ``pi``).
    """

    base: str = "scenario2"
    runs: int = 40
    seed: int = 0
    mass_rel: float = 0.2
    stiffness_rel: float = 0.2
    damping_rel: float = 0.3
    aero_rel: float = 0.2
    C_r_range: tuple[float, float] = (0.008, 0.025)
    grade_range_rad: tuple[float, float] = (-0.02, 0.02)
    noise_std_max: float = 0.02
    t_end_s: float | None = None
    controllers: tuple[str, ...] = ("proposed", "baseline")

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ConfigError("campaign.runs", self.runs, "an integer >= 1")
        for name in ("mass_rel", "stiffness_rel", "damping_rel", "aero_rel"):
            v = check_real(f"campaign.{name}", getattr(self, name), nonnegative=True)
            if v >= 1:
                raise ConfigError(f"campaign.{name}", v, "a fraction in [0, 1)")
        check_real("campaign.noise_std_max", self.noise_std_max, nonnegative=True)
        for name in ("C_r_range", "grade_range_rad"):
            lo, hi = getattr(self, name)
            if not (check_real(f"campaign.{name}[0]", lo) <= check_real(f"campaign.{name}[1]", hi)):
                raise ConfigError(f"campaign.{name}", [lo, hi], "[lo, hi] with lo <= hi")
        if self.C_r_range[0] < 0:
            raise ConfigError("campaign.C_r_range", list(self.C_r_range), "values >= 0")


def draw(spec: CampaignSpec, base: ScenarioConfig, k: int) -> tuple[ScenarioConfig, dict]:
    """The k-th draw: a scenario with a mismatched plant and road, and the drawn values."""
    rng = np.random.default_rng([spec.seed, k])

    def rel(x: float, spread: float) -> float:
        return float(x * (1.0 + rng.uniform(-spread, spread)))

    v = base.vehicle
    plant = replace(v, m_v=rel(v.m_v, spec.mass_rel), k_f=rel(v.k_f, spec.stiffness_rel),
                    c_f=rel(v.c_f, spec.damping_rel))
    segs = list(base.road.segments)
    drawn: dict[str, Any] = {"run": k, "m_v": plant.m_v, "k_f": plant.k_f, "c_f": plant.c_f}
    new_segs = [segs[0]]
    for j, (t, c) in enumerate(segs[1:], start=1):
        c2 = replace(c, rho_air=rel(c.rho_air, spec.aero_rel), C_d=rel(c.C_d, spec.aero_rel),
                     A_f=rel(c.A_f, spec.aero_rel), C_r=float(rng.uniform(*spec.C_r_range)),
                     grade_rad=float(rng.uniform(*spec.grade_range_rad)))
        new_segs.append((t, c2))
        drawn.update({f"seg{j}_{f.name}": getattr(c2, f.name) for f in fields(c2)})
    noise = float(rng.uniform(0.0, spec.noise_std_max))
    drawn["noise_std"] = noise
    sim = replace(base.simulation, noise_std=noise, seed=spec.seed + k)
    if spec.t_end_s is not None:
        sim = replace(sim, t_end_s=spec.t_end_s)
    cfg = replace(base, name=f"{base.name}-mc{k}", plant=plant,
                  road=RoadSchedule(tuple(new_segs)), simulation=sim)
    return cfg, drawn


_KEYS = ("iae_wheel_speed", "settling_time_wheel_speed_s", "final_abs_wheel_speed_err",
         "max_abs_u_Nm", "u_saturated_fraction", "peak_abs_twist_dev_rad", "osc_p2p_wheel_speed",
         "estimation_error_final", "theta_outside_box_s", "mpc_fallback_steps",
         "mpc_infeasible_steps", "mpc_retry_steps")


def _one(args: tuple[ScenarioConfig, dict, str, str | None]) -> dict:
    from camt_mpc.sim.closed_loop import build, simulate

    cfg, drawn, kind, solver = args
    res = simulate(build(cfg), kind, solver=solver)
    m = res.metrics()
    row = dict(drawn)
    row["controller"] = kind
    row.update({k: m.get(k) for k in _KEYS})
    row["solve_time_ms_max"] = m.get("solve_time_ms", {}).get("max")
    # tracking convergence only: under plant mismatch the observer's model is wrong, so its
    # error keeps a bias (reported separately, as estimation_error_final)
    row["converged"] = bool(math.isfinite(m["settling_time_wheel_speed_s"]))
    return row


def run_campaign(spec: CampaignSpec, solver: str | None = None, jobs: int = 1,
                 progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """Run every draw with every controller of the spec; one row per (draw, controller)."""
    base = load_scenario(spec.base)
    tasks = []
    for k in range(spec.runs):
        cfg, drawn = draw(spec, base, k)
        for kind in spec.controllers:
            tasks.append((cfg, drawn, kind, solver))
    rows: list[dict] = []
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            for i, row in enumerate(ex.map(_one, tasks)):
                rows.append(row)
                if progress:
                    progress(i + 1, len(tasks))
    else:
        for i, t in enumerate(tasks):
            rows.append(_one(t))
            if progress:
                progress(i + 1, len(tasks))
    return rows


def summarise(rows: list[dict]) -> dict[str, Any]:
    """Per-controller statistics of a campaign."""
    out: dict[str, Any] = {}
    for kind in sorted({r["controller"] for r in rows}):
        rs = [r for r in rows if r["controller"] == kind]
        d: dict[str, Any] = {"runs": len(rs),
                             "converged_fraction": float(np.mean([r["converged"] for r in rs]))}
        for key in ("final_abs_wheel_speed_err", "peak_abs_twist_dev_rad", "max_abs_u_Nm",
                    "u_saturated_fraction", "osc_p2p_wheel_speed", "settling_time_wheel_speed_s",
                    "estimation_error_final"):
            x = np.array([r[key] for r in rs], dtype=float)
            x = x[np.isfinite(x)]
            d[key] = ({"median": float(np.median(x)), "p90": float(np.percentile(x, 90)),
                       "max": float(np.max(x))} if len(x) else None)
        d["fallback_steps_total"] = int(sum(r["mpc_fallback_steps"] or 0 for r in rs))
        out[kind] = d
    return out


def save_campaign(spec: CampaignSpec, rows: list[dict], out_dir: str | Path) -> Path:
    """Write ``campaign.csv`` and ``campaign.json`` atomically into ``out_dir``."""
    import pandas as pd

    from camt_mpc.serialize import atomic_write_json, atomic_write_text, versions

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "campaign.csv", pd.DataFrame(rows).to_csv(index=False,
                                                                     float_format="%.9g"))
    atomic_write_json(out / "campaign.json", {"spec": asdict(spec), "summary": summarise(rows),
                                              "versions": versions()})
    return out
