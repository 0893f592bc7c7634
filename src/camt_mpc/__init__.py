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
