"""Uncertainty by resampling the experiment (block bootstrap) and the degenerate-fit guards.

Coverage tests: small synthetic experiments whose noise is serially correlated within each
block (AR(1), as 1 kHz bench samples are); the truth must lie inside the reported 95 %
interval in at least 45 of 50 seeded repetitions (the issue's 90 %). OLS intervals on the
same data cover far less, which is why they are no longer reported.
"""

import json
import warnings
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from pneuhaptic.errors import IdentificationError, PneuhapticWarning
from pneuhaptic.ident.bootstrap import block_labels, bootstrap, percentile_intervals
from pneuhaptic.ident.flow import PowerFlowModel
from pneuhaptic.ident.flow_support import flow_guards
from pneuhaptic.ident.force import PolynomialForceModel, contact_cycles
from pneuhaptic.io.readers import read_log
from pneuhaptic.models.flow import PAPER_INLET_MAP
from pneuhaptic.models.force import PAPER_EQ4, ForceModel
from pneuhaptic.physics.lee import lohm_drive
from pneuhaptic.procedures.catalog import inlet_flow_test
from pneuhaptic.units import STANDARD_ATMOSPHERE_PSIA as ATM

REPS = 50


def ar1(rng, n, sigma, rho=0.95):
    return signal.lfilter([1.0], [1.0, -rho], rng.normal(0, sigma * np.sqrt(1 - rho**2), n))


