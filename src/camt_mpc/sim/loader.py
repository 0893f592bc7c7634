"""Scenario files: TOML -> :class:`~camt_mpc.sim.config.ScenarioConfig`, shipped scenarios, bases.

A scenario file has the sections ``[scenario]``, ``[vehicle]`` (fields of
:class:`~camt_mpc.model.params.VehicleParams`: the nominal vehicle the design uses), an optional
``[plant]`` (the same fields, overriding ``[vehicle]`` for the simulated plant only: model
mismatch), ``[[road]]`` (piecewise-constant :class:`~camt_mpc.model.params.RoadConditions` with
``t_start_s``), ``[reference]``, ``[initial]``, ``[controller]``, ``[observer]``, ``[baseline]``
and ``[simulation]``. Every key is optional (the defaults are the dataclasses', i.e. the paper's
values and the errata note's recommendations); an unknown key is an error that suggests the
closest known one.

This module only checks keys, turns TOML lists into tuples and calls the dataclasses, which
validate the values themselves (:mod:`camt_mpc.sim.config`).

``[scenario] base = "<shipped name>"`` starts from a shipped scenario and overrides it (tables
key by key; ``[reference]`` and the ``[[road]]`` list are replaced as a whole). Any shipped
scenario can be a base; a user file cannot be one (no chains of user files).

Shipped scenarios live in ``camt_mpc/data/scenarios``: ``scenario1`` (cruise at 18 rad/s),
``scenario2`` (step 18 -> 25 rad/s at t = 2 s) and ``udds`` (first 300 s of the UDDS drive
cycle, an extension; itself based on ``scenario1``); the two-speed shift scenarios ``upshift``,
``downshift``, ``kickdown-downshift``, ``wltc3b-shift`` and ``busy-shift`` (``[vehicle]
gear_ratios`` and ``[transmission]``: :mod:`camt_mpc.sim.transmission`, docs/shift.md);
``tipin`` (tip-out / tip-in with the ``[driveline]`` of docs/driveline.md) and ``tipin-can``
(the same over a CAN-like link).
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any

from camt_mpc.errors import ConfigError, shorten
from camt_mpc.model.params import RoadSchedule, VehicleParams, check_keys
from camt_mpc.sim.config import (
    BaselineConfig,
    ControllerConfig,
    InitialConfig,
    ObserverConfig,
    ReferenceConfig,
    ScenarioConfig,
    SimulationConfig,
)
from camt_mpc.sim.driveline_config import DrivelineConfig
from camt_mpc.sim.transmission import split_transmission

SHIPPED_SCENARIOS = ("scenario1", "scenario2", "udds", "upshift", "downshift", "kickdown-downshift",
                     "wltc3b-shift", "busy-shift", "tipin", "tipin-can")
"""Names of the scenarios shipped in ``camt_mpc/data/scenarios``."""
SHIPPED_SCENARIOS += ("upshift-lash",)   # the upshift with the real driveline (docs/shift.md 8.1)

SECTIONS = ("scenario", "vehicle", "plant", "road", "reference", "initial", "controller",
            "observer", "baseline", "simulation", "transmission", "driveline")
"""Top-level tables of a scenario file."""

_HEAD_KEYS = ("name", "description", "base")
_REFERENCE_KEYS = ("omega_w", "cycle", "cycle_offset_s", "speed_scale", "accel_feedforward")
_PLAIN_SECTIONS = (("initial", InitialConfig), ("controller", ControllerConfig),
                   ("observer", ObserverConfig), ("baseline", BaselineConfig),
                   ("simulation", SimulationConfig))
_REPLACED_WHOLE = ("reference",)
"""Tables an override replaces as a whole (a step list and a cycle exclude each other)."""


def _shipped_choices() -> str:
    return ", ".join(SHIPPED_SCENARIOS)


def shipped_path(name: str) -> Path:
    """Path of a shipped scenario file (a name of :data:`SHIPPED_SCENARIOS`)."""
    if name not in SHIPPED_SCENARIOS:
        raise ConfigError("scenario", name, f"one of {_shipped_choices()}",
                          choices=SHIPPED_SCENARIOS)
    return Path(str(resources.files("camt_mpc") / "data" / "scenarios" / f"{name}.toml"))


def _looks_like_name(source: str | Path) -> bool:
    return (isinstance(source, str) and "/" not in source and "\\" not in source
            and not source.endswith(".toml"))


def load_scenario(source: str | Path) -> ScenarioConfig:
    """Load a scenario by shipped name (``"scenario1"``) or from a TOML file path.

    Parameters
    ----------
    source : str or Path
        A shipped name (:data:`SHIPPED_SCENARIOS`) or the path of a TOML scenario file.

    Returns
    -------
    ScenarioConfig
        The validated scenario, every default filled in (SI units).

    Raises
    ------
    ConfigError
        ``scenario`` if ``source`` is neither a shipped name nor an existing file (the message
        lists the shipped names and suggests the closest); ``scenario file`` if the file cannot
        be read or is not valid TOML; the offending field otherwise.
    """
    if not isinstance(source, str | Path):
        raise ConfigError("scenario", source, "a shipped scenario name or a file path")
    if isinstance(source, str) and source in SHIPPED_SCENARIOS:
        path = shipped_path(source)
    else:
        path = Path(source)
        if "\x00" in str(source):
            raise ConfigError("scenario", str(source), "a file path without NUL bytes")
        if _looks_like_name(source) and not path.exists():
            raise ConfigError("scenario", source, f"a shipped scenario ({_shipped_choices()}) "
                              "or the path of an existing TOML file", choices=SHIPPED_SCENARIOS)
    return scenario_from_dict(_read_toml(path))


MAX_FILE_BYTES = 1_000_000
"""Largest scenario file read (bytes); a scenario is a few kB."""

MAX_NESTING = 4
"""Deepest nesting of tables and arrays in a scenario file (``[[road]]`` entries are 2 deep,
the reference steps 3)."""

_ALLOWED_FILE = (f"a UTF-8 TOML text file (at most {MAX_FILE_BYTES // 1000} kB) with scenario "
                 "tables such as [scenario], [vehicle], [controller]")


def _read_toml(path: Path) -> dict[str, Any]:
    """Parse a scenario file; any unreadable, non-UTF-8, binary, oversized, deeply nested or
    empty file is a :class:`ConfigError` naming the file and what is allowed."""
    name = "scenario file"
    try:
        if not path.is_file():
            why = "no such file" if not path.exists() else "not a regular file"
            raise ConfigError(name, str(path), f"{_ALLOWED_FILE} ({why})")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError(name, str(path), f"{_ALLOWED_FILE} (this one has "
                              f"{path.stat().st_size} bytes)")
        raw = path.read_bytes()
    except OSError as err:
        raise ConfigError(name, str(path), f"{_ALLOWED_FILE} ({err.strerror})") from None
    except ValueError as err:  # e.g. a NUL byte in the path
        raise ConfigError(name, str(path), f"a valid file path ({err})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ConfigError(name, str(path), f"{_ALLOWED_FILE} (byte {err.start} is not UTF-8: "
                          "binary data or another encoding)") from None
    if "\x00" in text:
        raise ConfigError(name, str(path), f"{_ALLOWED_FILE} (it holds NUL bytes: binary data "
                          "or UTF-16/32 text)")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(name, str(path), f"valid TOML ({err})") from None
    except RecursionError:
        raise ConfigError(name, str(path), f"valid TOML nested at most {MAX_NESTING} levels "
                          "deep (this one is nested too deeply to parse)") from None
    check_nesting(data, f"{name} {path}")
    if not data:
        raise ConfigError(name, str(path), f"{_ALLOWED_FILE} (this one is empty)")
    return data


def check_nesting(data: Any, where: str, limit: int = MAX_NESTING) -> None:
    """Raise :class:`ConfigError` if tables/arrays in ``data`` nest deeper than ``limit``
    (checked iteratively, so any depth is reported, never a RecursionError)."""
    stack: list[tuple[Any, int, str]] = [(data, 0, "")]
    while stack:
        obj, depth, key = stack.pop()
        if isinstance(obj, Mapping | list | tuple):
            if depth > limit:
                raise ConfigError(key or where, f"<nesting depth > {limit}>",
                                  f"tables and arrays nested at most {limit} levels deep "
                                  f"(in {shorten(where, 80)})")
            items = obj.items() if isinstance(obj, Mapping) else enumerate(obj)
            for k, v in items:
                sub = f"{key}.{k}" if isinstance(obj, Mapping) else f"{key}[{k}]"
                stack.append((v, depth + 1, sub.lstrip(".")))


def _check_base(name: Any) -> str:
    if name not in SHIPPED_SCENARIOS:
        raise ConfigError("scenario.base", name, f"a shipped scenario: {_shipped_choices()}",
                          choices=SHIPPED_SCENARIOS)
    return str(name)


def _shipped_data(name: str, seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The raw mapping of a shipped scenario with its own shipped base (if any) merged in."""
    data = _read_toml(shipped_path(name))
    return _resolve_base(data, seen + (name,))


