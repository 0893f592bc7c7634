"""Command line: ``camt-mpc design | reproduce | simulate | bench | campaign | compare |
scenarios | controllers``.

Bad input (a malformed scenario file, an unknown option or name, a value out of range, an
output folder holding files camt-mpc did not write or that cannot be written) prints one line
naming the field, the value (truncated) and what is allowed, and exits with code 2, without a
traceback, before any work; nothing already written is touched. An uncertified design, a
failing solver or a non-finite run exits with code 1; a run whose MPC rarely produced a verified
gain is written and exits with code 3 after a one-line warning; Ctrl-C exits with 130, SIGTERM
with 143, one line each, leaving the output folder as it was. The codes are
:data:`camt_mpc.errors.EXIT_CODES` (``docs/failure-policy.md``).

Every command ends with a one-line summary on stderr (what it wrote, where, the wall time);
progress bars (tqdm) go to stderr when it is a terminal. ``--progress`` forces both on,
``--quiet`` silences both. Output folders follow :mod:`camt_mpc.outputs` (a manifest, replaced
as a whole, foreign folders refused unless ``--force``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from camt_mpc import __version__
from camt_mpc.errors import (
    EXIT_BAD_INPUT,
    EXIT_DEGRADED,
    EXIT_FAILED,
    CamtMpcError,
    ConfigError,
    clear_interrupt,
    pending_signal,
    raise_interrupt,
    shorten,
)
from camt_mpc.outputs import DEFAULT_CAMPAIGN_DIR, DEFAULT_REPRODUCE_DIR, DEFAULT_SIMULATE_ROOT

SOLVERS = ("ipm", "reference", "clarabel")
"""Online solver names (the same list as :data:`camt_mpc.online.solvers.SOLVER_NAMES`)."""

BENCH_PATHS = ("reference", "clarabel", "ipm")
REPRODUCE_SCENARIOS = ("1", "2", "all")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"camt-mpc: error: {message}\n")
        raise SystemExit(2)


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default, and keeps the epilogs' line breaks."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        return "".join(indent + line for line in text.splitlines(keepends=True)) + "\n"

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or isinstance(action, argparse._VersionAction):
            return text
        return super()._get_help_string(action) or text


def _name(field: str, choices: Sequence[str] | Callable[[], Sequence[str]]) -> Callable:
    """An argparse ``type`` accepting one of ``choices`` (error: the valid ones, did you mean)."""
    def check(text: str) -> str:
        valid = tuple(choices() if callable(choices) else choices)
        if text not in valid:
            msg = str(ConfigError(field, text, f"one of {', '.join(valid)}", choices=valid))
            raise argparse.ArgumentTypeError(msg.removeprefix(f"{field} = "))
        return text
    check.__name__ = field.lstrip("-")
    return check


def _solver_names() -> tuple[str, ...]:
    from camt_mpc.online.solvers import SOLVER_NAMES

    return tuple(SOLVER_NAMES)


def _common(p: argparse.ArgumentParser, writes: bool, trajectories: bool = True) -> None:
    g = p.add_argument_group("output and progress")
    g.add_argument("--progress", action="store_true",
                   help="draw progress bars on stderr even when it is not a terminal")
    g.add_argument("--quiet", action="store_true",
                   help="no progress bars and no summary line (errors are still printed)")
    if writes:
        g.add_argument("--force", action="store_true",
                       help="write into a non-empty folder that camt-mpc did not write "
                       "(its content is replaced)")
    if writes and trajectories:
        g.add_argument("--full-rate", action="store_true",
                       help="save trajectories at the full integration rate (default: runs "
                       "longer than 10 s are saved once per sampling period T)")


def _solver_opt(p: argparse.ArgumentParser) -> None:
    p.add_argument("--solver", type=_name("--solver", _solver_names), default=None,
                   metavar="{" + ",".join(SOLVERS) + "}",
                   help="online solver of the proposed MPC (default None: the scenario's, ipm)")


def _controllers_opt(p: argparse.ArgumentParser, default: str = "proposed,baseline") -> None:
    from camt_mpc.sim.closed_loop import CONTROLLER_KINDS

    p.add_argument("--controllers", default=default, metavar="LIST",
                   help=f"comma-separated controllers among {','.join(CONTROLLER_KINDS)} "
                   "and those registered by plugins ('camt-mpc controllers' lists them)")
    _plugin_opt(p)


def _plugin_opt(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                   help="import this Python module first, so that the controllers it "
                   "registers (camt_mpc.register_controller) are accepted; repeatable "
                   "(campaign workers import it too)")


_EPILOG_OUT = ("Output folders: a folder holding a previous camt-mpc result (manifest.json)\n"
               "is replaced as a whole; a non-empty folder without a manifest is refused\n"
               "(exit 2) unless --force.")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="camt-mpc", formatter_class=_Formatter,
                description="Observer-based LPV-MPC of a CAMT drivetrain (Akbari et al., IEEE "
                "Access 2021), reproduced.",
                epilog=f"Default output folders: reproduce -> {DEFAULT_REPRODUCE_DIR}, simulate "
                f"-> {DEFAULT_SIMULATE_ROOT}/<scenario name>,\ncampaign -> "
                f"{DEFAULT_CAMPAIGN_DIR}, compare -> results/compare. Each holds a manifest.json "
                "and is replaced as a whole on a rerun.\n'camt-mpc COMMAND --help' lists the "
                "options of a command with their defaults.")
    p.add_argument("--version", action="version", version=f"camt-mpc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser,
                           metavar="{design,reproduce,simulate,bench,campaign,compare,"
                           "export,scenarios,controllers}")
    kw = {"formatter_class": _Formatter}
    d = sub.add_parser("design", help="offline observer design (Theorem 2), epsilon, "
                       "certificate", description="Offline Theorem 2 observer design, epsilon "
                       "and the numpy certificate; writes nothing.", **kw)
    d.add_argument("--config", metavar="FILE.toml", default=None,
                   help="scenario TOML file ([vehicle], [[road]], [observer]); default None: "
                   "the paper's vehicle, the box computed from the "
                   "default scenario")
    d.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO",
                   help="a scenario (file or shipped name; same as --config); a shift scenario "
                   "gets per-gear designs, the dwell time and the synchroniser certificate")
    d.add_argument("--json", action="store_true", help="print exactly one JSON object")
    _common(d, writes=False)

    r = sub.add_parser("reproduce", help="reproduce Section IV: scenarios, baseline, claims",
                       description="Scenarios 1 and 2, proposed vs baseline [4], every claim of "
                       "Section IV, Figs. 5-7.", epilog=_EPILOG_OUT, **kw)
    r.add_argument("--scenario", type=_name("--scenario", REPRODUCE_SCENARIOS), default="all",
                   metavar="{1,2,all}", help="which paper scenario(s) to run")
    r.add_argument("--out", default=str(DEFAULT_REPRODUCE_DIR), metavar="DIR",
                   help="output folder")
    _solver_opt(r)
    r.add_argument("--no-figures", action="store_true", help="do not draw Figs. 5-7")
    _common(r, writes=True)

    s = sub.add_parser("simulate", help="run a scenario (file or shipped name) with several "
                       "controllers", description="Run a scenario with the given controllers "
                       "and write trajectories, metrics and a comparison figure.",
                       epilog=_EPILOG_OUT, **kw)
    s.add_argument("scenario", metavar="SCENARIO",
                   help="scenario TOML file, or a shipped scenario: scenario1, scenario2, udds, "
                   "upshift, downshift, kickdown-downshift, wltc3b-shift, busy-shift")
    s.add_argument("--out", default=None, metavar="DIR",
                   help=f"output folder (default None: {DEFAULT_SIMULATE_ROOT}/<scenario name>)")
    _solver_opt(s)
    _controllers_opt(s)
    s.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    _common(s, writes=True)

    b = sub.add_parser("bench", help="replay recorded online problems through every solver",
                       description="Record the scenario 1 and 2 online problems and replay them "
                       "through every solver path; writes nothing.", **kw)
    b.add_argument("--json", action="store_true", help="print exactly one JSON object")
    b.add_argument("--steps", type=int, default=None, metavar="N",
                   help="number of recorded problems to replay (default None: all)")
    b.add_argument("--paths", default=None, metavar="LIST",
                   help="comma-separated subset of reference,clarabel,ipm (default None: all)")
    b.add_argument("--tie-break", type=float, default=None, metavar="DELTA",
                   help="also time the tie-break (analytic centre within 1 + DELTA of the minimum) "
                   "of every path and compare the applied gains (the CVXPY centre is slow: "
                   "combine with --steps)")
    b.add_argument("--scenario", default=None, metavar="SCENARIO",
                   help="record this scenario (TOML file or shipped name) instead of scenarios 1 "
                   "and 2 (default None)")
    _common(b, writes=False)

    c = sub.add_parser("campaign", help="Monte Carlo robustness campaign (plant/road mismatch)",
                       description="Seeded draws of plant and road mismatch, every controller "
                       "on the same draws.", epilog=_EPILOG_OUT, **kw)
    c.add_argument("--base", default="scenario2", help="base scenario (name or TOML file)")
    c.add_argument("--runs", type=int, default=40, help="number of draws")
    c.add_argument("--seed", type=int, default=0, help="seed of the draws")
    c.add_argument("--t-end", type=float, default=None, help="horizon override (s)")
    c.add_argument("--jobs", type=int, default=2, help="worker processes")
    c.add_argument("--out", default=str(DEFAULT_CAMPAIGN_DIR), metavar="DIR",
                   help="output folder")
    _solver_opt(c)
    _controllers_opt(c)
    c.add_argument("--no-figures", action="store_true", help="do not write campaign.png")
    c.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local process pool or dask.distributed")
    c.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="dask scheduler address, e.g. tcp://host:8786 (None: a LocalCluster of "
                   "--jobs workers)")
    _common(c, writes=True, trajectories=False)
    _compare_parser(sub, kw)
    _export_parser(sub, kw)
    from camt_mpc.catalog import add_parsers

    add_parsers(sub, kw, _plugin_opt)
    return p


def _export_parser(sub, kw: dict) -> None:
    from camt_mpc.export.cli import add_arguments

    e = sub.add_parser("export", help="the proposed controller as a C99 package (--fmu: "
                       "and an FMI 2.0 co-simulation FMU)",
                       description="Write the scenario's proposed controller as a "
                       "self-contained C99 package (static memory, libm only, Makefile; "
                       "--fmu: also an FMI 2.0 co-simulation FMU; docs/deploy.md).", **kw)
    add_arguments(e)
    _common(e, writes=False)


def _cmd_export(args: argparse.Namespace) -> int:
    from camt_mpc.export.cli import run

    return run(args)


def _compare_parser(sub, kw: dict) -> None:
    from camt_mpc.sim.closed_loop import CONTROLLER_KINDS
    from camt_mpc.study.compare import DEFAULT_COMPARE_DIR, DEFAULT_SCENARIOS

    m = sub.add_parser("compare", help="every controller on the same scenarios: one table",
                       description="Run every controller on the same scenarios (and, with "
                       "--campaign-runs, on the same seeded draws of scenario2) and write "
                       "comparison.csv, .md, .json and one figure per scenario.",
                       epilog=_EPILOG_OUT, **kw)
    m.add_argument("--scenarios", default=",".join(DEFAULT_SCENARIOS), metavar="LIST",
                   help="comma-separated shipped scenarios (scenario1, scenario2, udds) or "
                   "TOML files")
    _controllers_opt(m, default=",".join(CONTROLLER_KINDS))
    m.add_argument("--campaign-runs", type=int, default=0, metavar="N",
                   help="seeded Monte Carlo draws of scenario2 run by every controller "
                   "(written to OUT/campaign)")
    m.add_argument("--seed", type=int, default=0, help="seed of the campaign draws")
    m.add_argument("--jobs", type=int, default=2,
                   help="worker processes of the campaign (the scenario runs are sequential)")
    m.add_argument("--out", default=str(DEFAULT_COMPARE_DIR), metavar="DIR", help="output folder")
    _solver_opt(m)
    m.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    _common(m, writes=True, trajectories=False)


def _controllers(text: str) -> tuple[str, ...]:
    from camt_mpc.sim.registry import check_controller_names

    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    if not kinds:
        raise ConfigError("--controllers", text, "at least one controller")
    return tuple(check_controller_names(kinds))


def _bars(args: argparse.Namespace):
    from camt_mpc.progress import ProgressBars

    return ProgressBars(False if args.quiet else (True if args.progress else None))


def _say(args: argparse.Namespace, text: str) -> None:
    """A line on stderr unless ``--quiet``."""
    if not args.quiet:
        sys.stderr.write(f"camt-mpc: {text}\n")
        sys.stderr.flush()


def _one_line(text: object, limit: int = 400) -> str:
    return shorten(" ".join(str(text).split()), limit)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``camt-mpc`` console script; returns the exit code
    (:data:`camt_mpc.errors.EXIT_CODES`)."""
    prev: dict[int, object] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):   # both clean up like Ctrl-C
            prev[sig] = signal.signal(sig, raise_interrupt)
    try:
        return _main(argv)
    except (KeyboardInterrupt, SystemError) as err:  # SIGINT, or SIGTERM via Interrupted
        # a signal whose exception was raised while compiled (numba) code ran a Python
        # callback reaches us as "SystemError: ... returned a result with an exception set";
        # it is the interrupt only when the handler recorded one, any other is a bug
        if isinstance(err, SystemError) and not pending_signal():
            raise
        signum = getattr(err, "signum", None) or pending_signal() or int(signal.SIGINT)
        what = "interrupted" if signum == signal.SIGINT else "terminated"
        sys.stderr.write(f"camt-mpc: {what} ({signal.Signals(signum).name}); no partial "
                         "result and no staging folder were left\n")
        return 128 + signum
    finally:
        clear_interrupt()
        for sig, handler in prev.items():
            signal.signal(sig, handler)


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures are files; no window is ever opened
    from camt_mpc.catalog import controllers_command, scenarios_command

    handlers = {"design": _design, "reproduce": _reproduce, "simulate": _simulate,
                "bench": _bench, "campaign": _campaign, "compare": _compare,
                "scenarios": scenarios_command, "controllers": controllers_command}
    handlers["export"] = _cmd_export
    t0 = time.perf_counter()
    args.wrote = None
    try:
        _load_plugins(args)
        code = handlers[args.command](args)
    except ConfigError as err:
        sys.stderr.write(f"camt-mpc: error: {_one_line(err)}\n")
        return EXIT_BAD_INPUT
    except OSError as err:  # an output folder that cannot be created or written
        where = shorten(str(err.filename), 160) if err.filename else "output"
        sys.stderr.write(f"camt-mpc: error: {where}: {_one_line(err.strerror or err)}\n")
        return EXIT_BAD_INPUT
    except CamtMpcError as err:
        sys.stderr.write(f"camt-mpc: failed: {_one_line(err)}\n")
        return EXIT_FAILED
    wall = time.perf_counter() - t0
    out = getattr(args, "out", None)
    if args.wrote is None and code == 0 and out and Path(out).is_dir():  # e.g. campaign
        from camt_mpc.outputs import describe

        args.wrote = describe(out)
    if args.wrote is not None:
        _say(args, f"wrote {args.wrote} in {wall:.1f} s")
    else:
        _say(args, f"{args.command} finished in {wall:.1f} s (nothing written)")
    return code


