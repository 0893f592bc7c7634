"""Starting points of the interior-point method in transients, on recorded problems.

The tail of the exported controller's time per sample is the interior-point iterations of a
transient (a reference step, the first samples of a run): the warm start is far from the new
optimum while the state moves fast (docs/deploy.md, "What the tail is"). This benchmark records
the online problems of ``proposed`` on shipped scenarios (``bench_export.recorded_run``) and
replays them through the numba controller (``LPVMPCController._solve``: the alpha ladder, the
IPM, the tie-break) once per candidate start, and reports the interior-point iterations per
sample (all rungs, ``ipm_iterations_total``): mean, p99, max, the mean over the tail (the
samples at or above the default's p99 and, separately, its p90) and over scenario 2's
transient windows (k = 0-20, the start-up, and k = 199-229, the reference step) and its slow
drift after them (k = 66-134, 275-348), with the cold repetitions and fallback samples.
Candidates (docs/solver.md section 2, "Warm starts in transients"):

* ``default``: the shipped policy (``IPMSettings`` defaults); ``cold``: no warm start;
* ``jump=W``: the blend after a data jump ``warm_weight_jump = W`` (default 0.9);
* ``jump_rel=R``: the jump threshold ``warm_jump_rel = R`` (default 0.045);
* ``std=W``: the standard blend after a slow solve ``warm_weight = W`` (default 0.9999);
* ``light_max=N``: the light blend after solves of up to N iterations (default 6);
* ``transient``: the jump blend also for changes >= 0.005 after a slow solve, and the light
  blend after a re-centred (jump or transient) solve of at most 10 iterations;
* ``hist-any``: the nearest kept solution with any iteration count and ratio 0.9;
* ``secant``: the secant extrapolation ``p1 + beta (p1 - p0)`` of the last two solutions (beta
  the projection of the data change on the previous one, at most 1.5, halved until the blend
  is interior), with the kind's blend;
* ``rescaled``: the previous solution scaled by the ratio of its gamma to the one before, the
  slack recomputed for the new data (gamma moves by about 10 % per sample in the windows);
* ``tangent=W``: one tangential predictor step at the previous solution (the NT-scaled KKT
  system of the new data, dz = -W^-1 ds W^-1, solved in numpy), halved until its blend W with
  the cold point is interior;
* ``mid``: the first iterate of the previous solve with pres, dres and relgap <= 1e-2 (a
  well-centred point near the old optimum, Gondzio's warm-start idea; x from its slack by
  least squares), blend 0.9999, for the jump and standard starts; ``mid-std``: the same for
  the standard starts only (after a slow solve without a jump), with the light blend;
  ``mid-std-x``: the same with the iterate's own x / tau (what a kernel that keeps the
  iterate would store);
* ``expon2`` / ``step0.99``: the centring exponent 2 / the step fraction 0.99 in warm solves
  after a jump or a slow solve.

Usage::

    python benchmarks/warm_start_transients.py [--scenarios scenario2,scenario1] \
        [--udds-seconds 60] [--only default,jump=0.8] [--json] [--trace K0:K1]

``--trace K0:K1`` prints the default's warm starts of samples K0..K1-1 instead (rung, kind,
relative data change, the previous solve's and this solve's iterations, the sample's minimum
gamma).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_export import recorded_run  # noqa: E402  (the recorded problems of bench_export)

from camt_mpc.online.solvers.ipm import solver as ipm_solver  # noqa: E402
from camt_mpc.online.solvers.ipm.kernel import ipm_kernel  # noqa: E402
from camt_mpc.serialize import versions  # noqa: E402
from camt_mpc.settings import DEFAULT_TOLERANCES as D  # noqa: E402

IPS = ipm_solver.InteriorPointSolver
_RUN = IPS._run
_HOOK: dict = {}


def _hooked_run(self, H0, warm, deadline, expon=None):
    hook = _HOOK.get("start")
    if hook is None or not warm or expon is not None:
        return _RUN(self, H0, warm, deadline, expon)
    start = self.warm_start_for(H0)
    omega, kind = self.warm_weight_for(H0, start)
    self.n_warm_starts[kind] += 1
    self.n_history_starts += start is not self._prev
    xp, Sp, Zp, omega, cfg = hook(self, H0, start, omega, kind)
    self._omega = omega
    out = _kernel(self, H0, omega, xp, Sp, Zp, deadline, cfg)
    if _HOOK.get("trace") is not None:
        d = float(np.linalg.norm(H0 - start[3])) / max(1.0, float(np.linalg.norm(H0)))
        _HOOK["trace"].append((_HOOK["k"], id(self), kind, d, int(start[4]), int(out[2])))
    return out


IPS._run = _hooked_run


def _kernel(self, H0, omega, xp, Sp, Zp, deadline, cfg=None, out=None):
    cfg = self._cfg._replace(max_iter=min(self._cfg.max_iter, int(self.tol.ipm.warm_max_iter))) \
        if cfg is None else cfg
    w, x, S, Z, info = out or (self._work, self._xs_out, self._S_out, self._Z_out, self._info)
    return ipm_kernel(self._st_fields, tuple(cfg), H0, omega, xp, Sp, Zp, float(deadline),
                      w, x, S, Z, info)


def _tol(**kw):
    return replace(D, ipm=replace(D.ipm, **kw))


def _parts(self):
    st = self._st
    return [(int(o), int(s)) for o, s in zip(np.asarray(st.o2), np.asarray(st.bsz), strict=False)]


def _interior(v, parts) -> bool:
    for o, s in parts:
        try:
            B = v[o:o + s * s].reshape(s, s)
            np.linalg.cholesky(0.5 * (B + B.T))
        except np.linalg.LinAlgError:
            return False
    return True


def _blend_ok(self, S, Z, omega) -> bool:
    p = _parts(self)
    return (_interior(omega * S + (1 - omega) * self._S0c, p)
            and _interior(omega * Z + (1 - omega) * self._Z0, p))


def _G(self):
    if getattr(self, "_bench_G", None) is None:
        prob = self.prob
        _, Fi = prob.lmi_form(np.zeros(prob.n), np.zeros((prob.m, prob.n)))
        self._bench_G = np.array([np.concatenate([(0.5 * (F[i] + F[i].T)).ravel() for F in Fi])
                                  for i in range(prob.n_vars)]).T
    return self._bench_G


# --------------------------------------------------------------------------- candidate starts
def _transient(self, H0, start, omega, kind):
    """The jump blend for changes >= 0.005 after a slow solve; light after a re-centred one."""
    ipm = self.tol.ipm
    kinds = self.__dict__.setdefault("_bench_kinds", {})
    H1, it1 = start[3:5]
    d = float(np.linalg.norm(H0 - H1)) / max(1.0, float(np.linalg.norm(H0)))
    if kind == "standard":
        if d >= 0.005:
            omega, kind = ipm.warm_weight_jump, "transient"
        elif kinds.get(id(H1), ("",))[0] in ("jump", "transient") and it1 <= 10:
            omega = ipm.warm_weight_light
    kinds[id(H0)] = (kind, H0)
    return start[0], start[1], start[2], omega, None


def _secant(self, H0, start, omega, kind):
    h = self._history
    if kind == "light" or start is not self._prev or len(h) < 2:
        return start[0], start[1], start[2], omega, None
    (x1, S1, Z1, H1), (x0, S0, Z0, Hm) = h[-1][:4], h[-2][:4]
    dH = H1 - Hm
    nd = float(dH @ dH)
    beta = min(max(float((H0 - H1) @ dH) / nd if nd > 0 else 0.0, 0.0), 1.5)
    while beta > 1e-3:
        Se, Ze = S1 + beta * (S1 - S0), Z1 + beta * (Z1 - Z0)
        if _blend_ok(self, Se, Ze, omega):
            return x1 + beta * (x1 - x0), Se, Ze, omega, None
        beta *= 0.5
    return start[0], start[1], start[2], omega, None


def _rescaled(self, H0, start, omega, kind):
    """The previous solution times the ratio r of its gamma to the one before (gamma = c'x, at
    most a factor 2 either way), its slack recomputed for the new data, z / r."""
    h = self._history
    if kind == "light" or start is not self._prev or len(h) < 2:
        return start[0], start[1], start[2], omega, None
    (x1, _S1, Z1), x0 = h[-1][:3], h[-2][0]
    g1, g0 = float(self._c @ x1), float(self._c @ x0)
    if g1 > 0.0 and g0 > 0.0:
        r = min(max(g1 / g0, 0.5), 2.0)
        xp, Zp = r * x1, Z1 / r
        Sp = H0 + _G(self) @ xp
        if _blend_ok(self, Sp, Zp, omega):
            return xp, Sp, Zp, omega, None
    return start[0], start[1], start[2], omega, None


def _cold(self, H0, start, omega, kind):
    """No warm start (the cold start of the data, the cold iteration limit)."""
    return self._zero_x, self._zero_S, self._zero_S, 0.0, self._cfg


def _psd_sqrt(A):
    w, V = np.linalg.eigh(0.5 * (A + A.T))
    w = np.maximum(w, 1e-300)
    return (V * np.sqrt(w)) @ V.T, (V / np.sqrt(w)) @ V.T


def _tangent_of(weight):
    def hook(self, H0, start, omega, kind):
        if kind == "light":
            return start[0], start[1], start[2], omega, None
        x1, S1, Z1, H1 = start[:4]
        parts, G = _parts(self), _G(self)
        Winv = []
        for o, s in parts:       # NT point W Z W = S, per block
            Sh, _ = _psd_sqrt(S1[o:o + s * s].reshape(s, s))
            _, Mhi = _psd_sqrt(Sh @ Z1[o:o + s * s].reshape(s, s) @ Sh)
            W = Sh @ Mhi @ Sh
            Winv.append(np.linalg.inv(0.5 * (W + W.T)))

        def hw(v):
            out = np.zeros_like(v)
            for (o, s), Wi in zip(parts, Winv, strict=True):
                out[o:o + s * s] = (Wi @ v[o:o + s * s].reshape(s, s) @ Wi).ravel()
            return out
        dH = H0 - H1
        HG = np.column_stack([hw(G[:, i]) for i in range(G.shape[1])])
        dx = np.linalg.solve(G.T @ HG, -G.T @ hw(dH))
        dS = dH + G @ dx
        dZ = -hw(dS)
        a = 1.0
        while a > 1e-3:
            if _blend_ok(self, S1 + a * dS, Z1 + a * dZ, weight):
                return x1 + a * dx, S1 + a * dS, Z1 + a * dZ, weight, None
            a *= 0.5
        return x1, S1, Z1, omega, None
    return hook


def _mid_of(kinds: tuple, weight: float, iterate_x: bool = False):
    """Start the warm solves of the ``kinds`` from the kept mid-path iterate of the previous
    solve, blend ``weight`` (the iterate is found by re-running that solve with shorter
    iteration limits: a benchmark stand-in for keeping it in the kernel)."""
    def hook(self, H0, start, omega, kind):
        mid = getattr(self, "_bench_mid", None)
        xp, Sp, Zp = start[:3]
        if kind in kinds and start is self._prev and mid is not None and mid[3] is start[3]:
            xp, Sp, Zp, omega = mid[0], mid[1], mid[2], weight
        self._bench_pending = (H0, omega, xp, Sp, Zp)
        return xp, Sp, Zp, omega, None
    hook.keeps_mid = True
    hook.iterate_x = iterate_x
    return hook


def _after_mid(self, code, iters):
    H0, omega, xp, Sp, Zp = self._bench_pending
    self._bench_mid = None
    if code not in (0, 10):
        return
    if getattr(self, "_bench_out", None) is None:
        self._bench_out = (np.empty_like(self._work), np.zeros_like(self._xs_out),
                           np.zeros_like(self._S_out), np.zeros_like(self._Z_out), np.zeros(9))
    out = self._bench_out
    for mi in range(int(iters)):
        _kernel(self, H0, omega, xp, Sp, Zp, -1.0, self._cfg._replace(max_iter=mi), out)
        if max(out[4][0], out[4][1], out[4][3]) <= 1e-2:
            if getattr(_HOOK.get("start"), "iterate_x", False):    # the iterate's x / tau
                x = out[0][_x_offset(self._st):][:self._st.N] / out[4][5]
            else:
                x = np.linalg.lstsq(_G(self), out[2] - H0, rcond=None)[0]
            self._bench_mid = (x, out[2].copy(), out[3].copy(), H0)
            return


def _x_offset(st) -> int:
    """Where the iterate x lies in the kernel's work buffer (``structure.workspace``)."""
    ss = st.smax * st.smax
    return (10 * st.T2n + st.n1 + 2 * st.nft + 14 * ss + 5 * st.smax + st.kmax + ss
            + st.kmax * st.kmax + 2 * st.N * st.N)


