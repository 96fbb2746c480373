"""The design procedure (control/dead_time.py, control/design.py), the controller config
and ``--gain`` (workflows/controllers.py, cli/gains.py), the chatter and cost metrics
(workflows/metrics.py), and the predicted limit-cycle onset against the twin."""

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.cli import main
from pneuhaptic.cli.gains import parse_gains
from pneuhaptic.control.dead_time import DeadTime, onset_gain_rad_s
from pneuhaptic.control.design import GAIN_NAMES, DesignInputs, design
from pneuhaptic.errors import ParameterError, PneuhapticError
from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.terrain.curves import get_curve
from pneuhaptic.workflows.cases import EvaluationCase, run_case
from pneuhaptic.workflows.controllers import (
    controller_kwargs,
    read_config,
    tune,
    write_config,
)
from pneuhaptic.workflows.metrics import air_std_l, reversals_per_s

PAPER_INPUTS = DesignInputs(ControllerModels(), pwm_hz=40.0, duty_rmse_pct=(3.0, 3.5))


def test_onset_of_an_integrator_under_a_hold_is_two_over_the_period():
    # x[k+1] = (1 - K T) x[k] turns unstable at K T = 2 (0.1 % for the bisection and step)
    for period in (0.025, 0.1):
        assert onset_gain_rad_s(period, 0.0, 0.0) == pytest.approx(2 / period, rel=1e-3)
    # a pulse that lands within the period leaves it there; a filter on the reading
    # changes it, and a slower PWM lowers it in proportion
    assert onset_gain_rad_s(0.025, 0.0044, 0.0) == pytest.approx(80.0, rel=1e-3)
    assert onset_gain_rad_s(0.025, 0.0044, 0.02) != pytest.approx(80.0, rel=0.02)


def test_dead_time_refuses_negative_times():
    with pytest.raises(ParameterError, match="valve_s"):
        DeadTime(0.025, -1e-3, 1e-3, 4e-3)


def test_design_keeps_every_linear_loop_below_the_margin():
    d = design(PAPER_INPUTS, get_curve("C3"))
    lam = d.gains["smc"]["boundary_bandwidth_rad_s"]
    assert lam == pytest.approx(d.onset_force_rad_s / PAPER_INPUTS.margin)
    assert d.gains["cascade"]["pressure_gain_rad_s"] == pytest.approx(
        d.onset_pressure_rad_s / PAPER_INPUTS.margin)
    # the paper's maps: valve delay = 16 % of the 25 ms period
    assert d.dead_time.valve_s == pytest.approx(0.16 * 0.025)
    for cell in d.predicted.values():
        # nominal b <= b_u, so the balance condition holds the loop gain at or below lambda
        assert cell["loop_gain_rad_s"] <= lam * (1 + 1e-9)
        assert cell["pd_loop_gain_rad_s"] <= lam * (1 + 1e-9)
    # rho grows with the rate (the compression terms and F_des' scale with z')
    rho = [d.predicted[r]["rho_max_lpm"] for r in ("2", "4", "8", "20")]
    assert rho == sorted(rho) and rho[-1] > 5 * rho[0]


def test_design_reports_where_the_curve_asks_more_than_the_valves_deliver():
    d = design(PAPER_INPUTS, get_curve("C4"))
    # C4 near the supply pressure at 20 mm/s: the inlet's capacity falls below rho there
    assert d.predicted["20"]["clipped_mm"]
    assert d.predicted["20"]["clipped_fraction"] >= d.predicted["2"]["clipped_fraction"]


def test_config_round_trips_and_unknown_gain_names_are_refused(tmp_path):
    cfg = tune(PAPER_INPUTS, [get_curve("C1")], (20.0,))
    path = write_config(tmp_path / "ctrl.toml", cfg)
    back = read_config(path)
    assert back["curves"]["C1"]["gains"] == cfg["curves"]["C1"]["gains"]
    kw = controller_kwargs("cascade", "C1", 20.0, back, {"lead_s": 0.01})
    assert kw["law"] == "cascade" and kw["lead_s"] == 0.01
    paper = controller_kwargs("smc-paper", "C1", 20.0, None)
    assert (paper["rho_form"], paper["beta0_m3_s"], paper["mu_n"]) == ("paper", 5e-5, 5.0)
    with pytest.raises(ParameterError, match="no design for curve 'C2'"):
        controller_kwargs("smc", "C2", 2.0, back)
    text = path.read_text().replace("lead_s", "lead_ms")
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ParameterError, match="unknown gain 'lead_ms'; valid names: beta0_m3_s"):
        read_config(tmp_path / "bad.toml")


@pytest.mark.parametrize("item, match", [
    ("presure_gain_rad_s=20", "unknown gain; valid names: " + ", ".join(GAIN_NAMES)),
    ("pressure_gain=20", "valid names"),
    ("pressure_gain_rad_s", "expected NAME=VALUE"),
    ("lead_s=fast", "expected a number"),
    ("lead_s=nan", "finite"),
])
def test_gain_flags_are_checked(item, match):
    with pytest.raises(PneuhapticError, match=match):
        parse_gains([item])


