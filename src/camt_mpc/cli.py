"""Command line: ``camt-mpc design | reproduce | simulate | bench | campaign``.

Bad input (a malformed scenario file, an unknown option, a value out of range) prints one line
naming the problem and exits with code 2, without a traceback; nothing already written is
touched. An uncertified design or a failing solver exits with code 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from camt_mpc.errors import CamtMpcError, ConfigError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"camt-mpc: error: {message}\n")
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="camt-mpc", description="Observer-based LPV-MPC of a CAMT drivetrain "
                "(Akbari et al., IEEE Access 2021), reproduced.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("design", help="offline observer design (Theorem 2) and epsilon")
    d.add_argument("--config", help="scenario TOML file ([vehicle], [[road]], [observer])")
    d.add_argument("--json", action="store_true", help="print exactly one JSON object")
    r = sub.add_parser("reproduce", help="reproduce Section IV: scenarios, baseline, claims")
    r.add_argument("--scenario", choices=("1", "2", "all"), default="all")
    r.add_argument("--out", default="results", help="output folder (default ./results)")
    r.add_argument("--solver", choices=("ipm", "reference", "clarabel"), default=None,
                   help="online solver (default: the scenario's, ipm)")
    r.add_argument("--no-figures", action="store_true")
    s = sub.add_parser("simulate", help="run a scenario file: proposed and baseline")
    s.add_argument("scenario", help="scenario TOML file, or scenario1 / scenario2")
    s.add_argument("--out", default=None, help="output folder (default ./results/NAME)")
    s.add_argument("--solver", choices=("ipm", "reference", "clarabel"), default=None)
    s.add_argument("--controllers", default="proposed,baseline",
                   help="comma-separated subset of proposed,baseline,lqr,pi")
    s.add_argument("--no-figures", action="store_true")
    b = sub.add_parser("bench", help="replay recorded online problems through every solver")
    b.add_argument("--json", action="store_true", help="print exactly one JSON object")
    b.add_argument("--steps", type=int, default=None,
                   help="number of recorded problems to replay (default: all)")
    b.add_argument("--paths", default=None,
                   help="comma-separated subset of reference,clarabel,ipm")
    c = sub.add_parser("campaign", help="Monte Carlo robustness campaign (plant/road mismatch)",
                       description="Monte Carlo robustness campaign. Rows are written as they "
                       "complete; rerunning the same command into the same --out resumes an "
                       "interrupted campaign without recomputing finished pairs.")
    c.add_argument("--base", default="scenario2",
                   help="base scenario (name or TOML file; default scenario2)")
    c.add_argument("--runs", type=int, default=40, help="number of draws (default 40)")
    c.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    c.add_argument("--t-end", type=float, default=None,
                   help="horizon override (s; default: the base scenario's)")
    c.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    c.add_argument("--out", default="results/campaign",
                   help="output folder (default results/campaign)")
    c.add_argument("--solver", choices=("ipm", "reference", "clarabel"), default=None,
                   help="online solver (default: the scenario's, ipm)")
    c.add_argument("--controllers", default="proposed,baseline",
                   help="comma-separated subset of proposed,baseline,lqr,pi "
                   "(default proposed,baseline)")
    c.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local process pool (default) or dask.distributed")
    c.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="dask scheduler address, e.g. tcp://host:8786 (default: a LocalCluster "
                   "of --jobs workers)")
    c.add_argument("--progress", action="store_true",
                   help="show the progress bar even when stderr is not a terminal")
    c.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    c.add_argument("--no-figures", action="store_true", help="do not write campaign.png")
    return p


def _controllers(text: str) -> tuple[str, ...]:
    from camt_mpc.sim.closed_loop import CONTROLLER_KINDS

    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    if not kinds:
        raise ConfigError("--controllers", text, "at least one controller")
    for k in kinds:
        if k not in CONTROLLER_KINDS:
            raise ConfigError("--controllers", k, f"one of {', '.join(CONTROLLER_KINDS)}")
    return kinds


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``camt-mpc`` console script; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "design":
            return _design(args)
        if args.command == "reproduce":
            return _reproduce(args)
        if args.command == "simulate":
            return _simulate(args)
        if args.command == "bench":
            return _bench(args)
        if args.command == "campaign":
            return _campaign(args)
    except ConfigError as err:
        sys.stderr.write(f"camt-mpc: error: {err}\n")
        return 2
    except OSError as err:  # an output folder that cannot be created or written
        sys.stderr.write(f"camt-mpc: error: {err.filename}: {err.strerror}\n")
        return 2
    except CamtMpcError as err:
        sys.stderr.write(f"camt-mpc: failed: {err}\n")
        return 1
    return 2  # pragma: no cover


def _design(args: argparse.Namespace) -> int:
    from camt_mpc.design import design_report
    from camt_mpc.sim.config import ScenarioConfig, load_scenario

    cfg = load_scenario(args.config) if args.config else ScenarioConfig()
    report = design_report(cfg)
    if args.json:
        print(json.dumps(report, allow_nan=False))
    else:
        print(format_design(report))
    return 0 if report["certified"] else 1


def format_design(rep: dict) -> str:
    """Human-readable design summary."""
    lines = [f"theta box          : {rep['theta_bounds']}",
             f"gamma (L2 gain)    : {rep['gamma']:.6g}",
             f"epsilon (1/s)      : {rep['epsilon']}",
             f"F* (u = +F x)      : {rep['F_star']}",
             f"certified          : {rep['certified']}",
             f"max eig (41)       : {rep['certificate_max_eig']}",
             f"observer max Re    : {rep['observer_poles_max_real']:.6g}"]
    for j, L in enumerate(rep["L"], start=1):
        lines.append(f"L_{j}                : [{', '.join(f'{v:.6g}' for v in L)}]")
    if "observer_poles" in rep:
        lines.append(f"observer poles     : {rep['observer_poles']}")
    return "\n".join(lines)


def _check_out_dir(path: str) -> None:
    """Fail fast (before any simulation) when the output folder cannot be created."""
    from pathlib import Path

    p = Path(path)
    for parent in (p, *p.parents):
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError("--out", path, f"a folder path ({parent} is a file)")
            break


def _reproduce(args: argparse.Namespace) -> int:
    from camt_mpc.study.reproduce import reproduce

    _check_out_dir(args.out)
    scen = ("1", "2") if args.scenario == "all" else (args.scenario,)
    rep = reproduce(scen, args.out, solver=args.solver, figures=not args.no_figures)
    print(rep.claims_table())
    print(f"results written to {rep.out_dir}")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from camt_mpc.sim.config import load_scenario
    from camt_mpc.study.reproduce import simulate_file

    cfg = load_scenario(args.scenario)  # validate before anything is written
    out = args.out or str(Path("results") / cfg.name)
    _check_out_dir(out)
    pair = simulate_file(args.scenario, out, solver=args.solver, figures=not args.no_figures,
                         kinds=_controllers(args.controllers))
    for kind, res in pair.items():
        m = res.metrics()
        print(f"{kind:9} final|x2|={m['final_abs_wheel_speed_err']:.4g} rad/s  "
              f"rms(x2)={m['rms_wheel_speed_err']:.4g} rad/s  "
              f"settling={m['settling_time_wheel_speed_s']:.4g} s  "
              f"max|u|={m['max_abs_u_Nm']:.4g} N m"
              + (f"  fallbacks={m['mpc_fallback_steps']}" if 'mpc_fallback_steps' in m else ""))
    print(f"results written to {out}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from camt_mpc.study.bench import format_bench_table
    from camt_mpc.study.replay import recorded_bench

    if args.steps is not None and args.steps <= 0:
        raise ConfigError("--steps", args.steps, "a positive integer")
    paths = None
    if args.paths:
        paths = [p.strip() for p in args.paths.split(",")]
        for p in paths:
            if p not in ("reference", "clarabel", "ipm"):
                raise ConfigError("--paths", p, "reference, clarabel or ipm")
    res = recorded_bench(steps=args.steps, paths=paths, progress=not args.json)
    if args.json:
        print(json.dumps(res, allow_nan=False))
    else:
        print(format_bench_table(res))
    return 0


def _campaign(args: argparse.Namespace) -> int:
    import time
    from concurrent.futures import BrokenExecutor
    from pathlib import Path

    from camt_mpc.sim.config import load_scenario
    from camt_mpc.study.campaign import CampaignSpec, format_summary, run_campaign, summarise

    if args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "an integer >= 1")
    if args.scheduler is not None and args.executor != "dask":
        raise ConfigError("--scheduler", args.scheduler, "only with --executor dask")
    spec = CampaignSpec(base=args.base, runs=args.runs, seed=args.seed, t_end_s=args.t_end,
                        controllers=_controllers(args.controllers))
    load_scenario(spec.base)  # validate before any work
    _check_out_dir(args.out)
    bar = None
    show = not args.quiet and (args.progress or sys.stderr.isatty())

    def prog(done: int, total: int) -> None:
        nonlocal bar
        if not show:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, initial=done, unit="pair", desc="campaign", file=sys.stderr,
                       dynamic_ncols=True, smoothing=0.05)
        else:
            bar.update(done - bar.n)

    t0 = time.perf_counter()
    try:
        rows = run_campaign(spec, solver=args.solver, jobs=args.jobs, progress=prog,
                            out_dir=args.out, executor=args.executor, scheduler=args.scheduler)
    except (KeyboardInterrupt, BrokenExecutor) as err:
        if bar is not None:
            bar.close()
        why = "interrupted" if isinstance(err, KeyboardInterrupt) else f"a worker died ({err})"
        sys.stderr.write(f"camt-mpc: campaign {why}; finished rows are saved in {args.out}; "
                         "run the same command again to resume\n")
        return 130 if isinstance(err, KeyboardInterrupt) else 1
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    if not args.no_figures:
        from camt_mpc.plotting import save_campaign_figure

        save_campaign_figure(rows, out / "campaign.png", spec.controllers)
    if not args.quiet:
        print(format_summary(summarise(rows)))
        print(f"{len(rows)} rows in {elapsed:.1f} s; results written to {out} "
              "(campaign.parquet, campaign.csv, campaign.json)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
