"""Robustness campaigns: Monte Carlo over plant and road mismatch, proposed vs baseline.

Each run draws a *true* vehicle (mass, drive-shaft stiffness and damping) and *true* road
conditions after the first switch (air density, drag coefficient, frontal area, rolling
resistance, grade) around the nominal values of a base scenario, plus a measurement-noise level.
The controller and observer keep the nominal design (they only know the base scenario's first
road segment and its ``[vehicle]``), so every draw is a model-mismatch test. Both controllers see
the identical draws. The output is one row per (run, controller) with the drawn values, the run's
seed and its metrics, and a JSON record with the spec, seed, versions and per-controller
statistics.

How it scales and stays consistent:

* **Resumable output.** With an output folder, every finished (run, controller) row is written at
  once as a small Parquet file in ``parts/`` (temporary name + rename, so a file is complete or
  absent). At the end, and on an interruption (Ctrl-C, SIGTERM, a killed worker), the parts are
  merged into ``campaign.parquet`` (and exported as ``campaign.csv``), both written atomically.
  Rerunning the same campaign into the same folder skips the pairs already there; a folder that
  holds a campaign with another spec is refused.
* **Deterministic.** The draw of run k depends only on ``(seed, k)`` (and its noise seed is
  ``seed + k``), and every pair starts from a freshly reset controller, so the rows do not depend
  on the number of jobs, the executor or the order of completion (except the wall-clock columns
  :data:`TIMING_COLUMNS`).
* **Executors.** ``"local"``: a process pool of ``jobs`` workers (in-process when ``jobs == 1``);
  ``"dask"``: dask.distributed, a ``LocalCluster`` of ``jobs`` single-threaded worker processes,
  or the scheduler at ``scheduler`` (see ``docs/campaigns.md``).

This is a long job: it is run by ``camt-mpc campaign`` (or ``benchmarks/``), not by the tests.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError, require
from camt_mpc.model.params import RoadSchedule, check_real
from camt_mpc.serialize import (
    atomic_write_json,
    atomic_write_text,
    jsonable,
    versions,
)
from camt_mpc.sim.config import ScenarioConfig, load_scenario
from camt_mpc.stats import summary
from camt_mpc.study.campaign_faults import (
    FAULT_COLUMNS,
    FAULT_RANGES,
    check_fault_spec,
    draw_faults,
)
from camt_mpc.study.campaign_store import (  # noqa: F401 (CampaignStore re-exported)
    CampaignStore,
    _pair_name,
    _TerminateAsInterrupt,
    collect_rows,
)

EXECUTORS = ("local", "dask")
"""Where the runs execute: a local process pool (default) or dask.distributed."""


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
    lash_range_rad, delay_range_s, jitter_range_s, loss_range : tuple of float
        Driveline faults drawn per run (uniform; ``(0, 0)``: the base's value, nothing drawn;
        :mod:`camt_mpc.study.campaign_faults`).
    counts_per_rev_choices : tuple of int
        Sensor counts per revolution drawn per run (empty: the base's).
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
    lash_range_rad: tuple[float, float] = (0.0, 0.0)     # driveline faults (campaign_faults)
    delay_range_s: tuple[float, float] = (0.0, 0.0)
    jitter_range_s: tuple[float, float] = (0.0, 0.0)
    loss_range: tuple[float, float] = (0.0, 0.0)
    counts_per_rev_choices: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        check_fault_spec(self)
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

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data of the spec (fault fields only when set: a campaign without faults
        keeps the spec, and so the folder identity, it had before they existed)."""
        d = asdict(self)
        for name in (*FAULT_RANGES, "counts_per_rev_choices"):
            if not any(d[name]):
                del d[name]
        return jsonable(d)


def draw(spec: CampaignSpec, base: ScenarioConfig, k: int) -> tuple[ScenarioConfig, dict]:
    """The k-th draw: a scenario with a mismatched plant and road, and the drawn values.

    The draw depends only on ``(spec.seed, k)``; the run's noise seed is ``spec.seed + k``
    (recorded as ``seed``).
    """
    rng = np.random.default_rng([spec.seed, k])

    def rel(x: float, spread: float) -> float:
        return float(x * (1.0 + rng.uniform(-spread, spread)))

    v = base.vehicle
    plant = replace(v, m_v=rel(v.m_v, spec.mass_rel), k_f=rel(v.k_f, spec.stiffness_rel),
                    c_f=rel(v.c_f, spec.damping_rel))
    segs = list(base.road.segments)
    drawn: dict[str, Any] = {"run": k, "seed": spec.seed + k, "m_v": plant.m_v,
                             "k_f": plant.k_f, "c_f": plant.c_f}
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
                  road=RoadSchedule(tuple(new_segs)), simulation=sim,
                  driveline=draw_faults(spec, base, rng, drawn))
    return cfg, drawn