def test_gain_typo_is_a_one_line_cli_error_listing_the_names(capsys):
    code = main(["evaluate", "--curves", "C3", "--rates", "20", "--gain", "beta_m3_s=1e-5"])
    err = capsys.readouterr().err
    assert code != 0
    assert "unknown gain" in err and "beta0_m3_s" in err and "Traceback" not in err
    assert "pressure_gain_rad_s" in err  # the full list


def test_help_lists_the_gain_names_with_units(capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    out = capsys.readouterr().out
    assert "pressure_gain_rad_s" in out and "[rad/s]" in out and "smc-paper" in out


def test_reversals_count_sign_changes_across_the_dead_zone():
    t = np.arange(0, 2.0, 0.001)
    q = np.zeros_like(t)
    q[100:200] = 1.0   # inflate
    q[300:400] = -1.0  # vent after shut samples: one reversal
    q[400:500] = 1.0   # back: two
    q[600:700] = 1.0   # same sign after the dead zone: not a reversal
    f = pd.DataFrame({"time_s": t, "q_des_lpm": q})
    assert reversals_per_s(f) == pytest.approx(2 / t[-1])


def test_air_per_cycle_integrates_the_inlet_flow():
    t = np.arange(0, 60.0, 0.001)
    f = pd.DataFrame({"time_s": t, "flow_in_lpm": np.full_like(t, 2.0)})
    assert air_std_l(f, cycles=2) == pytest.approx(1.0, rel=1e-4)  # 2 L/min for 1 min / 2


def _onset(law, ks, cfg, models, params):
    """First gain of the sweep at which the run's reversals exceed 4 per second."""
    curve = get_curve("C3")
    for k in ks:
        if law == "cascade":  # the pressure loop alone: its gain is k
            ov = {"pressure_gain_rad_s": k, "force_integral_rad_s": 0.0}
        else:  # PD: kp such that the nominal loop gain at the largest b is k
            pred = cfg["curves"]["C3"]["predicted"]["4"]
            ov = {"kp_m3_s_per_n": cfg["curves"]["C3"]["gains"]["pd"]["kp_m3_s_per_n"] * k
                  / pred["pd_loop_gain_rad_s"]}
        r = run_case(EvaluationCase(curve, 4.0, law, cycles=1), params, models, config=cfg,
                     overrides=ov)
        if r.metrics["reversals_per_s"] > 4.0:
            return k
    return np.inf


@pytest.fixture(scope="module")
def identified(bench_dir):
    """Models identified from the twin's quick bench logs, as a user's would be."""
    from pneuhaptic.ident.flow import PowerFlowModel
    from pneuhaptic.ident.force import PolynomialForceModel
    from pneuhaptic.ident.volume import VolumeModel
    from pneuhaptic.io.logs import read_log
    from pneuhaptic.models.flow import AllocationParams

    params = TwinParams()
    env = params.environment
    f = read_log(bench_dir / "force.csv", experiment="force")
    force = PolynomialForceModel().fit(f["z_mm"], f["pressure_psi"], f["force_N"])
    v = read_log(bench_dir / "volume.csv", experiment="volume")
    vol = VolumeModel(force_model=force.model_).fit(v["z_mm"], v["pressure_psi"])
    flows = {}
    for valve in ("in", "out"):
        m = PowerFlowModel(valve, supply_psig=env.supply_psig, pwm_hz=params.pwm_hz)
        flows[valve] = m.fit(read_log(bench_dir / f"flow_{valve}.csv", experiment="flow",
                                      supply_psi=env.supply_psig))
    alloc = AllocationParams(inlet=flows["in"].map_, outlet=flows["out"].map_,
                             supply_psig=env.supply_psig)
    models = ControllerModels.from_identified(force.model_, vol.model_, alloc)
    inp = DesignInputs(models, pwm_hz=params.pwm_hz,
                       duty_rmse_pct=(flows["in"].rmse_pct_, flows["out"].rmse_pct_),
                       volume=vol.model_)
    return models, params, inp


@pytest.mark.slow
@pytest.mark.parametrize("law, key", [("cascade", "onset_pressure_rad_s"),
                                      ("pd", "onset_force_rad_s")])
def test_predicted_limit_cycle_onset_matches_the_twin(identified, law, key):
    # raise the loop gain in 10 % steps until the valves start reversing (> 4/s, the
    # chatter limit of docs/control.md); the design predicts that gain from the
    # identified maps' PWM period and dead band alone: within 30 % (issue #13)
    models, params, inp = identified
    cfg = tune(inp, [get_curve("C3")], (4.0,))
    pred = cfg["curves"]["C3"]["design"][key]
    ks = pred * np.arange(0.5, 2.01, 0.1)
    measured = _onset(law, ks, cfg, models, params)
    print(f"onset {law}: measured {measured:.1f} rad/s, predicted {pred:.1f} rad/s")
    assert abs(measured / pred - 1) <= 0.30, (measured, pred)
