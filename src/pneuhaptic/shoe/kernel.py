"""The step kernel of one shoe bladder: force estimate, the force controller, the heel pulse.

A shoe has no load cell. :func:`shoe_step` therefore replaces the force reading by the
identified eq. 4 model at the measured compression and pressure (the paper's proposal),
the same coefficients the force controller was built from (fitted to bench logs, never the
twin's parameters), then runs :func:`pneuhaptic.control.smc.force_tracking_step`. The
load-cell variant (``estimate = 0``) passes the reading through: the idealised shoe.

Heel-strike pulse: when the measured compression first exceeds ``contact_m`` after being
below ``rearm_m``, the inlet duty is raised by ``pulse_duty`` (outlets shut) for
``pulse_s``. The pulse (~7 ms, a half period of 75 Hz) is shorter than a 25 ms PWM
period, so the command is flagged :data:`~pneuhaptic.control.signals.ST_IMMEDIATE`: the
actuator layer lets it reach the valves at once instead of at the next period start, and
flags the first sample after the pulse the same way so the controller's duty replaces it
at once. The pulse never acts in a safe state or above the hard limit (the controller's
status), and the actuator layer's pressure limit still comes first.

Parameters :data:`SHOE_CTRL` (enum ``H``) followed by the force controller's parameters;
state :data:`SHOE_STATE` (``HS``) followed by the force controller's state.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..control.force_model import force_model
from ..control.force_step import P as FP
from ..control.force_step import force_tracking_step
from ..control.signals import ST_IMMEDIATE, ST_OVERPRESSURE, ST_SAFE, C, M
from ..jit import njit
from ..layout import Layout
from ..units import PA_PER_PSI

SHOE_CTRL = Layout("SHOE_CTRL", [
    ("estimate", 1),    # 1: force from the identified model; 0: the load cell
    ("pulse_duty", 1),  # inlet duty added at contact [0-1]; 0: no pulse
    ("pulse_s", 1),     # pulse length [s]
    ("contact_m", 1),   # measured compression that starts the pulse [m]
    ("rearm_m", 1),     # below this the zone is off the ground [m]
])
"""Head of the shoe kernel's parameters; the force controller's follow at ``H.SIZE``."""
H: Any = SHOE_CTRL.enum

SHOE_STATE = Layout("SHOE_STATE", [
    ("armed", 1),         # 1 while off the ground (the next contact pulses)
    ("pulse_until_s", 1),  # end of the running pulse [s]
    ("pulsing", 1),       # 1 during the pulse
    ("pulses", 1),        # pulses fired
])
"""Head of the shoe kernel's state; the force controller's follows at ``HS.SIZE``."""
HS: Any = SHOE_STATE.enum
_NH, _NHS = int(H.SIZE), int(HS.SIZE)


@njit  # not cached here: compiled into the shoe's digest-stamped loop (.lockstep.run_lockstep)
def shoe_step(t: float, meas: np.ndarray, params: np.ndarray, state: np.ndarray,
              out: np.ndarray) -> None:
    """One sample: estimate the force, track the zone's curve, add the heel pulse.

    Parameters
    ----------
    t : float
        Sample time [s].
    meas : ndarray, shape (MEAS.size,)
        Readings (the force reading is replaced by the estimate when ``estimate`` is 1).
    params : ndarray
        :data:`SHOE_CTRL` then the force controller's parameters.
    state : ndarray
        :data:`SHOE_STATE` then the force controller's state (updated).
    out : ndarray, shape (CMD.size,)
        Command (filled).
    """
    z = meas[M.Z_M]
    if params[H.ESTIMATE] == 1.0:
        pg = meas[M.PRESSURE_PA]
        if z > 0.0 and math.isfinite(pg) and math.isfinite(z):
            f_hat = force_model(z * 1e3, pg / PA_PER_PSI, params, _NH + FP.COEF)[0]
            meas[M.FORCE_N] = max(f_hat, 0.0)
        elif math.isfinite(z):
            meas[M.FORCE_N] = 0.0
        else:
            meas[M.FORCE_N] = math.nan
    force_tracking_step(t, meas, params[_NH:], state[_NHS:], out)
    if params[H.PULSE_DUTY] <= 0.0 or not math.isfinite(z):
        return
    status = int(out[C.STATUS])
    if state[HS.PULSING] == 1.0:
        if t < state[HS.PULSE_UNTIL_S] and (status & (ST_SAFE | ST_OVERPRESSURE)) == 0:
            d_in = out[C.DUTY_IN] if out[C.DUTY_IN] == out[C.DUTY_IN] else 0.0
            out[C.DUTY_IN] = min(1.0, d_in + params[H.PULSE_DUTY])
            out[C.DUTY_OUT] = 0.0
        else:
            state[HS.PULSING] = 0.0  # the controller's duty replaces the pulse at once
        out[C.STATUS] = float(status | ST_IMMEDIATE)
        return
    if z < params[H.REARM_M]:
        state[HS.ARMED] = 1.0
    elif (state[HS.ARMED] == 1.0 and z > params[H.CONTACT_M]
          and (status & (ST_SAFE | ST_OVERPRESSURE)) == 0):
        state[HS.ARMED] = 0.0
        state[HS.PULSING] = 1.0
        state[HS.PULSE_UNTIL_S] = t + params[H.PULSE_S]
        state[HS.PULSES] += 1.0
        d_in = out[C.DUTY_IN] if out[C.DUTY_IN] == out[C.DUTY_IN] else 0.0
        out[C.DUTY_IN] = min(1.0, d_in + params[H.PULSE_DUTY])
        out[C.DUTY_OUT] = 0.0
        out[C.STATUS] = float(status | ST_IMMEDIATE)


def pack_shoe_params(force_params: np.ndarray, *, estimate: bool, pulse_duty: float,
                     pulse_s: float, contact_mm: float, rearm_mm: float) -> np.ndarray:
    """The shoe kernel's parameter array.

    Parameters
    ----------
    force_params : ndarray
        The force controller's packed parameters (``ForceController.build(...).params``).
    estimate : bool
        Force from the identified model (True) or the load cell (False).
    pulse_duty : float
        Inlet duty added at contact [0-1]; 0 turns the pulse off.
    pulse_s : float
        Pulse length [s].
    contact_mm, rearm_mm : float
        Contact and off-the-ground compressions [mm].

    Returns
    -------
    ndarray
    """
    head = SHOE_CTRL.pack(estimate=1.0 if estimate else 0.0, pulse_duty=pulse_duty,
                          pulse_s=pulse_s, contact_m=contact_mm * 1e-3, rearm_m=rearm_mm * 1e-3)
    return np.concatenate([head, force_params])


def pack_shoe_state(force_state: np.ndarray) -> np.ndarray:
    """The shoe kernel's initial state (armed: the first contact pulses).

    Parameters
    ----------
    force_state : ndarray
        The force controller's initial state.

    Returns
    -------
    ndarray
    """
    return np.concatenate([SHOE_STATE.pack(armed=1.0), force_state])


__all__ = ["H", "HS", "SHOE_CTRL", "SHOE_STATE", "pack_shoe_params", "pack_shoe_state", "shoe_step"]
