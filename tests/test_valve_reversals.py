"""Valve-motion reversals (issue #26): the true net valve flow, not the command."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pneuhaptic.workflows.metrics import (
    VALVE_FLOW_FLOOR_SLPM,
    reversals_per_s,
    run_metrics,
    valve_reversals_per_s,
)


def _pwm_flows(t: np.ndarray, net_sign: np.ndarray, pwm_hz: float = 40.0, duty: float = 0.5,
               peak_slpm: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """PWM pulses of flow: in where ``net_sign`` > 0, out where < 0, shut between pulses."""
    on = (t * pwm_hz) % 1.0 < duty
    q_in = np.where(on & (net_sign > 0), peak_slpm, 0.0)
    q_out = np.where(on & (net_sign < 0), peak_slpm, 0.0)
    return q_in, q_out


def test_valve_reversals_count_direction_changes_not_pwm_pulses() -> None:
    # 10 s at 1 kHz: the direction of flow alternates every 0.5 s -> 19 changes. Between
    # pulses the valves are shut (flow 0), which is no change of direction: counting the
    # 40 Hz pulses instead would give about 400.
    t = np.arange(0.0, 10.0, 1e-3)
    sign = np.where(np.floor(t / 0.5) % 2 == 0, 1.0, -1.0)
    q_in, q_out = _pwm_flows(t, sign)
    frame = pd.DataFrame({"time_s": t, "flow_in_lpm": q_in, "flow_out_lpm": q_out})
    assert valve_reversals_per_s(frame) == pytest.approx(19 / t[-1])


def test_valve_reversals_ignore_command_the_valves_do_not_follow() -> None:
    # The command chatters (sign flips every sample: a pulse shorter than the pull-in time),
    # while the valves pass air one way only: 999 command reversals, no valve reversal.
    t = np.arange(0.0, 1.0, 1e-3)
    q_des = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    frame = pd.DataFrame({"time_s": t, "q_des_lpm": q_des, "flow_in_lpm": np.full(t.size, 2.0),
                          "flow_out_lpm": np.zeros(t.size)})
    assert reversals_per_s(frame) == pytest.approx((t.size - 1) / t[-1])
    assert valve_reversals_per_s(frame) == 0.0


def test_closing_tail_below_the_floor_is_not_a_direction() -> None:
    # inflow, then a residual outflow smaller than the floor (a valve's closing tail or
    # numerical dribble), then inflow again: no reversal; above the floor: two.
    t = np.arange(6) * 1.0
    q_in = np.array([3.0, 3.0, 0.0, 0.0, 3.0, 3.0])
    tail = 0.5 * VALVE_FLOW_FLOOR_SLPM
    small = pd.DataFrame({"time_s": t, "flow_in_lpm": q_in,
                          "flow_out_lpm": np.array([0, 0, tail, tail, 0, 0])})
    big = small.assign(flow_out_lpm=np.array([0, 0, 1.0, 1.0, 0, 0]))
    assert valve_reversals_per_s(small) == 0.0
    assert valve_reversals_per_s(big) == pytest.approx(2 / 5)


def test_run_metrics_reports_both_counts() -> None:
    t = np.arange(0.0, 2.0, 1e-3)
    frame = pd.DataFrame({"time_s": t, "q_des_lpm": np.sin(2 * np.pi * t),
                          "flow_in_lpm": np.maximum(np.sin(2 * np.pi * t), 0.0),
                          "flow_out_lpm": np.maximum(-np.sin(2 * np.pi * t), 0.0),
                          "pressure_true_psi": np.zeros(t.size), "status": np.zeros(t.size)})
    m = run_metrics(frame, 1, np.ones(t.size, dtype=bool))
    # two periods of a sine: 3 sign changes in 2 s, on the command and on the valves alike
    assert m["reversals_per_s"] == pytest.approx(3 / t[-1])
    assert m["valve_reversals_per_s"] == pytest.approx(3 / t[-1])
