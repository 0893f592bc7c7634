"""The exported ECU step in a closed loop with the Python plant (no observer of the loop).

The plant (2)-(3) is integrated by the hybrid loop's RK4 (step ``dt_s``, the same compiled
right-hand side, :func:`camt_mpc.model.plant.plant_rhs`, and road tables); at every sample the
controller receives the measured wheel speed and the reference and returns the motor torque,
held until the next sample. The controller is the C's ``camt_step`` through ctypes by default,
or any callable with the signature :data:`StepFn` (e.g. an FMU stepped by FMPy).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from camt_mpc.model.plant import plant_constants, plant_rhs
from camt_mpc.sim.engine import road_tables

StepFn = Callable[[float, float, float, float], float]
"""``step(t, omega_w, omega_w_ref, accel_ref) -> T_m`` (s, rad/s, rad/s, rad/s^2 -> N m)."""


def c_step_function(setup) -> StepFn:
    """``camt_step`` of the scenario's exported C (built and cached) as a :data:`StepFn`."""
    from camt_mpc.export.binding import CController
    from camt_mpc.export.package import build_shared, package_files
    from camt_mpc.export.sil import _private_copy

    c = CController(_private_copy(build_shared(package_files(setup))), setup.model.n,
                    setup.model.m)
    c.reset()

    def step(t, omega_w, ref, acc):
        out, _ = c.step(omega_w, ref, acc)
        return out.T_m
    return step


