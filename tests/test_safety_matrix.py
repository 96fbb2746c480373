"""The nominal sweep and the fault matrix against the hard limit on the TRUE pressure.

* nominal: C1-C4 x 2, 4, 8, 20 mm/s x supplies 10 and 30 psig, default relief valve:
  true pressure <= the hard limit in every run;
* faults: every kind x C1, C3 x 8, 20 mm/s x safe state vent, hold (default relief
  valve, 10 psig supply, permanent from a quarter of the run): true pressure <= the hard
  limit for every fault software can hold, <= the relief valve's full-open pressure for
  the rest (:data:`RELIEF_BOUND`, each with its reason).

The full matrices are ``slow``; a representative subset runs by default. Run with ``-s``
to see the worst figures (also in ``docs/safety.md``).
"""


import pytest

from pneuhaptic.control.smc import ForceController
from pneuhaptic.sim.components import EnvironmentParams
from pneuhaptic.sim.faults import KINDS, Fault
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import BenchSetup, simulate
from pneuhaptic.terrain.curves import get_curve

HARD = 12.0
TOL = 1e-6
RELIEF_BOUND = {
    "outlets_stuck_closed": "the only software action against compression is to open the "
                            "outlets; shut, the compression is bounded by the relief valve",
    "pressure_stuck": "the pressure reading is frozen, so the software's overpressure check "
                      "cannot see the rise (the controller's force-model plausibility check "
                      "catches it later); the relief valve bounds it meanwhile",
    "power_loss": "every valve de-energises (normally closed: sealed) and the software has "
                  "no valve left; only the relief valve (or a normally-open dump valve) acts",
}
"""Faults software cannot hold, and why."""
WORST: dict[tuple, float] = {}

NOMINAL_FAST: list[tuple] = []  # the worst case (C2 at 20 mm/s) runs in test_safety.py
NOMINAL_ALL = [(c, r, s) for s in (10.0, 30.0) for c in ("C1", "C2", "C3", "C4")
               for r in (2.0, 4.0, 8.0, 20.0)]
FAULT_FAST = [("outlets_stuck_closed", "C1", 20.0, "hold"), ("power_loss", "C1", 20.0, "vent"),
              ("force_dropout", "C1", 8.0, "hold")]
FAULT_ALL = [(k, c, r, m) for k in sorted(KINDS) for c in ("C1", "C3") for r in (8.0, 20.0)
             for m in ("vent", "hold")]


def _slow(cases, fast):
    return [pytest.param(*c) if c in fast else pytest.param(*c, marks=pytest.mark.slow)
            for c in cases]


@pytest.mark.parametrize(("curve", "rate", "supply"), _slow(NOMINAL_ALL, NOMINAL_FAST))
def test_nominal_sweep(curve, rate, supply):
    # simulate() tells the actuator layer the regulator's setting (bench_actuator)
    ctrl = ForceController(get_curve(curve)).build(1000)
    params = TwinParams(environment=EnvironmentParams(supply_psig=supply))
    r = simulate(Profile.afs_protocol(rate_mm_s=rate), ctrl, params=params, seed=0)
    worst = float(r["pressure_true_psi"].max())
    WORST[("nominal", supply, curve, rate)] = worst
    assert worst <= HARD + TOL


@pytest.mark.parametrize(("kind", "curve", "rate", "mode"), _slow(FAULT_ALL, FAULT_FAST))
def test_fault_matrix(kind, curve, rate, mode):
    ctrl = ForceController(get_curve(curve), safe_state=mode).build(1000)
    prof = Profile.afs_protocol(rate_mm_s=rate, cycles=1, hold_s=1.0)
    fault = Fault(kind, 0.25 * prof.duration_s)
    params = TwinParams()
    r = simulate(prof, ctrl, params=params, setup=BenchSetup(faults=(fault,)), seed=2)
    worst = float(r["pressure_true_psi"].max())
    WORST[("fault", kind, curve, rate, mode)] = worst
    bound = params.relief_valve.full_open_psig if kind in RELIEF_BOUND else HARD
    assert worst <= bound + TOL, (kind, RELIEF_BOUND.get(kind))


def test_print_worst():
    """Print the worst true pressures of the runs above (run with -s)."""
    if not WORST:
        pytest.skip("no runs collected")
    for key in sorted({k[:2] if k[0] == "nominal" else k[:2] for k in WORST}):
        runs = {k: v for k, v in WORST.items() if k[:2] == key}
        k_max = max(runs, key=runs.get)
        reason = RELIEF_BOUND.get(key[1], "") if key[0] == "fault" else ""
        print(f"{key}: worst {runs[k_max]:.3f} psig in {k_max[2:]} ({len(runs)} runs) {reason}")
    # the summary agrees with the runs: every worst value is within its bound
    assert max(WORST.values()) <= HARD + TOL  # the relief valve is fully open at the limit
