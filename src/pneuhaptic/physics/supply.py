"""The pressure supply as one model: a regulator that droops with flow, then a line drop.

The supply seen at the inlet valve(s) is the regulator's set pressure less

* the regulator's **droop**, proportional to the flow it delivers (the falling part of a
  regulator's flow curve, ``droop * mdot``), and
* the **line drop** of the hose from the regulator to the valve manifold, a laminar part
  ``line_linear * mdot`` plus a turbulent part ``line_quadratic * mdot^2``,

    P_supply = P_set - (droop + line_linear) * mdot - line_quadratic * mdot^2,

with ``mdot >= 0`` the **total** mass flow drawn from the supply. The supply never falls
below the floor (atmospheric pressure: an exhausted supply delivers nothing). Reverse flow
(``mdot < 0``) is treated as no flow: a non-relieving regulator holds its set pressure.

The pure function :func:`supply_pressure_pa` is compiled and knows nothing of bladders,
so several bladders (the shoe) share one supply by summing their inlet mass flows into
``mdot`` (:func:`relax_supply_pa` solves the fixed point for them). Everything is SI:
absolute pressures [Pa], mass flows [kg/s]. :class:`SupplyParams` holds the three
coefficients (the ``[supply]`` table of a twin's TOML); all zero (the default) is an ideal
regulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..jit import njit

_KG_S_PER_SLPM = 1.0e-3 / 60.0 * 1.2041
"""Mass flow of one standard L/min of air (20 degC, 1 atm) [kg/s]; for the docstrings'
conversions only (the twin uses :data:`pneuhaptic.sim.gas.KG_S_PER_SLPM`)."""


@dataclass(frozen=True)
class SupplyParams:
    """Regulator droop and line drop of the supply (the ``[supply]`` table).

    Attributes
    ----------
    regulator_droop_pa_s_per_kg : float
        Fall of the regulator's outlet pressure per unit mass flow [Pa/(kg/s)]; 0 = an
        ideal regulator. (0.5 psi at 20 SLPM is 8.6e6 Pa s/kg.)
    line_linear_pa_s_per_kg : float
        Laminar (Poiseuille) pressure drop of the supply line per unit mass flow
        [Pa/(kg/s)]; 0 = none.
    line_quadratic_pa_s2_per_kg2 : float
        Turbulent pressure drop of the supply line per squared mass flow [Pa/(kg/s)^2];
        0 = none.
    """

    regulator_droop_pa_s_per_kg: float = 0.0
    line_linear_pa_s_per_kg: float = 0.0
    line_quadratic_pa_s2_per_kg2: float = 0.0

    def __post_init__(self) -> None:
        for name in ("regulator_droop_pa_s_per_kg", "line_linear_pa_s_per_kg",
                     "line_quadratic_pa_s2_per_kg2"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value < 0):
                raise ParameterError(
                    f"SupplyParams.{name}={value!r}: expected a finite number >= 0 "
                    "(0 switches this part of the supply model off)")

    @property
    def ideal(self) -> bool:
        """Whether the supply holds its set pressure at any flow (all coefficients 0)."""
        return (self.regulator_droop_pa_s_per_kg == 0.0 and self.line_linear_pa_s_per_kg == 0.0
                and self.line_quadratic_pa_s2_per_kg2 == 0.0)

    def linear_pa_s_per_kg(self) -> float:
        """Droop plus laminar line drop, the linear coefficient [Pa/(kg/s)]."""
        return self.regulator_droop_pa_s_per_kg + self.line_linear_pa_s_per_kg


@njit(cache=True, inline="always")
def supply_pressure_pa(set_pa: float, total_flow_kg_s: float, linear_pa_s_per_kg: float,
                       quadratic_pa_s2_per_kg2: float, floor_pa: float) -> float:
    """Pressure delivered at the valve manifold for a total supply flow [Pa abs].

    Parameters
    ----------
    set_pa : float
        Regulator set pressure [Pa abs].
    total_flow_kg_s : float
        Total mass flow drawn from the supply by every inlet valve it feeds [kg/s];
        negative values count as 0.
    linear_pa_s_per_kg : float
        Regulator droop plus laminar line drop [Pa/(kg/s)]
        (:meth:`SupplyParams.linear_pa_s_per_kg`).
    quadratic_pa_s2_per_kg2 : float
        Turbulent line drop [Pa/(kg/s)^2].
    floor_pa : float
        Lowest pressure the supply can deliver (atmospheric) [Pa abs].

    Returns
    -------
    float
        ``max(floor, set - linear * mdot - quadratic * mdot^2)`` [Pa abs]; ``set_pa`` itself
        when ``set_pa <= floor_pa`` (a lost supply).

    Examples
    --------
    >>> supply_pressure_pa(170e3, 0.0, 8.6e6, 0.0, 101e3)
    170000.0
    """
    if set_pa <= floor_pa:
        return set_pa
    q = total_flow_kg_s if total_flow_kg_s > 0.0 else 0.0
    p = set_pa - (linear_pa_s_per_kg + quadratic_pa_s2_per_kg2 * q) * q
    return p if p > floor_pa else floor_pa


@njit(cache=True, inline="always")
def relax_supply_pa(set_pa: float, pa_pa: float, flow_a_kg_s: float, pb_pa: float,
                    flow_b_kg_s: float, linear_pa_s_per_kg: float,
                    quadratic_pa_s2_per_kg2: float, floor_pa: float) -> float:
    """Supply pressure consistent with a flow that depends on it, for one valve or many.

    The inlet flow falls as the supply pressure falls, so the delivered pressure solves
    ``p = supply_pressure_pa(set, mdot(p))``. With the flow taken linear in the supply
    pressure through two evaluations ``(p_a, mdot_a)`` and ``(p_b, mdot_b)`` (a secant),
    the equation is a quadratic in the flow, solved in closed form. One call with the set
    pressure and the probe ``supply_pressure_pa(set, mdot(set))`` (which bracket the
    solution) is a regula-falsi step; a second call through the probe and the first
    result refines it (what :func:`pneuhaptic.sim.gas.port_flows` does: four flow
    evaluations, no loop).

    Parameters
    ----------
    set_pa : float
        Regulator set pressure [Pa abs].
    pa_pa, flow_a_kg_s : float
        First supply pressure [Pa abs] and the total flow the valves draw at it [kg/s].
    pb_pa, flow_b_kg_s : float
        Second supply pressure [Pa abs] and its flow [kg/s].
    linear_pa_s_per_kg, quadratic_pa_s2_per_kg2 : float
        As in :func:`supply_pressure_pa`.
    floor_pa : float
        Lowest deliverable pressure [Pa abs].

    Returns
    -------
    float
        The delivered pressure [Pa abs], at most ``set_pa``.

    Examples
    --------
    >>> relax_supply_pa(170e3, 170e3, 1e-4, 169e3, 0.9e-4, 1e7, 0.0, 101e3)  # doctest: +ELLIPSIS
    169090.9...
    """
    if set_pa <= floor_pa:
        return set_pa
    s = 0.0
    if pa_pa != pb_pa:
        s = max((flow_a_kg_s - flow_b_kg_s) / (pa_pa - pb_pa), 0.0)  # kg/s per Pa
    a = flow_a_kg_s + s * (set_pa - pa_pa)  # the secant's flow at the set pressure
    if a <= 0.0:
        return set_pa
    # q = a - s (lin q + quad q^2)  ->  s quad q^2 + (1 + s lin) q - a = 0
    b = 1.0 + s * linear_pa_s_per_kg
    c2 = s * quadratic_pa_s2_per_kg2
    if c2 > 0.0:
        q = 2.0 * a / (b + math.sqrt(b * b + 4.0 * c2 * a))
    else:
        q = a / b
    return supply_pressure_pa(set_pa, q, linear_pa_s_per_kg, quadratic_pa_s2_per_kg2, floor_pa)


def kg_s_per_slpm() -> float:
    """Mass flow of one standard L/min of air [kg/s] (for converting datasheet curves)."""
    return _KG_S_PER_SLPM
