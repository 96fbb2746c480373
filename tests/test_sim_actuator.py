"""The actuator layer between every controller and the valves: clipping, NaN/missing
commands, the predicted-pressure limit, the watchdog, the hold fallback, the rate-limited
vent."""

import math

import numpy as np
import pytest

from pneuhaptic.control.actuator import (
    ACT_STATE,
    ACTUATOR,
    DRIVE,
    actuate,
    default_actuator,
    predicted_pressure,
)
from pneuhaptic.control.signals import (
    CMD,
    MEAS,
    ST_HOLD_FALLBACK,
    ST_NAN_COMMAND,
    ST_NO_COMMAND,
    ST_PRESSURE_LIMIT,
    ST_SAFE,
    ST_WATCHDOG,
)
from pneuhaptic.units import PA_PER_PSI

C = CMD.enum
D = DRIVE.enum
M = MEAS.enum


def _meas(p_psig=2.0, z_m=0.005):
    return MEAS.pack(z_m=z_m, pressure_pa=p_psig * PA_PER_PSI)


def _step(fn, out, aprm=None, meas=None, st=None, t=0.0):
    drive = DRIVE.zeros()
    st = ACT_STATE.zeros() if st is None else st
    fn(t, _meas() if meas is None else meas, out, default_actuator() if aprm is None else aprm,
       st, 0, drive)
    return drive


@pytest.mark.parametrize("fn", [actuate, actuate.py_func], ids=["compiled", "python"])
@pytest.mark.parametrize(("duty", "expected"), [
    (0.3, 0.3), (-0.2, 0.0), (1.7, 1.0), (0.0, 0.0), (1.0, 1.0), (math.inf, 1.0),
    (-math.inf, 0.0)])
def test_duties_are_clipped(fn, duty, expected):
    for field in ("duty_in", "duty_out"):
        out = CMD.pack({field: duty, "force_des_n": 12.0})
        drive = _step(fn, out)
        assert out[CMD.offset(field)] == expected
        assert drive[DRIVE.offset(field)] == expected
        assert int(out[C.STATUS]) == 0
        assert out[C.FORCE_DES_N] == 12.0  # the rest of the command is untouched


@pytest.mark.parametrize("fn", [actuate, actuate.py_func], ids=["compiled", "python"])
def test_nan_or_missing_command_vents_at_once(fn):
    for d_in, d_out in ((math.nan, 0.2), (0.5, math.nan), (math.nan, math.nan)):
        out = CMD.pack(duty_in=d_in, duty_out=d_out, status=float(ST_SAFE))
        drive = _step(fn, out)
        assert drive.tolist() == [0.0, 1.0, 1.0]  # vent, overriding the PWM period
        assert int(out[C.STATUS]) == ST_SAFE | ST_NAN_COMMAND  # other bits are kept


def test_actuator_range_is_a_parameter():
    aprm = default_actuator(0.1, 0.9)
    assert ACTUATOR.unpack(aprm)["duty_min"] == 0.1
    out = CMD.pack(duty_in=0.05, duty_out=0.95)
    np.testing.assert_array_equal(_step(actuate, out, aprm), [0.1, 0.9, 0.0])


@pytest.mark.parametrize("bounds", [(-0.1, 1.0), (0.5, 0.5), (0.0, 1.5), (0.8, 0.2)])
def test_bad_actuator_range_names_the_values(bounds):
    with pytest.raises(ValueError, match=r"duty range"):
        default_actuator(*bounds)


def test_overpressure_check_comes_first_on_any_finite_reading():
    # a predicted pressure at the limit vents whatever the command, also a hold
    for status in (0.0, float(ST_SAFE)):
        out = CMD.pack(duty_in=1.0, duty_out=0.0, status=status)
        drive = _step(actuate, out, meas=_meas(12.0))
        assert drive.tolist() == [0.0, 1.0, 1.0]
        assert int(out[C.STATUS]) & ST_PRESSURE_LIMIT
    # a stale but finite reading is still checked; an over-range one is overpressure
    for meas in (MEAS.pack(pressure_pa=13 * PA_PER_PSI, age_s=1.0),
                 MEAS.pack(pressure_pa=math.inf), MEAS.pack(pressure_pa=50 * PA_PER_PSI)):
        drive = _step(actuate, CMD.pack(duty_in=0.5), meas=meas)
        assert drive.tolist() == [0.0, 1.0, 1.0]


