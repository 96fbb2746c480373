"""The estimator contract (fit -> self, fitted values, NotFittedError, model_, load, repr) and
properties of the fitted values in models/."""

import dataclasses
import math
import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneuhaptic.errors import (
    IdentificationError,
    NotFittedError,
    ParameterError,
    PneuhapticError,
    PneuhapticWarning,
)
from pneuhaptic.ident.flow import PowerFlowModel
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.ident.sweep import SecondOrderFit
from pneuhaptic.ident.volume import VolumeModel
from pneuhaptic.models.flow import PAPER_OUTLET_MAP, FlowMap
from pneuhaptic.models.force import PAPER_EQ4, ForceModel
from pneuhaptic.models.second_order import ResponsePoint, SecondOrderModel, gain_db, second_order
from pneuhaptic.models.volume import VolumeFit
from pneuhaptic.physics.lee import lohm_drive
from pneuhaptic.units import PA_PER_PSI
from pneuhaptic.units import STANDARD_ATMOSPHERE_PSIA as ATM

PROPS = settings(max_examples=40, deadline=None)


# ------------------------------------------------------------------ fixtures: fitted estimators
def _force():
    z = np.tile(np.linspace(0.0, 20.0, 60), 6)
    p = np.repeat(np.arange(0.0, 12.0, 2.0), 60)
    return (z, p, PAPER_EQ4.predict(z, p)), PolynomialForceModel()


def _flow():
    rng = np.random.default_rng(5)
    duty = rng.uniform(PAPER_OUTLET_MAP.c + 3, 100, 600)
    p = rng.uniform(1.0, 10.0, duty.size)
    drive = np.array([lohm_drive(pi + ATM, ATM, 271.0, 1.0) for pi in p])
    frame = pd.DataFrame({"pressure_psi": p, "flow_lpm": drive / PAPER_OUTLET_MAP.lohm(duty),
                          "duty_out_pct": duty})
    return (frame,), PowerFlowModel("out", flow_full_scale_lpm=1e3, flow_floor_lpm=0.0, settle_s=0)


def _volume():
    z = np.linspace(0, 18, 400)
    v0 = 80e-6
    area_int = (3.028 * z**2 / 2 - 0.1165 * z**3 / 3) / PA_PER_PSI * 1e-3
    p_abs = ATM * v0 / (v0 - area_int)
    return (z, p_abs - ATM), VolumeModel(polytropic_exponent=1.0)


def _sweep():
    f = np.geomspace(0.5, 40.0, 15)
    g = gain_db(0.8, 50.0, 2 * np.pi * f)
    s = 2j * np.pi * f
    ph = np.degrees(np.angle(50.0**2 / (s**2 + 2 * 0.8 * 50.0 * s + 50.0**2)))
    return ([ResponsePoint(fi, gi, pi, 1.0) for fi, gi, pi in zip(f, g, ph, strict=True)],), \
        SecondOrderFit(n_resamples=0)


CASES = {"force": (_force, ForceModel), "flow": (_flow, FlowMap), "volume": (_volume, VolumeFit),
         "sweep": (_sweep, SecondOrderModel)}


def _fit(name):
    make, _ = CASES[name]
    data, est = make()
    fitted = est.fit_points(*data) if name == "sweep" else est.fit(*data)
    return est, fitted, data


@pytest.mark.parametrize("name", CASES)
def test_unfitted_estimators_raise_not_fitted(name, tmp_path):
    _, est = CASES[name][0]()
    assert "not fitted" in repr(est)
    for attr in ("model_", "rmse_pct_" if name == "flow" else "n_samples_" if name != "sweep"
                 else "zeta_"):
        with pytest.raises(NotFittedError, match="not fitted"):
            getattr(est, attr)
    with pytest.raises(NotFittedError):
        est.to_json_dict()
    with pytest.raises(NotFittedError):
        est.save(tmp_path / "m.json")
    with pytest.raises(NotFittedError):
        est.predict(np.array([1.0]), np.array([1.0])) if name == "force" else est.predict(np.array([1.0]))
    assert not (tmp_path / "m.json").exists()
    # a plain typo stays an AttributeError, not a NotFittedError
    with pytest.raises(AttributeError) as info:
        est.no_such_thing  # noqa: B018
    assert not isinstance(info.value, NotFittedError)


@pytest.mark.parametrize("name", CASES)
def test_fit_returns_self_and_model_is_the_frozen_value(name):
    est, fitted, _ = _fit(name)
    assert fitted is est
    model = est.model_
    assert type(model) is CASES[name][1] is type(est).model_type  # what load builds
    assert dataclasses.is_dataclass(model)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(model, dataclasses.fields(model)[0].name, 1.0)


