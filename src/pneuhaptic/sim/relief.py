"""The relief valve's sizing, the check that a run with a person on the device is
protected, and the twin for bench procedures without one.

A controller run (``simulate`` with a controller, ``evaluate``, ``reproduce``'s
evaluation, the shoe) passes the protection gate (:mod:`pneuhaptic.sim.protection`;
:func:`check_protected` is the gate at a given rate). Bench procedures with no person on the
device (the sealed volume test) run on :func:`without_relief` and record
:func:`relief_metadata` in their log's metadata.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from .params import TwinParams
from .protection import Protection, assess, check_protection, relief_slpm


def check_protected(params: TwinParams, hard_limit_psig: float = 12.0, *,
                    rate_mm_s: float = 20.0, z_max_mm: float = 20.0,
                    faults: Sequence[Any] = ()) -> Protection:
    """The protection gate (:func:`pneuhaptic.sim.protection.check_protection`) at a rate.

    The default rate is the paper's fastest (20 mm/s, Table 1); a run along a profile passes
    :func:`pneuhaptic.sim.protection.check_run`, which takes the profile's own.

    Parameters
    ----------
    params : TwinParams
        The twin.
    hard_limit_psig : float
        The actuator layer's hard limit [psi gauge].
    rate_mm_s : float
        Fastest compression rate of the run [mm/s].
    z_max_mm : float
        Deepest compression of the run [mm].
    faults : sequence of Fault
        The run's declared faults; a fault of the relief valve (``relief_stuck_closed``,
        ``relief_reduced``) reduces what it counts
        (:func:`pneuhaptic.sim.protection.assess`).

    Returns
    -------
    Protection

    Raises
    ------
    ParameterError
        One line naming the required and available flows, the rate and the pressures (a
        supply above the limit without a relief valve: both pressures).
    """
    return check_protection(params, hard_limit_psig=hard_limit_psig, rate_mm_s=rate_mm_s,
                            z_max_mm=z_max_mm, faults=faults)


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
    stuck closed. The same figures as the protection gate
    (:mod:`pneuhaptic.sim.protection`, whose docstring derives them), at a chosen supply.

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
        ``inlet_slpm``, ``compression_slpm``, ``required_slpm``, ``relief_slpm`` (at its lift
        at the limit), ``area_max_mm2`` and ``margin`` (relief / required).
    """
    at = params.replace(environment=dataclasses.replace(params.environment,
                                                        supply_psig=supply_psig))
    p = assess(at, hard_limit_psig=hard_limit_psig, rate_mm_s=rate_mm_s)
    q_rel = relief_slpm(at, hard_limit_psig)
    return {"inlet_slpm": p.inlet_slpm, "compression_slpm": p.compression_slpm,
            "required_slpm": p.required_slpm, "relief_slpm": q_rel,
            "area_max_mm2": p.area_max_mm2,
            "margin": q_rel / p.required_slpm if p.required_slpm > 0 else math.inf}
