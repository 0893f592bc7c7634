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

Failure handling (``docs/failure-policy.md``):

* :func:`check_output_dir` proves, before any work, that the folder can be written: it creates
  and removes a probe folder beside it (a read-only folder, a path under ``/proc``, a full or
  read-only file system are refused with exit code 2, before any simulation);
* the swap is all-or-nothing: ``out`` is renamed to a sibling trash name and the staged folder
  to ``out`` (two renames in one folder, SIGINT/SIGTERM blocked in between); if the second
  rename fails the first is undone, so ``out`` holds the old result or the new one, never a mix;
* the staging and trash folders carry the id of the process that made them
  (``.<name>.staging-<pid>-...``, ``.<name>.old-<pid>-...``); each run first sweeps the stale
  ones of processes that no longer exist (a killed run), restoring a previous result that a
  killed swap left in a trash folder;
* created files and folders follow the umask (no forced 0600/0700).

Use :func:`output_folder` as a context manager::

    with output_folder("results/run1") as stage:
        result.save(stage / "proposed")
    # results/run1 now holds exactly what was written to stage, plus manifest.json
"""

from __future__ import annotations

import datetime as _dt
import os
import re
import secrets
import shutil
import signal
import stat
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from camt_mpc.errors import ConfigError, shorten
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
        of its parents, if it is a non-empty folder without a manifest and ``force`` is
        false, or if its folder cannot be written (a probe folder is created and removed
        beside it).
    """
    if "\x00" in str(path):
        raise ConfigError(field, str(path), "a folder path without NUL bytes")
    p = Path(path)
    base = None
    for parent in (p, *p.parents):
        if parent.exists() or parent.is_symlink():
            if not parent.is_dir():
                raise ConfigError(field, str(path), f"a folder path ({shorten(str(parent), 80)} "
                                  "is a file)")
            base = parent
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
    _probe_writable(p.parent if p.is_dir() else (base or Path(".")), path, field)
    return p


def _probe_writable(folder: Path, path: str | Path, field: str) -> None:
    """Create and remove a probe folder in ``folder`` (where the staging folder will go)."""
    try:
        probe = tempfile.mkdtemp(prefix=".camt-mpc-probe-", dir=folder)
        os.rmdir(probe)
    except OSError as err:
        raise ConfigError(field, str(path), f"a folder camt-mpc can write "
                          f"({shorten(str(folder), 80)}: {err.strerror or err})") from None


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


_HIDDEN = re.compile(r"\.(?P<name>.+)\.(?P<kind>staging|old)-(?P<pid>\d+)-[0-9a-z_]+")


def _sibling(out: Path, kind: str) -> Path:
    """A fresh hidden sibling name ``.<name>.<kind>-<pid>-<random>`` (not created)."""
    return out.parent / f".{out.name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. EPERM: it exists
        return True
    return True


def remove_tree(path: Path) -> bool:
    """Remove a folder we wrote, making read-only sub-folders writable when needed; returns
    whether it is gone (never raises)."""
    def retry(func, p, _exc) -> None:
        try:
            parent = os.path.dirname(p)
            os.chmod(parent, os.stat(parent).st_mode | stat.S_IWUSR | stat.S_IXUSR)
            if os.path.isdir(p) and not os.path.islink(p):
                os.chmod(p, os.stat(p).st_mode | stat.S_IRWXU)
            func(p)
        except OSError:
            pass

    if not path.exists() and not path.is_symlink():
        return True
    hook = {"onexc": retry} if sys.version_info >= (3, 12) else {"onerror": retry}
    try:
        shutil.rmtree(path, **hook)
    except OSError:
        pass
    return not path.exists()


def sweep_stale(out: str | Path) -> list[Path]:
    """Remove the staging and trash siblings of ``out`` left by processes that no longer exist
    (a run killed by SIGKILL or a power cut); returns what was removed. If ``out`` itself is
    missing and such a trash folder holds the previous result (a swap killed between its two
    renames), that result is first restored at ``out``."""
    out = Path(out)
    removed: list[Path] = []
    try:
        siblings = list(out.parent.iterdir()) if out.parent.is_dir() else []
    except OSError:
        return removed
    stale = []
    for p in siblings:
        m = _HIDDEN.fullmatch(p.name)
        if m and m["name"] == out.name and not _alive(int(m["pid"])):
            stale.append((m["kind"], p))
    if not out.exists():
        olds = sorted((p for k, p in stale if k == "old" and is_camt_result(p)),
                      key=lambda p: p.stat().st_mtime)
        if olds:
            os.replace(olds[-1], out)
            stale = [(k, p) for k, p in stale if p != olds[-1]]
    for _, p in stale:
        if remove_tree(p):
            removed.append(p)
    return removed


class _SignalsBlocked:
    """Block SIGINT and SIGTERM in the main thread during a swap; a signal that arrives
    meanwhile is delivered when the block ends. Only the main thread is blocked: with other
    threads alive (progress bars, dask) a signal can still be handled inside the block, so the
    swap itself also undoes a half-done rename (:func:`replace_folder`)."""

    def __enter__(self) -> None:
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK,
                                              {signal.SIGINT, signal.SIGTERM})

    def __exit__(self, *exc: Any) -> None:
        if self.old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)


def replace_folder(stage: Path, out: Path) -> None:
    """Swap the complete folder ``stage`` in at ``out`` (``out``'s old content is removed).

    Two renames in ``out``'s folder, with SIGINT and SIGTERM blocked in between: ``out`` to a
    sibling trash name, ``stage`` to ``out``; if the second fails the first is undone, so
    ``out`` holds the old result or the new one, never a mix. The trash is then removed (a
    trash that cannot be removed is left for :func:`sweep_stale` and never fails the run).
    """
    with _SignalsBlocked():
        if not out.exists():
            os.replace(stage, out)
            return
        trash = _sibling(out, "old")
        moved = False
        try:   # both renames inside: a signal handled by another thread can still land here
            os.replace(out, trash)
            moved = True
            os.replace(stage, out)
        except BaseException:
            if moved and not out.exists():
                os.replace(trash, out)
            raise
    remove_tree(trash)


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
    sweep_stale(out)
    stage = _sibling(out, "staging")
    os.mkdir(stage)  # mode 0777 & ~umask: a result folder is not private (no 0700)
    t0 = time.perf_counter()
    extra = {} if extra is None else extra
    try:
        yield stage
        write_manifest(stage, command, time.perf_counter() - t0, extra)
        replace_folder(stage, out)
    finally:
        remove_tree(stage)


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
           "remove_tree", "replace_folder", "sweep_stale", "write_manifest"]