_KEYS = ("iae_wheel_speed", "settling_time_wheel_speed_s", "final_abs_wheel_speed_err",
         "max_abs_u_Nm", "u_saturated_fraction", "peak_abs_twist_dev_rad", "osc_p2p_wheel_speed",
         "estimation_error_final", "theta_outside_box_s", "mpc_fallback_steps",
         "mpc_infeasible_steps", "mpc_retry_steps", "mpc_internal_error_steps")

TIMING_COLUMNS = ("solve_time_ms_max", "wall_time_s")
"""Wall-clock columns of a row: they vary between repetitions, so identity checks skip them."""

_CONTROLLERS: dict[str, Any] = {}
"""Per-process cache of built controllers: their setup (solver construction and warm-up) depends
only on the nominal design, not on the draw, so a worker builds each once."""


def _controller_key(cfg: ScenarioConfig, kind: str, solver: str | None) -> str | None:
    """What a controller's construction depends on (the nominal design), or None."""
    try:
        return json.dumps(jsonable({
            "kind": kind, "solver": solver, "vehicle": asdict(cfg.vehicle),
            "controller": asdict(cfg.controller), "observer": asdict(cfg.observer),
            "baseline": asdict(cfg.baseline), "road0": asdict(cfg.road.nominal)}),
            sort_keys=True)
    except (TypeError, ValueError):
        return None


def _reset_fully(ctrl: Any) -> None:
    """Return a reused controller to the state of a freshly built one: its own ``reset()`` and
    a ``reset()`` of every online solver it holds (their warm starts)."""
    ctrl.reset()
    stack = list(vars(ctrl).values())
    while stack:
        obj = stack.pop()
        if isinstance(obj, list | tuple):
            stack.extend(obj)
        elif all(callable(getattr(obj, a, None)) for a in ("solve", "warmup", "reset")):
            obj.reset()


def _fresh_controller(setup: Any, kind: str, solver: str | None) -> Any:
    key = _controller_key(setup.config, kind, solver)
    ctrl = _CONTROLLERS.get(key) if key is not None else None
    if ctrl is None:
        ctrl = setup.make_controller(kind, solver)
        if key is not None:
            if len(_CONTROLLERS) >= 16:
                _CONTROLLERS.clear()
            _CONTROLLERS[key] = ctrl
    else:
        _reset_fully(ctrl)
    return ctrl


def run_pair(cfg: ScenarioConfig, drawn: dict, kind: str, solver: str | None = None,
             reuse_controller: bool = True) -> dict:
    """One (run, controller) pair: simulate the drawn scenario and return its row.

    Parameters
    ----------
    cfg, drawn : ScenarioConfig, dict
        From :func:`draw`.
    kind : str
        Controller kind.
    solver : str, optional
        Online solver override.
    reuse_controller : bool
        Reuse (after a full reset) a controller this process built for the same nominal design.
    """
    from camt_mpc.sim.closed_loop import build, simulate

    setup = build(cfg)
    ctrl = _fresh_controller(setup, kind, solver) if reuse_controller else kind
    res = simulate(setup, ctrl, solver=solver)
    m = res.metrics()
    row = dict(drawn)
    row["controller"] = kind
    row.update({k: m.get(k) for k in _KEYS})
    row["solve_time_ms_max"] = m.get("solve_time_ms", {}).get("max")
    row["wall_time_s"] = res.info["wall_time_s"]
    row["mpc_fallback_fraction"] = m.get("mpc_fallback_fraction")
    row["mpc_degraded"] = bool(res.degraded)
    # tracking convergence only: under plant mismatch the observer's model is wrong, so its
    # error keeps a bias (reported separately, as estimation_error_final)
    row["converged"] = bool(math.isfinite(m["settling_time_wheel_speed_s"]))
    if "driveline" in m:
        row.update({k: m.get(k) for k in FAULT_COLUMNS})
    return row


def _one(args: tuple[ScenarioConfig, dict, str, str | None, tuple[str, ...]]) -> dict:
    from camt_mpc.sim.registry import load_plugin

    for module in args[4]:     # a worker process registers the plugins' controllers too
        load_plugin(module)
    return run_pair(*args[:4])


# ------------------------------------------------------------------------------ storage
# ------------------------------------------------------------------------------ executors
Task = tuple[ScenarioConfig, dict, str, str | None, tuple[str, ...]]
"""(drawn scenario, drawn values, controller, solver, plugin modules to import first)."""


