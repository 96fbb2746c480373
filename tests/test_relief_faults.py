"""Faults of the relief valve itself: the twin acts them, the protection gate counts them.

* in the twin: with the outlets stuck closed under a sealed compression (a bench run, the
  gate skipped) the relief valve bounds the pressure at its full-open pressure; stuck
  closed it does not (the pressure passes 12 psig), and reduced to a fraction of its flow
  it bounds it higher than the intact valve;
* at the gate: a declared relief fault is accepted only when something else holds the
  limit (module docstring of :mod:`pneuhaptic.sim.protection`): the double fault relief
  failed + inlet stuck open on the 10 psig supply is held by the regulator and the software
  vent (measured below 12 psig true); on a 30 psig supply, with the outlets stuck closed,
  or a power loss without a dump valve it is refused before it starts.
"""

import dataclasses

import pytest

from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.control.smc import ForceController
from pneuhaptic.errors import ParameterError
from pneuhaptic.sim.components import EnvironmentParams
from pneuhaptic.sim.faults import KINDS, Fault
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.protection import assess, relief_fraction
from pneuhaptic.sim.relief import without_relief
from pneuhaptic.sim.simulate import BenchSetup, simulate
from pneuhaptic.terrain.curves import get_curve

HARD = 12.0
TOL = 1e-6


def twin(supply: float = 10.0, **kw) -> TwinParams:
    return TwinParams(environment=EnvironmentParams(supply_psig=supply), **kw)


def _sealed_peak(*faults: Fault) -> float:
    # start at 8 psig, outlets stuck closed, compress 15 mm at 20 mm/s: nothing but the
    # relief valve removes air (a bench run: the gate is skipped on purpose)
    prof = Profile.hold(0.1).then(Profile.ramp(15.0, rate_mm_s=20.0)).then(Profile.hold(0.3))
    setup = BenchSetup(initial_psig=8.0, faults=(Fault("outlets_stuck_closed", 0.0), *faults))
    r = simulate(prof, OpenLoop(0.0, 0.0).build(1000), params=twin(), setup=setup,
                 person_on_device=False)
    return float(r["pressure_true_psi"].max())


def test_relief_faults_are_listed_and_parsed():
    assert {"relief_stuck_closed", "relief_reduced"} <= set(KINDS)
    assert Fault.parse("relief_reduced@0=0.3").si_value == pytest.approx(0.3)
    with pytest.raises(ParameterError, match="relief_reduced.*0 <= value < 1"):
        Fault.parse("relief_reduced@0=1.5")
    assert relief_fraction((Fault("relief_reduced", 0, value=0.3),
                            Fault("relief_stuck_closed", 1.0))) == 0.0


def test_the_twin_acts_the_relief_faults():
    intact = _sealed_peak()
    stuck = _sealed_peak(Fault("relief_stuck_closed", 0.0))
    reduced = _sealed_peak(Fault("relief_reduced", 0.0, value=0.1))
    print(f"sealed 15 mm at 20 mm/s from 8 psig: intact {intact:.2f}, reduced to 0.1 "
          f"{reduced:.2f}, stuck closed {stuck:.2f} psig")
    assert intact <= twin().relief_valve.full_open_psig + TOL
    assert stuck > HARD + 1.0  # nothing removes the air
    # a tenth of the flow still cracks at 11.5 psig but needs more lift: above the intact
    # valve's peak, below the sealed bladder's
    assert intact < reduced < stuck


@pytest.mark.parametrize(("supply", "others", "dump", "accepted"), [
    (10.0, ("inlet_stuck_open",), None, True),  # regulator + software vent
    (30.0, ("inlet_stuck_open",), None, False),  # only a relief valve holds a stuck inlet
    (10.0, ("outlets_stuck_closed",), None, False),  # the vent cannot open
    (10.0, ("power_loss",), None, False),  # sealed, no dump valve
    (10.0, ("power_loss",), 300.0, True),  # the dump valve opens
    (10.0, ("pressure_stuck",), None, False),  # the overpressure check reads a frozen value
])
def test_the_gate_counts_a_declared_relief_failure(supply, others, dump, accepted):
    params = twin(supply) if dump is None else twin(supply, dump_valve_lohm=dump)
    faults = (Fault("relief_stuck_closed", 0.0), *(Fault(k, 1.0) for k in others))
    p = assess(params, hard_limit_psig=HARD, rate_mm_s=20.0, faults=faults)
    assert p.ok is accepted, p.reason
    assert p.path.startswith("failed relief valve")
    if not accepted:
        assert "declared stuck closed" in p.reason