def _cfg_of(**over):
    def hook(self, H0, start, omega, kind):
        c = self._cfg._replace(max_iter=min(self._cfg.max_iter, int(self.tol.ipm.warm_max_iter)))
        if kind != "light":
            c = c._replace(**over)
        return start[0], start[1], start[2], omega, c
    return hook


def candidates() -> dict:
    """name -> (Tolerances, start hook or None)."""
    c = {"default": (D, None), "cold": (D, _cold)}
    for w in (0.5, 0.8, 0.95, 0.99):
        c[f"jump={w}"] = (_tol(warm_weight_jump=w), None)
    for r in (0.02, 0.1):
        c[f"jump_rel={r}"] = (_tol(warm_jump_rel=r), None)
    for w in (0.9, 0.999):
        c[f"std={w}"] = (_tol(warm_weight=w), None)
    for n in (10, 50):
        c[f"light_max={n}"] = (_tol(warm_light_max_iter=n), None)
    c["transient"] = (D, _transient)
    c["hist-any"] = (_tol(warm_history_max_iter=50, warm_history_ratio=0.9), None)
    c["secant"] = (D, _secant)
    c["rescaled"] = (D, _rescaled)
    c["tangent=0.9"] = (D, _tangent_of(0.9))
    c["tangent=0.99"] = (D, _tangent_of(0.99))
    c["mid"] = (D, _mid_of(("jump", "standard"), 0.9999))
    c["mid-std"] = (D, _mid_of(("standard",), D.ipm.warm_weight_light))
    c["mid-std-x"] = (D, _mid_of(("standard",), D.ipm.warm_weight_light, True))
    c["expon2"] = (D, _cfg_of(expon=2))
    c["step0.99"] = (D, _cfg_of(step=0.99))
    return c


