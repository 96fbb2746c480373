"""Compiled loops per controller kernel, produced here so that no controller builds its own.

numba can cache a function on disk only if every function it calls is a module-level
global. A loop that takes the controller kernel as an argument therefore cannot be
cached, and compiling the whole twin for each process costs seconds. This module holds one
cacheable specialisation of :func:`~pneuhaptic.sim.kernels.run_loop` and
:func:`~pneuhaptic.sim.kernels.run_batch` per built-in kernel and falls back to the generic
(uncached) loops for any other kernel, such as a user's new controller.
"""

from __future__ import annotations

from typing import Any

from numba import njit

from ..control.openloop import open_loop_step
from ..control.pressure import pressure_pi_step
from ..control.smc import force_tracking_step
from . import kernels as K


@njit(cache=True)
def _loop_force(prm, setup, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log):
    K.run_loop(prm, setup, kt, kz, y, vs, pwm, force_tracking_step, params, state, k0, n_ticks,
               rng, log)


@njit(cache=True)
def _loop_pressure(prm, setup, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log):
    K.run_loop(prm, setup, kt, kz, y, vs, pwm, pressure_pi_step, params, state, k0, n_ticks,
               rng, log)


@njit(cache=True)
def _loop_open(prm, setup, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log):
    K.run_loop(prm, setup, kt, kz, y, vs, pwm, open_loop_step, params, state, k0, n_ticks, rng, log)


@njit(cache=True, parallel=True)
def _batch_force(prm2, setup, kt, kz, y0s, cparams2, cstate2, n_ticks, seeds, decimate,
                 force_out, pressure_out):
    K.run_batch(prm2, setup, kt, kz, y0s, force_tracking_step, cparams2, cstate2, n_ticks, seeds,
                decimate, force_out, pressure_out)


_LOOPS = {force_tracking_step: _loop_force, pressure_pi_step: _loop_pressure,
          open_loop_step: _loop_open}
_BATCHES = {force_tracking_step: _batch_force}


def loop_for(kernel: Any) -> Any:
    """The compiled single-bladder loop for ``kernel``.

    Parameters
    ----------
    kernel : numba dispatcher
        ``step(t, meas, params, state, out)``.

    Returns
    -------
    callable
        ``loop(prm, setup, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log)``.
    """
    cached = _LOOPS.get(kernel)
    if cached is not None:
        return cached

    def generic(prm, setup, kt, kz, y, vs, pwm, params, state, k0, n_ticks, rng, log):
        K.run_loop(prm, setup, kt, kz, y, vs, pwm, kernel, params, state, k0, n_ticks, rng, log)

    return generic


def batch_for(kernel: Any) -> Any:
    """The compiled batch loop for ``kernel`` (see :func:`loop_for`).

    Parameters
    ----------
    kernel : numba dispatcher
        ``step(t, meas, params, state, out)``.

    Returns
    -------
    callable
    """
    cached = _BATCHES.get(kernel)
    if cached is not None:
        return cached

    def generic(prm2, setup, kt, kz, y0s, cparams2, cstate2, n_ticks, seeds, decimate,
                force_out, pressure_out):
        K.run_batch(prm2, setup, kt, kz, y0s, kernel, cparams2, cstate2, n_ticks, seeds, decimate,
                    force_out, pressure_out)

    return generic
