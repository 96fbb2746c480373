"""The design levers of a sweep and how each one changes the twin's parameters.

Each lever has a name in the paper's units (the spec file's edge), the value it has in a
given twin (:func:`lever_values`) and a setter (:func:`apply_levers`) that returns a new
:class:`~pneuhaptic.sim.params.TwinParams`. Invalid combinations (a bladder volume
smaller than the force model sweeps, a switching time above 50 ms, an exhaust above the
supply) raise the twin's own :class:`~pneuhaptic.errors.ParameterError`, which the sweep
records as the design's status instead of stopping.

``n_outlets`` is a wrapper: the twin has two outlet slots driven by one PWM signal, so
``n`` equal valves of ``outlet_lohm`` each in parallel (a combined ``outlet_lohm / n``,
Lohm conductances add) are modelled by giving each of the two slots
``2 * outlet_lohm / n``. It changes the flow, not the number of coils switching.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from ..errors import ParameterError
from ..sim.components import ValveParams
from ..sim.params import TwinParams

_TIMES = ("coil_rise_time_s", "coil_decay_time_s", "opening_time_s", "closing_time_s")
#: Elastic (pressure-free) terms of eq. 4's basis (z, z^2, zP, z^3, z^2 P): z, z^2, z^3.
_ELASTIC = (0, 1, 3)


@dataclass(frozen=True)
class Lever:
    """One design lever.

    Attributes
    ----------
    name : str
        Key in the spec's ``[levers]`` table.
    unit : str
        Unit of its values (paper units at the edge).
    integer : bool
        Values are whole numbers.
    doc : str
        What it changes in the twin.
    """

    name: str
    unit: str
    integer: bool
    doc: str


LEVERS: dict[str, Lever] = {lv.name: lv for lv in (
    Lever("supply_psig", "psi gauge", False, "regulated supply behind the inlet valve"),
    Lever("exhaust_psig", "psi gauge", False,
          "pressure behind the outlet valves; 0 vents to atmosphere, negative is a vacuum"),
    Lever("inlet_lohm", "Lohm", False, "inlet valve flow resistance fully open"),
    Lever("outlet_lohm", "Lohm", False, "flow resistance of each outlet valve fully open"),
    Lever("n_outlets", "valves", True, "outlet valves in parallel (combined outlet_lohm / n)"),
    Lever("pwm_hz", "Hz", False, "PWM frequency of the valve drivers"),
    Lever("switching_scale", "x", False,
          "factor on every valve's coil time constants and armature travel times"),
    Lever("volume_ml", "mL", False, "gas volume of the uncompressed bladder with its passages"),
    Lever("stiffness_scale", "x", False,
          "factor on the wall (pressure-free) terms z, z^2, z^3 of the force model"),
)}


def lever_values(params: TwinParams) -> dict[str, float]:
    """Every lever's value in ``params`` (the starting design's values).

    ``outlet_lohm`` is the mean of the two outlet slots, ``n_outlets`` is 2 and the two
    scales are 1 (they are relative to ``params``).

    Parameters
    ----------
    params : pneuhaptic.sim.params.TwinParams
        Twin parameters.

    Returns
    -------
    dict
        Lever name -> value in its unit (:data:`LEVERS`).
    """
    env = params.environment
    return {"supply_psig": env.supply_psig, "exhaust_psig": env.exhaust_psig,
            "inlet_lohm": params.inlet.lohm,
            "outlet_lohm": 0.5 * (params.outlets[0].lohm + params.outlets[1].lohm),
            "n_outlets": 2.0, "pwm_hz": params.pwm_hz, "switching_scale": 1.0,
            "volume_ml": params.bladder.volume_uncompressed_m3 * 1e6, "stiffness_scale": 1.0}


def check_lever(name: str, source: str = "spec") -> Lever:
    """The lever called ``name``, or a ParameterError listing the known ones.

    Parameters
    ----------
    name : str
        Lever name.
    source : str
        Where the name came from (for the message).

    Returns
    -------
    Lever
    """
    if name not in LEVERS:
        raise ParameterError(f"{source}: unknown lever {name!r}; expected one of {sorted(LEVERS)}")
    return LEVERS[name]


def _scaled_valve(v: ValveParams, lohm: float | None, scale: float) -> ValveParams:
    changes: dict[str, float] = {k: getattr(v, k) * scale for k in _TIMES}
    if lohm is not None:
        changes["lohm"] = lohm
    return dataclasses.replace(v, **changes)


def apply_levers(base: TwinParams, levers: Mapping[str, float]) -> TwinParams:
    """``base`` with the given levers set (the others keep ``base``'s values).

    Parameters
    ----------
    base : pneuhaptic.sim.params.TwinParams
        Starting design.
    levers : mapping
        Lever name -> value in its unit (:data:`LEVERS`); scales are relative to ``base``.

    Returns
    -------
    pneuhaptic.sim.params.TwinParams

    Raises
    ------
    pneuhaptic.errors.ParameterError
        Unknown lever, or a combination the twin refuses.
    """
    for name in levers:
        check_lever(name, "apply_levers")
    start = lever_values(base)
    v = {**start, **{k: float(x) for k, x in levers.items()}}
    if v["n_outlets"] < 1 or not float(v["n_outlets"]).is_integer():
        raise ParameterError(f"lever n_outlets={v['n_outlets']!r}: expected a whole number >= 1")
    scale = v["switching_scale"]
    if not scale > 0:
        raise ParameterError(f"lever switching_scale={scale!r}: expected > 0")
    env = dataclasses.replace(base.environment, supply_psig=v["supply_psig"],
                              exhaust_psig=v["exhaust_psig"])
    inlet = _scaled_valve(base.inlet, v["inlet_lohm"] if "inlet_lohm" in levers else None, scale)
    # n valves of outlet_lohm in parallel over the two slots; the slots' spread is kept
    touched = "outlet_lohm" in levers or "n_outlets" in levers
    ratio = (v["outlet_lohm"] / start["outlet_lohm"]) * (2.0 / v["n_outlets"])
    outlets = tuple(_scaled_valve(o, o.lohm * ratio if touched else None, scale)
                    for o in base.outlets)
    c = list(base.bladder.force_poly_mm_psi)
    k = v["stiffness_scale"]
    if not k > 0:
        raise ParameterError(f"lever stiffness_scale={k!r}: expected > 0")
    for i in _ELASTIC:
        c[i] *= k
    volume = v["volume_ml"] * 1e-6 if "volume_ml" in levers else base.bladder.volume_uncompressed_m3
    bladder = dataclasses.replace(base.bladder, volume_uncompressed_m3=volume,
                                  force_poly_mm_psi=(c[0], c[1], c[2], c[3], c[4]))
    return base.replace(environment=env, inlet=inlet, outlets=outlets, bladder=bladder,
                        pwm_hz=v["pwm_hz"])


__all__ = ["LEVERS", "Lever", "apply_levers", "check_lever", "lever_values"]
