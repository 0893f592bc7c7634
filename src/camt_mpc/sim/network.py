"""A CAN-like link: fixed delay, seeded jitter, frame loss, newest-frame-wins (docs/driveline.md
section 4).

Each direction (measurement frames to the controller, command frames to the inverter) has its
own random stream ``numpy.random.default_rng((seed, 21, direction))``: reproducible from the
scenario's seed and independent of the measurement-noise stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

MEASUREMENT, COMMAND = 0, 1
"""Direction indices of the random streams."""

_STREAM_TAG = 21


@dataclass
class Link:
    """One direction of the link.

    Parameters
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
    lost: int = 0
    late: int = 0
    sent: int = 0
    pending: list[tuple[int, float, object]] = field(default_factory=list)
    newest_stamp: float = -math.inf

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng((self.seed, _STREAM_TAG, self.direction))

    def arrival_step(self, t_send: float) -> int | None:
        """Grid index at which a frame sent at ``t_send`` (s) arrives; ``None`` if lost. Draws
        one jitter and one loss number per frame, in this order, always (so a sequence does not
        depend on the values of the others)."""
        j = self.rng.uniform(0.0, self.jitter_s) if self.jitter_s > 0 else 0.0
        u = self.rng.random() if self.loss > 0 else 1.0
        self.sent += 1
        if u < self.loss:
            self.lost += 1
            return None
        return int(math.ceil((t_send + self.delay_s + j) / self.dt - 1e-9))

    def send(self, t_send: float, value: object) -> None:
        """Queue a frame stamped ``t_send`` (s) with ``value``."""
        n = self.arrival_step(t_send)
        if n is not None:
            self.pending.append((n, t_send, value))

    def receive(self, n: int) -> tuple[float, object] | None:
        """The newest frame (stamp, value) that has arrived by grid index ``n`` and is newer than
        every frame received before (older ones are discarded and counted as late); ``None``
        when nothing new arrived."""
        best = None
        keep = []
        for item in self.pending:
            if item[0] <= n:
                if item[1] > self.newest_stamp and (best is None or item[1] > best[1]):
                    if best is not None:
                        self.late += 1
                    best = item
                else:
                    self.late += 1
            else:
                keep.append(item)
        self.pending = keep
        if best is None:
            return None
        self.newest_stamp = best[1]
        return best[1], best[2]

    def next_arrival(self) -> int | None:
        """Earliest grid index of a pending frame (``None``: none pending)."""
        return min((p[0] for p in self.pending), default=None)

    def counts(self) -> dict[str, int]:
        """Frames sent, lost and discarded as late (out of order)."""
        return {"sent": self.sent, "lost": self.lost, "late": self.late}


def frame_sequence(delay_s: float, jitter_s: float, loss: float, dt: float, seed: int,
                   direction: int, times: np.ndarray) -> list[int | None]:
    """Arrival grid indices (``None``: lost) of frames sent at ``times`` (s): the sequence a run
    with this seed uses."""
    link = Link(delay_s, jitter_s, loss, dt, seed, direction)
    return [link.arrival_step(float(t)) for t in times]


__all__ = ["COMMAND", "MEASUREMENT", "Link", "frame_sequence"]
