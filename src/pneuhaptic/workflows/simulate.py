"""``simulate``: an open-loop run of the twin under an imposed compression profile."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Literal

from ..errors import PneuhapticError
from ..sim.params import TwinParams
from ..sim.profiles import Profile

if TYPE_CHECKING:
    from ..sim.result import SimulationResult

ProfileKind = Literal["ramp", "triangle", "afs", "hold", "sine", "file"]
PROFILES: tuple[str, ...] = ("ramp", "triangle", "afs", "hold", "sine", "file")


def make_profile(kind: str, *, depth_mm: float = 20.0, rate_mm_s: float = 20.0, cycles: int = 1,
                 hold_s: float = 0.0, hold_at_depth: bool = False, frequency_hz: float = 1.0,
                 duration_s: float | None = None, profile_file: str | Path | None = None) -> Profile:
    """The compression profile the AFS robot imposes.

    Parameters
    ----------
    kind : {"ramp", "triangle", "afs", "hold", "sine", "file"}
        Profile shape.
    depth_mm : float
        Compression depth [mm] (sine: peak-to-peak).
    rate_mm_s : float
        Compression rate [mm/s] (ramp, triangle, afs).
    cycles : int
        Cycles of triangle and afs profiles.
    hold_s : float
        Holds of triangle and afs profiles [s].
    hold_at_depth : bool
        Hold at ``depth_mm`` instead of 0 mm (hold).
    frequency_hz : float
        Sine frequency [Hz].
    duration_s : float, optional
        Duration [s] of hold (default 2) and sine (default 5); a ramp is extended by a hold.
    profile_file : str or pathlib.Path, optional
        Log with ``time_s`` and ``z_mm`` (file).

    Returns
    -------
    pneuhaptic.sim.profiles.Profile
    """
    if kind == "ramp":
        prof = Profile.ramp(depth_mm, rate_mm_s=rate_mm_s)
        if duration_s and duration_s > prof.duration_s:
            prof = prof.then(Profile.hold(duration_s - prof.duration_s))
        return prof
    if kind == "triangle":
        return Profile.triangle(depth_mm, rate_mm_s=rate_mm_s, cycles=cycles, hold_s=hold_s)
    if kind == "afs":
        return Profile.afs_protocol(rate_mm_s=rate_mm_s, depth_mm=depth_mm, cycles=cycles,
                                    hold_s=hold_s)
    if kind == "hold":
        return Profile.hold(duration_s or 2.0, depth_mm if hold_at_depth else 0.0)
    if kind == "sine":
        return Profile.sinusoid(amplitude_mm=depth_mm / 2, offset_mm=depth_mm / 2,
                                frequency_hz=frequency_hz, duration_s=duration_s or 5.0)
    if kind == "file":
        if not profile_file:
            raise PneuhapticError("--profile file needs --profile-file CSV with time_s and z_mm")
        from ..io.logs import read_log

        frame = read_log(profile_file, required=["time_s", "z_mm"])
        t = frame["time_s"].to_numpy() - frame["time_s"].iloc[0]
        return Profile.from_array(t, frame["z_mm"].to_numpy())
    raise PneuhapticError(f"unknown profile {kind!r}: expected one of {', '.join(PROFILES)}")


def run(profile: Profile, *, duty_in_pct: float = 0.0, duty_out_pct: float = 0.0,
        params: TwinParams | None = None, initial_psig: float = 0.0,
        duration_s: float | None = None, seed: int = 0, out: str | Path | None = None) -> SimulationResult:
    """Run the twin with constant valve duties under ``profile``.

    Parameters
    ----------
    profile : pneuhaptic.sim.profiles.Profile
        Imposed compression.
    duty_in_pct, duty_out_pct : float
        Inlet and outlet valve duties [%].
    params : pneuhaptic.sim.params.TwinParams, optional
        Twin parameters (default: the calibrated bench).
    initial_psig : float
        Initial bladder pressure [psi gauge].
    duration_s : float, optional
        Simulated time [s] (default: the profile's).
    seed : int
        Sensor noise seed.
    out : str or pathlib.Path, optional
        Log to stream to (.csv or .parquet, with a .json sidecar); memory then stays
        bounded (one chunk) however long the run.

    Returns
    -------
    pneuhaptic.sim.result.SimulationResult
        The run (``summary()``, ``to_frame()``, ``n_samples``); streamed, it holds the last
        chunk and per-channel statistics, and reads the log back on ``to_frame()``.
    """
    from ..control.openloop import OpenLoop
    from ..sim.simulate import BenchSetup, simulate

    params = TwinParams() if params is None else params
    fs = params.sensors.sample_rate_hz
    duration = duration_s or profile.duration_s
    ctrl = OpenLoop(duty_in_pct, duty_out_pct).build(fs, 1)  # constant duties: one sample holds
    return simulate(profile, ctrl, params=params, setup=BenchSetup(initial_psig=initial_psig),
                    duration_s=duration, seed=seed, metadata={"command": "simulate"},
                    stream_to=out)


__all__ = ["PROFILES", "ProfileKind", "make_profile", "run"]
