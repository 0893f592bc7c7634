"""Driveline loop cost: every element on (lash events, motor lag, sensor, network) vs the ideal
loop, in the same run, per controller, against the 1.5x target of issue 21 item 8; and the cost
per simulated second of a 0.5 s and a 5 s run with events.

The ideal run is ``tipin-can`` with its ``[driveline]`` table removed (the compiled loop of
``camt_mpc.sim.engine``), the driveline run is ``tipin-can`` as shipped (the event loop of
``camt_mpc.sim.driveline_engine``), each with its own controller instance (reset by every run).
The runs are interleaved repeat by repeat (ideal, driveline, 0.5 s, ..., then the next repeat),
so that a change of the machine's load hits all of them alike. Per run it takes the loop's wall
time ``info["wall_time_s"]`` and this thread's CPU time over the same span
``info["cpu_time_s"]`` (``time.thread_time``: what the run itself costs, without the time the
scheduler gave to other processes; the runs are single-threaded), and the controller's share
of both (its ``control`` calls timed by a wrapper), so "loop" is the run minus its controller
(the loop's own cost: kernel, measurement path, Python orchestration). For the online MPC the
controller's CPU time is split into its parts (wrappers around each alpha rung's
interior-point solve, tie-break, verification and radius bound; "python" is the rest of the
``control`` call: scaling, records, the retry logic) and its work is counted: interior-point
and tie-break iterations per sample (the load-independent measure), and the warm starts from an
older kept solution (``IPMSettings.warm_history``). ``--breakdown`` also times the compiled
kernel calls (a wrapper per call, about 0.3 us each, in both loops), splitting "loop" into
kernel and Python.

The minimum over the repeats is reported (the median is in the JSON) with the involuntary
context switches of the thread during the run (``getrusage(RUSAGE_THREAD).ru_nivcsw``: how
often the run was preempted, which wall time pays and CPU time does not) and the load average.
"lash/no lash" is the 5 s run against the same run without lash (the cost of the contact
events), "per sim s 5/0.5" the time per simulated second of the 5 s run over the 0.5 s run.
"target" is the whole-run CPU ratio against 1.5. Usage::

    python benchmarks/bench_driveline.py [--repeats 5] [--controllers lqr,proposed] [--json]
                                         [--breakdown]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import time
from dataclasses import replace
from typing import Any

from camt_mpc.serialize import versions
from camt_mpc.sim import driveline_engine, engine
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario
from camt_mpc.sim.driveline_config import DrivelineConfig

TARGET = 1.5
"""Issue 21 item 8: the driveline run costs at most this many times the ideal run."""

PARTS = ("ipm", "tie_break", "verify", "radius")
"""Timed parts of the online MPC's ``control`` call (per alpha rung, summed)."""

_KERNEL = {"s": 0.0}


class _Timed:
    """A controller with its ``control`` calls' wall and CPU time summed, and for the online
    MPC the CPU time of its parts (everything else is the wrapped controller's)."""

    def __init__(self, ctrl: Any) -> None:
        self._ctrl = ctrl
        self.wall_s = self.cpu_s = 0.0
        self.cpu_per_call: list[float] = []
        self.parts = dict.fromkeys(PARTS, 0.0)
        for att in _attempts(ctrl):
            for obj, name, part in ((att.solver, "solve", "ipm"),
                                    (att.centre, "solve", "tie_break"),
                                    (att.verifier, "check", "verify"),
                                    (att.radius, "bound", "radius")):
                if obj is not None:
                    setattr(obj, name, self._part(getattr(obj, name), part))

    def _part(self, fn, part: str):
        def timed(*args, **kw):
            c = time.thread_time()
            out = fn(*args, **kw)
            self.parts[part] += time.thread_time() - c
            return out
        return timed

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ctrl, name)

    def reset(self) -> None:
        self.wall_s = self.cpu_s = 0.0
        self.cpu_per_call = []
        self.parts = dict.fromkeys(PARTS, 0.0)
        self._ctrl.reset()

    def control(self, *args: Any) -> Any:
        w, c = time.perf_counter(), time.thread_time()
        u = self._ctrl.control(*args)
        self.cpu_per_call.append(time.thread_time() - c)
        self.cpu_s += self.cpu_per_call[-1]
        self.wall_s += time.perf_counter() - w
        return u

    def history_starts(self) -> int:
        return sum(getattr(a.solver, "n_history_starts", 0) for a in _attempts(self._ctrl))


