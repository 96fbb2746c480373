"""Simulation results: unit-suffixed channels, a DataFrame view, CSV and Parquet logs."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


@dataclass
class SimulationResult:
    """Channels of one run sampled at the controller rate.

    Attributes
    ----------
    data : ndarray, shape (n_samples, n_channels)
        Time first, one column per channel.
    channels : tuple of str
        Column names with unit suffixes (``time_s``, ``z_mm``, ``force_N``,
        ``pressure_psi`` gauge, ``flow_lpm`` standard L/min, ``duty_in_pct``, ...). Channels
        without ``_true`` are what the bench's sensors read; ``*_true_*`` are the twin's
        exact values; ``flow_in_lpm``/``flow_out_lpm`` are the true mean flows over each
        sample period.
    metadata : dict
        Parameters, controller and protocol settings of the run (JSON-serialisable).
    """

    data: np.ndarray
    channels: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.data.ndim != 2 or self.data.shape[1] != len(self.channels):
            raise ValueError(f"data shape {self.data.shape} does not match {len(self.channels)} channels")

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.channels.index(name)]
        except ValueError:
            raise KeyError(f"no channel {name!r}; channels are {list(self.channels)}") from None

    def __len__(self) -> int:
        return self.data.shape[0]

    def to_frame(self) -> pd.DataFrame:
        """The channels as a DataFrame (one column per channel)."""
        return pd.DataFrame(self.data, columns=list(self.channels))

    def to_csv(self, path: str | Path) -> Path:
        """Write a CSV log (one header row) and a JSON metadata sidecar ``<path>.json``."""
        path = Path(path)
        from ..io.logs import write_log

        write_log(self.to_frame(), path, metadata=self.metadata)
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write a Parquet log and its JSON metadata sidecar."""
        return self.to_csv(path)  # write_log picks the format from the suffix

    def summary(self) -> dict[str, float]:
        """A few headline numbers of the run."""
        return {
            "duration_s": float(self["time_s"][-1] + (self["time_s"][1] - self["time_s"][0])
                                if len(self) > 1 else 0.0),
            "max_force_N": float(np.max(self["force_true_N"])),
            "max_pressure_psi": float(np.max(self["pressure_true_psi"])),
            "mean_duty_in_pct": float(np.mean(self["duty_in_pct"])),
            "mean_duty_out_pct": float(np.mean(self["duty_out_pct"])),
        }
