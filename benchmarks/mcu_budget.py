"""The MCU option of the exported C controller (issue 24, item 4): a fixed iteration budget
per sample with the certified fallback, and what it costs in control quality.

For every shipped scenario (udds: its first ``--udds-seconds``) the closed loop of
``proposed-c`` runs without a budget and with ``camt_set_budget(IPM, CENTRE)`` (at most IPM
interior-point iterations over all rungs and CENTRE tie-break Newton steps per sample; a
minimum-gamma solve that reaches the budget keeps the last verified gain and leaves its iterate
as the next sample's warm start, a centring that reaches it applies the verified minimum-gamma
point; CENTRE < 0: no tie-break). Printed per scenario and budget: the
fallback and failed-tie-break counts, the IAE of the wheel-speed error x2 (rad), its change
against no budget, the largest torque difference (N m), and the worst counted flops of a sample
with the Cortex-R5F estimate of ``bench_export.MCU``. Usage::

    python benchmarks/mcu_budget.py [--udds-seconds 60] [--budgets 8:10,3:4,2:-1,1:-1]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from camt_mpc.export.sil import CMPCController
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.sim.metrics import tracking_metrics

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_export import MCU  # noqa: E402


class _Flops:
    """proposed-c with the flops of every sample recorded."""

    def __init__(self, ctrl: CMPCController) -> None:
        self.ctrl = ctrl
        self.flops: list[float] = []

    def __getattr__(self, name):
        return getattr(self.ctrl, name)

    def control(self, k, t, xhat, x):
        u = self.ctrl.control(k, t, xhat, x)
        self.flops.append(float(self.ctrl.c.info.flops))
        return u


def run(setup, budget: tuple[int, int]) -> dict:
    ctrl = CMPCController(setup)
    ctrl.c.lib.camt_set_budget(int(budget[0]), int(budget[1]))
    wrapped = _Flops(ctrl)
    res = simulate(setup, wrapped)
    recs = ctrl.records
    ms = MCU["cycles_per_flop"] / MCU["clock_hz"] * 1e3
    fl = np.array(wrapped.flops)
    return {"u": np.array([r.u for r in recs]),
            "fallbacks": sum(r.branch == "fallback" for r in recs),
            "tb_failed": sum("failed" in r.tie_break for r in recs),
            "iae": tracking_metrics(res)["iae_wheel_speed"],
            "worst_ms": float(fl.max() * ms), "p99_ms": float(np.percentile(fl, 99) * ms)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--udds-seconds", type=float, default=60.0)
    ap.add_argument("--budgets", default="8:10,3:4,2:-1,1:-1")
    a = ap.parse_args()
    budgets = [(0, 0)] + [tuple(int(v) for v in b.split(":")) for b in a.budgets.split(",")]
    for name in ("scenario1", "scenario2", "udds"):
        cfg = load_scenario(name)
        if name == "udds":
            cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=a.udds_seconds))
        setup = build(cfg)
        ref = None
        for b in budgets:
            r = run(setup, b)
            ref = ref or r
            lab = "none" if b == (0, 0) else f"{b[0]}:{b[1]}"
            print(f"{name:10s} budget {lab:6s} samples {len(r['u'])} fallbacks {r['fallbacks']:4d}"
                  f" tie-break failed {r['tb_failed']:4d}  IAE x2 {r['iae']:.4g} rad "
                  f"({100 * (r['iae'] / ref['iae'] - 1):+.2f} %)  max |du| "
                  f"{np.max(np.abs(r['u'] - ref['u'])):.3f} N m  R5F ms p99/worst "
                  f"{r['p99_ms']:.1f}/{r['worst_ms']:.1f}")


if __name__ == "__main__":
    main()
