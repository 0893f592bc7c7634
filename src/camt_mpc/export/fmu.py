"""FMI 2.0 co-simulation FMU of the exported ECU step (``camt_step``, ``camt_ctrl.c``).

:func:`write_fmu` writes ``<modelIdentifier>.fmu``: ``modelDescription.xml`` (units,
causality, the period as the fixed communication step), ``sources/`` (the C package, the
wrapper ``camt_fmu.c`` and the FMI 2.0 headers of modelica/Reference-FMUs, BSD-2-Clause, in
``export/c/fmi2``), ``binaries/linux64/<modelIdentifier>.so`` (built with the strict flags of
:data:`camt_mpc.export.package.CFLAGS`) and ``documentation/``. The value references are fixed
here and in ``camt_fmu.c`` (:data:`REAL_VARIABLES`, :data:`INTEGER_VARIABLES`). See
``docs/deploy.md``.
"""

from __future__ import annotations

import os
import platform
import re
import sys
import tempfile
import uuid
import zipfile
from importlib import resources
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from camt_mpc import __version__
from camt_mpc.export.package import (
    BuildError,
    compile_shared,
    content_hash,
    package_files,
    write_package,
)
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
"""The FMI 2.0.1 headers vendored from modelica/Reference-FMUs (``export/c/fmi2``)."""

UNITS = {"N.m": {"kg": 1, "m": 2, "s": -2}, "rad/s": {"rad": 1, "s": -1},
         "rad/s2": {"rad": 1, "s": -2}, "rad": {"rad": 1}, "s": {"s": 1}}
"""unitDefinitions: name -> SI base-unit exponents."""

REAL_VARIABLES = (
    # (vr, name, causality, variability, unit, description)
    (0, "omega_w", "input", "continuous", "rad/s", "measured wheel speed"),
    (1, "omega_w_ref", "input", "continuous", "rad/s", "wheel-speed reference omega_w*"),
    (2, "accel_ref", "input", "continuous", "rad/s2",
     "reference acceleration d omega_w*/dt (0 for cruise)"),
    (3, "T_m", "output", "discrete", "N.m",
     "motor torque command T_m* + u, held over the step"),
    (4, "u", "output", "discrete", "N.m", "MPC input u = T_m - T_m* (saturated)"),
    (5, "T_m_ref", "output", "discrete", "N.m", "feed-forward T_m* of the reference, (5)"),
    (6, "gamma", "output", "discrete", None, "cost bound gamma of the applied point"),
    (7, "gamma_min", "output", "discrete", None, "minimum gamma of the sample"),
    (8, "max_violation", "output", "discrete", None,
     "relative LMI violation of the applied point (a posteriori verification)"),
    (9, "flops", "output", "discrete", None, "floating-point operations of the sample"),
    (10, "T_s", "local", "constant", "s", "controller period T (= the communication step)"),
    (11, "dt_s", "local", "constant", "s", "RK4 step of the observer (28)"),
    (12, "u_max", "local", "constant", "N.m", "saturation |u| <= u_max"),
)
INTEGER_VARIABLES = (
    (0, "status", "status bits of camt_mpc.h (0 ok, 8 bad measurement, 16 bad reference, "
     "2 fallback, ...; 128 before the first step)", 128),
    (1, "branch", "camt_branch_t: 0 solved, 1 held, 2 fallback, 3 NaN guard, 4 initial; "
     "-1 before the first step", -1),
    (2, "attempts", "solve attempts of the alpha ladder", 0),
    (3, "newton_steps", "Newton steps of the sample (minimum gamma + centre)", 0),
    (4, "samples", "fmi2DoStep calls since initialisation", 0),
    (5, "fallbacks", "samples with the fallback bit (last verified gain kept)", 0),
    (6, "bad_inputs", "samples with a bad measurement or reference", 0),
)
VR_XHAT, VR_XHAT0 = 16, 32
"""Value references of ``xhat[i]`` (outputs) and ``xhat0[i]`` (parameters), as in C."""

_XHAT = (("omega_m - omega_m*", "rad/s"), ("omega_w - omega_w*", "rad/s"),
         ("phi - phi*", "rad"))


