"""The shoe end to end: the stone scenario through the CLI, the variants, safety, the pulse."""

import json

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.cli import main
from pneuhaptic.control.signals import ST_IMMEDIATE, ST_MASS_BALANCE
from pneuhaptic.shoe.identify import shoe_models
from pneuhaptic.shoe.walk import walk
from pneuhaptic.sim.params import TwinParams


@pytest.fixture(scope="module")
def stone():
    return walk("stone@heel_lateral", n_steps=6)


def test_stone_scenario_end_to_end(tmp_path, capsys):
    code = main(["shoe", "--terrain", "stone@heel_lateral", "--steps", "4", "--json",
                 "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    m = json.loads(out)
    for key in ("bladders", "pitch_err_deg", "roll_err_deg", "stone_depth_mm",
                "spectrum_below_bw_pct", "air_std_l_per_step", "impulse_per_step_Ns",
                "body_weight_N", "step_period_s"):
        assert key in m
    assert set(m["bladders"]) == {"heel_medial", "heel_lateral", "midfoot_lateral",
                                  "forefoot_medial", "forefoot_lateral"}
    assert set(m["bladders"]["heel_lateral"]) == {"mean_N", "std_N", "max_N"}
    assert set(m["pitch_err_deg"]) == {"mean", "max"}
    # the stone holds the lateral heel up: the foot beside it sinks further, in the reference
    # terrain and in the shoe (both > 0.2 mm: well above the 1 um encoder and the settling)
    assert m["stone_depth_ref_mm"]["heel_lateral"] > 0.2
    assert m["stone_depth_mm"]["heel_lateral"] > 0.2
    assert m["impulse_per_step_Ns"] == pytest.approx(m["body_weight_N"] * m["step_period_s"], rel=0.02)
    assert 50.0 < m["spectrum_below_bw_pct"] <= 100.0
    assert m["air_std_l_per_step"] > 0
    logs = sorted(p.name for p in (tmp_path / "logs").glob("*.csv"))
    assert logs == ["shoe_foot.csv", "shoe_forefoot_lateral.csv", "shoe_forefoot_medial.csv",
                    "shoe_heel_lateral.csv", "shoe_heel_medial.csv", "shoe_midfoot_lateral.csv"]
    log = pd.read_csv(tmp_path / "logs" / "shoe_heel_lateral.csv", comment="#")
    assert {"time_s", "z_mm", "force_N", "pressure_psi", "pressure_true_psi"} <= set(log.columns)
    page = (tmp_path / "report.html").read_text()
    assert "Stone RENDERED" in page or "Stone NOT rendered" in page
    assert (tmp_path / "figures" / "shoe_strip.png").stat().st_size > 10_000


def test_bad_terrain_is_one_line_error(capsys):
    code = main(["shoe", "--terrain", "stone@toe"])
    err = capsys.readouterr().err
    assert code != 0 and "unknown zone 'toe'" in err and "Traceback" not in err


def test_true_pressure_stays_below_the_hard_limit(stone):
    # safety on the true channel, every bladder, every bladder variant: the 12 psig hard
    # limit of the actuator layer (0.3 psi: the relief valve cracks at 11.5 psig)
    for name in ("shoe", "no_pulse", "load_cell"):
        for log in stone.runs[name].logs.values():
            assert log["pressure_true_psi"].max() < 12.3


def test_heel_pulse_reaches_the_valves_at_once(stone):
    pulsed = stone.cfg.pulse.zones
    for zone in stone.cfg.names:
        status = stone.runs["shoe"].logs[zone]["status"].to_numpy().astype(int)
        flagged = (status & ST_IMMEDIATE) != 0
        # one pulse per contact on the pulsed zones only, none without the pulse
        assert flagged.any() == (zone in pulsed)
        off = stone.runs["no_pulse"].logs[zone]["status"].to_numpy().astype(int)
        assert not ((off & ST_IMMEDIATE) != 0).any()
    log = stone.runs["shoe"].logs[pulsed[0]]
    k = int(np.argmax((log["status"].to_numpy().astype(int) & ST_IMMEDIATE) != 0))
    ref = stone.runs["no_pulse"].logs[pulsed[0]]
    # with the bypass the inlet flows within 10 ms of contact; through the PWM latch not yet
    assert log["flow_in_lpm"].iloc[k:k + 10].max() > 1.0
    assert ref["flow_in_lpm"].iloc[k:k + 10].max() < log["flow_in_lpm"].iloc[k:k + 10].max()


def test_controllers_use_the_identified_model_not_the_twin():
    params = TwinParams()
    fitted = shoe_models(params).force.coefficients
    true = params.bladder.force_poly_mm_psi
    # fitted from a noisy bench log: close to the twin's eq. 4 but not its numbers
    assert fitted["z"] != true[0]
    assert fitted["z"] == pytest.approx(true[0], rel=0.3)


def test_load_cell_variant_and_reference_are_reported(stone):
    m = stone.metrics
    assert set(m["load_cell"]["bladders"]) == set(stone.cfg.names)
    assert m["heel_strike_peak_N"]["no_pulse"].keys() == m["heel_strike_peak_N"]["shoe"].keys()
    # the reference has no bladders, so no supply draw: the shoe's supply sags below its set
    env = TwinParams().environment
    assert m["supply_min_psig"] < env.supply_psig
    assert np.isnan(stone.runs["reference"].supply_pa).all()


def test_a_walk_over_the_memory_budget_is_refused(capsys):
    code = main(["shoe", "--steps", "1000", "--max-memory-gb", "0.1"])
    err = capsys.readouterr().err
    # four variants of 5.7e5 ticks of five bladders: ~3 GB, refused before it starts
    assert code == 2 and "--steps" in err and "--max-memory-gb" in err


def test_sagging_shared_supply_trips_the_mass_balance_check():
    from pneuhaptic.physics.supply import SupplyParams
    from pneuhaptic.shoe.config_file import load_config
    from pneuhaptic.shoe.run import simulate_shoe
    from pneuhaptic.shoe.terrain import parse_terrain

    cfg, params = load_config(), TwinParams()
    zt, models = parse_terrain("concrete", cfg), shoe_models(params)
    counts = {}
    for name, sup in (("ideal", SupplyParams()), ("shoe", cfg.supply)):
        run = simulate_shoe(cfg, zt, n_steps=6, params=params, models=models, supply=sup)
        status = np.concatenate([f["status"].to_numpy() for f in run.logs.values()]).astype(int)
        counts[name] = int(((status & ST_MASS_BALANCE) != 0).sum())
        if name == "ideal":  # an ideal regulator holds the set pressure exactly
            assert np.nanmax(np.abs(run.supply_pa - run.supply_pa[~np.isnan(run.supply_pa)][0])) < 1.0
    # the check assumes the set supply: with the droop of several open inlets it trips,
    # with an ideal supply it does not (docs/shoe.md, "A finding on the safeguards")
    assert counts["ideal"] == 0 and counts["shoe"] > 0
