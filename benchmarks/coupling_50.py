"""What the online problem does (issue 20, item 5): is (50) active, where does the q_min floor
bind, what does it do to the gain. Re-solves every logged problem of the closed loop.

For every sample of the proposed controller's run (scenario file or shipped name):

* gamma* with (50) and without it (the same problem, eps dropped), both by the tailored IPM
  (cold), relative difference;
* the relative slack of the (50) blocks and of the floor ``Q >= q_min I`` at the minimum-gamma
  point (smallest eigenvalue over ``max(1, ||block||)``, numpy verify): ~0 means active;
* the applied gain's change per sample, before and after the floor becomes active for good.

    python benchmarks/coupling_50.py scenario1 scenario2
    python benchmarks/coupling_50.py src/camt_mpc/data/scenarios/coupling_active.toml
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.online.solvers.ipm import InteriorPointSolver
from camt_mpc.online.verify import verify
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario

ACTIVE = 1e-6   # relative slack below which a block counts as active


def analyse(source: str) -> dict:
    cfg = load_scenario(source)
    setup = build(cfg)
    ctrl = setup.make_controller("proposed")
    res = simulate(setup, ctrl)
    st = setup.online_settings()
    with50 = OnlineProblem.from_model(setup.model, st)
    without = OnlineProblem.from_model(setup.model, replace(st, eps=None))
    s50, s0 = InteriorPointSolver(with50, warm_start=False), InteriorPointSolver(
        without, warm_start=False)
    rel_dg, slack50, slackq, ks = [], [], [], []
    for k, (xs, Fs) in enumerate(ctrl.problem_log):
        a, b = s50.solve(xs, Fs), s0.solve(xs, Fs)
        if not (a.solved and b.solved):
            continue
        rel_dg.append(abs(a.z[-2] - b.z[-2]) / abs(b.z[-2]))
        v = verify(with50, xs, Fs, a.z)
        slack50.append(min(v.min_eigs[n] / v.scales[n] for n in v.min_eigs if n.startswith("(50)")))
        slackq.append(v.min_eigs["Q >= q_min I"] / v.scales["Q >= q_min I"])
        ks.append(k)
    slack50, slackq, rel_dg = map(np.asarray, (slack50, slackq, rel_dg))
    floor = slackq < ACTIVE
    k_floor = next((ks[i] for i in range(len(ks)) if floor[i:].all()), None)
    solved = [r for r in res.mpc_records if r.branch == "solved"]
    F = np.array([r.F for r in solved])
    dF = np.max(np.abs(np.diff(F, axis=0)), axis=1) / np.maximum(np.max(np.abs(F[1:]), axis=1),
                                                               1e-12)
    kk = np.array([r.k for r in solved[1:]])
    m = res.metrics()
    return {
        "scenario": cfg.name, "eps": setup.eps, "q_min": cfg.controller.q_min,
        "problems": len(ks),
        "gamma_rel_diff_max": float(rel_dg.max()),
        "gamma_rel_diff_median": float(np.median(rel_dg)),
        "coupling_active_samples": int(np.sum(slack50 < ACTIVE)),
        "coupling_slack_min": float(slack50.min()),
        "coupling_slack_median": float(np.median(slack50)),
        "floor_active_samples": int(np.sum(floor)), "floor_active_from_k": k_floor,
        "gain_rel_change_median_after_floor": (float(np.median(dF[kk >= k_floor]))
                                               if k_floor is not None else None),
        "gain_rel_change_median_before_floor": (float(np.median(dF[kk < k_floor]))
                                                if k_floor is not None else None),
        "settling_s": m["settling_time_wheel_speed_s"], "peak_twist_dev_rad":
            m.get("peak_abs_twist_dev_rad"), "max_abs_u_Nm": m["max_abs_u_Nm"],
        "final_abs_x2": m["final_abs_wheel_speed_err"],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    args = ap.parse_args(argv)
    for s in args.scenarios:
        r = analyse(s)
        print(r["scenario"] + ":")
        for k, v in r.items():
            if k != "scenario":
                print(f"  {k:40} {v:.4g}" if isinstance(v, float) else f"  {k:40} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
