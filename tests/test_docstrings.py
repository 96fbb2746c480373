"""Meta-test: every public function, method and dataclass field of the package documents its
parameters in a numpydoc section (after python-control's ``docstrings_test.py``).

A public callable is one whose name, and whose module's and class's names, do not start
with an underscore. Its parameters (other than ``self``/``cls`` and ``*args``/``**kwargs``)
must each appear in the "Parameters" section of its docstring; a class's constructor
parameters may instead be documented in the class docstring, and a dataclass's fields in
its "Attributes" (or "Parameters") section. numba kernels are checked through ``py_func``.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re

import pytest

import pneuhaptic

_HEADER = re.compile(r"^\s*([A-Z][A-Za-z ]+)\s*\n\s*-{3,}\s*$", re.M)


def _section_names(doc: str | None, sections: tuple[str, ...]) -> set[str]:
    """Names documented in the given numpydoc sections of ``doc``."""
    if not doc:
        return set()
    text = inspect.cleandoc(doc)
    heads = list(_HEADER.finditer(text))
    names: set[str] = set()
    for i, h in enumerate(heads):
        if h.group(1).strip() not in sections:
            continue
        body = text[h.end(): heads[i + 1].start() if i + 1 < len(heads) else len(text)]
        for line in body.splitlines():
            if not line.strip() or line.startswith((" ", "\t")):
                continue
            head = line.split(" : ")[0].strip().rstrip(":")
            for name in head.split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _public_modules():
    yield pneuhaptic
    for info in pkgutil.walk_packages(pneuhaptic.__path__, "pneuhaptic."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        yield importlib.import_module(info.name)


def _unwrap(obj):
    return getattr(obj, "py_func", obj)


def _params(func) -> list[str]:
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values()
            if p.name not in ("self", "cls")
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


def _callables():
    seen = set()
    for mod in _public_modules():
        for name, obj in vars(mod).items():
            if name.startswith("_"):
                continue
            target = _unwrap(obj)
            if getattr(target, "__module__", None) != mod.__name__ or id(target) in seen:
                continue
            seen.add(id(target))
            if inspect.isclass(target):
                yield f"{mod.__name__}.{name}", target
            elif inspect.isfunction(target):
                yield f"{mod.__name__}.{name}", target


def _problems() -> list[str]:
    out = []
    for qual, obj in _callables():
        if inspect.isfunction(obj):
            documented = _section_names(obj.__doc__, ("Parameters", "Other Parameters"))
            missing = [p for p in _params(obj) if p not in documented]
            if missing:
                out.append(f"{qual}: parameters {missing} not documented")
            continue
        cls = obj
        class_doc = _section_names(cls.__doc__, ("Parameters", "Attributes", "Other Parameters"))
        if dataclasses.is_dataclass(cls):
            missing = [f.name for f in dataclasses.fields(cls) if f.name not in class_doc]
            if missing:
                out.append(f"{qual}: dataclass fields {missing} not documented")
        elif "__init__" in vars(cls):
            init_doc = _section_names(vars(cls)["__init__"].__doc__, ("Parameters",))
            missing = [p for p in _params(vars(cls)["__init__"]) if p not in class_doc | init_doc]
            if missing:
                out.append(f"{qual}: constructor parameters {missing} not documented")
        for mname, member in vars(cls).items():
            if mname.startswith("_"):
                continue
            func = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
            func = _unwrap(func)
            if not inspect.isfunction(func):
                continue
            documented = _section_names(func.__doc__, ("Parameters", "Other Parameters"))
            missing = [p for p in _params(func) if p not in documented]
            if missing:
                out.append(f"{qual}.{mname}: parameters {missing} not documented")
    return out


def test_section_parser_reads_numpydoc():
    doc = """Summary.

    Parameters
    ----------
    a, b : float
        Two numbers [m].
    *c : int
        More.

    Returns
    -------
    x : float
        Not a parameter.
    """
    assert _section_names(doc, ("Parameters",)) == {"a", "b", "c"}


def test_every_public_parameter_is_documented():
    problems = _problems()
    if problems:
        pytest.fail(f"{len(problems)} undocumented parameter list(s):\n  " + "\n  ".join(problems))
