"""The bench protocol that adapts to the plant (issue #26 point 2): the sweep's levels from
the supply, the threshold search for a valve's opening duty, the flow maps' one
re-measurement, and the physical bounds the fits and the design keep."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from pneuhaptic.control.design_bounds import DFDZ_BOUND_MAX
from pneuhaptic.errors import IdentificationError, ParameterError, PneuhapticWarning
from pneuhaptic.ident.frf_fit import BOUNDS
from pneuhaptic.procedures.adapt import (
    adaptive_allocation,
    recommended_flow_protocol,
    regulated_levels,
    sweep_levels,
)
from pneuhaptic.procedures.flow import opening_duty
from pneuhaptic.procedures.sweep import prepare_sweep
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.workflows.zoo_plants import plants


def test_sweep_levels_keep_the_paper_at_10_psig_and_its_ratios_below() -> None:
    # the default bench's sweep is the paper's 5 +- 1 psi (its results must not move)
    assert sweep_levels(10.0)["offset_psi"] == 5.0 and sweep_levels(10.0)["amplitude_psi"] == 1.0
    assert sweep_levels(30.0)["offset_psi"] == 5.0
    low = sweep_levels(5.0)
    # half the supply +- a tenth: equal pressure drops filling and venting, peak below supply
    assert low["offset_psi"] == pytest.approx(2.5) and low["amplitude_psi"] == pytest.approx(0.5)
    assert low["offset_psi"] + low["amplitude_psi"] < 5.0
    with pytest.raises(ParameterError, match="supply"):
        sweep_levels(0.0)


def test_the_5_psig_plant_sweep_levels_pass_the_sweeps_own_check() -> None:
    p = plants(["supply-5psig"])[0].params()
    lv = sweep_levels(p.environment.supply_psig)
    # the fixed 5 + 1 psi is refused on this supply before anything runs; the chosen levels
    # keep the reference's peak below it
    with pytest.raises(ParameterError, match="must stay below the supply"):
        prepare_sweep(p, offset_psi=5.0, amplitude_psi=1.0, volume_m3=7e-5, valve_delay_s=5e-3)
    assert lv["offset_psi"] + lv["amplitude_psi"] < p.environment.supply_psig


def test_regulated_levels_never_exceed_the_supply_and_keep_the_paper_at_10_psig() -> None:
    # a regulator cannot hold more than its supply: the 5 psig plant's outlet-flow levels
    # were refused by the log reader as "10.03 psi on a 5 psi supply"
    assert regulated_levels(range(10, 0, -1), 10.0) is None  # the default bench: unchanged
    low = regulated_levels(range(10, 0, -1), 5.0)
    assert low is not None and max(low) == pytest.approx(5.0) and min(low) > 0


def test_recommended_inlet_protocol_brackets_the_opening_duty() -> None:
    kw = recommended_flow_protocol("in", 55.0)
    d = np.asarray(kw["duties_pct"])
    # duties from 5 % below the opening to 25 % above it in 2.5 % steps (they pin the dead
    # band c), then every 10 % to full duty (they pin a and b)
    assert d.min() == pytest.approx(50.0) and d.max() == pytest.approx(100.0)
    assert np.sum((d >= 55.0) & (d <= 80.0)) >= 10
    assert np.all(np.diff(d) > 0)
    assert recommended_flow_protocol("out", 3.0) == {"duty_from_pct": 1.0}


@pytest.mark.slow
def test_threshold_search_finds_the_slow_valves_later_opening() -> None:
    # a valve that needs 12 ms pull-in + 8 ms lift opens at a larger duty of a 40 Hz period
    # (25 ms) than the default's ~5 + 5 ms: the search must tell them apart
    fast = opening_duty(TwinParams(), "in")
    slow = opening_duty(plants(["slow-valves"])[0].params(), "in")
    assert 0 < fast < slow <= 100


def test_delay_bound_is_physical_and_design_clip_below_one() -> None:
    # eq. 8's delay is a dead time: never negative; the ctrl.toml field must be in [0, 1)
    assert BOUNDS["delay_s"][0] == 0.0
    assert 0 < DFDZ_BOUND_MAX < 1


@pytest.mark.slow
def test_small_bladder_flow_map_is_remeasured_once_then_refused_with_both_reasons() -> None:
    """small-30ml at 10 Hz PWM: the paper's inlet duties give c on its 0 % bound; one
    re-measurement with the protocol recommended by the threshold search runs, and its
    fit (c again on 0 %: the map's form, docs/validation.md) is refused with both reasons,
    through the same gates as a user's log."""
    p = plants(["small-30ml"])[0].params().replace(pwm_hz=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        with pytest.raises(IdentificationError) as err:
            adaptive_allocation(p)
    text = str(err.value)
    assert "(recommended protocol): degenerate eq. 7 inlet flow map" in text
    assert "measured once more with the protocol recommended from the opening duty" in text
    assert "after the paper's protocol gave: inlet flow test: degenerate" in text
