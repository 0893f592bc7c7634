"""Reproduce scenario 1 of the paper from the Python API (short horizon by default).

Runs the proposed observer-based LPV-MPC and the baseline [4] on the shipped scenario 1,
prints the main metrics, draws Fig. 5 and writes everything into an output folder the way the
command line does (a manifest; a previous result in that folder is replaced as a whole).

    python examples/reproduce_scenario.py [OUT_DIR] [--full]

``--full`` runs the paper's 5 s horizon and evaluates the Section IV claims of scenario 1
through :func:`camt_mpc.study.reproduce.reproduce` (about a minute); the default 0.5 s horizon
takes a few seconds.
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace

from camt_mpc.outputs import output_folder
from camt_mpc.plotting import figure5, save_figure
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def main(out: str, full: bool = False) -> None:
    if full:
        from camt_mpc.study.reproduce import reproduce

        rep = reproduce(("1",), out_dir=out)
        print(rep.claims_table())
        return
    cfg = load_scenario("scenario1")
    cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=0.5))  # short horizon
    setup = build(cfg)
    runs = {kind: simulate(setup, kind) for kind in ("proposed", "baseline")}
    for kind, res in runs.items():
        m = res.metrics()
        print(f"{kind:9} rms wheel-speed error {m['rms_wheel_speed_err']:.3g} rad/s, "
              f"peak |u| {m['max_abs_u_Nm']:.3g} N m")
    with output_folder(out) as stage:
        for kind, res in runs.items():
            res.save(stage / kind)
        save_figure(figure5(runs["proposed"], runs["baseline"]), stage, "fig5")
    print(f"wrote {out}")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--full"]
    main(args[0] if args else tempfile.mkdtemp(prefix="camt-scenario1-"),
         full="--full" in sys.argv)
