"""numba's disk cache of pneuhaptic's kernels, keyed on every source they compile in.

A function decorated ``@njit(cache=True)`` is saved with the object code of everything it
calls linked in: numba's cache requires a self-contained LLVM module, so a jitted callee
from another module is compiled *into* the caller's cache entry, and a caller loaded from
its cache does not look at, recompile or re-link its callees. A caller compiled afresh (a
generated loop with a new digest) takes a cached callee that is not inlined from that
callee's own cache entry, stale or not; a callee declared ``inline="always"`` is inlined
from its Python code, and its cache entry serves only direct calls from Python (all three
checked on numba 0.68.1 by ``tests/test_codecache.py`` and by hand). numba (0.68.1,
``numba/core/caching.py``) decides whether an entry is fresh from

* the index key: the signature, the CPU and its features, a hash of the function's own
  bytecode and closure variables, and numba's version;
* the *source stamp* of the function's own file, returned by its cache locator's
  ``get_source_stamp`` (0.68: a SHA-256 of the file's contents, memoised on its mtime
  and size, since numba#10659; 0.67 and earlier: the mtime and size themselves).

Nothing there covers a callee or a module-level constant (a layout offset, a unit) from
another file: numba documents "Cache invalidation fails to recognize changes in symbols
defined in a different file" (numba#8359); a fix that would stamp the dependencies
(numba#8396) was not merged. After an edit or an upgrade of ``physics/lee.py`` alone, a
cached caller in ``sim/integrator.py`` would run the old law, and after a layout change
a cached controller loop reads its parameters at the old offsets (the shoe did, after #13).

The remedy here works for the whole package at once. :func:`install` (run by
:mod:`pneuhaptic.jit` on import, the module every kernel module takes ``njit`` from, so
before any kernel is defined) puts :class:`ClosureLocator`
first in numba's list of cache locators (``CacheImpl._locator_classes``, a private
attribute, on ``_CacheImpl`` in older releases; numba asks each class in turn, so functions
of other packages keep numba's own locators; the public ``NUMBA_CACHE_LOCATOR_CLASSES`` of
0.68 is read from the environment once and replaces the list for every package, so it can
name :class:`ClosureLocator` but is not how it is installed). For a function
in a file under a registered root (pneuhaptic's package directory), it delegates the
cache directory, the file names and the file's own stamp to the locator numba would have
used, and adds to the stamp :func:`sources_digest` of that file: a digest of the file and
of every source of the package it imports, transitively (:func:`source_closure`, read
from the ``import`` lines, without importing anything). A jitted function can only
reach code and constants through its module's imports, so an edit to anything it may
compile in changes its stamp and numba recompiles; an edit elsewhere (``cli/``, the
report) leaves it cached. Generated modules outside the package (the per-controller loops
of :mod:`pneuhaptic.sim.loops`, the shoe's lockstep loop) carry the digest of the sources
they compile in their own text and are rewritten by :func:`write_if_changed` only when it
changes, so numba's own stamp of that file does the rest.

Limits: imports are followed only into registered roots (a user's controller module is
hashed itself, its own imports outside pneuhaptic are not); names reached through a
package attribute that its ``__init__`` does not import, data files read at import time
and a ``NUMBA_CACHE_LOCATOR_CLASSES`` override that leaves :class:`ClosureLocator` out
(a warning says so) are not covered.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numba
from numba.core import caching, config

_ROOTS: list[Path] = []
"""Package directories whose files :class:`ClosureLocator` stamps (pneuhaptic's first)."""


def _impl_class() -> Any:
    """numba's ``CacheImpl`` (``_CacheImpl`` in older releases)."""
    return getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)


def _root_of(path: Path) -> Path | None:
    for root in _ROOTS:
        if path == root or root in path.parents:
            return root
    return None


def _module_file(name: str) -> Path | None:
    """The file of the dotted module ``name`` if it lies in a registered root."""
    head, _, rest = name.partition(".")
    for root in _ROOTS:
        if root.name == head:
            base = root.joinpath(*rest.split(".")) if rest else root
            for cand in ([base.with_suffix(".py")] if rest else []) + [base / "__init__.py"]:
                if cand.is_file():
                    return cand
    return None


def _module_name(path: Path) -> str | None:
    root = _root_of(path)
    if root is None:
        return None
    parts = [root.name, *path.relative_to(root).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w., \t]+)", re.M)
_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)


@functools.cache
def _imports(path: Path, mtime_ns: int, size: int) -> tuple[Path, ...]:
    """Files of registered roots that ``path`` imports.

    Every ``import`` line counts, nested ones and those in strings too (a generated
    module's template): following one import too many only recompiles more often.
    """
    del mtime_ns, size  # the memo key: a file edited while the process runs is re-read
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return ()
    me = _module_name(path)
    package = None
    if me is not None:
        package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    found: list[Path] = []

    def add(name: str) -> None:
        f = _module_file(name)
        if f is not None:
            found.append(f)

    for m in _IMPORT.finditer(text):
        for item in m.group(1).split(","):
            words = item.split()
            if words:
                add(words[0])
    for m in _FROM.finditer(text):
        dots, module, names = len(m.group(1)), m.group(2), m.group(3)
        if dots:
            if package is None:
                continue
            parts = package.split(".")
            if dots - 1 >= len(parts):
                continue
            base = ".".join(parts[: len(parts) - (dots - 1)])
            mod = f"{base}.{module}" if module else base
        elif module:
            mod = module
        else:
            continue
        add(mod)
        names = re.sub(r"#[^\n]*", "", names).replace("\n", ",")
        for item in names.replace("(", " ").replace(")", " ").split(","):
            words = item.split()
            if words and words[0].isidentifier():
                add(f"{mod}.{words[0]}")  # ``from pkg import submodule``
    return tuple(dict.fromkeys(found))


