"""Shift campaigns: Monte Carlo gear changes per controller (docs/shift.md, section 15).

Each run k draws, from ``(seed, k)`` only: the direction (upshift 1 -> 2 under a positive
demand, or downshift 2 -> 1 while braking), the vehicle speed at the shift request, the driver's
acceleration demand, the true vehicle mass and the true road grade (from 1 ms on; the controller
keeps the nominal first segment). The run starts in the steady state of the nominal model for
that speed and demand, one shift is commanded at ``t_request_s`` and the run ends at
``t_end_s``. The controllers keep the nominal per-gear certified designs of the base scenario
(computed once: :func:`camt_mpc.sim.shift_design.gear_certificates` on the base, passed to
every draw), so every draw is a mismatch test of one certified design.

When the base scenario has an active ``[driveline]`` table (``upshift-lash``), each draw also
picks the plant's lash, motor lag time constant, torque rate limit and CAN delay (both
directions; :data:`DRIVELINE_DIMS`, docs/shift.md section 18); the controllers keep the base's
motor model (their synchroniser plans with the nominal lag and rate limit; they know no delay)
and the base's sensors and envelope stay.

Storage, resume and the process pool are :mod:`camt_mpc.study.campaign`'s
(:class:`~camt_mpc.study.campaign.CampaignStore`: one Parquet part per pair, atomic merges into
``campaign.parquet``/``.csv``, ``campaign.json`` with spec, seed and versions).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import RoadSchedule, check_real
from camt_mpc.serialize import jsonable
from camt_mpc.stats import summary

SHIFT_KEYS = ("completed", "aborted", "shift_duration_s", "torque_gap_s",
              "engagement_speed_diff_rad_s", "engagement_impact_Nms", "peak_jerk_m_s3",
              "speed_lost_kmh", "engagement_inside_window", "twist_estimate_err_max_rad",
              "time_sync_s")
"""Per-shift metrics copied into a campaign row."""
DRIVELINE_DIMS = ("lash_rad", "motor_time_constant_s", "motor_rate_limit_Nm_per_s",
                  "can_delay_s")
"""Driveline dimensions a campaign on a base with a ``[driveline]`` table draws."""
DIMENSIONS = ("m_v", "grade_rad", "speed_kmh", "accel_m_s2") + DRIVELINE_DIMS
"""Every drawn dimension (row keys), for the per-dimension tables and figures."""
SUMMARY_KEYS = ("shift_duration_s", "torque_gap_s", "engagement_speed_diff_rad_s",
                "engagement_impact_Nms", "peak_jerk_m_s3", "speed_lost_kmh",
                "twist_estimate_err_max_rad", "time_sync_s")


@dataclass(frozen=True)
class ShiftCampaignSpec:
    """What a shift campaign draws (uniform distributions).

    Attributes
    ----------
    base : str
        Base shift scenario (its vehicle, transmission and nominal designs).
    runs, seed : int
    mass_rel : float
        Spread of the true vehicle mass (+- fraction).
    grade_range_rad : tuple of float
        True road grade (rad).
    speed_kmh : tuple of float
        Vehicle speed at the shift request (km/h).
    accel_up, accel_down : tuple of float
        Driver acceleration demand (m/s^2) of an upshift / a downshift.
    p_upshift : float
        Probability of an upshift.
    t_request_s, t_end_s : float
        Time of the shift request and end of each run (s).
    controllers : tuple of str
    lash_rad : tuple of float
        Plant's total lash (rad), drawn when the base has a ``[driveline]`` (0.6-2.0 mm of
        final-drive lash at ~0.1 m pitch radius: 0.006-0.02 rad, docs/driveline.md section 1;
        down to 0).
    motor_time_constant_s : tuple of float
        Plant's motor lag (s): 2 ms (MathWorks EV example) to 20 ms (Powertrain Blockset).
    motor_rate_limit_Nm_per_s : tuple of float
        Plant's motor torque rate limit (N m/s): 1000-7000, the range of WEVJ 11(4):68, 2020.
    can_delay_s : tuple of float
        Fixed CAN delay (s) of both the measurement and the command frames (the link of
        docs/driveline.md section 4; the base's jitter and loss stay): 0 to one 10 ms
        torque-request cycle of a production VCU.
    """

    base: str = "upshift"
    runs: int = 100
    seed: int = 0
    mass_rel: float = 0.2
    grade_range_rad: tuple[float, float] = (-0.04, 0.04)
    speed_kmh: tuple[float, float] = (45.0, 85.0)
    accel_up: tuple[float, float] = (0.3, 2.0)
    accel_down: tuple[float, float] = (-2.0, -0.3)
    p_upshift: float = 0.5
    t_request_s: float = 0.1
    t_end_s: float = 1.6
    controllers: tuple[str, ...] = ("proposed-shift", "conventional-shift")
    lash_rad: tuple[float, float] = (0.0, 0.02)
    motor_time_constant_s: tuple[float, float] = (0.002, 0.02)
    motor_rate_limit_Nm_per_s: tuple[float, float] = (1000.0, 7000.0)
    can_delay_s: tuple[float, float] = (0.0, 0.01)

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ConfigError("campaign.runs", self.runs, "an integer >= 1")
        if not 0 <= self.mass_rel < 1:
            raise ConfigError("campaign.mass_rel", self.mass_rel, "a fraction in [0, 1)")
        if not 0 <= self.p_upshift <= 1:
            raise ConfigError("campaign.p_upshift", self.p_upshift, "a probability in [0, 1]")
        if not 0 < self.t_request_s < self.t_end_s:
            raise ConfigError("campaign.t_end_s", self.t_end_s, "> t_request_s > 0")
        for key, lo, hi, unit in (("lash_rad", 0.0, 0.5, "rad"),
                                  ("motor_time_constant_s", 5e-4, 1.0, "s"),
                                  ("motor_rate_limit_Nm_per_s", 1.0, 1e7, "N m/s"),
                                  ("can_delay_s", 0.0, 1.0, "s")):
            object.__setattr__(self, key, _range(f"campaign.{key}", getattr(self, key), lo, hi,
                                                 unit))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data of the spec."""
        return jsonable(asdict(self))


def _range(name: str, value: Any, lo: float, hi: float, unit: str) -> tuple[float, float]:
    """A validated ``(low, high)`` range inside ``[lo, hi]``."""
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ConfigError(name, value, f"a pair [low, high] in [{lo:g}, {hi:g}] {unit}")
    a = check_real(f"{name}[0]", value[0], lo=lo, hi=hi, unit=unit)
    b = check_real(f"{name}[1]", value[1], lo=lo, hi=hi, unit=unit)
    if b < a:
        raise ConfigError(f"{name}[1]", value[1], f">= {name}[0] = {a:g} {unit}")
    return (a, b)


def draw_driveline(spec: ShiftCampaignSpec, base, rng) -> tuple[Any, dict[str, Any]]:
    """The plant's ``[driveline]`` of a draw (the base's with lash, lag and rate limit drawn)
    and the drawn values; the base's table and ``None`` values without an active one."""
    dl = base.driveline
    if not dl.active:
        return dl, dict.fromkeys(DRIVELINE_DIMS)
    drawn = {k: float(rng.uniform(*getattr(spec, k))) for k in DRIVELINE_DIMS}
    fields = {k: v for k, v in drawn.items() if k != "can_delay_s"}
    d = drawn["can_delay_s"]
    return replace(dl, measurement_delay_s=d, command_delay_s=d, **fields), drawn


def draw_shift(spec: ShiftCampaignSpec, base, k: int):
    """The k-th draw: ``(scenario, drawn values)`` (module docstring; the driveline values are
    drawn after the others from the same stream, so a base without a driveline gives the draws
    of before)."""
    from camt_mpc.control.shift_control import gear_vehicle
    from camt_mpc.model.lpv import steady_state

    rng = np.random.default_rng([spec.seed, k])
    up = bool(rng.uniform() < spec.p_upshift)
    v_kmh = float(rng.uniform(*spec.speed_kmh))
    a = float(rng.uniform(*(spec.accel_up if up else spec.accel_down)))
    m_v = float(base.vehicle.m_v * (1.0 + rng.uniform(-spec.mass_rel, spec.mass_rel)))
    grade = float(rng.uniform(*spec.grade_range_rad))
    dl, dl_drawn = draw_driveline(spec, base, rng)
    tr = base.transmission
    g0, g1 = (1, 2) if up else (2, 1)
    w = v_kmh / 3.6 / base.vehicle.r_w
    veh = gear_vehicle(base.vehicle, tr.gear_ratios[g0 - 1], tr.J_in)
    road0 = base.road.nominal
    ss = steady_state(veh, road0, w, a / base.vehicle.r_w)
    z0 = [float(x) for x in ss.z]
    z0[2] += math.copysign(0.5 * dl.lash_rad, z0[2])   # the lash closed on the loaded side
    road = RoadSchedule(((0.0, road0), (1e-3, replace(road0, grade_rad=grade))))
    tr2 = replace(tr, initial_gear=g0, map=None, accel_profile=((0.0, a),),
                  shift_commands=((spec.t_request_s, g1),))
    cfg = replace(base, name=f"{base.name}-sc{k}", plant=replace(base.vehicle, m_v=m_v),
                  road=road, transmission=tr2, vehicle=replace(base.vehicle, i_g=veh.i_g),
                  reference=replace(base.reference, steps=((0.0, w),)),
                  initial=replace(base.initial, state=tuple(z0), estimate=(0.0, 0.0, 0.0)),
                  simulation=replace(base.simulation, t_end_s=spec.t_end_s), driveline=dl)
    drawn = {"run": k, "seed": spec.seed + k, "direction": "up" if up else "down",
             "speed_kmh": v_kmh, "accel_m_s2": a, "m_v": m_v, "grade_rad": grade, **dl_drawn}
    return cfg, drawn


_CACHE: dict[str, Any] = {}
"""Per-process: the base's certificates and, per controller, (gears, controller)."""


def run_shift_pair(cfg, drawn: dict, kind: str, solver: str | None, base_name: str) -> dict:
    """One (run, controller) pair; the controller and the per-gear models are built once per
    process for the base's nominal design and reset before every run."""
    from camt_mpc.sim.loader import load_scenario
    from camt_mpc.sim.shift_controllers import shift_factory
    from camt_mpc.sim.shift_design import gear_certificates
    from camt_mpc.sim.shift_loop import build_shift, simulate_shift
    from camt_mpc.sim.shift_metrics import run_metrics
    from camt_mpc.study.campaign import _reset_fully

    cpu0 = time.process_time()
    if ("certs", base_name) not in _CACHE:
        b = load_scenario(base_name)
        _CACHE[("certs", base_name)] = gear_certificates(b), b.driveline.motor
    certs, motor = _CACHE[("certs", base_name)]
    setup = build_shift(cfg, certs=certs, ctrl_motor=motor)
    key = (base_name, kind, solver)
    if key in _CACHE:
        gears, ctrl = _CACHE[key]
        setup.gears = gears
        _reset_fully(ctrl)
    else:
        ctrl = shift_factory(kind)(setup, solver)
        _CACHE[key] = (setup.gears, ctrl)
    run = simulate_shift(setup, ctrl)
    m = run_metrics(run)
    row = dict(drawn)
    row["controller"] = kind
    sh = m["shifts"][0] if m["shifts"] else {}
    for k in SHIFT_KEYS:
        v = sh.get(k)
        row[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    row["engagements"] = m["engagements"]
    row["engagements_outside_window"] = m["engagements_outside_window"]
    row["final_gear"] = m["final_gear"]
    row["mpc_fallback_fraction"] = m["mpc_fallback_fraction"]
    row["wall_time_s"] = run.info["wall_time_s"]
    row["cpu_time_s"] = time.process_time() - cpu0    # this pair in its worker (set-up included)
    return row


def _one(args) -> dict:
    return run_shift_pair(*args)


def run_shift_campaign(spec: ShiftCampaignSpec, solver: str | None = None, jobs: int = 1,
                       out_dir: str | Path | None = None, progress=None) -> list[dict]:
    """Run every draw with every controller; resumable into ``out_dir`` (module docstring)."""
    import hashlib
    import json

    from camt_mpc.sim.loader import load_scenario
    from camt_mpc.sim.shift_controllers import shift_factory
    from camt_mpc.study import campaign_store as cp

    base = load_scenario(spec.base)
    if base.transmission is None:
        raise ConfigError("--base", spec.base, "a shift scenario ([transmission])")
    for c in spec.controllers:
        shift_factory(c)
    store, done = None, set()
    if out_dir is not None:
        text = json.dumps(jsonable(base.to_dict()), sort_keys=True)
        ident = {"spec": spec.to_dict(), "solver": solver, "kind": "shift",
                 "base_digest": hashlib.sha256(text.encode()).hexdigest()[:16]}
        store = cp.CampaignStore(out_dir, ident)
        store.open()
        done = store.done()
    tasks = []
    for k in range(spec.runs):
        kinds = [c for c in spec.controllers if (k, c) not in done]
        if kinds:
            cfg, drawn = draw_shift(spec, base, k)
            tasks += [(cfg, drawn, c, solver, spec.base) for c in kinds]
    total = spec.runs * len(spec.controllers)
    n_done = total - len(tasks)
    if store is not None:
        store.write_meta("running", pairs_total=total, pairs_done=n_done)
    return cp.collect_rows(_run(tasks, jobs), store, spec.controllers, total, n_done,
                           progress, summarise_shifts)


def _run(tasks, jobs: int):
    if jobs == 1:
        for t in tasks:
            yield _one(t)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from camt_mpc.study.campaign import _ignore_sigint

    ex = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_sigint)
    try:
        futures = [ex.submit(_one, t) for t in tasks]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def summarise_shifts(rows: list[dict]) -> dict[str, Any]:
    """Per controller: completion and abort rates, share of engagements inside the window and
    the distribution (:func:`camt_mpc.stats.summary`) of every per-shift metric of the completed
    shifts."""
    out: dict[str, Any] = {}
    for c in dict.fromkeys(r["controller"] for r in rows):
        rs = [r for r in rows if r["controller"] == c]
        done = [r for r in rs if r["completed"]]
        eng = sum(r["engagements"] or 0 for r in rs)
        out[c] = {"runs": len(rs), "completed_rate": len(done) / len(rs),
                  "abort_rate": sum(bool(r["aborted"]) for r in rs) / len(rs),
                  "engagements": eng,
                  "inside_window_share": (1.0 - sum(r["engagements_outside_window"] or 0
                                                    for r in rs) / eng) if eng else None,
                  "metrics": {k: summary(np.array([r[k] for r in done if r[k] is not None],
                                                  dtype=float)) for k in SUMMARY_KEYS}}
    return out


def format_shift_summary(summ: dict[str, Any]) -> str:
    """The summary as a text table (median / p90 / max of each metric)."""
    lines = []
    for c, s in summ.items():
        inside = s["inside_window_share"]
        lines.append(f"{c}: {s['runs']} runs, completed {s['completed_rate']:.1%}, aborted "
                     f"{s['abort_rate']:.1%}, engagements inside the window "
                     f"{'-' if inside is None else f'{inside:.1%}'}")
        for k, st in s["metrics"].items():
            if st and st.get("median") is not None:
                lines.append(f"  {k:30} median {st['median']:.4g}  p90 {st['p90']:.4g}  "
                             f"max {st['max']:.4g}")
    return "\n".join(lines)


__all__ = ["SHIFT_KEYS", "ShiftCampaignSpec", "draw_shift", "format_shift_summary",
           "run_shift_campaign", "run_shift_pair", "summarise_shifts"]
