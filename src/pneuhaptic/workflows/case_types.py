"""The cases of the closed-loop evaluation and their results (Table 1's cells)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pandas as pd

from ..terrain.curves import TerrainCurve

CURVES = ("C1", "C2", "C3", "C4")
Law = Literal["smc-paper", "smc", "pd", "cascade"]
"""Controller names (:data:`pneuhaptic.workflows.controllers.CONTROLLERS`)."""


@dataclass(frozen=True)
class EvaluationCase:
    """One curve at one rate.

    Attributes
    ----------
    curve : pneuhaptic.terrain.curves.TerrainCurve
        Desired force-compression curve.
    rate_mm_s : float
        Compression and release rate [mm/s].
    law : str
        Controller: ``"smc-paper"``, ``"smc"`` (sound sliding mode), ``"pd"`` or
        ``"cascade"`` (:mod:`pneuhaptic.workflows.controllers`).
    cycles : int
        Compression cycles.
    hold_s : float
        Holds before, at the bottom of and after each compression [s].
    depth_mm : float
        Compression depth [mm].
    seed : int
        Sensor noise seed.
    faults : tuple of pneuhaptic.sim.faults.Fault
        Faults injected into the twin.
    """

    curve: TerrainCurve
    rate_mm_s: float
    law: Law = "smc"
    cycles: int = 3
    hold_s: float = 1.0
    depth_mm: float = 20.0
    seed: int = 0
    faults: tuple = ()


@dataclass
class CaseResult:
    """Tracking statistics and the log of one case.

    Attributes
    ----------
    curve : str
        Curve name.
    rate_mm_s : float
        Compression rate [mm/s].
    mean_n, std_n : float
        Mean and standard deviation of ``|F - F_des|`` inside the workspace [N].
    n_samples : int
        Samples counted.
    frame : pandas.DataFrame
        The run's log (time_s, z_mm, force_N, force_des_N, q_des_lpm, ...).
    metadata : dict
        The run's metadata (controller, parameters, fault events).
    metrics : dict
        Chatter and cost (:func:`pneuhaptic.workflows.metrics.run_metrics`):
        ``reversals_per_s`` [1/s], ``air_std_l`` [standard L per cycle], ``peak_psi``
        [psi gauge], ``rho_clipped_fraction`` [-].
    """

    curve: str
    rate_mm_s: float
    mean_n: float
    std_n: float
    n_samples: int
    frame: pd.DataFrame
    metadata: dict
    metrics: dict = field(default_factory=dict)

    def stats(self) -> dict:
        """The Table 1 cell as JSON (with fault events when faults were injected)."""
        out = {"mean_N": self.mean_n, "std_N": self.std_n, "n_samples": self.n_samples,
               **self.metrics}
        if "events" in self.metadata:
            out["events"] = self.metadata["events"]
        return out


__all__ = ["CURVES", "CaseResult", "EvaluationCase", "Law"]