def _load_plugins(args: argparse.Namespace) -> None:
    """Import the ``--plugin`` modules (a module that cannot be imported: exit 2)."""
    if getattr(args, "plugin", None):
        from camt_mpc.sim.registry import load_plugin

        for module in args.plugin:
            load_plugin(module)


def _design(args: argparse.Namespace) -> int:
    from camt_mpc.design import design_report
    from camt_mpc.report import format_design
    from camt_mpc.sim.config import ScenarioConfig, load_scenario
    from camt_mpc.sim.design_inputs import design_input_error

    args.config = args.config or args.scenario
    cfg = load_scenario(args.config) if args.config else ScenarioConfig()
    if cfg.transmission is not None:    # per-gear designs (docs/shift.md, section 10)
        from camt_mpc.cli_shift import design_cli

        return design_cli(args, cfg)
    try:
        report = design_report(cfg)
    except CamtMpcError as err:
        raise design_input_error(cfg, "Theorem 2 observer design", err) from None
    if args.json:
        print(json.dumps(report, allow_nan=False))
    else:
        print(format_design(report, cfg, args.config or "defaults (the paper's vehicle, the "
                            "box computed from the default scenario, the note's refine_gain)"))
    return 0 if report["certified"] else 1


def _wrote(out: str | Path, runs: int) -> str:
    from camt_mpc.outputs import describe

    return f"{describe(out)[:-1]}, {runs} run{'s' if runs != 1 else ''})"


