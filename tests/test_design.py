"""Design study: levers, the sweep file, the analysis and the report (fast, no twin runs
except where named)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.errors import ParameterError
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.studies.analysis import pareto, partial_dependence, reach_goal, summary
from pneuhaptic.studies.levers import LEVERS, apply_levers, lever_values
from pneuhaptic.studies.spec import parse_spec
from pneuhaptic.studies.store import COLUMNS, DesignStore, rows_frame

BASE = TwinParams()


def test_no_lever_change_is_the_start():
    # the starting design must be the twin itself, bit for bit, or its row is not the start
    assert apply_levers(BASE, {}) == BASE
    assert apply_levers(BASE, lever_values(BASE)) == BASE


def test_outlet_valves_in_parallel_add_conductance():
    # n equal valves of L Lohm in parallel pass n times the flow: combined L / n. The two
    # slots together are 1 / (1/L0 + 1/L1); with 4 valves they must pass twice that.
    p = apply_levers(BASE, {"n_outlets": 4})

    def combined(params):
        return 1.0 / sum(1.0 / o.lohm for o in params.outlets)

    assert combined(p) == pytest.approx(combined(BASE) / 2.0, rel=1e-12)
    q = apply_levers(BASE, {"outlet_lohm": 285.0})  # half the default 570 Lohm per valve
    assert combined(q) == pytest.approx(combined(BASE) / 2.0, rel=1e-12)


def test_scales_touch_only_their_terms():
    p = apply_levers(BASE, {"stiffness_scale": 0.5, "switching_scale": 2.0})
    c0, c1 = BASE.bladder.force_poly_mm_psi, p.bladder.force_poly_mm_psi
    # elastic terms z, z^2, z^3 halve; the pressure (contact-area) terms zP, z^2 P stay
    assert [c1[i] / c0[i] for i in (0, 1, 3)] == pytest.approx([0.5] * 3)
    assert (c1[2], c1[4]) == (c0[2], c0[4])
    assert p.inlet.opening_time_s == pytest.approx(2 * BASE.inlet.opening_time_s)
    assert p.outlets[1].coil_rise_time_s == pytest.approx(2 * BASE.outlets[1].coil_rise_time_s)
    assert p.inlet.pull_in_current_frac == BASE.inlet.pull_in_current_frac
    assert p.inlet.pull_in_delay_s == pytest.approx(2 * BASE.inlet.pull_in_delay_s)


def test_impossible_designs_are_refused_with_the_twins_message():
    with pytest.raises(ParameterError, match="volume"):
        apply_levers(BASE, {"volume_ml": 30.0})  # below the 42.8 mL eq. 4 sweeps over 20 mm
    with pytest.raises(ParameterError, match="n_outlets"):
        apply_levers(BASE, {"n_outlets": 1.5})
    with pytest.raises(ParameterError, match="unknown lever"):
        apply_levers(BASE, {"voltage": 12.0})


def test_grid_has_every_combination_and_the_start_first():
    spec = parse_spec({"levers": {"pwm_hz": [40, 80, 120], "supply_psig": {"min": 10, "max": 20, "num": 2}}})
    designs = spec.designs(lever_values(BASE))
    # 3 x 2 combinations; the start (40 Hz, 10 psig) is one of them, so it is not repeated
    assert len(designs) == 6
    assert designs[0] == lever_values(BASE)
    assert {(d["pwm_hz"], d["supply_psig"]) for d in designs} == {
        (f, s) for f in (40.0, 80.0, 120.0) for s in (10.0, 20.0)}


def test_latin_hypercube_stratifies_each_lever():
    spec = parse_spec({"sweep": {"sampling": "lhs", "samples": 20, "seed": 1},
                       "levers": {"pwm_hz": {"min": 20, "max": 120}, "n_outlets": [1, 2, 3, 4],
                                  "outlet_lohm": {"min": 100, "max": 1000, "log": True}}})
    d = pd.DataFrame(spec.designs(lever_values(BASE))[1:])
    assert len(d) == 20
    # Latin hypercube: exactly one sample in each of the 20 equal strata of every range
    strata = np.floor((d["pwm_hz"] - 20) / 100 * 20).astype(int)
    assert sorted(strata) == list(range(20))
    logs = np.floor(np.log(d["outlet_lohm"] / 100) / np.log(10) * 20).astype(int)
    assert sorted(logs) == list(range(20))
    assert set(d["n_outlets"]) == {1.0, 2.0, 3.0, 4.0}  # a list is a choice, each 5 times
    assert d["n_outlets"].value_counts().tolist() == [5, 5, 5, 5]


@pytest.mark.parametrize("data, match", [
    ({"levers": {"voltage": [1, 2]}}, "unknown lever 'voltage'"),
    ({"levers": {}}, "at least one lever"),
    ({"sweep": {"sampling": "random"}, "levers": {"pwm_hz": [40]}}, "expected 'grid' or 'lhs'"),
    ({"levers": {"pwm_hz": {"min": 40, "max": 80}}}, "grid range needs num"),
    ({"levers": {"pwm_hz": {"min": 80, "max": 40, "num": 2}}}, "min < max"),
    ({"levers": {"n_outlets": [1, 2.5]}}, "whole number"),
    ({"sweep": {"protocol": "fast"}, "levers": {"pwm_hz": [40]}}, "protocol"),
    ({"tracking": {"rates_mm_s": [500]}, "levers": {"pwm_hz": [40]}}, "0-200 mm/s"),
    ({"tracking": {"controller": "bang"}, "levers": {"pwm_hz": [40]}}, r"controller='bang'"),
])
def test_bad_spec_names_the_key(data, match):
    with pytest.raises(ParameterError, match=match):
        parse_spec(data, "s.toml")


def test_controller_defaults_to_the_sound_smc_and_enters_the_design_id():
    # rows tracked with another law must never be reused: the law is part of every id
    from pneuhaptic.studies.spec import design_id

    lev = {"levers": {"pwm_hz": [40]}}
    smc = parse_spec(lev)
    pd_ = parse_spec({**lev, "tracking": {"controller": "pd"}})
    assert smc.tracking.law == "smc" and pd_.tracking.law == "pd"
    v = {"pwm_hz": 40.0}
    assert design_id(v, smc.settings(), "h") != design_id(v, pd_.settings(), "h")


def _table(rows):
    start = lever_values(BASE)
    full = [{**start, "design_id": f"d{i}", "status": "ok", **r} for i, r in enumerate(rows)]
    return rows_frame(full)


def test_pareto_keeps_exactly_the_non_dominated():
    t = _table([
        dict(n_changes=0, bandwidth_hz=7.0, air_ml_per_compression=150, pwm_hz=40, track_mean_N=8),
        dict(n_changes=1, bandwidth_hz=11.0, air_ml_per_compression=120, pwm_hz=80, track_mean_N=6),
        # dominated by the one above: slower, more air, same PWM
        dict(n_changes=1, bandwidth_hz=9.0, air_ml_per_compression=200, pwm_hz=80, track_mean_N=6),
        dict(n_changes=2, bandwidth_hz=12.0, air_ml_per_compression=300, pwm_hz=120, track_mean_N=40),
        dict(n_changes=3, bandwidth_hz=10.5, air_ml_per_compression=100, pwm_hz=60, track_mean_N=7),
    ])
    assert set(pareto(t)["design_id"]) == {"d0", "d1", "d3", "d4"}
    # 10 Hz and tracking no worse than the start's 8 N: d1 (one change) before d4 (three)
    assert reach_goal(t)["design_id"].tolist() == ["d1", "d4"]
    s = summary(t)
    assert s["n_reach_10hz"] == 2 and s["reach_10hz"][0]["design_id"] == "d1"
    assert s["baseline"]["bandwidth_hz"] == 7.0


def test_partial_dependence_averages_the_other_levers():
    rows = [dict(n_changes=int(f != 40) + int(s != 10), pwm_hz=f, supply_psig=s,
                 bandwidth_hz=0.1 * f + 0.2 * s, air_ml_per_compression=1.0)
            for f in (40, 80) for s in (10, 20)]
    t = _table(rows)
    pdp = partial_dependence(t, "pwm_hz")
    # the bandwidth is additive, so the mean over supply at each PWM differs by 0.1 x 40 Hz
    assert pdp["value"].tolist() == [40.0, 80.0]
    assert pdp["bandwidth_hz"].diff().iloc[1] == pytest.approx(4.0)
    assert summary(t)["lever_effects_hz"] == pytest.approx({"pwm_hz": 4.0, "supply_psig": 2.0})


def test_failed_designs_are_kept_and_never_counted():
    t = _table([dict(n_changes=0, bandwidth_hz=7.0, air_ml_per_compression=1, track_mean_N=8),
                dict(n_changes=1, pwm_hz=80, status="failed", error="fit refused")])
    assert math.isnan(t.loc[1, "bandwidth_hz"]) and t.loc[1, "error"] == "fit refused"
    assert summary(t)["n_ok"] == 1 and summary(t)["n_designs"] == 2


def test_store_appends_atomically_and_drops_duplicates(tmp_path):
    store = DesignStore(tmp_path / "designs")
    row = {**lever_values(BASE), "design_id": "a", "status": "ok", "bandwidth_hz": 7.0}
    store.append([row])
    store.append([{**row, "design_id": "b"}, {**row, "bandwidth_hz": 99.0}])  # "a" again
    t = store.table()
    assert t["design_id"].tolist() == ["a", "b"] and t["bandwidth_hz"].tolist() == [7.0, 7.0]
    store.compact()
    assert len(store.parts()) == 1 and store.table().equals(t)
    assert list(t.columns) == COLUMNS
    assert not list((tmp_path / "designs").glob(".*tmp"))


def test_report_draws_every_lever(tmp_path):
    from pneuhaptic.report.design import write_design_report

    rows = [dict(n_changes=int(f != 40) + int(s != 10), pwm_hz=f, supply_psig=s,
                 bandwidth_hz=0.1 * f + 0.2 * s, air_ml_per_compression=100.0 + s, track_mean_N=8.0)
            for f in (40, 80) for s in (10, 20)]
    t = _table(rows)
    page = write_design_report(t, summary(t), tmp_path)
    text = page.read_text()
    assert (tmp_path / "fig_design_pd_pwm_hz.png").stat().st_size > 1000
    assert (tmp_path / "fig_design_pareto.png").exists()
    assert "Cheapest designs reaching 10 Hz" in text and "fig_design_pd_supply_psig.png" in text


def test_every_lever_has_a_unit_and_a_setter():
    for name in LEVERS:
        start = lever_values(BASE)[name]
        new = 3.0 if name == "n_outlets" else (start * 1.1 if start else -1.0)
        changed = apply_levers(BASE, {name: new})
        assert changed != BASE, name  # each lever really changes the twin
    assert dataclasses.is_dataclass(LEVERS["pwm_hz"])


def test_a_run_that_went_to_its_safe_state_does_not_reach_the_goal():
    t = _table([
        dict(n_changes=0, bandwidth_hz=7.0, air_ml_per_compression=150, track_mean_N=8, safe_frac=0.0),
        dict(n_changes=1, bandwidth_hz=15.0, air_ml_per_compression=50, track_mean_N=4, safe_frac=0.3),
        dict(n_changes=2, bandwidth_hz=12.0, air_ml_per_compression=140, track_mean_N=7, safe_frac=0.0),
    ])
    # the vented run counts few samples and little air: low error and air, nothing tracked
    assert reach_goal(t)["design_id"].tolist() == ["d2"]
