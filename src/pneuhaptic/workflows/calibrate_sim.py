"""Run replays on candidate twins: many parameter sets per call through the batch loop.

Every replay runs all candidates at once through
:func:`~pneuhaptic.sim.simulate.simulate_batch` (one thread per core), recording exactly
the compared log channel (the measured force, the measured pressure, the flow meter's
reading, ...). A sealed compression runs without the relief valve and with the actuator
limit at the transducer's range, as :func:`~pneuhaptic.procedures.catalog.volume_test` does,
with nobody on the device. Every candidate runs with the same noise seed, as a single run
of each would.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..control.openloop import OpenLoop
from ..errors import LogFormatError
from ..sim.backend import bench_actuator
from ..sim.params import TwinParams
from ..sim.relief import without_relief
from ..sim.simulate import simulate_batch
from .calibrate_replay import Replay


def quiet(params: TwinParams) -> TwinParams:
    """The twin with noise-free sensors (resolution kept): the deterministic model run.

    Parameters
    ----------
    params : TwinParams
        Twin parameters.

    Returns
    -------
    TwinParams
    """
    s = dataclasses.replace(params.sensors, force_noise_n=0.0, pressure_noise_psi=0.0,
                            z_noise_mm=0.0, flow_noise_lpm=0.0)
    return params.replace(sensors=s)


def check_rate(replay: Replay, params: TwinParams, source: str) -> None:
    """Refuse a log whose sample rate is not the twin's.

    Parameters
    ----------
    replay : Replay
        A segment of the log.
    params : TwinParams
        The twin (``sensors.sample_rate_hz`` [Hz]).
    source : str
        File name for the error.
    """
    if replay.n < 3:
        raise LogFormatError(f"{source}: a segment of {replay.n} samples; expected a recording "
                             "of at least 3 samples per segment")
    dt = float(np.median(np.diff(replay.time_s)))
    fs = params.sensors.sample_rate_hz
    if abs(dt * fs - 1.0) > 0.01:
        raise LogFormatError(
            f"{source}: column time_s: samples every {dt * 1e3:.4g} ms, expected the twin's "
            f"{1e3 / fs:.4g} ms ({fs:g} Hz); record at {fs:g} Hz or read with --resample-hz {fs:g}")


def run_replay(replay: Replay, params_list: Sequence[TwinParams], *, seed: int = 0) -> np.ndarray:
    """The compared channel of ``replay`` run on every candidate twin.

    Parameters
    ----------
    replay : Replay
        The segment to run.
    params_list : sequence of TwinParams
        Candidate twins (all with the log's sample rate).
    seed : int
        Sensor noise seed (the candidates are usually :func:`quiet`).

    Returns
    -------
    ndarray, shape (len(params_list), replay.n)
        The channel [its log unit], one row per candidate.
    """
    fs = params_list[0].sensors.sample_rate_hz
    n = replay.n
    ctrl = OpenLoop(replay.duty_in_pct, replay.duty_out_pct).build(fs, n)
    runs = list(params_list)
    actuators = None
    if replay.sealed:
        runs = [without_relief(p) for p in params_list]
        actuators = [bench_actuator(s, hard_limit_psig=0.9 * s.sensors.pressure_max_psig)
                     for s in runs]
    res = simulate_batch(replay.profile, [ctrl] * len(runs), runs, setup=replay.setup,
                         duration_s=n / fs, seed=[seed] * len(runs), channels=(replay.channel,),
                         actuators=actuators, person_on_device=not replay.sealed)
    return res[replay.channel][:, :n]


__all__ = ["check_rate", "quiet", "run_replay"]