def _reproduce(args: argparse.Namespace) -> int:
    from camt_mpc.outputs import check_output_dir
    from camt_mpc.study.reproduce import reproduce

    check_output_dir(args.out, args.force)
    scen = ("1", "2") if args.scenario == "all" else (args.scenario,)
    bars = _bars(args)
    try:
        rep = reproduce(scen, args.out, solver=args.solver, figures=not args.no_figures,
                        report=bars.reporter, force=args.force, full_rate=args.full_rate)
    finally:
        bars.close()
    print(rep.claims_table())
    args.wrote = _wrote(args.out, len(rep.runs))
    return _warn_runs(rep.runs)


def _simulate(args: argparse.Namespace) -> int:
    from camt_mpc.outputs import check_output_dir
    from camt_mpc.sim.config import load_scenario
    from camt_mpc.sim.stepcheck import check_scenario_step
    from camt_mpc.study.reproduce import simulate_file

    cfg = load_scenario(args.scenario)  # validate before anything is written
    if cfg.transmission is not None:    # a shift scenario: the shift loop (docs/shift.md)
        from camt_mpc.cli_shift import simulate_cli

        return simulate_cli(args, cfg)
    kinds = _controllers(args.controllers)
    check_scenario_step(cfg, kinds)
    out = args.out or str(DEFAULT_SIMULATE_ROOT / cfg.name)
    check_output_dir(out, args.force)
    bars = _bars(args)
    try:
        runs = simulate_file(args.scenario, out, solver=args.solver, report=bars.reporter,
                             figures=not args.no_figures, kinds=kinds, force=args.force,
                             full_rate=args.full_rate)
    finally:
        bars.close()
    for kind, res in runs.items():
        print(summary_line(kind, res.metrics()))
    args.wrote = _wrote(out, len(runs))
    return _warn_runs(runs)


