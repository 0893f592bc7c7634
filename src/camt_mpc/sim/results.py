"""Response objects (python-control style): data, metrics, ``.to_pandas()``, ``.plot()``,
``.save(dir)``. Results are written as CSV + JSON, atomically; nothing is pickled.
"""

from __future__ import annotations

import json
import math
import os
import platform
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from camt_mpc.sim.config import ScenarioConfig

SETTLING_BAND = 0.02
"""Relative band of the settling time (2 %)."""


@dataclass
class SimulationResult:
    """One closed-loop run.

    Attributes
    ----------
    config : ScenarioConfig
        The fully resolved scenario.
    controller : str
        ``"proposed"`` or ``"baseline"``.
    data : dict of ndarray
        Trajectory on the RK4 grid: time (s), states (rad/s, rad/s, rad), references, error
        states x1..x3, estimates xhat1..xhat3, u and T_m (N m), theta and theta_hat
        (N m s/rad), the effective disturbance w_eff and road torque T_road (N m), and the
        estimation-error norm.
    mpc_records : list of MPCStepRecord
        Per-sample log of the online MPC (empty for the baseline).
    info : dict
        Run metadata (solver, observer gains, eps, wall time...).
    problem_log : list of (xs, Fs_prev)
        The scaled online problems solved (for replay benchmarks).
    """

    config: ScenarioConfig
    controller: str
    data: dict[str, np.ndarray]
    mpc_records: list = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    problem_log: list = field(default_factory=list)

    # ---------------------------------------------------------------- data access
    @property
    def t(self) -> np.ndarray:
        """Time grid (s)."""
        return self.data["t"]

    def to_pandas(self):
        """Trajectory as a :class:`pandas.DataFrame` indexed by time (s)."""
        import pandas as pd

        return pd.DataFrame(self.data).set_index("t")

    def steps_to_pandas(self):
        """Per-sample MPC log as a :class:`pandas.DataFrame` (empty for the baseline)."""
        import pandas as pd

        rows = []
        for r in self.mpc_records:
            d = asdict(r)
            F = d.pop("F")
            for j, f in enumerate(F):
                d[f"F{j + 1}"] = f
            rows.append(d)
        return pd.DataFrame(rows)

    def metrics(self) -> dict[str, Any]:
        """Scalar performance metrics (SI units); see :func:`compute_metrics`."""
        return compute_metrics(self)

    def plot(self, ax=None):
        """Plot states, references, estimates and input (needs matplotlib)."""
        from camt_mpc.plotting import plot_result

        return plot_result(self, ax=ax)

    # ---------------------------------------------------------------- persistence
    def save(self, directory: str | Path) -> Path:
        """Write ``trajectory.csv``, ``mpc_steps.csv``, ``metrics.json`` and ``config.json``.

        Each file is written to a temporary name and renamed, so an interrupted save never
        leaves a half-written file behind.
        """
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "trajectory.csv", self.to_pandas().to_csv(float_format="%.9g"))
        steps = self.steps_to_pandas()
        if len(steps):
            atomic_write_text(out / "mpc_steps.csv", steps.to_csv(index=False,
                                                                  float_format="%.9g"))
        atomic_write_json(out / "metrics.json", self.metrics())
        atomic_write_json(out / "config.json", run_config(self))
        return out


def run_config(result: SimulationResult) -> dict[str, Any]:
    """Resolved configuration, versions, seed and run metadata of a result."""
    return {
        "scenario": result.config.to_dict(),
        "controller": result.controller,
        "run": _jsonable(result.info),
        "seed": result.config.simulation.seed,
        "versions": versions(),
    }


