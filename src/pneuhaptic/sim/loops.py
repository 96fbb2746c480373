"""Compiled loops per controller kernel, produced here so that no controller builds its own.

Every loop runs :func:`pneuhaptic.sim.tick.tick` over chunks of ticks; the parallel batch
loop calls the kernel's compiled single-bladder loop per bladder (into a small scratch log
it copies the recorded channels from) instead of inlining the twin a second time, so a
kernel's twin is compiled once, and the parallel loop adds only its own bookkeeping.

numba caches a function on disk only if every function it calls is a module-level global,
so a loop that takes the controller kernel as an argument cannot be cached, and compiling
the twin costs seconds per process. For each kernel that is importable by ``kernel.py_func.__module__`` and
``__qualname__``, :func:`loop_for` therefore writes a tiny generated module (the template
:data:`_TEMPLATE`) into the cache directory (``NUMBA_CACHE_DIR`` if set, else
``~/.cache/pneuhaptic``; ``PNEUHAPTIC_LOOP_DIR`` overrides both), imports it, and
memoises its ``run_loop`` and ``run_batch``, which numba caches beside it. The file is
rewritten (atomically) only if its text changed; the text carries a digest of the twin's
and the kernel's sources, so a change to either recompiles instead of reusing a stale
cache. Kernels that cannot be imported that way (defined in ``__main__`` or a closure)
get the uncached generic loops.

Fork-based process pools keep working: the parent compiles (``simulate.warm_up``) and the
children inherit the imported module.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..codecache import sources_digest, write_if_changed
from ..jit import njit, prange
from .layouts import N_VALVES, VS, L, W
from .tick import NO_FAILURE, scratch, tick
from .valves import reset_valves

_N_VS, _N_PWM, _N_LOG = int(VS.SIZE), int(W.SIZE), int(L.SIZE)
BATCH_CHUNK = 64
"""Recorded rows per bladder per call of the single loop in the parallel batch (its scratch
log holds this x decimate ticks)."""


@njit(cache=True, inline="always")
def loop_body(prm, setup, aprm, kt, kz, y, vs, pwm, ctrl, cparams, cstate, k0, n_ticks, rng,
              log):
    """Run n_ticks ticks of one bladder from tick k0, logging tick k in row k - k0.

    Parameters
    ----------
    prm : ndarray, shape (PLANT.size,)
    setup : ndarray
        Setup array.
    aprm : ndarray, shape (ACTUATOR.size,)
    kt, kz : ndarray, shape (n_knots,)
        Profile [s], [m].
    y, vs, pwm : ndarray
        Plant, valve and PWM state (updated, so consecutive calls continue a run).
    ctrl : numba dispatcher
        ``ctrl(t, meas, cparams, cstate, out)``.
    cparams, cstate : ndarray
        Controller parameters and state (updated).
    k0, n_ticks : int
        First tick and number of ticks.
    rng : ndarray of uint64, shape (1,)
    log : ndarray, shape (n_ticks, LOG.size)

    Returns
    -------
    k_fail, bad : int
        As :func:`~pneuhaptic.sim.tick.tick` returns them (``NO_FAILURE, 0``: every tick
        ran; else the run stopped at tick ``k_fail``, log rows from ``k_fail - k0`` on are
        not written).
    """
    return tick(k0, n_ticks, prm, setup, aprm, kt, kz, y, vs, pwm, ctrl, cparams, cstate, rng,
                scratch(), log, 0, 1)


@njit(cache=True, inline="always")
def _bladder_start(y0s, cstate2, seeds, b):
    """Bladder ``b``'s initial plant, valve, PWM, controller and noise state (copies)."""
    vs = np.zeros((N_VALVES, _N_VS))
    pwm = np.zeros(_N_PWM)
    reset_valves(vs, pwm)
    rng = np.zeros(1, dtype=np.uint64)
    rng[0] = seeds[b]
    return y0s[b].copy(), vs, pwm, cstate2[b].copy(), rng


@njit(cache=True, inline="always")
def _keep_rows(log, n, decimate, cols, out, b, j):
    """Copy every ``decimate``-th of the first ``n`` log rows into ``out[b, j:]``; rows copied."""
    n_rec = (n + decimate - 1) // decimate
    for r in range(n_rec):
        for c in range(cols.size):
            out[b, j + r, c] = log[r * decimate, cols[c]]
    return n_rec


