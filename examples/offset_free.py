"""The offset-free controller ``proposed-of`` on a 2 % grade: its certified augmented design and
the final speed error against ``proposed`` (docs/paper-notes.md, "Offset-free tracking").

    python examples/offset_free.py
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def main() -> None:
    base = load_scenario("scenario2")   # the aerodynamic change of (52) at t = 1 s, and a 2 % grade
    cfg = replace(base, name="scenario2-grade2", road=base.road.with_grade(0.02, from_s=1.0))
    setup = build(cfg)
    ctrl = setup.make_controller("proposed-of")
    des = ctrl.design
    np.set_printoptions(precision=4, suppress=False)
    print(f"augmented design: certified={des.certified}, gamma={des.gamma:.4g}, "
          f"largest certificate eigenvalue per pair={des.certificate_max_eig.ravel()}")
    print(f"L_1 = {des.L[0, :, 0]}, L_2 = {des.L[1, :, 0]}")
    print(f"observer poles (pair 1, 1): {np.sort_complex(des.observer_poles()[0, 0])}")
    print(f"target maps: N_s = {ctrl.aug.N_s.ravel()}, N_u = {ctrl.aug.N_u.ravel()}")
    for kind in ("proposed", "proposed-of"):
        res = simulate(setup, ctrl if kind == "proposed-of" else kind)
        m = res.metrics()
        print(f"{kind:12s} final |x2| = {m['final_abs_wheel_speed_err']:.3g} rad/s, "
              f"peak |x3| after the step = {m['peak_abs_twist_dev_rad']:.4f} rad, "
              f"x3 p2p tail = {m['osc_p2p_twist']:.3g} rad, "
              f"saturated {100 * m['u_saturated_fraction']:.2f} %")
    info = res.info["offset_free"]
    print(f"dhat(end) = {info['dhat_final_Nm']:.3f} N m (true extra load "
          f"{res.data['w_eff'][-1]:.3f} N m), target saturated at "
          f"{info['target_saturated_steps']} samples")


if __name__ == "__main__":
    main()
