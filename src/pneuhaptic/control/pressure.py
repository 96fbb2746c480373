"""Closed-loop pressure controller (the bandwidth sweep of the paper's Fig. 8).

A PI law on the measured gauge pressure whose output is a desired flow, allocated to the
valves by the identified maps (:mod:`.allocation`):

    Q_des = (V / (n P)) * (w_c e + w_i integral e dt)

so that the loop gain is the crossover ``w_c`` [rad/s] whatever the pressure and volume
(``dP/dt = n P / V * Q`` for a bladder at rest). The reference is a table of samples.

Tuning (:func:`tune_crossover`): the loop's dead time is the PWM sample-and-hold (half a
period on average) plus the inlet valve's dead time, measured by a step test
(:class:`~pneuhaptic.ident.valve_delay.ValveDelayModel`); the crossover is placed where that
dead time leaves a phase margin of 60 degrees, ``w_c = (90 - 60) deg / tau_dead``, with the
integral corner at 5 % of w_c. One rule for every PWM frequency: lower frequencies have
more dead time and get proportionally lower gains, which is why the bandwidth falls with
the PWM frequency (Fig. 8). The paper does not document its pressure controller ("tuned for
the best possible performance to a step input"); the margin of 60 degrees is the one for
which the 40 Hz sweep on the twin, with flow maps identified at 40 Hz, gives the paper's
7.3 Hz (58 degrees give 7.9 Hz, 66 degrees 5.6 Hz), i.e. this constant is calibrated on
Fig. 8; the twin's physical parameters are not. The volume and the dead time the law uses
are identified from logs (a sealed compression and a step test) and passed explicitly,
never read from the twin's parameters. The 10 and 25 Hz results (4.0 and 6.0 Hz)
are then predictions. The response is sensitive to the flow maps: the minimum air pulse
the valves pass just past their dead band sets the loop gain for small errors.
Integration stops while the valves are saturated (no wind-up).

Parameter array: :func:`pi_params_layout` (enum :data:`R`): the reference length and
sample period, the gains, the assumed volume and exponent, the atmosphere, the allocation
(:data:`~pneuhaptic.control.allocation.ALLOC`) and the reference samples [Pa gauge], last.
State: :data:`PI_STATE` (the error integral [Pa s]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..jit import njit
from ..layout import Layout
from ..models.flow import AllocationParams
from ..models.volume import AIR_HEAT_CAPACITY_RATIO
from ..units import PA_PER_PSI
from .allocation import ALLOC, allocate, pack_allocation
from .base import CompiledController
from .signals import C, M


def pi_params_layout(n_ref: int) -> Layout:
    """Layout of the :class:`PressureController` parameter array.

    Parameters
    ----------
    n_ref : int
        Number of reference samples.

    Returns
    -------
    Layout
        Fields ``n_ref``, ``dt_s`` [s], ``w_c_rad_s`` [rad/s], ``w_i_rad2_s2`` [rad^2/s^2],
        ``volume_m3`` [m^3], ``n_poly`` [-], ``p_atm_pa`` [Pa], ``alloc``
        (:data:`~pneuhaptic.control.allocation.ALLOC`), ``reference_pa`` (n_ref) [Pa gauge].
    """
    return Layout("PI_PARAMS", [
        ("n_ref", 1), ("dt_s", 1), ("w_c_rad_s", 1), ("w_i_rad2_s2", 1), ("volume_m3", 1),
        ("n_poly", 1), ("p_atm_pa", 1), ("alloc", ALLOC.size), ("reference_pa", n_ref)])


R = pi_params_layout(1).enum
"""Parameter offsets (the reference is last, so none depends on its length)."""

PI_STATE = Layout("PI_STATE", [("integral_pa_s", 1)])
"""State of :func:`pressure_pi_step`: the integral of the pressure error [Pa s]."""
PS = PI_STATE.enum


@njit(cache=True, inline="always")
def pressure_pi_step(t: float, meas: np.ndarray, params: np.ndarray, state: np.ndarray,
                     out: np.ndarray) -> None:
    """PI pressure law (see module doc); integration stops while the valves saturate.

    Parameters
    ----------
    t : float
        Sample time [s]; selects the reference sample.
    meas : ndarray, shape (MEAS.size,)
        Measurement vector (:data:`.signals.MEAS`).
    params : ndarray
        Parameter array (:func:`pi_params_layout`).
    state : ndarray, shape (PI_STATE.size,)
        State (:data:`PI_STATE`), updated in place.
    out : ndarray, shape (CMD.size,)
        Command vector (:data:`.signals.CMD`): duties and desired flow are written.
    """
    n_ref = int(params[R.N_REF])
    k = int(t / params[R.DT_S] + 0.5)
    if k >= n_ref:
        k = n_ref - 1
    ref = params[R.REFERENCE_PA + k]
    p_g = meas[M.PRESSURE_PA]
    p_abs = p_g + params[R.P_ATM_PA]
    e = ref - p_g
    scale = params[R.VOLUME_M3] / (params[R.N_POLY] * p_abs)
    q = scale * (params[R.W_C_RAD_S] * e + params[R.W_I_RAD2_S2] * state[PS.INTEGRAL_PA_S])
    allocate(q, p_abs, params, R.ALLOC, out)
    saturated = (out[C.DUTY_IN] >= 1.0 and e > 0.0) or (out[C.DUTY_OUT] >= 1.0 and e < 0.0)
    if not saturated:
        state[PS.INTEGRAL_PA_S] += e * params[R.DT_S]
    out[C.Q_DES_M3S] = q


def tune_crossover(pwm_hz: float, valve_delay_s: float,
                   phase_margin_deg: float = 60.0) -> float:
    """Crossover [rad/s] that leaves ``phase_margin_deg`` after the dead time's phase lag.

    The loop is an integrator (90 deg) plus dead time ``1/(2 f_pwm) + valve delay``;
    the crossover is where the dead time costs ``90 - phase_margin_deg`` degrees.

    Parameters
    ----------
    pwm_hz : float
        PWM frequency [Hz] (a bench setting).
    valve_delay_s : float
        The inlet valve's dead time [s], identified by a step test
        (:attr:`pneuhaptic.models.valve.ValveDelay.dead_time_s`).
    phase_margin_deg : float
        Phase margin to leave [deg].

    Returns
    -------
    float
        Crossover w_c [rad/s].

    Examples
    --------
    >>> round(tune_crossover(40.0, 3.0e-3), 2)
    33.78
    """
    if not (pwm_hz > 0 and 0 <= valve_delay_s < 1):
        raise ParameterError(f"tune_crossover: pwm_hz={pwm_hz!r}, valve_delay_s={valve_delay_s!r}: "
                             "expected a PWM frequency > 0 Hz and a dead time in [0, 1) s")
    tau = 0.5 / pwm_hz + valve_delay_s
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
        Integral corner relative to the crossover, w_i / w_c^2 [-].
    volume_m3 : float
        Volume the law assumes (uncompressed bladder) [m^3]: pass the identified V0
        (:attr:`pneuhaptic.models.volume.VolumeFit.v0_m3`); the default is only a
        placeholder for compiling the kernel.
    polytropic_exponent : float
        Exponent n of the gas law the law assumes [-]: air's heat-capacity ratio (the
        sweep's periods are far shorter than the heat-transfer time).
    allocation : AllocationParams
        Flow maps and pressures for the allocation.
    """

    reference_psig: np.ndarray
    crossover_rad_s: float
    integral_ratio: float = 0.05
    volume_m3: float = 70e-6
    polytropic_exponent: float = AIR_HEAT_CAPACITY_RATIO
    allocation: AllocationParams = field(default_factory=AllocationParams)

    def build(self, sample_rate_hz: float) -> CompiledController:
        """Kernel, parameters and state.

        Parameters
        ----------
        sample_rate_hz : float
            Controller sample rate [Hz]; one reference sample per controller sample.

        Returns
        -------
        CompiledController
        """
        ref = np.atleast_1d(np.asarray(self.reference_psig, dtype=float))
        if not np.all(np.isfinite(ref)):
            raise ParameterError("PressureController.reference_psig: expected finite pressures")
        if not self.crossover_rad_s > 0:
            raise ParameterError(
                f"PressureController.crossover_rad_s={self.crossover_rad_s!r}: expected > 0")
        w_c = self.crossover_rad_s
        w_i = (self.integral_ratio * w_c) * w_c
        params = pi_params_layout(ref.size).pack(
            n_ref=ref.size, dt_s=1.0 / sample_rate_hz, w_c_rad_s=w_c, w_i_rad2_s2=w_i,
            volume_m3=self.volume_m3, n_poly=self.polytropic_exponent,
            p_atm_pa=self.allocation.atmosphere_psia * PA_PER_PSI,
            alloc=pack_allocation(self.allocation), reference_pa=ref * PA_PER_PSI)
        meta = {"kind": "pressure-pi", "crossover_rad_s": w_c, "integral_rad_s": w_i / w_c}
        return CompiledController(pressure_pi_step, params, PI_STATE.zeros(), "pressure-pi", meta)
