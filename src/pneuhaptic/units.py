"""Unit conversions used at the edges of the library.

Everything inside pneuhaptic is SI (m, Pa absolute unless a name says ``gauge``, m^3/s,
kg/s, N, s). The paper's units (mm, psi gauge, standard L/min, percent) appear only in
CLI flags, log columns and reports; these helpers convert between the two.

Standard conditions are the Lee Company's: 70 degF (294.26 K) and 14.7 psia, the
conditions under which "standard litres per minute" (SLPM) in the Lohm laws are quoted.
"""

from __future__ import annotations

PA_PER_PSI: float = 6894.757293168
"""Pascal per pound-force per square inch."""

M_PER_MM: float = 1e-3
"""Metre per millimetre."""

R_AIR_J_KG_K: float = 287.05
"""Specific gas constant of dry air [J/(kg K)]."""

STD_PRESSURE_PA: float = 14.7 * PA_PER_PSI
"""Standard pressure of the Lee Lohm laws: 14.7 psia [Pa]."""

STD_TEMPERATURE_K: float = (70.0 - 32.0) * 5.0 / 9.0 + 273.15  # 294.26 K
"""Standard temperature of the Lee Lohm laws: 70 degF [K]."""

STD_DENSITY_KG_M3: float = STD_PRESSURE_PA / (R_AIR_J_KG_K * STD_TEMPERATURE_K)
"""Density of air at the standard conditions above [kg/m^3] (about 1.20)."""

M3S_PER_LPM: float = 1e-3 / 60.0
"""Cubic metre per second in one litre per minute."""

STANDARD_ATMOSPHERE_PSIA: float = 14.696
"""Sea-level standard atmosphere [psia] (101.325 kPa); the default local atmosphere."""


def fahrenheit_to_kelvin(deg_f: float) -> float:
    """Convert a temperature in degF to K.

    Parameters
    ----------
    deg_f : float
        Temperature [degF].

    Returns
    -------
    float
        Temperature [K].
    """
    return (deg_f - 32.0) * 5.0 / 9.0 + 273.15
