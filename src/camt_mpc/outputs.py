"""Output folders: one camt-mpc result per folder, written whole, with a manifest.

Every command that writes puts its files in one folder and adds ``manifest.json`` (command
line, camt-mpc version, UTC time, wall time, every file written with its size). The rules:

* an absent or empty folder is created and filled;
* a folder holding a previous camt-mpc result (it has a ``manifest.json``) is **replaced as a
  whole**: the new result is staged in a sibling temporary folder and swapped in only when it is
  complete, so the folder never mixes the files of two runs and a failed run leaves the old
  result untouched;
* a non-empty folder that camt-mpc did not write (no manifest) is refused with a
  :class:`~camt_mpc.errors.ConfigError` (exit code 2 on the command line) unless
  ``force=True``, which replaces it too.

Use :func:`output_folder` as a context manager::

    with output_folder("results/run1") as stage:
        result.save(stage / "proposed")
    # results/run1 now holds exactly what was written to stage, plus manifest.json
"""

from __future__ import annotations

import datetime as _dt
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from camt_mpc.errors import ConfigError
from camt_mpc.serialize import atomic_write_json

MANIFEST = "manifest.json"
"""Name of the manifest file that marks a folder as a camt-mpc result."""

DEFAULT_REPRODUCE_DIR = Path("results") / "reproduce"
"""Default output folder of ``camt-mpc reproduce``."""

DEFAULT_SIMULATE_ROOT = Path("results") / "simulate"
"""Default parent of ``camt-mpc simulate`` output folders (one sub-folder per scenario name)."""

DEFAULT_CAMPAIGN_DIR = Path("results") / "campaign"
"""Default output folder of ``camt-mpc campaign``."""


def is_camt_result(path: str | Path) -> bool:
    """True if ``path`` is a folder written by camt-mpc (it holds a ``manifest.json``)."""
    return (Path(path) / MANIFEST).is_file()


def check_output_dir(path: str | Path, force: bool = False, field: str = "--out") -> Path:
    """Check, before any work is done, that ``path`` can receive a camt-mpc result.

    Parameters
    ----------
    path : path
        The output folder.
    force : bool
        Accept a non-empty folder that camt-mpc did not write (it will be replaced).
    field : str
        Name of the option reported in the error message.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    ConfigError
        If ``path`` or one of its parents is a file, if ``path`` is the working folder or one
        of its parents, or if it is a non-empty folder without a manifest and ``force`` is
        false.
    """
    p = Path(path)
    for parent in (p, *p.parents):
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(field, str(path), f"a folder path ({parent} is a file)")
            break
    if p.is_dir():
        cwd = Path.cwd().resolve()
        rp = p.resolve()
        if rp == cwd or rp in cwd.parents:
            raise ConfigError(field, str(path), "a sub-folder of the working folder (the "
                              "folder is replaced as a whole)")
        if any(p.iterdir()) and not is_camt_result(p) and not force:
            raise ConfigError(field, str(path), f"an empty folder or one holding a previous "
                              f"camt-mpc result ({MANIFEST}); this one holds other files "
                              f"(--force replaces it)")
    return p


def list_files(folder: str | Path) -> list[dict[str, Any]]:
    """Every file under ``folder`` (relative POSIX path and size in bytes), sorted by path."""
    root = Path(folder)
    return [{"path": f.relative_to(root).as_posix(), "bytes": f.stat().st_size}
            for f in sorted(root.rglob("*")) if f.is_file()]


def write_manifest(folder: str | Path, command: Sequence[str] | None = None,
                   wall_time_s: float | None = None, extra: dict[str, Any] | None = None
                   ) -> dict[str, Any]:
    """Write ``folder/manifest.json`` listing every file already in ``folder``; returns it.

    Parameters
    ----------
    folder : path
        The (staged) result folder.
    command : sequence of str, optional
        Command line that produced the result (default: ``sys.argv``).
    wall_time_s : float, optional
        Wall time of the run (s).
    extra : dict, optional
        Further fields (e.g. ``{"runs": 4}``).
    """
    from camt_mpc import __version__

    files = [f for f in list_files(folder) if f["path"] != MANIFEST]
    manifest: dict[str, Any] = {
        "tool": "camt-mpc",
        "version": __version__,
        "command": list(sys.argv if command is None else command),
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "wall_time_s": wall_time_s,
        "files": files,
        "total_bytes": sum(f["bytes"] for f in files),
    }
    manifest.update(extra or {})
    atomic_write_json(Path(folder) / MANIFEST, manifest)
    return manifest


def replace_folder(stage: Path, out: Path) -> None:
    """Swap the complete folder ``stage`` in at ``out`` (``out``'s old content is removed).

    Two renames on the same file system: ``out`` to a sibling trash name, ``stage`` to ``out``;
    if the second fails the first is undone, so ``out`` is never left holding a mix.
    """
    if not out.exists():
        os.replace(stage, out)
        return
    trash = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    old = trash / out.name
    os.replace(out, old)
    try:
        os.replace(stage, out)
    except BaseException:
        os.replace(old, out)
        raise
    finally:
        shutil.rmtree(trash, ignore_errors=True)


@contextmanager
def output_folder(out: str | Path, force: bool = False, command: Sequence[str] | None = None,
                  extra: dict[str, Any] | None = None) -> Iterator[Path]:
    """Stage a result in a sibling temporary folder, add the manifest, swap it in at ``out``.

    The block writes into the yielded folder. When it succeeds, ``manifest.json`` is written
    and the staged folder replaces ``out`` as a whole (:func:`replace_folder`); when it fails,
    the staged folder is removed and ``out`` is left as it was. ``extra`` may be filled by the
    block (e.g. with the number of runs) before it ends.

    Raises
    ------
    ConfigError
        From :func:`check_output_dir`, before anything is written.
    """
    out = check_output_dir(out, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
    os.chmod(stage, 0o777 & ~_umask())  # mkdtemp makes it 0700; a result folder is not private
    t0 = time.perf_counter()
    extra = {} if extra is None else extra
    try:
        yield stage
        write_manifest(stage, command, time.perf_counter() - t0, extra)
        replace_folder(stage, out)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def describe(out: str | Path) -> str:
    """Short description of a written result folder: ``"results/x (12 files, 3.4 MB)"``."""
    files = list_files(out)
    size = sum(f["bytes"] for f in files)
    return f"{out} ({len(files)} files, {_human_bytes(size)})"


def _human_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} GB"  # pragma: no cover


__all__ = ["DEFAULT_CAMPAIGN_DIR", "DEFAULT_REPRODUCE_DIR", "DEFAULT_SIMULATE_ROOT", "MANIFEST",
           "check_output_dir", "describe", "is_camt_result", "list_files", "output_folder",
           "replace_folder", "write_manifest"]
