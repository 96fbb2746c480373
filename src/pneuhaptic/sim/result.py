"""Simulation results: unit-suffixed channels, a DataFrame view, CSV and Parquet logs.

A run kept in memory holds every sample. A streamed run (``simulate(...,
stream_to=LOG)``) holds only its last chunk (``data``), the per-channel minimum, maximum
and sum over the whole run (``channel_stats``, enough for :meth:`SimulationResult.summary`)
and the path of the log on disk; reading a channel or :meth:`~SimulationResult.to_frame`
reads that log back.

A run whose integrator fails (a step that would put NaN or inf into the true state, or a
pressure or an air mass that is not positive) stops at that tick: :func:`numerical_failure`
describes it, and :class:`NumericalFailure` carries the description and what was recorded
before it.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from .. import __version__
from ..errors import PneuhapticError
from .layouts import STATE

if TYPE_CHECKING:
    from .backend import BenchSetup
    from .params import TwinParams
    from .profiles import Profile


class ChannelStats:
    """Running minimum, maximum and sum of every channel, updated chunk by chunk.

    Parameters
    ----------
    n_channels : int
        Channels per row.
    """

    def __init__(self, n_channels: int) -> None:
        self.min = np.full(n_channels, np.inf)
        self.max = np.full(n_channels, -np.inf)
        self.sum = np.zeros(n_channels)
        self.n = 0
        self.first_dt = 0.0

    def update(self, rows: np.ndarray) -> None:
        """Fold a chunk in.

        Parameters
        ----------
        rows : ndarray, shape (n, n_channels)
            Samples, time first.
        """
        if rows.shape[0] == 0:
            return
        if self.n == 0 and rows.shape[0] > 1:
            self.first_dt = float(rows[1, 0] - rows[0, 0])
        np.minimum(self.min, rows.min(axis=0), out=self.min)
        np.maximum(self.max, rows.max(axis=0), out=self.max)
        self.sum += rows.sum(axis=0)
        self.n += rows.shape[0]


@dataclass
class SimulationResult:
    """Channels of one run sampled at the controller rate.

    Attributes
    ----------
    data : ndarray, shape (n_samples, n_channels)
        Time first, one column per channel: every sample, or for a streamed run only the
        last chunk (see ``path``).
    channels : tuple of str
        Column names with unit suffixes (``time_s``, ``z_mm``, ``force_N``,
        ``pressure_psi`` gauge, ``flow_lpm`` standard L/min, ``duty_in_pct``, ...). Channels
        without ``_true`` are what the bench's sensors read; ``*_true_*`` are the twin's
        exact values; ``flow_in_lpm``/``flow_out_lpm`` are the true mean flows over each
        sample period.
    metadata : dict
        Parameters, controller and protocol settings of the run (JSON-serialisable).
    path : Path or None
        The log on disk of a streamed run whose samples are not all in ``data``.
    stats : ChannelStats or None
        Minimum, maximum and sum per channel over the whole streamed run.
    """

    data: np.ndarray
    channels: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    stats: ChannelStats | None = None

    def __post_init__(self) -> None:
        if self.data.ndim != 2 or self.data.shape[1] != len(self.channels):
            raise ValueError(f"data shape {self.data.shape} does not match {len(self.channels)} channels")

    @property
    def in_memory(self) -> bool:
        """Whether ``data`` holds every sample of the run."""
        return self.path is None

    @property
    def n_samples(self) -> int:
        """Samples of the whole run."""
        return self.data.shape[0] if self.stats is None else self.stats.n

    def _all(self) -> np.ndarray:
        if self.path is None:
            return self.data
        from ..io.logs import read_log

        return read_log(self.path)[list(self.channels)].to_numpy()

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            i = self.channels.index(name)
        except ValueError:
            raise KeyError(f"no channel {name!r}; channels are {list(self.channels)}") from None
        return self._all()[:, i]

    def __len__(self) -> int:
        return self.n_samples

    def to_frame(self) -> pd.DataFrame:
        """The channels as a DataFrame (one column per channel; a streamed run's is read from
        its log)."""
        return pd.DataFrame(self._all(), columns=list(self.channels))

    def to_csv(self, path: str | Path) -> Path:
        """Write a CSV log (one header row) and a JSON metadata sidecar ``<path>.json``.

        Parameters
        ----------
        path : str or Path
            Destination (``.csv``; ``.parquet`` writes Parquet).

        Returns
        -------
        Path
        """
        path = Path(path)
        from ..io.logs import write_log

        write_log(self.to_frame(), path, metadata=self.metadata)
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write a Parquet log and its JSON metadata sidecar.

        Parameters
        ----------
        path : str or Path
            Destination (``.parquet``).

        Returns
        -------
        Path
        """
        return self.to_csv(path)  # write_log picks the format from the suffix

    def summary(self) -> dict[str, float]:
        """A few headline numbers of the run (from ``stats`` for a streamed run)."""
        st = self.stats
        if st is None:
            st = ChannelStats(len(self.channels))
            st.update(self.data)
        if st.n == 0:
            return {"duration_s": 0.0}
        idx = self.channels.index
        return {
            "duration_s": float(st.max[0] + st.first_dt if st.n > 1 else 0.0),
            "max_force_N": float(st.max[idx("force_true_N")]),
            "max_pressure_psi": float(st.max[idx("pressure_true_psi")]),
            "mean_duty_in_pct": float(st.sum[idx("duty_in_pct")] / st.n),
            "mean_duty_out_pct": float(st.sum[idx("duty_out_pct")] / st.n),
        }


