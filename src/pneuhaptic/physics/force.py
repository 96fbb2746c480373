"""Quasi-static bladder force: the wall force plus the pressure force (paper Fig. 4, eq. 4).

The paper's eq. 4 is a polynomial in compression z [mm] and gauge pressure P [psi],

    F(z, P) = c1 z + c2 z^2 + c3 z P + c4 z^3 + c5 z^2 P,

whose P = 0 part is the wall force ``F_kw(z)`` and whose P-proportional part is the air
pressure force ``F_a = P A(z)`` (see :mod:`pneuhaptic.plant.geometry`). The twin adds an
optional ``c6 z^3 P`` term that eq. 4's basis does not contain; the dynamic force adds
damping and hysteresis (:mod:`pneuhaptic.sim.gas`).
"""

from __future__ import annotations

from ..jit import njit


@njit(cache=True, inline="always")
def eq4_with_partials(z_mm: float, p_psi: float, c1: float, c2: float, c3: float, c4: float,
                      c5: float, c6: float) -> tuple[float, float, float]:
    """The polynomial F(z, P) and its partial derivatives, with no contact clipping.

    The one implementation of eq. 4 (plus the optional ``c6 z^3 P`` term) for compiled code:
    the twin's force, the controllers' force model and its bounds all call it.

    Parameters
    ----------
    z_mm : float
        Compression [mm].
    p_psi : float
        Gauge pressure [psi].
    c1, c2, c3, c4, c5, c6 : float
        Coefficients of z, z^2, zP, z^3, z^2 P, z^3 P [N / (mm^i psi^j)].

    Returns
    -------
    f : float
        Force [N].
    dfdz : float
        dF/dz [N/mm].
    dfdp : float
        dF/dP [N/psi] (the contact area in N/psi).

    Examples
    --------
    >>> f, dz, dp = eq4_with_partials(10.0, 5.0, 21.52, -2.245, 3.028, 0.07648, -0.1165, 0.0)
    >>> round(f, 2), round(dz, 3), round(dp, 3)
    (160.33, 3.054, 18.63)
    """
    area = z_mm * (c3 + z_mm * (c5 + z_mm * c6))
    f = z_mm * (c1 + z_mm * (c2 + z_mm * c4)) + area * p_psi
    dfdz = c1 + z_mm * (2.0 * c2 + 3.0 * c4 * z_mm) + p_psi * (c3 + z_mm * (2.0 * c5 + 3.0 * c6 * z_mm))
    return f, dfdz, area


@njit(cache=True, inline="always")
def wall_force_n(z_mm: float, c1: float, c2: float, c4: float) -> float:
    """Wall force F_kw(z) = F(z, 0) [N]; zero without contact.

    Parameters
    ----------
    z_mm : float
        Compression [mm].
    c1, c2, c4 : float
        Coefficients of z, z^2 and z^3 [N/mm^i].

    Returns
    -------
    float
    """
    if z_mm <= 0.0:
        return 0.0
    return z_mm * (c1 + z_mm * (c2 + z_mm * c4))


@njit(cache=True, inline="always")
def quasi_static_force_n(z_mm: float, p_gauge_psi: float, c1: float, c2: float, c3: float,
                         c4: float, c5: float, c6: float) -> float:
    """Quasi-static force F(z, P) [N] at compression ``z_mm`` [mm], gauge pressure [psi].

    Parameters
    ----------
    z_mm : float
        Compression [mm].
    p_gauge_psi : float
        Gauge pressure [psi].
    c1, c2, c3, c4, c5, c6 : float
        Coefficients of z, z^2, zP, z^3, z^2 P, z^3 P [N / (mm^i psi^j)].

    Returns
    -------
    float
        Zero without contact (z <= 0).

    Examples
    --------
    The paper's eq. 4 at 10 mm and 5 psi:

    >>> round(quasi_static_force_n(10.0, 5.0, 21.52, -2.245, 3.028, 0.07648, -0.1165, 0.0), 2)
    160.33
    """
    if z_mm <= 0.0:
        return 0.0
    return eq4_with_partials(z_mm, p_gauge_psi, c1, c2, c3, c4, c5, c6)[0]
