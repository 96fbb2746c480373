"""The force model a controller carries: eq. 4 in the paper's basis, packed by name.

The coefficients (z, z^2, zP, z^3, z^2 P; z in mm, P in psi gauge) come from the identified
:class:`~pneuhaptic.models.force.ForceModel`; the value and its partial derivatives are
those of the one compiled eq. 4, :func:`pneuhaptic.physics.force.eq4_with_partials`.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit
from ..layout import Layout
from ..models.force import ForceModel
from ..physics.force import eq4_with_partials

COEF = Layout("COEF", [("c_z", 1), ("c_z2", 1), ("c_zp", 1), ("c_z3", 1), ("c_z2p", 1)])
"""Eq. 4 coefficients in the paper's basis [N / (mm^i psi^j)]."""
K = COEF.enum


def pack_force_model(model: ForceModel) -> np.ndarray:
    """The coefficients of ``model`` in the layout :data:`COEF`.

    Parameters
    ----------
    model : ForceModel
        Identified eq. 4 model (paper basis; missing terms are 0).

    Returns
    -------
    ndarray, shape (COEF.size,)
    """
    c_z, c_z2, c_zp, c_z3, c_z2p = model.paper_form()
    return COEF.pack(c_z=c_z, c_z2=c_z2, c_zp=c_zp, c_z3=c_z3, c_z2p=c_z2p)


@njit(cache=True, inline="always")
def force_model(z_mm: float, p_psi: float, params: np.ndarray,
                base: int) -> tuple[float, float, float]:
    """Model force and its partial derivatives at the measured compression and pressure.

    Parameters
    ----------
    z_mm : float
        Compression [mm].
    p_psi : float
        Gauge pressure [psi].
    params : ndarray
        Array holding the packed coefficients (:data:`COEF`) at ``base``.
    base : int
        Offset of the coefficients in ``params``.

    Returns
    -------
    f : float
        Model force [N] (no contact clipping).
    dfdz : float
        dF/dz [N/mm].
    dfdp : float
        dF/dP [N/psi].
    """
    return eq4_with_partials(z_mm, p_psi, params[base + K.C_Z], params[base + K.C_Z2],
                             params[base + K.C_ZP], params[base + K.C_Z3],
                             params[base + K.C_Z2P], 0.0)