def versions() -> dict[str, str]:
    """Versions of Python, the platform and the numerical packages in use."""
    import importlib.metadata as md

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for pkg in ("camt-mpc", "numpy", "scipy", "cvxpy", "clarabel", "numba", "pandas",
                "matplotlib"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


# ---------------------------------------------------------------------------- metrics
def settling_time(t: np.ndarray, y: np.ndarray, ref: np.ndarray, t_from: float,
                  band: float = SETTLING_BAND) -> float:
    """First time (s, measured from ``t_from``) after which ``|y - ref| <= band |ref|`` holds
    until the end; ``inf`` if never."""
    mask = t >= t_from - 1e-12
    tt, err, r = t[mask], np.abs(y[mask] - ref[mask]), np.abs(ref[mask])
    outside = np.nonzero(err > band * r)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last == len(tt) - 1:
        return math.inf
    return float(tt[last + 1] - t_from)


def compute_metrics(result: SimulationResult) -> dict[str, Any]:
    """Metrics of a run (SI units).

    Keys: ``controller``, ``iae_wheel_speed`` (integral of |x2|, rad), ``iae_motor_speed``,
    ``settling_time_wheel_speed_s`` and ``settling_time_motor_speed_s`` (2 % band, after the last
    reference change), ``max_abs_u_Nm``, ``max_abs_Tm_Nm``, ``u_saturated_fraction``,
    ``peak_abs_twist_dev_rad`` (max |x3| after the last reference change),
    ``osc_p2p_wheel_speed`` (peak-to-peak of x2 over the last 40 % of the run, rad/s),
    ``final_abs_wheel_speed_err`` (rad/s), ``estimation_error_final``, ``theta_outside_box_s``,
    ``mpc_steps``, ``mpc_solved_steps``, ``mpc_held_steps``, ``mpc_infeasible_steps``,
    ``mpc_fallback_steps``, ``mpc_time_limit_steps``, ``mpc_retry_steps``, ``mpc_nan_guard_steps``,
    ``mpc_coupling_active_steps``, ``u_unsat_exceed_steps``, ``solve_time_ms``
    (``median``, ``p90``, ``p99``, ``max`` over the solved or attempted steps).
    """
    d = result.data
    cfg = result.config
    t = d["t"]
    dt = cfg.simulation.dt_s
    t_last_ref = cfg.reference.last_change_s
    after = t >= t_last_ref - 1e-12
    tail = t >= t[-1] - 0.4 * (t[-1] - t[0]) - 1e-12
    box_lo, box_hi = cfg.observer.theta_bounds
    outside = (d["theta"] < box_lo) | (d["theta"] > box_hi)
    u_max = float(result.info["u_max"])   # the bound the controller actually applied
    recs = result.mpc_records
    attempted = [r for r in recs if r.branch in ("solved", "fallback")]
    times = np.array([r.solve_time_ms for r in attempted]) if attempted else np.array([])
    infeasible = sum(1 for r in attempted if r.status == "infeasible")
    m = {
        "controller": result.controller,
        "scenario": cfg.name,
        "iae_wheel_speed": float(_trapz(np.abs(d["x2"]), t)),
        "iae_motor_speed": float(_trapz(np.abs(d["x1"]), t)),
        "settling_time_wheel_speed_s": settling_time(t, d["omega_w"], d["omega_w_ref"],
                                                     t_last_ref),
        "settling_time_motor_speed_s": settling_time(t, d["omega_m"], d["omega_m_ref"],
                                                     t_last_ref),
        "max_abs_u_Nm": float(np.max(np.abs(d["u"]))),
        "max_abs_Tm_Nm": float(np.max(np.abs(d["T_m"]))),
        "u_saturated_fraction": float(np.mean(np.abs(d["u"]) >= u_max * (1 - 1e-9))),
        "peak_abs_twist_dev_rad": float(np.max(np.abs(d["x3"][after]))),
        "osc_p2p_wheel_speed": float(np.ptp(d["x2"][tail])),
        "osc_p2p_motor_speed": float(np.ptp(d["x1"][tail])),
        "osc_p2p_twist": float(np.ptp(d["x3"][tail])),
        "final_abs_wheel_speed_err": float(abs(d["x2"][-1])),
        "rms_wheel_speed_err": float(np.sqrt(np.mean(d["x2"] ** 2))),
        "max_abs_wheel_speed_err_after_1s": float(np.max(np.abs(d["x2"][t >= min(1.0, t[-1])]))),
        "final_abs_motor_speed_err": float(abs(d["x1"][-1])),
        "final_abs_twist_err": float(abs(d["x3"][-1])),
        "estimation_error_final": float(d["est_err_norm"][-1]),
        "theta_min": float(np.min(d["theta"])),
        "theta_max": float(np.max(d["theta"])),
        "theta_outside_box_s": float(np.sum(outside[:-1]) * dt),
        "mpc_steps": len(recs),
        "mpc_solved_steps": sum(1 for r in recs if r.branch == "solved"),
        "mpc_held_steps": sum(1 for r in recs if r.branch == "held"),
        "mpc_infeasible_steps": infeasible,
        "mpc_fallback_steps": sum(1 for r in recs if r.branch == "fallback"),
        "mpc_time_limit_steps": sum(1 for r in recs if r.status == "time_limit"),
        "mpc_retry_steps": sum(1 for r in recs if r.attempts > 1),
        "mpc_nan_guard_steps": sum(1 for r in recs if r.branch == "nan_guard"),
        "mpc_coupling_active_steps": sum(1 for r in recs if r.coupling_active),
        "u_unsat_exceed_steps": sum(1 for r in recs
                                    if np.isfinite(r.u_unsat) and abs(r.u_unsat) > u_max),
        "solve_time_ms": _quantiles(times),
        "wall_time_s": float(result.info.get("wall_time_s", float("nan"))),
    }
    return m


def _quantiles(x: np.ndarray) -> dict[str, float | None]:
    if len(x) == 0:
        return {"median": None, "p90": None, "p99": None, "max": None}
    return {"median": float(np.median(x)), "p90": float(np.percentile(x, 90)),
            "p99": float(np.percentile(x, 99)), "max": float(np.max(x))}


def _trapz(y: np.ndarray, x: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


# ---------------------------------------------------------------------------- writing
def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON (non-finite floats as null/"inf")."""
    atomic_write_text(path, json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n")
