"""The relief valve's sizing, the check that a run with a person on the device is
protected, and the twin for bench procedures without one.

A controller run (``simulate`` with a controller, ``evaluate``, ``reproduce``'s
evaluation) on a twin whose supply exceeds the hard limit must have a relief valve:
:func:`check_protected` refuses it otherwise. Bench procedures with no person on the
device (the sealed volume test) run on :func:`without_relief` and record
:func:`relief_metadata` in their log's metadata.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ..errors import ParameterError
from ..physics.geometry import contact_area_m2
from ..physics.lee import lee_flow_slpm, temperature_factor
from .components import ReliefValveParams
from .params import TwinParams


def check_protected(params: TwinParams, hard_limit_psig: float = 12.0) -> None:
    """Refuse a twin without a relief valve whose supply exceeds the hard limit.

    Parameters
    ----------
    params : TwinParams
        The twin.
    hard_limit_psig : float
        The actuator layer's hard limit [psi gauge].

    Raises
    ------
    ParameterError
        One line naming both pressures.
    """
    supply = params.environment.supply_psig
    if supply > hard_limit_psig and not params.relief_valve.fitted:
        raise ParameterError(
            f"supply {supply:g} psig exceeds the hard limit {hard_limit_psig:g} psig and the "
            "twin has no relief valve ([relief_valve] lohm = inf): a controller run with a "
            "person on the device needs one")


def without_relief(params: TwinParams) -> TwinParams:
    """The same twin with the relief valve removed (bench procedures without a person).

    Parameters
    ----------
    params : TwinParams

    Returns
    -------
    TwinParams
    """
    return params.replace(relief_valve=dataclasses.replace(params.relief_valve, lohm=math.inf))


def relief_metadata(params: TwinParams, reason: str | None = None) -> dict[str, Any]:
    """The log metadata field ``relief_valve`` of a run.

    Parameters
    ----------
    params : TwinParams
    reason : str, optional
        Why a run has none (e.g. "bench procedure, no person on the device").

    Returns
    -------
    dict
        ``{"fitted": bool, "cracking_psig", "full_open_psig", "lohm", "reason"}``.
    """
    r = params.relief_valve
    return {"fitted": r.fitted, "cracking_psig": r.cracking_psig,
            "full_open_psig": r.full_open_psig, "lohm": r.lohm if r.fitted else None,
            "reason": reason}


def sizing(params: TwinParams, *, hard_limit_psig: float = 12.0, supply_psig: float = 30.0,
           rate_mm_s: float = 20.0) -> dict[str, float]:
    """Flows the relief valve must pass at the hard limit, and what it passes.

    Worst case: the inlet stuck fully open at ``supply_psig`` plus the largest compression
    flow (the largest contact area of the force model at ``rate_mm_s``), with the outlets
    stuck closed.

    Parameters
    ----------
    params : TwinParams
        The twin (inlet Lohm, force model, atmosphere, relief valve).
    hard_limit_psig : float
        Pressure the relief valve must hold [psi gauge].
    supply_psig : float
        Largest supply [psi gauge].
    rate_mm_s : float
        Largest compression rate [mm/s].

    Returns
    -------
    dict
        ``inlet_slpm``, ``compression_slpm``, ``required_slpm``, ``relief_slpm`` (fully
        open at the limit), ``area_max_mm2`` and ``margin`` (relief / required).
    """
    e, b = params.environment, params.bladder
    f_t = temperature_factor(e.temperature_f)
    p_lim = e.atmosphere_psia + hard_limit_psig
    q_in = lee_flow_slpm(e.atmosphere_psia + supply_psig, p_lim, params.inlet.lohm, e.lee_k, f_t)
    c = b.force_poly_mm_psi
    area = max(contact_area_m2(0.25 * k, c[2], c[4], b.force_z3p_n_per_mm3_psi)
               for k in range(1, 81))
    # compression flow at bladder conditions, in standard litres (isothermal reference)
    q_comp = area * rate_mm_s * 1e-3 * 6e4 * p_lim / e.atmosphere_psia
    r: ReliefValveParams = params.relief_valve
    q_rel = (lee_flow_slpm(p_lim, e.atmosphere_psia, r.lohm, e.lee_k, f_t)
             * min(1.0, max(0.0, (hard_limit_psig - r.cracking_psig)
                            / r.full_open_overpressure_psi))) if r.fitted else 0.0
    need = max(q_in, 0.0) + q_comp
    return {"inlet_slpm": float(q_in), "compression_slpm": float(q_comp),
            "required_slpm": float(need), "relief_slpm": float(q_rel),
            "area_max_mm2": float(area * 1e6), "margin": float(q_rel / need)}
