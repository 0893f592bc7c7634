"""A CAN-like link: fixed delay, seeded jitter, frame loss, newest-frame-wins (docs/driveline.md
section 4).

Each direction (measurement frames to the controller, command frames to the inverter) has its
own random stream ``numpy.random.default_rng((seed, 21, direction))``: reproducible from the
scenario's seed and independent of the measurement-noise stream. Frames are sent once per
controller sample, so a run's whole schedule (arrival grid index or loss of every frame) is
drawn at the start: first the jitters of all frames, then their loss numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MEASUREMENT, COMMAND = 0, 1
"""Direction indices of the random streams."""

_STREAM_TAG = 21

LOST = -1
"""Arrival index of a lost frame."""


@dataclass(frozen=True)
class Link:
    """One direction of the link.

    Attributes
    ----------
    delay_s, jitter_s : float
        Fixed delay and uniform jitter bound (s).
    loss : float
        Frame-loss probability in [0, 1).
    dt : float
        Grid (s) arrival times are rounded up to.
    seed : int
        Scenario seed.
    direction : int
        :data:`MEASUREMENT` or :data:`COMMAND`.
    """

    delay_s: float
    jitter_s: float
    loss: float
    dt: float
    seed: int
    direction: int

    def schedule(self, t_send: np.ndarray) -> np.ndarray:
        """Arrival grid index of the frames sent at ``t_send`` (s, increasing); :data:`LOST`
        for a lost frame. ``d + j`` rounded up to the grid, ``j ~ U[0, jitter]``."""
        rng = np.random.default_rng((self.seed, _STREAM_TAG, self.direction))
        k = len(t_send)
        j = rng.uniform(0.0, self.jitter_s, size=k) if self.jitter_s > 0 else np.zeros(k)
        lost = rng.random(size=k) < self.loss if self.loss > 0 else np.zeros(k, dtype=bool)
        arr = np.ceil((np.asarray(t_send) + self.delay_s + j) / self.dt - 1e-9).astype(np.int64)
        arr[lost] = LOST
        return arr


def winners(arrival: np.ndarray) -> tuple[dict[int, int], int]:
    """Newest frame wins: ``{grid index: frame}`` where the held frame changes (the newest one
    arrived there, newer than every frame received before), and the number of frames that
    arrived but never took effect (older than one already received: late or superseded)."""
    ks = np.nonzero(arrival != LOST)[0]
    order = sorted(zip(arrival[ks].tolist(), ks.tolist(), strict=True))
    out: dict[int, int] = {}
    held, used = -1, 0
    i = 0
    while i < len(order):
        n = order[i][0]
        best = held
        while i < len(order) and order[i][0] == n:
            best = max(best, order[i][1])
            i += 1
        if best > held:
            out[n] = best
            held = best
            used += 1
    return out, len(ks) - used


def held_frames(arrival: np.ndarray, n_steps: int) -> tuple[np.ndarray, int]:
    """Vectorised :func:`winners`: the frame in force at every grid point ``0 .. n_steps``
    (newest frame wins; -1: none yet) and the number of frames that arrived but never took
    effect (the second return of :func:`winners`, over the whole schedule)."""
    ks = np.nonzero(arrival != LOST)[0]
    size = max(n_steps, int(arrival[ks].max()) if len(ks) else 0) + 1
    held = np.full(size, -1, dtype=np.int64)
    np.maximum.at(held, arrival[ks], ks)
    held = np.maximum.accumulate(held)
    used = int(np.count_nonzero(np.diff(held, prepend=-1) > 0))
    return held[:n_steps + 1], len(ks) - used


def frame_sequence(delay_s: float, jitter_s: float, loss: float, dt: float, seed: int,
                   direction: int, times: np.ndarray) -> list[int | None]:
    """Arrival grid indices (``None``: lost) of frames sent at ``times`` (s): the sequence a run
    with this seed uses."""
    arr = Link(delay_s, jitter_s, loss, dt, seed, direction).schedule(np.asarray(times))
    return [None if a == LOST else int(a) for a in arr]


def link_counts(arrival: np.ndarray) -> dict[str, int]:
    """Frames sent, lost and discarded (late or superseded) of a schedule."""
    _, late = winners(arrival)
    return {"sent": int(len(arrival)), "lost": int(np.sum(arrival == LOST)), "late": int(late)}


__all__ = ["COMMAND", "LOST", "MEASUREMENT", "Link", "frame_sequence", "held_frames",
           "link_counts", "winners"]
