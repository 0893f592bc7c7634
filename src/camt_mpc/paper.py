"""The paper's and the errata note's numbers, in one place.

Values the paper prints (Akbari et al., IEEE Access 2021) and the defaults the checked errata
note recommends where the paper is silent (``shared/notes/paper-errata.md``, section 5; copied
into ``docs/paper-notes.md`` with the reasons). Everything else in the package takes them from
here: the shipped scenario files repeat them only as documented data.
"""

from __future__ import annotations

import numpy as np

# ----------------------------------------------------------------------------- the paper
PAPER_L: tuple[tuple[float, float, float], ...] = (
    (135.2528, 483.3522, -0.0569),
    (127.6370, 461.3938, -0.0469),
)
"""Observer gains (51), one per vertex (L_1 at theta_lo), state units per rad/s."""

PAPER_K: tuple[float, float, float] = (-15.7996, 11.2555, 444.4310)
"""State-feedback gain (53) of the baseline [4], applied as ``u = +K x~`` (note 6.3)."""

THETA_BOX: tuple[float, float] = (-0.58, 0.58)
"""Polytope box [theta_lo, theta_hi] of (8) (N m s/rad), Section IV.A."""

SAMPLING_PERIOD_S: float = 0.01
"""Euler discretisation and MPC sampling period T (s), Section IV."""

# ----------------------------------------------------------------------------- the note
STATE_SCALE: tuple[float, float, float] = (50.0, 5.0, 0.01)
"""Diagonal state scaling S (rad/s, rad/s, rad) of every LMI problem: the error scales of
x~(0) (note 5, numerics)."""

U_MAX_NM: float = 100.0
"""Input bound ub on ``u = T_m - T_m*`` (N m), note 5."""

W_MAX_NM: float = 10.0
"""Disturbance bound scaling ``Eb = T E w_max`` (N m), note 2.6 and 5."""

ALPHA: float = 0.05
"""S-procedure multiplier of (16), fixed (note 2.5 and 5)."""

EPS: float = -0.26
"""Decay-rate bound of the coupling constraint (50) (1/s), note 4.5."""

Q_MIN: float = 0.01
"""Floor ``Q >= q_min I`` in scaled coordinates, note 5."""

COST_SCALE: float = 1e-3
"""Factor on the cost weights inside the online LMI problem (numerics only), note 5."""

NOTE_GAMMA: float = 0.05
"""gamma ((rad/s)/(N m)) held fixed in the fixed-L checks and the epsilon GEVP (note 4.5, 6.1)."""


def bryson_state_weight_diag(scale: tuple[float, ...] = STATE_SCALE) -> tuple[float, ...]:
    """Bryson state weights ``1/s_i^2`` (note 5): ``(4e-4, 4e-2, 1e4)`` for the default scale."""
    return tuple(1.0 / s**2 for s in scale)


def bryson_input_weight(u_max: float = U_MAX_NM) -> float:
    """Bryson input weight ``R = 1/ub^2`` (1/(N m)^2), note 5."""
    return 1.0 / u_max**2


BRYSON_L_DIAG: tuple[float, ...] = bryson_state_weight_diag()
"""Diagonal of the Bryson state weight L for the default scale."""


def bryson_weights(u_max: float = U_MAX_NM) -> tuple[np.ndarray, np.ndarray]:
    """The Bryson weights ``(L, R)`` as matrices (note 5)."""
    return np.diag(BRYSON_L_DIAG), np.array([[bryson_input_weight(u_max)]])


# ----------------------------------------------------------------------------- scenario defaults
OMEGA_W_REF_RAD_S: float = 18.0
"""Wheel-speed reference omega_w* of scenario 1 (rad/s), Section IV.A."""

INITIAL_STATE: tuple[float, float, float] = (200.0, 13.0, 0.0)
"""Initial plant state [omega_m (rad/s), omega_w (rad/s), phi (rad)], Section IV, read as
absolute (note)."""

INITIAL_ESTIMATE: tuple[float, float, float] = (0.0, 0.0, 0.0)
"""Initial observer estimate xhat(0) of the error state, Section IV."""

ALPHA_RETRIES: int = 2
"""Retries with alpha/2, alpha/4 before keeping F(k-1), note 5."""

OBSERVER_REFINE_GAIN: float = 1.1
"""Theorem 2 second stage: smallest gains with gamma <= 1.1 gamma_min (note 6.1)."""

SIM_T_END_S: float = 5.0
"""Default simulated horizon (s), note 5."""

SIM_DT_S: float = 0.001
"""Fixed RK4 step (s) of the joint plant and observer integration, note 5."""

SIM_DT_MAX_S: float = 0.002
"""Largest admissible RK4 step (s): the observer poles are near -480 1/s."""


TIE_BREAK_REL_GAP: float = 0.01
"""delta of the online tie-break (a project choice, docs/paper-notes.md): the applied point is the
analytic centre of the points with gamma <= (1 + delta) gamma_min."""
