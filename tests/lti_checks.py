"""Independent LTI checks for the tests of the offline designs: they use textbook theorems on
the closed loop, not the LMI certificate functions under test."""

from __future__ import annotations

import numpy as np


def hinf_below(A: np.ndarray, E: np.ndarray, C: np.ndarray, gamma: float,
               rel_tol: float = 1e-9) -> bool:
    """True when ``x' = A x + E w, y = C x`` is stable with L2 gain below ``gamma``.

    The Hamiltonian test (Boyd, Balakrishnan and Kabamba 1989): with ``D = 0``,
    ``||G||_inf < gamma`` iff A is Hurwitz and ``[[A, E E^T / gamma^2], [-C^T C, -A^T]]`` has no
    eigenvalue on the imaginary axis; a frequency sweep of ``sigma_max(G(j w))`` confirms it.
    """
    if not np.all(np.linalg.eigvals(A).real < 0):
        return False
    n = A.shape[0]
    H = np.block([[A, E @ E.T / gamma**2], [-C.T @ C, -A.T]])
    ev = np.linalg.eigvals(H)
    if np.any(np.abs(ev.real) <= rel_tol * max(np.abs(ev).max(), 1.0)):
        return False
    I = np.eye(n)
    peak = max(np.linalg.svd(C @ np.linalg.solve(1j * w * I - A, E), compute_uv=False)[0]
               for w in np.concatenate([[0.0], np.logspace(-3, 4, 1500)]))
    return bool(peak < gamma)