@njit(cache=True, parallel=True, inline="always")
def batch_body(prm2, setup2, aprm2, kt, kz, y0s, loop, cparams2, cstate2, n_ticks, seeds,
               decimate, cols, out, fails):
    """Many bladders in parallel (rows of ``prm2``), recording every ``decimate`` ticks.

    Each bladder runs the compiled single-bladder loop ``loop`` (the run of
    :func:`loop_for`, called, not inlined) over chunks of :data:`BATCH_CHUNK` recorded rows:
    the parallel loop compiles only its own bookkeeping, and bladder ``i`` is the single
    run, sample for sample.

    Parameters
    ----------
    prm2 : ndarray, shape (n_bladders, PLANT.size)
    setup2 : ndarray, shape (n_bladders, setup size)
        Each bladder's setup array (one fault list: one size).
    aprm2 : ndarray, shape (n_bladders, ACTUATOR.size)
        Each bladder's actuator layer.
    kt, kz : ndarray, shape (n_knots,)
    y0s : ndarray, shape (n_bladders, STATE.size)
        Initial states.
    loop : numba dispatcher
        ``loop(prm, setup, aprm, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log)``.
    cparams2, cstate2 : ndarray, shape (n_bladders, ...)
    n_ticks : int
    seeds : ndarray of uint64, shape (n_bladders,)
    decimate : int
    cols : ndarray of int64, shape (n_channels,)
        ``LOG`` indices of the recorded channels.
    out : ndarray, shape (n_bladders, n_samples, n_channels)
        Receives the recorded channels (in their log units).
    fails : ndarray of int64, shape (n_bladders, 2)
        Receives each bladder's ``k_fail, bad`` (:func:`~pneuhaptic.sim.tick.tick`; a
        failed bladder stops there, its later samples are left as they were).
    """
    chunk = max(min(BATCH_CHUNK * decimate, n_ticks), 1)
    for b in prange(prm2.shape[0]):
        y, vs, pwm, cstate, rng = _bladder_start(y0s, cstate2, seeds, b)
        log = np.zeros((chunk, _N_LOG))
        j = 0
        fails[b, 0] = NO_FAILURE
        fails[b, 1] = 0
        # k from a range, not a counter from 0: the first call would pass k0 as the literal
        # 0 and compile a second specialisation of the loop
        for k in range(0, n_ticks, chunk):
            n = min(chunk, n_ticks - k)
            k_fail, bad = loop(prm2[b], setup2[b], aprm2[b], kt, kz, y, vs, pwm, cparams2[b],
                               cstate, k, n, rng, log[:n])
            if k_fail != NO_FAILURE:
                j += _keep_rows(log, k_fail - k, decimate, cols, out, b, j)
                fails[b, 0] = k_fail
                fails[b, 1] = bad
                break
            j += _keep_rows(log, n, decimate, cols, out, b, j)


_TEMPLATE = """\
# Generated by pneuhaptic.sim.loops for {module}.{qualname}; do not edit.
# sources digest {digest}
from numba import njit

from pneuhaptic.sim.loops import batch_body, loop_body
from {module} import {head} as _root

kernel = _root{tail}


@njit(cache=True)
def run_loop(prm, setup, aprm, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log):
    return loop_body(prm, setup, aprm, kt, kz, y, vs, pwm, kernel, params, state, k0, n_ticks,
                     rng, log)


@njit(cache=True, parallel=True)
def run_batch(prm2, setup2, aprm2, kt, kz, y0s, cparams2, cstate2, n_ticks, seeds, decimate,
              cols, out, fails):
    batch_body(prm2, setup2, aprm2, kt, kz, y0s, run_loop, cparams2, cstate2, n_ticks, seeds,
               decimate, cols, out, fails)
"""

_MEMO: dict[Any, tuple[Any, Any]] = {}


@njit
def _generic_loop(prm, setup, aprm, kt, kz, y, vs, pwm, ctrl, params, state, k0, n_ticks, rng,
                  log):
    return loop_body(prm, setup, aprm, kt, kz, y, vs, pwm, ctrl, params, state, k0, n_ticks, rng, log)


@njit(parallel=True)
def _generic_batch(prm2, setup2, aprm2, kt, kz, y0s, ctrl, cparams2, cstate2, n_ticks, seeds,
                   decimate, cols, out, fails):
    chunk = max(min(BATCH_CHUNK * decimate, n_ticks), 1)
    for b in prange(prm2.shape[0]):
        y, vs, pwm, cstate, rng = _bladder_start(y0s, cstate2, seeds, b)
        log = np.zeros((chunk, _N_LOG))
        j = 0
        fails[b, 0] = NO_FAILURE
        fails[b, 1] = 0
        for k in range(0, n_ticks, chunk):
            n = min(chunk, n_ticks - k)
            k_fail, bad = _generic_loop(prm2[b], setup2[b], aprm2[b], kt, kz, y, vs, pwm, ctrl,
                                        cparams2[b], cstate, k, n, rng, log[:n])
            if k_fail != NO_FAILURE:
                j += _keep_rows(log, k_fail - k, decimate, cols, out, b, j)
                fails[b, 0] = k_fail
                fails[b, 1] = bad
                break
            j += _keep_rows(log, n, decimate, cols, out, b, j)


