"""Exception types of camt-mpc.

Every error the package raises on purpose derives from :class:`CamtMpcError`, so a caller (and
the CLI) can tell them apart from programming errors. The exit codes of the command line are
defined here (:data:`EXIT_CODES`, documented in ``docs/failure-policy.md``): a
:class:`ConfigError` exits with 2, any other :class:`CamtMpcError` with 1, a completed run whose
controller rarely produced a verified gain with 3, an interrupt with 128 + the signal number.

Values are echoed in messages through :func:`short_repr`, which truncates long ones, so a
100 kB value gives a line of at most a few hundred characters.
"""

from __future__ import annotations

import difflib
import signal
from collections.abc import Sequence

EXIT_OK = 0
"""The command did what it was asked and every run is healthy."""
EXIT_FAILED = 1
"""A numerical failure: an uncertified design, a solver that gave no usable answer, a run whose
trajectory or metrics are not finite. Nothing is written."""
EXIT_BAD_INPUT = 2
"""Bad input: a configuration value, a file, an option or an output folder that is not allowed.
Detected before any work; nothing is written."""
EXIT_DEGRADED = 3
"""The results are written, but in at least one run the MPC fell back (no verified gain) at
more than ``controller.max_fallback_fraction`` of its samples; one warning line names the run."""
EXIT_INTERRUPTED = 128 + int(signal.SIGINT)
"""Ctrl-C (SIGINT): 130. The output folder is left as it was."""
EXIT_TERMINATED = 128 + int(signal.SIGTERM)
"""SIGTERM: 143. The output folder is left as it was."""

EXIT_CODES: dict[int, str] = {
    EXIT_OK: "success",
    EXIT_FAILED: "numerical failure (uncertified design, solver failure, non-finite run)",
    EXIT_BAD_INPUT: "bad input (configuration, file, option or output folder)",
    EXIT_DEGRADED: "written, but the MPC rarely produced a verified gain in a run",
    EXIT_INTERRUPTED: "interrupted (SIGINT)",
    EXIT_TERMINATED: "terminated (SIGTERM)",
}
"""Every exit code of ``camt-mpc`` and its meaning."""

MAX_VALUE_CHARS = 120
"""Longest representation of a value echoed in an error message (:func:`short_repr`)."""


def short_repr(value: object, limit: int = MAX_VALUE_CHARS) -> str:
    """``repr(value)`` cut to at most ``limit`` characters (``...`` plus the full length).

    Used by every error message that echoes a value, so that an arbitrarily long input (a
    100 kB string, a huge nested list) gives one short line. Never raises: an object whose
    ``repr`` fails is shown by its type.
    """
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a message must never fail
        text = f"<{type(value).__name__}>"
    return shorten(text, limit)


def shorten(text: str, limit: int = MAX_VALUE_CHARS) -> str:
    """``text`` cut to at most about ``limit`` characters, with ``... (N chars)`` appended;
    control characters (a NUL byte, a newline) are escaped so the message stays one line."""
    text = str(text)
    if not text.isprintable():
        text = text.encode("unicode_escape", "backslashreplace").decode("ascii")
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} chars)"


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
        msg = f"{shorten(field, 80)} = {short_repr(value)} is not allowed: {allowed}"
        hint = did_you_mean(value, self.choices or ())
        if hint:
            msg += f" (did you mean {hint!r}?)"
        super().__init__(msg)


def did_you_mean(value: object, choices: Sequence[str]) -> str | None:
    """The choice closest to ``value`` (difflib ratio >= 0.6), or ``None``."""
    if not isinstance(value, str) or not choices or len(value) > 100:
        return None
    close = difflib.get_close_matches(value, list(choices), n=1, cutoff=0.6)
    return close[0] if close else None


class UncertifiedDesignError(CamtMpcError):
    """An LMI design did not pass its a-posteriori numpy certificate.

    Parameters
    ----------
    message : str
        What was designed and why it failed.
    margin : float
        The certificate value that failed (see below).
    status : str
        Solver status string.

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


class NonFiniteResultError(CamtMpcError):
    """A closed-loop run produced a non-finite trajectory or metric (never reported as one).

    ``run``, ``quantity`` and ``time_s`` are kept as attributes of the same names.

    Parameters
    ----------
    run : str
        Scenario and controller of the run.
    quantity : str
        The first non-finite trajectory column or metric.
    time_s : float or None
        Time of its first non-finite sample (s).
    hint : str
        Appended to the message (what usually causes it).
    """

    def __init__(self, run: str, quantity: str, time_s: float | None = None,
                 hint: str = "") -> None:
        self.run, self.quantity, self.time_s = run, quantity, time_s
        at = f" from t = {time_s:.6g} s" if time_s is not None else ""
        super().__init__(f"{run}: {quantity} is not finite{at}; a non-finite run is an error, "
                         f"never a metric{hint}")


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached the command; ``signum`` says which (exit code 128 + signum).

    A subclass of :class:`KeyboardInterrupt`, so the code that already cleans up on Ctrl-C
    (staging folders, campaign parts) does the same on SIGTERM.
    """

    def __init__(self, signum: int = int(signal.SIGINT)) -> None:
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)


