"""The fits the pressure controller needs, from the force, sealed and step logs.

:func:`fit_plant` reads the logs and the bench's settings only
(:class:`~pneuhaptic.procedures.settings.BenchSettings`), never the twin's parameters: the
force model (its dF/dP is the contact area), the sealed-chamber model (V0, the
heat-transfer time, V(z)) and the valves' dead times.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import IdentificationError, PneuhapticWarning
from ..ident.force import PolynomialForceModel
from ..ident.sealed import SealedChamberModel
from ..ident.valve_delay import ValveDelayModel
from ..io.logs import read_log
from ..procedures.settings import BenchSettings


@dataclass
class PlantFits:
    """The fits the pressure controller needs, from the force, sealed and step logs.

    Attributes
    ----------
    force : pneuhaptic.ident.force.PolynomialForceModel
        Eq. 4 (its dF/dP is the contact area).
    volume : pneuhaptic.ident.sealed.SealedChamberModel
        V0, the heat-transfer time and V(z).
    delays : dict
        ``{"in": ValveDelayModel, "out": ValveDelayModel}``.
    """

    force: PolynomialForceModel
    volume: SealedChamberModel
    delays: dict[str, ValveDelayModel]


def fit_plant(paths: dict[str, Path], settings: BenchSettings) -> PlantFits:
    """Fit the force model, the sealed-chamber model and the dead times from their logs.

    Parameters
    ----------
    paths : dict
        Procedure name -> log (``force``, ``sealed``, ``step_in``, ``step_out``).
    settings : pneuhaptic.procedures.settings.BenchSettings
        The bench's settings (the atmosphere [psia]).

    Returns
    -------
    PlantFits
    """
    atm = settings.atmosphere_psia
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        f = read_log(paths["force"], required=["z_mm", "pressure_psi", "force_N"], atmosphere_psia=atm,
                     experiment="force")
        force = PolynomialForceModel().fit(f["z_mm"], f["pressure_psi"], f["force_N"])
        v = read_log(paths["sealed"], required=list(SealedChamberModel.required_columns),
                     atmosphere_psia=atm, experiment="volume")
        volume = SealedChamberModel(atmosphere_psia=atm, force_model=force.model_).fit(
            v, source=str(paths["sealed"]))
        delays = {}
        for valve in ("in", "out"):
            m = ValveDelayModel(valve)
            s = read_log(paths[f"step_{valve}"], required=m.required_columns(), atmosphere_psia=atm)
            delays[valve] = m.fit(s, source=str(paths[f"step_{valve}"]))
    return PlantFits(force, volume, delays)


def supply_from_log(path: Path, frame: Any) -> float:
    """The supply set point a flow log recorded (its ``supply_psi`` column) [psi gauge].

    Parameters
    ----------
    path : pathlib.Path
        The log, for the message.
    frame : pandas.DataFrame
        Its samples.

    Returns
    -------
    float
    """
    if "supply_psi" not in frame.columns or not np.isfinite(frame["supply_psi"]).any():
        raise IdentificationError(f"{path}: no supply_psi column; record the supply regulator's "
                                  "set point [psi gauge] in the flow tests")
    return float(np.nanmedian(frame["supply_psi"].to_numpy(float)))


__all__ = ["PlantFits", "fit_plant", "supply_from_log"]