def cache_dir() -> Path:
    """Directory of the generated loop modules (created if missing).

    Returns
    -------
    Path
        ``$PNEUHAPTIC_LOOP_DIR``, else ``$NUMBA_CACHE_DIR/pneuhaptic_loops``, else
        ``$XDG_CACHE_HOME/pneuhaptic/loops`` (default ``~/.cache/pneuhaptic/loops``).
    """
    if os.environ.get("PNEUHAPTIC_LOOP_DIR"):
        d = Path(os.environ["PNEUHAPTIC_LOOP_DIR"])
    elif os.environ.get("NUMBA_CACHE_DIR"):
        d = Path(os.environ["NUMBA_CACHE_DIR"]) / "pneuhaptic_loops"
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        d = Path(base) / "pneuhaptic" / "loops"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _importable(kernel: Any) -> tuple[str, str] | None:
    """``(module, qualname)`` if ``kernel`` is reachable by them, else None."""
    py = getattr(kernel, "py_func", None)
    if py is None:
        return None
    module, qualname = py.__module__, py.__qualname__
    if module == "__main__" or "<" in qualname:
        return None
    try:
        obj: Any = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        return None
    return (module, qualname) if obj is kernel else None


def _generated(module: str, qualname: str) -> tuple[Any, Any]:
    name = "pneuhaptic_loop_" + re.sub(r"\W", "_", f"{module}__{qualname}")
    head, _, rest = qualname.partition(".")
    text = _TEMPLATE.format(module=module, qualname=qualname, head=head,
                            tail="".join(f".{p}" for p in rest.split(".") if p),
                            digest=sources_digest(__file__,
                                                  getattr(sys.modules[module], "__file__", None)))
    path = cache_dir() / f"{name}.py"
    write_if_changed(path, text)
    mod = sys.modules.get(name)
    if mod is None or getattr(mod, "__file__", None) != str(path):
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return mod.run_loop, mod.run_batch


def _loops(kernel: Any) -> tuple[Any, Any]:
    got = _MEMO.get(kernel)
    if got is not None:
        return got
    where = _importable(kernel)
    if where is not None:
        got = _generated(*where)
    else:
        def generic(prm, setup, aprm, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log):
            return _generic_loop(prm, setup, aprm, kt, kz, y, vs, pwm, kernel, params, state, k0,
                          n_ticks, rng, log)

        def generic_batch(prm2, setup2, aprm2, kt, kz, y0s, cparams2, cstate2, n_ticks, seeds,
                          decimate, cols, out, fails):
            _generic_batch(prm2, setup2, aprm2, kt, kz, y0s, kernel, cparams2, cstate2, n_ticks,
                           seeds, decimate, cols, out, fails)
        got = (generic, generic_batch)
    _MEMO[kernel] = got
    return got


def loop_for(kernel: Any) -> Any:
    """The compiled single-bladder loop for a kernel, cached on disk when importable.

    Parameters
    ----------
    kernel : numba dispatcher
        ``step(t, meas, params, state, out)``.

    Returns
    -------
    callable
        ``loop(prm, setup, aprm, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log)``,
        returning ``k_fail, bad`` as :func:`~pneuhaptic.sim.tick.tick` does.
    """
    return _loops(kernel)[0]


def batch_for(kernel: Any) -> Any:
    """The compiled parallel batch loop for ``kernel`` (see :func:`loop_for`).

    It runs the bladders on numba's threads (the OpenMP layer here: a process forked after
    its parent used it cannot use it again).

    Parameters
    ----------
    kernel : numba dispatcher
        ``step(t, meas, params, state, out)``.

    Returns
    -------
    callable
        ``batch(prm2, setup2, aprm2, kt, kz, y0s, cparams2, cstate2, n_ticks, seeds, decimate,
        cols, out, fails)`` (per-bladder rows of the plant, setup and actuator arrays; ``cols``
        the ``LOG`` indices recorded into ``out[bladder, sample, channel]``; ``fails[bladder]``
        receives ``k_fail, bad`` as :func:`~pneuhaptic.sim.tick.tick` returns them).
    """
    return _loops(kernel)[1]
