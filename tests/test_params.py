"""Parameters: TOML round trip, validation of impossible sets, property checks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneuhaptic.errors import ParameterError
from pneuhaptic.sim.params import (
    BladderParams,
    EnvironmentParams,
    TwinParams,
    ValveParams,
    pack_plant,
)


def test_toml_roundtrip(tmp_path):
    p = TwinParams().replace(pwm_hz=25.0)
    p.save(tmp_path / "twin.toml")
    q = TwinParams.load(tmp_path / "twin.toml")
    assert q == p
    assert "atmosphere_psia" in p.to_toml()


def test_partial_toml_keeps_defaults(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("pwm_hz = 10\n[environment]\natmosphere_psia = 12.6\n")
    q = TwinParams.load(f)
    assert q.pwm_hz == 10 and q.environment.atmosphere_psia == 12.6
    assert q.bladder == BladderParams()


@pytest.mark.parametrize("text, match", [
    ("pwm_hzz = 10\n", "unknown parameter"),
    ("[bladder]\nvolume_uncompressed_m3 = -1e-6\n", "volume_uncompressed_m3"),
    ("[bladder]\nvolume_uncompressed_m3 = 30e-6\n", "volume would turn negative"),
    ("[environment]\nsupply_psig = -3\n", "supply must be above atmospheric"),
    ("[environment]\nexhaust_psig = -20\n", "below 0 psia"),
    ("pwm_hz = 'fast'\n", "expected a number"),
    ("[bladder\n", "not valid TOML"),
    ("[bladder]\nforce_poly_mm_psi = [21.52, -2.245, -3.0, 0.07648, -0.1165]\n", "not positive"),
    ("[bladder]\nforce_poly_mm_psi = [21.52, -2.245, 300.0, 0.07648, -0.1165]\n",
     "contact area reaches"),
])
def test_bad_parameter_files_name_the_problem(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=match) as info:
        TwinParams.load(f)
    assert str(f) in str(info.value)


def test_valve_current_fractions_are_ordered():
    with pytest.raises(ParameterError, match="release < pull-in"):
        ValveParams(445.0, 1e-3, 1e-3, 0.2, 0.5, 1e-3, 1e-3)


@settings(max_examples=40, deadline=None)
@given(v0=st.floats(45e-6, 200e-6), supply=st.floats(0.5, 40.0), atm=st.floats(8.0, 15.0),
       pwm=st.floats(5.0, 100.0), n=st.floats(1.0, 1.6))
def test_random_valid_parameter_sets_pack_finite(v0, supply, atm, pwm, n):
    p = TwinParams(bladder=BladderParams(volume_uncompressed_m3=v0, polytropic_exponent=n),
                   environment=EnvironmentParams(atmosphere_psia=atm, supply_psig=supply),
                   pwm_hz=pwm)
    packed = pack_plant(p)
    finite = np.isfinite(packed)
    # only "none" markers may be infinite (no leak)
    assert finite.sum() >= packed.size - 1
    assert math.isclose(TwinParams.from_dict(p.to_dict()).bladder.volume_uncompressed_m3, v0)
