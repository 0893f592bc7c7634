"""camt-mpc: observer-based LPV model predictive control of a CAMT electric drivetrain.

The package mirrors the method of Akbari et al. (IEEE Access 2021):

* :mod:`camt_mpc.model.params`      -- vehicle and road parameters (Table 1), validated;
* :mod:`camt_mpc.model.plant`       -- nonlinear CAMT plant, eqs. (2)-(3);
* :mod:`camt_mpc.model.lpv`         -- references (5), tracking-error LPV model (6)-(10), polytopes,
  scheduling, discretisation;
* :mod:`camt_mpc.design`      -- offline observer design, Theorem 2 (39)-(42), epsilon (45)-(46);
* :mod:`camt_mpc.online`      -- online one-step-ahead robust MPC, Theorem 1 (15)-(18) + (50);
* :mod:`camt_mpc.sim.closed_loop`    -- hybrid closed loop (continuous plant and observer, sampled MPC);
* :mod:`camt_mpc.sim.results`     -- response objects, metrics, claims; plotting lives in
  :mod:`camt_mpc.plotting` and the command line in :mod:`camt_mpc.cli`.

Sign convention everywhere: ``u = +F x``.
"""

from camt_mpc.errors import (
    CamtMpcError,
    ConfigError,
    SolverError,
    UncertifiedDesignError,
)
from camt_mpc.settings import Tolerances

__version__ = "0.1.0"

__all__ = [
    "CamtMpcError",
    "ConfigError",
    "SolverError",
    "Tolerances",
    "UncertifiedDesignError",
    "__version__",
]