def _attempts(ctrl: Any) -> list:
    """The alpha rungs of an online MPC, or of the one a wrapper holds (``proposed-delay``)."""
    inner = getattr(ctrl, "mpc", None)
    return list(getattr(ctrl, "_attempts", None) or getattr(inner, "_attempts", None) or [])


def _time_kernels() -> None:
    """Wrap the two loops' kernel calls with a CPU-time accumulator (``--breakdown``)."""
    def wrap(fn):
        def timed(*args):
            c = time.thread_time()
            fn(*args)
            _KERNEL["s"] += time.thread_time() - c
        return timed

    engine.run_interval = wrap(engine.run_interval)

    class _Kernel:
        def __init__(self, mod):
            self._mod = mod
            self.run_span = wrap(mod.run_span)

        def __getattr__(self, name):
            return getattr(self._mod, name)

    driveline_engine.dk = _Kernel(driveline_engine.dk)


def _short(cfg, t_end: float):
    """``cfg`` cut to ``t_end`` s, with the reference steps inside the run kept."""
    steps = tuple(s for s in cfg.reference.steps if s[0] < t_end - 1e-9)
    return replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end),
                   reference=replace(cfg.reference, steps=steps))


def _one(setup, ctrl: _Timed) -> dict[str, float]:
    cs0 = resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw
    _KERNEL["s"] = 0.0
    h0 = ctrl.history_starts()
    r = simulate(setup, ctrl)
    cs = resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw - cs0
    wall, cpu = r.info["wall_time_s"], r.info["cpu_time_s"]
    calls = ctrl.cpu_per_call
    n_s = max(len(calls), 1)
    n05 = max(1, len(calls) * 0.5 // setup.config.simulation.t_end_s)   # samples in 0.5 s
    ipm = [x.ipm_iterations_total for x in r.mpc_records]
    tb = [x.tie_break_iterations for x in r.mpc_records]
    work = [a + b for a, b in zip(ipm, tb, strict=True)]
    out = {"wall_s": wall, "cpu_s": cpu, "loop_wall_s": wall - ctrl.wall_s,
           "ipm_iterations_per_sample": sum(work) / max(len(work), 1),
           "ipm_only_iterations_per_sample": sum(ipm) / max(len(ipm), 1),
           "tie_break_iterations_per_sample": sum(tb) / max(len(tb), 1),
           "ipm_iterations_per_sample_first_0.5s": sum(work[:int(n05)]) / n05,
           "history_starts": ctrl.history_starts() - h0,
           "loop_cpu_s": cpu - ctrl.cpu_s, "ctrl_cpu_s": ctrl.cpu_s, "preemptions": cs,
           "kernel_cpu_s": _KERNEL["s"],
           "ctrl_cpu_ms_per_sample": 1e3 * ctrl.cpu_s / n_s,
           "ctrl_cpu_ms_per_sample_first_0.5s": 1e3 * sum(calls[:int(n05)]) / n05,
           "events": r.info.get("driveline", {}).get("n_events", 0)}
    for p in PARTS:
        out[f"{p}_cpu_s"] = ctrl.parts[p]
    out["python_ctrl_cpu_s"] = ctrl.cpu_s - sum(ctrl.parts.values())
    return out


_MIN_KEYS = ("wall_s", "cpu_s", "loop_wall_s", "loop_cpu_s")
_MEDIAN_KEYS = ("preemptions", "ctrl_cpu_ms_per_sample", "ctrl_cpu_ms_per_sample_first_0.5s",
                "ipm_iterations_per_sample", "ipm_iterations_per_sample_first_0.5s",
                "ipm_only_iterations_per_sample", "tie_break_iterations_per_sample",
                "history_starts", "ctrl_cpu_s", "kernel_cpu_s", "python_ctrl_cpu_s",
                *(f"{p}_cpu_s" for p in PARTS))


def _row(vals: list[dict[str, float]], t_end: float) -> dict[str, float]:
    out: dict[str, float] = {"t_end_s": t_end, "events": vals[0]["events"]}
    for key in _MIN_KEYS:
        out[key] = min(v[key] for v in vals)
        out[key.replace("_s", "_median_s")] = statistics.median(v[key] for v in vals)
    for key in _MEDIAN_KEYS:
        out[f"{key}_median"] = statistics.median(v[key] for v in vals)
    return out


def _ratios(row: dict[str, dict], pairs: list[tuple[dict, dict]]) -> dict[str, float]:
    d, i, d05, i05, nl = (row[k] for k in ("driveline", "ideal", "driveline_0.5s",
                                           "ideal_0.5s", "driveline_no_lash"))
    out = {}
    for t in ("wall", "cpu"):
        out[f"ratio_{t}"] = d[f"{t}_s"] / i[f"{t}_s"]
        out[f"ratio_loop_{t}"] = d[f"loop_{t}_s"] / i[f"loop_{t}_s"]
        out[f"per_sim_s_5s_over_0.5s_{t}"] = (d[f"{t}_s"] / d["t_end_s"]) / (
            d05[f"{t}_s"] / d05["t_end_s"])
        out[f"ideal_per_sim_s_5s_over_0.5s_{t}"] = (i[f"{t}_s"] / i["t_end_s"]) / (
            i05[f"{t}_s"] / i05["t_end_s"])
        out[f"ratio_lash_events_{t}"] = d[f"{t}_s"] / nl[f"{t}_s"]
    # the ratio of each repeat's pair (driveline, ideal run right before it): its spread
    rep = sorted(dv["cpu_s"] / iv["cpu_s"] for dv, iv in pairs)
    out["ratio_cpu_per_repeat"] = rep
    out["ratio_cpu_median_of_repeats"] = statistics.median(rep)
    out["target"] = TARGET
    out["meets_target"] = bool(out["ratio_cpu"] <= TARGET)
    for key in ("ctrl_cpu_s", "kernel_cpu_s", "python_ctrl_cpu_s",
                *(f"{p}_cpu_s" for p in PARTS)):
        iv = i[f"{key}_median"]
        out[f"ratio_{key}"] = d[f"{key}_median"] / iv if iv > 0 else float("nan")
    return out


def _setups(full):
    ideal = replace(full, driveline=DrivelineConfig())
    return {"ideal": build(ideal), "driveline": build(full),
            "driveline_0.5s": build(_short(full, 0.5)),
            "ideal_0.5s": build(_short(ideal, 0.5)),
            "driveline_no_lash": build(replace(full, driveline=replace(full.driveline,
                                                                       lash_rad=0.0)))}


def main() -> None:
    """Run the benchmark and print a table (or one JSON object)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--controllers", default="lqr,proposed")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--breakdown", action="store_true",
                    help="also time the compiled kernel calls (a wrapper per call)")
    args = ap.parse_args()
    if args.breakdown:
        _time_kernels()
    full = load_scenario("tipin-can")
    out: dict = {"repeats": args.repeats, "versions": versions(True), "controllers": {},
                 "breakdown": args.breakdown, "load_average_start": os.getloadavg()[0],
                 "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime())}
    for kind in args.controllers.split(","):
        setups = _setups(full)
        ctrls = {k: _Timed(s.make_controller(kind, None)) for k, s in setups.items()}
        for k, s in setups.items():          # warm up: numba cache load, solver setup
            simulate(replace(s, config=_short(s.config, 0.05)), ctrls[k])
        res: dict[str, list] = {k: [] for k in setups}
        for _ in range(args.repeats):
            for name, s in setups.items():
                res[name].append(_one(s, ctrls[name]))
        row = {name: _row(vals, setups[name].config.simulation.t_end_s)
               for name, vals in res.items()}
        row.update(_ratios(row, list(zip(res["driveline"], res["ideal"], strict=True))))
        out["controllers"][kind] = row
    out["load_average_end"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(out, indent=1))
        return
    _print(out)


def _print(out: dict) -> None:
    print("time = minimum over the repeats; 'wall | cpu' = wall time | this thread's CPU time")
    print(f"{'controller':10s} {'ideal s':>13s} {'driveline s':>13s} {'ratio':>11s} "
          f"{'target':>7s} {'loop ratio':>11s} {'events':>6s} {'lash/no lash':>12s} "
          f"{'per sim s 5/0.5':>15s} {'(ideal)':>11s} {'preempt 5s/0.5s':>15s}")
    for kind, r in out["controllers"].items():
        d, i = r["driveline"], r["ideal"]
        ok = "pass" if r["meets_target"] else "FAIL"
        print(f"{kind:10s} {i['wall_s']:6.3f}|{i['cpu_s']:6.3f} "
              f"{d['wall_s']:6.3f}|{d['cpu_s']:6.3f} "
              f"{r['ratio_wall']:5.2f}|{r['ratio_cpu']:5.2f} {ok:>7s} "
              f"{r['ratio_loop_wall']:5.2f}|{r['ratio_loop_cpu']:5.2f} {d['events']:6d} "
              f"{r['ratio_lash_events_wall']:6.2f}|{r['ratio_lash_events_cpu']:5.2f} "
              f"{r['per_sim_s_5s_over_0.5s_wall']:9.2f}|{r['per_sim_s_5s_over_0.5s_cpu']:5.2f} "
              f"{r['ideal_per_sim_s_5s_over_0.5s_wall']:5.2f}|"
              f"{r['ideal_per_sim_s_5s_over_0.5s_cpu']:5.2f} "
              f"{d['preemptions_median']:9.0f}/{r['driveline_0.5s']['preemptions_median']:.0f}")
    print("\nwhere the CPU time goes (medians over the repeats, s; ratio driveline / ideal):")
    cols = ("loop_cpu_s", "kernel_cpu_s", "ctrl_cpu_s", *(f"{p}_cpu_s" for p in PARTS),
            "python_ctrl_cpu_s")
    print(f"{'controller':10s} {'run':6s} " + " ".join(f"{c[:-6]:>10s}" for c in cols)
          + f" {'it/sample':>10s} {'(ipm+tb)':>9s} {'hist':>5s}")
    for kind, r in out["controllers"].items():
        for name in ("ideal", "driveline"):
            v = r[name]
            vals = [v.get(f"{c.replace('_s', '_median_s')}", v.get(f"{c}_median"))
                    for c in cols]
            print(f"{kind:10s} {name[:6]:6s} " + " ".join(f"{x:10.4f}" for x in vals)
                  + f" {v['ipm_iterations_per_sample_median']:10.2f} "
                  f"{v['ipm_only_iterations_per_sample_median']:4.2f}+"
                  f"{v['tie_break_iterations_per_sample_median']:4.2f} "
                  f"{v['history_starts_median']:5.0f}")
        print(f"{kind:10s} ratio  " + " ".join(
            f"{r.get('ratio_' + c, r['ratio_loop_cpu'] if c == 'loop_cpu_s' else 0):10.2f}"
            for c in cols))
        print(f"{kind:10s} whole-run CPU ratio per repeat: "
              + ", ".join(f"{x:.2f}" for x in r["ratio_cpu_per_repeat"]))
    print(f"load average (1 min) at start / end: {out['load_average_start']:.2f} / "
          f"{out['load_average_end']:.2f}  ({out['date_utc']} UTC)")


if __name__ == "__main__":
    main()