def model_identifier(scenario: str) -> str:
    """``camt_mpc_<scenario>`` as a C identifier (the shared library's and the FMU's name)."""
    stem = Path(scenario).stem if scenario.endswith(".toml") else scenario
    return "camt_mpc_" + (re.sub(r"[^A-Za-z0-9_]", "_", stem) or "scenario")


def platform_folder() -> str:
    """``linux64`` (the only binary platform built; FMI 2.0 names)."""
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        return "linux64"
    raise BuildError(f"the FMU binary is built for linux64 only, not {sys.platform} "
                     f"{platform.machine()} (use --no-build for a source FMU)")


def fmu_sources(setup, tol: Tolerances = DEFAULT_TOLERANCES) -> dict[str, str]:
    """File name -> text of ``sources/``: the C package (no Makefile), the wrapper, the FMI
    headers and ``camt_fmu_id.h`` (the GUID, which is the hash of the other files)."""
    files = {k: v for k, v in package_files(setup, tol).items() if k != "Makefile"}
    src = resources.files("camt_mpc.export") / "c"
    files["camt_fmu.c"] = (src / "camt_fmu.c").read_text()
    for name in FMI2_HEADERS:
        files[name] = (src / "fmi2" / name).read_text()
    cfg = setup.config
    w0 = float(cfg.initial.state[1])
    guid = "{" + str(uuid.UUID(hex=content_hash(files)[:32])) + "}"
    files["camt_fmu_id.h"] = (
        "/* camt_fmu_id.h -- generated by camt-mpc export --fmu. */\n"
        "#ifndef CAMT_FMU_ID_H\n#define CAMT_FMU_ID_H\n"
        f'#define CAMT_FMU_GUID "{guid}"\n'
        f"#define CAMT_FMU_OMEGA_W_START {w0!r}\n#endif\n")
    return files


def guid_of(sources: dict[str, str]) -> str:
    """The GUID written into ``camt_fmu_id.h``."""
    return re.search(r'CAMT_FMU_GUID "([^"]+)"', sources["camt_fmu_id.h"]).group(1)


def _real(start: float | None, unit: str | None) -> str:
    attrs = (f' unit="{unit}"' if unit else "") + (f' start="{start!r}"'
                                                   if start is not None else "")
    return f"<Real{attrs}/>"


def model_description(setup, sources: dict[str, str], identifier: str) -> str:
    """Text of ``modelDescription.xml`` (FMI 2.0, co-simulation only)."""
    cfg, n = setup.config, setup.model.n
    T, dt = float(cfg.controller.T), float(cfg.simulation.dt_s)
    starts = {0: float(cfg.initial.state[1]), 1: float(cfg.reference.at(0.0)), 2: 0.0,
              10: T, 11: dt, 12: float(cfg.controller.u_max)}
    rows = []                                     # (xml, is_output)

    def var(name, vr, causality, variability, body, desc, initial=None):
        init = f' initial="{initial}"' if initial else ""
        rows.append((f'    <ScalarVariable name={quoteattr(name)} valueReference="{vr}" '
                     f'causality="{causality}" variability="{variability}"{init} '
                     f'description={quoteattr(desc)}>\n      {body}\n    </ScalarVariable>',
                     causality == "output"))

    for vr, name, caus, var_, unit, desc in REAL_VARIABLES:
        start = starts.get(vr, 0.0)
        init = "exact" if caus in ("output", "local") else None
        var(name, vr, caus, var_, _real(start, unit), desc, init)
    for i in range(n):
        what, unit = _XHAT[i] if n == len(_XHAT) else (f"state {i + 1}", None)
        var(f"xhat[{i + 1}]", VR_XHAT + i, "output", "discrete", _real(0.0, unit),
            f"observer estimate of {what} (error coordinates) after the step", "exact")
    x0 = [float(v) for v in cfg.initial.estimate]
    for i in range(n):
        what, unit = _XHAT[i] if n == len(_XHAT) else (f"state {i + 1}", None)
        var(f"xhat0[{i + 1}]", VR_XHAT0 + i, "parameter", "fixed", _real(x0[i], unit),
            f"initial observer estimate of {what}", "exact")
    for vr, name, desc, start in INTEGER_VARIABLES:
        var(name, vr, "output", "discrete", f'<Integer start="{start}"/>', desc, "exact")
    units = "\n".join(
        f'    <Unit name="{u}">\n      <BaseUnit '
        + " ".join(f'{k}="{v}"' for k, v in base.items()) + '/>\n    </Unit>'
        for u, base in UNITS.items())
    srcs = "\n".join(f'      <File name="{f}"/>' for f in sorted(sources) if f.endswith(".c"))
    outs = "\n".join(f'      <Unknown index="{i + 1}" dependencies=""/>'
                     for i, (_, o) in enumerate(rows) if o)
    desc = (f"camt-mpc {__version__}: observer-based LPV-MPC (Akbari et al., IEEE Access "
            f"2021) of scenario {cfg.name!r} as the ECU step camt_step; period T = {T} s")
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName={quoteattr(identifier)}
  guid="{guid_of(sources)}"
  description={quoteattr(desc)}
  version="{escape(__version__)}"
  generationTool="camt-mpc export --fmu"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="{identifier}"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="false"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="true"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
{srcs}
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{units}
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors (always logged)"/>
    <Category name="logStatusWarning" description="bad input, fallback, F(-1) not verified"/>
    <Category name="logAll" description="every sample: time, torque, status"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="{float(cfg.simulation.t_end_s)!r}" \
