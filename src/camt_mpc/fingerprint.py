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
libraries with their kernel ("architecture"); without it the kernel is ``None`` (unknown) and
:func:`same_arithmetic` never calls two fingerprints equal. The CPU model name is kept for
information; two machines of one model name may still choose different kernels (AMD EPYC of
Zen 3 and Zen 4), which is why the kernel itself is part of the fingerprint.
"""

from __future__ import annotations

import hashlib
import importlib.metadata as md
import platform
from pathlib import Path
from typing import Any

__all__ = ["arithmetic_fingerprint", "blas_libraries", "numba_target", "same_arithmetic"]

_PACKAGES = ("numpy", "scipy", "numba", "llvmlite")


def blas_libraries() -> list[dict[str, Any]] | None:
    """The BLAS/LAPACK libraries loaded by numpy and scipy, with the kernel each chose.

    Returns
    -------
    list of dict or None
        One ``{"loaded_by", "api", "library", "version", "kernel", "threads"}`` per library
        (``loaded_by``: the directory of the shared object, e.g. ``numpy.libs``), sorted;
        ``None`` when ``threadpoolctl`` is not installed (the kernel cannot be read).
    """
    import numpy  # noqa: F401  (loads numpy's BLAS)
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS/LAPACK, used by numba's np.dot)

    try:
        import threadpoolctl
    except ImportError:
        return None
    libs = []
    for info in threadpoolctl.threadpool_info():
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
    out["blas"] = blas_libraries()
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
