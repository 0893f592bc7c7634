"""Simulation: scenario configuration (:mod:`.config`, :mod:`.loader`), the hybrid closed loop
(:mod:`.closed_loop`, compiled in :mod:`.engine`), results (:mod:`.results`) and metrics
(:mod:`.metrics`)."""