stepSize="{T!r}"/>
  <ModelVariables>
{chr(10).join(r for r, _ in rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outs}
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def _documentation(identifier: str, guid: str) -> str:
    lic = (resources.files("camt_mpc.export") / "c" / "fmi2" / "LICENSE.txt").read_text()
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{identifier}</title></head><body>
<h1>{identifier} ({guid})</h1>
<p>The camt-mpc ECU step <code>camt_step</code> as an FMI 2.0 co-simulation FMU. Call
<code>fmi2DoStep(tc, T)</code> with the inputs at <code>tc</code> set; the outputs are the
command issued at <code>tc</code> and held over <code>[tc, tc + T)</code>. The communication step
must be the controller period <code>T_s</code>. One instance per process (static memory).
Status bits: camt_mpc.h in sources/. Documentation: docs/deploy.md of camt-mpc.</p>
<h2>Licenses</h2><p>sources/fmi2*.h: FMI 2.0.1 headers of modelica/Reference-FMUs:</p>
<pre>{escape(lic)}</pre></body></html>
"""


def write_fmu(setup, out_dir: Path, build: bool = True,
              tol: Tolerances = DEFAULT_TOLERANCES) -> Path:
    """Write ``out_dir/<modelIdentifier>.fmu`` (atomically) and return its path.

    Parameters
    ----------
    setup : ClosedLoopSetup
        The scenario.
    out_dir : Path
        Folder of the FMU (created).
    build : bool
        Compile ``binaries/linux64/<modelIdentifier>.so`` (else a source-only FMU).
    """
    identifier = model_identifier(setup.config.name)
    sources = fmu_sources(setup, tol)
    md = model_description(setup, sources, identifier)
    return archive(identifier, sources, md, _documentation(identifier, guid_of(sources)),
                   Path(out_dir), build)


def archive(identifier: str, sources: dict[str, str], md: str, doc: str, out_dir: Path,
            build: bool) -> Path:
    """Zip ``modelDescription.xml``, ``sources/``, ``documentation/index.html`` and (``build``)
    the shared library compiled from ``sources/*.c`` into ``out_dir/<identifier>.fmu``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{identifier}.fmu"
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".fmu-") as tmp:
        root = Path(tmp)
        write_package(sources, root / "sources")
        (root / "modelDescription.xml").write_text(md)
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(doc)
        if build:
            (root / "binaries" / platform_folder()).mkdir(parents=True)
            compile_shared(root / "sources",
                           root / "binaries" / platform_folder() / f"{identifier}.so")
        zpath = root / "out.fmu"
        with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as z:
            for p in sorted(root.rglob("*")):
                if p.is_file() and p != zpath:
                    z.write(p, p.relative_to(root).as_posix())
        os.replace(zpath, target)
    return target
