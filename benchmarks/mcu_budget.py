"""The MCU option of the exported C controller (issue 24, item 4): a fixed iteration budget
per sample with the certified fallback, and what it costs in control quality.

For every shipped scenario (udds: its first ``--udds-seconds``) the closed loop of
``proposed-c`` runs without a budget and with ``camt_set_budget(IPM, CENTRE)`` (at most IPM
interior-point iterations over all rungs and CENTRE tie-break Newton steps per sample; a
minimum-gamma solve that reaches the budget keeps the last verified gain and leaves its iterate
as the next sample's warm start, a centring that reaches it applies the verified minimum-gamma
point; CENTRE < 0: no tie-break). ``--gamma-star-rel-tol`` adds the same budgets with the C
package generated at a looser relative gap of the minimum-gamma solve (gamma* to 1e-5 instead
of the default 1e-7, which the SIL equality needs and an MCU build may trade for fewer
iterations: ``package_files(setup, tol)`` writes it into ``CAMT_IPM_RELTOL``); every change is
against no budget at the default tolerance. Printed per scenario and budget: the
fallback and failed-tie-break counts, the IAE of the wheel-speed error x2 (rad), its change
against no budget, the largest torque difference (N m), and the worst counted flops of a sample
with the Cortex-R5F estimate of ``bench_export.MCU``. Usage::

    python benchmarks/mcu_budget.py [--udds-seconds 60] [--budgets 8:10,3:4,2:-1,1:-1]
        [--gamma-star-rel-tol 1e-5 [--relaxed-budgets 0:0,4:4,3:2]]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from camt_mpc.export.sil import CMPCController
from camt_mpc.settings import DEFAULT_TOLERANCES, Tolerances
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


def run(setup, budget: tuple[int, int], tol: Tolerances = DEFAULT_TOLERANCES) -> dict:
    ctrl = CMPCController(setup, tol)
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
    ap.add_argument("--gamma-star-rel-tol", type=float, default=None,
                    help="also run at this relative gap of the minimum-gamma solve")
    ap.add_argument("--relaxed-budgets", default="0:0,4:4,3:2,2:-1",
                    help="the budgets of the --gamma-star-rel-tol runs")
    a = ap.parse_args()

    def parse(text: str) -> list[tuple[int, int]]:
        return [tuple(int(v) for v in b.split(":")) for b in text.split(",")]

    tol0 = DEFAULT_TOLERANCES
    runs = [(tol0, b) for b in [(0, 0)] + parse(a.budgets)]
    if a.gamma_star_rel_tol is not None:
        tol1 = replace(tol0, gamma_star_rel_tol=a.gamma_star_rel_tol)
        runs += [(tol1, b) for b in parse(a.relaxed_budgets)]
    for name in ("scenario1", "scenario2", "udds"):
        cfg = load_scenario(name)
        if name == "udds":
            cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=a.udds_seconds))
        setup = build(cfg)
        ref = None
        for tol, b in runs:
            r = run(setup, b, tol)
            ref = ref or r
            lab = "none" if b == (0, 0) else f"{b[0]}:{b[1]}"
            if tol is not tol0:
                lab = f"g*{tol.gamma_star_rel_tol:g} {lab}"
            print(f"{name:10s} budget {lab:12s} samples {len(r['u'])} fallbacks {r['fallbacks']:4d}"
                  f" tie-break failed {r['tb_failed']:4d}  IAE x2 {r['iae']:.4g} rad "
                  f"({100 * (r['iae'] / ref['iae'] - 1):+.2f} %)  max |du| "
                  f"{np.max(np.abs(r['u'] - ref['u'])):.3f} N m  R5F ms p99/worst "
                  f"{r['p99_ms']:.1f}/{r['worst_ms']:.1f}")


if __name__ == "__main__":
    main()
