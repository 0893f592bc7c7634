"""The controller registry: every controller the simulator can build by name.

A controller is registered with a *factory*, a callable ``factory(setup, solver, tol)`` that
returns an object implementing :class:`camt_mpc.sim.closed_loop.Controller` for a built
scenario (``setup``, a :class:`~camt_mpc.sim.closed_loop.ClosedLoopSetup`), the online solver
the caller asked for (``None``: the scenario's) and the numerical tolerances. The package
registers its own controllers here (:mod:`camt_mpc.sim.builtin_controllers`); a user's module
registers more the same way, and ``simulate``, ``compare``, campaigns and the command line
(``--plugin MODULE``, or the entry-point group ``camt_mpc.controllers``) then accept the name.

Example
-------
>>> import numpy as np
>>> from camt_mpc.sim.registry import register_controller
>>> @register_controller("zero-torque", "applies no correction torque (u = 0 N m)")
... def zero_torque(setup, solver=None, tol=None):
...     ...  # return an object with name, period_s, u_max, estimator, control, reset, ...
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata

from camt_mpc.errors import ConfigError

ControllerFactory = Callable[..., object]
"""``factory(setup, solver=None, tol=DEFAULT_TOLERANCES) -> Controller``."""

ENTRY_POINT_GROUP = "camt_mpc.controllers"
"""Entry-point group whose modules are imported (and so register) on the first look-up."""


@dataclass(frozen=True)
class RegisteredController:
    """One registry entry.

    Attributes
    ----------
    name : str
        The name ``simulate``, ``compare``, campaigns and ``--controllers`` accept.
    factory : callable
        ``factory(setup, solver=None, tol=DEFAULT_TOLERANCES)`` returning the controller.
    description : str
        One line, shown by ``camt-mpc controllers``.
    module : str
        Module that registered it (``camt_mpc...`` for the built-in controllers).
    requires : tuple of (str, str)
        Optional dependencies as ``(module, extra)`` pairs (``("casadi", "peers")``), checked
        by :func:`check_controller_names` before any work.
    """

    name: str
    factory: ControllerFactory
    description: str
    module: str
    requires: tuple[tuple[str, str], ...] = ()


_REGISTRY: dict[str, RegisteredController] = {}
_entry_points_loaded = False
_PLUGINS: list[str] = []
"""Modules imported by :func:`load_plugin`, in order (a campaign's workers import them too)."""


def _check_name(name: object) -> str:
    if not isinstance(name, str) or not name or name != name.strip() or "," in name:
        raise ConfigError("controller name", name,
                          "a non-empty string without commas or surrounding spaces")
    return name


def register_controller(name: str, factory: ControllerFactory | None = None,
                        description: str = "", *, replace: bool = False,
                        requires: tuple[tuple[str, str], ...] = ()):
    """Register a controller factory under ``name`` (also usable as a decorator).

    Parameters
    ----------
    name : str
        Registry name (no commas: ``--controllers`` is comma-separated).
    factory : callable, optional
        ``factory(setup, solver=None, tol=DEFAULT_TOLERANCES) -> Controller``. Omitted: the
        call returns a decorator that registers the function it decorates.
    description : str
        One line for ``camt-mpc controllers``; default: the first line of the factory's
        docstring.
    replace : bool
        Allow replacing an existing entry of the same name (otherwise a :class:`ConfigError`).
    requires : tuple of (str, str)
        Optional dependencies of the controller as ``(module, extra)`` pairs: a missing one
        is a one-line :class:`~camt_mpc.errors.MissingExtraError` when the name is checked.

    Returns
    -------
    callable
        The factory (or the decorator).
    """
    _check_name(name)

    def _register(fn: ControllerFactory) -> ControllerFactory:
        # the package's own controllers come first, whoever registers first
        importlib.import_module("camt_mpc.sim.builtin_controllers")
        if not callable(fn):
            raise ConfigError(f"factory of controller {name!r}", fn, "a callable")
        if name in _REGISTRY and not replace and _REGISTRY[name].factory is not fn:
            raise ConfigError("controller name", name,
                              "a name not yet registered (pass replace=True to replace it)")
        doc = description or (fn.__doc__ or "").strip().split("\n")[0]
        _REGISTRY[name] = RegisteredController(name, fn, doc,
                                               getattr(fn, "__module__", "") or "",
                                               tuple(tuple(r) for r in requires))
        return fn

    return _register if factory is None else _register(factory)


def unregister_controller(name: str) -> None:
    """Remove ``name`` from the registry (a :class:`ConfigError` if it is not registered).

    Parameters
    ----------
    name : str
        A registered controller name.
    """
    get_controller(name)
    del _REGISTRY[name]


def _load_builtins_and_plugins() -> None:
    global _entry_points_loaded
    importlib.import_module("camt_mpc.sim.builtin_controllers")
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        load_plugin(ep.module)


def load_plugin(module: str) -> None:
    """Import ``module`` so that the controllers it registers become available.

    Parameters
    ----------
    module : str
        An importable module name (``--plugin MODULE``).

    Raises
    ------
    ConfigError
        The module cannot be imported (the message names it and the import error).
    """
    if not isinstance(module, str) or not module:
        raise ConfigError("--plugin", module, "an importable Python module name")
    try:
        importlib.import_module(module)
    except ImportError as err:
        raise ConfigError("--plugin", module, f"an importable Python module ({err})") from None
    if module not in _PLUGINS:
        _PLUGINS.append(module)


def plugin_modules(names=()) -> tuple[str, ...]:
    """The modules a worker process must import so that ``names`` are registered there.

    Parameters
    ----------
    names : iterable of str
        Controller names (each must be registered here).

    Returns
    -------
    tuple of str
        The plugins loaded in this process (:func:`load_plugin`, entry points), then the
        defining modules of the factories of ``names`` that are not the package's own
        (``__main__`` excluded: a script's controllers reach only forked workers).
    """
    out = list(_PLUGINS)
    for name in names:
        mod = get_controller(name).module
        if mod and mod != "__main__" and not mod.startswith("camt_mpc.") and mod not in out:
            out.append(mod)
    return tuple(out)


def controller_names() -> tuple[str, ...]:
    """Names of the registered controllers, built-in ones first, in registration order."""
    _load_builtins_and_plugins()
    return tuple(_REGISTRY)


def registered_controllers() -> tuple[RegisteredController, ...]:
    """Every registry entry (built-in controllers first)."""
    _load_builtins_and_plugins()
    return tuple(_REGISTRY.values())


def get_controller(name: str) -> RegisteredController:
    """The entry of ``name``; an unknown name is a :class:`ConfigError` that lists the
    registered names and suggests the closest one.

    Parameters
    ----------
    name : str
        Controller name.

    Returns
    -------
    RegisteredController
        Its factory, description and module.
    """
    _load_builtins_and_plugins()
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        names = tuple(_REGISTRY)
        raise ConfigError("controller", name, f"one of {', '.join(names)}",
                          choices=names) from None


def _available(module: str) -> bool:
    """Whether ``module`` can be imported (found on the path), without importing it."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def check_controller_names(names, field: str = "--controllers") -> list[str]:
    """Validate a list of controller names against the registry (did-you-mean error) and
    their optional dependencies (:class:`~camt_mpc.errors.MissingExtraError` naming the
    extra to install).

    Parameters
    ----------
    names : iterable of str
        Controller names.
    field : str
        The option or field named in an error message.

    Returns
    -------
    list of str
        The names, in order.
    """
    from camt_mpc.errors import MissingExtraError

    valid = controller_names()
    out = []
    for k in names:
        if k not in valid:
            raise ConfigError(field, k, f"one of {', '.join(valid)}", choices=valid)
        for module, extra in _REGISTRY[k].requires:
            if not _available(module):
                raise MissingExtraError(f"controller {k!r}", module, extra)
        out.append(k)
    return out


__all__ = [
    "ENTRY_POINT_GROUP",
    "RegisteredController",
    "check_controller_names",
    "controller_names",
    "get_controller",
    "load_plugin",
    "plugin_modules",
    "register_controller",
    "registered_controllers",
    "unregister_controller",
]