def ecu_closed_loop(setup, step: StepFn | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the plant with a sampled ECU controller.

    Returns
    -------
    t : ndarray
        Sample instants (s).
    T_m : ndarray
        Torque commanded at each sample (N m).
    z : ndarray (n_samples, 3)
        Plant state ``[omega_m, omega_w, phi]`` at each sample.
    """
    cfg = setup.config
    dt, T = cfg.simulation.dt_s, cfg.controller.T
    per = int(round(T / dt))
    n_steps = int(round(cfg.simulation.t_end_s / dt))
    ka_mid, wl_mid, _, _ = road_tables(setup, n_steps, dt)
    pc = plant_constants(setup.plant.vehicle)
    step = step or c_step_function(setup)
    s = np.array(cfg.initial.state, dtype=float)
    ts, Ts, zs = [], [], []

    def f(x, Tm, ka, wl):
        return np.array(plant_rhs(x[0], x[1], x[2], Tm, *pc, ka, wl))

    Tm = 0.0
    for n in range(n_steps):
        if n % per == 0:
            t = n * dt
            Tm = float(step(t, float(s[1]), float(cfg.reference.at(t)),
                            float(cfg.reference.accel_at(t))))
            ts.append(t)
            Ts.append(Tm)
            zs.append(s.copy())
        ka, wl = ka_mid[n], wl_mid[n]
        k1 = f(s, Tm, ka, wl)
        k2 = f(s + 0.5 * dt * k1, Tm, ka, wl)
        k3 = f(s + 0.5 * dt * k2, Tm, ka, wl)
        k4 = f(s + dt * k3, Tm, ka, wl)
        s = s + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(ts), np.array(Ts), np.array(zs)


class FMPyECU:
    """An exported FMU (``camt-mpc export --fmu``) stepped by FMPy as a :data:`StepFn`.

    At each sample ``t`` the inputs are set, ``fmi2DoStep(t, T)`` is called and the output
    ``T_m`` (the command issued at ``t``, held over the step) is returned.

    Parameters
    ----------
    fmu_path : Path
        The ``.fmu`` file.
    log : list, optional
        Receives ``(status, category, message)`` of every log call (debug logging on).
    """

    def __init__(self, fmu_path, log: list | None = None) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.T = float(md.defaultExperiment.stepSize)
        self._dir = extract(str(fmu_path))
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self._dir, instanceName="ecu",
                               modelIdentifier=md.coSimulation.modelIdentifier)
        self.log = log
        callbacks = None
        if log is not None:
            callbacks = _log_callbacks()
            _LOG_SINKS[0] = log
        self.slave.instantiate(callbacks=callbacks, loggingOn=log is not None)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self._in = [self.vr["omega_w"], self.vr["omega_w_ref"], self.vr["accel_ref"]]
        self._out = self.vr["T_m"]

    def __call__(self, t: float, omega_w: float, omega_w_ref: float, accel_ref: float
                 ) -> float:
        self.slave.setReal(self._in, [omega_w, omega_w_ref, accel_ref])
        self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=self.T)
        return float(self.slave.getReal([self._out])[0])

    def get(self, *names: str) -> list:
        """Current values of Real or Integer variables by name."""
        ints = {"status", "branch", "attempts", "newton_steps", "samples", "fallbacks",
                "bad_inputs"}
        return [self.slave.getInteger([self.vr[n]])[0] if n in ints
                else self.slave.getReal([self.vr[n]])[0] for n in names]

    def close(self) -> None:
        """``fmi2Terminate``, ``fmi2FreeInstance`` and remove the extracted files."""
        import shutil

        self.slave.terminate()
        self.slave.freeInstance()
        if self.log is not None and _LOG_SINKS[0] is self.log:
            _LOG_SINKS[0] = None
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> FMPyECU:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_LOG_SINKS: list = [None]
_CALLBACKS: list = []


def _log_callbacks():
    """fmi2CallbackFunctions whose logger appends ``(status, category, message)`` to the
    current :class:`FMPyECU`'s list (else prints as FMPy does). Created once and kept alive:
    FMPy's native proxy that formats the variadic message keeps one logger per process."""
    if not _CALLBACKS:
        from ctypes import byref

        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.logging import addLoggerProxy

        def logger(env, name, status, category, message):
            entry = (int(status), category.decode(), message.decode())
            if _LOG_SINKS[0] is not None:
                _LOG_SINKS[0].append(entry)
            else:
                print(f"[{entry[0]}] {entry[2]}")

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        addLoggerProxy(byref(cb))
        _CALLBACKS.extend([cb, logger])
    return _CALLBACKS[0]


def two_fmu_closed_loop(setup, controller_fmu, plant_fmu
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The whole loop in FMUs stepped by FMPy: the controller FMU and the plant FMU
    (:func:`camt_mpc.export.plant_fmu.write_plant_fmu`); the master only passes ``omega_w``
    and the reference (``cfg.reference``) to the controller and ``T_m`` to the plant.

    Returns ``(t, T_m, z)`` as :func:`ecu_closed_loop`.
    """
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    cfg = setup.config
    dt, T = cfg.simulation.dt_s, cfg.controller.T
    per = int(round(T / dt))
    n_steps = int(round(cfg.simulation.t_end_s / dt))
    md = read_model_description(str(plant_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    pdir = extract(str(plant_fmu))
    plant = FMU2Slave(guid=md.guid, unzipDirectory=pdir, instanceName="plant",
                      modelIdentifier=md.coSimulation.modelIdentifier)
    z_vr = [vr["omega_m"], vr["omega_w"], vr["phi"]]
    ts, Ts, zs = [], [], []
    try:
        plant.instantiate()
        plant.setupExperiment(startTime=0.0)
        plant.enterInitializationMode()
        plant.exitInitializationMode()
        with FMPyECU(controller_fmu) as ecu:
            for n in range(0, n_steps, per):
                t = n * dt
                z = plant.getReal(z_vr)
                Tm = ecu(t, z[1], float(cfg.reference.at(t)), float(cfg.reference.accel_at(t)))
                plant.setReal([vr["T_m"]], [Tm])
                plant.doStep(currentCommunicationPoint=t,
                             communicationStepSize=min(per, n_steps - n) * dt)
                ts.append(t)
                Ts.append(Tm)
                zs.append(z)
        plant.terminate()
        plant.freeInstance()
    finally:
        shutil.rmtree(pdir, ignore_errors=True)
    return np.array(ts), np.array(Ts), np.array(zs)