_PENDING_SIGNAL = 0
"""The last SIGINT/SIGTERM the command line's handler received (0: none)."""


def raise_interrupt(signum: int, frame: object = None) -> None:
    """Signal handler of the command line: remember the signal, then raise :class:`Interrupted`.

    The exception can be lost when the signal lands while compiled (numba) code calls back into
    Python (numba's constant unpickling swallows it), so the simulation loops also call
    :func:`check_interrupt` after every controller call.
    """
    global _PENDING_SIGNAL
    _PENDING_SIGNAL = int(signum)
    raise Interrupted(signum)


def check_interrupt() -> None:
    """Raise :class:`Interrupted` again if a signal was received and its exception was lost."""
    if _PENDING_SIGNAL:
        raise Interrupted(_PENDING_SIGNAL)


def pending_signal() -> int:
    """The signal the command line's handler received and has not yet reported (0: none)."""
    return _PENDING_SIGNAL


def clear_interrupt() -> None:
    """Forget a received signal (the command line, once it has reported it)."""
    global _PENDING_SIGNAL
    _PENDING_SIGNAL = 0


# ----------------------------------------------------------------------- expected numerical errors
NUMERICAL_ERRORS: tuple[type[BaseException], ...] = (
    ArithmeticError,     # ZeroDivisionError, FloatingPointError, OverflowError
    ValueError,          # only with a non-finite-data message (is_numerical_error)
)
"""The exception types a solver may turn into a ``numerical_error`` status; numpy's
``LinAlgError`` is a ``ValueError``. Catch these, then let :func:`is_numerical_error` decide
(a ``ValueError`` about anything but non-finite data, e.g. a shape mismatch, is a bug)."""

_NON_FINITE_WORDS = ("nan", "inf", "finite", "singular", "positive definite", "converge")


def is_numerical_error(err: BaseException) -> bool:
    """True for the failures of the arithmetic itself, which a solver reports as a status.

    Parameters
    ----------
    err : BaseException
        The exception caught around a numerical routine.

    Returns
    -------
    bool
        True for an :class:`ArithmeticError` (division by zero, floating-point trap,
        overflow), numpy's ``LinAlgError`` (singular or indefinite matrix, no convergence) and
        a ``ValueError`` whose message names non-finite data (``"array must not contain infs
        or NaNs"``); False for anything else (a ``TypeError``, an ``AttributeError``, a shape
        mismatch...), which is a programming error and must propagate.
    """
    import numpy as np

    if isinstance(err, ArithmeticError | np.linalg.LinAlgError):
        return True
    if isinstance(err, ValueError) and not isinstance(err, CamtMpcError):
        text = str(err).lower()
        return any(w in text for w in _NON_FINITE_WORDS)
    return False


# ---------------------------------------------------------------- internal errors, strict mode
STRICT_ENV = "CAMT_MPC_STRICT"
"""Environment variable of the strict mode: set to ``1``, the controller's last-resort catch
re-raises instead of recording ``internal_error`` (the test suite sets it, so a bug fails a
test; worker processes inherit it)."""


def strict_mode() -> bool:
    """True when :data:`STRICT_ENV` is set to a value other than ``""`` or ``"0"``.

    Returns
    -------
    bool
        Whether an unexpected exception in a controller step is re-raised.
    """
    import os

    return os.environ.get(STRICT_ENV, "") not in ("", "0")


# ----------------------------------------------------------------------------- optional extras
class MissingExtraError(ConfigError):
    """A feature needs an optional dependency that is not installed (exit code 2 at the CLI).

    Parameters
    ----------
    feature : str
        What was asked for (``"controller 'nmpc'"``, ``"--executor dask"``).
    module : str
        The missing import (``"casadi"``).
    extra : str
        The extra that installs it (``"peers"``: ``pip install 'camt-mpc[peers]'``).
    """

    def __init__(self, feature: str, module: str, extra: str) -> None:
        self.extra, self.module = extra, module
        super().__init__(feature, module, f"the optional dependency {module!r} installed: "
                         f"pip install 'camt-mpc[{extra}]' (or '.[{extra}]' from a clone)")


def require(module: str, extra: str, feature: str):
    """Import an optional dependency, or raise a one-line :class:`MissingExtraError`.

    Parameters
    ----------
    module : str
        Module to import (``"casadi"``, ``"dask.distributed"``).
    extra : str
        The extra of ``pyproject.toml`` that installs it (``peers``, ``scale``, ``fmu``).
    feature : str
        What needs it, for the message.

    Returns
    -------
    module
        The imported module.
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(feature, module, extra) from None
