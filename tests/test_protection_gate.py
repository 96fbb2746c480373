"""The protection gate (issue #24): a controller run with a person on the device starts
only when the twin holds the hard limit against a stuck-open inlet at its supply and the
profile's fastest compression (the relief valve alone; without one, the supply at or below
the limit and both outlets). Figures: ``docs/safety.md``.
"""

import dataclasses

import numpy as np
import pytest

from pneuhaptic.cli import main
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.errors import ParameterError
from pneuhaptic.sim.components import EnvironmentParams, ReliefValveParams
from pneuhaptic.sim.faults import Fault
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.protection import assess, check_protection, check_run, fastest_compression_mm_s
from pneuhaptic.sim.relief import without_relief
from pneuhaptic.sim.simulate import BenchSetup, simulate, simulate_batch, simulate_python

HARD = 12.0
TOL = 1e-6
SINE_HZ = (10.0, 20.0)


def twin(supply_psig: float = 10.0, relief: ReliefValveParams | None = None) -> TwinParams:
    p = TwinParams(environment=EnvironmentParams(supply_psig=supply_psig))
    return p if relief is None else p.replace(relief_valve=relief)


def sine(hz: float) -> Profile:
    # the CLI's sine (simulate --profile sine): 0-20 mm peak to peak, knots at 1 kHz
    return Profile.sinusoid(amplitude_mm=10.0, offset_mm=10.0, frequency_hz=hz, duration_s=1.0)


STEP = Profile.from_array([0.0, 0.1, 0.101, 0.5], [0.0, 0.0, 20.0, 20.0])  # 20 mm in 1 ms
OPEN = OpenLoop(0.0, 0.0)


# -- the figures --------------------------------------------------------------------------

def test_default_twin_figures():
    p = assess(TwinParams(), hard_limit_psig=HARD, rate_mm_s=20.0)
    assert p.ok and p.path == "relief valve"
    assert p.area_max_mm2 == pytest.approx(2870, abs=2)
    assert p.compression_slpm == pytest.approx(6.25, abs=0.01)  # 0.313 SLPM per mm/s
    assert p.available_slpm == pytest.approx(40.0, abs=0.05)
    assert p.max_rate_mm_s == pytest.approx(127.9, abs=0.2)
    bare = assess(without_relief(TwinParams()), hard_limit_psig=HARD, rate_mm_s=20.0)
    assert bare.ok and bare.path == "outlets"
    assert bare.available_slpm == pytest.approx(25.25, abs=0.05)
    assert bare.max_rate_mm_s == pytest.approx(80.8, abs=0.2)
    at30 = assess(twin(30.0), hard_limit_psig=HARD, rate_mm_s=20.0)
    assert at30.inlet_slpm == pytest.approx(26.7, abs=0.05) and at30.ok
    assert at30.max_rate_mm_s == pytest.approx(42.5, abs=0.2)


def test_fastest_compression_of_a_profile():
    assert fastest_compression_mm_s(STEP) == pytest.approx(20000.0)
    assert fastest_compression_mm_s(Profile.afs_protocol(rate_mm_s=8.0)) == pytest.approx(8.0)
    assert fastest_compression_mm_s(Profile.hold(1.0)) == 0.0
    # releases do not raise the pressure: a fast release alone passes
    release = Profile.from_array([0.0, 1.0, 1.001], [20.0, 20.0, 0.0])
    assert fastest_compression_mm_s(release) == 0.0
    assert fastest_compression_mm_s(sine(10.0)) == pytest.approx(2 * np.pi * 10 * 10, rel=0.01)


# -- what it refuses ----------------------------------------------------------------------

@pytest.mark.parametrize("supply", [40.0, 70.0, 100.0])
def test_undersized_relief_valve_is_refused(supply):
    params = twin(supply, ReliefValveParams(lohm=1e9))
    prof = Profile.afs_protocol(rate_mm_s=20.0, cycles=1)
    with pytest.raises(ParameterError, match=r"passes [\d.e+-]+ SLPM at the hard limit 12 psig; "
                                             r"required [\d.]+ SLPM .* at 20 mm/s"):
        simulate(prof, OPEN.build(1000), params=params)


@pytest.mark.parametrize("supply", [40.0, 70.0, 100.0])
def test_relief_valve_cracking_above_the_limit_is_refused(supply):
    params = twin(supply, ReliefValveParams(cracking_psig=45.0))
    prof = Profile.afs_protocol(rate_mm_s=20.0, cycles=1)
    with pytest.raises(ParameterError, match=r"cracks at 45 psig, above the hard limit 12 psig"):
        simulate(prof, OPEN.build(1000), params=params)
    with pytest.raises(ParameterError, match="cracks at 45 psig"):
        simulate_python(prof, lambda t, m, out: None, params=params)
    with pytest.raises(ParameterError, match="cracks at 45 psig"):
        simulate_batch(prof, [OPEN.build(1000)], [params], parallel=False)


def test_default_relief_valve_at_100_psig_is_refused():
    with pytest.raises(ParameterError, match=r"passes 40 SLPM .* at the 100 psig supply"):
        check_protection(twin(100.0), hard_limit_psig=HARD, rate_mm_s=2.0)


