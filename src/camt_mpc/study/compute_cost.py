"""A load-independent measure of the online computation (claim S1-8, issue 20 item 3).

Wall-clock solve times change with whatever else runs on the machine (with three CPU-bound
processes on two cores the worst solve of the reproduction went from ~6 ms to ~11-19 ms and
the verdict of S1-8 flipped). The claim is therefore decided on the *work* of each sample,
counted by the solver, priced once on a quiet machine:

    t_model = c_attempt * attempts + c_ipm * n_ipm + c_tb * n_tb            (ms)

with ``attempts`` the minimum-gamma solves of the sample (alpha retries), ``n_ipm`` the
interior-point iterations of all of them (warm, cold retries, restarts; recorded per sample
as ``ipm_iterations_total``) and ``n_tb`` the tie-break's Newton iterations. The coefficients
are a non-negative least-squares fit of the thread CPU time of every solved sample of the
scenarios (``benchmarks/bench_compute_cost.py``), scaled up by the largest measured / fitted
ratio, so that the model bounds every sample of the benchmark; they are stored with the
processor, the date and the command in ``camt_mpc/data/compute_cost.json``. The iteration
counts do not depend on the load (they depend on the data and, through rounding, on the
BLAS kernels), so neither does the verdict. Compile time is outside the measure: the numba
kernels are compiled (or loaded from the cache) by ``warmup()`` before the loop, and the
model counts iterations only.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["CostModel", "fit_cost_model", "load_cost_model", "write_cost_model"]

_FILE = "compute_cost.json"


@dataclass(frozen=True)
class CostModel:
    """Per-unit costs of the online computation (ms), measured once.

    Attributes
    ----------
    c_attempt_ms, c_ipm_ms, c_tb_ms : float
        Cost of one minimum-gamma attempt (set-up, verification), of one interior-point
        iteration and of one tie-break Newton iteration (bound factor included).
    bound_factor : float
        The factor applied to the least-squares fit (largest measured / fitted ratio).
    processor, date, command : str
        Where, when and how the costs were measured.
    samples : int
        Samples of the fit.
    load_average : float
        The 1-minute load average when it was measured (the minimum CPU time of several
        repetitions is fitted; a loaded machine gives larger, i.e. pessimistic, costs).
    """

    c_attempt_ms: float
    c_ipm_ms: float
    c_tb_ms: float
    bound_factor: float
    processor: str
    date: str
    command: str
    samples: int
    load_average: float = float("nan")

    def predict_ms(self, attempts: int, ipm_iterations: int, tb_iterations: int) -> float:
        """Modelled time (ms) of a sample with these counts."""
        return float(self.c_attempt_ms * attempts + self.c_ipm_ms * ipm_iterations
                     + self.c_tb_ms * tb_iterations)


def fit_cost_model(rows: list[dict], command: str = "") -> CostModel:
    """Fit :class:`CostModel` to rows with ``attempts``, ``ipm``, ``tb`` and ``cpu_ms``."""
    from scipy.optimize import nnls

    from camt_mpc.serialize import versions

    A = np.array([[r["attempts"], r["ipm"], r["tb"]] for r in rows], dtype=float)
    b = np.array([r["cpu_ms"] for r in rows], dtype=float)
    keep = np.isfinite(b)
    coef, _res = nnls(A[keep], b[keep])
    fitted = A[keep] @ coef
    factor = float(np.max(b[keep] / np.maximum(fitted, 1e-12)))
    coef = coef * max(factor, 1.0)
    v = versions(machine=True)
    return CostModel(float(coef[0]), float(coef[1]), float(coef[2]), max(factor, 1.0),
                     str(v.get("cpu", v.get("processor", ""))),
                     time.strftime("%Y-%m-%d", time.gmtime()), command, int(keep.sum()),
                     float(os.getloadavg()[0]))


def write_cost_model(model: CostModel, path: str | Path | None = None) -> Path:
    """Store ``model`` (default: the package's data file) atomically; returns the path."""
    from camt_mpc.serialize import atomic_write_json

    if path is None:
        path = Path(str(resources.files("camt_mpc") / "data" / _FILE))
    atomic_write_json(Path(path), asdict(model))
    return Path(path)


def load_cost_model(path: str | Path | None = None) -> CostModel:
    """The stored :class:`CostModel` (default: the package's data file)."""
    if path is None:
        text = (resources.files("camt_mpc") / "data" / _FILE).read_text()
    else:
        text = Path(path).read_text()
    d = json.loads(text)
    if d.get("load_average") is None:
        d["load_average"] = float("nan")
    return CostModel(**d)