def _keep(self, H0, start, omega, kind):
    return start[0], start[1], start[2], omega, None


def replay(setup, log, tol, hook, trace: list | None = None) -> dict:
    """IPM iterations per sample of the recorded problems with a candidate start (``trace``:
    a list that receives (k, solver id, kind, data change, previous iterations, iterations)
    per warm solve)."""
    ctrl = setup.make_controller("proposed", "ipm", tol=tol)
    ctrl.reset()
    _HOOK["start"] = hook if hook is not None or trace is None else _keep
    _HOOK["trace"] = trace
    z1 = np.zeros(1)
    its, fb, gam = [], 0, []
    try:
        for k, (xs, Fp) in enumerate(log):
            if getattr(hook, "keeps_mid", False):
                for a in ctrl._attempts:
                    a.solver._bench_pending = None
            _HOOK["k"] = k
            ctrl._solve(k, 0.0, xs.copy(), Fp.copy(), z1, z1)
            r = ctrl.records[-1]
            its.append(r.ipm_iterations_total)
            gam.append(r.gamma_min)
            fb += r.branch == "fallback"
    finally:
        _HOOK["start"] = _HOOK["trace"] = None
    if trace is not None:
        rung = {id(a.solver): i for i, a in enumerate(ctrl._attempts)}
        trace[:] = [(k, rung[s], *rest) for k, s, *rest in trace]
    return {"its": np.array(its), "gamma": np.array(gam), "fallback": fb,
            "cold_retries": sum(a.solver.n_cold_retries for a in ctrl._attempts)}


