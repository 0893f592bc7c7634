"""``camt-mpc export SCENARIO [--fmu] --out DIR``: the implementation behind the CLI hunk
(docs/deploy.md)."""

from __future__ import annotations

import argparse
import math
import shutil
from dataclasses import replace
from pathlib import Path

from camt_mpc.errors import ConfigError
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``camt-mpc export``."""
    p.add_argument("scenario", help="a one-speed scenario: shipped name (camt-mpc scenarios) "
                   "or a TOML file")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder of the C package (created; its camt_* files are replaced)")
    p.add_argument("--no-build", action="store_true",
                   help="write the sources only (default: compile them once with gcc "
                   "-std=c99 -O2 -Wall -Wextra -pedantic -Werror as a check; with --fmu: "
                   "a source-only FMU)")
    p.add_argument("--fmu", action="store_true",
                   help="also write DIR/camt_mpc_<scenario>.fmu, an FMI 2.0 co-simulation FMU "
                   "of the ECU step (binaries/linux64, sources, communication step = T), and "
                   "DIR/camt_plant_<scenario>.fmu, the plant (2) for a portable loop")
    p.add_argument("--gamma-star-rel-tol", type=float, default=None, metavar="R",
                   help="relative gap of the minimum-gamma solve in the package (default: the "
                   f"controller's {DEFAULT_TOLERANCES.gamma_star_rel_tol:g}, which the equality "
                   "with the Python torque needs; an "
                   "MCU build may take e.g. 1e-5 for fewer iterations, docs/deploy.md; "
                   f"allowed {GAMMA_STAR_RANGE[0]:g}..{GAMMA_STAR_RANGE[1]:g})")


GAMMA_STAR_RANGE = (1e-12, 1e-3)
"""Allowed ``--gamma-star-rel-tol``: tighter than double rounding allows is meaningless, looser
than 1e-3 gives up the minimum gamma the tie-break's level is built on."""


def export_tolerances(value: float | None) -> Tolerances:
    """The tolerances of the package: the defaults, with ``gamma_star_rel_tol = value`` when
    given (checked against :data:`GAMMA_STAR_RANGE`; ConfigError naming the option)."""
    if value is None:
        return DEFAULT_TOLERANCES
    lo, hi = GAMMA_STAR_RANGE
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ConfigError("--gamma-star-rel-tol", value,
                          f"a relative gap in [{lo:g}, {hi:g}] (default "
                          f"{DEFAULT_TOLERANCES.gamma_star_rel_tol:g})")
    return replace(DEFAULT_TOLERANCES, gamma_star_rel_tol=float(value))


def run(args: argparse.Namespace) -> int:
    """Write the package (and the FMU); sets ``args.wrote`` for the CLI's summary line."""
    from camt_mpc.export.package import compile_shared, package_files, write_package
    from camt_mpc.sim.closed_loop import build
    from camt_mpc.sim.config import load_scenario

    tol = export_tolerances(getattr(args, "gamma_star_rel_tol", None))
    cfg = load_scenario(args.scenario)
    setup = build(cfg)
    files = package_files(setup, tol)
    out = write_package(files, Path(args.out))
    what = [f"{len(files)} C package files"]
    if not args.no_build and shutil.which("gcc"):
        compile_shared(out, out / "libcamt_mpc.so")
        what.append("libcamt_mpc.so")
    if args.fmu:
        from camt_mpc.export.fmu import write_fmu
        from camt_mpc.export.plant_fmu import write_plant_fmu

        what.append(write_fmu(setup, out, build=not args.no_build, tol=tol).name)
        what.append(write_plant_fmu(setup, out, build=not args.no_build).name)
    args.wrote = f"{', '.join(what)} to {out}"
    return 0
