"""Compare the claim verdicts of two ``camt-mpc reproduce`` runs (their ``claims.json``).

Used to check that the verdicts do not depend on the BLAS kernel or the CPU (issue 18)::

    camt-mpc reproduce --no-figures --out /tmp/rep-own
    OPENBLAS_CORETYPE=Haswell NUMBA_CPU_NAME=haswell camt-mpc reproduce --no-figures \\
        --out /tmp/rep-haswell
    python benchmarks/compare_claims.py /tmp/rep-own /tmp/rep-haswell

Prints one line per claim (verdict in A and B) and, per claim, the largest relative difference
of its measured numbers (information: rounding moves them; the verdicts must not move). Exit
code 1 when a verdict differs or a claim is in one run only.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any


def load(path: str | Path) -> dict[str, dict[str, Any]]:
    """{claim id: claim dict} of a claims.json (or of the folder holding it)."""
    p = Path(path)
    if p.is_dir():
        p = p / "claims.json"
    return {c["id"]: c for c in json.loads(p.read_text())["claims"]}


def numbers(d: Any, prefix: str = "") -> dict[str, float]:
    """Every finite number inside a nested dict/list, keyed by its path."""
    out: dict[str, float] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(numbers(v, f"{prefix}/{k}"))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.update(numbers(v, f"{prefix}[{i}]"))
    elif isinstance(d, (int, float)) and not isinstance(d, bool) and math.isfinite(d):
        out[prefix] = float(d)
    return out


def max_rel_diff(a: dict, b: dict) -> tuple[float, str]:
    """Largest ``|x_a - x_b| / max(|x_a|, |x_b|)`` over the numbers present in both."""
    na = numbers({"proposed": a.get("proposed"), "baseline": a.get("baseline")})
    nb = numbers({"proposed": b.get("proposed"), "baseline": b.get("baseline")})
    worst, where = 0.0, ""
    for k in sorted(set(na) & set(nb)):
        x, y = na[k], nb[k]
        scale = max(abs(x), abs(y))
        rel = 0.0 if scale == 0.0 else abs(x - y) / scale
        if rel > worst:
            worst, where = rel, k
    return worst, where


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="claims.json of run A (or its folder)")
    ap.add_argument("b", help="claims.json of run B (or its folder)")
    args = ap.parse_args(argv)
    A, B = load(args.a), load(args.b)
    differ = 0
    for cid in sorted(set(A) | set(B)):
        if cid not in A or cid not in B:
            print(f"{cid:6s} only in {'A' if cid in A else 'B'}")
            differ += 1
            continue
        va, vb = A[cid]["verdict"], B[cid]["verdict"]
        rel, where = max_rel_diff(A[cid], B[cid])
        mark = "same" if va == vb else "DIFFERENT"
        print(f"{cid:6s} {va:14s} {vb:14s} {mark:9s} max rel. diff of numbers {rel:.1e} {where}")
        differ += va != vb
    print(f"{len(set(A) | set(B))} claims, {differ} verdicts differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