def _warn_runs(runs: dict) -> int:
    """One line on stderr per run warning (e.g. theta left the certificate's box); returns
    :data:`~camt_mpc.errors.EXIT_DEGRADED` if a run's MPC rarely produced a verified gain,
    else 0."""
    for name, res in runs.items():
        for w in res.warnings():
            sys.stderr.write(f"camt-mpc: warning: {name}: {w}\n")
    return EXIT_DEGRADED if any(res.degraded for res in runs.values()) else 0


def summary_line(kind: str, m: dict) -> str:
    """One line of metrics per controller: tracking (steps) or the ``cycle`` group (cycles)."""
    fb = (f"  fallbacks={m['mpc_fallback_steps']}/{m['mpc_steps']}"
          if "mpc_fallback_steps" in m else "")
    if "cycle_rms_speed_err_kmh" in m:
        return (f"{kind:9} rms err={m['cycle_rms_speed_err_kmh']:.3g} km/h  "
                f"max err={m['cycle_max_speed_err_kmh']:.3g} km/h  "
                f"outside +-2 km/h={m['cycle_time_outside_band_s']:.3g} s  "
                f"motor net={m['cycle_motor_energy_net_Wh_per_km']:.4g} Wh/km  "
                f"peak jerk={m['cycle_peak_jerk_mps3']:.3g} m/s^3  "
                f"peak twist={m['cycle_peak_twist_dev_rad']:.3g} rad" + fb)
    return (f"{kind:9} final|x2|={m['final_abs_wheel_speed_err']:.4g} rad/s  "
            f"rms(x2)={m['rms_wheel_speed_err']:.4g} rad/s  "
            + (f"settling={m['settling_time_wheel_speed_s']:.4g} s  "
               if math.isfinite(m["settling_time_wheel_speed_s"]) else "not settled  ")
            + f"max|u|={m['max_abs_u_Nm']:.4g} N m" + fb)


