"""Write and build the C99 package of a scenario's proposed controller.

:func:`write_package` writes the fixed sources (package data ``camt_mpc/export/c``), the
generated data and a manifest; :func:`build_shared` compiles the shared library with gcc
(strict C99 flags, ``-Werror``) into a user cache directory keyed by the content hash of the
sources, so that a second build of the same controller is a lookup.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

from camt_mpc.errors import CamtMpcError, ConfigError
from camt_mpc.export.codegen import data_sources, export_data
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

C_SOURCES = ("camt_mpc.h", "camt_solver.h", "camt_solver.c", "camt_ctrl.c", "Makefile")
"""The fixed files of the package (package data of :mod:`camt_mpc.export`)."""

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror")
"""The compiler flags of every build (the issue's acceptance flags)."""

OPT_FLAGS = ("-O3",)
"""Added to :data:`CFLAGS` for the cached library of the SIL controller and the benchmarks
(:func:`build_shared`; ``$CAMT_MPC_COPT`` replaces them, e.g. ``"-O3 -march=native"``). In ISO C
mode (``-std=c99``) gcc contracts no multiply-add and without ``-ffast-math`` it reassociates
no sum, so -O3 gives the -O2 results bit for bit (the same gains on the 7097 recorded problems
of ``benchmarks/bench_export.py``); it vectorises the solver's row loops. ``-march`` is left to
the user: an ECU build is cross-compiled with the target's flags (docs/deploy.md)."""


def opt_flags() -> tuple[str, ...]:
    """:data:`OPT_FLAGS`, or the words of ``$CAMT_MPC_COPT`` when it is set."""
    env = os.environ.get("CAMT_MPC_COPT")
    return tuple(env.split()) if env is not None else OPT_FLAGS


class BuildError(CamtMpcError):
    """The C compiler is missing or failed (its output is in the message)."""


def package_files(setup, tol: Tolerances = DEFAULT_TOLERANCES) -> dict[str, str]:
    """File name -> text of the C package of the scenario's proposed controller.

    Raises
    ------
    ConfigError
        A multi-speed (shift) scenario: the export covers the one-speed proposed controller;
        the shift supervisor and the per-gear controllers are not exported.
    """
    if getattr(setup.config, "transmission", None) is not None:
        raise ConfigError("scenario", setup.config.name,
                          "a one-speed scenario (the shift supervisor and the per-gear "
                          "controllers of a [transmission] scenario are not exported; "
                          "docs/deploy.md)")
    src = resources.files("camt_mpc.export") / "c"
    files = {name: (src / name).read_text() for name in C_SOURCES}
    h, c = data_sources(export_data(setup, tol), setup.config.name)
    files["camt_data.h"] = h
    files["camt_data.c"] = c
    return files


def content_hash(files: dict[str, str], opt: tuple[str, ...] = ()) -> str:
    """SHA-256 of the file names and texts (sorted), with the compiler flags."""
    h = hashlib.sha256(" ".join(CFLAGS + tuple(opt)).encode())
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    return h.hexdigest()


def write_package(files: dict[str, str], out: Path) -> Path:
    """Write the files into ``out`` (created; each file written atomically)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        fd, tmp = tempfile.mkstemp(dir=out, prefix=f".{name}.")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, out / name)
    return out


def cache_dir() -> Path:
    """``$CAMT_MPC_CACHE`` or ``$XDG_CACHE_HOME/camt-mpc`` (default ``~/.cache/camt-mpc``)."""
    env = os.environ.get("CAMT_MPC_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "camt-mpc"


def compile_shared(src_dir: Path, out: Path, extra: tuple[str, ...] = (),
                   opt: tuple[str, ...] = ()) -> Path:
    """``gcc CFLAGS opt -fPIC -shared`` the package's C files in ``src_dir`` into ``out``
    (``opt`` after the -O2 of CFLAGS: the last -O wins)."""
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found (set CC or install gcc)")
    srcs = sorted(str(p) for p in Path(src_dir).glob("*.c"))
    cmd = [cc, *CFLAGS, *opt, "-fPIC", "-shared", "-o", str(out), *srcs, *extra, "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{res.stdout}{res.stderr}")
    return out


def build_shared(files: dict[str, str]) -> Path:
    """The shared library of ``files`` (CFLAGS + :func:`opt_flags`), built once per content
    hash in :func:`cache_dir`."""
    opt = opt_flags()
    key = content_hash(files, opt)
    root = cache_dir() / "c" / key[:24]
    lib = root / "libcamt_mpc.so"
    if lib.exists():
        return lib
    root.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=root) as tmp:
        write_package(files, Path(tmp))
        built = compile_shared(Path(tmp), Path(tmp) / "libcamt_mpc.so", opt=opt)
        os.replace(built, lib)     # atomic: a concurrent build finds a complete file
    return lib
