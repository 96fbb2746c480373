"""Safeguard kernels: validity, plausibility with persistence, safe state, pressure limits."""

import numpy as np
import pytest

from pneuhaptic.control.safeguards import (
    SAFE_HOLD,
    SAFE_VENT,
    inflow_limit,
    overpressure_vent,
    persistence,
    plausible,
    reading_valid,
    safe_state,
)
from pneuhaptic.control.signals import (
    CMD,
    ST_IMPLAUSIBLE,
    ST_INFLOW_LIMIT,
    ST_OVERPRESSURE,
    ST_SAFE,
    ST_STALE,
    C,
)
from pneuhaptic.units import PA_PER_PSI

P_ATM = 14.696 * PA_PER_PSI


@pytest.mark.parametrize("z, f, pg, ok", [
    (5e-3, 100.0, 5 * PA_PER_PSI, True),          # a normal reading in contact
    (0.0, 0.0, 0.0, True),                        # unloaded at atmosphere
    (5e-3, 100.0, -P_ATM, True),                  # vacuum is the lowest gauge pressure
    (5e-3, 100.0, -P_ATM - 1.0, False),           # below vacuum: a broken sensor
    (-0.011, 0.0, 0.0, False),                    # z below -10 mm
    (0.101, 0.0, 0.0, False),                     # z above 100 mm (m given as mm?)
    (5e-3, 5001.0, 0.0, False),                   # beyond the load cell
    (5e-3, -201.0, 0.0, False),
    (5e-3, 100.0, 61 * PA_PER_PSI, False),        # above 60 psi
    (float("nan"), 100.0, 0.0, False),
    (5e-3, float("inf"), 0.0, False),
    (5e-3, 100.0, float("nan"), False),
])
def test_reading_validity(z, f, pg, ok):
    assert reading_valid(z, f, pg, P_ATM) is ok


def test_plausibility_tolerance_is_absolute_plus_relative():
    # 20 N + 15 %: at a model force of 200 N the band is +-50 N
    assert plausible(249.0, 200.0, 20.0, 0.15)
    assert plausible(151.0, 200.0, 20.0, 0.15)
    assert not plausible(251.0, 200.0, 20.0, 0.15)
    assert not plausible(0.0, 200.0, 20.0, 0.15)  # a load cell stuck at 0 N
    assert plausible(19.0, 0.0, 20.0, 0.15)


def test_persistence_needs_the_disagreement_for_50_ms():
    # 50 samples at 1 kHz: a single bad sample (noise spike) does not trip, 50 in a row do,
    # and the flag clears only after 50 agreeing samples
    bad = good = flag = 0.0
    bad, good, flag = persistence(False, bad, good, flag, 50.0)
    bad, good, flag = persistence(True, bad, good, flag, 50.0)
    assert (bad, good, flag) == (0.0, 1.0, 0.0)
    for k in range(50):
        bad, good, flag = persistence(False, bad, good, flag, 50.0)
        assert flag == (1.0 if k == 49 else 0.0)
    for k in range(50):
        bad, good, flag = persistence(True, bad, good, flag, 50.0)
        assert flag == (0.0 if k == 49 else 1.0)


@pytest.mark.parametrize("mode, duty_out", [(SAFE_VENT, 1.0), (SAFE_HOLD, 0.0)])
def test_safe_state_vents_or_holds_and_keeps_the_desired_force(mode, duty_out):
    out = CMD.pack(duty_in=0.7, duty_out=0.2, q_des_m3s=1e-5, force_des_n=123.0)
    safe_state(mode, ST_STALE, out)
    assert out[C.DUTY_IN] == 0.0 and out[C.DUTY_OUT] == duty_out and out[C.Q_DES_M3S] == 0.0
    assert out[C.FORCE_DES_N] == 123.0  # still logged
    assert int(out[C.STATUS]) == ST_STALE | ST_SAFE


def test_overpressure_opens_the_outlets():
    out = CMD.pack(duty_in=1.0, duty_out=0.0)
    overpressure_vent(out)
    assert out[C.DUTY_IN] == 0.0 and out[C.DUTY_OUT] == 1.0
    assert int(out[C.STATUS]) == ST_OVERPRESSURE and not int(out[C.STATUS]) & ST_IMPLAUSIBLE


def test_inflow_stops_at_the_maximum_inflow_pressure():
    p_max = 10.0 * PA_PER_PSI  # the supply
    assert inflow_limit(1e-5, 9.9 * PA_PER_PSI, p_max) == (1e-5, 0.0)
    assert inflow_limit(1e-5, 10.0 * PA_PER_PSI, p_max) == (0.0, float(ST_INFLOW_LIMIT))
    assert inflow_limit(-1e-5, 11.0 * PA_PER_PSI, p_max) == (-1e-5, 0.0)  # venting is allowed
    assert np.isfinite(inflow_limit(0.0, 11.0 * PA_PER_PSI, p_max)[0])