def _bench(args: argparse.Namespace) -> int:
    from camt_mpc.study.bench import format_bench_table
    from camt_mpc.study.replay import recorded_bench

    if args.steps is not None and args.steps <= 0:
        raise ConfigError("--steps", args.steps, "a positive integer")
    if args.scenario is not None:
        from camt_mpc.sim.config import load_scenario

        load_scenario(args.scenario)   # validate before the recording starts
    paths = None
    if args.paths:
        paths = [p.strip() for p in args.paths.split(",")]
        for p in paths:
            if p not in BENCH_PATHS:
                raise ConfigError("--paths", p, "reference, clarabel or ipm", choices=BENCH_PATHS)
    bars = _bars(args)
    try:
        if args.tie_break is not None and not args.tie_break > 0:
            raise ConfigError("--tie-break", args.tie_break, "a number > 0")
        res = recorded_bench(steps=args.steps, paths=paths, progress=False, report=bars.reporter,
                             tie_break=args.tie_break, scenario=args.scenario,
                             replay_progress=bars.counter("replay", unit="problem"))
    finally:
        bars.close()
    if args.json:
        print(json.dumps(res, allow_nan=False))
    else:
        print(format_bench_table(res))
    return 0


def _campaign(args: argparse.Namespace) -> int:
    import shutil
    import time
    from concurrent.futures import BrokenExecutor

    from camt_mpc.outputs import check_output_dir, is_camt_result, write_manifest
    from camt_mpc.sim.config import load_scenario
    from camt_mpc.study.campaign import CampaignSpec, format_summary, run_campaign, summarise

    if args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "an integer >= 1")
    from camt_mpc.study.campaign import require_campaign_extras

    require_campaign_extras(args.executor)   # a missing extra: one line, exit 2, no folder
    if args.scheduler is not None and args.executor != "dask":
        raise ConfigError("--scheduler", args.scheduler, "only with --executor dask")
    if load_scenario(args.base).transmission is not None:   # a shift campaign (docs/shift.md)
        from camt_mpc.cli_shift import campaign_cli

        return campaign_cli(args)
    spec = CampaignSpec(base=args.base, runs=args.runs, seed=args.seed, t_end_s=args.t_end,
                        controllers=_controllers(args.controllers))
    from camt_mpc.sim.stepcheck import check_scenario_step

    check_scenario_step(load_scenario(spec.base), spec.controllers)  # before any work
    out = check_output_dir(args.out, args.force)
    if out.is_dir() and any(out.iterdir()) and not is_camt_result(out):
        shutil.rmtree(out)                 # --force: a folder camt-mpc did not write
    out.mkdir(parents=True, exist_ok=True)
    if not is_camt_result(out):            # mark the folder as a (running) campaign at once,
        write_manifest(out, extra={"status": "running"})   # so that a resume is recognised
    bars = _bars(args)
    t0 = time.perf_counter()
    try:
        rows = run_campaign(spec, solver=args.solver, jobs=args.jobs,
                            progress=bars.counter("campaign", unit="pair"), out_dir=out,
                            executor=args.executor, scheduler=args.scheduler)
    except (KeyboardInterrupt, BrokenExecutor) as err:
        bars.close()
        why = "interrupted" if isinstance(err, KeyboardInterrupt) else f"a worker died ({err})"
        sys.stderr.write(f"camt-mpc: campaign {why}; finished rows are saved in {out}; "
                         "run the same command again to resume\n")
        if isinstance(err, KeyboardInterrupt):
            return 128 + getattr(err, "signum", int(signal.SIGINT))
        return EXIT_FAILED
    finally:
        bars.close()
    elapsed = time.perf_counter() - t0
    if not args.no_figures:
        from camt_mpc.plotting import save_campaign_figure

        save_campaign_figure(rows, out / "campaign.png", spec.controllers)
    write_manifest(out, wall_time_s=elapsed, extra={"status": "complete", "runs": spec.runs})
    print(format_summary(summarise(rows)))
    print(f"{len(rows)} rows ({spec.runs} draws x {len(spec.controllers)} controllers; "
          "campaign.parquet, campaign.csv, campaign.json)")
    args.wrote = _wrote(out, spec.runs)
    return _warn_rows(rows)


