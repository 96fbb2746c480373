"""A controller run on a backend: the twin in-process, a serial device, or the emulator over
an in-memory link in emulator time.

The controller is the compiled impedance controller (:class:`~pneuhaptic.control.smc.
ForceController`) built as the evaluation builds it (:func:`~pneuhaptic.workflows.cases.
run_case`): the paper's gains for the curve and rate, the models it is given, the bench's
PWM rate. The compression profile is the evaluation's (hold 1 s, 20 mm at the rate, hold,
release, three cycles), imposed by the twin (or the emulator, from its handshake on).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..control.base import CompiledController
from ..control.smc import ForceController, paper_gains
from ..io.writers import StreamingLog
from ..models.controller import ControllerModels
from ..models.workspace import Workspace
from ..sim.backend import BenchSetup, TwinBackend
from ..sim.params import TwinParams
from ..sim.profiles import Profile
from ..terrain.curves import TerrainCurve
from ..workflows.cases import as_curve, tracking_stats
from .emulator import Emulator
from .host import SerialBackend
from .links import LinkFault, LoopbackPair
from .realtime import CHANNELS, EmulatedClock, run_loop


def build_controller(curve: str | TerrainCurve, rate_mm_s: float, params: TwinParams,
                     models: ControllerModels) -> CompiledController:
    """The evaluation's controller for a curve and rate.

    Parameters
    ----------
    curve : str or TerrainCurve
        Curve name, file or curve.
    rate_mm_s : float
        Compression rate [mm/s] (selects the paper's gains).
    params : TwinParams
        The bench (its PWM rate and sample rate).
    models : ControllerModels
        The controller's identified models.

    Returns
    -------
    CompiledController
    """
    c = as_curve(curve)
    beta0, mu = paper_gains(c.name, rate_mm_s)
    ctrl = ForceController(c, models=models, beta0_m3_s=beta0, mu_n=mu, pwm_hz=params.pwm_hz)
    return ctrl.build(params.sensors.sample_rate_hz)


def afs_profile(rate_mm_s: float) -> Profile:
    """The evaluation's compression profile at a rate (three 20 mm cycles, 1 s holds).

    Parameters
    ----------
    rate_mm_s : float
        Compression rate [mm/s].

    Returns
    -------
    Profile
    """
    return Profile.afs_protocol(rate_mm_s=rate_mm_s, depth_mm=20.0, cycles=3, hold_s=1.0)


@dataclass
class RunResult:
    """A controller run on a backend.

    Attributes
    ----------
    frame : pandas.DataFrame
        The host's log (:data:`.realtime.CHANNELS`).
    timing : dict
        Loop timing figures [us] and deadline misses.
    mean_n, std_n : float
        Mean and std of ``|F - F_des|`` inside the workspace [N] (as the evaluation).
    n_samples : int
        Samples counted.
    events : dict
        Host-detected link events by kind (serial backends).
    backend : object
        The backend (for inspection).
    emulator : Emulator or None
        The emulator, in emulator-time runs.
    """

    frame: pd.DataFrame
    timing: dict[str, float]
    mean_n: float
    std_n: float
    n_samples: int
    events: dict[str, int] = field(default_factory=dict)
    backend: Any = None
    emulator: Any = None

    def report(self) -> dict[str, Any]:
        """The run's figures as JSON.

        Returns
        -------
        dict
            Timing figures, ``mean_N``, ``std_N``, ``n_samples`` and ``link_events``.
        """
        return {**self.timing, "mean_N": self.mean_n, "std_N": self.std_n,
                "n_samples": self.n_samples, "link_events": self.events}


def run_on(backend: Any, controller: CompiledController, duration_s: float, clock: Any,
           models: ControllerModels, *, out: str | Path | None = None,
           metadata: dict | None = None, emulator: Any = None) -> RunResult:
    """Run the controller on a backend for ``duration_s`` and compute the tracking figures.

    Parameters
    ----------
    backend : Backend
        Twin or serial (connected).
    controller : CompiledController
        The controller.
    duration_s : float
        Run length [s].
    clock : object
        The loop's clock.
    models : ControllerModels
        For the workspace of the statistics.
    out : str or pathlib.Path, optional
        Stream the log here (``.csv`` or ``.parquet``).
    metadata : dict, optional
        The log's sidecar content.
    emulator : Emulator, optional
        Kept in the result.

    Returns
    -------
    RunResult
    """
    n = int(round(duration_s / backend.sample_period_s))
    log = None
    if out is not None:
        log = StreamingLog(out, CHANNELS, dict(metadata or {}, experiment="run",
                                               controller=controller.metadata))
    rows, tim = run_loop(backend, controller, n, clock, log=log)
    frame = pd.DataFrame(rows, columns=list(CHANNELS))
    ws = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
    mean, std, count = tracking_stats(frame, ws)
    events = backend.event_counts() if hasattr(backend, "event_counts") else {}
    if log is not None:
        log.metadata.update(timing=tim, mean_N=mean, std_N=std, link_events=events)
        log.finish()
    return RunResult(frame, tim, mean, std, count, events, backend, emulator)


def run_emulated(curve: str | TerrainCurve = "C3", rate_mm_s: float = 8.0, duration_s: float = 20.0,
                 *, faults: tuple[LinkFault, ...] | list[LinkFault] = (), seed: int = 0,
                 params: TwinParams | None = None, models: ControllerModels | None = None,
                 keep_frames: bool = False) -> RunResult:
    """The serial backend against the emulator over an in-memory link, in emulator time.

    Parameters
    ----------
    curve : str or TerrainCurve
        Curve.
    rate_mm_s : float
        Compression rate [mm/s].
    duration_s : float
        Run length [s].
    faults : sequence of LinkFault
        Link faults (device time).
    seed : int
        Sensor noise seed of the twin.
    params : TwinParams, optional
        The twin.
    models : ControllerModels, optional
        The controller's models (default: the paper's).
    keep_frames : bool
        Keep every frame sent and taken (for checks).

    Returns
    -------
    RunResult
        With the emulator (its ``applied`` duties and the twin's true channels).
    """
    params = TwinParams() if params is None else params
    models = ControllerModels() if models is None else models
    pair = LoopbackPair()
    emu = Emulator(pair.device, afs_profile(rate_mm_s), params=params,
                   duration_s=duration_s + 0.05, seed=seed, faults=tuple(faults),
                   keep_frames=keep_frames)
    clock = EmulatedClock(emu)
    host = SerialBackend(pair.host, clock, name="emulator", keep_frames=keep_frames)
    host.connect()
    ctrl = build_controller(curve, rate_mm_s, params, models)
    return run_on(host, ctrl, duration_s, clock, models, emulator=emu)


def twin_backend(rate_mm_s: float, duration_s: float, params: TwinParams, seed: int = 0) -> TwinBackend:
    """The twin in-process as the backend, under the evaluation's profile.

    Parameters
    ----------
    rate_mm_s : float
        Compression rate [mm/s].
    duration_s : float
        Run length [s].
    params : TwinParams
        The twin.
    seed : int
        Sensor noise seed.

    Returns
    -------
    TwinBackend
    """
    return TwinBackend(params, afs_profile(rate_mm_s), setup=BenchSetup(), duration_s=duration_s,
                       seed=seed)


def true_pressure_max_psig(result: RunResult) -> float:
    """Highest true gauge pressure of the twin behind a run [psi].

    Parameters
    ----------
    result : RunResult
        An emulator-time run.

    Returns
    -------
    float
    """
    return float(np.max(result.emulator.true_pressure_psig()))
