"""Simulation: scenario configuration (:mod:`.config`, :mod:`.loader`), the hybrid closed loop
(:mod:`.closed_loop`, compiled in :mod:`.engine`), results (:mod:`.results`) and metrics
(:mod:`.metrics`)."""

# the loader first: it makes load_scenario & co. available from camt_mpc.sim.config as well
from camt_mpc.sim import loader as _loader  # noqa: E402, F401
