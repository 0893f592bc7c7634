"""The tie-break's Newton starts replayed offline on the calls of a closed loop (issue 24).

Records every :meth:`AnalyticCentre.solve` call of a ``proposed`` closed loop (its data, the
minimum-gamma point, the previous centre / hint / home), replays the warm start (the previous
centre) and the blend start of each call to convergence (at most ``MAX_NEWTON`` steps, no early
stop) with a per-step trace (phase, Newton decrement, step length), and counts the Newton steps
per call that start policies would have taken (a start's steps do not depend on what ran before
it in the sample, and the next sample's warm start is the same centre to the Newton tolerance):

* ``old``: the warm start capped at 8 steps, then the blend, then the minimum-gamma point (the
  policy before issue 24's stops);
* ``current``: the warm start with the stops of :mod:`camt_mpc.online.tiebreak` (cap
  ``WARM_NEWTON``, ``WARM_MIN_STEP``, ``WARM_INFEASIBLE``, ``WARM_DECREMENT_RATIO``), the blend
  with ``BLEND_INFEASIBLE``, then the minimum-gamma point;
* ``skip``: the blend alone whenever the warm start is infeasible (not taken: it loses steps on
  samples where the infeasible warm start converges quickly).

Prints per policy the mean steps per call, the mean over the tail (the calls at or above the
95th percentile of the ``old`` policy's counts: the transients), the max, and how many calls
take more steps than with ``old``. ``current`` must equal the recorded counts of the loop
(checked). Usage::

    python benchmarks/tiebreak_starts.py scenario2 [--t-end T] [--vehicle m_v=1500,J_w=6]
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np

import camt_mpc.online.tiebreak as tb
from camt_mpc.sim.closed_loop import build, simulate
from camt_mpc.sim.config import load_scenario


def record(name: str, t_end: float | None, vehicle: str = ""):
    """Run ``proposed`` and return its centres by alpha and the logged solve calls."""
    calls = []
    orig = tb.AnalyticCentre.solve

    def solve(self, xs, Fs_prev, z_star, hint=None):
        warm = next((w for w in (self._prev, hint, self.home) if w is not None), None)
        rec = {"ac": self, "xs": np.array(xs), "Fs": np.array(Fs_prev),
               "z_star": np.array(z_star), "warm": None if warm is None else np.array(warm)}
        sol = orig(self, xs, Fs_prev, z_star, hint)
        rec["iters"] = int(sol.iterations)
        calls.append(rec)
        return sol

    cfg = load_scenario(name)
    if vehicle:
        kw = {k: float(v) for k, v in (p.split("=") for p in vehicle.split(","))}
        cfg = replace(cfg, vehicle=replace(cfg.vehicle, **kw))
    if t_end is not None:
        cfg = replace(cfg, simulation=replace(cfg.simulation, t_end_s=t_end))
    setup = build(cfg)
    tb.AnalyticCentre.solve = solve
    try:
        ctrl = setup.make_controller("proposed")
        calls.clear()                   # the warm-up calls of the rungs
        simulate(setup, ctrl)
    finally:
        tb.AnalyticCentre.solve = orig
    return calls


def kernel_workspace(ac) -> tuple:
    """The structure of an ``AnalyticCentre`` and the work arrays of ``_centre_kernel``, for a
    replay of the kernel step by step: ``(N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, S,
    dS, Wall, Mall, Uall, P, Ft, Hb, A, L, R, T1, H, LH, a, dz)``."""
    N = ac._N
    bsz, o2, kptr, kvar = ac._bsz, ac._o2, ac._kptr, ac._kvar
    eptr, er, ec, ev, dense = ac._eptr, ac._er, ac._ec, ac._ev, ac._dense
    smax, T2n, kmax = int(max(bsz)), int(o2[len(bsz)]), int(max(np.diff(kptr)))
    S, dS, Wall, Mall, Uall = (np.empty(T2n) for _ in range(5))
    P, Ft, Hb = np.empty(kmax * smax * smax), np.empty(kmax * smax * smax), np.empty(kmax * kmax)
    A, L, R, T1 = (np.empty((smax, smax)) for _ in range(4))
    H, LH, a, dz = np.empty((N, N)), np.empty((N, N)), np.empty(N), np.empty(N)
    return (N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, S, dS, Wall, Mall, Uall, P, Ft, Hb,
            A, L, R, T1, H, LH, a, dz)


def trace(ac, H0, z0):
    """Replay of ``_centre_kernel`` without early stops: (converged, steps, [(feasible, lam,
    t)])."""
    (N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, S, dS, Wall, Mall, Uall, P, Ft, Hb, A, L,
     R, T1, H, LH, a, dz) = kernel_workspace(ac)
    z = np.array(z0, dtype=float)
    feas = tb._initial_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A, T1, L)
    out = []
    for it in range(tb.MAX_NEWTON):
        if not tb._inverse_slacks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, feas, Wall,
                                  Mall, Uall, A, L, R, T1):
            return False, it, out
        tb._newton_system(N, bsz, o2, kptr, kvar, eptr, er, ec, ev, dense, Wall, Mall, Uall, P,
                          Ft, Hb, H, a)
        ok = tb.chol(H, LH, N)
        if not ok and not feas:
            H[np.diag_indices(N)] += tb.INFEASIBLE_DAMPING * np.diag(H)
            ok = tb.chol(H, LH, N)
        if not ok:
            return False, it, out
        dz[:] = a
        tb.cholsolve(LH, dz, N)
        lam = math.sqrt(max(float(a @ dz), 0.0))
        if feas and lam <= ac.newton_tol:
            out.append((feas, lam, 0.0))
            return True, it + 1, out
        tb._slack_step(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, dz, S, dS, A)
        bound = (lam / (1.0 - lam)) ** 2 if lam < 1.0 else np.inf
        if feas and bound <= ac.newton_tol and tb._slacks_pd(S, dS, 1.0, o2, bsz, A, L):
            out.append((feas, lam, 1.0))
            return True, it + 1, out
        t = 1.0 / (1.0 + lam) if feas and lam > 0.25 else 1.0
        for _ in range(60):
            if tb._slacks_pd(S, dS, t, o2, bsz, A, L):
                break
            t *= 0.5
        else:
            return False, it, out
        out.append((feas, lam, t))
        z += t * dz
        if feas or t == 1.0:
            feas = True
            tb._set_slacks_to_blocks(H0, bsz, o2, kptr, kvar, eptr, er, ec, ev, z, S, A)
        else:
            S += t * dS
    return False, tb.MAX_NEWTON, out


def warm_steps(res, cap, min_step, max_infeasible, ratio):
    """Steps the warm start takes under the stops, and whether it converged."""
    conv, steps, tr = res
    lam_prev = math.inf
    for j, (feas, lam, t) in enumerate(tr[:cap]):
        if conv and steps == j + 1:
            break
        if feas and lam > 0.25 and lam > ratio * lam_prev:
            return j + 1, False
        lam_prev = lam if feas else math.inf
        if not feas and t < min_step:
            return j + 1, False
        if not feas and t < 1.0 and 0 <= max_infeasible <= j + 1:
            return j + 1, False
    return (steps, True) if conv and steps <= cap else (min(steps, cap), False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--vehicle", default="", help="vehicle overrides, e.g. k_f=4500,c_f=60")
    a = ap.parse_args()
    calls = record(a.scenario, a.t_end, a.vehicle)
    rec = np.array([c["iters"] for c in calls])
    policies = {"old": (8, 0.0, -1, math.inf),
                "current": (tb.WARM_NEWTON, tb.WARM_MIN_STEP, tb.WARM_INFEASIBLE,
                            tb.WARM_DECREMENT_RATIO)}
    counts = {k: [] for k in (*policies, "skip")}
    for c in calls:
        if c["warm"] is None:
            for v in counts.values():
                v.append(c["iters"])
            continue
        ac, zs = c["ac"], c["z_star"]
        H0 = ac._h0(c["xs"], c["Fs"], (1.0 + ac.rel_gap) * zs[-2])
        warm = trace(ac, H0, c["warm"])
        btr = trace(ac, H0, tb.BLEND * c["warm"] + (1.0 - tb.BLEND) * zs)
        s, ok = warm_steps(btr, tb.MAX_NEWTON, 0.0, tb.BLEND_INFEASIBLE, math.inf)
        star = trace(ac, H0, zs) if not (btr[0] and ok) else (True, 0, [])
        st = star[1] if star[0] else np.nan     # the minimum-gamma start, when needed
        blend = {"old": btr[1] if btr[0] else btr[1] + st, "current": s if ok else s + st}
        for k, p in policies.items():
            s, ok = warm_steps(warm, *p)
            counts[k].append(s if ok else s + blend[k])
        counts["skip"].append(blend["old"] if warm[2] and not warm[2][0][0]
                              else counts["old"][-1])
    old = np.asarray(counts["old"], dtype=float)
    tail = old >= np.nanquantile(old, 0.95)
    print(f"{a.scenario}: {len(calls)} calls, recorded {rec.mean():.3f} steps per call, "
          f"max {rec.max()}; tail: the {int(tail.sum())} calls at or above the 95th "
          f"percentile of the old policy's counts")
    for k, v in counts.items():
        v = np.asarray(v, dtype=float)
        print(f"  {k:8s} mean {np.nanmean(v):.3f}  tail {np.nanmean(v[tail]):.2f}  "
              f"max {np.nanmax(v):.0f}  calls above old {int(np.sum(v > counts['old']))} "
              f"(+{np.nansum(np.maximum(v - np.asarray(counts['old']), 0)):.0f} steps)")
    same = np.array_equal(np.asarray(counts["current"]), rec)
    print(f"  current == recorded: {same}")


if __name__ == "__main__":
    main()