def _stat_key(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_mtime_ns, st.st_size


def source_closure(path: str | os.PathLike[str]) -> tuple[Path, ...]:
    """A source file and every file of a registered root it imports, transitively.

    Parameters
    ----------
    path : path-like
        A Python source file (inside pneuhaptic or not).

    Returns
    -------
    tuple of Path
        Resolved paths, sorted; ``path`` itself included. Imports are read from the files'
        text (``import`` lines anywhere in them), nothing is imported.
    """
    start = Path(path).resolve()
    seen = {start}
    todo = [start]
    while todo:
        f = todo.pop()
        try:
            key = _stat_key(f)
        except OSError:
            continue
        for dep in _imports(f, *key):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return tuple(sorted(seen))


@functools.cache
def _file_hash(path: Path, mtime_ns: int, size: int) -> bytes:
    del mtime_ns, size
    return hashlib.sha256(path.read_bytes()).digest()


def sources_digest(*paths: str | os.PathLike[str] | None) -> str:
    """Digest of source files and of every source of the package they import.

    Parameters
    ----------
    *paths : path-like or None
        Python source files; ``None`` and missing files are skipped.

    Returns
    -------
    str
        20 hex digits of a SHA-256 over numba's version and the name and contents of each
        file of the union of the :func:`source_closure` of ``paths``.
    """
    files: set[Path] = set()
    for p in paths:
        if p is not None and os.path.exists(p):
            files.update(source_closure(p))
    h = hashlib.sha256(numba.__version__.encode())
    for f in sorted(files):
        root = _root_of(f)
        h.update(str(f.relative_to(root.parent) if root is not None else f).encode())
        h.update(_file_hash(f, *_stat_key(f)))
    return h.hexdigest()[:20]


def write_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` to ``path`` atomically unless the file already holds exactly it.

    An unchanged file keeps its mtime and contents, so numba's cache of the functions in
    it (a generated module) stays valid.

    Parameters
    ----------
    path : Path
        Target file; its directory must exist.
    text : str
        The file's contents.

    Returns
    -------
    bool
        True if the file was (re)written.
    """
    if path.exists() and path.read_text() == text:
        return False
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)
    return True


class ClosureLocator(caching._CacheLocator):
    """numba cache locator whose source stamp covers a file's imports in the package.

    Delegates the cache directory, the disambiguator and the file's own stamp to the
    locator numba would pick without it; :meth:`get_source_stamp` adds
    :func:`sources_digest` of the file.

    Parameters
    ----------
    inner : numba ``_CacheLocator``
        numba's own locator for the function.
    py_file : str
        The function's source file.
    """

    def __init__(self, inner: Any, py_file: str) -> None:
        self._inner = inner
        self._py_file = py_file

    def ensure_cache_path(self) -> None:
        """Create the cache directory (numba's locator does; raises OSError if unwritable)."""
        self._inner.ensure_cache_path()

    def get_cache_path(self) -> str:
        """The directory numba's own locator caches the function in."""
        return str(self._inner.get_cache_path())

    def get_source_stamp(self) -> Any:
        """``(numba's stamp of the file, sources_digest(file))``: picklable, compared by numba."""
        return (self._inner.get_source_stamp(), sources_digest(self._py_file))

    def get_disambiguator(self) -> str:
        """numba's own disambiguator (the function's first line)."""
        return str(self._inner.get_disambiguator())

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> ClosureLocator | None:
        """A locator for functions in a registered root, else None (numba asks the next).

        Parameters
        ----------
        py_func : function
            The Python function being cached.
        py_file : str
            Its source file.

        Returns
        -------
        ClosureLocator or None
        """
        try:
            covered = _root_of(Path(py_file).resolve()) is not None and os.path.isfile(py_file)
        except OSError:
            covered = False
        if not covered:
            return None
        for other in _impl_class()._locator_classes:
            if other is cls:
                continue
            inner = other.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner, py_file)
        return None


def install(root: str | os.PathLike[str] | None = None) -> None:
    """Key numba's disk cache of every function under ``root`` on the sources it imports.

    Idempotent; must run before the modules under ``root`` define their kernels
    (:mod:`pneuhaptic.jit` calls it for the package when a kernel module imports ``njit``).

    Parameters
    ----------
    root : path-like, optional
        A package directory (its name is the top-level module name); default pneuhaptic's.
    """
    r = Path(root if root is not None else Path(__file__).parent).resolve()
    if r not in _ROOTS:
        _ROOTS.append(r)
    classes = getattr(_impl_class(), "_locator_classes", None)
    if not isinstance(classes, list):  # numba's internals moved: say so, keep running
        warnings.warn("numba has no CacheImpl._locator_classes list: pneuhaptic's cached "
                      "kernels are keyed on their own file only (see pneuhaptic.codecache)",
                      RuntimeWarning, stacklevel=2)
        return
    if ClosureLocator not in classes:
        classes.insert(0, ClosureLocator)
    override = getattr(config, "CACHE_LOCATOR_CLASSES", "")
    if override and "ClosureLocator" not in override:
        warnings.warn("NUMBA_CACHE_LOCATOR_CLASSES is set without "
                      "pneuhaptic.codecache.ClosureLocator: cached kernels are keyed on their "
                      "own file only and can run stale code after an edit of a module they "
                      "call", RuntimeWarning, stacklevel=2)


__all__ = ["ClosureLocator", "install", "source_closure", "sources_digest", "write_if_changed"]
