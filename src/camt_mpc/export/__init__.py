"""Export of the proposed controller as deployable C99.

:mod:`~camt_mpc.export.codegen` turns a scenario into const data arrays,
:mod:`~camt_mpc.export.package` writes and builds the package (sources in ``export/c``),
:mod:`~camt_mpc.export.binding` calls it through ctypes, :mod:`~camt_mpc.export.sil` registers
it as the controller ``proposed-c``, :mod:`~camt_mpc.export.fmu` wraps the ECU step as an FMI 2.0
co-simulation FMU. See ``docs/deploy.md``.
"""