def _mid_wrap():
    """Record the mid-path iterate after every warm solve of the ``mid`` candidate."""
    run = IPS._run

    def wrapped(self, H0, warm, deadline, expon=None):
        out = run(self, H0, warm, deadline, expon)
        if getattr(_HOOK.get("start"), "keeps_mid", False) and warm and expon is None \
                and getattr(self, "_bench_pending", None) is not None:
            saved = (out[1].copy(), out[4].copy(), out[5].copy(), out[3].copy())
            _after_mid(self, int(out[0]), int(out[2]))
            self._xs_out[:], self._S_out[:], self._Z_out[:], self._info[:] = saved
            self._bench_pending = None
        return out
    IPS._run = wrapped


_mid_wrap()


def row(name: str, res: dict, base: np.ndarray) -> dict:
    its = res["its"]
    sets = {"p99 set": base >= np.percentile(base, 99), "p90 set": base >= np.percentile(base, 90)}
    if name == "scenario2":
        w = np.zeros(its.size, bool)
        w[0:21] = True
        w[199:230] = True
        sets["windows"] = w
        d = np.zeros(its.size, bool)
        d[66:135] = True
        d[275:349] = True
        sets["drift"] = d
    out = {"mean": float(its.mean()), "p99": float(np.percentile(its, 99)),
           "max": int(its.max()), "fallback": res["fallback"],
           "cold_retries": res["cold_retries"]}
    for k, m in sets.items():
        out[k] = float(its[m].mean())
        out[k + " n"] = int(m.sum())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="scenario2,scenario1")
    ap.add_argument("--udds-seconds", type=float, default=60.0)
    ap.add_argument("--only", default="", help="comma-separated candidate names")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--trace", default="", metavar="K0:K1",
                    help="print the default's warm starts of samples K0..K1-1 and stop")
    args = ap.parse_args()
    if args.trace:
        k0, k1 = (int(v) for v in args.trace.split(":"))
        for name in args.scenarios.split(","):
            setup, ctrl = recorded_run(name, args.udds_seconds)
            trace: list = []
            gam = replay(setup, list(ctrl.problem_log), D, None, trace)["gamma"]
            print("scenario k rung kind data_change prev_iterations iterations gamma_min")
            for k, rung, kind, d, it0, it in trace:
                if k0 <= k < k1:
                    print(f"{name} {k} {rung} {kind} {d:.4f} {it0} {it} {gam[k]:.6g}")
        return
    cands = candidates()
    if args.only:
        cands = {k: cands[k] for k in args.only.split(",")}
        cands.setdefault("default", (D, None))
        cands = {"default": cands.pop("default"), **cands}
    out: dict = {"versions": versions(True), "scenarios": {}}
    for name in args.scenarios.split(","):
        setup, ctrl = recorded_run(name, args.udds_seconds)
        log = list(ctrl.problem_log)
        rows = {}
        base = None
        for cname, (tol, hook) in cands.items():
            res = replay(setup, log, tol, hook)
            base = res["its"] if base is None else base
            rows[cname] = row(name, res, base)
            if not args.json:
                r = rows[cname]
                tail = " ".join(f"{k} {r[k]:.2f} ({100 * (r[k] / rows['default'][k] - 1):+.0f} %)"
                                for k in ("p99 set", "p90 set", "windows", "drift") if k in r)
                print(f"{name:10s} {cname:14s} mean {r['mean']:.3f} p99 {r['p99']:.1f} "
                      f"max {r['max']:3d} {tail} cold {r['cold_retries']} fb {r['fallback']}",
                      flush=True)
        out["scenarios"][name] = {"samples": len(log), "candidates": rows}
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
