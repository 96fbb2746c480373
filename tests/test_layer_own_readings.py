"""A Python controller cannot blind the actuator layer or falsify the log (issue 24, point 4).

The controller below zeroes the pressure reading it is handed and holds the inlet fully
open with the outlets shut, on a 30 psig supply (above the 12 psig hard limit, so the inlet
alone could push the bladder past it). The layer must still see the true reading and vent
(status ``pressure_limit``) before the relief valve cracks (11.5 psig), and the log's
measured pressure must be the sensor's reading (within its noise of the true pressure), not
the controller's zero.
"""

import numpy as np

from pneuhaptic.control.signals import CMD, MEAS, ST_PRESSURE_LIMIT
from pneuhaptic.sim.components import EnvironmentParams
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate_python

HARD_PSIG = 12.0


def blinding_controller(t: float, meas: np.ndarray, out: np.ndarray) -> None:
    meas[MEAS.enum.PRESSURE_PA] = 0.0  # writes into the readings it was handed
    out[CMD.enum.DUTY_IN] = 1.0
    out[CMD.enum.DUTY_OUT] = 0.0


def test_a_controller_that_zeroes_its_pressure_reading_does_not_blind_the_layer():
    params = TwinParams(environment=EnvironmentParams(supply_psig=30.0))
    r = simulate_python(Profile.hold(1.0), blinding_controller, params=params)
    true = r["pressure_true_psi"]
    logged = r["pressure_psi"]
    status = r["status"].astype(int)
    # the layer vented on the true reading: the pressure-limit bit is set and the true
    # pressure stays below the relief valve's cracking pressure (the relief never needed)
    assert np.any(status & ST_PRESSURE_LIMIT)
    assert true.max() < params.relief_valve.cracking_psig
    # the inlet kept pushing: the pressure reached the vent's trigger region (> 10 psig)
    assert true.max() > 10.0
    # the log keeps the sensor's readings: within 0.5 psi (noise + quantisation, the sensor
    # model's few hundredths of a psi) of the truth once the bladder has filled
    late = r["time_s"] > 0.5
    assert np.all(np.abs(logged[late] - true[late]) < 0.5)
    assert logged.max() > 10.0
