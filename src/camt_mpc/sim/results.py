"""Response objects (python-control style): data, metrics, ``.to_pandas()``, ``.plot()``,
``.save(dir)``. Results are written as CSV + JSON, atomically; nothing is pickled.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from camt_mpc.serialize import atomic_write_json, atomic_write_text, jsonable, versions
from camt_mpc.sim.config import ScenarioConfig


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
    compute_times_s : ndarray
        Wall time (s) of every call of the controller's law (one per sample for a sampled
        controller; empty for continuous-time feedback, whose calls are per RK4 stage).
    """

    config: ScenarioConfig
    controller: str
    data: dict[str, np.ndarray]
    mpc_records: list = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    problem_log: list = field(default_factory=list)
    compute_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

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
        """Scalar performance metrics (SI units), only those that apply to the controller; see
        :func:`camt_mpc.sim.metrics.compute_metrics`."""
        from camt_mpc.sim.metrics import compute_metrics

        return compute_metrics(self)

    @property
    def label(self) -> str:
        """``"<scenario> <controller>"``, the run's name in messages."""
        return f"{self.config.name} {self.controller}"

    def check_finite(self) -> None:
        """Raise :class:`~camt_mpc.errors.NonFiniteResultError` naming the first trajectory
        column (and its first time) or compute time that is not finite.

        Called by :func:`~camt_mpc.sim.closed_loop.simulate` on every run and by
        :func:`~camt_mpc.sim.metrics.compute_metrics`: a non-finite run is an error, never a
        metric (NaN would otherwise compare as "inside the settling band").
        """
        from camt_mpc.errors import NonFiniteResultError

        t = np.asarray(self.data.get("t", []), dtype=float)
        for name, col in self.data.items():
            a = np.asarray(col)
            if a.dtype.kind not in "fciub":
                continue
            bad = ~np.isfinite(a)
            if np.any(bad):
                k = int(np.argmax(bad))
                at = float(t[k]) if k < len(t) and np.isfinite(t[k]) else None
                raise NonFiniteResultError(self.label, f"trajectory column {name!r}", at,
                                           hint=" (the loop diverged or the integration step "
                                           "is too coarse for it; docs/failure-policy.md)")
        if not np.all(np.isfinite(np.asarray(self.compute_times_s, dtype=float))):
            raise NonFiniteResultError(self.label, "a compute time")

    def fallback_fraction(self) -> float | None:
        """Fraction of the MPC's samples without a verified gain (fallback to F(k-1) or NaN
        guard); ``None`` for a controller without an MPC log."""
        from camt_mpc.control.mpc import Branch

        recs = self.mpc_records
        if not recs:
            return None
        bad = sum(1 for x in recs if x.branch in (Branch.FALLBACK, Branch.NAN_GUARD))
        return bad / len(recs)

    @property
    def degraded(self) -> bool:
        """True when :meth:`fallback_fraction` exceeds ``controller.max_fallback_fraction``
        (the command line then exits with code 3)."""
        frac = self.fallback_fraction()
        return frac is not None and frac > self.config.controller.max_fallback_fraction

    def warnings(self) -> list[str]:
        """One-line warnings about the run: the MPC rarely produced a verified gain (see
        :attr:`degraded`), or the true theta left the design box of the observer's certificate
        (the guarantees of Theorem 2 and of the polytope assume it stays inside)."""
        out = []
        if self.degraded:
            n = len(self.mpc_records)
            frac = self.fallback_fraction() or 0.0
            lim = self.config.controller.max_fallback_fraction
            out.append(f"the MPC had no verified gain at {round(frac * n)} of {n} samples "
                       f"({100 * frac:.3g} %, above controller.max_fallback_fraction = "
                       f"{100 * lim:.3g} %) and kept F(k-1): this run does not show the "
                       "controller working (exit code 3)")
        m = self.metrics()
        if m.get("mpc_internal_error_steps", 0) > 0:   # a bug, never merged with fallbacks
            first = next(x for x in self.mpc_records if x.branch == "internal_error")
            out.append(f"the controller raised an unexpected exception at "
                       f"{m['mpc_internal_error_steps']} sample(s) and kept F(k-1) there "
                       f"(first at t = {first.t:.6g} s: {first.status}); this is a bug in "
                       "camt-mpc or in a registered controller, not a numerical failure")
        if m.get("theta_outside_box_s", 0.0) > 0:
            lo, hi = self.config.observer.theta_bounds
            how = ("the box computed from the scenario (a finding: its margin "
                   f"observer.theta_margin = {self.config.observer.theta_margin:g} was too "
                   "small for this run) "
                   if self.config.observer.theta_auto else "the design box ")
            out.append(f"theta left {how}[{lo:.4g}, {hi:.4g}] for "
                       f"{m['theta_outside_box_s']:.3g} s (range {m['theta_min']:.3g} .. "
                       f"{m['theta_max']:.3g} N m s/rad): the certificate does not cover that "
                       "time")
        of_warning = self.info.get("offset_free", {}).get("warning")
        if of_warning:   # proposed-of: a load beyond the input bound (a counted offset)
            out.append(of_warning)
        return out

    def plot(self, ax=None):
        """Plot states, references, estimates and input of this run (needs matplotlib).

        Parameters
        ----------
        ax : sequence of 4 matplotlib Axes, optional
            Axes to draw into (states omega_m, omega_w, phi and the input); new ones by default.

        Returns
        -------
        matplotlib.figure.Figure
            The figure, titled with the scenario and the controller; the controller's colour is
            the one it has in every figure (:data:`camt_mpc.plotting.CONTROLLER_COLOURS`).
        """
        from camt_mpc.plotting import plot_result

        return plot_result(self, ax=ax)

    # ---------------------------------------------------------------- persistence
    def save(self, directory: str | Path, decimate: int | str | None = "auto",
             figure: bool = False) -> Path:
        """Write ``trajectory.csv``, ``mpc_steps.csv``, ``metrics.json`` and ``config.json``.

        Each file is written to a temporary name and renamed, so an interrupted save never
        leaves a half-written file behind. Metrics are always computed from the full-rate data.

        Parameters
        ----------
        directory : path
            Output folder (created).
        decimate : int, "auto" or None
            Keep every ``decimate``-th row of the trajectory. ``"auto"`` (default): the full
            RK4 rate for runs up to :data:`FULL_RATE_MAX_S` (10 s), else one row per sampling
            period T of the controller (100 Hz with T = 10 ms); ``None`` or 1: full rate.
        figure : bool
            Also save :meth:`plot` as ``figure.png`` and ``figure.pdf``.
        """
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        step = self.decimation(decimate)
        df = self.to_pandas()
        if step > 1:
            df = df.iloc[::step]
        atomic_write_text(out / "trajectory.csv", df.to_csv(float_format="%.9g"))
        steps = self.steps_to_pandas()
        if len(steps):
            atomic_write_text(out / "mpc_steps.csv", steps.to_csv(index=False,
                                                                  float_format="%.9g"))
        from camt_mpc.sim.metrics import json_metrics
        atomic_write_json(out / "metrics.json", json_metrics(self.metrics()))
        cfg = run_config(self)
        cfg["trajectory_decimation"] = step
        atomic_write_json(out / "config.json", cfg)
        if figure:
            from camt_mpc.plotting import save_figure

            save_figure(self.plot(), out, "figure")
        return out

    def decimation(self, decimate: int | str | None = "auto") -> int:
        """Row step :meth:`save` uses for ``decimate``; 1 means full rate.

        Parameters
        ----------
        decimate : int, "auto" or None
            Keep every ``decimate``-th row; ``"auto"``: one row per sampling period T for runs
            longer than 10 s, every row otherwise; ``None``: every row.

        Returns
        -------
        int
            The row step.
        """
        if decimate is None:
            return 1
        if decimate == "auto":
            sim = self.config.simulation
            if sim.t_end_s <= FULL_RATE_MAX_S:
                return 1
            return max(1, int(round(self.config.controller.T / sim.dt_s)))
        if isinstance(decimate, bool) or not isinstance(decimate, int) or decimate < 1:
            from camt_mpc.errors import ConfigError

            raise ConfigError("decimate", decimate, "a positive integer, \"auto\" or None")
        return decimate


FULL_RATE_MAX_S = 10.0
"""Runs up to this horizon (s) are saved at the full RK4 rate by ``save(decimate="auto")``."""


def run_config(result: SimulationResult) -> dict[str, Any]:
    """Resolved configuration, versions, seed and run metadata of a result."""
    return {
        "scenario": result.config.to_dict(),
        "controller": result.controller,
        "run": jsonable(result.info),
        "seed": result.config.simulation.seed,
        "versions": versions(),
    }
