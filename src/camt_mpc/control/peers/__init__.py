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
"""

from camt_mpc.control.peers.ekf import ExtendedKalmanFilter, default_covariances
from camt_mpc.control.peers.linear_mpc import LinearMPC
from camt_mpc.control.peers.lqr import ObserverLQR, decay_weighted_lqr, default_decay_rate
from camt_mpc.control.peers.nmpc import NonlinearMPC
from camt_mpc.control.peers.pi import SpeedPI

__all__ = ["ExtendedKalmanFilter", "LinearMPC", "NonlinearMPC", "ObserverLQR", "SpeedPI",
           "decay_weighted_lqr", "default_covariances", "default_decay_rate"]
