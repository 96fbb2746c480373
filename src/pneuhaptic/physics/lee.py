"""Lee Company Lohm laws for gas flow through an orifice, and the valve timing model.

The Lohm (liquid ohm) is Lee's flow-resistance unit. For a gas, the Electro-Fluidic
Systems Handbook gives the flow in standard litres per minute (SLPM) as

* subsonic, ``P1/P2 < 1.9``:  ``Q = 2 K f_T sqrt((P1 - P2) P2) / L``
* sonic (choked), otherwise:   ``Q = K f_T P1 / L``

with absolute pressures in psia, ``K`` the gas constant of the law (271 for air, 276 for
N2) and ``f_T = sqrt(530 / (460 + T_degF))`` the temperature factor (1 at 70 degF).

The two expressions do not quite meet at Lee's threshold of 1.9 (they differ by 0.16 %).
The subsonic expression, read as a function of the downstream pressure, peaks at
``P2 = P1 / 2`` where it equals the sonic one exactly; that is the choking point of this
law. :func:`lee_flow_slpm` therefore switches at a pressure ratio of 2, which makes the
flow continuous and monotonic in both pressures (no chattering integrator at the
boundary) and differs from the 1.9 rule by less than 0.2 % between ratios 1.9 and 2.
:func:`lee_flow_slpm_handbook` keeps the handbook's 1.9 rule for comparison.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit

K_AIR: float = 271.0
"""Lee gas constant for air."""

K_NITROGEN: float = 276.0
"""Lee gas constant for nitrogen."""

CHOKED_RATIO: float = 2.0
"""Pressure ratio P1/P2 above which the twin treats the flow as sonic (see module doc)."""

HANDBOOK_RATIO: float = 1.9
"""Pressure ratio of the Lee handbook's subsonic/sonic rule."""


def temperature_factor(temperature_f: float) -> float:
    """Lee's temperature factor ``f_T = sqrt(530 / (460 + T))``.

    Parameters
    ----------
    temperature_f : float
        Gas temperature [degF].

    Returns
    -------
    float
        Dimensionless factor, 1.0 at 70 degF.
    """
    rankine = 460.0 + temperature_f
    if not rankine > 0.0:
        raise ValueError(f"temperature_f={temperature_f} degF is below absolute zero")
    return math.sqrt(530.0 / rankine)


@njit(cache=True, inline="always")
def lee_coefficient(lohm: float, k_gas: float, f_t: float) -> float:
    """The Lee law's ``2 K f_T / L`` [SLPM/psi], the factor the hot path folds in.

    Parameters
    ----------
    lohm : float
        Flow resistance [Lohm] (inf gives 0: no flow).
    k_gas : float
        Gas constant of the law (:data:`K_AIR`).
    f_t : float
        Temperature factor (:func:`temperature_factor`) [-].

    Returns
    -------
    float
        ``2 K f_T / L``; :func:`lee_flow_coef` takes it as ``c2``.

    Examples
    --------
    >>> lee_coefficient(271.0, 271.0, 1.0)
    2.0
    """
    return 2.0 * k_gas * f_t / lohm


@njit(cache=True, inline="always")
def lee_flow_coef(p_up_psia: float, p_down_psia: float, c2: float) -> float:
    """:func:`lee_flow_slpm` with ``c2 = 2 K f_T / L`` folded in (the simulator's hot path).

    Parameters
    ----------
    p_up_psia, p_down_psia : float
        Upstream and downstream absolute pressures [psia].
    c2 : float
        :func:`lee_coefficient` of the orifice [SLPM/psi].

    Returns
    -------
    float
        Signed flow [SLPM], positive from ``p_up`` to ``p_down``.
    """
    if p_up_psia >= p_down_psia:
        hi = p_up_psia
        lo = p_down_psia
        sign = 1.0
    else:
        hi = p_down_psia
        lo = p_up_psia
        sign = -1.0
    if hi < CHOKED_RATIO * lo:  # lo <= 0 (vacuum downstream) is choked too
        return sign * c2 * math.sqrt((hi - lo) * lo)
    return sign * 0.5 * c2 * hi


