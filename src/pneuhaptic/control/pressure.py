"""Closed-loop pressure controller (the bandwidth sweep of the paper's Fig. 8).

A PI law on the measured gauge pressure whose output is a desired flow, allocated to the
valves by the identified maps (:mod:`.allocation`):

    Q_des = (V / (n P)) * (w_c e + w_i integral e dt)

so that the loop gain is the crossover ``w_c`` [rad/s] whatever the pressure and volume
(``dP/dt = n P / V * Q`` for a bladder at rest). The reference is a table of samples.

Tuning (:func:`tune_crossover`): the loop's dead time is the PWM sample-and-hold (half a
period on average) plus the valve's pull-in delay; the crossover is placed where that dead
time leaves a phase margin of 60 degrees, ``w_c = (90 - 60) deg / tau_dead``, with the
integral corner at 5 % of w_c. One rule for every PWM frequency: lower frequencies have
more dead time and get proportionally lower gains, which is why the bandwidth falls with
the PWM frequency (Fig. 8). The paper does not document its pressure controller ("tuned for
the best possible performance to a step input"); the margin of 60 degrees is the one for
which the 40 Hz sweep on the twin, with flow maps identified at 40 Hz, gives the paper's
7.3 Hz (58 degrees give 7.9 Hz, 66 degrees 5.6 Hz), i.e. this constant is calibrated on
Fig. 8; the twin's physical parameters are not. The 10 and 25 Hz results (4.0 and 6.0 Hz)
are then predictions. The response is sensitive to the flow maps: the minimum air pulse
the valves pass just past their dead band sets the loop gain for small errors.
Integration stops while the valves are saturated (no wind-up).

Parameter array: [n_ref, dt_ref, w_c, w_i, volume_m3, n_poly, p_atm_pa, <allocation 11>,
reference samples [Pa gauge]...]. State: [integral].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import ParameterError
from ..models.flow import AllocationParams
from ..units import PA_PER_PSI
from .allocation import A, allocate, pack_allocation
from .base import CompiledController

_HEAD = 7


@njit(cache=True, inline="always")
def pressure_pi_step(t, meas, params, state, out):
    """PI pressure law (see module doc)."""
    n_ref = int(params[0])
    k = int(t / params[1] + 0.5)
    if k >= n_ref:
        k = n_ref - 1
    ref = params[_HEAD + A.SIZE + k]
    p_g = meas[2]
    p_abs = p_g + params[6]
    e = ref - p_g
    scale = params[4] / (params[5] * p_abs)
    q = scale * (params[2] * e + params[3] * state[0])
    allocate(q, p_abs, params, _HEAD, out)
    saturated = (out[0] >= 1.0 and e > 0.0) or (out[1] >= 1.0 and e < 0.0)
    if not saturated:
        state[0] += e * params[1]
    out[2] = q


def tune_crossover(pwm_hz: float, pull_in_delay_s: float = 3.0e-3,
                   phase_margin_deg: float = 60.0) -> float:
    """Crossover [rad/s] that leaves ``phase_margin_deg`` after the dead time's phase lag.

    The loop is an integrator (90 deg) plus dead time ``1/(2 f_pwm) + pull-in delay``;
    the crossover is where the dead time costs ``90 - phase_margin_deg`` degrees.
    """
    tau = 0.5 / pwm_hz + pull_in_delay_s
    return math.radians(90.0 - phase_margin_deg) / tau



@dataclass(frozen=True)
class PressureController:
    """PI pressure tracking of a sampled reference.

    Attributes
    ----------
    reference_psig : array_like
        Desired gauge pressure [psi], one value per sample.
    crossover_rad_s : float
        Loop crossover w_c [rad/s]; see :func:`tune_crossover`.
    integral_ratio : float
        w_i / w_c^2 ... expressed as the integral corner relative to w_c [-].
    volume_m3 : float
        Volume the law assumes (uncompressed bladder) [m^3].
    polytropic_exponent : float
    allocation : AllocationParams
    """

    reference_psig: np.ndarray
    crossover_rad_s: float
    integral_ratio: float = 0.05
    volume_m3: float = 70e-6
    polytropic_exponent: float = 1.4
    allocation: AllocationParams = field(default_factory=AllocationParams)

    def build(self, sample_rate_hz: float) -> CompiledController:
        """Kernel at ``sample_rate_hz`` [Hz]."""
        ref = np.atleast_1d(np.asarray(self.reference_psig, dtype=float))
        if not np.all(np.isfinite(ref)):
            raise ParameterError("PressureController.reference_psig: expected finite pressures")
        if not self.crossover_rad_s > 0:
            raise ParameterError(
                f"PressureController.crossover_rad_s={self.crossover_rad_s!r}: expected > 0")
        w_c = self.crossover_rad_s
        w_i = (self.integral_ratio * w_c) * w_c
        head = np.array([ref.size, 1.0 / sample_rate_hz, w_c, w_i, self.volume_m3,
                         self.polytropic_exponent,
                         self.allocation.atmosphere_psia * PA_PER_PSI])
        params = np.concatenate([head, pack_allocation(self.allocation), ref * PA_PER_PSI])
        meta = {"kind": "pressure-pi", "crossover_rad_s": w_c, "integral_rad_s": w_i / w_c}
        return CompiledController(pressure_pi_step, params, np.zeros(1), "pressure-pi", meta)
