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
from pneuhaptic.io.logs import read_log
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


def _fit_all(path):
    """Every estimator on one file: each must raise PneuhapticError or give finite values."""
    outcomes = []
    for fit in (
        lambda: PolynomialForceModel().fit(*(read_log(path, required=c)[c[i]] for i in range(3)
                                             for c in [["z_mm", "pressure_psi", "force_N"]])),
        lambda: PowerFlowModel("out").fit(read_log(path, required=["pressure_psi", "flow_lpm",
                                                                    "duty_out_pct"])),
        lambda: VolumeModel().fit(*(read_log(path, required=["z_mm", "pressure_psi"])[c]
                                    for c in ("z_mm", "pressure_psi"))),
        lambda: SecondOrderFit().fit(*(read_log(path, required=["time_s", "pressure_des_psi",
                                                                "pressure_psi"])[c]
                                       for c in ("time_s", "pressure_des_psi", "pressure_psi"))),
    ):
        try:
            model = fit()
        except PneuhapticError:
            outcomes.append("error")
            continue
        numbers = [v for v in _numbers(model.to_json_dict())]
        assert all(np.isfinite(numbers)), model.to_json_dict()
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
    assert len(outcomes) == 4 and set(outcomes) <= {"error", "fit"}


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
