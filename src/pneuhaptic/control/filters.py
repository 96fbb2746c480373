"""Signal conditioning kernels of the force controller (Fig. 10): first-order low-pass
filter, filtered difference (velocity), rate limit, symmetric clip and dead zone.

Each is a small ``numba.njit(inline="always")`` function with one job, composed by
:func:`pneuhaptic.control.smc.force_tracking_step`. The filter is the backward-Euler
discretisation of ``tau dy/dt = x - y``: ``y_k = y_(k-1) + alpha (x_k - y_(k-1))`` with
``alpha = dt / (tau + dt)`` and ``tau = 1 / (2 pi f_c)`` (:func:`lowpass_alpha`).
"""

from __future__ import annotations

import math

from ..jit import njit


def lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """Smoothing factor of the first-order low-pass filter :func:`lowpass`.

    Parameters
    ----------
    cutoff_hz : float
        Corner frequency f_c [Hz].
    dt : float
        Sample period [s].

    Returns
    -------
    float
        ``alpha = dt / (tau + dt)``, ``tau = 1 / (2 pi f_c)`` [-], in (0, 1).

    Examples
    --------
    >>> round(lowpass_alpha(40.0, 1e-3), 4)   # the force filter at 1 kHz
    0.2008
    """
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (tau + dt)


@njit(cache=True, inline="always")
def lowpass(y_prev: float, x: float, alpha: float) -> float:
    """One sample of the first-order low-pass filter.

    Parameters
    ----------
    y_prev : float
        Previous filter output [any unit].
    x : float
        New input sample [the same unit].
    alpha : float
        Smoothing factor from :func:`lowpass_alpha` [-].

    Returns
    -------
    float
        New output ``y_prev + alpha (x - y_prev)``.
    """
    return y_prev + alpha * (x - y_prev)


@njit(cache=True, inline="always")
def filtered_rate(x: float, x_prev: float, rate_prev: float, alpha: float,
                  dt: float) -> float:
    """Rate of change of ``x`` from a low-pass filtered backward difference.

    Parameters
    ----------
    x, x_prev : float
        This and the previous sample [any unit, e.g. m].
    rate_prev : float
        Previous filtered rate [unit/s].
    alpha : float
        Smoothing factor of the rate filter [-] (:func:`lowpass_alpha`).
    dt : float
        Sample period [s].

    Returns
    -------
    float
        Filtered rate [unit/s].
    """
    raw = (x - x_prev) / dt
    return lowpass(rate_prev, raw, alpha)


@njit(cache=True, inline="always")
def rate_limit(x: float, y_prev: float, max_rate: float, dt: float) -> float:
    """``x`` limited so that it moves at most ``max_rate * dt`` from ``y_prev``.

    A step in the desired force becomes a ramp the valves can follow.

    Parameters
    ----------
    x : float
        Target sample [unit, e.g. N].
    y_prev : float
        Previous limited output [unit].
    max_rate : float
        Largest rate of change [unit/s], > 0.
    dt : float
        Sample period [s].

    Returns
    -------
    float
        The limited output [unit].
    """
    return min(max(x, y_prev - max_rate * dt), y_prev + max_rate * dt)


@njit(cache=True, inline="always")
def clip_symmetric(x: float, limit: float) -> float:
    """``x`` clipped to ``[-limit, limit]``.

    Parameters
    ----------
    x : float
        Value [unit].
    limit : float
        Bound [unit], >= 0.

    Returns
    -------
    float
    """
    return min(max(x, -limit), limit)


@njit(cache=True, inline="always")
def in_dead_zone(e: float, width: float) -> bool:
    """Whether the error ``e`` lies strictly inside the dead zone ``|e| < width``.

    Parameters
    ----------
    e : float
        Tracking error [N].
    width : float
        Half-width of the dead zone [N], >= 0 (0 disables it).

    Returns
    -------
    bool
    """
    return abs(e) < width