def force_experiment(seed, levels=(0.0, 2.0, 4.0, 6.0, 8.0, 10.0), cycles=2, n=120):
    """Compress-release cycles at each level; AR(1) force noise of 3 N within each cycle."""
    rng = np.random.default_rng(seed)
    z1 = np.r_[np.linspace(0.2, 20, n // 2), np.linspace(20, 0.2, n // 2)]
    z = np.tile(z1, len(levels) * cycles)
    p = np.repeat(np.repeat(levels, cycles), n) + rng.normal(0, 0.02, z.size)
    noise = np.concatenate([ar1(rng, n, 3.0) for _ in range(len(levels) * cycles)])
    groups = np.repeat(np.arange(len(levels) * cycles), n)
    return z, p, PAPER_EQ4.predict(z, p) + noise, groups


def test_force_interval_covers_the_truth_in_90_percent_of_50_repetitions():
    hits = dict.fromkeys(PAPER_EQ4.coefficients, 0)
    ols_hits = dict.fromkeys(PAPER_EQ4.coefficients, 0)
    for seed in range(REPS):
        z, p, f, g = force_experiment(seed)
        m = PolynomialForceModel(seed=seed).fit(z, p, f, groups=g)
        ols = PolynomialForceModel(n_resamples=0).fit(z, p, f, groups=g)
        assert m.ci95_method_ == "block-bootstrap" and ols.ci95_method_ == "ols"
        for k, v in PAPER_EQ4.coefficients.items():
            hits[k] += m.ci95_[k][0] <= v <= m.ci95_[k][1]
            ols_hits[k] += ols.ci95_[k][0] <= v <= ols.ci95_[k][1]
    assert all(h >= 45 for h in hits.values()), hits
    # the serially correlated noise makes the OLS intervals too narrow
    assert sum(ols_hits.values()) < sum(hits.values()), (ols_hits, hits)


def test_force_prediction_band_holds_95_percent_of_new_measurements(tmp_path):
    z, p, f, g = force_experiment(0)
    m = PolynomialForceModel().fit(z, p, f, groups=g)
    z2, p2, f2, _ = force_experiment(99)
    lo, hi = m.prediction_band(z2, p2)
    inside = np.mean((f2 >= lo) & (f2 <= hi))
    assert 0.9 <= inside <= 1.0  # a 95 % band; 3 N AR(1) noise on a new experiment
    assert m.prediction_fraction_ >= m.bound_fraction_
    d = m.to_json_dict()
    assert d["ci95_method"] == "block-bootstrap" and d["prediction_fraction"] == m.prediction_fraction_
    assert set(d["ci95"]) == set(PAPER_EQ4.coefficients)
    m.save(tmp_path / "f.json")  # the frozen model keeps the band's fraction for controllers
    assert ForceModel.load(tmp_path / "f.json").prediction_fraction == pytest.approx(m.prediction_fraction_)


def test_compression_cycles_are_not_split_by_noise_about_zero():
    rng = np.random.default_rng(0)
    z1 = np.r_[np.zeros(50), np.linspace(0, 20, 100), np.linspace(20, 0, 100), np.zeros(50)]
    z = np.tile(z1, 3) + rng.normal(0, 0.05, 900)
    labels = contact_cycles(z)
    assert np.unique(labels).tolist() == [0, 1, 2]


DUTIES = np.arange(20.0, 101.0, 8.0)


def flow_experiment(seed, fmap=PAPER_INLET_MAP, duties=DUTIES, n=80):
    """Inlet fills at fixed duties; AR(1) flow-meter noise (2 %) within each fill."""
    rng = np.random.default_rng(seed)
    duty = np.repeat(duties, n)
    p = np.tile(np.linspace(0.5, 8.0, n), duties.size)
    drive = np.array([lohm_drive(10.0 + ATM, pi + ATM, 271.0, 1.0) for pi in p[:n]])
    drive = np.tile(drive, duties.size)
    noise = np.concatenate([ar1(rng, n, 0.02) for _ in duties])
    flow = drive / fmap.lohm(duty) * (1 + noise)
    return pd.DataFrame({"pressure_psi": p, "flow_lpm": flow, "duty_in_pct": duty,
                         "supply_psi": 10.0, "segment": np.repeat(np.arange(duties.size), n)})


def test_flow_interval_covers_the_truth_in_90_percent_of_50_repetitions():
    truth = {"a": PAPER_INLET_MAP.a, "b": PAPER_INLET_MAP.b, "c": PAPER_INLET_MAP.c}
    hits = dict.fromkeys(truth, 0)
    duty_hits = 0
    for seed in range(REPS):
        m = PowerFlowModel("in", flow_full_scale_lpm=1e3, flow_floor_lpm=0.0, settle_s=0,
                           seed=seed).fit(flow_experiment(seed))
        for k, v in truth.items():
            hits[k] += m.ci95_[k][0] <= v <= m.ci95_[k][1]
        keys = [k for k in m.ci95_ if k.startswith("duty_pct@")]
        assert len(keys) == 3
        lohm = float(keys[1].split("@")[1].removesuffix("Lohm"))
        lo, hi = m.ci95_[keys[1]]
        duty_hits += lo <= float(PAPER_INLET_MAP.duty_pct(lohm)) <= hi
    assert all(h >= 45 for h in hits.values()), hits
    assert duty_hits >= 45, duty_hits


def test_flow_json_has_ci95_and_duty_band():
    m = PowerFlowModel("in", flow_full_scale_lpm=1e3, flow_floor_lpm=0.0, settle_s=0).fit(
        flow_experiment(1))
    d = json.loads(json.dumps(m.to_json_dict()))
    assert set(d["ci95"]) >= {"a", "b", "c"} and d["degenerate"] == []
    lo, hi = m.duty_band(np.array([500.0, 2000.0]))
    mid = m.predict(np.array([500.0, 2000.0]))
    assert np.all(lo < mid) and np.all(mid < hi) and np.all(hi - lo < 5.0)  # points of duty


@pytest.fixture(scope="module")
def old_quick_inlet():
    """What ``inlet_flow_test(quick=True)`` recorded before issue 12: duties 20-100 % in
    steps of 20, 1.5 s each, nothing near the inlet's opening threshold (~15 %)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        return inlet_flow_test(duties_pct=(20.0, 40.0, 60.0, 80.0, 100.0), fill_s=1.5).frame


def test_quick_inlet_protocol_gives_c_at_its_bound_and_is_refused(old_quick_inlet):
    with pytest.raises(IdentificationError, match=r"inlet.csv: degenerate eq. 7 inlet flow map: c \(the "
                       r"dead band\) sits on its lower bound 0 %.*record duties near the valve's opening"):
        PowerFlowModel("in").fit(old_quick_inlet, source="inlet.csv")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = PowerFlowModel("in", allow_degenerate=True).fit(old_quick_inlet)
    assert any("degenerate" in str(w.message) for w in caught)
    assert m.degenerate_ and m.to_json_dict()["degenerate"] == list(m.degenerate_)


def test_todays_quick_inlet_protocol_pins_the_dead_band(bench_dir):
    # bench_dir holds inlet_flow_test(quick=True) (conftest), which now records the four
    # lowest duties (10-40 %): the dead band is measured, not on its bound
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        m = PowerFlowModel("in").fit(read_log(bench_dir / "flow_in.csv"))
    assert m.degenerate_ == ()
    assert 5.0 < m.c_ < 30.0  # the twin's inlet opens near 15 % at 40 Hz PWM
    assert m.ci95_["c"][0] < m.c_ < m.ci95_["c"][1]


def test_a_flow_map_giving_duties_beyond_100_percent_is_degenerate():
    lohm = np.geomspace(300, 3000, 200)
    duty = 50 + 10 * np.log(lohm / 300)
    res = SimpleNamespace(x=np.array([np.log(5e4), 0.5, 10.0]), fun=np.zeros(200) + 0.5,
                          jac=np.column_stack([lohm**-0.5, -np.log(lohm) * lohm**-0.5, np.ones(200)]))
    reasons = flow_guards(res, lohm, duty)
    assert any("outside 0-100 %" in r for r in reasons), reasons
    res.x = np.array([np.log(2958.0), 0.6, 14.5])  # the full inlet test's map: 27-72 % here
    assert flow_guards(res, lohm * 2.5, duty) == []


def test_rank_deficient_force_design_is_refused():
    z = np.tile(np.linspace(0.5, 20, 100), 4)
    p = 0.5 * z  # pressure proportional to compression: zP and z2 are the same column
    with pytest.raises(IdentificationError, match="not identifiable"):
        PolynomialForceModel().fit(z, p, 20 * z)


def test_bootstrap_helpers():
    labels, members = block_labels(np.array([3, 1, 3, 2, 1]))
    assert labels.tolist() == [1, 2, 3] and [m.tolist() for m in members] == [[1, 4], [3], [0, 2]]
    x = np.random.default_rng(0).normal(0, 1, 40)
    samples = bootstrap(40, lambda c: np.array([np.sum(c * x) / 40]), n_resamples=400)
    ci = percentile_intervals(["mean"], samples)
    se = x.std() / np.sqrt(40)
    assert ci["mean"][1] - ci["mean"][0] == pytest.approx(2 * 1.96 * se, rel=0.15)
    assert percentile_intervals(["mean"], samples[:5]) == {}
    with pytest.raises(ValueError, match="at least 2 blocks"):
        bootstrap(1, lambda c: c)
