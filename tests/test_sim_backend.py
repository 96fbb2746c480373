"""The Backend seam: the twin stepped by hand through read/write/advance is the same run."""

import numpy as np

from pneuhaptic.control.signals import CMD, MEAS
from pneuhaptic.sim.backend import Backend, BenchSetup, TwinBackend
from pneuhaptic.sim.faults import Fault
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate_python
from pneuhaptic.units import PA_PER_PSI

C = CMD.enum
M = MEAS.enum


def bang_bang(t, meas, out):
    """Inflate below 3 psi, vent above 4 psi; a NaN duty now and then."""
    p_psi = meas[M.PRESSURE_PA] / PA_PER_PSI
    out[C.DUTY_IN] = 0.6 if p_psi < 3.0 else 0.0
    out[C.DUTY_OUT] = 0.5 if p_psi > 4.0 else 0.0
    if int(t * 1000) % 97 == 0:
        out[C.DUTY_IN] = np.nan


def test_stepping_the_backend_by_hand_equals_the_python_path():
    profile = Profile.afs_protocol(rate_mm_s=20.0, cycles=1, hold_s=0.1)
    setup = BenchSetup(flow_meter="inlet", faults=(Fault("force_stuck", 0.3, 0.2),))
    params = TwinParams()
    backend: Backend = TwinBackend(params, profile, setup=setup, duration_s=0.8, seed=4)
    meas, out = MEAS.zeros(), CMD.zeros()
    dt = backend.sample_period_s
    for k in range(int(round(0.8 / dt))):
        backend.read(k * dt, meas)
        out[:] = 0.0
        bang_bang(k * dt, meas, out)
        backend.write(out)
        backend.advance((k + 1) * dt)
    assert isinstance(backend, TwinBackend)
    ref = simulate_python(profile, bang_bang, params=params, setup=setup, duration_s=0.8, seed=4)
    np.testing.assert_array_equal(backend.log, ref.data)
    assert np.any(ref["status"].astype(int) & 1) and ref["pressure_true_psi"].max() > 3.0
