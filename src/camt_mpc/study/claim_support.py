"""Support of the claim table (:mod:`camt_mpc.study.claims`): the typed set of runs, the claim
record, the context the claim functions read, signal helpers and the printed table."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from functools import cached_property
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.sim.metrics import SETTLING_BAND, compute_metrics
from camt_mpc.sim.results import SimulationResult

# ----------------------------------------------------------------------------- the runs
RUN_DESCRIPTIONS: dict[str, str] = {
    "s1_proposed": "scenario 1, proposed observer-based LPV-MPC",
    "s1_baseline": "scenario 1, baseline [4]",
    "s1_proposed_no_aero": "scenario 1, proposed, without the aerodynamic change at t = 1 s",
    "s2_proposed": "scenario 2, proposed",
    "s2_baseline": "scenario 2, baseline [4]",
    "s2_proposed_design_L": "scenario 2, proposed with the Theorem 2 observer gains",
    "s2_proposed_box09": "scenario 2, proposed with the polytope box [0, 0.9]",
}
"""The runs the claims can use, by name."""

CERTIFICATE = "observer_certificate"
"""Name of the non-run input (certificate of (39) with the gains (51)) in ``needs``."""


@dataclass(frozen=True)
class ReproductionRuns:
    """The typed set of runs the claims are evaluated on; a run not made is ``None``.

    Build it from a mapping with :meth:`from_mapping`, which rejects unknown names (a typo must
    not silently skip a claim).
    """

    s1_proposed: SimulationResult | None = None
    s1_baseline: SimulationResult | None = None
    s1_proposed_no_aero: SimulationResult | None = None
    s2_proposed: SimulationResult | None = None
    s2_baseline: SimulationResult | None = None
    s2_proposed_design_L: SimulationResult | None = None
    s2_proposed_box09: SimulationResult | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None and not isinstance(v, SimulationResult):
                raise ConfigError(f"runs.{f.name}", type(v).__name__, "a SimulationResult or None")

    @classmethod
    def from_mapping(cls, runs: Mapping[str, SimulationResult]) -> ReproductionRuns:
        """Runs by name (:data:`RUN_DESCRIPTIONS`); an unknown name raises :class:`ConfigError`."""
        names = [f.name for f in fields(cls)]
        for key in runs:
            if key not in names:
                raise ConfigError(f"runs.{key}", key, f"a run name: {', '.join(names)}",
                                  choices=names)
        return cls(**dict(runs))

    def available(self) -> tuple[str, ...]:
        """Names of the runs present."""
        return tuple(f.name for f in fields(self) if getattr(self, f.name) is not None)


# ----------------------------------------------------------------------------- claim records
@dataclass(frozen=True)
class Claim:
    """One claim, checked or not.

    Attributes
    ----------
    id : str
        Identifier of the note (G-1, S1-1, ...).
    statement : str
        What the paper claims (or, for G-2b, the note's fact).
    criterion : str
        How PASS is decided.
    why : str
        Why this criterion and threshold are a fair reading of the paper's sentence.
    proposed, baseline : dict
        Measured quantities (SI units) for each controller (empty when not applicable).
    passed : bool
        The verdict (``False`` when not evaluated).
    evaluated : bool
        ``False`` when the runs it needs are missing (listed in ``missing``).
    missing : tuple of str
    """

    id: str
    statement: str
    criterion: str
    why: str = ""
    proposed: dict[str, Any] = field(default_factory=dict)
    baseline: dict[str, Any] = field(default_factory=dict)
    passed: bool = False
    evaluated: bool = True
    missing: tuple[str, ...] = ()

    @property
    def verdict(self) -> str:
        """``PASS``, ``FAIL`` or ``NOT EVALUATED``."""
        if not self.evaluated:
            return "NOT EVALUATED"
        return "PASS" if self.passed else "FAIL"

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON)."""
        d = asdict(self)
        d["missing"] = list(self.missing)
        d["verdict"] = self.verdict
        return d


@dataclass(frozen=True)
class Outcome:
    """What a claim function returns: the measurements and the verdict."""

    proposed: dict[str, Any]
    baseline: dict[str, Any]
    passed: bool


@dataclass
class ClaimContext:
    """What the claim functions read: the runs, the model, the certificate; metrics cached."""

    runs: ReproductionRuns
    model: Any
    certificate: Mapping[str, Any] | None = None
    _metrics: dict[str, dict[str, Any]] = field(default_factory=dict)

    def run(self, name: str) -> SimulationResult:
        """The run ``name``; ``"a|b"`` is the first of ``a``, ``b`` present."""
        for alt in name.split("|"):
            r = getattr(self.runs, alt)
            if r is not None:
                return r
        raise KeyError(f"run {name!r} is not in the set (the claim table lists it in needs)")

    def metrics(self, name: str) -> dict[str, Any]:
        """:func:`camt_mpc.sim.metrics.compute_metrics` of a run, computed once."""
        if name not in self._metrics:
            self._metrics[name] = compute_metrics(self.run(name))
        return self._metrics[name]

    @cached_property
    def A_vertices(self) -> list[np.ndarray]:
        """Vertex matrices of the polytopic model."""
        return list(self.model.A_vertices)


@dataclass(frozen=True)
class ClaimSpec:
    """A row of the claim table."""

    id: str
    statement: str
    needs: tuple[str, ...]
    """Run names (or :data:`CERTIFICATE`) the claim reads; ``"a|b"`` needs either."""
    criterion: str
    why: str
    measure: Callable[[ClaimContext], Outcome]


# ----------------------------------------------------------------------------- signal helpers
def _mask(r: SimulationResult, t0: float, t1: float = np.inf) -> np.ndarray:
    t = r.data["t"]
    return (t >= t0 - 1e-12) & (t <= t1 + 1e-12)


def window(r: SimulationResult, key: str, t0: float, t1: float = np.inf) -> np.ndarray:
    return r.data[key][_mask(r, t0, t1)]


def band(r: SimulationResult) -> float:
    """The 2 % settling band (rad/s) around the final reference."""
    return SETTLING_BAND * r.config.reference.final_value


def steady(r: SimulationResult, key: str = "x2", span: float = 0.5) -> float:
    """Mean of ``key`` over the last ``span`` seconds (the steady-state value)."""
    return float(np.mean(window(r, key, r.data["t"][-1] - span)))


def time_to_fraction(r: SimulationResult, frac: float) -> float:
    """Time after which ||x - xhat|| stays below ``frac`` of its initial value (inf: never)."""
    e, t = r.data["est_err_norm"], r.data["t"]
    thr = frac * e[0] if e[0] > 0 else frac
    above = np.nonzero(e > thr)[0]
    if len(above) == 0:
        return 0.0
    if above[-1] == len(e) - 1:
        return float("inf")
    return float(t[above[-1] + 1])


def tone_amplitude(t: np.ndarray, x: np.ndarray, f: float) -> float:
    """Least-squares amplitude of a tone at ``f`` (Hz) in ``x(t)`` beside a quadratic trend."""
    tt = t - t[0]
    w = 2 * np.pi * f
    basis = np.column_stack([np.ones_like(tt), tt, tt**2, np.sin(w * tt), np.cos(w * tt)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return float(np.hypot(coef[3], coef[4]))


def extrema_count(x: np.ndarray) -> int:
    dx = np.diff(x)
    dx = dx[np.abs(dx) > 1e-9 * max(1.0, float(np.max(np.abs(x))))]
    return int(np.sum(np.sign(dx[1:]) != np.sign(dx[:-1])))


INITIAL_SKIP_S = 0.1
"""Amplitude readings skip the first 0.1 s (10 samples): the initial error x~(0) alone drives
the first samples (the baseline's u(0) = K x~(0) is about 720 N m, saturated by any bound)."""


def amplitudes(r: SimulationResult, key: str) -> dict[str, float]:
    """Peak over the run, peak after :data:`INITIAL_SKIP_S`, peak-to-peak and RMS of a signal."""
    x = r.data[key]
    late = window(r, key, INITIAL_SKIP_S)
    return {f"peak_{key}": float(np.max(np.abs(x))),
            f"peak_{key}_after_0p1s": float(np.max(np.abs(late))),
            f"p2p_{key}": float(np.ptp(x)),
            f"rms_{key}": float(np.sqrt(np.mean(x**2)))}


def saturated_fraction(r: SimulationResult, t0: float = INITIAL_SKIP_S) -> float:
    u = window(r, "u", t0)
    return float(np.mean(np.abs(u) >= float(r.info["u_max"]) * (1 - 1e-9)))


def baseline_K(r: SimulationResult) -> np.ndarray:
    return np.atleast_2d(np.asarray(r.info["baseline_K"], dtype=float))


def settles(m: Mapping[str, Any]) -> dict[str, Any]:
    return {"settling_time_wheel_speed_s": m["settling_time_wheel_speed_s"],
            "final_abs_x2": m["final_abs_wheel_speed_err"]}


def solves(r: SimulationResult) -> list[Any]:
    """MPC records of the samples where the online problem was solved (or tried and failed)."""
    from camt_mpc.control.mpc import Branch

    return [x for x in r.mpc_records if x.branch in (Branch.SOLVED, Branch.FALLBACK)]


def format_claims_table(claims: list[Claim]) -> str:
    """A plain-text table: id, verdict, criterion, why, key measurements; a summary line."""
    lines = [f"{'claim':6} {'verdict':13} criterion", "-" * 100]
    for c in claims:
        lines.append(f"{c.id:6} {c.verdict:13} {c.criterion}")
        lines.append(f"{'':20}why: {c.why}")
        if not c.evaluated:
            lines.append(f"{'':20}missing: {', '.join(c.missing)}")
        for who, d in (("proposed", c.proposed), ("baseline", c.baseline)):
            if d:
                items = ", ".join(f"{k}={_fmt(v)}" for k, v in list(d.items())[:10])
                lines.append(f"{'':20}{who}: {items}")
    done = [c for c in claims if c.evaluated]
    lines.append("-" * 100)
    lines.append(f"{sum(c.passed for c in done)} of {len(done)} evaluated claims pass")
    skipped = [c.id for c in claims if not c.evaluated]
    if skipped:
        lines.append(f"not evaluated ({len(skipped)}): {', '.join(skipped)}")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items()) + "}"
    return str(v)
