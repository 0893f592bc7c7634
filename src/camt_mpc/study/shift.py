"""``camt-mpc simulate`` of a shift scenario: every controller through the shift loop, written
as ``OUT/<controller>/{trajectory,shifts,transitions,events}.csv, metrics.json, config.json``
and one figure per shift ``OUT/<controller>/shift<k>.{png,pdf}`` (docs/shift.md)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from camt_mpc.outputs import check_output_dir
from camt_mpc.sim.shift_controllers import SHIFT_ALIASES, shift_factory
from camt_mpc.sim.shift_loop import ShiftRun, build_shift, simulate_shift
from camt_mpc.sim.shift_metrics import save_shift_run

Reporter = Callable[[str, float], None]


def run_shift_scenario(cfg, kinds: Sequence[str] = ("proposed", "baseline"),
                       solver: str | None = None, report: Reporter | None = None
                       ) -> dict[str, ShiftRun]:
    """Run ``kinds`` (``proposed``/``baseline`` mean their shift counterparts,
    :data:`~camt_mpc.sim.shift_controllers.SHIFT_ALIASES`) on a shift scenario."""
    factories = {SHIFT_ALIASES.get(k, k): shift_factory(k) for k in kinds}   # names first
    runs = {}
    for name, factory in factories.items():
        setup = build_shift(cfg)
        ctrl = factory(setup, solver)
        prog = None if report is None else (lambda f, n=name: report(f"{cfg.name} {n}", f))
        runs[name] = simulate_shift(setup, ctrl, prog)
    return runs


def simulate_shift_file(cfg, out_dir: str | Path | None, kinds: Sequence[str],
                        solver: str | None = None, report: Reporter | None = None,
                        figures: bool = True, force: bool = False, full_rate: bool = False
                        ) -> dict[str, ShiftRun]:
    """Run and (``out_dir`` not None) write a shift scenario, replacing ``out_dir`` as a whole."""
    from camt_mpc.study.reproduce import staged

    if out_dir is not None:
        check_output_dir(out_dir, force)
    runs = run_shift_scenario(cfg, kinds, solver, report)
    if out_dir is not None:
        with staged(Path(out_dir), force, extra={"runs": len(runs)}) as stage:
            for name, run in runs.items():
                folder = save_shift_run(run, stage / name, full_rate)
                if figures:
                    from camt_mpc.plotting import save_figure
                    from camt_mpc.plotting_shift import shift_figure

                    for k in range(len(run.shifts)):
                        save_figure(shift_figure(run, k), folder, f"shift{k}")
    return runs