@pytest.mark.parametrize("kind", ["outlets_stuck_closed", "pressure_drift", "power_loss"])
def test_no_relief_valve_and_a_fault_that_disables_the_vent_is_refused(kind):
    # issue 24: without a relief valve on a 10 psig supply, outlets stuck closed reached
    # 45 psig and a -0.3 psi/s pressure drift 13.4 psig, both accepted
    bare = without_relief(twin(10.0))
    assert assess(bare, hard_limit_psig=HARD, rate_mm_s=20.0).ok
    p = assess(bare, hard_limit_psig=HARD, rate_mm_s=20.0, faults=(Fault(kind, 1.0),))
    assert not p.ok and "no relief valve" in p.reason and kind in p.reason


def test_a_reduced_relief_valve_that_still_holds_is_accepted_on_its_own():
    p = assess(twin(10.0), hard_limit_psig=HARD, rate_mm_s=20.0,
               faults=(Fault("relief_reduced", 0.0, value=0.5),))
    assert p.ok and p.path == "relief valve (reduced to 0.5 of its flow)"
    assert p.available_slpm == pytest.approx(
        0.5 * assess(twin(10.0), hard_limit_psig=HARD, rate_mm_s=20.0).available_slpm)


def test_refused_before_it_starts():
    ctrl = ForceController(get_curve("C1")).build(1000)
    setup = BenchSetup(faults=(Fault("relief_stuck_closed", 0.0), Fault("inlet_stuck_open", 1.0)))
    with pytest.raises(ParameterError, match="declared stuck closed and the supply 30 psig"):
        simulate(Profile.afs_protocol(rate_mm_s=20.0, cycles=1, hold_s=1.0), ctrl,
                 params=twin(30.0), setup=setup)


@pytest.mark.parametrize(("other", "dump"), [("inlet_stuck_open", None), ("leak", None),
                                             ("power_loss", 300.0), ("pressure_noise", None)])
def test_relief_failure_plus_one_fault_accepted_runs_stay_below_the_limit(other, dump):
    """The accepted double faults, run: C1 at 20 mm/s (the fastest Table 1 rate, the
    highest pressures), the relief valve stuck closed from the start, the second fault from
    a quarter of the run; true pressure <= 12 psig."""
    prof = Profile.afs_protocol(rate_mm_s=20.0, cycles=1, hold_s=1.0)
    params = twin(10.0) if dump is None else twin(10.0, dump_valve_lohm=dump)
    setup = BenchSetup(faults=(Fault("relief_stuck_closed", 0.0),
                               Fault(other, 0.25 * prof.duration_s)))
    r = simulate(prof, ForceController(get_curve("C1")).build(1000), params=params,
                 setup=setup, seed=2)
    worst = float(r["pressure_true_psi"].max())
    print(f"relief stuck closed + {other}: {worst:.2f} psig")
    assert worst <= HARD + TOL


def test_the_events_report_the_relief_fault_as_latent():
    prof = Profile.afs_protocol(rate_mm_s=8.0, cycles=1, hold_s=0.5)
    r = simulate(prof, ForceController(get_curve("C1")).build(1000), params=twin(),
                 setup=BenchSetup(faults=(Fault("relief_stuck_closed", 0.5),)), seed=1)
    (ev,) = r.metadata["events"]
    assert ev["detected_s"] is None and "latent" in ev["note"]
    assert dataclasses.asdict(Fault("relief_stuck_closed", 0.5))["kind"] == "relief_stuck_closed"
