"""Human-readable text reports of the command line (the design report of ``camt-mpc design``).

Numbers are rounded to the digits that mean something (4 significant digits, certificate
margins in scientific notation); no Python reprs. The JSON output of ``design --json`` is the
unrounded :func:`camt_mpc.design.design_report` dict.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from camt_mpc.paper import PAPER_L


def num(x: Any, digits: int = 4) -> str:
    """``x`` with ``digits`` significant digits (``"-"`` for None, ``"nan"``/``"inf"`` kept)."""
    if x is None:
        return "-"
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 10**digits:
        return f"{x:.{digits}g}"
    if 10**digits <= abs(x) < 1e7:
        return f"{x:.0f}"
    return f"{x:.{max(digits - 1, 1)}e}"


def sci(x: Any) -> str:
    """``x`` in scientific notation with 2 significant digits (certificate margins)."""
    return "-" if x is None else f"{float(x):.2e}"


def _pole(p: Sequence[float]) -> tuple[float, float]:
    return float(p[0]), float(p[1])


def format_poles(poles: Sequence[Sequence[float]]) -> str:
    """``[[re, im], ...]`` as ``"-11.47 +- 42.46j, -564.7"`` (conjugate pairs merged)."""
    out = []
    rest = [_pole(p) for p in poles]
    while rest:
        re, im = rest.pop(0)
        if im != 0:
            for k, (re2, im2) in enumerate(rest):
                if math.isclose(re2, re, rel_tol=1e-9, abs_tol=1e-12) and math.isclose(
                        im2, -im, rel_tol=1e-9, abs_tol=1e-12):
                    rest.pop(k)
                    break
            out.append(f"{num(re)} +- {num(abs(im))}j")
        else:
            out.append(num(re))
    return ", ".join(out)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], indent: str = "  ") -> list[str]:
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows, strict=True)]
    fmt = indent + "  ".join(f"{{:>{w}}}" for w in widths)
    lines = [fmt.format(*header), indent + "  ".join("-" * w for w in widths)]
    lines += [fmt.format(*r) for r in rows]
    return lines


def format_design(rep: dict[str, Any], config: Any = None, source: str = "defaults") -> str:
    """The design report as text.

    Parameters
    ----------
    rep : dict
        :func:`camt_mpc.design.design_report` output.
    config : ScenarioConfig, optional
        The configuration the design used (vehicle, box, refine_gain are printed).
    source : str
        Where the configuration came from (a file name, or ``"defaults"``).
    """
    lines = ["camt-mpc design: Theorem 2 observer design and epsilon (45)-(46)", "",
             f"configuration      : {source}"]
    if config is not None:
        v = config.vehicle.to_dict()
        items = [f"{k}={num(x)}" for k, x in v.items()]
        for k in range(0, len(items), 6):
            head = "vehicle            : " if k == 0 else " " * 21
            tail = "," if k + 6 < len(items) else ""
            lines.append(head + ", ".join(items[k:k + 6]) + tail)
        lo, hi = config.observer.theta_bounds
        lines.append(f"theta box          : [{num(lo)}, {num(hi)}] N m s/rad")
        rg = config.observer.refine_gain
        lines.append(f"refine_gain        : {'none' if rg is None else num(rg)}")
    elif rep.get("theta_bounds"):
        lo, hi = (b[0] if isinstance(b, list) else b for b in rep["theta_bounds"])
        lines.append(f"theta box          : [{num(lo)}, {num(hi)}] N m s/rad")
    lines += ["", f"certified          : {'yes' if rep.get('certified') else 'NO'}"
              f" (solver {rep.get('solver', '-')}, status {rep.get('status', '-')})",
              f"gamma (L2 gain)    : {num(rep.get('gamma'))}",
              f"epsilon            : {num(rep.get('epsilon'))} 1/s",
              "F* (u = +F x)      : [" + ", ".join(num(x) for x in rep["F_star"][0]) + "]", "",
              "observer gains L_j (state units per rad/s) beside the paper's (51):"]
    rows = []
    for j, L in enumerate(rep["L"], start=1):
        paper = PAPER_L[j - 1] if j <= len(PAPER_L) else (None,) * len(L)
        for k, (x, xp) in enumerate(zip(L, paper, strict=False), start=1):
            rows.append((f"L_{j}[{k}]", num(x), num(xp)))
    lines += _table(("entry", "design", "paper (51)"), rows)
    mg = rep.get("margin")
    if mg:
        lines += ["", "certificate margins (relative: smallest eigenvalue of each block that must "
                  f"be > 0, over its norm; target >= {num(mg['target_rel_margin'])}):"]
        for label, part in (("design point", mg["design"]), ("centred point", mg["centre"])):
            if "block_rel_margin" not in part:
                lines.append(f"  {label:14}: not certified")
                continue
            pr = part["perturbation_radius"]
            lines.append(f"  {label:14}: min block margin {num(part['min_block_rel_margin'])}"
                         f" ({'meets' if part['meets_target'] else 'BELOW'} the target); "
                         "still certified for relative changes up to "
                         + ", ".join(f"{k} {100 * v:.3g} %" for k, v in pr.items()))
            if "min_block_rel_margin_normalised" in part:
                lines.append(f"  {'':14}  normalised (T = diag(diag(X)^-1/2, I/gamma, I), same "
                             f"certificate): {num(part['min_block_rel_margin_normalised'])} ("
                             f"{'meets' if part['meets_target_normalised'] else 'BELOW'} the "
                             "target)")
        lines.append(f"  centred point : gamma {num(mg['centre']['gamma'])} (design +1 %), "
                     f"uniform margin s {num(mg['centre']['uniform_margin_s'])}")
    lines += ["", "certificate (41) per vertex pair (i = true theta, j = theta-hat vertex):"]
    rows = []
    cmax, crel = rep.get("certificate_max_eig") or [], rep.get("certificate_rel") or []
    for i, row in enumerate(cmax, start=1):
        for j, m in enumerate(row, start=1):
            rel = crel[i - 1][j - 1] if crel else None
            rows.append((f"({i},{j})", sci(m), sci(rel)))
    lines += _table(("pair", "max eig", "relative"), rows)
    coords = rep.get("certificate_coordinates", "-")
    lines.append(f"  (negative = satisfied; coordinates: {coords})")
    if "observer_poles" in rep:
        lines += ["", "observer poles per vertex pair (1/s):"]
        for entry in rep["observer_poles"]:
            lines.append(f"  ({entry['i']},{entry['j']})  {format_poles(entry['poles'])}")
    lines.append(f"  slowest real part: {num(rep.get('observer_poles_max_real'))} 1/s")
    return "\n".join(lines)


__all__ = ["format_design", "format_poles", "num", "sci"]
