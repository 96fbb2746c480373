"""numba's disk cache of the package's kernels must follow every source they compile in."""

from __future__ import annotations

import importlib
import json
import os
import pkgutil
import subprocess
import sys
import types
import warnings
from pathlib import Path

import pytest
from numba.core import config
from numba.core.caching import NullCache
from numba.core.registry import CPUDispatcher

import pneuhaptic
from pneuhaptic import codecache

_CALLER = """\
from numba import njit

from .callee import value


@njit(cache=True)
def caller():
    return value() + 10
"""
_TOP = """\
from numba import njit

from .caller import caller


@njit
def top():
    return caller() + 100
"""
_CALLEE = """\
from numba import njit


@njit
def value():
    return {v}
"""
_RUN = """\
import json, sys
sys.path.insert(0, sys.argv[1])
from pneuhaptic import codecache
codecache.install(sys.argv[1] + "/keyed")
from plain.top import top as plain_top
from plain.caller import caller as plain
from keyed.top import top as keyed_top
from keyed.caller import caller as keyed
out = {}
for name, f, top in (("plain", plain, plain_top), ("keyed", keyed, keyed_top)):
    out[name] = [f(), sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values())]
    out[name + "_top"] = top()  # compiled afresh each run, linking ``caller``
print(json.dumps(out))
"""


def _package(root: Path, name: str, v: int) -> None:
    d = root / name
    d.mkdir(exist_ok=True)
    (d / "__init__.py").write_text("")
    (d / "caller.py").write_text(_CALLER)
    (d / "top.py").write_text(_TOP)
    (d / "callee.py").write_text(_CALLEE.format(v=v))
    (d / "unrelated.py").write_text("X = 1\n")


def _run(root: Path, cache: Path) -> dict[str, list[int]]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    env.pop("NUMBA_CACHE_LOCATOR_CLASSES", None)
    out = subprocess.run([sys.executable, "-c", _RUN, str(root)], env=env,
                         capture_output=True, text=True, timeout=120, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_cached_caller_recompiles_when_its_callee_in_another_file_changes(tmp_path):
    # two identical packages, a cached caller in one file and its callee in another; only
    # "keyed" is registered with the closure locator. The plain one shows the numba fact
    # the mechanism exists for (0.68.1): the callee is compiled into the caller's cache
    # entry, and the caller is reloaded from it after the callee's file changed; an
    # uncached function compiled afresh (``top``, as a generated loop is) links that stale
    # cached caller too
    src, cache = tmp_path / "src", tmp_path / "cache"
    src.mkdir()
    for name in ("plain", "keyed"):
        _package(src, name, 1)
    first = _run(src, cache)
    assert first == {"plain": [11, 0, 1], "keyed": [11, 0, 1], "plain_top": 111,
                     "keyed_top": 111}  # [value, cache hits, cache misses]

    for name in ("plain", "keyed"):
        (src / name / "callee.py").write_text(_CALLEE.format(v=2))
    second = _run(src, cache)
    assert second["plain"] == [11, 1, 0]  # numba alone: stale machine code from the cache
    assert second["plain_top"] == 111
    assert second["keyed"] == [12, 0, 1]  # keyed on the callee's file too: recompiled
    assert second["keyed_top"] == 112

    # a file the caller does not import changes nothing: the new entry is reused
    (src / "keyed" / "unrelated.py").write_text("X = 2\n")
    third = _run(src, cache)
    assert third["keyed"] == [12, 1, 0]


def _names(code: types.CodeType) -> set[str]:
    out = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            out |= _names(c)
    return out


def _package_dispatchers() -> list[CPUDispatcher]:
    found = []
    for info in pkgutil.walk_packages(pneuhaptic.__path__, "pneuhaptic."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for v in vars(mod).values():
            if isinstance(v, CPUDispatcher) and v.py_func.__module__ == mod.__name__:
                found.append(v)
    return found


def _callees(d: CPUDispatcher, acc: set[CPUDispatcher]) -> set[CPUDispatcher]:
    g = d.py_func.__globals__
    for n in _names(d.py_func.__code__):
        c = g.get(n)
        if isinstance(c, CPUDispatcher) and c not in acc:
            acc.add(c)
            _callees(c, acc)
    return acc


def test_every_cached_kernel_is_keyed_on_the_files_of_all_it_calls():
    # the audit as a test: each @njit(cache=True) function of the package gets the closure
    # locator, and the sources its stamp covers include the file of every jitted function
    # it calls, directly or through others (advance -> gas -> physics, the force
    # controller's replay -> control/*), so none can be reloaded stale after an edit
    cached = [d for d in _package_dispatchers() if not isinstance(d._cache, NullCache)]
    assert len(cached) > 50  # the package's kernels were found (about 90 in 2026-12)
    missing = []
    for d in cached:
        assert isinstance(d._cache._impl.locator, codecache.ClosureLocator), d
        covered = set(codecache.source_closure(d.py_func.__code__.co_filename))
        for c in _callees(d, set()):
            if Path(c.py_func.__code__.co_filename).resolve() not in covered:
                missing.append((d.py_func.__qualname__, c.py_func.__qualname__))
    assert not missing
    advance = next(d for d in cached if d.py_func.__qualname__ == "advance")
    names = {f.name for f in codecache.source_closure(advance.py_func.__code__.co_filename)}
    assert {"gas.py", "valves.py", "lee.py", "geometry.py", "layouts.py", "units.py"} <= names
    assert "app.py" not in names  # the CLI is not compiled in: editing it recompiles nothing


def test_sources_digest_changes_with_an_imported_file_only(tmp_path, monkeypatch):
    monkeypatch.setattr(codecache, "_ROOTS", list(codecache._ROOTS))
    codecache.install(tmp_path / "pkg")
    d = tmp_path / "pkg"
    d.mkdir()
    (d / "__init__.py").write_text("")
    (d / "a.py").write_text("from .b import f\n")
    (d / "b.py").write_text("def f():\n    return 1\n")
    (d / "c.py").write_text("Y = 0\n")
    before = codecache.sources_digest(d / "a.py")
    (d / "c.py").write_text("Y = 1\n")
    assert codecache.sources_digest(d / "a.py") == before
    (d / "b.py").write_text("def f():\n    return 2\n")
    assert codecache.sources_digest(d / "a.py") != before
    assert [p.name for p in codecache.source_closure(d / "a.py")] == ["a.py", "b.py"]


def test_write_if_changed_leaves_an_identical_file_untouched(tmp_path):
    # an unchanged generated module must keep its stamp, or its numba cache is thrown away
    p = tmp_path / "gen.py"
    assert codecache.write_if_changed(p, "x = 1\n")
    os.utime(p, ns=(1, 1))
    assert not codecache.write_if_changed(p, "x = 1\n")
    assert p.stat().st_mtime_ns == 1
    assert codecache.write_if_changed(p, "x = 2\n") and p.read_text() == "x = 2\n"


def test_a_locator_override_without_the_closure_locator_warns(monkeypatch):
    monkeypatch.setattr(config, "CACHE_LOCATOR_CLASSES", "InTreeCacheLocator", raising=False)
    with pytest.warns(RuntimeWarning, match="NUMBA_CACHE_LOCATOR_CLASSES"):
        codecache.install()
    monkeypatch.setattr(config, "CACHE_LOCATOR_CLASSES",
                        "pneuhaptic.codecache.ClosureLocator,InTreeCacheLocator", raising=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        codecache.install()