def _ignore_sigint() -> None:  # pool workers: the parent handles Ctrl-C
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_local(tasks: list[Task], jobs: int) -> Iterator[dict]:
    """Rows as they complete: in this process (``jobs == 1``) or in a process pool."""
    if jobs == 1:
        for t in tasks:
            yield _one(t)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ex = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_sigint)
    try:
        futures = [ex.submit(_one, t) for t in tasks]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def _run_dask(tasks: list[Task], jobs: int, scheduler: str | None) -> Iterator[dict]:
    """Rows as they complete on dask.distributed (a LocalCluster of ``jobs`` single-threaded
    worker processes when no scheduler address is given)."""
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = [client.submit(_one, t, pure=False) for t in tasks]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        try:
            client.cancel(futures)
        except Exception:  # noqa: BLE001 - best effort while tearing down
            pass
        client.close()
        if cluster is not None:
            cluster.close()


# ------------------------------------------------------------------------------ running
def campaign_identity(spec: CampaignSpec, solver: str | None,
                      base: ScenarioConfig | None = None) -> dict[str, Any]:
    """What identifies a campaign's results: spec, solver and a digest of the base scenario."""
    base = base if base is not None else load_scenario(spec.base)
    text = json.dumps(jsonable(base.to_dict()), sort_keys=True)
    return {"spec": spec.to_dict(), "solver": solver,
            "base_digest": hashlib.sha256(text.encode()).hexdigest()[:16]}


def require_campaign_extras(executor: str = "local", store: bool = True) -> None:
    """Check the optional dependencies of a campaign before any work.

    Parameters
    ----------
    executor : {"local", "dask"}
        ``"dask"`` needs ``dask.distributed``.
    store : bool
        Rows written to disk need ``pyarrow`` (Parquet parts and ``campaign.parquet``).

    Raises
    ------
    MissingExtraError
        One line naming the extra ``[scale]`` (exit code 2 at the command line).
    """
    if store:
        require("pyarrow", "scale", "a campaign's Parquet results")
    if executor == "dask":
        require("dask.distributed", "scale", "--executor dask")


def run_campaign(spec: CampaignSpec, solver: str | None = None, jobs: int = 1,
                 progress: Callable[[int, int], None] | None = None,
                 out_dir: str | Path | None = None, executor: str = "local",
                 scheduler: str | None = None) -> list[dict]:
    """Run every draw with every controller of the spec; one row per (draw, controller).

    Parameters
    ----------
    spec : CampaignSpec
    solver : str, optional
        Online solver override.
    jobs : int
        Worker processes (local pool, or LocalCluster workers for dask).
    progress : callable, optional
        ``progress(done, total)`` in pairs; called first with the pairs already stored.
    out_dir : str or Path, optional
        Resumable output folder (see :class:`CampaignStore`); rows are written as they complete
        and merged into ``campaign.parquet``/``campaign.csv`` at the end or on an interruption.
        Pairs already stored there are not recomputed. Without it nothing is written.
    executor : {"local", "dask"}
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:8786``); dask only.

    Returns
    -------
    list of dict
        All rows of the campaign (stored and new), sorted by run and controller order.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C or SIGTERM, after the finished rows were merged and saved.
    """
    if executor not in EXECUTORS:
        raise ConfigError("--executor", executor, f"one of {', '.join(EXECUTORS)}",
                          choices=EXECUTORS)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError("--jobs", jobs, "an integer >= 1")
    if scheduler is not None and executor != "dask":
        raise ConfigError("--scheduler", scheduler, "only with --executor dask")
    require_campaign_extras(executor, store=out_dir is not None)
    base = load_scenario(spec.base)
    store, done = None, set()
    if out_dir is not None:
        store = CampaignStore(out_dir, campaign_identity(spec, solver, base))
        store.open()
        done = store.done()
    from camt_mpc.sim.registry import check_controller_names, plugin_modules

    plugins = plugin_modules(check_controller_names(spec.controllers, "campaign.controllers"))
    tasks: list[Task] = []
    for k in range(spec.runs):
        kinds = [c for c in spec.controllers if (k, c) not in done]
        if kinds:
            cfg, drawn = draw(spec, base, k)
            tasks += [(cfg, drawn, c, solver, plugins) for c in kinds]
    total = spec.runs * len(spec.controllers)
    n_done = total - len(tasks)
    if progress is not None:
        progress(n_done, total)
    if store is not None:
        store.write_meta("running", pairs_total=total, pairs_done=n_done)
    rows_iter = (_run_local(tasks, jobs) if executor == "local"
                 else _run_dask(tasks, jobs, scheduler))
    return collect_rows(rows_iter, store, spec.controllers, total, n_done, progress, summarise)


SUMMARY_METRICS = ("final_abs_wheel_speed_err", "iae_wheel_speed", "peak_abs_twist_dev_rad",
                   "max_abs_u_Nm", "u_saturated_fraction", "osc_p2p_wheel_speed",
                   "estimation_error_final")
