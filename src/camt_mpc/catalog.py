"""The discovery commands of the command line: ``camt-mpc scenarios`` and ``camt-mpc
controllers`` (what can be run, with one line each), and ``camt-mpc scenarios --show
NAME_OR_FILE`` (a scenario fully resolved, as TOML a user can copy and edit)."""

from __future__ import annotations

import argparse

__all__ = ["add_parsers", "controllers_command", "scenarios_command"]


def add_parsers(sub, kw: dict, plugin_opt) -> None:
    """Add the ``scenarios`` and ``controllers`` sub-commands to the CLI's parser.

    Parameters
    ----------
    sub : argparse subparsers action
        Of the ``camt-mpc`` parser.
    kw : dict
        Keyword arguments of every sub-parser (the formatter).
    plugin_opt : callable
        Adds the ``--plugin MODULE`` option to a parser.
    """
    s = sub.add_parser("scenarios", help="list the shipped scenarios, or show one as TOML",
                       description="List the shipped scenarios (name, description); with "
                       "--show, print a scenario fully resolved as TOML (every key, defaults "
                       "included), ready to copy, edit and run.", **kw)
    s.add_argument("--show", default=None, metavar="NAME_OR_FILE",
                   help="print this scenario (shipped name or TOML file) as TOML")
    c = sub.add_parser("controllers", help="list the registered controllers",
                       description="The controllers --controllers accepts, one line each "
                       "(built-in ones, then those of plugins).", **kw)
    plugin_opt(c)
    for p in (s, c):
        p.add_argument("--quiet", action="store_true", help=argparse.SUPPRESS)
        p.add_argument("--progress", action="store_true", help=argparse.SUPPRESS)
        p.set_defaults(quiet=True)   # a listing: no summary line on stderr


def scenarios_command(args: argparse.Namespace) -> int:
    """``camt-mpc scenarios [--show NAME_OR_FILE]``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (``show``: a shipped name or TOML file, or None to list).

    Returns
    -------
    int
        The exit code (0; a bad name raises ConfigError, exit 2).
    """
    if args.show is not None:
        from camt_mpc.sim.loader import load_scenario
        from camt_mpc.sim.scenario_toml import scenario_to_toml

        print(scenario_to_toml(load_scenario(args.show), str(args.show)), end="")
        return 0
    from camt_mpc.api import scenarios

    items = scenarios()
    width = max(len(n) for n in items)
    for name, text in items.items():
        print(f"{name:{width}}  {text}")
    return 0


def controllers_command(args: argparse.Namespace) -> int:
    """``camt-mpc controllers [--plugin MODULE]`` (the plugins are imported by the CLI).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options.

    Returns
    -------
    int
        The exit code (0).
    """
    from camt_mpc.sim.registry import registered_controllers

    entries = registered_controllers()
    width = max(len(e.name) for e in entries)
    for e in entries:
        where = "" if e.module.startswith("camt_mpc.") else f"  [{e.module}]"
        print(f"{e.name:{width}}  {e.description}{where}")
    return 0