def test_margin_grows_with_the_compression_rate_and_the_inlet():
    aprm = default_actuator(supply_psig=30.0)
    p = 10.0 * PA_PER_PSI
    still = predicted_pressure(p, 0.0, False, aprm)
    fast = predicted_pressure(p, 0.02, False, aprm)
    filling = predicted_pressure(p, 0.0, True, aprm)
    assert still == p and fast > p and filling > p
    # at 20 mm/s the margin is n P A_max / V_min * zdot * t_latency
    a = ACTUATOR.unpack(aprm)
    expect = 1.4 * (p + a["p_atm_pa"]) * a["area_max_m2"] / a["v_min_m3"] * 0.02 * a["t_latency_s"]
    assert fast - p == pytest.approx(expect)
    # a 10 psig supply cannot push a bladder at 10 psig: no inlet term
    assert predicted_pressure(p, 0.0, True, default_actuator(supply_psig=10.0)) == p


def test_no_inflow_without_a_usable_pressure_reading():
    for meas in (MEAS.pack(pressure_pa=math.nan), MEAS.pack(pressure_pa=0.0, age_s=0.5)):
        out = CMD.pack(duty_in=0.6, duty_out=0.1)
        assert _step(actuate, out, meas=meas).tolist() == [0.0, 0.1, 0.0]


def test_watchdog_repeats_the_last_command_then_vents():
    aprm = default_actuator(watchdog_timeout_s=0.005)
    st = ACT_STATE.zeros()
    _step(actuate, CMD.pack(duty_in=0.4, duty_out=0.0), aprm, st=st, t=0.0)
    seen = []
    for k in range(1, 10):
        out = CMD.pack(status=float(ST_NO_COMMAND))
        seen.append((_step(actuate, out, aprm, st=st, t=k * 1e-3).tolist(), int(out[C.STATUS])))
    assert all(d == [0.4, 0.0, 0.0] and not s & ST_WATCHDOG for d, s in seen[:5])
    assert all(d == [0.0, 1.0, 1.0] and s & ST_WATCHDOG for d, s in seen[5:])
    # a command ends it
    assert _step(actuate, CMD.pack(duty_in=0.2), aprm, st=st, t=0.011).tolist() == [0.2, 0.0, 0.0]


def test_hold_falls_back_to_vent_on_a_rise_or_a_timeout():
    aprm = default_actuator(hold_timeout_s=0.5, hold_rise_psi=0.5)
    hold = float(ST_SAFE)
    st = ACT_STATE.zeros()
    assert _step(actuate, CMD.pack(status=hold), aprm, _meas(5.0), st, 0.0).tolist() == [0, 0, 1]
    assert _step(actuate, CMD.pack(status=hold), aprm, _meas(5.3), st, 0.1).tolist() == [0, 0, 1]
    out = CMD.pack(status=hold)
    assert _step(actuate, out, aprm, _meas(5.6), st, 0.2).tolist() == [0, 1, 1]
    assert int(out[C.STATUS]) & ST_HOLD_FALLBACK
    st = ACT_STATE.zeros()
    _step(actuate, CMD.pack(status=hold), aprm, _meas(5.0), st, 0.0)
    assert _step(actuate, CMD.pack(status=hold), aprm, _meas(5.0), st, 0.6).tolist() == [0, 1, 1]


def test_rate_limited_vent_follows_a_pressure_ramp():
    aprm = default_actuator(safe_mode="rate", vent_rate_psi_s=10.0)
    st = ACT_STATE.zeros()
    drives = []
    for k, p in enumerate([8.0, 7.995, 7.95, 7.99, 7.97]):
        out = CMD.pack(duty_out=1.0, status=float(ST_SAFE))
        drives.append(_step(actuate, out, aprm, _meas(p), st, k * 1e-3)[D.DUTY_OUT])
    # the target falls 0.01 psi per ms from 8: open while above it, shut below
    assert drives == [0.0, 1.0, 0.0, 1.0, 1.0]
