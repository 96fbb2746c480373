"""The shoe's foot dynamics, gait model, terrain, configuration and heel-pulse bypass."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneuhaptic.control.actuator import ACT_STATE, DRIVE, D, actuate, default_actuator
from pneuhaptic.control.signals import CMD, MEAS, ST_IMMEDIATE
from pneuhaptic.errors import ParameterError
from pneuhaptic.shoe.config_file import load_config
from pneuhaptic.shoe.gait import (
    WalkingLoad,
    footfalls,
    impulse_per_step_ns,
    transient_n,
    walking_load,
)
from pneuhaptic.shoe.run import simulate_shoe
from pneuhaptic.shoe.terrain import parse_terrain

CFG = load_config()


def static_load(cfg, force_n=600.0, duration_s=1.5, dt=1e-3):
    """A constant load at the zones' area centroid (where the sole's stiffness is centred)."""
    a = cfg.areas_cm2()
    x = float(np.sum(a * [z.x_m for z in cfg.zones]) / a.sum())
    y = float(np.sum(a * [z.y_m for z in cfg.zones]) / a.sum())
    n = int(duration_s / dt)
    t = np.arange(n) * dt
    return WalkingLoad(t, np.full(n, force_n), np.full(n, x), np.full(n, y), np.ones(n, bool),
                       np.array([0.0]), cfg.gait.step_period_s)


def settle(spec, cfg=CFG, **kw):
    run = simulate_shoe(cfg, parse_terrain(spec, cfg), variant="reference", load=static_load(cfg, **kw))
    return run, run.zone_f_n[-1], run.zone_z_m[-1]


def test_flat_static_balance_shares_load_by_area():
    run, f, z = settle("concrete")
    # equal compression of linear per-area sole curves: shares equal the area shares; 1 %
    # allows the residual motion of the settling (1.5 s, plantar damping)
    share = f / f.sum()
    np.testing.assert_allclose(share, CFG.areas_cm2() / CFG.areas_cm2().sum(), rtol=0.01)
    assert abs(f.sum() - 600.0) < 6.0  # static: the zones carry the load (1 %)
    assert abs(math.degrees(run.pitch_rad[-1])) < 0.05 and abs(math.degrees(run.roll_rad[-1])) < 0.05


def test_stone_under_one_zone_tilts_the_foot_to_the_other_side():
    run, f, z = settle("stone@heel_lateral")
    names = CFG.names
    # lateral side held up by the stone: positive roll (lateral up), the medial heel sinks
    # further than the lateral one, and the stone's zone carries more than its area share
    assert math.degrees(run.roll_rad[-1]) > 1.0
    assert z[names.index("heel_medial")] > z[names.index("heel_lateral")] + 0.3e-3
    flat = settle("concrete")[1]
    assert f[names.index("heel_lateral")] > 1.3 * flat[names.index("heel_lateral")]


@pytest.mark.parametrize(("spec", "attr"), [("slope:4", "pitch_rad"), ("roll:3", "roll_rad")])
def test_slope_gives_the_slope_angle(spec, attr):
    run, f, z = settle(spec)
    deg = float(spec.split(":")[1])
    # the linear sole curves are offset by x tan(angle): equal compressions need the foot at
    # the slope; 2 % covers the small-angle kinematics (tan vs angle) and the settling
    assert math.degrees(getattr(run, attr)[-1]) == pytest.approx(deg, rel=0.02)
    assert np.all(z > 0)  # every zone on the ground


@settings(max_examples=25, deadline=None)
@given(cadence=st.floats(70.0, 140.0), bw=st.floats(300.0, 1200.0))
def test_impulse_per_step_is_body_weight_times_step_period(cadence, bw):
    gait = CFG.replace_gait(cadence_steps_per_min=cadence, body_weight_n=bw).gait
    # over a steady stride both feet carry the body weight on average: one stance's impulse
    # is BW x step period; 2 % is the tolerance (the fitted series and the transient)
    assert impulse_per_step_ns(gait) == pytest.approx(bw * gait.step_period_s, rel=0.02)


def test_step_period_is_half_a_stride_and_loads_repeat():
    gait = CFG.gait
    load = walking_load(gait, 10, 1e-3, CFG.foot.length_m)
    assert footfalls(10) == 5 and load.contacts_s.size == 5
    np.testing.assert_allclose(np.diff(load.contacts_s), 2.0 * gait.step_period_s)
    assert gait.step_period_s == pytest.approx(60.0 / gait.cadence_steps_per_min)
    impulse = np.trapezoid(load.force_n, dx=1e-3) / 5
    # the sampled load (1 ms) gives the same impulse per step within 2 %
    assert impulse == pytest.approx(gait.body_weight_n * gait.step_period_s, rel=0.02)
    # the centre of pressure moves heel to toe during each stance
    st = load.stance
    assert np.all(np.diff(load.cop_x_m[st][:200]) >= -1e-12)


def test_heel_strike_transient_timing_and_band():
    gait = CFG.gait
    t = np.arange(0.0, 1.0, 1e-4)
    f = transient_n(t, gait)
    assert 0.011 <= t[np.argmax(f)] <= 0.016  # peak 11-16 ms after contact (Blackburn 2016)
    p = np.abs(np.fft.rfft(f)) ** 2
    freq = np.fft.rfftfreq(t.size, 1e-4)
    # a raised cosine of twice the peak time: its main lobe ends at ~75 Hz; above 80 Hz < 1 %
    assert p[freq > 80.0].sum() < 0.01 * p.sum()
    assert p[(freq > 20) & (freq < 75)].sum() > 0.1 * p.sum()  # it does reach up there


def test_immediate_flag_bypasses_the_pwm_latch():
    aprm = default_actuator()
    for status, want in ((0, 0.0), (ST_IMMEDIATE, 1.0)):
        out = CMD.pack(duty_in=1.0, duty_out=0.0, status=float(status))
        drive = DRIVE.zeros()
        actuate(0.0, MEAS.pack(pressure_pa=1000.0), out, aprm, ACT_STATE.zeros(), 0, drive)
        assert drive[D.OVERRIDE] == want  # override: the PWM driver latches now
        assert drive[D.DUTY_IN] == 1.0


def test_terrain_and_config_errors_name_the_problem(tmp_path):
    with pytest.raises(ParameterError, match="unknown zone 'toe'"):
        parse_terrain("stone@toe", CFG)
    with pytest.raises(ParameterError, match="unknown item 'lava'"):
        parse_terrain("lava", CFG)
    with pytest.raises(ParameterError, match="expected a number"):
        parse_terrain("slope:steep", CFG)
    bad = tmp_path / "shoe.toml"
    bad.write_text("[foot]\nmass_kg = 1\n[gait]\n[pulse]\n[[zone]]\nname='a'\n")
    with pytest.raises(ParameterError, match=r"\[zone\] expected fields.*missing \[.x_m"):
        load_config(bad)


def test_zone_curves_start_at_their_offsets():
    zt = parse_terrain("stone@heel_lateral:6", CFG)
    i = CFG.names.index("heel_lateral")
    assert zt.offsets_mm[i] == 0.0
    others = np.delete(zt.offsets_mm, i)
    np.testing.assert_allclose(others, 6.0)
    j = CFG.names.index("heel_medial")
    assert zt.curves[j].force_at(5.9) == 0.0 and zt.curves[j].force_at(7.0) > 0.0
    sand = parse_terrain("sand", CFG).curves[j]
    conc = parse_terrain("concrete", CFG).curves[j]
    assert sand.force_at(10.0) < conc.force_at(10.0)  # sand in series with the sole is softer



def test_lockstep_cache_is_stamped_with_the_sources_digest(tmp_path, monkeypatch):
    # numba's disk cache checks only the cached function's own file: the shoe's loop must
    # live in a module stamped with a digest of the controller's, twin's and shoe's sources,
    # or a change in control/ runs stale code (after #13 every bladder went implausible)
    from pneuhaptic.shoe import lockstep

    monkeypatch.setenv("PNEUHAPTIC_LOOP_DIR", str(tmp_path))
    monkeypatch.setattr(lockstep, "_COMPILED", [])
    lockstep._compiled()  # writes and imports the module; numba compiles only on a call
    text = (tmp_path / "pneuhaptic_shoe_lockstep.py").read_text()
    assert f"# sources digest {lockstep._digest()}" in text
    assert "@njit(cache=True)" in text and "lockstep_body(" in text
    # the digest covers all the loop compiles in: the shoe's kernel, the controller, the twin
    from pneuhaptic.codecache import source_closure

    names = {f.name for f in source_closure(lockstep.__file__)}
    assert {"kernel.py", "force_step.py", "tick.py", "gas.py", "lee.py", "layouts.py"} <= names
