"""The controllers behind the simulator's protocol: the proposed observer-based LPV-MPC
(:mod:`.mpc`), the LPV observer (28) (:mod:`.observer`), the baseline [4] (:mod:`.baseline`) and
the peers (:mod:`.peers`: LQR, PI, linear MPC on OSQP, NMPC on CasADi + IPOPT with an EKF)."""
