"""Peer controllers to compare the proposed LPV-MPC with (beyond the paper's baseline [4]).

Each implements the simulator's :class:`~camt_mpc.sim.closed_loop.Controller` interface and
saturates ``|u| <= u_max`` (u = T_m - T_m*, the same feed-forward T_m* as the proposed MPC):

* :class:`ObserverLQR` (``"lqr"``, :mod:`.lqr`) -- certainty-equivalence discrete LQR with a
  prescribed decay rate on the LPV-observer estimate;
* :class:`SpeedPI` (``"pi"``, :mod:`.pi`) -- PI on the measured wheel-speed error only;
* :class:`LinearMPC` (``"linear-mpc"``, :mod:`.linear_mpc`) -- input-constrained linear MPC on
  the Euler LPV model frozen at theta-hat, OSQP, on the LPV-observer estimate;
* :class:`NonlinearMPC` (``"nmpc"``, :mod:`.nmpc`) -- multiple-shooting NMPC on the nonlinear
  plant (2)-(3) with IPOPT, on an extended Kalman filter (:class:`ExtendedKalmanFilter`,
  :mod:`.ekf`) of the measured wheel speed.

The linear MPC needs OSQP and the NMPC and EKF CasADi, the optional extra ``[peers]``
(``pip install 'camt-mpc[peers]'``): their names are imported on first use, and a missing
package is a one-line :class:`~camt_mpc.errors.MissingExtraError` naming the extra; the LQR
and the PI need only the base install.
"""

import importlib

from camt_mpc.control.peers.lqr import ObserverLQR, decay_weighted_lqr, default_decay_rate
from camt_mpc.control.peers.pi import SpeedPI

_EXTRA = {"ExtendedKalmanFilter": ("ekf", "casadi"), "default_covariances": ("ekf", "casadi"),
          "LinearMPC": ("linear_mpc", "osqp"), "NonlinearMPC": ("nmpc", "casadi")}
"""Name -> (module of this package, the optional dependency it needs: extra ``[peers]``)."""


def __getattr__(name: str):
    """Import a peer that needs the ``[peers]`` extra on first use (PEP 562)."""
    if name in _EXTRA:
        from camt_mpc.errors import require

        module, dep = _EXTRA[name]
        require(dep, "peers", f"{name} (camt_mpc.control.peers.{module})")
        return getattr(importlib.import_module(f"camt_mpc.control.peers.{module}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["ExtendedKalmanFilter", "LinearMPC", "NonlinearMPC", "ObserverLQR", "SpeedPI",
           "decay_weighted_lqr", "default_covariances", "default_decay_rate"]
