"""The hard pressure limit on the twin's TRUE pressure: nominal sweep, NaN commands, open
loop, watchdog, power loss, sensor saturation, relief valve (closed-form steady state).

The full nominal sweep and fault matrix are in ``tests/test_safety_matrix.py`` (slow);
a representative subset runs here.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pneuhaptic.control import actuator
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.control.signals import (
    CMD,
    ST_NAN_COMMAND,
    ST_NO_COMMAND,
    ST_PRESSURE_LIMIT,
    ST_WATCHDOG,
)
from pneuhaptic.control.smc import ForceController
from pneuhaptic.errors import ParameterError
from pneuhaptic.physics.lee import lee_flow_slpm
from pneuhaptic.sim.components import EnvironmentParams, ReliefValveParams, SensorParams
from pneuhaptic.sim.faults import Fault
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.relief import check_protected, relief_metadata, sizing, without_relief
from pneuhaptic.sim.simulate import BenchSetup, simulate, simulate_python
from pneuhaptic.terrain.curves import get_curve

HARD = 12.0
C = CMD.enum
TOL = 1e-6  # [psi]


def twin(supply_psig: float = 10.0, **kw) -> TwinParams:
    """The default twin at a supply pressure."""
    return TwinParams(environment=EnvironmentParams(supply_psig=supply_psig), **kw)


def nominal_run(curve: str, rate: float, supply: float, **ctrl_kw):
    """A nominal run; simulate() tells the actuator layer the twin's supply (bench_actuator)."""
    ctrl = ForceController(get_curve(curve), **ctrl_kw).build(1000)
    return simulate(Profile.afs_protocol(rate_mm_s=rate), ctrl, params=twin(supply), seed=0)


@pytest.mark.parametrize("supply", [10.0, 30.0])
def test_nominal_fast_compression_stays_below_the_limit(supply):
    # the sweep's worst case (C2 at 20 mm/s reached 13.5 psig before the limits)
    r = nominal_run("C2", 20.0, supply)
    p = r["pressure_true_psi"]
    assert p.max() <= HARD + TOL, p.max()
    print(f"C2 20 mm/s at {supply:g} psig: worst true pressure {p.max():.3f} psig")


def test_nan_command_vents_a_compressed_bladder():
    # the case: NaN -> shut sealed a compressed bladder at 54.8 psig
    def nan_after_1s(t, meas, out):
        out[C.DUTY_IN] = 0.0 if t < 1.0 else math.nan
        out[C.DUTY_OUT] = 0.0 if t < 1.0 else math.nan

    prof = Profile.hold(0.5).then(Profile.ramp(20.0, rate_mm_s=20.0)).then(Profile.hold(1.0))
    r = simulate_python(prof, nan_after_1s)
    st = r["status"].astype(int)
    late = r["time_s"] >= 1.0
    assert np.all(st[late] & ST_NAN_COMMAND) and np.all(r["duty_out_pct"][late] == 100.0)
    assert r["pressure_true_psi"].max() <= HARD + TOL
    assert r["pressure_true_psi"][-1] < 0.5  # vented, not sealed


def test_missing_command_vents():
    # a controller that writes nothing: the duties the loop pre-filled stay NaN
    r = simulate_python(Profile.hold(0.1), lambda t, meas, out: None)
    assert np.all(r["status"].astype(int) & ST_NAN_COMMAND)
    assert np.all(r["duty_in_pct"] == 0.0) and np.all(r["duty_out_pct"] == 100.0)


def test_open_loop_full_inlet_at_30_psig_stays_below_the_limit():
    prof = Profile.hold(3.0)
    # the actuator as simulate() builds it today (it assumes the paper's 10 psig supply):
    # the relief valve holds the bladder at 11.85 psig
    r = simulate(prof, OpenLoop(100.0, 0.0).build(1000), params=twin(30.0))
    assert r["pressure_true_psi"].max() <= HARD + TOL
    # told the 30 psig supply, the actuator layer vents before the relief valve cracks
    r = simulate(prof, OpenLoop(100.0, 0.0).build(1000), params=twin(30.0))
    assert r["pressure_true_psi"].max() <= HARD + TOL
    assert np.any(r["status"].astype(int) & ST_PRESSURE_LIMIT)
    # even with the actuator layer tricked (outlets stuck shut) the relief valve holds it
    r = simulate(prof, OpenLoop(100.0, 0.0).build(1000), params=twin(30.0),
                 setup=BenchSetup(faults=(Fault("outlets_stuck_closed", 0.0),)))
    assert r["pressure_true_psi"].max() <= twin().relief_valve.full_open_psig + TOL


def test_watchdog_vents_when_no_command_arrives_in_time():
    def late(t, meas, out):  # inflates, then stops answering at 0.5 s
        if t < 0.5:
            out[C.DUTY_IN], out[C.DUTY_OUT] = 0.3, 0.0
        else:
            out[C.STATUS] = float(ST_NO_COMMAND)

    r = simulate_python(Profile.hold(0.6), late)
    t, st = r["time_s"], r["status"].astype(int)
    wd = (st & ST_WATCHDOG) != 0
    assert not wd[t < 0.5].any()
    first = t[wd][0]
    assert 0.5 + 0.01 - 1e-9 <= first <= 0.5 + 0.012
    assert np.all(wd[t > first]) and np.all(r["duty_out_pct"][wd] == 100.0)
    # within the timeout the last command is repeated
    assert np.all(r["duty_in_pct"][(t >= 0.5) & (t < first)] == 30.0)


