"""The fault matrix beyond the default twin (issue 24): every case is refused before it
starts or stays <= 12 psig TRUE pressure.

* relief valves undersized (1,000 Lohm; 1e9 Lohm) or cracking high (45 psig) on 40, 60 and
  100 psig supplies: refused by the gate (fast);
* no relief valve on a 10 psig supply: a fast compression refused, one just inside the
  outlets' limit run and held;
* the fast-compression profiles (10 and 20 Hz sines over 0-20 mm, 0 -> 20 mm in 1 ms):
  refused;
* the relief valve failed (stuck closed) + each other fault kind, C1 and C3 at 8 and
  20 mm/s: refused or held (slow; the accepted double faults of the default twin run in
  ``tests/test_relief_faults.py``);
* the heavy walker (``shoe --body-weight 2000``) and the fast one (``--cadence 160``):
  refused by the walker's own rates, or held (slow).

Figures: ``docs/safety.md``; run with ``-s`` to print them.
"""

import contextlib
import dataclasses
import io
import json

import numpy as np
import pytest

from pneuhaptic.cli import main
from pneuhaptic.control.smc import ForceController
from pneuhaptic.errors import ParameterError
from pneuhaptic.sim.components import EnvironmentParams, ReliefValveParams
from pneuhaptic.sim.faults import KINDS, RELIEF_FAULTS, Fault
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.protection import assess, check_run
from pneuhaptic.sim.relief import without_relief
from pneuhaptic.sim.simulate import BenchSetup, simulate
from pneuhaptic.terrain.curves import get_curve

HARD = 12.0
TOL = 1e-6


def twin(supply: float, relief: ReliefValveParams | None = None) -> TwinParams:
    p = TwinParams(environment=EnvironmentParams(supply_psig=supply))
    return p if relief is None else p.replace(relief_valve=relief)


RELIEFS = {"undersized 1000 Lohm": ReliefValveParams(lohm=1000.0),
           "1e9 Lohm": ReliefValveParams(lohm=1e9),
           "cracking 45 psig": ReliefValveParams(cracking_psig=45.0)}


@pytest.mark.parametrize("supply", [40.0, 60.0, 100.0])
@pytest.mark.parametrize("relief", sorted(RELIEFS))
def test_undersized_and_high_cracking_relief_valves_are_refused(relief, supply):
    params = twin(supply, RELIEFS[relief])
    with pytest.raises(ParameterError, match="relief valve"):
        check_run(params, Profile.afs_protocol(rate_mm_s=2.0), HARD)  # even the slowest cell


def test_no_relief_valve_with_a_fast_compression():
    bare = without_relief(twin(10.0))
    fast = Profile.hold(0.2).then(Profile.ramp(20.0, rate_mm_s=200.0)).then(Profile.hold(0.3))
    with pytest.raises(ParameterError, match="the outlets hold at most 80.8 mm/s"):
        check_run(bare, fast, HARD)
    # just inside what the outlets hold: accepted and held by the software's vent
    top = assess(bare, hard_limit_psig=HARD, rate_mm_s=0.0).max_rate_mm_s
    ok = Profile.hold(0.2).then(Profile.ramp(20.0, rate_mm_s=0.95 * top)).then(Profile.hold(0.5))
    r = simulate(ok, ForceController(get_curve("C1")).build(1000), params=bare, seed=0)
    worst = float(r["pressure_true_psi"].max())
    print(f"no relief, 10 psig, C1 at {0.95 * top:.1f} mm/s: {worst:.2f} psig")
    assert worst <= HARD + TOL


@pytest.mark.parametrize("profile", [
    pytest.param(Profile.sinusoid(amplitude_mm=10.0, offset_mm=10.0, frequency_hz=10.0,
                                  duration_s=0.5), id="sine 10 Hz"),
    pytest.param(Profile.sinusoid(amplitude_mm=10.0, offset_mm=10.0, frequency_hz=20.0,
                                  duration_s=0.5), id="sine 20 Hz"),
    pytest.param(Profile.from_array([0.0, 1e-3, 1.0], [0.0, 20.0, 20.0]), id="0-20 mm in 1 ms"),
])
def test_fast_compression_profiles_are_refused(profile):
    with pytest.raises(ParameterError, match="mm/s"):
        check_run(TwinParams(), profile, HARD)


OTHERS = sorted(set(KINDS) - RELIEF_FAULTS)
WORST: dict = {}


@pytest.mark.slow
@pytest.mark.parametrize("rate", [8.0, 20.0])
@pytest.mark.parametrize("curve", ["C1", "C3"])
@pytest.mark.parametrize("other", OTHERS)
def test_relief_failure_plus_one_fault(other, curve, rate):
    prof = Profile.afs_protocol(rate_mm_s=rate, cycles=1, hold_s=1.0)
    setup = BenchSetup(faults=(Fault("relief_stuck_closed", 0.0),
                               Fault(other, 0.25 * prof.duration_s)))
    ctrl = ForceController(get_curve(curve)).build(1000)
    try:
        r = simulate(prof, ctrl, params=TwinParams(), setup=setup, seed=2)
    except ParameterError as exc:
        WORST[(other, curve, rate)] = "refused"
        print(f"relief stuck closed + {other}, {curve} at {rate:g} mm/s: refused")
        assert "declared stuck closed" in str(exc)
        return
    worst = float(r["pressure_true_psi"].max())
    WORST[(other, curve, rate)] = worst
    print(f"relief stuck closed + {other}, {curve} at {rate:g} mm/s: {worst:.2f} psig")
    assert worst <= HARD + TOL, (other, curve, rate)


def _shoe(*flags: str) -> tuple[int, str, dict]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["shoe", "--steps", "10", "--json", *flags])
    return code, err.getvalue(), (json.loads(out.getvalue()) if code == 0 else {})


@pytest.mark.slow
@pytest.mark.parametrize("flags", [("--body-weight", "2000"), ("--cadence", "160"), ()],
                         ids=["body weight 2000 N", "cadence 160", "default walker"])
def test_walkers_are_refused_or_held(flags):
    code, err, doc = _shoe(*flags)
    assert "Traceback" not in err
    if code == 2:
        assert "shoe [protection] zone" in err, err
        print(f"walker {flags}: refused: {err.strip()}")
        assert flags  # the default walker is never refused
        return
    assert code == 0, err
    peaks = doc["peak_pressure_psig"]
    print(f"walker {flags}: peaks {peaks}")
    assert max(peaks.values()) <= HARD + TOL


def test_print_worst():
    """Print the double-fault matrix (run with -s after the slow tests)."""
    if not WORST:
        pytest.skip("no runs collected")
    for k, v in sorted(WORST.items()):
        print(k, v if isinstance(v, str) else f"{v:.2f} psig")
    assert all(isinstance(v, str) or np.isfinite(v) for v in WORST.values())
    assert dataclasses.is_dataclass(Fault("leak", 0.0))
