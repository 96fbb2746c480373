"""Safeguard kernels of the force controller: reading validity, plausibility against the
force model, the safe state, the hard pressure limit and the inflow limit.

They act on the command vector (:data:`~pneuhaptic.control.signals.CMD`) and set the
``ST_*`` status bits of :mod:`pneuhaptic.control.signals`. Defaults and their reasons are
in :mod:`pneuhaptic.control.smc` and the README's safety table.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit
from ..units import PA_PER_PSI
from .signals import ST_INFLOW_LIMIT, ST_OVERPRESSURE, ST_SAFE, C

Z_RANGE_M = (-0.01, 0.1)
"""Valid compression readings [m]."""
F_RANGE_N = (-200.0, 5000.0)
"""Valid force readings [N]."""
P_MAX_PSIG = 60.0
"""Highest valid gauge pressure reading [psi] (the lowest is vacuum, -1 atm)."""

SAFE_VENT = 0.0
"""Safe-state code: inlet shut, outlets open."""
SAFE_HOLD = 1.0
"""Safe-state code: all valves shut."""


@njit(cache=True, inline="always")
def reading_valid(z: float, f: float, pg: float, p_atm: float) -> bool:
    """Whether a reading is finite and within the sensors' ranges.

    Parameters
    ----------
    z : float
        Compression [m], valid within :data:`Z_RANGE_M`.
    f : float
        Force [N], valid within :data:`F_RANGE_N`.
    pg : float
        Gauge pressure [Pa], valid from ``-p_atm`` to :data:`P_MAX_PSIG`.
    p_atm : float
        Atmospheric pressure [Pa].

    Returns
    -------
    bool
    """
    return (math.isfinite(z) and math.isfinite(f) and math.isfinite(pg)
            and Z_RANGE_M[0] <= z <= Z_RANGE_M[1] and F_RANGE_N[0] <= f <= F_RANGE_N[1]
            and -p_atm <= pg <= P_MAX_PSIG * PA_PER_PSI)


@njit(cache=True, inline="always")
def plausible(f_meas: float, f_model: float, tolerance_n: float, fraction: float) -> bool:
    """Whether a measured force agrees with the model force within ``tol + frac |F_model|``.

    Parameters
    ----------
    f_meas : float
        Measured (filtered) force [N].
    f_model : float
        Force model at the measured compression and pressure [N].
    tolerance_n : float
        Absolute tolerance [N].
    fraction : float
        Relative tolerance [-] of ``|f_model|``.

    Returns
    -------
    bool
    """
    tol = tolerance_n + fraction * abs(f_model)
    return not abs(f_meas - f_model) > tol


@njit(cache=True, inline="always")
def persistence(agree: bool, n_bad: float, n_good: float, flag: float,
                n_persist: float) -> tuple[float, float, float]:
    """Persistence counter: the flag rises after ``n_persist`` disagreeing samples in a row
    and falls after as many agreeing ones.

    Parameters
    ----------
    agree : bool
        This sample's check (:func:`plausible`).
    n_bad, n_good : float
        Consecutive disagreeing and agreeing samples so far [samples].
    flag : float
        1.0 while the fault is declared, else 0.0.
    n_persist : float
        Samples the condition must persist [samples], >= 1.

    Returns
    -------
    n_bad, n_good, flag : float
        Updated counters and flag.
    """
    if agree:
        n_good += 1.0
        n_bad = 0.0
    else:
        n_bad += 1.0
        n_good = 0.0
    if n_bad >= n_persist:
        flag = 1.0
    elif n_good >= n_persist:
        flag = 0.0
    return n_bad, n_good, flag


@njit(cache=True, inline="always")
def safe_state(mode: float, status: int, out: np.ndarray) -> None:
    """Put the valves in the safe state and flag it.

    Parameters
    ----------
    mode : float
        :data:`SAFE_VENT` (inlet shut, outlets open) or :data:`SAFE_HOLD` (all shut).
    status : int
        Status bit of the cause (``ST_*``); :data:`~pneuhaptic.control.signals.ST_SAFE`
        is added.
    out : ndarray, shape (CMD.size,)
        Command vector; duties and flow are written, the desired force is left alone.
    """
    out[C.DUTY_IN] = 0.0
    out[C.DUTY_OUT] = 1.0 if mode == SAFE_VENT else 0.0
    out[C.Q_DES_M3S] = 0.0
    out[C.STATUS] = status | ST_SAFE


@njit(cache=True, inline="always")
def overpressure_vent(out: np.ndarray) -> None:
    """Above the hard pressure limit: inlet shut, outlets fully open, whatever the error.

    Parameters
    ----------
    out : ndarray, shape (CMD.size,)
        Command vector; the duties and the status are written.
    """
    out[C.DUTY_IN] = 0.0
    out[C.DUTY_OUT] = 1.0
    out[C.STATUS] = ST_OVERPRESSURE


@njit(cache=True, inline="always")
def inflow_limit(q: float, pg: float, p_max_inflow: float) -> tuple[float, float]:
    """No inflow at or above the maximum inflow pressure.

    Parameters
    ----------
    q : float
        Desired flow [m^3/s], + into the bladder.
    pg : float
        Measured gauge pressure [Pa].
    p_max_inflow : float
        Gauge pressure at and above which inflow stops [Pa].

    Returns
    -------
    q : float
        The flow allowed [m^3/s].
    status : float
        :data:`~pneuhaptic.control.signals.ST_INFLOW_LIMIT` when it acted, else 0.
    """
    if q > 0.0 and pg >= p_max_inflow:
        return 0.0, float(ST_INFLOW_LIMIT)
    return q, 0.0
