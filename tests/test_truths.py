"""No truth handed over: reproduce's identification and controllers learn only from logs.

The chain (bench -> identify -> controller models) runs on a twin whose V0, heat-transfer
time and inlet pull-in delay differ from the defaults, wrapped so that every attribute read
of its parameters is recorded with the code that read it. Outside the twin itself
(``pneuhaptic.sim``) only bench settings may be read; the identified values must be near
the twin's and must be what the sweep's controller used.
"""

from __future__ import annotations

import dataclasses
import shutil
import sys
import types
import warnings
from pathlib import Path

import pytest

from pneuhaptic.control.pressure import tune_crossover
from pneuhaptic.errors import PneuhapticWarning
from pneuhaptic.io.logs import read_metadata
from pneuhaptic.procedures.settings import bench_settings
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.terrain.curves import get_curve
from pneuhaptic.workflows.cases import EvaluationCase, run_case
from pneuhaptic.workflows.identify import holdout_comparisons, identify_logs, run_bench

# Bench settings: what a user knows of their rig without identification (the barometer,
# the driver's PWM, the logging rate, the pressure sensor's range, the supply regulator's
# set point, the exhaust plumbing). Any other read outside pneuhaptic.sim is a leak.
SETTINGS = {"pwm_hz", "sensors", "sensors.sample_rate_hz", "sensors.pressure_max_psig",
            "environment", "environment.atmosphere_psia", "environment.supply_psig",
            "environment.exhaust_psig"}
# Whole-object operations: replace() makes another twin (its reads are recorded too);
# to_dict() records the parameters for provenance (log sidecars, the input hash,
# results.json) and is allowed only there; identification never reads a sidecar
# (test_identification_needs_no_sidecar).
PROVENANCE = ("pneuhaptic.procedures.", "pneuhaptic.workflows.bench_stage",
              "pneuhaptic.workflows.reproduce")
TWIN = ("pneuhaptic.sim.", "pneuhaptic.physics.")
"""The twin: its simulation and the compiled physics it evaluates read every parameter."""
_SKIP = {"dataclasses", "copy", "copyreg", "typing", "functools", "abc",
         "pneuhaptic.sim.params", "pneuhaptic.sim.components"}
_OPS = {"replace", "to_dict", "asdict", "astuple", "__eq__", "__hash__", "__repr__"}


def _reader() -> tuple[str, str, str | None]:
    """(module, function, whole-object operation or None) of the code behind a read."""
    f: types.FrameType | None = sys._getframe(2)  # 0: here, 1: the spy's getattribute
    op = None
    while f is not None:
        mod = f.f_globals.get("__name__", "")
        if mod in _SKIP or (mod == __name__ and f.f_code.co_name == "getattribute"):
            if f.f_code.co_name in _OPS:
                op = f.f_code.co_name
            f = f.f_back
            continue
        return mod, f.f_code.co_name, op
    return "?", "?", op


def spy(obj: object, reads: list, prefix: str = "") -> object:
    """A copy of a parameter dataclass (and its children) that records reads in ``reads``."""
    cls = type(obj)

    def getattribute(self: object, name: str) -> object:
        value = object.__getattribute__(self, name)
        if not name.startswith("_"):
            mod, fn, op = _reader()
            if name in _OPS:  # the method itself: a whole-object operation
                op = name
            if not mod.startswith(TWIN):
                reads.append((op + "()" if op else prefix + name, mod, fn))
        return value

    sub = type(f"Spy{cls.__name__}", (cls,), {"__getattribute__": getattribute})
    new: object = object.__new__(sub)
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        v = object.__getattribute__(obj, f.name)
        if dataclasses.is_dataclass(v):
            v = spy(v, reads, f"{prefix}{f.name}.")
        elif isinstance(v, tuple) and v and dataclasses.is_dataclass(v[0]):
            v = tuple(spy(x, reads, f"{prefix}{f.name}.") for x in v)
        object.__setattr__(new, f.name, v)
    return new


def leaks(reads: list) -> set:
    """Reads that are neither bench settings nor provenance records."""
    bad = set()
    for what, mod, fn in reads:
        if what in SETTINGS or what == "replace()":
            continue
        if what == "to_dict()" and mod.startswith(PROVENANCE):
            continue
        bad.add((what, mod, fn))
    return bad


def _twin() -> TwinParams:
    p = TwinParams()
    bladder = dataclasses.replace(p.bladder, volume_uncompressed_m3=55e-6, heat_transfer_time_s=1.5)
    inlet = dataclasses.replace(p.inlet, coil_rise_time_s=1.3 * p.inlet.coil_rise_time_s)
    return p.replace(bladder=bladder, inlet=inlet)