def _warn_rows(rows: list[dict]) -> int:
    """One warning line per controller whose MPC rarely produced a verified gain in some rows
    (``mpc_degraded``); returns :data:`~camt_mpc.errors.EXIT_DEGRADED` if any, else 0."""
    bad: dict[str, list[str]] = {}
    for r in rows:
        if r.get("mpc_degraded"):
            bad.setdefault(str(r["controller"]), []).append(str(r.get("run", r.get("scenario"))))
    for kind, which in bad.items():
        sys.stderr.write(f"camt-mpc: warning: {kind}: the MPC had no verified gain at more "
                         f"than controller.max_fallback_fraction of its samples in "
                         f"{len(which)} run(s) ({shorten(', '.join(which), 120)}); those "
                         "runs do not show the controller working (exit code 3)\n")
    return EXIT_DEGRADED if bad else 0


def _compare(args: argparse.Namespace) -> int:
    from camt_mpc.study.compare import compare, markdown_table

    kinds = _controllers(args.controllers)
    scenarios = tuple(s.strip() for s in args.scenarios.split(",") if s.strip())
    bars = _bars(args)
    try:
        rows = compare(scenarios, kinds, args.out, solver=args.solver,
                       campaign_runs=args.campaign_runs, seed=args.seed, jobs=args.jobs,
                       report=bars.reporter, campaign_progress=bars.counter("campaign",
                                                                            unit="pair"),
                       force=args.force, figures=not args.no_figures,
                       command=shlex.join(["camt-mpc", *args.argv]))
    finally:
        bars.close()
    print(markdown_table(rows))
    args.wrote = _wrote(args.out, len(rows) + args.campaign_runs * len(kinds))
    return _warn_rows(rows)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
