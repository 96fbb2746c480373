"""The actuator layer between every controller and the valves."""

import math

import numpy as np
import pytest

from pneuhaptic.control.actuator import ACTUATOR, DRIVE, actuate, default_actuator
from pneuhaptic.control.signals import CMD, ST_NAN_COMMAND, ST_SAFE

C = CMD.enum
D = DRIVE.enum


@pytest.mark.parametrize("fn", [actuate, actuate.py_func], ids=["compiled", "python"])
@pytest.mark.parametrize(("duty", "expected", "nan_bit"), [
    (0.3, 0.3, 0), (-0.2, 0.0, 0), (1.7, 1.0, 0), (math.nan, 0.0, ST_NAN_COMMAND),
    (0.0, 0.0, 0), (1.0, 1.0, 0), (math.inf, 1.0, 0), (-math.inf, 0.0, 0)])
def test_duties_are_clipped_and_nan_shuts(fn, duty, expected, nan_bit):
    for field in ("duty_in", "duty_out"):
        out = CMD.pack({field: duty, "status": float(ST_SAFE), "force_des_n": 12.0})
        drive = DRIVE.zeros()
        fn(out, default_actuator(), drive)
        assert out[CMD.offset(field)] == expected
        assert drive[DRIVE.offset(field)] == expected
        assert int(out[C.STATUS]) == ST_SAFE | nan_bit  # other bits are kept
        assert out[C.FORCE_DES_N] == 12.0  # the rest of the command is untouched


def test_both_nan_duties_set_the_bit_once_and_shut_both():
    out = CMD.pack(duty_in=math.nan, duty_out=math.nan)
    drive = DRIVE.zeros()
    actuate(out, default_actuator(), drive)
    assert drive.tolist() == [0.0, 0.0] and int(out[C.STATUS]) == ST_NAN_COMMAND


def test_actuator_range_is_a_parameter():
    aprm = default_actuator(0.1, 0.9)
    assert ACTUATOR.unpack(aprm) == {"duty_min": 0.1, "duty_max": 0.9}
    out = CMD.pack(duty_in=0.05, duty_out=0.95)
    drive = DRIVE.zeros()
    actuate(out, aprm, drive)
    np.testing.assert_array_equal(drive, [0.1, 0.9])


@pytest.mark.parametrize("bounds", [(-0.1, 1.0), (0.5, 0.5), (0.0, 1.5), (0.8, 0.2)])
def test_bad_actuator_range_names_the_values(bounds):
    with pytest.raises(ValueError, match=r"duty range"):
        default_actuator(*bounds)
