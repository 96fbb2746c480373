"""Compression profiles z(t) that the Ankle-Foot-Simulator (AFS) robot imposes.

A profile is piecewise linear in time: knot times [s] and compressions [m]. The robot is
position controlled and stiff compared with the bladder, so the twin imposes z(t) exactly;
the force it measures is the bladder's reaction. Profiles compose with :meth:`Profile.then`.

Examples
--------
The paper's evaluation protocol at 20 mm/s (hold, compress 20 mm, hold, release):

>>> p = Profile.hold(1.0).then(Profile.ramp(20.0, rate_mm_s=20.0)).then(
...     Profile.hold(1.0)).then(Profile.ramp(-20.0, rate_mm_s=20.0))
>>> round(p.duration_s, 3), round(float(p.z_mm_at(2.0)), 3)
(4.0, 20.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..jit import njit


@dataclass(frozen=True)
class Profile:
    """Piecewise-linear compression profile.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Strictly increasing knot times starting at 0 [s].
    z_m : ndarray, shape (n,)
        Compression at each knot [m] (positive compresses the bladder).
    """

    t_s: np.ndarray
    z_m: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float)
        z = np.asarray(self.z_m, dtype=float)
        if t.ndim != 1 or t.shape != z.shape or t.size < 1:
            raise ParameterError(
                f"Profile: expected 1-D time and compression arrays of equal length, found "
                f"shapes {t.shape} and {z.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(z))):
            raise ParameterError("Profile: time and compression must be finite (found NaN/inf)")
        if t[0] != 0.0:
            raise ParameterError(f"Profile: the first knot must be at t = 0 s, found {t[0]}")
        if np.any(np.diff(t) <= 0):
            bad = int(np.argmax(np.diff(t) <= 0)) + 1
            raise ParameterError(
                f"Profile: knot times must increase strictly; knot {bad} at {t[bad]} s follows "
                f"{t[bad - 1]} s")
        if np.any(z < -0.05) or np.any(z > 0.05):
            raise ParameterError(
                f"Profile: compression must lie within +-50 mm, found {z.min() * 1e3:.3g} to "
                f"{z.max() * 1e3:.3g} mm (is the array in mm instead of m?)")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "z_m", z)

    @property
    def duration_s(self) -> float:
        """Time of the last knot [s]."""
        return float(self.t_s[-1])

    def z_mm_at(self, t_s: float | np.ndarray) -> np.ndarray:
        """Compression [mm] at time(s) ``t_s`` (held before 0 and after the end).

        Parameters
        ----------
        t_s : float or ndarray
            Time(s) [s].
        """
        return np.interp(t_s, self.t_s, self.z_m) * 1e3

    def then(self, other: Profile) -> Profile:
        """This profile followed by ``other``, shifted to start where this one ends.

        Parameters
        ----------
        other : Profile
            Read relative to this profile's final compression.
        """
        t = np.concatenate([self.t_s, other.t_s[1:] + self.duration_s])
        z = np.concatenate([self.z_m, other.z_m[1:] - other.z_m[0] + self.z_m[-1]])
        return Profile(t, z)

    # -- constructors ---------------------------------------------------------------------
    @classmethod
    def hold(cls, duration_s: float, z_mm: float = 0.0) -> Profile:
        """Hold a compression.

        Parameters
        ----------
        duration_s : float
            Duration [s], > 0.
        z_mm : float
            Compression [mm].
        """
        if not duration_s > 0:
            raise ParameterError(f"Profile.hold: duration_s={duration_s!r}: expected > 0")
        return cls(np.array([0.0, duration_s]), np.full(2, z_mm * 1e-3))

    @classmethod
    def ramp(cls, distance_mm: float, *, rate_mm_s: float, start_mm: float = 0.0) -> Profile:
        """Move at a constant rate.

        Parameters
        ----------
        distance_mm : float
            Distance [mm], non-zero (negative releases).
        rate_mm_s : float
            Speed [mm/s], > 0.
        start_mm : float
            Starting compression [mm].
        """
        if not rate_mm_s > 0:
            raise ParameterError(f"Profile.ramp: rate_mm_s={rate_mm_s!r}: expected > 0 mm/s")
        if distance_mm == 0:
            raise ParameterError("Profile.ramp: distance_mm must be non-zero")
        dur = abs(distance_mm) / rate_mm_s
        return cls(np.array([0.0, dur]), np.array([start_mm, start_mm + distance_mm]) * 1e-3)

    @classmethod
    def triangle(cls, depth_mm: float, *, rate_mm_s: float, cycles: int = 1,
                 hold_s: float = 0.0) -> Profile:
        """Compress and release at a constant rate, ``cycles`` times.

        Parameters
        ----------
        depth_mm : float
            Depth [mm].
        rate_mm_s : float
            Speed [mm/s], > 0.
        cycles : int
            Number of cycles, >= 1.
        hold_s : float
            Holds before, at the bottom and after each cycle [s] (0: none).
        """
        if cycles < 1:
            raise ParameterError(f"Profile.triangle: cycles={cycles!r}: expected >= 1")
        cycle = cls.ramp(depth_mm, rate_mm_s=rate_mm_s)
        if hold_s > 0:
            cycle = cls.hold(hold_s).then(cycle).then(cls.hold(hold_s))
        cycle = cycle.then(cls.ramp(-depth_mm, rate_mm_s=rate_mm_s))
        out = cycle
        for _ in range(cycles - 1):
            out = out.then(cycle)
        if hold_s > 0:
            out = out.then(cls.hold(hold_s))
        return out

    @classmethod
    def afs_protocol(cls, *, rate_mm_s: float, depth_mm: float = 20.0, cycles: int = 3,
                     hold_s: float = 1.0) -> Profile:
        """The evaluation protocol: hold, compress, hold, release, ``cycles`` times, hold.

        Parameters
        ----------
        rate_mm_s : float
            Speed [mm/s].
        depth_mm : float
            Depth [mm].
        cycles : int
            Number of cycles.
        hold_s : float
            Hold durations [s].
        """
        return cls.triangle(depth_mm, rate_mm_s=rate_mm_s, cycles=cycles, hold_s=hold_s)

    @classmethod
    def sinusoid(cls, *, amplitude_mm: float, frequency_hz: float, duration_s: float,
                 offset_mm: float = 0.0, sample_hz: float = 1000.0) -> Profile:
        """``offset + amplitude sin(2 pi f t)`` sampled at ``sample_hz`` knots.

        Parameters
        ----------
        amplitude_mm : float
            Amplitude [mm].
        frequency_hz : float
            Frequency [Hz], > 0.
        duration_s : float
            Duration [s], > 0.
        offset_mm : float
            Mean compression [mm].
        sample_hz : float
            Knot rate [Hz], > 0.
        """
        if not (frequency_hz > 0 and duration_s > 0 and sample_hz > 0):
            raise ParameterError("Profile.sinusoid: frequency_hz, duration_s and sample_hz must be > 0")
        n = max(2, int(round(duration_s * sample_hz)) + 1)
        t = np.linspace(0.0, duration_s, n)
        z = offset_mm + amplitude_mm * np.sin(2 * np.pi * frequency_hz * t)
        return cls(t, z * 1e-3)

    @classmethod
    def from_array(cls, t_s: np.ndarray | list[float], z_mm: np.ndarray | list[float]) -> Profile:
        """A user's own profile.

        Parameters
        ----------
        t_s : array_like, shape (n,)
            Knot times [s], strictly increasing from 0.
        z_mm : array_like, shape (n,)
            Compressions [mm].
        """
        return cls(np.asarray(t_s, dtype=float), np.asarray(z_mm, dtype=float) * 1e-3)


EPS_T = 1e-12
"""Time tolerance of event and knot comparisons [s]."""


@njit(cache=True, inline="always")
def profile_at(t, kt, kz, seg):
    """Compression and velocity of the piecewise-linear profile at time ``t``.

    Before the first knot and after the last the robot holds.

    Parameters
    ----------
    t : float
        Time [s].
    kt, kz : ndarray, shape (n_knots,)
        Knot times [s] and positions [m].
    seg : ndarray of int64, shape (1,)
        The current segment; only moves forward (updated in place).

    Returns
    -------
    z : float
        Compression [m].
    zdot : float
        Velocity [m/s].
    """
    n = kt.shape[0]
    i = seg[0]
    while i + 1 < n and kt[i + 1] <= t + EPS_T:
        i += 1
    seg[0] = i
    if t < kt[0] or i + 1 >= n:
        return (kz[0] if t < kt[0] else kz[n - 1]), 0.0
    dt = kt[i + 1] - kt[i]
    vel = (kz[i + 1] - kz[i]) / dt
    return kz[i] + vel * (t - kt[i]), vel
