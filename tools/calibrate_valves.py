"""Calibrate the twin's valve switching times to the paper's flow maps (eqs. 6-7).

Run: ``.venv/bin/python tools/calibrate_valves.py``. Prints the pull-in delay and opening
time of the inlet and of the outlet valves for which the paper's own bench procedure, run on
the twin at 40 Hz PWM, gives data that the paper's maps predict best: the cost is the RMS
difference in duty between the logged duty and the paper's eq. 6 or 7 evaluated at each
sample's effective Lohm value (the duty predictions are what the controller uses; the
three coefficients a, b, c themselves are strongly correlated, especially for the inlet
test, which has only nine duty levels). The Lohm ratings
are fixed beforehand by the maps at 100 % duty. Nelder-Mead varies each valve's coil rise and
decay time constants, pull-in current fraction and opening travel time; the release
current (20 %) and closing travel (1.0 ms) are held at typical values.
The values it found are the defaults in ``pneuhaptic/plant/params.py``.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from scipy import optimize

from pneuhaptic.ident.flow import PowerFlowModel
from pneuhaptic.procedures import catalog as pr
from pneuhaptic.sim.params import TwinParams

warnings.simplefilter("ignore")
from pneuhaptic.models.flow import PAPER_INLET_MAP, PAPER_OUTLET_MAP  # noqa: E402

TARGET = {"out": PAPER_OUTLET_MAP, "in": PAPER_INLET_MAP}


KNOBS = ("coil_rise_time_s", "pull_in_current_frac", "opening_time_s", "coil_decay_time_s")
START = (1.0e-3, 0.9, 5.0e-3, 0.7e-3)
BOUNDS = ((0.2e-3, 15e-3), (0.3, 0.99), (0.3e-3, 12e-3), (0.1e-3, 10e-3))


def _with(v, x, spread: float = 1.0):
    changes = dict(zip(KNOBS, x, strict=True))
    changes["coil_rise_time_s"] *= spread
    changes["coil_decay_time_s"] *= spread
    return dataclasses.replace(v, **changes)


def identified(valve: str, x) -> tuple[float, float, float, float]:
    """Identified (a, b, c) and the paper map's duty RMSE [%] on the twin's log."""
    base = TwinParams()
    if valve == "out":
        outs = (_with(base.outlets[0], x), _with(base.outlets[1], x, 1.03))
        log = pr.outlet_flow_test(base.replace(outlets=outs), levels_psi=(10, 7, 4, 1))
    else:
        log = pr.inlet_flow_test(base.replace(inlet=_with(base.inlet, x)))
    m = PowerFlowModel(valve).fit(log.frame)
    paper_rmse = float(np.sqrt(np.mean((TARGET[valve].duty_pct(m.lohm_) - m.duty_) ** 2)))
    return m.a_, m.b_, m.c_, paper_rmse


def calibrate(valve: str) -> None:
    def cost(x):
        if not all(lo < xi < hi for xi, (lo, hi) in zip(x, BOUNDS, strict=True)):
            return 1e6
        return identified(valve, x)[3]

    res = optimize.minimize(cost, x0=START, method="Nelder-Mead",
                            options={"xatol": 1e-5, "fatol": 0.01, "maxiter": 150})
    a, b, c, rmse = identified(valve, res.x)
    m = TARGET[valve]
    knobs = " ".join(f"{k}={v:.5g}" for k, v in zip(KNOBS, res.x, strict=True))
    print(f"{valve}: {knobs} -> paper map duty RMSE {rmse:.2f} %; twin fit a={a:.0f} "
          f"b={b:.4f} c={c:.2f} (paper a={m.a} b={m.b} c={m.c})", flush=True)


if __name__ == "__main__":
    import sys

    for v in sys.argv[1:] or ("out", "in"):
        calibrate(v)