def _flat(obj):
    if isinstance(obj, dict):
        return [x for k in sorted(obj) for x in [k, *_flat(obj[k])]]
    if isinstance(obj, (list, tuple)):
        return [x for v in obj for x in _flat(v)]
    return [obj]


@pytest.mark.parametrize("name", CASES)
def test_saved_models_load_as_the_models_value(name, tmp_path):
    est, _, _ = _fit(name)
    est.save(tmp_path / "m.json")
    loaded = type(est).load(tmp_path / "m.json")
    assert type(loaded) is CASES[name][1]
    if name == "flow":
        assert loaded == est.model_
        return
    # everything saved reads back (volumes go through mL: equal to rounding)
    a, b = _flat(loaded.to_json_dict()), _flat(est.model_.to_json_dict())
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        if isinstance(x, float) and not math.isnan(x):
            assert x == pytest.approx(y, rel=1e-12, abs=1e-18)
        elif not (isinstance(x, float) and math.isnan(x) and math.isnan(y)):
            assert x == y


def test_sweep_model_roundtrip_is_exact(tmp_path):
    est, _, _ = _fit("sweep")
    est.save(tmp_path / "s.json")
    loaded = SecondOrderFit.load(tmp_path / "s.json")
    assert loaded == est.model_
    assert loaded.method == "points" and len(loaded.points) == 15


@pytest.mark.parametrize("name", CASES)
def test_repr_shows_hyperparameters_and_the_fit(name):
    est, _, _ = _fit(name)
    text = repr(est)
    assert text.startswith(type(est).__name__ + "(") and "not fitted" not in text
    assert repr(est.model_) in text


@pytest.mark.parametrize("name", CASES)
def test_predict_and_score_work_on_data(name):
    est, _, data = _fit(name)
    if name == "force":
        z, p, f = data
        assert est.score(z, p, f) == pytest.approx(1.0)
        np.testing.assert_allclose(est.predict(z, p), f, rtol=1e-9, atol=1e-9)
    elif name == "flow":
        (frame,) = data
        assert est.score(frame) < 1e-6
    elif name == "volume":
        z, p = data
        assert est.score(z, p) < 2e-3 * est.v0_m3_
    else:
        (points,) = data
        # exact points of a delay-free loop: the fit's delay sits on its physical bound of 0
        # (ident/frf_fit.py), where the bounded solver stops within 1e-4 dB RMS, a thousandth
        # of a sweep's measurement noise (about 0.1 dB)
        assert est.score(points) == pytest.approx(0.0, abs=1e-4)
        assert est.zeta_ == pytest.approx(0.8, rel=1e-5)
        assert est.wn_rad_s_ == pytest.approx(50.0, rel=1e-5)


def test_string_options_are_checked_with_the_value_named():
    with pytest.raises(IdentificationError, match="'sideways'"):
        PowerFlowModel("sideways")  # type: ignore[arg-type]
    with pytest.raises(IdentificationError, match="'welch'"):
        SecondOrderFit("welch")  # type: ignore[arg-type]
    t = np.arange(500) * 1e-3
    with pytest.raises(IdentificationError, match="'fft'"):
        SecondOrderFit().fit(t, np.sin(t), np.sin(t), method="fft")  # type: ignore[arg-type]


def test_flow_map_load_checks_the_valve(tmp_path):
    est, _, _ = _fit("flow")
    est.save(tmp_path / "out.json")
    assert FlowMap.load(tmp_path / "out.json", valve="out") == est.model_
    with pytest.raises(ParameterError, match="out.json: a map of the outlet valve"):
        PowerFlowModel.load(tmp_path / "out.json", valve="in")


def test_second_order_model_refuses_impossible_values_and_gives_eq8():
    with pytest.raises(ParameterError, match="zeta"):
        SecondOrderModel(-0.1, 50.0, 7.0)
    m = SecondOrderModel(0.86, 58.5, 7.3)
    tf = m.transfer_function()
    assert np.allclose(tf.num[0][0], [58.5**2]) and np.allclose(tf.den[0][0], [1, 2 * 0.86 * 58.5, 58.5**2])
    assert m.predict([0.0])[0] == pytest.approx(0.0, abs=1e-12)
    assert second_order(0.86, 58.5).dcgain() == pytest.approx(1.0)


# ------------------------------------------------------------------ properties
def _coef(limit):
    return st.floats(-limit, limit).filter(lambda c: abs(c) > 1e-3 * limit)


