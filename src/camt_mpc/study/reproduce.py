"""The paper reproduction pipeline: scenarios 1 and 2, proposed vs baseline [4], claims, figures.

``reproduce()`` runs, per scenario, the proposed observer-based LPV-MPC and the baseline, plus
the extra runs the claims need (:func:`extra_runs`: scenario 1 without the aerodynamic change;
scenario 2 with recomputed Theorem 2 observer gains and with the polytope box [0, 0.9]),
evaluates every claim of the note's section 7 and writes::

    OUT/scenario1/{proposed,baseline,proposed_no_aero}/{trajectory.csv, mpc_steps.csv, ...}
    OUT/scenario2/{proposed,baseline,proposed_design_L,proposed_box09}/...
    OUT/figures/fig5.{png,pdf}, fig6.{png,pdf}, fig7.{png,pdf}
    OUT/claims.json, OUT/claims.txt, OUT/manifest.json

Everything is first written into a staging folder next to OUT and swapped in as a whole only
when the run succeeded (:mod:`camt_mpc.outputs`): a failure never corrupts an existing OUT, and
a previous result in OUT is replaced, never mixed with the new one.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from camt_mpc.model.params import RoadSchedule
from camt_mpc.outputs import DEFAULT_REPRODUCE_DIR, check_output_dir, output_folder
from camt_mpc.paper import PAPER_L, THETA_BOX
from camt_mpc.progress import ProgressBars
from camt_mpc.serialize import atomic_write_json, atomic_write_text, versions
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import ScenarioConfig, load_scenario
from camt_mpc.sim.results import SimulationResult
from camt_mpc.study.claims import Claim, ReproductionRuns, evaluate_claims, format_claims_table

Reporter = Callable[[str, float], None]


@dataclass
class Reproduction:
    """Outcome of :func:`reproduce`: the runs (by key), the claims and where they were written."""

    runs: dict[str, SimulationResult]
    claims: list[Claim]
    out_dir: Path | None

    def claims_table(self) -> str:
        """Printable claims table."""
        return format_claims_table(self.claims)


_BARS = ProgressBars()


def terminal_progress(label: str, frac: float) -> None:
    """Progress bar (tqdm) on stderr, only when stderr is a terminal."""
    _BARS.update(label, frac)


def _run(config: ScenarioConfig, kind: str, label: str, solver: str | None,
         report: Reporter | None) -> SimulationResult:
    setup = build(config)
    prog = None if report is None else (lambda f: report(label, f))
    return simulate(setup, kind, solver=solver, progress=prog)


def run_scenario_pair(config: ScenarioConfig, solver: str | None = None,
                      report: Reporter | None = None,
                      kinds: Sequence[str] = ("proposed", "baseline")
                      ) -> dict[str, SimulationResult]:
    """Runs of one scenario, one per controller kind (proposed and baseline by default)."""
    return {kind: _run(config, kind, f"{config.name} {kind}", solver, report) for kind in kinds}


def reproduce(scenarios: Sequence[str] = ("1", "2"),
              out_dir: str | Path | None = DEFAULT_REPRODUCE_DIR, solver: str | None = None,
              report: Reporter | None = terminal_progress, figures: bool = True,
              force: bool = False, full_rate: bool = False) -> Reproduction:
    """Run the reproduction of Section IV and (optionally) write every artefact.

    Parameters
    ----------
    scenarios : sequence of {"1", "2"}
        Which scenarios to run.
    out_dir : path or None
        Output folder (``None``: do not write).
    solver : str, optional
        Online solver override (``"ipm"``, ``"reference"``, ``"clarabel"``).
    report : callable, optional
        Progress callback ``(label, fraction)``.
    figures : bool
        Also draw Figs. 5-7.
    force : bool
        Write into a non-empty ``out_dir`` that camt-mpc did not write (it is replaced).
    full_rate : bool
        Save trajectories at the full RK4 rate (the default decimates long runs, see
        :meth:`~camt_mpc.sim.results.SimulationResult.save`).

    Notes
    -----
    ``out_dir`` is checked before any simulation (:func:`camt_mpc.outputs.check_output_dir`)
    and replaced as a whole at the end (:func:`camt_mpc.outputs.output_folder`).
    """
    from camt_mpc.design import certify_observer_gains

    if out_dir is not None:
        check_output_dir(out_dir, force)
    runs: dict[str, SimulationResult] = {}
    configs = {s: paper_box(load_scenario(f"scenario{s}")) for s in scenarios}
    for s, cfg in configs.items():
        pair = run_scenario_pair(cfg, solver, report)
        runs[f"s{s}_proposed"], runs[f"s{s}_baseline"] = pair["proposed"], pair["baseline"]
        for key, (label, variant) in extra_runs(s, cfg).items():
            runs[key] = _run(variant, "proposed", label, solver, report)
    first = next(iter(configs.values()))
    setup = build(replace(first, observer=replace(first.observer, gains="paper")))
    cert = certify_observer_gains(setup.model, np.array(PAPER_L))
    certificate = {"certified": bool(cert.certified),
                   "max_eig_41": float(np.max(cert.certificate_max_eig))}
    claims = evaluate_claims(ReproductionRuns.from_mapping(runs), setup.model, certificate)
    result = Reproduction(runs, claims, None)
    if out_dir is not None:
        result.out_dir = write_reproduction(result, Path(out_dir), figures, force=force,
                                            full_rate=full_rate)
    return result


def paper_box(cfg: ScenarioConfig) -> ScenarioConfig:
    """``cfg`` with the paper's design box +-0.58 (the reproduction keeps it; the other
    commands compute the box from the scenario, :mod:`camt_mpc.sim.design_box`). How long and
    how far the runs leave it is reported (claim S1-9, S2-6, the runs' warnings)."""
    return replace(cfg, observer=replace(cfg.observer, theta_bounds=THETA_BOX,
                                         theta_auto=False))


def without_aero_change(cfg: ScenarioConfig) -> ScenarioConfig:
    """``cfg`` with the road schedule cut to its first segment (no change at t = 1 s)."""
    return replace(cfg, name=f"{cfg.name}-no-aero", road=RoadSchedule(cfg.road.segments[:1]))


def extra_runs(scenario: str, cfg: ScenarioConfig) -> dict[str, tuple[str, ScenarioConfig]]:
    """The proposed-controller variants the claims need beside the pairs, by run name.

    Scenario 1: without the aerodynamic change (S1-3). Scenario 2: recomputed Theorem 2
    observer gains (S2-5) and the polytope box [0, 0.9] (S2-6).
    """
    if scenario == "1":
        return {"s1_proposed_no_aero": ("scenario1 proposed, no aero change",
                                        without_aero_change(cfg))}
    if scenario == "2":
        design = replace(cfg, observer=replace(cfg.observer, gains="design"))
        box = replace(cfg, observer=replace(cfg.observer, gains="design",
                                            theta_bounds=(0.0, 0.9)))
        return {"s2_proposed_design_L": ("scenario2 proposed, L=thm2", design),
                "s2_proposed_box09": ("scenario2 proposed, box[0,.9]", box)}
    return {}


@contextmanager
def staged(out: Path, force: bool = False, extra: dict | None = None) -> Iterator[Path]:
    """A staging folder next to ``out`` that replaces ``out`` as a whole if the block succeeds.

    See :func:`camt_mpc.outputs.output_folder`: a ``manifest.json`` is added, a previous
    camt-mpc result in ``out`` is replaced (never merged with), a folder holding other files is
    refused unless ``force``, and a failure leaves ``out`` as it was.
    """
    with output_folder(out, force=force, extra=extra) as stage:
        yield stage


def write_reproduction(rep: Reproduction, out: Path, figures: bool = True, force: bool = False,
                       full_rate: bool = False) -> Path:
    """Write all artefacts to a staging folder, then swap it in at ``out`` (see :func:`staged`)."""
    decimate = None if full_rate else "auto"
    with staged(out, force, extra={"runs": len(rep.runs)}) as stage:
        layout = {
            "s1_proposed": "scenario1/proposed", "s1_baseline": "scenario1/baseline",
            "s1_proposed_no_aero": "scenario1/proposed_no_aero",
            "s2_proposed": "scenario2/proposed", "s2_baseline": "scenario2/baseline",
            "s2_proposed_design_L": "scenario2/proposed_design_L",
            "s2_proposed_box09": "scenario2/proposed_box09",
        }
        for key, res in rep.runs.items():
            res.save(stage / layout[key], decimate=decimate)
        claims = {"claims": [c.to_dict() for c in rep.claims],
                  "passed": sum(c.passed for c in rep.claims), "total": len(rep.claims),
                  "versions": versions()}
        atomic_write_json(stage / "claims.json", claims)
        atomic_write_text(stage / "claims.txt", rep.claims_table() + "\n")
        if figures:
            from camt_mpc.plotting import figure5, figure6, figure7, save_figure

            (stage / "figures").mkdir(exist_ok=True)
            if "s1_proposed" in rep.runs:
                save_figure(figure5(rep.runs["s1_proposed"], rep.runs["s1_baseline"]),
                            stage / "figures", "fig5")
            if "s2_proposed" in rep.runs:
                save_figure(figure6(rep.runs["s2_proposed"], rep.runs["s2_baseline"]),
                            stage / "figures", "fig6")
                save_figure(figure7(rep.runs["s2_proposed"], rep.runs["s2_baseline"]),
                            stage / "figures", "fig7")
    return out


def simulate_file(path: str | Path, out_dir: str | Path | None, solver: str | None = None,
                  report: Reporter | None = terminal_progress, figures: bool = True,
                  kinds: Sequence[str] = ("proposed", "baseline"), force: bool = False,
                  full_rate: bool = False) -> dict[str, SimulationResult]:
    """Run the given controllers on a scenario (file or shipped name) and write the results.

    ``out_dir`` (``None``: do not write) is checked before any simulation and replaced as a
    whole at the end (:func:`staged`): ``OUT/<controller>/...``, ``OUT/comparison.{png,pdf}``
    (and ``OUT/cycle.{png,pdf}`` for a drive cycle), ``OUT/manifest.json``.
    """
    cfg = load_scenario(path)
    if out_dir is not None:
        check_output_dir(out_dir, force)
    pair = run_scenario_pair(cfg, solver, report, kinds)
    if out_dir is not None:
        decimate = None if full_rate else "auto"
        with staged(Path(out_dir), force, extra={"runs": len(pair)}) as stage:
            for kind, res in pair.items():
                res.save(stage / kind, decimate=decimate)
            if figures:
                from camt_mpc.plotting import comparison_figure, cycle_figure, save_figure

                results = list(pair.values())
                save_figure(comparison_figure(results, cfg.name), stage, "comparison")
                if cfg.reference.cycle is not None:
                    save_figure(cycle_figure(results, cfg.name), stage, "cycle")
                if cfg.driveline.lash_rad > 0:   # docs/driveline.md
                    from camt_mpc.plotting_driveline import lash_figure

                    save_figure(lash_figure(results, cfg.name), stage, "lash")
    return pair
