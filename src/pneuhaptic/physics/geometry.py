"""Contact area and gas volume of the bladder, consistent with its force model.

By virtual work, the pressure part of the force is ``F_a = P_gauge * A(z)`` with
``A(z) = -dV/dz``: the pressure-to-force area of the force model *is* the contact area, and
the volume follows from integrating it,

    A(z) = dF/dP = c3 z + c5 z^2 + c6 z^3                [N/psi -> m^2]
    V(z) = V0 - integral_0^z A(s) ds

with z in mm in the polynomial (the paper's units) and the results in SI. For the paper's
eq. 4 the area peaks at 13 mm (2.86e-3 m^2, a 60 mm circle) and 20 mm of compression sweeps
42.8 mL. No contact (z <= 0) means no area and the full volume.
"""

from __future__ import annotations

from ..jit import njit
from ..units import PA_PER_PSI

_MM3_PER_M3_SCALE = 1e-3 / PA_PER_PSI  # (N mm / psi) -> m^3


@njit(cache=True, inline="always")
def contact_area_m2(z_mm: float, c3: float, c5: float, c6: float) -> float:
    """Contact area A(z) = dF/dP [m^2] at compression ``z_mm`` [mm].

    Parameters
    ----------
    z_mm : float
        Compression [mm].
    c3, c5, c6 : float
        The force model's pressure coefficients (zP, z^2 P, z^3 P) [N / (mm^i psi)].

    Returns
    -------
    float
    """
    if z_mm <= 0.0:
        return 0.0
    return (c3 * z_mm + c5 * z_mm * z_mm + c6 * z_mm * z_mm * z_mm) / PA_PER_PSI


@njit(cache=True, inline="always")
def swept_volume_m3(z_mm: float, c3: float, c5: float, c6: float) -> float:
    """Volume swept by the contact area from 0 to ``z_mm`` [m^3].

    Parameters
    ----------
    z_mm : float
        Compression [mm].
    c3, c5, c6 : float
        The force model's pressure coefficients (zP, z^2 P, z^3 P) [N / (mm^i psi)].

    Returns
    -------
    float
    """
    if z_mm <= 0.0:
        return 0.0
    z2 = z_mm * z_mm
    return (c3 * z2 / 2.0 + c5 * z2 * z_mm / 3.0 + c6 * z2 * z2 / 4.0) * _MM3_PER_M3_SCALE


@njit(cache=True, inline="always")
def volume_m3(z_mm: float, v0_m3: float, c3: float, c5: float, c6: float) -> float:
    """Gas volume V(z) = V0 - swept volume [m^3].

    Parameters
    ----------
    z_mm : float
        Compression [mm].
    v0_m3 : float
        Volume without contact [m^3].
    c3, c5, c6 : float
        The force model's pressure coefficients (zP, z^2 P, z^3 P) [N / (mm^i psi)].

    Returns
    -------
    float
    """
    return v0_m3 - swept_volume_m3(z_mm, c3, c5, c6)
