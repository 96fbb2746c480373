"""Every number the paper (Baum and Minor) publishes, in the paper's own units.

Two kinds of numbers live here, and the import contract (``pyproject.toml``,
``[tool.importlinter]``) keeps them apart:

* **identification data** (eqs. 4, 6, 7, Fig. 8, the controller gains of Sec. VI, the
  curves of Fig. 11): these may feed the default twin's calibration and the defaults of
  the controller, as a user copying the paper's models would;
* **held-out results** (:mod:`pneuhaptic.paper.heldout`: Table 1): the tracking errors
  that the twin is checked against. Only ``workflows/`` and ``report/`` may import that
  module, so that no parameter of the twin, estimator or controller can be tuned to them.

Units are the paper's: z [mm], P [psi gauge], F [N], duty [%], L [Lohm], omega [rad/s].
"""

from __future__ import annotations

EQ4_COEFFICIENTS: dict[str, float] = {
    "z": 21.52, "z2": -2.245, "zP": 3.028, "z3": 0.07648, "z2P": -0.1165}
"""Eq. 4, F = 21.52 z - 2.245 z^2 + 3.028 z P + 0.07648 z^3 - 0.1165 z^2 P [N] (z mm, P psig)."""

EQ4_R2: float = 0.988
"""Coefficient of determination of the eq. 4 fit (Sec. IV-A)."""

EQ6_OUTLET: tuple[float, float, float] = (7245.0, 0.7814, 12.6)
"""Eq. 6, outlet duty DC_out = a L^-b + c [%]: (a, b, c)."""

EQ7_INLET: tuple[float, float, float] = (6000.0, 0.7, 16.0)
"""Eq. 7, inlet duty DC_in = a L^-b + c [%]: (a, b, c)."""

SUPPLY_PSIG: float = 10.0
"""The bench's regulated supply [psi gauge] (Sec. III)."""

FIG8_40HZ: dict[str, float] = {"zeta": 0.86, "wn_rad_s": 58.5, "bandwidth_hz": 7.3}
"""Eq. 8 fitted to the 40 Hz PWM sweep (Fig. 8)."""

BANDWIDTH_GOAL_HZ: float = 10.0
"""The bandwidth the paper sets as its goal (most vGRF content lies below it)."""

SWEEP_PWM_HZ: tuple[float, float, float] = (10.0, 25.0, 40.0)
"""PWM frequencies of the Fig. 8 sweeps. The text says 10 Hz, the caption 15 Hz; we use
the text's."""

FORCE_FILTER_HZ: float = 40.0
"""Low-pass filter of the measured force (Sec. V; printed as "tau = 40 Hz")."""

SMC_MU_N: float = 5.0
"""Boundary-layer width mu of eq. 10 [N] (Sec. VI)."""

SMC_BETA0_M3_S: dict[str, float] = {"base": 1e-5, "C4": 3e-5, "fast": 5e-5}
"""beta0 of eq. 10 [m^3/s]: C1-C3 at 2-8 mm/s, C4 at 2-8 mm/s, every curve at 20 mm/s."""

C1_STIFFNESS_N_PER_MM: float = 28.1
"""C1: a soft shoe sole on concrete, from zero displacement."""

C2_OFFSET_MM: float = 5.0
"""C2: C1's stiffness from a 5 mm offset (the stone of Fig. 9)."""

C4_OFFSET_MM: float = 9.0
"""C4: twice C1's stiffness from a 9 mm offset."""

EVA_FOAM_STIFFNESS_N_PER_MM: float = 80.0
"""EVA foam measured on the AFS (Sec. VI)."""

COMPRESSION_RATES_MM_S: tuple[float, float, float, float] = (2.0, 4.0, 8.0, 20.0)
"""Compression rates of the evaluation (Sec. VI)."""

WORKSPACE_DEPTH_MM: float = 20.0
"""Compression depth of the force tests and of the evaluation."""



def beta0_m3_s(curve_name: str, rate_mm_s: float) -> float:
    """The paper's beta0 [m^3/s] for a curve and compression rate (Sec. VI).

    Parameters
    ----------
    curve_name : str
        Curve name (``"C1"`` to ``"C4"``; others take the C1-C3 value).
    rate_mm_s : float
        Compression rate [mm/s].

    Returns
    -------
    float
        5e-5 at 20 mm/s and above, 3e-5 for C4, 1e-5 otherwise.

    Examples
    --------
    >>> beta0_m3_s("C4", 8.0)
    3e-05
    """
    if rate_mm_s >= 20:
        return SMC_BETA0_M3_S["fast"]
    if curve_name.upper() == "C4":
        return SMC_BETA0_M3_S["C4"]
    return SMC_BETA0_M3_S["base"]

