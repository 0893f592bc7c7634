"""camt-mpc: observer-based LPV model predictive control of a CAMT electric drivetrain.

The package is laid out as the method of Akbari et al. (IEEE Access 2021), one role per
subpackage, imports going one way (down this list):

* :mod:`camt_mpc.paper`, :mod:`camt_mpc.settings` -- the paper's and the note's numbers; the
  numerical settings (tolerances, Clarabel, the interior-point method);
* :mod:`camt_mpc.model` -- vehicle and road parameters (Table 1), the nonlinear plant (2)-(3),
  the polytopic LPV tracking-error model (5)-(11), drive cycles;
* :mod:`camt_mpc.design` -- offline observer design, Theorem 2 (39)-(42) with the SVD change of
  variables, the numpy certificate of (41), epsilon (45)-(46);
* :mod:`camt_mpc.online` -- the online problem (15)-(18) + (50), its verification, the tie-break
  and its solvers (:mod:`camt_mpc.online.solvers`: reference, Clarabel API, tailored IPM);
* :mod:`camt_mpc.control` -- the controllers: the proposed MPC, the LPV observer (28), the
  baseline [4] and the peers (LQR, PI, linear MPC, NMPC + EKF);
* :mod:`camt_mpc.sim` -- scenario configuration, the hybrid closed loop (Fig. 3), results and
  metrics;
* :mod:`camt_mpc.study` -- claims, the reproduction, campaigns, benchmarks;
* :mod:`camt_mpc.plotting`, :mod:`camt_mpc.cli` -- figures and the command line, on top.

Sign convention everywhere: ``u = +F x``.

Public API (``import camt_mpc as cm``; :mod:`camt_mpc.api`): :func:`load_scenario`,
:func:`build`, :func:`simulate`, :func:`design`, :func:`compare`, :func:`scenarios`,
:func:`controllers`, :func:`register_controller`, :class:`SimulationResult`,
:class:`Tolerances` and the error classes. Everything but the errors
and the settings is imported on first use (``import camt_mpc`` loads neither numba nor CVXPY);
the deep imports (``camt_mpc.sim.closed_loop.simulate`` ...) are the same objects.
"""

from __future__ import annotations

import importlib
from typing import Any

from camt_mpc.errors import (
    CamtMpcError,
    ConfigError,
    MissingExtraError,
    NonFiniteResultError,
    SolverError,
    UncertifiedDesignError,
)
from camt_mpc.settings import Tolerances

__version__ = "0.1.0"

_LAZY = {
    "load_scenario": "camt_mpc.sim.loader",
    "build": "camt_mpc.sim.closed_loop",
    "simulate": "camt_mpc.sim.closed_loop",
    "compare": "camt_mpc.study.compare",
    "scenarios": "camt_mpc.api",
    "controllers": "camt_mpc.api",
    "register_controller": "camt_mpc.sim.registry",
    "SimulationResult": "camt_mpc.sim.results",
}
"""Public name -> module that defines it (imported on first access)."""


def __getattr__(name: str) -> Any:
    """Import a public name of :data:`_LAZY` on first use (PEP 562)."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name == "design":   # the subpackage camt_mpc.design, callable as cm.design(...)
        return importlib.import_module("camt_mpc.design")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | {"design"})


__all__ = [
    "CamtMpcError",
    "ConfigError",
    "MissingExtraError",
    "NonFiniteResultError",
    "SimulationResult",
    "SolverError",
    "Tolerances",
    "UncertifiedDesignError",
    "__version__",
    "build",
    "compare",
    "controllers",
    "design",
    "load_scenario",
    "register_controller",
    "scenarios",
    "simulate",
]
