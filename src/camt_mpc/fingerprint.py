"""What decides the bits of a floating-point result on this machine (the arithmetic fingerprint).

Two runs of the same code give bit-identical floating-point results only when the arithmetic
underneath is the same:

* the BLAS/LAPACK libraries that numpy and scipy load, their versions and the **kernel** each
  chose at load time (OpenBLAS picks one per CPU, e.g. ``SkylakeX`` on an AVX-512 CPU,
  ``Haswell`` or ``Zen`` elsewhere; ``OPENBLAS_CORETYPE`` overrides it). numba's ``np.dot``
  calls scipy's BLAS, so the kernel of scipy's OpenBLAS reaches compiled code as well;
* the CPU target numba compiles for (llvmlite's host CPU name, or ``NUMBA_CPU_NAME`` /
  ``NUMBA_CPU_FEATURES`` where set), which decides instruction selection;
* the versions of numpy, scipy, numba, llvmlite, Python and the C library (libm).

The BLAS part is read from ``threadpoolctl`` (the ``[test]`` extra), which reports the loaded
libraries with their kernel ("architecture"), kept to the libraries numpy's and scipy's wheels
ship (:func:`blas_libraries`); without threadpoolctl the kernel is ``None`` (unknown) and
:func:`same_arithmetic` never calls two fingerprints equal. The CPU model name is kept for
information; two machines of one model name may still choose different kernels (an "AMD EPYC"
with AVX-512 takes ``SkylakeX``, one without takes ``Zen``), which is why the kernel itself is
part of the fingerprint.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata as md
import json
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

__all__ = ["arithmetic_fingerprint", "blas_libraries", "numba_target", "same_arithmetic"]

_PACKAGES = ("numpy", "scipy", "numba", "llvmlite")


#: run in a fresh interpreter: the BLAS libraries that numpy and scipy alone load
_PROBE = """
import json
import numpy
import scipy.linalg
try:
    import threadpoolctl
except ImportError:
    print("null")
else:
    print(json.dumps(threadpoolctl.threadpool_info()))
"""


def _own_blas(infos: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The entries of ``threadpool_info()`` that numpy's and scipy's own wheels ship (their
    ``numpy.libs`` / ``scipy.libs`` folders or a file inside the two packages)."""
    import numpy
    import scipy

    homes = [Path(m.__file__).resolve().parent for m in (numpy, scipy)]
    own = []
    for info in infos:
        path = Path(str(info.get("filepath", ""))).resolve()
        if path.parent.name in ("numpy.libs", "scipy.libs") or any(
                h in path.parents for h in homes):
            own.append(info)
    return own


def _probe_fresh() -> list[dict[str, Any]] | None:
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                             timeout=120, check=True).stdout
        return json.loads(out.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError):
        return None


@functools.lru_cache(maxsize=1)
def blas_libraries() -> list[dict[str, Any]] | None:
    """The BLAS/LAPACK libraries loaded by numpy and scipy, with the kernel each chose.

    Read in this process (the thread count and kernel the running code uses), keeping only the
    libraries that numpy's and scipy's wheels ship: other packages may have loaded BLAS
    libraries of their own (scs, imported by cvxpy, brings an OpenBLAS 0.3.15 that chooses its
    own kernel; the solvers of this package never call it). Where numpy and scipy link a
    system BLAS instead (no library of their own is found), a fresh interpreter that imports
    only numpy and ``scipy.linalg`` is asked. A fresh interpreter is not the first choice: it
    inherits the environment as it is now, which other packages may have changed after this
    process's BLAS started (dask sets ``OPENBLAS_NUM_THREADS=1`` for its workers). Cached for
    the process.

    Returns
    -------
    list of dict or None
        One ``{"loaded_by", "api", "library", "version", "kernel", "threads"}`` per library
        (``loaded_by``: the directory of the shared object, e.g. ``numpy.libs``), sorted;
        ``None`` when ``threadpoolctl`` is not installed or the probe fails (the kernel cannot
        be read).
    """
    try:
        import scipy.linalg  # noqa: F401  (loads scipy's LAPACK)
        import threadpoolctl
    except ImportError:
        return None
    infos = _own_blas(threadpoolctl.threadpool_info()) or _probe_fresh()
    if infos is None:
        return None
    libs = []
    for info in infos:
        if info.get("user_api") != "blas":
            continue
        where = Path(str(info.get("filepath", ""))).parent.name or None
        libs.append({"loaded_by": where, "api": info.get("internal_api"),
                     "library": info.get("prefix"), "version": info.get("version"),
                     "kernel": info.get("architecture"), "threads": info.get("num_threads")})
    return sorted(libs, key=lambda d: (str(d["loaded_by"]), str(d["library"]), str(d["version"])))


def numba_target() -> dict[str, Any]:
    """The CPU target numba compiles for: its name and a digest of its feature string.

    The same values enter numba's own cache key (``CPUCodegen.magic_tuple``).
    """
    import llvmlite.binding as ll
    from numba.core import config

    name = config.CPU_NAME or ll.get_host_cpu_name()
    features = config.CPU_FEATURES
    if features is None:
        from numba.core.codegen import get_host_cpu_features
        features = get_host_cpu_features()
    return {"cpu_name": str(name),
            "features_sha256": hashlib.sha256(str(features).encode()).hexdigest()[:16]}


def arithmetic_fingerprint() -> dict[str, Any]:
    """Everything that decides the bits of the package's floating-point results here.

    Returns
    -------
    dict
        ``cpu`` (model name, information only), ``processor``, ``blas`` (:func:`blas_libraries`),
        ``numba_target`` (:func:`numba_target`), ``python``, ``libc`` and the versions of
        numpy, scipy, numba and llvmlite. JSON-serialisable.
    """
    out: dict[str, Any] = {"cpu": _cpu_model(), "processor": platform.machine()}
    libs = blas_libraries()
    out["blas"] = None if libs is None else [dict(d) for d in libs]   # not the cached dicts
    out["numba_target"] = numba_target()
    out["python"] = platform.python_version()
    out["libc"] = "-".join(platform.libc_ver()) or None
    for pkg in _PACKAGES:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def same_arithmetic(a: dict | None, b: dict | None) -> bool:
    """Whether two fingerprints allow a bit-identical comparison: equal, and complete.

    A fingerprint with an unknown part (no BLAS report, a missing version) never matches, nor
    does an old-style one without the BLAS kernel and the numba target.
    """
    if not a or not b or a != b:
        return False
    return (a.get("blas") is not None and a.get("numba_target") is not None
            and all(a.get(k) is not None for k in _PACKAGES))


def _cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None