_LOG_CHANNEL = {"pressure_pa": "pressure_true_psi", "meter_slpm": "flow_lpm",
                "mass_in_kg": "flow_in_lpm", "mass_out_kg": "flow_out_lpm",
                "visco_n": "force_true_N", "hysteresis": "force_true_N", "defl_m": "z_true_mm",
                "mass_kg": "temperature_K"}
"""The log channel each integrated state field shows up in."""


def numerical_failure(time_s: float, bad: int, bladder: int | None = None) -> dict[str, Any]:
    """The description of a run stopped by a numerical failure.

    Parameters
    ----------
    time_s : float
        Start of the tick whose integration failed [s] (the last finite state is inside
        it).
    bad : int
        The bit mask ``1 << Y.<field>`` the loop returned (:func:`~pneuhaptic.sim.tick.tick`).
    bladder : int, optional
        The bladder's index in a batch.

    Returns
    -------
    dict
        ``reason``, ``time_s``, ``state_fields`` (the ``STATE`` fields that failed),
        ``channels`` (the log channels they show in), ``message`` (one line) and, in a
        batch, ``bladder``.
    """
    fields = [f for f in STATE.fields if bad & (1 << STATE.offset(f))]
    channels = sorted({_LOG_CHANNEL.get(f, f) for f in fields})
    who = "" if bladder is None else f"bladder {bladder}: "
    message = (f"{who}numerical failure at t = {time_s:.6g} s: the integrator's step would make "
               f"the true state non-finite or non-physical in {', '.join(fields)} (log channel "
               f"{', '.join(channels)}); the run stopped there (a slower or smoother profile, or "
               f"a smaller max_step_s, may integrate)")
    where = {} if bladder is None else {"bladder": int(bladder)}
    return {"reason": "numerical failure", "time_s": float(time_s), "state_fields": fields,
            "channels": channels, "message": message, **where}


class NumericalFailure(PneuhapticError, ArithmeticError):
    """A run stopped because its integrator failed (the message is one line).

    Parameters
    ----------
    failure : dict
        :func:`numerical_failure`'s description.
    result : object, optional
        What the run recorded up to the failure (a :class:`SimulationResult`, or a batch's
        ``BatchResult``), its metadata's ``"failure"`` the description.
    """

    def __init__(self, failure: dict[str, Any], result: Any = None) -> None:
        super().__init__(failure["message"])
        self.failure = failure
        self.result = result


def run_metadata(params: TwinParams, controller_meta: dict, setup: BenchSetup, seed: int,
                 profile: Profile, extra: dict | None) -> dict:
    """The metadata every twin run records (software, seed, controller, setup, profile, params).

    Parameters
    ----------
    params : TwinParams
        The twin.
    controller_meta : dict
        The controller's own metadata.
    setup : BenchSetup
        Plumbing and faults.
    seed : int
        Noise seed.
    profile : Profile
        Compression z(t).
    extra : dict or None
        Further entries.

    Returns
    -------
    dict
        JSON-serialisable.
    """
    meta = {
        "software": f"pneuhaptic {__version__}",
        "backend": "twin",
        "started_unix_s": time.time(),
        "seed": seed,
        "controller": controller_meta,
        "setup": {**asdict(setup), "faults": [f.to_dict() for f in setup.faults]},
        "profile": {"n_knots": int(profile.t_s.size), "duration_s": profile.duration_s,
                    "max_z_mm": float(profile.z_m.max() * 1e3)},
        "params": params.to_dict(),
    }
    if extra:
        meta.update(extra)
    return meta


__all__ = ["ChannelStats", "NumericalFailure", "SimulationResult", "numerical_failure",
           "run_metadata"]