@PROPS
@given(c=st.tuples(_coef(50.0), _coef(5.0), _coef(10.0), _coef(0.2), _coef(0.5)))
def test_force_fit_recovers_random_coefficients_on_noise_free_data(c):
    z = np.tile(np.linspace(0.5, 20.0, 40), 6)
    p = np.repeat(np.arange(0.0, 12.0, 2.0), 40)
    truth = ForceModel(dict(zip(("z", "z2", "zP", "z3", "z2P"), c, strict=True)), bound_fraction=0.0)
    f = truth.predict(z, p)
    # random coefficients may give negative forces, which the physical guard refuses: the
    # property checked here is the algebra, so the fit is allowed to be degenerate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        m = PolynomialForceModel(n_resamples=0, allow_degenerate=True).fit(z, p, f)
    for k, v in truth.coefficients.items():
        assert m.coef_[k] == pytest.approx(v, rel=1e-7, abs=1e-9)
    assert m.rmse_n_ <= 1e-8 * float(np.max(np.abs(f)))
    assert m.bound_fraction_ < 1e-6


@PROPS
@given(a=st.floats(1.0, 500.0), b=st.floats(0.05, 3.0), c=st.floats(0.0, 90.0),
       duty=st.lists(st.floats(0.0, 100.0), min_size=1, max_size=20))
def test_flow_map_lohm_inverts_duty(a, b, c, duty):
    fmap = FlowMap(a, b, c)
    d = np.array(duty)
    lohm = fmap.lohm(d)
    inside = d <= c
    assert np.all(np.isinf(lohm[inside]))
    ok = ~inside & np.isfinite(lohm) & (lohm > 0)
    np.testing.assert_allclose(fmap.duty_pct(lohm[ok]), d[ok], rtol=1e-9, atol=1e-9)


@PROPS
@given(zeta=st.floats(0.05, 10.0), wn=st.floats(0.1, 1e4), n=st.integers(0, 5))
def test_second_order_model_json_roundtrip(tmp_path_factory, zeta, wn, n):
    bw = float(second_order(zeta, wn).bandwidth() / (2 * math.pi))
    pts = tuple(ResponsePoint(float(i + 1), -float(i), -10.0 * i, 0.9) for i in range(n))
    m = SecondOrderModel(zeta, wn, bw, pts, "stepped-sine", 0.1)
    path = tmp_path_factory.mktemp("so") / "m.json"
    m.save(path)
    assert SecondOrderModel.load(path) == m


@PROPS
@given(v0=st.floats(20e-6, 200e-6), n=st.sampled_from([1.0, 1.4]))
def test_volume_fit_recovers_v0_of_a_sealed_compression(v0, n):
    z = np.linspace(0, 12, 300)
    swept = (3.028 * z**2 / 2 - 0.1165 * z**3 / 3) / PA_PER_PSI * 1e-3
    if swept[-1] > 0.8 * v0:
        return
    p_abs = ATM * (v0 / (v0 - swept)) ** n
    m = VolumeModel(polytropic_exponent=n).fit(z, p_abs - ATM)
    assert m.v0_m3_ == pytest.approx(v0, rel=1e-3)
    assert m.model_.v_min_m3 <= m.model_.v_max_m3


def test_corrupt_sweep_files_give_clean_errors(tmp_path):
    bad = tmp_path / "s.json"
    for text in ("{", "[]", '{"zeta": 0.8}', '{"zeta": "a", "wn_rad_s": 1, "bandwidth_hz": 1}',
                 '{"zeta": 0.8, "wn_rad_s": 50, "bandwidth_hz": 7, "points": [1, 2]}',
                 '{"zeta": 0.8, "wn_rad_s": -50, "bandwidth_hz": 7}'):
        bad.write_text(text)
        with pytest.raises(PneuhapticError, match="s.json"):
            SecondOrderModel.load(bad)


def test_model_file_errors_name_the_file_once(tmp_path):
    """A bad field in a saved model names the file once and the field (issue 10)."""
    from pneuhaptic.errors import ParameterError
    from pneuhaptic.models.force import ForceModel

    path = tmp_path / "f.json"
    ForceModel.from_paper().save(path)
    text = path.read_text()
    path.write_text(text.replace('"bound_fraction": 0.05', '"bound_fraction": -5'))
    with pytest.raises(ParameterError, match="bound_fraction") as err:
        ForceModel.load(path)
    assert str(err.value).count(str(path)) == 1
    path.write_text(text.replace('"z_range_mm": [\n    0.0,\n    20.0\n  ]', '"z_range_mm": [5, -1]'))
    with pytest.raises(ParameterError, match="z_range_mm"):
        ForceModel.load(path)
