"""Scenario names that name folders: Unicode letters accepted, folder names derived safely
(issue 20, item 9).

A scenario ``name`` becomes a folder (``results/simulate/<name>``, ``compare/<name>/``,
campaign draws ``<name>-mc<k>``). It is accepted when, after Unicode NFC normalisation (so
that the same name typed on different systems gives the same folder):

* it has 1-100 characters;
* its first character is a letter or a digit of any script (Unicode categories L*, N*);
* every character is a letter, a digit, a combining mark (M*, needed by many scripts) or
  one of ``.``, ``_``, ``-`` -- so no path separator (``/``, ``\\``), no space, no control
  or format character (C*), no symbol;
* it does not end with ``.`` (Windows drops it), and its stem (before the first ``.``) is not
  a reserved device name of Windows (CON, PRN, AUX, NUL, COM1-9, LPT1-9, any case).

Anything else is a one-line :class:`~camt_mpc.errors.ConfigError` naming the field.
"""

from __future__ import annotations

import unicodedata
from typing import Any

from camt_mpc.errors import ConfigError

__all__ = ["MAX_NAME_CHARS", "RESERVED_NAMES", "safe_name"]

MAX_NAME_CHARS = 100
RESERVED_NAMES = frozenset({"CON", "PRN", "AUX", "NUL", *(f"COM{k}" for k in range(1, 10)),
                            *(f"LPT{k}" for k in range(1, 10))})
_PUNCT = frozenset("._-")
_RULE = ("a safe name: 1-100 letters (any script), digits, combining marks, '.', '_' or '-', "
         "starting with a letter or a digit, not ending with '.', not a reserved device name "
         "(it names a folder)")


def _allowed(ch: str) -> bool:
    return ch in _PUNCT or unicodedata.category(ch)[0] in "LNM"


def safe_name(name: Any, field_name: str = "scenario.name") -> str:
    """``name`` NFC-normalised if it is a safe folder name (module docstring), else
    :class:`ConfigError` naming ``field_name``."""
    if not isinstance(name, str):
        raise ConfigError(field_name, name, _RULE)
    norm = unicodedata.normalize("NFC", name)
    ok = (0 < len(norm) <= MAX_NAME_CHARS and unicodedata.category(norm[0])[0] in "LN"
          and all(_allowed(c) for c in norm) and not norm.endswith(".")
          and norm.split(".")[0].upper() not in RESERVED_NAMES)
    if not ok:
        raise ConfigError(field_name, name, _RULE)
    return norm
