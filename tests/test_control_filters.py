"""The force controller's signal-conditioning kernels, each against its physical meaning."""

import math

import numpy as np
import pytest

from pneuhaptic.control.filters import (
    clip_symmetric,
    filtered_rate,
    in_dead_zone,
    lowpass,
    lowpass_alpha,
    rate_limit,
)

DT = 1e-3  # 1 kHz, the controller's sample rate


def test_lowpass_step_response_has_the_filters_time_constant():
    # a 100 N force step through the 40 Hz filter: 63 % after tau = 1/(2 pi 40) = 4 ms,
    # and unit gain at DC
    alpha = lowpass_alpha(40.0, DT)
    tau = 1.0 / (2 * math.pi * 40.0)
    y, trace = 0.0, []
    for _ in range(200):
        y = lowpass(y, 100.0, alpha)
        trace.append(y)
    k_tau = int(np.argmax(np.array(trace) >= 100.0 * (1 - math.exp(-1)))) + 1
    assert k_tau * DT == pytest.approx(tau, abs=1.5 * DT)
    assert trace[-1] == pytest.approx(100.0, rel=1e-12)


def test_lowpass_attenuates_by_3_db_near_its_corner():
    alpha = lowpass_alpha(40.0, DT)
    t = np.arange(4000) * DT
    x = np.sin(2 * math.pi * 40.0 * t)
    y = np.zeros_like(x)
    for k in range(1, x.size):
        y[k] = lowpass(y[k - 1], x[k], alpha)
    gain = np.std(y[2000:]) / np.std(x[2000:])
    assert gain == pytest.approx(1 / math.sqrt(2), abs=0.05)


def test_filtered_rate_recovers_a_compression_rate():
    # z ramps at 20 mm/s: the 20 Hz filtered difference settles at 0.02 m/s
    alpha = lowpass_alpha(20.0, DT)
    z_prev, rate = 0.0, 0.0
    for k in range(1, 300):
        z = 0.02 * k * DT
        rate = filtered_rate(z, z_prev, rate, alpha, DT)
        z_prev = z
    assert rate == pytest.approx(0.02, rel=1e-9)


def test_rate_limit_turns_a_force_step_into_a_ramp():
    # a 100 N step at 5,000 N/s takes 20 samples at 1 kHz; a slow change passes through
    y, trace = 0.0, []
    for _ in range(30):
        y = rate_limit(100.0, y, 5000.0, DT)
        trace.append(y)
    assert trace[0] == pytest.approx(5.0)
    assert trace[18] < 100.0 and trace[19] == pytest.approx(100.0)
    assert rate_limit(1.0, 0.0, 5000.0, DT) == 1.0
    assert rate_limit(-100.0, 0.0, 5000.0, DT) == pytest.approx(-5.0)


def test_clip_symmetric_bounds_the_desired_force_rate():
    assert clip_symmetric(8000.0, 5000.0) == 5000.0
    assert clip_symmetric(-8000.0, 5000.0) == -5000.0
    assert clip_symmetric(1124.0, 5000.0) == 1124.0  # C4's knee at 20 mm/s passes


def test_dead_zone_holds_the_filtered_load_cell_noise():
    # 0.5 N white noise at 1 kHz through the 40 Hz filter is about 0.17 N: the default
    # 0.5 N dead zone (3 sigma) keeps the valves shut for nearly every sample of it
    rng = np.random.default_rng(0)
    alpha = lowpass_alpha(40.0, DT)
    y, inside = 0.0, 0
    for k, x in enumerate(rng.normal(0.0, 0.5, 20000)):
        y = lowpass(y, x, alpha)
        inside += bool(in_dead_zone(y, 0.5)) if k >= 100 else 0
    assert inside / 19900 > 0.99
    assert not in_dead_zone(0.5, 0.5) and in_dead_zone(-0.49, 0.5)
    assert not in_dead_zone(0.0, 0.0)  # width 0 disables it
