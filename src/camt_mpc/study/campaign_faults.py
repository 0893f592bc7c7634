"""Driveline fault dimensions of a Monte Carlo campaign (docs/driveline.md, docs/campaigns.md).

A :class:`~camt_mpc.study.campaign.CampaignSpec` may draw, per run, the lash, the network delay
and jitter (both directions), the frame loss and the sensor's counts per revolution on top of
the base scenario's ``[driveline]``. A range ``(lo, hi)`` with ``lo == hi == 0`` (the default)
or an empty choice list leaves the base's value and draws nothing, so campaigns without faults
keep their draws (the fault numbers are drawn after every other number of a run, only for the
dimensions that are on).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from camt_mpc.errors import ConfigError
from camt_mpc.model.params import check_real

FAULT_RANGES = {
    "lash_range_rad": (("lash_rad",), 0.5),
    "delay_range_s": (("measurement_delay_s", "command_delay_s"), 1.0),
    "jitter_range_s": (("measurement_jitter_s", "command_jitter_s"), 1.0),
    "loss_range": (("frame_loss",), 0.99),
}
"""Spec field -> (``[driveline]`` fields it sets, largest allowed value)."""

FAULT_COLUMNS = ("lash_contacts", "impact_velocity_max_rad_s", "jerk_peak_m_s3",
                 "jerk_rms_m_s3", "time_in_lash_s")
"""Driveline metrics added to a row when the run has a driveline."""


def check_fault_spec(spec: Any) -> None:
    """Validate the fault fields of a campaign spec (ConfigError naming ``campaign.<field>``)."""
    for name, (_, top) in FAULT_RANGES.items():
        lo, hi = getattr(spec, name)
        lo = check_real(f"campaign.{name}[0]", lo, lo=0.0, hi=top)
        hi = check_real(f"campaign.{name}[1]", hi, lo=0.0, hi=top)
        if lo > hi:
            raise ConfigError(f"campaign.{name}", [lo, hi], "[lo, hi] with lo <= hi")
    for c in spec.counts_per_rev_choices:
        if isinstance(c, bool) or not isinstance(c, int) or not 1 <= c <= 2**32:
            raise ConfigError("campaign.counts_per_rev_choices", c,
                              "integers in [1, 4294967296]")


def draw_faults(spec: Any, base: Any, rng: np.random.Generator, drawn: dict) -> Any:
    """The base scenario's ``[driveline]`` with this run's faults; the drawn values go into
    ``drawn`` (the row)."""
    dl = base.driveline
    changes: dict[str, Any] = {}
    for name, (keys, _) in FAULT_RANGES.items():
        lo, hi = getattr(spec, name)
        if hi > 0:
            v = float(rng.uniform(lo, hi))
            changes.update(dict.fromkeys(keys, v))
            drawn[name.replace("_range", "")] = v
    if spec.counts_per_rev_choices:
        v = int(rng.choice(np.asarray(spec.counts_per_rev_choices)))
        changes["sensor_counts_per_rev"] = v
        drawn["counts_per_rev"] = v
    return replace(dl, **changes) if changes else dl


__all__ = ["FAULT_COLUMNS", "FAULT_RANGES", "check_fault_spec", "draw_faults"]
