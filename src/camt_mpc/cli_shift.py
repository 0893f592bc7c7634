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


def design_report_shift(cfg) -> dict:
    """Per-gear certified designs, dwell time and synchroniser certificate of a shift scenario
    (JSON-serialisable; docs/shift.md sections 10-12)."""
    import math

    from camt_mpc.sim.shift_controllers import sync_period_factor
    from camt_mpc.sim.shift_loop import build_shift
    from camt_mpc.sim.sync_certificate import sync_certificate

    setup = build_shift(cfg)
    k, lag = sync_period_factor(setup)   # with a motor lag / sensor window (section 17.3)

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return None if isinstance(v, float) and not math.isfinite(v) else v

    gears = [c.to_dict() for c in setup.certificates]
    return clean({"scenario": cfg.name, "gears": gears,
                  "certified": all(g["certified"] for g in gears),
                  "gears_certified": sorted(setup.allowed_gears or ()),
                  "dwell": dict(setup.dwell, tau_a_s=setup.tau_a,
                                chatter=cfg.transmission.dwell_chatter,
                                factor=cfg.transmission.dwell_factor),
                  "synchroniser": sync_certificate(setup),
                  "synchroniser_lagged": None if lag is None else dict(lag, period_factor=k)})


def format_shift_design(rep: dict) -> str:
    """The shift design report as text."""
    def g(v, fmt=".4g"):
        return "-" if v is None else format(v, fmt)

    lines = [f"camt-mpc design: per-gear certified designs of {rep['scenario']}", "",
             "gear  ratio  speeds (km/h)   theta box (N m s/rad)  certified  eps      "
             "min margin  decay (1/s)  online"]
    for c in rep["gears"]:
        lo, hi = c["speed_kmh"]
        blo, bhi = c["theta_box"]
        lines.append(f"{c['gear']:>4}  {c['ratio']:<5g}  [{lo:5.1f}, {hi:5.1f}]  "
                     f"[{blo:.4g}, {bhi:.4g}]{'':<8}{'yes' if c['certified'] else 'NO':<10} "
                     f"{g(c['epsilon']):<8} {g(c['min_margin'], '.3g'):<11} "
                     f"{g(c['decay_rate_1_s']):<12} {'yes' if c['online_verified'] else 'no'}")
        if not c["certified"]:
            lines.append(f"      not used: {c['reason']}")
    d = rep["dwell"]
    lines += ["", f"dwell time         : mu = {g(d['mu'])}, lambda = {g(d['lambda_1_s'])} 1/s, "
              f"tau_d = ln(mu)/lambda = {g(d['tau_d_s'])} s; enforced tau_a = {g(d['tau_a_s'])}"
              f" s with chatter bound N0 = {d['chatter']}"]
    s = rep["synchroniser"]
    lines.append(f"synchroniser       : {'certified' if s['certified'] else 'NOT certified'}, "
                 f"rho = {s['rho']:g} for F in [{s['certified_F'][0]:.4g}, "
                 f"{s['certified_F'][1]:.4g}] N m s/rad, J_n in [{s['J_n_range'][0]:.4g}, "
                 f"{s['J_n_range'][1]:.4g}] kg m^2, c_m in [{s['c_m_range'][0]:.4g}, "
                 f"{s['c_m_range'][1]:.4g}] N m s/rad")
    lag = rep.get("synchroniser_lagged")
    if lag is not None:
        lines.append(f"  with the motor lag and the sensor window (section 17.3): "
                     f"{'certified' if lag['certified'] else 'NOT certified'}, rho = "
                     f"{g(lag['rho'])} for F in [{lag['F_range'][0]:.4g}, "
                     f"{lag['F_range'][1]:.4g}] at {lag['period_factor']} x the sync period, "
                     f"lag in [{lag['tau_range_s'][0]:g}, {lag['tau_range_s'][1]:g}] s; the "
                     "certificate above and its time bounds assume no lag")
    for k, p in s["pairs"].items():
        lines.append(f"  sync {k}: window reached within {g(p['bound_s'])} s from a step of "
                     f"{p['delta_omega0_rad_s']:.4g} rad/s (tolerance "
                     f"{p['tolerance_motor_rad_s']:.3g} rad/s at the motor; steady torque "
                     f"{p['steady_torque_bound_Nm']:.3g} of "
                     f"{p['steady_torque_tolerated_Nm']:.3g} N m tolerated)")
    return "\n".join(lines)


def design_cli(args, cfg) -> int:
    """``camt-mpc design`` of a shift scenario (called from :mod:`camt_mpc.cli`): exit 1 when a
    gear or the synchroniser is not certified."""
    import json

    rep = design_report_shift(cfg)
    print(json.dumps(rep, allow_nan=False) if args.json else format_shift_design(rep))
    lag = rep.get("synchroniser_lagged")
    sync_ok = rep["synchroniser"]["certified"] and (lag is None or lag["certified"])
    return 0 if rep["certified"] and sync_ok else 1


def campaign_cli(args) -> int:
    """``camt-mpc campaign --base SHIFT_SCENARIO``: the shift campaign
    (:mod:`camt_mpc.study.shift_campaign`), resumable into ``--out``."""
    import time
    from pathlib import Path

    from camt_mpc.cli import _bars, _wrote
    from camt_mpc.outputs import is_camt_result, write_manifest
    from camt_mpc.serialize import atomic_write_text
    from camt_mpc.study.compare_shift import shift_controller_names
    from camt_mpc.study.shift_campaign import (
        ShiftCampaignSpec,
        format_shift_summary,
        run_shift_campaign,
        summarise_shifts,
    )

    kinds = shift_controller_names(tuple(k.strip() for k in args.controllers.split(",")
                                         if k.strip()))
    spec = ShiftCampaignSpec(base=args.base, runs=args.runs, seed=args.seed,
                             controllers=kinds, **({"t_end_s": args.t_end} if args.t_end
                                                   else {}))
    out = check_output_dir(args.out, args.force)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if not is_camt_result(out):
        write_manifest(out, extra={"status": "running"})
    bars = _bars(args)
    t0 = time.perf_counter()
    try:
        rows = run_shift_campaign(spec, solver=args.solver, jobs=args.jobs, out_dir=out,
                                  progress=bars.counter("shift campaign", unit="run"))
    finally:
        bars.close()
    elapsed = time.perf_counter() - t0
    text = format_shift_summary(summarise_shifts(rows))
    atomic_write_text(out / "summary.txt", text + "\n")
    from camt_mpc.serialize import atomic_write_json
    from camt_mpc.study.shift_campaign_dims import format_by_dimension, summarise_by_dimension

    dims = summarise_by_dimension(rows)     # section 18: per drawn dimension
    atomic_write_json(out / "by_dimension.json", dims)
    atomic_write_text(out / "by_dimension.txt", format_by_dimension(dims) + "\n")
    if not args.no_figures:
        from camt_mpc.plotting import save_figure
        from camt_mpc.plotting_shift import shift_campaign_dims_figure, shift_campaign_figure

        save_figure(shift_campaign_figure(rows), out, "shift_campaign")
        save_figure(shift_campaign_dims_figure(rows), out, "shift_campaign_dims")
    write_manifest(out, wall_time_s=elapsed, extra={"status": "complete", "runs": spec.runs})
    print(text)
    print(f"{len(rows)} shift runs ({spec.runs} draws x {len(kinds)} controllers) in "
          f"{elapsed:.1f} s")
    args.wrote = _wrote(out, len(rows))
    return 0
