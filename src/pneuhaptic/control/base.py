"""The controller interface shared by the compiled simulator and plain Python.

A controller is a pure step kernel

    step(t, meas, params, state, out) -> None

with ``t`` the sample time [s], ``meas`` the measurement vector (compression [m], force
[N], gauge pressure [Pa], flow meter [SLPM]; layout
:data:`~pneuhaptic.control.signals.MEAS`), ``params`` a float64 array of settings, ``state`` a float64
array it may update in place, and ``out`` the command vector it fills (inlet and outlet
duty [0-1], desired flow [m^3/s], desired force [N], status flags). Kernels are
``numba.njit`` functions so that the whole loop compiles; the same function runs from
Python through its ``py_func`` and is the unit that a later C export translates.

Whatever a controller writes passes through the actuator layer
(:func:`pneuhaptic.control.actuator.actuate`) before it reaches the valves, on every
path. Controllers do not build loops: :mod:`pneuhaptic.sim.loops` produces (and caches
on disk) the compiled loop for any module-level kernel.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class CompiledController:
    """A step kernel with its parameter array and initial state.

    Parameters
    ----------
    kernel : numba dispatcher
        ``step(t, meas, params, state, out)``.
    params : ndarray, shape (n_params,)
        Settings the kernel reads (SI).
    state0 : ndarray, shape (n_state,)
        Initial state (copied per run).
    name : str
        Short name for logs and reports.
    metadata : dict
        Human-readable settings recorded with the run.
    """

    kernel: Any
    params: np.ndarray
    state0: np.ndarray
    name: str
    metadata: dict[str, Any] = field(default_factory=dict)

    def python_step(self) -> Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]:
        """The same kernel as an interpreted Python function (for stepping by hand).

        Returns
        -------
        callable
            ``step(t, meas, params, state, out)``.
        """
        return self.kernel.py_func
