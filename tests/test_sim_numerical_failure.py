"""A numerical failure of the integrator stops the run; no NaN or inf enters the true state.

The case is the one of issue #24: a 40 Hz sine compression 0-20 mm (peak plate speed
2.5 m/s, 12x the AFS robot's 200 mm/s) of the default twin with its valves closed. The
plate moves faster than the explicit integrator's 1 ms step can follow: the Dahl hysteresis
variable relaxes at ``|z'| / length``, ~5,000 /s at the peak speed, beyond RK4's stability
limit of 2.8 / h; it grew without bound (its exact range is [-1, 1]) and the true force went
to -inf/NaN while the run "succeeded". The protection gate may
refuse such a profile first, so these tests bypass it (``person_on_device=False``, the
bench path with nobody on the device) or call the compiled loop directly.
"""

from __future__ import annotations

import numpy as np
import pytest

from pneuhaptic.cli.app import main
from pneuhaptic.control.openloop import OpenLoop
from pneuhaptic.sim import simulate as sim_mod
from pneuhaptic.sim.backend import BenchSetup, bench_actuator, prepare
from pneuhaptic.sim.layouts import LOG, Y
from pneuhaptic.sim.loops import loop_for
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.result import NumericalFailure
from pneuhaptic.sim.sensors import seed_rng
from pneuhaptic.sim.simulate import simulate, simulate_batch
from pneuhaptic.sim.tick import NO_FAILURE

FAST_SINE = Profile.hold(0.1, 10.0).then(
    Profile.sinusoid(amplitude_mm=10.0, offset_mm=10.0, frequency_hz=40.0, duration_s=1.0))
"""The 40 Hz sine of the issue (``simulate --profile sine --frequency-hz 40``, which starts
at its full speed from 10 mm), after 0.1 s held at 10 mm: the failure comes after samples
that are recorded."""
CLOSED = OpenLoop(0.0, 0.0)
"""Valves shut: the bladder is a sealed volume being squeezed."""


def _finite_rows(data: np.ndarray) -> bool:
    return bool(np.isfinite(data).all())


def test_the_compiled_loop_stops_at_the_failing_tick_with_a_finite_state() -> None:
    params = TwinParams()
    prm, st, y, vs, pwm, n = prepare(params, FAST_SINE, BenchSetup(), None)
    ctrl = CLOSED.build(params.sensors.sample_rate_hz, 1)
    log = np.full((n, LOG.size), -123.0)  # rows the loop does not write keep this marker
    k_fail, bad = loop_for(ctrl.kernel)(prm, st, bench_actuator(params), FAST_SINE.t_s,
                                        FAST_SINE.z_m, y, vs, pwm, ctrl.params,
                                        ctrl.state0.copy(), 0, n, seed_rng(0), log)
    assert k_fail != NO_FAILURE and 100 <= k_fail < 110, k_fail  # the sine starts at 0.1 s
    assert bad != 0
    assert np.isfinite(y).all(), y  # the state never took the failed step
    assert y[Y.PRESSURE_PA] > 0.0 and y[Y.MASS_KG] > 0.0 and abs(y[Y.HYSTERESIS]) <= 1.5
    assert _finite_rows(log[:k_fail]), "a recorded row before the failure is not finite"
    assert (log[k_fail:] == -123.0).all(), "rows from the failing tick on were written"


def test_simulate_raises_with_the_time_the_fields_and_what_was_recorded() -> None:
    params = TwinParams()
    ctrl = CLOSED.build(params.sensors.sample_rate_hz, 1)
    with pytest.raises(NumericalFailure) as info:
        simulate(FAST_SINE, ctrl, params=params, person_on_device=False)
    exc = info.value
    fail = exc.failure
    assert 0.1 - 1e-9 <= fail["time_s"] < 0.11  # at the sine's start (its first ticks)
    assert fail["state_fields"] and fail["channels"]
    msg = str(exc)
    assert "\n" not in msg and f"{fail['time_s']:.6g}" in msg
    assert all(f in msg for f in fail["state_fields"])
    res = exc.result
    assert res.metadata["failure"] == fail
    assert res.n_samples == round(fail["time_s"] * params.sensors.sample_rate_hz)
    assert _finite_rows(res.data)  # no NaN, no inf in anything it recorded
    assert res["time_s"][-1] < fail["time_s"]


def test_a_streamed_run_keeps_its_partial_log_marked_interrupted(tmp_path) -> None:
    params = TwinParams()
    ctrl = CLOSED.build(params.sensors.sample_rate_hz, 1)
    out = tmp_path / "run.csv"
    with pytest.raises(NumericalFailure):
        simulate(FAST_SINE, ctrl, params=params, person_on_device=False, stream_to=out,
                 chunk_s=0.01)
    assert not out.exists()  # never a final log that looks complete


def test_a_batch_records_every_failing_bladder_in_both_modes() -> None:
    params = TwinParams()
    ctrl = CLOSED.build(params.sensors.sample_rate_hz, 1)
    for parallel in (True, False):
        with pytest.raises(NumericalFailure) as info:
            simulate_batch(FAST_SINE, [ctrl, ctrl], [params, params], person_on_device=False,
                           parallel=parallel)
        res = info.value.result
        assert info.value.failure["bladders"] == [0, 1]
        assert [m["failure"]["bladder"] for m in res.metadata] == [0, 1]
        assert np.isfinite(res.data).all()
    gentle = Profile.sinusoid(amplitude_mm=1.0, offset_mm=1.0, frequency_hz=1.0,
                              duration_s=0.5)
    ok = simulate_batch(gentle, [ctrl], [params], person_on_device=False)
    assert "failure" not in ok.metadata[0]


def test_cli_exits_non_zero_with_one_line_naming_time_and_channel(monkeypatch, capsys) -> None:
    # the protection gate may refuse a 40 Hz sine before it starts; bypass it to reach the
    # integrator (the CLI itself is unchanged)
    monkeypatch.setattr(sim_mod, "check_run", lambda *a, **k: None)
    code = main(["simulate", "--profile", "sine", "--frequency-hz", "40", "--duration-s", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1, err
    assert "numerical failure at t = " in err[0] and " s: " in err[0]
    assert "log channel" in err[0]


def test_the_shoe_stops_when_a_bladder_fails() -> None:
    # the shoe's lockstep loop steps its bladders with the same tick: a failure stops the
    # walk (one line naming the bladder) instead of carrying a stalled state on. A walker of
    # 10 kN compresses the heel far faster than the 1 ms step integrates the bladder's
    # hysteresis; the gate that refuses such a walker is bypassed to reach the integrator
    import dataclasses
    import warnings

    from pneuhaptic.errors import PneuhapticWarning
    from pneuhaptic.shoe.config_file import load_config
    from pneuhaptic.shoe.identify import shoe_models
    from pneuhaptic.shoe.run import simulate_shoe
    from pneuhaptic.shoe.terrain import parse_terrain

    cfg = load_config()
    heavy = dataclasses.replace(cfg, gait=dataclasses.replace(cfg.gait, body_weight_n=1e4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        models = shoe_models(TwinParams())
        with pytest.raises(NumericalFailure) as info:
            simulate_shoe(heavy, parse_terrain("concrete", heavy), n_steps=2, models=models,
                          _gate=False)
    assert "bladder" in info.value.failure and info.value.failure["time_s"] > 0
    assert len(str(info.value).splitlines()) == 1 and "log channel" in str(info.value)