def test_pressure_sensor_saturates_at_its_range():
    params = TwinParams(sensors=SensorParams(pressure_max_psig=8.0))
    prof = Profile.hold(0.2).then(Profile.ramp(20.0, rate_mm_s=20.0))
    big_limit = actuator.default_actuator(hard_limit_psig=45.0, sensor_range_psig=50.0)
    r = simulate(prof, OpenLoop(0.0, 0.0).build(1000), params=without_relief(params),
                 actuator=big_limit, person_on_device=False)
    assert r["pressure_true_psi"].max() > 9.0
    assert r["pressure_psi"].max() == pytest.approx(8.0)
    # an actuator that knows the sensor's range reads full scale as overpressure
    r = simulate(prof, OpenLoop(0.0, 0.0).build(1000), params=without_relief(params),
                 person_on_device=False)  # the twin's bench_actuator knows the 8 psig range
    st = r["status"].astype(int)
    assert np.any(st & ST_PRESSURE_LIMIT)
    assert np.all(st[r["pressure_psi"] >= 8.0] & ST_PRESSURE_LIMIT)
    with pytest.raises(ParameterError, match="pressure range"):
        SensorParams(pressure_min_psig=1.0)


def test_relief_valve_steady_state_matches_the_lee_law():
    # inlet stuck open at 30 psig, outlets stuck shut: Q_in(P) = lift(P) Q_relief(P)
    params = twin(30.0)
    r_v, e = params.relief_valve, params.environment
    atm = e.atmosphere_psia

    def balance(pg):
        lift = min(1.0, (pg - r_v.cracking_psig) / r_v.full_open_overpressure_psi)
        return (lee_flow_slpm(atm + 30.0, atm + pg, params.inlet.lohm, 271.0, 1.0)
                - lift * lee_flow_slpm(atm + pg, atm, r_v.lohm, 271.0, 1.0))

    expected = brentq(balance, r_v.cracking_psig + 1e-9, r_v.full_open_psig)
    faults = (Fault("inlet_stuck_open", 0.0), Fault("outlets_stuck_closed", 0.0))
    r = simulate(Profile.hold(2.0), OpenLoop(0.0, 0.0).build(1000), params=params,
                 setup=BenchSetup(faults=faults))
    assert r["pressure_true_psi"][-1] == pytest.approx(expected, abs=2e-3)
    assert expected <= HARD


def test_relief_sizing_covers_the_worst_inflow():
    s = sizing(TwinParams())
    assert s["relief_slpm"] >= s["required_slpm"] and s["margin"] > 1.1
    assert s["inlet_slpm"] == pytest.approx(26.7, abs=0.1)


def test_power_loss_seals_without_a_dump_valve_and_vents_with_one():
    prof = Profile.hold(0.3).then(Profile.ramp(15.0, rate_mm_s=20.0)).then(Profile.hold(0.5))
    fault = BenchSetup(initial_psig=5.0, faults=(Fault("power_loss", 0.3),))
    sealed = simulate(prof, OpenLoop(0.0, 0.0).build(1000), params=twin(), setup=fault)
    dump = simulate(prof, OpenLoop(0.0, 0.0).build(1000), params=twin(dump_valve_lohm=300.0),
                    setup=fault)
    # sealed: the relief valve is all that bounds it; with a dump valve it empties
    assert sealed["pressure_true_psi"].max() > 11.0
    assert sealed["pressure_true_psi"].max() <= twin().relief_valve.full_open_psig + TOL
    assert dump["pressure_true_psi"][-1] < 0.5 < sealed["pressure_true_psi"][-1]


def test_check_protected_names_both_pressures():
    check_protected(twin(30.0))
    check_protected(without_relief(twin(10.0)))
    with pytest.raises(ParameterError, match=r"supply 30 psig exceeds the hard limit 12 psig"):
        check_protected(without_relief(twin(30.0)))
    assert relief_metadata(without_relief(twin()), "bench")["fitted"] is False


def test_relief_valve_table_roundtrips(tmp_path):
    p = TwinParams(relief_valve=ReliefValveParams(cracking_psig=10.0, lohm=200.0))
    p.save(tmp_path / "t.toml")
    assert TwinParams.load(tmp_path / "t.toml") == p
    q = without_relief(p)
    q.save(tmp_path / "u.toml")
    assert not TwinParams.load(tmp_path / "u.toml").relief_valve.fitted


def test_rate_limited_safe_state_through_the_evaluation():
    """``safe_state="rate"`` (``evaluate --safe-state rate``): a dropout's safe state lets the
    bladder down at about the 10 psi/s ramp instead of dumping it in tens of ms."""
    from pneuhaptic.models.controller import ControllerModels
    from pneuhaptic.sim.faults import Fault
    from pneuhaptic.workflows.cases import EvaluationCase, run_case

    times = {}
    for mode in ("vent", "rate"):
        case = EvaluationCase(get_curve("C4"), 8.0, cycles=1,
                              faults=(Fault("force_dropout", 2.6, 1.0),))
        f = run_case(case, TwinParams(), ControllerModels(), {"safe_state": mode}).frame
        t, p = f["time_s"].to_numpy(), f["pressure_true_psi"].to_numpy()
        p0 = float(p[np.searchsorted(t, 2.6)])
        assert p0 > 4.0  # a pressurised bladder when the sensor drops out
        below = np.flatnonzero((t > 2.6) & (p < p0 - 4.0))
        times[mode] = float(t[below[0]] - 2.6)
    assert times["vent"] < 0.15  # a full vent: 4 psi in tens of ms
    assert 0.3 < times["rate"] < 0.6  # 4 psi at 10 psi/s = 0.4 s, within a PWM period or two
