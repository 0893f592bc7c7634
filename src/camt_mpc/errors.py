"""Exception types of camt-mpc.

Every error the package raises on purpose derives from :class:`CamtMpcError`, so a caller (and
the CLI, which maps them to exit code 2) can tell them apart from programming errors.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence


class CamtMpcError(Exception):
    """Base class of all deliberate camt-mpc errors."""


class ConfigError(CamtMpcError, ValueError):
    """A parameter or configuration value is not allowed.

    Parameters
    ----------
    field : str
        Dotted name of the offending field, e.g. ``"vehicle.k_f"``.
    value : object
        The value that was given.
    allowed : str
        Human-readable description of what is allowed.
    choices : sequence of str, optional
        The valid names, when the value is a name; the message then suggests the closest one
        ("did you mean ...?").
    """

    def __init__(self, field: str, value: object, allowed: str,
                 choices: Sequence[str] | None = None) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        self.choices = tuple(choices) if choices is not None else None
        msg = f"{field} = {value!r} is not allowed: {allowed}"
        hint = did_you_mean(value, self.choices or ())
        if hint:
            msg += f" (did you mean {hint!r}?)"
        super().__init__(msg)


def did_you_mean(value: object, choices: Sequence[str]) -> str | None:
    """The choice closest to ``value`` (difflib ratio >= 0.6), or ``None``."""
    if not isinstance(value, str) or not choices:
        return None
    close = difflib.get_close_matches(value, list(choices), n=1, cutoff=0.6)
    return close[0] if close else None


class UncertifiedDesignError(CamtMpcError):
    """An LMI design did not pass its a-posteriori numpy certificate.

    Attributes
    ----------
    margin : float
        The certificate value that failed: the largest eigenvalue of the condition that must be
        negative definite (so ``margin >= 0`` means failure), or ``nan`` if no point was returned.
    status : str
        Solver status string.
    """

    def __init__(self, message: str, margin: float, status: str = "") -> None:
        self.margin = float(margin)
        self.status = status
        super().__init__(f"{message} (certificate margin {margin:.3e}, solver status {status!r})")


class SolverError(CamtMpcError):
    """A solver could not be run or returned no usable answer."""