def test_the_spy_sees_a_truth_read_outside_the_twin():
    # negative control: this module is not pneuhaptic.sim, so its read must be recorded
    reads: list = []
    p = spy(_twin(), reads)
    assert p.bladder.volume_uncompressed_m3 == 55e-6  # type: ignore[attr-defined]
    assert ("bladder.volume_uncompressed_m3", __name__,
            "test_the_spy_sees_a_truth_read_outside_the_twin") in leaks(reads)
    assert leaks([("pwm_hz", "pneuhaptic.workflows.identify", "f")]) == set()
    assert leaks([("to_dict()", "pneuhaptic.workflows.plant", "f")])
    # what the sweep did before identification from logs: read the truths in bench code
    reads.clear()
    code = "def f(p):\n    return p.bladder.volume_uncompressed_m3, p.inlet.pull_in_delay_s\n"
    ns: dict = {"__name__": "pneuhaptic.procedures.sweep"}
    exec(code, ns)
    ns["f"](p)
    assert {w for w, *_ in leaks(reads)} >= {"bladder.volume_uncompressed_m3",
                                              "inlet.pull_in_delay_s"}


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """The identification chain on the spied twin (quick protocols, one process), the
    controller models built from it, and one evaluation run of the sliding-mode controller."""
    twin = _twin()
    reads: list = []
    out = tmp_path_factory.mktemp("truths")
    spied = spy(twin, reads)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        paths = run_bench(out, spied, quick=True, jobs=1, show=False)  # type: ignore[arg-type]
        ident = identify_logs(paths, bench_settings(spied))  # type: ignore[arg-type]
        models = ident.controller_models()
        holdout_comparisons(ident)
        # one evaluation run: the sliding-mode controller from the models, on the spied twin
        case = EvaluationCase(get_curve("C3"), 20.0, cycles=1, hold_s=0.5)
        run_case(case, spied, models)  # type: ignore[arg-type]
    return twin, reads, ident, models, paths


def test_reproduce_reads_only_bench_settings(chain):
    _, reads, *_ = chain
    assert reads, "the spy recorded nothing: it is not wired in"
    assert sorted(leaks(reads)) == []


def test_identification_recovers_the_twins_volume_heat_transfer_and_delay(chain):
    twin, _, ident, models, _ = chain
    v = ident.volume
    # V0 scales from the force model's contact area, fitted on 6 quick levels: within 2 %
    assert v.v0_m3_ == pytest.approx(twin.bladder.volume_uncompressed_m3, rel=0.02)
    # the relaxation over 6 s holds (4 time constants) pins tau within 5 %
    assert v.heat_transfer_time_s_ == pytest.approx(twin.bladder.heat_transfer_time_s, rel=0.05)
    # onset back-extrapolated through 3 quick steps at 1 kHz: within 0.8 ms
    true_delay = twin.inlet.pull_in_delay_s
    assert ident.delays["in"].dead_time_s_ == pytest.approx(true_delay, abs=0.8e-3)
    # the default twin's delay is 4.9 ms, this one's 6.3 ms: the test separates them
    assert abs(ident.delays["in"].dead_time_s_ - TwinParams().inlet.pull_in_delay_s) > 0.8e-3
    assert models.v_max_m3 == pytest.approx(v.v0_m3_)


def test_the_sweep_controller_got_the_identified_values(chain):
    twin, _, ident, _, paths = chain
    for hz in (10, 25, 40):
        meta = read_metadata(paths[f"sweep_{hz}hz"])
        assert meta["volume_m3"] == ident.volume.v0_m3_
        assert meta["valve_delay_s"] == ident.delays["in"].dead_time_s_
        assert meta["crossover_rad_s"] == pytest.approx(
            tune_crossover(float(hz), ident.delays["in"].dead_time_s_), rel=1e-12)
    # and not the truths (noise makes the identified values differ from them)
    assert ident.volume.v0_m3_ != twin.bladder.volume_uncompressed_m3
    assert ident.delays["in"].dead_time_s_ != twin.inlet.pull_in_delay_s


def test_identification_needs_no_sidecar(chain, tmp_path):
    # the sidecars hold the twin's parameters (provenance); identification must not read them
    _, _, ident, _, paths = chain
    bare = {}
    for name, path in paths.items():
        bare[name] = Path(shutil.copy(path, tmp_path / path.name))
    assert not list(tmp_path.glob("*.json"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        again = identify_logs(bare, ident.settings)
    assert again.volume.v0_m3_ == ident.volume.v0_m3_
    assert again.delays["in"].dead_time_s_ == ident.delays["in"].dead_time_s_
    assert again.supply_psig == ident.supply_psig
