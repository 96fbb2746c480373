"""The bench protocol that adapts to the plant (issue #26 point 2).

* :func:`sweep_levels`: the sweep's offset and amplitude from the supply set point, and
  :func:`regulated_levels` the force and outlet-flow tests' regulated pressures.
* :func:`adaptive_allocation`: the sweep's flow maps, re-measured once with the protocol
  recommended by a threshold search (:func:`~pneuhaptic.procedures.flow.opening_duty`,
  :func:`recommended_flow_protocol`) when the paper's protocol gives a degenerate fit,
  through the same gates as a user's logs (:mod:`pneuhaptic.ident.guards`).

Like every procedure it reads only bench settings of the twin (the supply set point,
sample rate, PWM frequency, atmosphere and exhaust); the rest reaches the twin only.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import IdentificationError, ParameterError, PneuhapticWarning
from ..ident.flow import PowerFlowModel
from ..models.flow import AllocationParams
from ..sim.params import TwinParams
from .flow import inlet_flow_test, opening_duty, outlet_flow_test

SWEEP_OFFSET_PSI = 5.0
"""The paper's sweep offset [psi gauge] (half its 10 psig supply)."""
SWEEP_AMPLITUDE_PSI = 1.0
"""The paper's sweep amplitude [psi]."""


def sweep_levels(supply_psig: float) -> dict[str, float | str]:
    """Offset and amplitude of the sweep's reference for a supply set point [psi gauge].

    The paper's 5 +- 1 psi on its 10 psig supply sits at half the supply with an amplitude
    of a tenth of it: there the inlet's pressure drop (supply - offset) and the outlet's
    (offset - exhaust) are equal, so the loop's gain is the same filling and venting, and
    the reference stays in 4-6 psi, clear of both ends. A supply below 10 psig keeps those
    ratios (5 psig: 2.5 +- 0.5 psi); at or above 10 psig the paper's levels are kept (the
    force and flow protocols also stop at 10 psi), so the default bench's sweep is the
    paper's.

    Parameters
    ----------
    supply_psig : float
        Supply regulator set point [psi gauge] (a bench setting).

    Returns
    -------
    dict
        ``offset_psi``, ``amplitude_psi`` [psi] and ``reason`` (what the choice was made from,
        for the log's metadata).
    """
    if not supply_psig > 0:
        raise ParameterError(f"sweep: supply {supply_psig!r} psig: expected a set point > 0 psig")
    scale = min(1.0, supply_psig / (2 * SWEEP_OFFSET_PSI))
    offset, amplitude = SWEEP_OFFSET_PSI * scale, SWEEP_AMPLITUDE_PSI * scale
    why = ("the paper's levels (supply >= 10 psig)" if scale == 1.0 else
           f"half the {supply_psig:g} psig supply +- a tenth of it (the paper's ratios)")
    return {"offset_psi": offset, "amplitude_psi": amplitude, "reason": why}


def regulated_levels(levels_psi: Sequence[float], supply_psig: float) -> tuple[float, ...] | None:
    """The force and outlet-flow tests' regulated pressures for a supply [psi gauge].

    The paper's levels reach 10 psi on its 10 psig supply; a regulator cannot hold more than
    its supply, so below 10 psig the levels are scaled by ``supply / 10`` (the same share of
    the supply, the highest at the supply as on the paper's bench). At or above 10 psig the
    paper's levels are kept: None (the procedure's defaults).

    Parameters
    ----------
    levels_psi : sequence of float
        The paper's levels [psi gauge].
    supply_psig : float
        Supply set point [psi gauge] (a bench setting).

    Returns
    -------
    tuple of float or None
    """
    scale = supply_psig / (2 * SWEEP_OFFSET_PSI)
    if scale >= 1.0:
        return None
    return tuple(round(float(v) * scale, 6) for v in levels_psi)


def identified_allocation(params: TwinParams, *, seed: int = 0) -> AllocationParams:
    """Flow maps identified on the twin at its PWM frequency (the full flow tests).

    The maps' dead band and curvature depend on the PWM frequency (the valves' switching
    times are fixed), so a controller at another frequency needs maps measured there.
    A degenerate map is measured once more with the recommended protocol
    (:func:`adaptive_allocation`, which also says what it chose).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (their PWM frequency [Hz]).
    seed : int
        Sensor noise seed of the flow tests.

    Returns
    -------
    pneuhaptic.models.flow.AllocationParams
    """
    return adaptive_allocation(params, seed=seed)[0]


