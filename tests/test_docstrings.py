"""Every public name of the front door has a numpydoc docstring whose ``Parameters`` match its
signature (issue 19, item 6): the flat namespace ``camt_mpc``, the registry, the API module,
the response object's methods, the discovery commands and the results page generator."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re

import pytest

import camt_mpc

MODULES = ("camt_mpc.api", "camt_mpc.sim.registry", "camt_mpc.catalog",
           "camt_mpc.sim.scenario_toml", "camt_mpc.study.docs")
_HEADER = re.compile(r"^\s*([A-Z][A-Za-z ]+)\n\s*-{3,}\s*$", re.M)


def public_names() -> list[tuple[str, object]]:
    out = {f"camt_mpc.{n}": getattr(camt_mpc, n) for n in camt_mpc.__all__
           if not n.startswith("__")}
    res = camt_mpc.SimulationResult           # the response object's methods too
    for n, fn in vars(res).items():
        if not n.startswith("_") and inspect.isfunction(fn):
            out[f"camt_mpc.SimulationResult.{n}"] = fn
    for mod in MODULES:
        m = importlib.import_module(mod)
        for n in getattr(m, "__all__", ()):
            obj = getattr(m, n)
            if callable(obj):
                out[f"{mod}.{n}"] = obj
    return sorted(out.items())


def documented_parameters(doc: str) -> list[str] | None:
    """The names of the ``Parameters`` section of a numpydoc docstring (None: no section)."""
    doc = inspect.cleandoc(doc)
    heads = [(m.start(), m.end(), m.group(1).strip()) for m in _HEADER.finditer(doc)]
    for k, (_s, e, name) in enumerate(heads):
        if name == "Parameters":
            body = doc[e:heads[k + 1][0]] if k + 1 < len(heads) else doc[e:]
            names = []
            for line in body.splitlines():
                if line and not line[0].isspace():
                    names += [p.strip().lstrip("*") for p in line.split(" : ")[0].split(",")]
            return names
    return None


def signature_parameters(obj) -> list[str]:
    target = obj
    if inspect.isclass(obj):
        target = obj.__init__
    elif not inspect.isfunction(obj) and callable(obj):
        target = type(obj).__call__
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


@pytest.mark.parametrize("name, obj", public_names(), ids=lambda v: v if isinstance(v, str)
                         else "")
def test_public_name_has_a_numpydoc_docstring_matching_its_signature(name, obj):
    if inspect.ismodule(obj) and not callable(obj):
        pytest.skip("a module")
    if not callable(obj):
        pytest.skip("a constant")
    doc = inspect.getdoc(type(obj).__call__ if inspect.ismodule(obj) else obj)
    assert doc and doc.strip(), f"{name} has no docstring"
    summary = doc.strip().splitlines()[0]
    assert len(summary) > 10, f"{name}: no one-line summary"
    params = signature_parameters(obj)
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        params = [p for p in params if p not in ("args",)]
    documented = documented_parameters(doc)
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj):
        documented = documented or _attributes(doc)
    if inspect.isclass(obj) and issubclass(obj, BaseException) and documented is None:
        documented = _attributes(doc)
    if not params:
        return
    assert documented is not None, f"{name}: no Parameters section for {params}"
    assert documented == params, f"{name}: documents {documented}, signature has {params}"


def _attributes(doc: str) -> list[str] | None:
    return documented_parameters(doc.replace("Attributes\n----------", "Parameters\n----------"))