def _resolve_base(data: Mapping[str, Any], seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """``data`` merged onto its shipped base; ``[scenario] base`` removed."""
    check_keys("scenario file", data, SECTIONS)
    head = data.get("scenario", {})
    check_keys("scenario", head, _HEAD_KEYS)
    if "base" not in head:
        return dict(data)
    base_name = _check_base(head["base"])
    if base_name in seen:
        raise ConfigError("scenario.base", base_name, "a base that does not lead back to "
                          f"itself ({' -> '.join(seen + (base_name,))})")
    merged = _deep_merge(_shipped_data(base_name, seen), data)
    merged["scenario"] = {k: v for k, v in merged.get("scenario", {}).items() if k != "base"}
    return merged


def scenario_from_dict(data: Mapping[str, Any]) -> ScenarioConfig:
    """Build a :class:`ScenarioConfig` from a scenario mapping (parsed TOML).

    Keys are checked here (unknown key -> :class:`ConfigError` with a did-you-mean); values are
    checked by the dataclasses.
    """
    if not isinstance(data, Mapping):
        raise ConfigError("scenario", data, "a mapping of scenario tables")
    check_nesting(data, "scenario")
    data = _resolve_base(data)
    data, transmission = split_transmission(data)   # multi-speed (docs/shift.md)
    head = data.get("scenario", {})
    vehicle = VehicleParams.from_dict(data.get("vehicle", {}), "vehicle")
    plant = None
    if "plant" in data:
        check_keys("plant", data["plant"], [f.name for f in fields(VehicleParams)])
        plant = VehicleParams.from_dict({**vehicle.to_dict(), **data["plant"]}, "plant")
    road = (RoadSchedule.from_list(data["road"], "road") if "road" in data
            else RoadSchedule.constant())
    sections = {name: _section(cls, name, data.get(name, {})) for name, cls in _PLAIN_SECTIONS}
    check_keys("driveline", data.get("driveline", {}), [f.name for f in fields(DrivelineConfig)])
    sections["driveline"] = DrivelineConfig.from_dict(dict(data.get("driveline", {})))
    return ScenarioConfig(name=head.get("name", "custom"), description=head.get("description", ""),
                          vehicle=vehicle, road=road,
                          reference=_reference(data.get("reference", {}), vehicle.r_w),
                          plant=plant, transmission=transmission, **sections)


def _section(cls: type, name: str, d: Mapping[str, Any]) -> Any:
    check_keys(name, d, [f.name for f in fields(cls)])
    return cls(**{k: _tuples(v) for k, v in d.items()})


def _reference(d: Mapping[str, Any], r_w: float) -> ReferenceConfig:
    check_keys("reference", d, _REFERENCE_KEYS)
    if "cycle" in d and "omega_w" in d:
        raise ConfigError("reference.omega_w", d["omega_w"],
                          "absent when reference.cycle is given (one or the other)")
    kw = {k: _tuples(v) for k, v in d.items() if k != "omega_w"}
    if "omega_w" in d:
        raw = d["omega_w"]
        if isinstance(raw, int | float) and not isinstance(raw, bool):
            raw = [[0.0, raw]]
        kw["steps"] = _tuples(raw)
    return ReferenceConfig(wheel_radius_m=r_w, **kw)


def _tuples(v: Any) -> Any:
    """TOML arrays (nested) as tuples."""
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def _deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict) and k not in _REPLACED_WHOLE:
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _reexport() -> None:
    """Make the loader's public names available from :mod:`camt_mpc.sim.config` too (the
    compatibility imports ``from camt_mpc.sim.config import load_scenario``) without that
    module importing this one."""
    import camt_mpc.sim.config as config

    for name in ("load_scenario", "scenario_from_dict", "SHIPPED_SCENARIOS", "shipped_path"):
        setattr(config, name, globals()[name])


_reexport()
