"""Which scenario input made the offline design fail (the design's error names the field).

The offline design (Theorem 2, the epsilon GEVP) fails for some vehicles or parameter boxes; its
solver message does not say which input caused it. :func:`design_input_error` turns the failure
into a :class:`~camt_mpc.errors.ConfigError` naming the input that differs most from the
paper's, and lists the others.
"""

from __future__ import annotations

import math
from typing import Any

from camt_mpc.errors import ConfigError, shorten
from camt_mpc.model.params import VehicleParams
from camt_mpc.paper import THETA_BOX
from camt_mpc.sim.config import ObserverConfig, ScenarioConfig

__all__ = ["design_input_error", "design_inputs"]


def design_inputs(config: ScenarioConfig) -> list[tuple[str, Any, Any]]:
    """The inputs of the offline design (nominal ``[vehicle]``, ``observer.theta_bounds``,
    ``observer.refine_gain``) that differ from the paper's, as ``(field, value, paper value)``,
    the most different first (largest ``|log(value / paper)|``)."""
    ref_v, ref_o = VehicleParams(), ObserverConfig()
    out: list[tuple[float, str, Any, Any]] = []
    for f in ref_v.to_dict():
        v, p = getattr(config.vehicle, f), getattr(ref_v, f)
        if not math.isclose(v, p, rel_tol=1e-12):
            score = abs(math.log(v / p)) if v > 0 and p > 0 else math.inf
            out.append((score, f"vehicle.{f}", v, p))
    for f in ("theta_bounds", "refine_gain"):
        v, p = getattr(config.observer, f), getattr(ref_o, f)
        if f == "theta_bounds":
            p = THETA_BOX
        if v != p:
            out.append((0.0, f"observer.{f}", list(v) if isinstance(v, tuple) else v,
                        list(p) if isinstance(p, tuple) else p))
    out.sort(key=lambda x: -x[0])
    return [(f, v, p) for _, f, v, p in out]


def design_input_error(config: ScenarioConfig, stage: str, err: Exception) -> Exception:
    """The error to raise when the offline design ``stage`` failed with ``err``.

    A :class:`ConfigError` naming the design input that differs most from the paper's (the
    likely cause; the others are listed), or ``err`` itself when every input is the paper's.
    """
    changed = design_inputs(config)
    if not changed:
        return err
    field_name, value, paper = changed[0]
    others = ", ".join(f"{f} = {v!r} (paper {p!r})" for f, v, p in changed[1:4])
    more = f"; other inputs that differ from the paper's: {others}" if others else ""
    return ConfigError(field_name, value, f"a value for which the offline {stage} succeeds "
                       f"(the paper's is {paper!r}; with this input it failed: "
                       f"{shorten(str(err), 160)}{more})")
