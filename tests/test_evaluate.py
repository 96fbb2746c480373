"""Table 1 on the twin: the physical pattern of the tracking errors.

The paper's Table 1 is held out (never a tuning target, never a band of a test), so these
tests check only what physics says of the errors, not their agreement with the paper.
"""

import numpy as np
import pytest

from pneuhaptic.workflows.evaluate import evaluate, table1


@pytest.fixture(scope="module")
def results():
    # the paper's law as printed with the paper's gains
    return evaluate(jobs=2, law="smc-paper")


def test_table1_pattern(results):
    tab = table1(results)
    rates = ["2", "4", "8", "20"]
    for c in ("C1", "C2", "C3", "C4"):
        means = [tab[c][r]["mean_N"] for r in rates]
        assert means[0] < means[-1]  # error grows with the rate
        assert all(tab[c][r]["n_samples"] > 500 for r in rates)
    for r in rates:  # C4, double stiffness (twice the force rate to follow), is the hardest
        assert tab["C4"][r]["mean_N"] == max(tab[c][r]["mean_N"] for c in tab)


def test_c3_start_lies_below_the_walls(results):
    # Fig. 13/14: where C3 asks for less force than the walls give, the controller asks to
    # vent (a few L/min) and the force stays ~20 N above the curve.
    r = next(r for r in results if r.curve == "C3" and r.rate_mm_s == 2.0)
    f = r.frame
    loading = np.gradient(f["z_true_mm"].to_numpy()) > 0
    start = (f["z_mm"] > 0.3) & (f["z_mm"] < 5.0) & loading
    q = f["q_des_lpm"][start]
    err = (f["force_N"] - f["force_des_N"])[start]
    assert -6.0 < q.median() < -1.0
    assert 10.0 < err.median() < 25.0
