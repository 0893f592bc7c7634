"""Writing results: JSON-safe values, atomic files, the versions recorded with every result.

Results are CSV/Parquet + JSON, never pickle. Every file is written to a temporary name in its
folder and renamed, so an interrupted write never leaves a half-written file behind.
"""

from __future__ import annotations

import json
import math
import os
import platform
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

#: Packages whose versions are recorded with every result.
RECORDED_PACKAGES = ("camt-mpc", "numpy", "scipy", "cvxpy", "clarabel", "numba", "pandas",
                     "matplotlib", "osqp", "casadi", "pyarrow", "dask", "distributed")


def jsonable(obj: Any, *, inf_as_string: bool = True) -> Any:
    """Plain JSON data: arrays and numpy scalars to lists and floats, NaN to ``None``, and
    +-inf to ``"inf"``/``"-inf"`` (or ``None`` with ``inf_as_string=False``)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v, inf_as_string=inf_as_string) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v, inf_as_string=inf_as_string) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist(), inf_as_string=inf_as_string)
    if isinstance(obj, np.generic):
        return jsonable(obj.item(), inf_as_string=inf_as_string)
    if isinstance(obj, float) and not math.isfinite(obj):
        if math.isnan(obj) or not inf_as_string:
            return None
        return "inf" if obj > 0 else "-inf"
    return obj


def finite_or_none(x: Any) -> float | None:
    """``float(x)`` if finite, else ``None`` (strict JSON has no NaN or inf)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def current_umask() -> int:
    """The process umask, read without changing it where the system allows (Linux
    ``/proc/self/status``; elsewhere set and restored at once)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes it 0600; results are not
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON (non-finite floats as null/"inf")."""
    atomic_write_text(path, json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")


def versions(machine: bool = False) -> dict[str, Any]:
    """Versions of Python, the platform and the numerical packages in use.

    With ``machine=True`` also the processor, the CPU model and the core count (benchmarks).
    """
    import importlib.metadata as md

    out: dict[str, Any] = {"python": platform.python_version(), "platform": platform.platform()}
    for pkg in RECORDED_PACKAGES:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "not installed"
    if machine:
        out["processor"] = platform.processor() or platform.machine()
        out["cpu_count"] = os.cpu_count()
        try:
            with open("/proc/cpuinfo") as fh:
                for line in fh:
                    if line.startswith("model name"):
                        out["cpu"] = line.split(":", 1)[1].strip()
                        break
        except OSError:
            pass
    return out