def recommended_flow_protocol(valve: str, opening_pct: float) -> dict[str, Any]:
    """The flow test's keywords that measure a valve's dead band, from its opening duty.

    The power map ``DC = a L^(-b) + c`` pins its dead band ``c`` only with duties just
    above the opening duty (where the flow falls to zero); the paper's 10 % steps (inlet)
    or a ramp that spends most of its time where the valve is closed or wide open (outlet)
    leave ``c`` to extrapolation when the opening duty is far from 10 %. The inlet then
    fills at 2.5 % steps from 5 % below the opening duty to 25 % above it, then every 10 %;
    the outlet's ramp starts 5 % below the opening duty and lasts as long as the paper's.

    Parameters
    ----------
    valve : {"in", "out"}
        The valve.
    opening_pct : float
        Its opening duty [%] (:func:`~pneuhaptic.procedures.flow.opening_duty`).

    Returns
    -------
    dict
        Keywords of :func:`~pneuhaptic.procedures.flow.inlet_flow_test` (``duties_pct``) or
        :func:`~pneuhaptic.procedures.flow.outlet_flow_test` (``duty_from_pct``).
    """
    lo = max(opening_pct - 5.0, 1.0)
    if valve == "in":
        near = np.arange(lo, min(opening_pct + 25.0, 100.0) + 1e-9, 2.5)
        far = np.arange(10.0, 100.0 + 1e-9, 10.0)
        duties = sorted({round(float(d), 2) for d in near} | {float(d) for d in far if d > near[-1]})
        return {"duties_pct": tuple(duties)}
    return {"duty_from_pct": float(lo)}


def adaptive_allocation(params: TwinParams, *, seed: int = 0) -> tuple[AllocationParams, dict]:
    """Flow maps at the twin's PWM frequency, re-measured once when degenerate.

    Each map is fitted from the paper's full flow test with the gates a user's logs go
    through (:class:`~pneuhaptic.ident.flow.PowerFlowModel`, :mod:`pneuhaptic.ident.guards`).
    A degenerate fit triggers one re-measurement: a threshold search for the valve's
    opening duty (:func:`~pneuhaptic.procedures.flow.opening_duty`) and the flow test with
    the protocol recommended from it (:func:`recommended_flow_protocol`). A second
    degenerate fit is refused with both reasons.

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters (their PWM frequency [Hz]).
    seed : int
        Sensor noise seed of the flow tests.

    Returns
    -------
    (pneuhaptic.models.flow.AllocationParams, dict)
        The maps, and per valve what the protocol chose (``protocol``: ``"paper"`` or
        ``"recommended"``; with the latter ``opening_duty_pct``, the keywords and
        ``first_fit``, the refusal that triggered it).
    """
    env = params.environment
    maps: dict[str, Any] = {}
    chosen: dict[str, dict[str, Any]] = {}
    levels = regulated_levels(tuple(range(10, 0, -1)), env.supply_psig)
    base: dict[str, dict[str, Any]] = {"out": {} if levels is None else {"levels_psi": levels}, "in": {}}
    for valve, test in (("out", outlet_flow_test), ("in", inlet_flow_test)):
        model = PowerFlowModel(valve, atmosphere_psia=env.atmosphere_psia,  # type: ignore[arg-type]
                               supply_psig=env.supply_psig)
        with warnings.catch_warnings():  # the outlet test saturates the meter by design
            warnings.simplefilter("ignore", PneuhapticWarning)
            try:
                maps[valve] = model.fit(test(params, seed=seed, **base[valve]).frame,
                                        source=f"{valve}let flow test").map_
                chosen[valve] = {"protocol": "paper"}
                continue
            except IdentificationError as exc:
                if "degenerate" not in str(exc):
                    raise
                first = str(exc)
            opening = opening_duty(params, valve, seed=seed)
            kw = {**base[valve], **recommended_flow_protocol(valve, opening)}
            try:
                maps[valve] = model.fit(test(params, seed=seed, **kw).frame,
                                        source=f"{valve}let flow test (recommended protocol)").map_
            except IdentificationError as exc:
                raise IdentificationError(
                    f"{exc}; measured once more with the protocol recommended from the opening duty "
                    f"{opening:g} % ({kw}) after the paper's protocol gave: {first}") from None
        chosen[valve] = {"protocol": "recommended", "opening_duty_pct": opening,
                         **{k: list(v) if isinstance(v, tuple) else v for k, v in kw.items()},
                         "first_fit": first}
    return AllocationParams(inlet=maps["in"], outlet=maps["out"], atmosphere_psia=env.atmosphere_psia,
                            supply_psig=env.supply_psig, exhaust_psig=env.exhaust_psig), chosen


__all__ = ["SWEEP_AMPLITUDE_PSI", "SWEEP_OFFSET_PSI", "adaptive_allocation", "identified_allocation",
           "recommended_flow_protocol", "regulated_levels", "sweep_levels"]
