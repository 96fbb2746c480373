"""Property-based fuzzing of the readers and models: a clean error or a valid result."""

import os

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pneuhaptic.errors import PneuhapticError
from pneuhaptic.ident.flow import PowerFlowModel
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.ident.sweep import SecondOrderFit
from pneuhaptic.ident.volume import VolumeModel
from pneuhaptic.io.logs import canonical_name, read_log
from pneuhaptic.sim.params import TwinParams

COLUMNS = ["time_s", "time_ms", "z_mm", "z_m", "pressure_psi", "pressure_kPa", "pressure_psia",
           "force_N", "flow_lpm", "duty_out_pct", "duty_in_pct", "pressure_des_psi"]
values = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.floats(-1e6, 1e6), st.just(np.nan))
# a fast subset by default; PNEUHAPTIC_FUZZ_EXAMPLES=1000 (or the slow marker's run) for more
FUZZ = settings(max_examples=int(os.environ.get("PNEUHAPTIC_FUZZ_EXAMPLES", "60")), deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


@st.composite
def logs(draw):
    cols = draw(st.lists(st.sampled_from(COLUMNS), min_size=0, max_size=8, unique=True))
    n = draw(st.integers(0, 60))
    data = {c: draw(st.lists(values, min_size=n, max_size=n)) for c in cols}
    if "time_s" in data and draw(st.booleans()):
        data["time_s"] = sorted(x for x in data["time_s"])
    return pd.DataFrame(data)


FORCE = ["z_mm", "pressure_psi", "force_N"]
FLOW = ["pressure_psi", "flow_lpm", "duty_out_pct"]
VOLUME = ["z_mm", "pressure_psi"]
SWEEP = ["time_s", "pressure_des_psi", "pressure_psi"]


def _fit_force(path):
    f = read_log(path, required=FORCE)
    return PolynomialForceModel().fit(*(f[c] for c in FORCE), source=str(path)), len(f)


def _fit_flow(path):
    f = read_log(path, required=FLOW)
    return PowerFlowModel("out").fit(f, source=str(path)), len(f)


def _fit_volume(path):
    f = read_log(path, required=VOLUME)
    return VolumeModel().fit(*(f[c] for c in VOLUME), source=str(path)), len(f)


def _fit_sweep(path):
    f = read_log(path, required=SWEEP)
    return SecondOrderFit().fit(*(f[c] for c in SWEEP), source=str(path)), len(f)


def _check_force(m, n):
    """A fit on <= n rows: finite, the contact samples within the checked ranges."""
    assert 15 <= m.n_samples_ <= n
    assert 0 < m.z_range_mm_[0] <= m.z_range_mm_[1] <= 200.0
    assert -500.0 <= m.p_range_psi_[0] <= m.p_range_psi_[1] <= 500.0
    assert m.p_range_psi_[1] - m.p_range_psi_[0] >= 1.0
    assert m.r2_ <= 1.0 + 1e-9 and m.rmse_n_ >= 0 and 0 <= m.bound_fraction_ < 1


def _check_flow(m, n):
    assert 10 <= m.n_samples_ <= n
    assert m.a_ > 0 and 0.05 <= m.b_ <= 3.0 and 0.0 <= m.c_ <= 99.0 and m.rmse_pct_ >= 0
    assert m.model_.a == m.a_


def _check_volume(m, n):
    v = m.model_
    assert 1 <= v.n_samples <= n
    assert 0 < v.v_min_m3 <= v.v_max_m3 and v.v0_m3 > 0 and v.area_max_m2 > 0


def _check_sweep(m, n):
    assert n >= 100 and len(m.points_) >= 3
    assert 0.05 <= m.zeta_ <= 10.0 and 0.1 <= m.wn_rad_s_ <= 1e4 and m.bandwidth_hz_ > 0


ESTIMATORS = [(_fit_force, _check_force, FORCE), (_fit_flow, _check_flow, FLOW),
              (_fit_volume, _check_volume, VOLUME), (_fit_sweep, _check_sweep, SWEEP)]


def _fit_all(path):
    """Every estimator on one file: a PneuhapticError whose message names the file, or a fit
    whose values are finite and within the physical ranges the estimator promises."""
    outcomes = []
    for fit, check, needed in ESTIMATORS:
        try:
            model, n_rows = fit(path)
        except PneuhapticError as exc:
            # every error names the file (the CLI prints only the message) ...
            assert str(path) in str(exc), f"{fit.__name__}: {exc}"
            outcomes.append("error")
            continue
        # ... and a fit came from a file that has the columns, with finite numbers
        assert set(needed) <= set(read_log(path).columns)
        numbers = list(_numbers(model.to_json_dict()))
        assert numbers and all(np.isfinite(numbers)), model.to_json_dict()
        check(model, n_rows)
        outcomes.append("fit")
    return outcomes


def _numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield float(obj)


@FUZZ
@given(frame=logs(), fmt=st.sampled_from(["csv", "parquet"]))
def test_random_logs_give_clean_errors_or_finite_fits(tmp_path, frame, fmt):
    path = tmp_path / f"fuzz.{fmt}"
    if fmt == "csv":
        frame.to_csv(path, index=False)
    else:
        frame.to_parquet(path)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        outcomes = _fit_all(path)
    # a file without a required column cannot give that estimator a fit
    for (_, _, needed), outcome in zip(ESTIMATORS, outcomes, strict=True):
        if not set(needed) <= {canonical_name(c)[0] for c in frame.columns}:
            assert outcome == "error"


def test_fit_checks_catch_bad_fits(tmp_path):
    """The checks used above can fail: a clean, valid force log fits and passes them, and
    an error message without the file's name is caught."""
    z = np.tile(np.linspace(0.0, 20.0, 50), 3)
    p = np.repeat([0.0, 5.0, 10.0], 50)
    path = tmp_path / "force.csv"
    pd.DataFrame({"z_mm": z, "pressure_psi": p, "force_N": 20 * z + 3 * z * p}).to_csv(path, index=False)
    assert _fit_all(path)[0] == "fit"
    m, n = _fit_force(path)
    with pytest.raises(AssertionError):
        _check_force(m, 10)  # more samples used than rows
    pd.DataFrame({"z_mm": z, "pressure_psi": p * 0, "force_N": z}).to_csv(path, index=False)
    with pytest.raises(PneuhapticError, match="force.csv: the pressures span only"):
        _fit_force(path)


@FUZZ
@given(blob=st.binary(max_size=400), suffix=st.sampled_from([".csv", ".parquet", ".mat"]))
def test_garbage_files_give_log_errors(tmp_path, blob, suffix):
    path = tmp_path / f"junk{suffix}"
    path.write_bytes(blob)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            frame = read_log(path, required=["force_N"])
        except PneuhapticError:
            return
    assert "force_N" in frame.columns and len(frame) > 0


@FUZZ
@given(data=st.dictionaries(
    st.sampled_from(["pwm_hz", "max_step_s", "bladder", "environment", "sensors", "inlet",
                     "bogus"]),
    st.one_of(st.floats(allow_nan=True), st.integers(-5, 5), st.text(max_size=3),
              st.dictionaries(st.sampled_from(["volume_uncompressed_m3", "supply_psig", "lohm",
                                               "atmosphere_psia", "force_noise_n", "x"]),
                              st.floats(allow_nan=True, allow_infinity=True), max_size=3)),
    max_size=4))
def test_random_parameter_tables_are_refused_or_valid(data):
    try:
        p = TwinParams.from_dict(data)
    except PneuhapticError:
        return
    from pneuhaptic.sim.params import pack_plant

    packed = pack_plant(p)
    assert np.isfinite(packed).sum() >= packed.size - 1


def test_force_fit_refuses_overflowing_values():
    z = np.linspace(0.1, 20, 100)
    with pytest.raises(PneuhapticError):
        PolynomialForceModel().fit(z * 1e120, np.tile([0.0, 10.0], 50), z)


@pytest.mark.slow
def test_the_full_fuzz_set():
    """The same properties with 1,000 examples each (``pytest -m slow``)."""
    import subprocess
    import sys

    env = {**os.environ, "PNEUHAPTIC_FUZZ_EXAMPLES": "1000"}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", __file__, "-k", "not full_fuzz",
                           "-p", "no:cacheprovider"], env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-2000:]


def test_corrupt_model_files_give_clean_errors(tmp_path):
    from pneuhaptic.ident.force import PolynomialForceModel

    bad = tmp_path / "f.json"
    for text in ("{", "[]", '{"coefficients": {"z": "a"}}', '{"coefficients": {"w9": 1.0}}',
                 '{"coefficients": {}}'):
        bad.write_text(text)
        with pytest.raises(PneuhapticError):
            PolynomialForceModel.load(bad)
    for text in ('{"valve": "out", "a": -1, "b": 0.7, "c": 10}',
                 '{"valve": "sideways", "a": 1, "b": 1, "c": 1}'):
        bad.write_text(text)
        with pytest.raises(PneuhapticError):
            PowerFlowModel.load(bad)
