"""The event-landing integrator against a fine fixed-step run of the same twin (issue #22).

The fast path (RK4, steps of at most 1 ms landing on every event) and the same closed-loop
run with the step capped at 50 us (the benchmark's fixed 20 kHz grid) must give the same
Table 1 cells: the mean tracking error within 1 % and the peak true pressure within
0.05 psi, on C1 and C3 at 2 and 20 mm/s (the slowest and the fastest rate of Table 1).
"""

from __future__ import annotations

import dataclasses

import pytest

from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.workflows.cases import EvaluationCase, as_curve, run_case

FINE_STEP_S = 50e-6
"""The reference run's step cap [s] (20 kHz, as ``benchmarks/run.py``'s fixed-step row)."""
MEAN_REL_TOL = 0.01
"""Table 1's mean |F - F_des| within 1 % of the fine run's."""
PEAK_PSI_TOL = 0.05
"""Peak true gauge pressure within 0.05 psi of the fine run's."""


def _cell(curve: str, rate_mm_s: float, params: TwinParams) -> tuple[float, float, float]:
    res = run_case(EvaluationCase(as_curve(curve), rate_mm_s), params, ControllerModels())
    return res.mean_n, res.std_n, float(res.frame["pressure_true_psi"].max())


@pytest.mark.slow
@pytest.mark.parametrize(("curve", "rate_mm_s"), [("C1", 2.0), ("C1", 20.0), ("C3", 2.0),
                                                  ("C3", 20.0)])
def test_event_landing_matches_a_fine_fixed_step_run(curve: str, rate_mm_s: float) -> None:
    fast = TwinParams()
    assert fast.max_step_s == pytest.approx(1e-3)  # the default the speed is measured on
    fine = dataclasses.replace(fast, max_step_s=FINE_STEP_S)
    mean, std, peak = _cell(curve, rate_mm_s, fast)
    mean_ref, std_ref, peak_ref = _cell(curve, rate_mm_s, fine)
    assert mean == pytest.approx(mean_ref, rel=MEAN_REL_TOL), (mean, mean_ref)
    assert std == pytest.approx(std_ref, rel=0.05), (std, std_ref)
    assert abs(peak - peak_ref) <= PEAK_PSI_TOL, (peak, peak_ref)
