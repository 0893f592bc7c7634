"""``camt-mpc simulate`` of a shift scenario (the command-line side; docs/shift.md)."""

from __future__ import annotations

import sys

from camt_mpc.errors import EXIT_DEGRADED
from camt_mpc.outputs import check_output_dir
from camt_mpc.sim.shift_metrics import run_metrics, summary_line
from camt_mpc.study.shift import simulate_shift_file


def simulate_cli(args, cfg) -> int:
    """The ``simulate`` command for a shift scenario (called from :mod:`camt_mpc.cli`)."""
    from camt_mpc.cli import DEFAULT_SIMULATE_ROOT, _bars, _controllers, _wrote

    kinds = _controllers(args.controllers)
    out = args.out or str(DEFAULT_SIMULATE_ROOT / cfg.name)
    check_output_dir(out, args.force)
    bars = _bars(args)
    try:
        runs = simulate_shift_file(cfg, out, kinds, args.solver, bars.reporter,
                                   not args.no_figures, args.force, args.full_rate)
    finally:
        bars.close()
    code = 0
    limit = cfg.controller.max_fallback_fraction
    for name, run in runs.items():
        m = run_metrics(run)
        print(summary_line(name, m))
        share = m["mpc_fallback_fraction"]
        if share is not None and share > limit:
            sys.stderr.write(f"camt-mpc: warning: {name}: the MPC kept F(k-1) at {share:.1%} "
                             f"of its samples (> controller.max_fallback_fraction = {limit:g})\n")
            code = EXIT_DEGRADED
        if m["engagements_outside_window"]:
            sys.stderr.write(f"camt-mpc: warning: {name}: {m['engagements_outside_window']} "
                             "engagement(s) outside the speed window\n")
    args.wrote = _wrote(out, len(runs))
    return code