"""Metrics summarised per controller (besides the settling time)."""

_QUANTILES = (("median", 50.0), ("p90", 90.0))


def _values(rows: list[dict], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])


def summarise(rows: list[dict]) -> dict[str, Any]:
    """Per-controller statistics of a campaign, counting non-settled runs explicitly.

    For every controller: ``runs``, ``settled_runs`` and ``settled_fraction`` (the wheel speed
    enters and stays in the 2 % band after the last reference change), the settling time over
    the *settled runs only* (``settling_time_s_settled_runs_only``), and median / p90 / max of
    :data:`SUMMARY_METRICS` over the runs where the metric is finite (``n`` of them; ``None``
    when the metric does not apply to the controller).
    """
    out: dict[str, Any] = {}
    kinds = list(dict.fromkeys(r["controller"] for r in rows))
    for kind in kinds:
        rs = [r for r in rows if r["controller"] == kind]
        st = _values(rs, "settling_time_wheel_speed_s")
        settled = np.isfinite(st)
        d: dict[str, Any] = {"runs": len(rs), "settled_runs": int(settled.sum()),
                             "settled_fraction": float(settled.mean()) if len(rs) else None}
        d["settling_time_s_settled_runs_only"] = (
            summary(st[settled], _QUANTILES) | {"n": int(settled.sum())})
        for key in SUMMARY_METRICS:
            x = _values(rs, key)
            fin = np.isfinite(x)
            d[key] = summary(x[fin], _QUANTILES) | {"n": int(fin.sum())} if fin.any() else None
        d["fallback_steps_total"] = int(np.nansum(_values(rs, "mpc_fallback_steps")))
        out[kind] = d
    return out


_LABELS = {"final_abs_wheel_speed_err": "final |x2| (rad/s)",
           "iae_wheel_speed": "IAE x2 (rad)",
           "peak_abs_twist_dev_rad": "peak |x3| (rad)",
           "max_abs_u_Nm": "max |u| (N m)",
           "u_saturated_fraction": "saturated fraction",
           "osc_p2p_wheel_speed": "oscillation p2p (rad/s)",
           "estimation_error_final": "final |x - xhat|"}


def format_summary(summ: dict[str, Any]) -> str:
    """A readable table of :func:`summarise` (one column per controller; median / p90 / max)."""
    kinds = list(summ)

    def stats(s: dict | None) -> str:
        if not s or s.get("median") is None:
            return "n/a"
        return f"{s['median']:.3g} / {s['p90']:.3g} / {s['max']:.3g}"

    table: list[tuple[str, list[str]]] = [
        ("runs", [str(summ[k]["runs"]) for k in kinds]),
        ("settled (2 % band)", [f"{summ[k]['settled_runs']} "
                                f"({100 * summ[k]['settled_fraction']:.1f} %)" for k in kinds]),
        ("settling time (s), settled only", [stats(summ[k]["settling_time_s_settled_runs_only"])
                                             for k in kinds])]
    table += [(_LABELS[m], [stats(summ[k][m]) for k in kinds]) for m in SUMMARY_METRICS]
    table.append(("MPC fallback steps (total)", [str(summ[k]["fallback_steps_total"])
                                                 for k in kinds]))
    w0 = max(len(name) for name, _ in table)
    widths = [max(len(k), *(len(cells[i]) for _, cells in table)) for i, k in enumerate(kinds)]
    lines = [" " * w0 + "  " + "  ".join(k.rjust(w) for k, w in zip(kinds, widths, strict=True)),
             f"{'':{w0}}  (statistics: median / p90 / max over the runs where finite)"]
    for name, cells in table:
        lines.append(name.ljust(w0) + "  " + "  ".join(
            c.rjust(w) for c, w in zip(cells, widths, strict=True)))
    return "\n".join(lines)


def save_campaign(spec: CampaignSpec, rows: list[dict], out_dir: str | Path,
                  solver: str | None = None) -> Path:
    """Write ``campaign.parquet``, ``campaign.csv`` and ``campaign.json`` of in-memory rows
    (atomically) into ``out_dir``."""
    import pandas as pd

    require_campaign_extras()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame(rows)
    tmp = out / ".campaign.parquet.tmp"
    df.to_parquet(tmp, index=False)
    os.replace(tmp, out / "campaign.parquet")
    atomic_write_text(out / "campaign.csv", df.to_csv(index=False, float_format="%.9g"))
    ident = campaign_identity(spec, solver)
    atomic_write_json(out / "campaign.json", {
        "identity": ident, "spec": ident["spec"], "seed": spec.seed, "status": "complete",
        "pairs_total": spec.runs * len(spec.controllers), "pairs_done": len(rows),
        "summary": summarise(rows), "versions": versions()})
    return out
