"""Define your own vehicle and scenario in code, then simulate it.

Two ways of building a scenario:

* dataclasses: :class:`~camt_mpc.model.params.VehicleParams` and the sections of
  :class:`~camt_mpc.sim.config.ScenarioConfig` (the values are taken as given);
* a plain mapping with the TOML layout, through
  :func:`~camt_mpc.sim.config.scenario_from_dict`, validated exactly like a TOML file (unknown
  keys and bad values raise :class:`~camt_mpc.errors.ConfigError` naming the field).

    python examples/custom_vehicle.py
"""

from __future__ import annotations

from dataclasses import replace

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import VehicleParams
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import (
    ReferenceConfig,
    ScenarioConfig,
    SimulationConfig,
    scenario_from_dict,
)


def heavier_vehicle_scenario() -> ScenarioConfig:
    """A 1400 kg vehicle with a softer drive shaft, speed step 18 -> 20 rad/s at 0.2 s."""
    vehicle = VehicleParams(m_v=1400.0, k_f=4500.0)
    return ScenarioConfig(
        name="heavier-softer",
        vehicle=vehicle,
        reference=ReferenceConfig(steps=((0.0, 18.0), (0.2, 20.0)), wheel_radius_m=vehicle.r_w),
        simulation=SimulationConfig(t_end_s=0.5),
    )


def from_mapping() -> ScenarioConfig:
    """The same kind of scenario from a mapping (as a TOML file would give it)."""
    return scenario_from_dict({
        "scenario": {"base": "scenario1", "name": "from-dict"},
        "vehicle": {"m_v": 1400.0, "k_f": 4500.0},
        "controller": {"u_max": 150.0},
        "simulation": {"t_end_s": 0.5},
    })


def main() -> None:
    for cfg in (heavier_vehicle_scenario(), from_mapping()):
        setup = build(cfg)
        for kind in ("proposed", "baseline"):
            m = simulate(setup, kind).metrics()
            print(f"{cfg.name:15} {kind:9} final |x2| = {m['final_abs_wheel_speed_err']:.3g} "
                  f"rad/s, peak twist {m['peak_abs_twist_dev_rad']:.3g} rad")
    try:
        scenario_from_dict({"vehicle": {"m_v": -5.0}})
    except ConfigError as err:
        print(f"validation works: {err}")
    # a plant that differs from the vehicle the controller is designed for (model mismatch)
    mismatch = replace(heavier_vehicle_scenario(), plant=VehicleParams(m_v=1600.0, k_f=4500.0))
    m = simulate(build(mismatch), "proposed").metrics()
    print(f"with a 1600 kg plant: final |x2| = {m['final_abs_wheel_speed_err']:.3g} rad/s")


if __name__ == "__main__":
    main()
