"""Quasi-static bladder force: the wall force plus the pressure force (paper Fig. 4, eq. 4).

The paper's eq. 4 is a polynomial in compression z [mm] and gauge pressure P [psi],

    F(z, P) = c1 z + c2 z^2 + c3 z P + c4 z^3 + c5 z^2 P,

whose P = 0 part is the wall force ``F_kw(z)`` and whose P-proportional part is the air
pressure force ``F_a = P A(z)`` (see :mod:`pneuhaptic.plant.geometry`). The twin adds an
optional ``c6 z^3 P`` term that eq. 4's basis does not contain; the dynamic force adds
damping and hysteresis (:mod:`pneuhaptic.sim.kernels`).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def wall_force_n(z_mm: float, c1: float, c2: float, c4: float) -> float:
    """Wall force F_kw(z) = F(z, 0) [N]; zero without contact."""
    if z_mm <= 0.0:
        return 0.0
    return z_mm * (c1 + z_mm * (c2 + z_mm * c4))


@njit(cache=True, inline="always")
def quasi_static_force_n(z_mm: float, p_gauge_psi: float, c1: float, c2: float, c3: float,
                         c4: float, c5: float, c6: float) -> float:
    """Quasi-static force F(z, P) [N] at compression ``z_mm`` [mm], gauge pressure [psi].

    Examples
    --------
    The paper's eq. 4 at 10 mm and 5 psi:

    >>> round(quasi_static_force_n(10.0, 5.0, 21.52, -2.245, 3.028, 0.07648, -0.1165, 0.0), 2)
    160.33
    """
    if z_mm <= 0.0:
        return 0.0
    area = z_mm * (c3 + z_mm * (c5 + z_mm * c6))
    return wall_force_n(z_mm, c1, c2, c4) + area * p_gauge_psi
