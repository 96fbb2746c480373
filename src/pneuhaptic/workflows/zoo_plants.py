"""The zoo of plants (issue #26): twins that differ from the default the way real benches do.

Each plant is a TOML file of :class:`~pneuhaptic.sim.params.TwinParams` shipped in
``pneuhaptic/data/zoo/`` (the format of ``pneuhaptic params write``; any of them runs with
``--params``), listed in ``plants.toml`` with a one-line description and its provenance
(``tools/make_zoo.py`` regenerates them). :func:`effective_truth` computes from a plant's
parameters the quantities its identified models stand for, so that identification can be
scored against them (coverage of the intervals, issue #26 part 3):

* gas volume = bladder V0 + the tube's volume;
* each valve's dead time = its pull-in delay (coil rise to the pull-in current, after the
  valve spread) + the tube's transport delay L / c; the outlets' pair opens with its faster
  valve;
* the inlet's Lohm rating at full duty as the flow map sees it: the valve's own rating in
  series with the regulator's droop and the hose, i.e. the rating that passes through the
  set supply pressure the flow the drooping supply delivers, at a bladder pressure of half
  the supply (:data:`INLET_REFERENCE`);
* where each sensor sits (the encoder on the robot's command, the load cell behind its
  dynamics, the pressure tap on the bladder, the valves at the tube's far end).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from scipy import optimize

from ..errors import ParameterError
from ..physics.lee import lee_flow_slpm, temperature_factor
from ..physics.supply import kg_s_per_slpm
from ..sim.params import TwinParams, ValveParams
from ..units import PA_PER_PSI

INLET_REFERENCE = 0.5
"""Bladder gauge pressure, as a fraction of the supply's, at which the inlet's effective
Lohm rating is evaluated [-] (the middle of the inlet flow test's pressure range)."""


@dataclass(frozen=True)
class Plant:
    """One plant of the zoo.

    Attributes
    ----------
    name : str
        Its name (the TOML file's stem).
    description : str
        One line: what differs from the default twin.
    provenance : str
        Where its values come from.
    path : pathlib.Path
        Its TOML file.
    """

    name: str
    description: str
    provenance: str
    path: Path

    def params(self) -> TwinParams:
        """The plant's twin parameters (read from :attr:`path`)."""
        return TwinParams.load(self.path)


def zoo_dir() -> Path:
    """Folder of the zoo's TOML files inside the installed package.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> (zoo_dir() / "plants.toml").exists()
    True
    """
    return Path(str(resources.files("pneuhaptic.data") / "zoo"))


def plants(names: list[str] | None = None) -> list[Plant]:
    """The zoo's plants, in catalogue order, or those named.

    Parameters
    ----------
    names : list of str, optional
        Plant names (default: all).

    Returns
    -------
    list of Plant

    Raises
    ------
    pneuhaptic.errors.ParameterError
        A name that is not in the catalogue (the message lists the known ones).

    Examples
    --------
    >>> len(plants()) >= 8
    True
    """
    folder = zoo_dir()
    catalog = tomllib.loads((folder / "plants.toml").read_text())["plant"]
    every = [Plant(k, v["description"], v["provenance"], folder / v["file"]) for k, v in catalog.items()]
    if names is None:
        return every
    known = {p.name: p for p in every}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ParameterError(f"--plants: unknown plant {unknown[0]!r}; expected some of "
                             f"{', '.join(known)}")
    return [known[n] for n in names]


def _pull_in_s(v: ValveParams) -> float:
    return v.pull_in_delay_s


def inlet_effective_lohm(params: TwinParams, inlet_lohm: float,
                         reference: float = INLET_REFERENCE) -> float:
    """The inlet's full-duty rating in series with the supply's droop and hose [Lohm].

    The rating that, from the *set* supply pressure, passes the flow the valve passes from
    the drooping supply (``P_sup = P_set - (droop + linear) mdot - quadratic mdot^2``,
    solved for the flow it delivers) into a bladder at ``reference`` times the supply's
    gauge pressure. Equal to the valve's rating on an ideal supply.

    Parameters
    ----------
    params : TwinParams
        The plant (supply, atmosphere, temperature, Lee K).
    inlet_lohm : float
        The inlet valve's own rating [Lohm] (after the valve spread).
    reference : float
        Bladder gauge pressure as a fraction of the supply's [-].

    Returns
    -------
    float
    """
    e, s = params.environment, params.supply
    if s.ideal:
        return float(inlet_lohm)
    atm = e.atmosphere_psia
    p_set, p_b = atm + e.supply_psig, atm + reference * e.supply_psig
    f_t = temperature_factor(e.temperature_f)
    lin = s.linear_pa_s_per_kg() / PA_PER_PSI * kg_s_per_slpm()  # psi per SLPM
    quad = s.line_quadratic_pa_s2_per_kg2 / PA_PER_PSI * kg_s_per_slpm() ** 2  # psi per SLPM^2

    def gap(p_sup: float) -> float:
        q = lee_flow_slpm(p_sup, p_b, inlet_lohm, e.lee_k, f_t)
        return p_set - (lin + quad * q) * q - p_sup

    p_sup = optimize.brentq(gap, p_b, p_set, xtol=1e-9)
    q_droop = lee_flow_slpm(p_sup, p_b, inlet_lohm, e.lee_k, f_t)
    q_ideal = lee_flow_slpm(p_set, p_b, inlet_lohm, e.lee_k, f_t)
    return float(inlet_lohm * q_ideal / q_droop)


def effective_truth(params: TwinParams) -> dict[str, Any]:
    """The quantities a plant's identified models stand for (see the module docstring).

    Parameters
    ----------
    params : TwinParams
        The plant.

    Returns
    -------
    dict
        ``gas_volume_ml`` (bladder + tube) with ``bladder_volume_ml`` and ``tube_volume_ml``,
        ``heat_transfer_time_s``, ``inlet`` and ``outlet`` (``lohm``: the inlet's with the
        supply's droop, the outlets' pair in parallel; ``dead_time_ms`` = pull-in + L/c,
        the pair's faster valve; ``pull_in_ms``), ``transport_delay_ms``, ``supply_psig``,
        ``supply_droop_psi_at_20slpm``, ``force_law`` and ``sensors`` (where each sits).
    """
    b, line = params.bladder, params.line
    valves: tuple[ValveParams, ...] = (params.inlet, *params.outlets)
    if params.valve_spread.enabled:
        valves = params.valve_spread.apply(valves)
    inlet, out1, out2 = valves
    delay = line.delay_s
    out_lohm = 1.0 / (1.0 / out1.lohm + 1.0 / out2.lohm)  # conductances add
    droop_psi = (params.supply.linear_pa_s_per_kg() * 20.0 * kg_s_per_slpm()
                 + params.supply.line_quadratic_pa_s2_per_kg2 * (20.0 * kg_s_per_slpm()) ** 2) / PA_PER_PSI
    robot, cell = params.robot, params.load_cell
    if math.isfinite(robot.stiffness_n_per_m):
        where_z = (f"encoder on the robot's command; the plate sits behind {robot.stiffness_n_per_m / 1e3:g} "
                   f"N/mm ({200.0 / robot.stiffness_n_per_m * 1e3:.2f} mm at 200 N)")
    else:
        where_z = "encoder on the robot, rigid: reads the plate's compression"
    if math.isfinite(cell.natural_frequency_hz):
        lag = 2.0 * cell.damping_ratio / (2.0 * math.pi * cell.natural_frequency_hz)
        where_f = (f"load cell at the plate, second order {cell.natural_frequency_hz:g} Hz, zeta "
                   f"{cell.damping_ratio:g} (a ramp lags {lag * 1e3:.2f} ms)")
    else:
        where_f = "load cell at the plate, ideal"
    where_p = ("pressure tap on the bladder; the valves at the far end of "
               f"{line.length_m:g} m of tube" if line.length_m > 0 else
               "pressure tap on the bladder; valves in its manifold")
    return {
        "gas_volume_ml": (b.volume_uncompressed_m3 + line.volume_m3) * 1e6,
        "bladder_volume_ml": b.volume_uncompressed_m3 * 1e6,
        "tube_volume_ml": line.volume_m3 * 1e6,
        "heat_transfer_time_s": b.heat_transfer_time_s,
        "inlet": {"lohm": inlet_effective_lohm(params, inlet.lohm), "valve_lohm": inlet.lohm,
                  "pull_in_ms": _pull_in_s(inlet) * 1e3,
                  "dead_time_ms": (_pull_in_s(inlet) + delay) * 1e3},
        "outlet": {"lohm": out_lohm, "valve_lohm": [out1.lohm, out2.lohm],
                   "pull_in_ms": [_pull_in_s(out1) * 1e3, _pull_in_s(out2) * 1e3],
                   "dead_time_ms": (min(_pull_in_s(out1), _pull_in_s(out2)) + delay) * 1e3},
        "transport_delay_ms": delay * 1e3,
        "supply_psig": params.environment.supply_psig,
        "supply_droop_psi_at_20slpm": droop_psi,
        "force_law": {"eq4_mm_psi": list(b.force_poly_mm_psi),
                      "z3p_n_per_mm3_psi": b.force_z3p_n_per_mm3_psi,
                      "viscoelastic_n_per_m": b.viscoelastic_stiffness_n_per_m},
        "sensors": {"z": where_z, "force": where_f, "pressure": where_p},
    }


__all__ = ["INLET_REFERENCE", "Plant", "effective_truth", "inlet_effective_lohm", "plants",
           "zoo_dir"]
