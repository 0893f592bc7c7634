"""The scheduling-parameter box computed from the scenario (issue 20, item 1).

theta = k_a (omega_w + omega_w*) (the note, section 1: the exact error model, theta enters
A(theta) through a22 only). Over a run, with

* ``omega_lo = min(omega_w(0), min_t omega_w*(t))``, ``omega_hi = max(omega_w(0), max_t
  omega_w*(t))`` -- the wheel speed starts at its initial value and is driven to the
  reference, so these bound it up to the transient's overshoot;
* ``r_lo, r_hi`` the smallest and largest reference over the run (steps, or the cycle's samples
  inside the horizon);
* ``k_lo, k_hi`` the smallest and largest aerodynamic coefficient ``0.5 rho A_f C_d r_w^3`` of
  the road segments that act before ``t_end`` (for the nominal ``[vehicle]`` and the true
  ``[plant]``),

the parameter stays in ``[k_lo (omega_lo + r_lo), k_hi (omega_hi + r_hi)]`` (both factors are
non-negative for forward driving). The design box adds the stated relative margin m
(``[observer] theta_margin``, default 0.1, for the overshoot of the wheel speed and the
observer's transient):

    theta_lo = (1 - m) k_lo (omega_lo + r_lo),     theta_hi = (1 + m) k_hi (omega_hi + r_hi)

For speeds that may be negative (a reverse reference) the box is made symmetric,
``[-theta_hi, theta_hi]`` with ``theta_hi = (1 + m) k_hi (|omega|_max + |r|_max)``. For the
shipped scenario 2 it gives [0.301, 0.888] N m s/rad (the paper's +-0.58 is left for 5 of the
6 s; theta reaches 0.808 proposed, 0.837 baseline). The run reports ``theta_outside_box_s``;
a run that leaves the box it computed says so in its warning (a finding: the margin was too
small for that transient).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from camt_mpc.sim.config import ScenarioConfig

__all__ = ["AUTO", "DEFAULT_THETA_MARGIN", "check_box_certified", "computed_box",
           "reference_range", "resolve_box"]

#: the TOML value of ``[observer] theta_bounds`` that asks for the computed box (the default)
AUTO = "auto"
#: default relative margin of the computed box
DEFAULT_THETA_MARGIN = 0.1


def reference_range(config: ScenarioConfig) -> tuple[float, float]:
    """Smallest and largest reference wheel speed (rad/s) over the run."""
    ref, t_end = config.reference, config.simulation.t_end_s
    if ref.cycle is None:
        vals = [w for t, w in ref.steps if t < t_end + 1e-9]
    else:
        cyc = ref._cycle()
        t0 = ref.cycle_offset_s
        vals = [ref.speed_scale * float(v) / ref.wheel_radius_m
                for t, v in zip(cyc.time_s, cyc.speed_mps, strict=True)
                if t0 - 1e-9 <= t <= t0 + t_end + 1e-9]
        vals += [ref.speed_scale * float(cyc.speed(t)) / ref.wheel_radius_m
                 for t in (t0, t0 + t_end)]
    return float(min(vals)), float(max(vals))


def computed_box(config: ScenarioConfig, margin: float) -> tuple[float, float]:
    """The box ``[theta_lo, theta_hi]`` (N m s/rad) of the module docstring for ``config``."""
    r_lo, r_hi = reference_range(config)
    w0 = float(config.initial.state[1])
    w_lo, w_hi = min(w0, r_lo), max(w0, r_hi)
    t_end = config.simulation.t_end_s
    vehicles = [config.vehicle] + ([config.plant] if config.plant is not None else [])
    ks = [v.k_a(c) for v in vehicles for t, c in config.road.segments if t < t_end - 1e-12]
    k_lo, k_hi = min(ks), max(ks)
    if min(w_lo, r_lo) < 0.0:
        hi = (1.0 + margin) * k_hi * (max(abs(w_lo), abs(w_hi)) + max(abs(r_lo), abs(r_hi)))
        lo = -hi
    else:
        lo = (1.0 - margin) * k_lo * (w_lo + r_lo)
        hi = (1.0 + margin) * k_hi * (w_hi + r_hi)
    if not hi > lo:     # no aerodynamic drag at all: a box of width 1e-6 around it
        lo, hi = lo - 5e-7, hi + 5e-7
    return float(lo), float(hi)


def resolve_box(config: ScenarioConfig) -> ScenarioConfig:
    """``config`` with ``observer.theta_bounds = "auto"`` replaced by :func:`computed_box`
    (``observer.theta_auto = True`` records that it was computed); unchanged otherwise."""
    obs = config.observer
    if obs.theta_bounds != AUTO:
        return config
    lo, hi = computed_box(config, obs.theta_margin)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        from camt_mpc.errors import ConfigError
        raise ConfigError("observer.theta_bounds", AUTO,
                          f"a finite box (computed [{lo}, {hi}]); give [lo, hi] explicitly")
    return replace(config, observer=replace(obs, theta_bounds=(lo, hi), theta_auto=True))


_CERTIFIED: dict[tuple, tuple[bool, str]] = {}


def check_box_certified(config: ScenarioConfig, model, L) -> None:
    """Raise a :class:`~camt_mpc.errors.ConfigError` naming ``observer.theta_bounds``, the box
    and the failing LMI when the observer gains ``L`` are not certified by the corrected
    Theorem 2 ((39), rechecked with the true (41) in numpy at every vertex pair) on the
    computed box of ``config``; no fallback to another box. Cached per (vehicle, box, L): a
    campaign's draws share the nominal design."""
    import numpy as np

    from camt_mpc.design import certify_observer_gains
    from camt_mpc.errors import ConfigError

    L = np.asarray(L, dtype=float)
    key = (tuple(config.vehicle.to_dict().items()), tuple(config.observer.theta_bounds),
           L.tobytes())
    if key not in _CERTIFIED:
        res = certify_observer_gains(model, L)
        why = ""
        if not res.certified:
            eig = np.atleast_2d(np.asarray(res.certificate_max_eig, dtype=float))
            i, j = np.unravel_index(int(np.nanargmax(eig)), eig.shape)
            why = (f"(41) of Theorem 2 fails at the vertex pair (i = {i + 1}, j = {j + 1}): "
                   f"largest eigenvalue {eig[i, j]:+.3g} (must be < 0)")
        _CERTIFIED[key] = (bool(res.certified), why)
    ok, why = _CERTIFIED[key]
    if not ok:
        lo, hi = config.observer.theta_bounds
        raise ConfigError("observer.theta_bounds", f"auto = [{lo:.4g}, {hi:.4g}]",
                          f"a box on which the observer gains ({config.observer.gains}) are "
                          f"certified; on the box computed from the scenario {why}. Give "
                          "[lo, hi] explicitly, or observer.gains = \"design\" to design for "
                          "this box")
