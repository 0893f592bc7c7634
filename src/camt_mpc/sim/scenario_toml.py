"""A resolved scenario written back as TOML (``camt-mpc scenarios --show``).

:func:`scenario_to_toml` writes every key of :meth:`ScenarioConfig.to_dict
<camt_mpc.sim.config.ScenarioConfig.to_dict>`, defaults included, so that a user can copy the
text, edit it and load it again: ``load_scenario`` of the written file gives a configuration
equal to the one written (tested). TOML has no null: a key whose value is ``None`` (its
default, e.g. ``baseline.u_max``: the controller's bound) is written as a comment. Derived
values that are not inputs (the drive cycle's wheel radius, from ``vehicle.r_w``) are comments
too.
"""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["scenario_to_toml", "toml_value"]

_DERIVED = {("reference", "wheel_radius_m"): "derived from vehicle.r_w"}


def toml_value(value: Any) -> str:
    """One TOML value: a boolean, number, string or (nested) array.

    Parameters
    ----------
    value : bool, int, float, str, list or tuple
        The value (no ``None``: TOML has no null).

    Returns
    -------
    str
        Its TOML text (floats keep their exact ``repr``; ``inf``/``nan`` as TOML writes them).
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)   # a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {type(value).__name__}")


def _table(lines: list[str], name: str, table: dict[str, Any], array: bool = False) -> None:
    lines.append(f"[[{name}]]" if array else f"[{name}]")
    nested = []
    for key, value in table.items():
        section = name.split(".")[0]
        if (section, key) in _DERIVED:
            lines.append(f"# {key} = {toml_value(value)}   ({_DERIVED[section, key]})")
        elif value is None:
            lines.append(f"# {key} = (none: the default)")
        elif isinstance(value, dict) or (isinstance(value, list) and value
                                          and all(isinstance(v, dict) for v in value)):
            nested.append((key, value))
        else:
            lines.append(f"{key} = {toml_value(value)}")
    for key, value in nested:
        lines.append("")
        if isinstance(value, dict):
            _table(lines, f"{name}.{key}", value)
        else:
            for v in value:
                _table(lines, f"{name}.{key}", v, array=True)


def scenario_to_toml(config: Any, source: str = "") -> str:
    """The fully resolved scenario as TOML text.

    Parameters
    ----------
    config : ScenarioConfig
        A validated scenario.
    source : str
        Where it came from (a shipped name or a file), for the header comment.

    Returns
    -------
    str
        TOML with every section and key of ``config.to_dict()`` (``None`` values and derived
        values as comments); loading it gives a configuration equal to ``config``.
    """
    data = config.to_dict()
    lines = [f"# camt-mpc scenario {config.name!r}, fully resolved"
             + (f" from {source}" if source else "") + ": every key, defaults included.",
             "# Units: SI (rad/s, N m, s); see docs/ and the shipped scenario files.", ""]
    for section, value in data.items():
        if isinstance(value, list):
            for entry in value:
                _table(lines, section, entry, array=True)
                lines.append("")
        else:
            _table(lines, section, value)
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"
