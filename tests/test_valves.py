"""Lee Lohm law: the handbook's worked example, regimes, continuity and monotonicity."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneuhaptic.physics.lee import (
    CHOKED_RATIO,
    K_AIR,
    K_NITROGEN,
    lee_flow_coef,
    lee_flow_slpm,
    lee_flow_slpm_handbook,
    lohm_from_flow,
    temperature_factor,
)


def test_lee_worked_example_nitrogen():
    # Lee's example: N2, K = 276, 5 psig to atmosphere, 1.00 SLPM at 90 F (f_T = 0.98)
    # needs 4640 Lohm. The handbook rounds f_T to 0.98; at that value the law gives 4638.
    assert temperature_factor(90.0) == pytest.approx(0.98, abs=0.002)
    lohm = float(lohm_from_flow(19.7, 14.7, 1.00, K_NITROGEN, 0.98))
    assert lohm == pytest.approx(4640, rel=1e-3)
    assert lee_flow_slpm(19.7, 14.7, 4640.0, K_NITROGEN, 0.98) == pytest.approx(1.0, rel=1e-3)


def test_temperature_factor_is_one_at_70f():
    assert temperature_factor(70.0) == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ValueError, match="absolute zero"):
        temperature_factor(-500.0)


def test_sonic_regime_is_linear_in_upstream_pressure():
    # choked: Q = K f_T P1 / L, independent of the downstream pressure
    q1 = lee_flow_slpm(60.0, 14.7, 300.0, K_AIR, 1.0)
    q2 = lee_flow_slpm(60.0, 10.0, 300.0, K_AIR, 1.0)
    assert q1 == pytest.approx(K_AIR * 60.0 / 300.0) and q1 == pytest.approx(q2)


def test_continuity_at_the_sonic_boundary():
    p_down = 14.7
    below = lee_flow_slpm(CHOKED_RATIO * p_down * (1 - 1e-9), p_down, 300.0, K_AIR, 1.0)
    above = lee_flow_slpm(CHOKED_RATIO * p_down * (1 + 1e-9), p_down, 300.0, K_AIR, 1.0)
    assert above == pytest.approx(below, rel=1e-6)


def test_handbook_rule_differs_by_less_than_two_tenths_percent():
    # Lee switches at a ratio of 1.9, where the two expressions differ by 0.16 %.
    for ratio in np.linspace(1.01, 3.0, 200):
        ours = lee_flow_slpm(ratio * 14.7, 14.7, 300.0, K_AIR, 1.0)
        hb = lee_flow_slpm_handbook(ratio * 14.7, 14.7, 300.0)
        assert ours == pytest.approx(hb, rel=2e-3)


@settings(deadline=None)  # the first example compiles the kernels
@given(st.floats(1.0, 100.0), st.floats(1.0, 100.0), st.floats(10.0, 1e5))
def test_flow_is_antisymmetric_and_folded_form_agrees(p1, p2, lohm):
    q = lee_flow_slpm(p1, p2, lohm, K_AIR, 1.0)
    assert lee_flow_slpm(p2, p1, lohm, K_AIR, 1.0) == pytest.approx(-q, abs=1e-12)
    assert lee_flow_coef(p1, p2, 2 * K_AIR / lohm) == pytest.approx(q, rel=1e-12, abs=1e-12)
    assert (q > 0) == (p1 > p2) or p1 == p2


@settings(deadline=None)
@given(st.floats(5.0, 100.0), st.floats(0.01, 0.99), st.floats(0.01, 0.99))
def test_flow_grows_as_downstream_pressure_falls(p_up, f1, f2):
    lo, hi = sorted((f1, f2))
    q_lo = lee_flow_slpm(p_up, lo * p_up, 500.0, K_AIR, 1.0)
    q_hi = lee_flow_slpm(p_up, hi * p_up, 500.0, K_AIR, 1.0)
    assert q_lo >= q_hi - 1e-12


def test_lohm_from_flow_inverts_the_law_and_flags_no_drop():
    p_up = np.array([24.7, 24.7, 14.7])
    p_dn = np.array([14.7, 20.0, 14.7])
    pairs = zip(p_up[:2], p_dn[:2], strict=True)
    q = np.array([lee_flow_slpm(a, b, 445.0, K_AIR, 1.0) for a, b in pairs] + [1.0])
    lohm = lohm_from_flow(p_up, p_dn, q)
    np.testing.assert_allclose(lohm[:2], 445.0, rtol=1e-12)
    assert math.isnan(lohm[2])


def test_override_cuts_the_pwm_period():
    """A vent override switches the coils at the control sample, not at the next period."""
    from pneuhaptic.control.actuator import DRIVE
    from pneuhaptic.sim.layouts import VALVE_IN, VALVE_OUT1, VS, W, pack_plant
    from pneuhaptic.sim.params import TwinParams
    from pneuhaptic.sim.valves import initial_valves, process_events

    prm = pack_plant(TwinParams())
    for override, coil_out_at_5ms in ((0.0, 0.0), (1.0, 1.0)):
        vs, pwm = initial_valves()
        drive = DRIVE.pack(duty_in=0.8, duty_out=0.0)
        process_events(0.0, vs, pwm, drive, prm)  # period start: inlet on for 20 ms
        assert vs[VALVE_IN, VS.COIL] == 1.0 and pwm[W.DUTY_IN] == 0.8
        drive[:] = DRIVE.pack(duty_in=0.0, duty_out=1.0, override=override)
        process_events(0.005, vs, pwm, drive, prm)
        assert vs[VALVE_OUT1, VS.COIL] == coil_out_at_5ms
        assert vs[VALVE_IN, VS.COIL] == 1.0 - override  # the inlet coil is cut at once
        if override:
            assert vs[VALVE_OUT1, VS.FALL_S] == pytest.approx(0.025)  # held to the period end
            assert pwm[W.DUTY_IN] == 0.0 and pwm[W.DUTY_OUT] == 1.0
