"""Progress bars (tqdm, on stderr) for the callbacks the core offers.

The core reports progress through plain callbacks and never imports tqdm:
:func:`camt_mpc.sim.closed_loop.simulate` takes ``progress(fraction)``, the reproduction takes a
reporter ``(label, fraction)`` and the campaign ``(done, total)``. :class:`ProgressBars` maps all
three onto tqdm bars::

    bars = ProgressBars()                  # shown only when stderr is a terminal
    reproduce(("1",), report=bars.reporter)
    simulate(setup, "proposed", progress=bars.fraction("scenario1 proposed"))
    bars.close()
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TextIO


class ProgressBars:
    """One tqdm bar per label, driven by fraction or count callbacks.

    Parameters
    ----------
    enabled : bool or None
        ``True`` always draws bars, ``False`` never, ``None`` (default) only when ``stream`` is a
        terminal.
    stream : file, optional
        Where the bars go (default ``sys.stderr``).
    """

    def __init__(self, enabled: bool | None = None, stream: TextIO | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = enabled
        self._bars: dict[str, Any] = {}

    def _bar(self, label: str, total: float, unit: str) -> Any:
        bar = self._bars.get(label)
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, desc=label, unit=unit, file=self.stream, leave=True,
                       dynamic_ncols=True, mininterval=0.2,
                       bar_format="{desc:32} {percentage:3.0f}%|{bar}| {elapsed}<{remaining}"
                       if unit == "%" else None)
            self._bars[label] = bar
        return bar

    def update(self, label: str, fraction: float) -> None:
        """Set the bar ``label`` to ``fraction`` in [0, 1]; closes it at 1."""
        if not self.enabled:
            return
        bar = self._bar(label, 100.0, "%")
        bar.n = round(100.0 * min(max(fraction, 0.0), 1.0), 1)
        bar.refresh()
        if fraction >= 1.0:
            bar.close()
            self._bars.pop(label, None)

    def reporter(self, label: str, fraction: float) -> None:
        """A ``(label, fraction)`` reporter (:func:`camt_mpc.study.reproduce.reproduce`)."""
        self.update(label, fraction)

    def fraction(self, label: str) -> Callable[[float], None]:
        """A ``progress(fraction)`` callback for :func:`~camt_mpc.sim.closed_loop.simulate`."""
        return lambda f: self.update(label, f)

    def counter(self, label: str, unit: str = "run") -> Callable[[int, int], None]:
        """A ``progress(done, total)`` callback (campaigns, benchmark loops)."""
        def cb(done: int, total: int) -> None:
            if not self.enabled:
                return
            bar = self._bar(label, total, unit)
            bar.total = total
            bar.n = done
            bar.refresh()
            if done >= total:
                bar.close()
                self._bars.pop(label, None)
        return cb

    def close(self) -> None:
        """Close every open bar."""
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()


__all__ = ["ProgressBars"]