def test_no_relief_below_the_limit_with_a_fast_compression_is_refused():
    params = without_relief(twin(10.0))
    prof = Profile.afs_protocol(rate_mm_s=200.0, cycles=1)
    with pytest.raises(ParameterError, match=r"both outlets fully open pass 25\.3 SLPM at the "
                                             r"hard limit 12 psig; the compression at 200 mm/s "
                                             r"requires 62\.5 SLPM"):
        simulate(prof, OPEN.build(1000), params=params)
    # the same twin at the paper's rates is accepted (the outlets hold 81 mm/s)
    check_run(params, Profile.afs_protocol(rate_mm_s=20.0), HARD)


@pytest.mark.parametrize("hz", SINE_HZ)
def test_fast_sines_on_the_default_twin_are_refused(hz):
    with pytest.raises(ParameterError, match=r"relief valve .* at (6\d\d|12\d\d)(\.\d)? mm/s"):
        simulate(sine(hz), OPEN.build(1000))


def test_a_1_ms_step_on_the_default_twin_is_refused():
    with pytest.raises(ParameterError, match=r"at 2e\+04 mm/s"):
        simulate(STEP, OPEN.build(1000))


def test_cli_refuses_the_fast_sine_and_the_step_file(tmp_path, capsys):
    assert main(["simulate", "--profile", "sine", "--frequency-hz", "10"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "SLPM" in err and "mm/s" in err
    f = tmp_path / "step.csv"
    f.write_text("time_s,z_mm\n0,0\n0.1,0\n0.101,20\n0.5,20\n")
    assert main(["simulate", "--profile", "file", "--profile-file", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "2e+04 mm/s" in err


def test_cli_evaluate_refuses_a_rate_before_any_case_runs(capsys):
    assert main(["evaluate", "--rates", "150", "--curves", "C1", "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "150 mm/s" in err and "--params (default twin)" in err


# -- what it accepts ----------------------------------------------------------------------

@pytest.mark.parametrize("supply", [10.0, 30.0])
def test_table1_cells_are_accepted(supply):
    for rate in (2.0, 4.0, 8.0, 20.0):
        p = check_run(twin(supply), Profile.afs_protocol(rate_mm_s=rate), HARD)
        assert p.ok and p.required_slpm <= p.available_slpm


def test_sample_rig_is_accepted():
    from importlib import resources

    path = resources.files("pneuhaptic.data") / "sample_rig" / "twin.toml"
    params = TwinParams.load(str(path))
    assert check_run(params, Profile.afs_protocol(rate_mm_s=20.0), HARD).ok


def test_default_shoe_is_accepted_and_needs_its_relief_valves():
    from pneuhaptic.shoe.config import Protection
    from pneuhaptic.shoe.config_file import load_config
    from pneuhaptic.shoe.run import check_shoe, shoe_twin

    cfg = load_config()
    p = check_shoe(cfg, TwinParams())
    assert p.ok and p.rate_mm_s == 750.0 and p.max_rate_mm_s > 900.0
    assert shoe_twin(cfg, TwinParams()).relief_valve.lohm == 25.0
    assert shoe_twin(cfg, without_relief(TwinParams())).relief_valve.fitted
    # with the bench bladder's relief valve the walker's heel strikes are refused
    bench = dataclasses.replace(cfg, protection=Protection(750.0, 180.0))
    with pytest.raises(ParameterError, match=r"shoe \[protection\]: .* at 750 mm/s"):
        check_shoe(bench, TwinParams())


def test_bench_procedures_stay_exempt():
    params = without_relief(twin(30.0))
    # not STEP: 20 mm in 1 ms is beyond what the 1 ms RK4 step integrates (a numerical failure)
    r = simulate(Profile.afs_protocol(rate_mm_s=200.0, cycles=1), OPEN.build(1000),
                 params=params, person_on_device=False)
    assert r.metadata["relief_valve"]["reason"] == "bench procedure, no person on the device"


# -- the gate's figure is the twin's boundary ----------------------------------------------

def _stuck_closed_peak(rate_mm_s: float) -> float:
    prof = Profile.hold(0.2).then(Profile.ramp(20.0, rate_mm_s=rate_mm_s)).then(Profile.hold(0.3))
    r = simulate(prof, OPEN.build(1000), params=TwinParams(), person_on_device=False,
                 setup=BenchSetup(initial_psig=11.0, faults=(Fault("outlets_stuck_closed", 0.0),)))
    return float(r["pressure_true_psi"].max())


@pytest.mark.slow
def test_relief_valve_holds_up_to_the_gates_rate_and_not_beyond():
    """Outlets stuck closed: the default relief valve holds 12 psig up to the gate's
    127.9 mm/s (11.98 psig at 125 mm/s) and not at 140 mm/s (12.8 psig)."""
    top = assess(TwinParams(), hard_limit_psig=HARD, rate_mm_s=0.0).max_rate_mm_s
    assert _stuck_closed_peak(0.98 * top) <= HARD + TOL
    assert _stuck_closed_peak(1.1 * top) > HARD