@njit(cache=True)
def lee_flow_slpm(p_up_psia: float, p_down_psia: float, lohm: float,
                  k_gas: float, f_t: float) -> float:
    """Signed flow through a Lohm-rated orifice [SLPM].

    Positive from ``p_up`` to ``p_down``; if ``p_down > p_up`` the flow reverses (the same
    law applied the other way). Pressures are absolute [psia]; ``lohm`` > 0.

    Parameters
    ----------
    p_up_psia, p_down_psia : float
        Upstream and downstream absolute pressures [psia].
    lohm : float
        Flow resistance [Lohm].
    k_gas : float
        Lee gas constant (271 for air, 276 for nitrogen).
    f_t : float
        Lee temperature factor (1 at 70 degF).

    Returns
    -------
    float

    Examples
    --------
    Lee's worked example: nitrogen at 90 degF from 5 psig to atmosphere through 4640 Lohm
    passes about 1.00 SLPM.

    >>> round(lee_flow_slpm(19.7, 14.7, 4640.0, 276.0, 0.98), 3)
    1.0
    """
    return lee_flow_coef(p_up_psia, p_down_psia, lee_coefficient(lohm, k_gas, f_t))


def lee_flow_slpm_handbook(p_up_psia: float, p_down_psia: float, lohm: float,
                           k_gas: float = K_AIR, f_t: float = 1.0) -> float:
    """Forward flow by the handbook's literal 1.9 rule [SLPM] (``p_up >= p_down``).

    Parameters
    ----------
    p_up_psia, p_down_psia : float
        Upstream and downstream absolute pressures [psia].
    lohm : float
        Flow resistance [Lohm].
    k_gas : float
        Lee gas constant (271 for air, 276 for nitrogen).
    f_t : float
        Lee temperature factor (1 at 70 degF).

    Returns
    -------
    float
    """
    if p_up_psia / p_down_psia < HANDBOOK_RATIO:
        return 2.0 * k_gas * f_t * math.sqrt((p_up_psia - p_down_psia) * p_down_psia) / lohm
    return k_gas * f_t * p_up_psia / lohm


def lohm_from_flow(p_up_psia, p_down_psia, flow_slpm, k_gas: float = K_AIR,
                   f_t: float = 1.0):
    """Lohm rating that passes ``flow_slpm`` between the given pressures.

    The inverse of :func:`lee_flow_slpm` (same sonic/subsonic switch). Vectorised over
    NumPy arrays; entries with no forward pressure drop or no flow give NaN, which callers
    must exclude and count.

    Parameters
    ----------
    p_up_psia, p_down_psia : array_like
        Upstream and downstream absolute pressures [psia].
    flow_slpm : array_like
        Measured flow, positive downstream [SLPM].
    k_gas : float
        Lee gas constant (271 for air, 276 for nitrogen).
    f_t : float
        Lee temperature factor (1 at 70 degF).

    Returns
    -------
    ndarray
        Resistance [Lohm]; NaN where undetermined.
    """
    p_up = np.asarray(p_up_psia, dtype=float)
    p_down = np.asarray(p_down_psia, dtype=float)
    q = np.asarray(flow_slpm, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        sub = 2.0 * k_gas * f_t * np.sqrt(np.clip(p_up - p_down, 0.0, None) * p_down)
        son = k_gas * f_t * p_up
        drive = np.where(p_up < CHOKED_RATIO * p_down, sub, son)
        lohm = np.where((drive > 0.0) & (q > 0.0), drive / q, np.nan)
    return lohm


@njit(cache=True)
def lohm_drive(p_up_psia: float, p_down_psia: float, k_gas: float, f_t: float) -> float:
    """Flow that one Lohm would pass forward [SLPM*Lohm]; 0 without a forward drop.

    ``lee_flow_slpm = lohm_drive / L`` for ``p_up >= p_down``. Used by the flow-to-duty
    allocation to find the Lohm value that delivers a desired flow.

    Parameters
    ----------
    p_up_psia, p_down_psia : float
        Upstream and downstream absolute pressures [psia].
    k_gas : float
        Lee gas constant (271 for air, 276 for nitrogen).
    f_t : float
        Lee temperature factor (1 at 70 degF).

    Returns
    -------
    float
    """
    if p_up_psia <= p_down_psia or p_down_psia <= 0.0:
        return 0.0
    if p_up_psia < CHOKED_RATIO * p_down_psia:
        return 2.0 * k_gas * f_t * math.sqrt((p_up_psia - p_down_psia) * p_down_psia)
    return k_gas * f_t * p_up_psia
