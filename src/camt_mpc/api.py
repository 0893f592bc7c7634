"""The flat public API of camt-mpc (re-exported by :mod:`camt_mpc`).

``import camt_mpc as cm`` gives the few calls a user needs to run the paper's method::

    import camt_mpc as cm
    cfg = cm.load_scenario("scenario1")        # a shipped name or a TOML file
    built = cm.build(cfg)                      # plant, LPV model, observer (Theorem 2 gains)
    res = cm.simulate(built, "proposed")       # a SimulationResult
    print(res.metrics()["rms_wheel_speed_err"]); res.plot()

This module holds the functions that are not simply another module's: :func:`scenarios`,
:func:`controllers` and :func:`design`. The others (``load_scenario``, ``build``,
``simulate``, ``compare``, ``register_controller``, ``SimulationResult``, the errors) are the
functions of their own modules, imported lazily by ``camt_mpc.__getattr__`` so that
``import camt_mpc`` stays cheap (no numba, CVXPY or matplotlib until used).
"""

from __future__ import annotations

import tomllib
from typing import Any

from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances

__all__ = ["controllers", "design", "scenarios"]


def scenarios() -> dict[str, str]:
    """The shipped scenarios and their one-line descriptions.

    Returns
    -------
    dict of str to str
        ``{name: description}`` in the order of
        :data:`camt_mpc.sim.loader.SHIPPED_SCENARIOS`; each name is accepted by
        :func:`camt_mpc.load_scenario` and by the command line.
    """
    from camt_mpc.sim.loader import SHIPPED_SCENARIOS, shipped_path

    out = {}
    for name in SHIPPED_SCENARIOS:
        head = tomllib.loads(shipped_path(name).read_text(encoding="utf-8")).get("scenario", {})
        out[name] = str(head.get("description", "")).strip()
    return out


def controllers() -> dict[str, str]:
    """The registered controllers and their one-line descriptions.

    Returns
    -------
    dict of str to str
        ``{name: description}``: the package's own controllers first, then those registered
        by plugins (:func:`camt_mpc.register_controller`, the entry-point group
        ``camt_mpc.controllers``). Each name is accepted by :func:`camt_mpc.simulate`,
        :func:`camt_mpc.compare`, campaigns and ``--controllers``.
    """
    from camt_mpc.sim.registry import registered_controllers

    return {c.name: c.description for c in registered_controllers()}


def design(config: Any = None, tol: Tolerances = DEFAULT_TOLERANCES) -> Any:
    """The offline design of a scenario: Theorem 2 observer gains and the epsilon of (45)-(46).

    Parameters
    ----------
    config : ScenarioConfig, str or Path, optional
        The scenario (an object, a shipped name or a TOML file); ``None``: the paper's
        vehicle (Table 1) and parameter box theta in [-0.58, 0.58] N m s/rad.
    tol : Tolerances
        Numerical tolerances of the LMI solves and certificates.

    Returns
    -------
    ObserverDesign
        Gains ``L`` (one 3 x 1 gain per vertex, 1/s and rad/s units of the error state),
        ``gamma``, the numpy certificate margin of (41) and the epsilon of (50)
        (:class:`camt_mpc.design.ObserverDesign`; ``.to_dict()`` is the JSON report of
        ``camt-mpc design --json``).

    Raises
    ------
    UncertifiedDesignError
        The LMIs have no solution that passes the a-posteriori numpy certificate.
    """
    from camt_mpc.design.epsilon import design_epsilon
    from camt_mpc.design.theorem2 import theorem2
    from camt_mpc.model.lpv import ParameterBox, PolytopicErrorModel
    from camt_mpc.sim.config import ScenarioConfig
    from camt_mpc.sim.loader import load_scenario

    if config is None:
        config = ScenarioConfig()
    elif not isinstance(config, ScenarioConfig):
        config = load_scenario(config)
    model = PolytopicErrorModel.from_vehicle(config.vehicle,
                                             ParameterBox(*config.observer.theta_bounds))
    return design_epsilon(model, theorem2(model, tol, refine_gain=config.observer.refine_gain),
                          tol=tol)
