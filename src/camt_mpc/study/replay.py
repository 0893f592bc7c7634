"""Record the online problems of the real closed loops, for replay benchmarks (``camt-mpc bench``).

Scenarios 1 and 2 are run with the proposed controller (tailored solver, per-sample solves: the
shipped default) so that every sample poses an online problem; the scaled per-step data
``(xhat_s(k), F_s(k-1))`` of each solve are collected in order. Replaying them through several
solvers gives the identical sequence of problems to every path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from camt_mpc.online.problem import OnlineProblem
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def record_closed_loop_problems(scenarios: tuple[str, ...] = ("scenario1", "scenario2"),
                                solver: str = "ipm",
                                report: Callable[[str, float], None] | None = None
                                ) -> tuple[OnlineProblem, list[tuple[np.ndarray, np.ndarray]]]:
    """Run the closed loops without gain hold and return the problem and its per-step data.

    Returns
    -------
    prob : OnlineProblem
        The (shared) nominal-alpha online problem of the scenarios.
    problems : list of (xs, Fs_prev)
        Scaled state estimate and previous gain of every solve, in order.
    """
    problems: list[tuple[np.ndarray, np.ndarray]] = []
    prob = None
    for name in scenarios:
        cfg = load_scenario(name)   # a shipped name or a TOML file
        cfg = replace(cfg, controller=replace(cfg.controller, gain_hold=False))
        setup = build(cfg)
        prog = None if report is None else (lambda f, n=name: report(f"recording {n}", f))
        res = simulate(setup, "proposed", solver=solver, progress=prog)
        problems.extend(res.problem_log)
        if prob is None:
            prob = OnlineProblem.from_model(setup.model, setup.online_settings())
    assert prob is not None
    return prob, problems


def recorded_bench(steps: int | None = None, paths: list[str] | None = None,
                   progress: bool = True, tie_break: float | None = None,
                   report: Callable[[str, float], None] | None = None,
                   replay_progress: Callable[[int, int], None] | None = None,
                   scenario: str | None = None) -> dict:
    """Record the closed-loop problems and replay them through every solver path.

    Parameters
    ----------
    scenario : str, optional
        Record this scenario (shipped name or TOML file) instead of scenarios 1 and 2; its
        nominal-alpha online problem is the one replayed.
    steps : int, optional
        Replay only the first ``steps`` recorded problems.
    paths : list of str, optional
        Subset of ``["reference", "clarabel", "ipm"]``.
    progress : bool
        Print a line to stderr while recording.
    report : callable, optional
        Progress reporter ``(label, fraction)`` of the recording runs.
    replay_progress : callable, optional
        ``(done, total)`` callback of the replay (:func:`camt_mpc.study.bench.run_bench`).
    tie_break : float, optional
        Also time the tie-break (analytic centre, delta = ``tie_break``) of every path.
    """
    import sys

    from camt_mpc.study.bench import run_bench

    names = ("scenario1", "scenario2") if scenario is None else (scenario,)
    if progress:
        sys.stderr.write(f"recording the {' and '.join(names)} closed loops (tailored solver)...\n")
    prob, problems = record_closed_loop_problems(names, report=report)
    if steps is not None:
        problems = problems[:steps]
    res = run_bench(prob, problems, paths=paths, progress=replay_progress, tie_break=tie_break)
    res["source"] = f"{'+'.join(names)} closed loops, per-sample solves (ipm path)"
    return res
