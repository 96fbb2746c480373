"""The protection gate: every controller run with a person on the device passes it before
it starts.

Long module: the derivation of the flows the gate compares is kept beside the code that
computes them.

A run is protected when, at the hard limit ``P_lim``, the twin can remove air as fast as
the worst case can bring it in. Two sources push the bladder's pressure up:

* the **supply**, through an inlet stuck fully open: the Lee law of the inlet's Lohm from
  the supply to ``P_lim`` (:mod:`pneuhaptic.physics.lee`); nothing when the supply is at or
  below the limit;
* the **compression** of the foot. The gas volume is ``V(z) = V0 - int_0^z A(s) ds`` with
  ``A(z) = dF/dP`` the force model's contact area (:mod:`pneuhaptic.physics.geometry`),
  so ``dV/dt = -A(z) zdot``. The twin's pressure equation (:mod:`pneuhaptic.sim.gas`) is

      dP/dt = n/V (R sum_k mdot_k T_k - P dV/dt) + heat exchange.

  Holding ``P = P_lim`` while compressing at ``zdot`` takes an outflow at bladder
  temperature ``T`` of ``mdot = P_lim A zdot / (R T)``. In the standard litres of the Lohm
  laws (14.7 psia, 70 degF; :mod:`pneuhaptic.units`) that is

      Q_comp = A_max zdot (P_lim / P_std) (T_std / T)      [m^3/s -> x 6e4 SLPM]

  with ``A_max`` the largest contact area over the compressions the run reaches (at least
  0-20 mm, the force test's range) and ``T`` the ambient temperature (compression heats
  the gas, which needs less outflow, and the wall exchange cools it back to ambient: the
  ambient is the worst steady case). For the default twin at 12 psig this is 0.313 SLPM per
  mm/s (``A_max`` = 2,870 mm^2 at 13 mm).

What must remove it, at ``P_lim``:

* **with a relief valve** (``[relief_valve] lohm`` finite): the relief valve alone, since
  the outlets may be stuck closed or unpowered (faults ``outlets_stuck_closed``,
  ``power_loss``). It must crack at or below the limit, and its flow at the limit (the Lee
  law of its Lohm at the lift it has there, to atmosphere) must be at least the stuck-open
  inlet plus ``Q_comp``;
* **without one**: the supply must be at or below the limit (else the stuck-open inlet
  alone passes it), and the software's vent, both outlets fully open (their Lee
  conductances added, to the exhaust), must pass ``Q_comp``.

**A declared fault of the relief valve** (``relief_stuck_closed``, ``relief_reduced`` in
the run's fault list): the relief valve counts only at the capacity the fault leaves it
(0 or the declared fraction). If that alone no longer holds the worst case, the run is
judged as a twin without one: the supply at or below the limit, and what is left must pass
``Q_comp`` at the limit: the reduced relief valve, the software vent unless another
declared fault disables it (outlets stuck closed, a power loss, or a pressure reading that
is frozen, drifting or stale, which the overpressure vent trusts), and a normally-open
dump valve (``dump_valve_lohm``) under a declared power loss. The double fault relief
failed + inlet stuck open is therefore held by the regulator (the supply at or below the
limit, so the inlet cannot push past it) and the software vent against the compression;
on a supply above the limit it is refused. A twin without a relief valve is judged the
same way when the run declares a fault that disables the software vent.

The fastest rate a twin accepts is the available flow less the inlet's, divided by the
compression flow per mm/s. Default twin, 10 psig supply: 128 mm/s with its relief valve
(40.0 SLPM), 81 mm/s on its outlets alone (25.3 SLPM); on a 30 psig supply with its relief
valve 42 mm/s. Figures and the refusals: ``docs/safety.md``.

Bench procedures with no person on the device (the sealed volume test) skip the gate
(``person_on_device=False``) and record why (:func:`pneuhaptic.sim.relief.relief_metadata`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..physics.geometry import contact_area_m2
from ..physics.lee import lee_coefficient, lee_flow_coef, lee_flow_slpm, temperature_factor
from ..units import PA_PER_PSI, STD_PRESSURE_PA, STD_TEMPERATURE_K, fahrenheit_to_kelvin
from .params import TwinParams
from .profiles import Profile

#: Compressions over which the largest contact area is taken, at least [mm] (the force
#: test's range; a profile that goes deeper widens it).
AREA_RANGE_MM = 20.0
_AREA_STEP_MM = 0.05
_SLPM_PER_M3_S = 6e4


@dataclass(frozen=True)
class Protection:
    """The gate's figures for one twin, hard limit and compression rate.

    Attributes
    ----------
    hard_limit_psig : float
        The limit the twin must hold [psi gauge].
    rate_mm_s : float
        The run's fastest compression rate [mm/s].
    supply_psig : float
        The twin's supply [psi gauge].
    path : str
        ``"relief valve"`` or ``"outlets"``: what must hold the limit.
    area_max_mm2 : float
        Largest contact area over the run's compressions [mm^2].
    inlet_slpm : float
        Flow of an inlet stuck open from the supply at the limit [SLPM] (0 at or below it).
    compression_slpm : float
        Outflow that holds the limit against the compression at ``rate_mm_s`` [SLPM].
    required_slpm : float
        ``inlet_slpm + compression_slpm`` [SLPM].
    available_slpm : float
        What the path passes at the limit [SLPM].
    max_rate_mm_s : float
        Fastest compression rate the path holds at this supply [mm/s] (0: none).
    ok : bool
        Whether the run may start.
    reason : str
        One line: why it may not (empty when ``ok``).
    """

    hard_limit_psig: float
    rate_mm_s: float
    supply_psig: float
    path: str
    area_max_mm2: float
    inlet_slpm: float
    compression_slpm: float
    required_slpm: float
    available_slpm: float
    max_rate_mm_s: float
    ok: bool
    reason: str

    def to_dict(self) -> dict[str, Any]:
        """The figures as a dict (for a run's metadata)."""
        return asdict(self)


def fastest_compression_mm_s(profile: Profile) -> float:
    """The profile's fastest compression rate: the largest ``dz/dt`` between knots [mm/s].

    Releases (``dz/dt < 0``) enlarge the gas volume and cannot raise the pressure, so they
    do not count; a step of 20 mm in 1 ms is 20,000 mm/s.

    Parameters
    ----------
    profile : Profile

    Returns
    -------
    float
        0 for a profile that never compresses.

    Examples
    --------
    >>> round(fastest_compression_mm_s(Profile.from_array([0, 1e-3, 1], [0, 20, 20])))
    20000
    """
    if profile.t_s.size < 2:
        return 0.0
    rate = np.diff(profile.z_m) / np.diff(profile.t_s) * 1e3
    return float(max(0.0, rate.max()))


def area_max_m2(params: TwinParams, z_max_mm: float = AREA_RANGE_MM) -> float:
    """The largest contact area ``A(z) = dF/dP`` of the twin's force model over
    ``0..max(z_max_mm, 20 mm)`` [m^2].

    Parameters
    ----------
    params : TwinParams
    z_max_mm : float
        Deepest compression of the run [mm].

    Returns
    -------
    float
    """
    c = params.bladder.force_poly_mm_psi
    top = max(float(z_max_mm), AREA_RANGE_MM)
    z = np.arange(_AREA_STEP_MM, top + 0.5 * _AREA_STEP_MM, _AREA_STEP_MM)
    return float(max(contact_area_m2(float(zi), c[2], c[4], params.bladder.force_z3p_n_per_mm3_psi)
                     for zi in z))


def compression_slpm_per_mm_s(params: TwinParams, hard_limit_psig: float,
                              z_max_mm: float = AREA_RANGE_MM) -> float:
    """Outflow that holds ``hard_limit_psig`` per mm/s of compression [SLPM per mm/s].

    ``A_max * 1 mm/s`` at the limit, in standard litres (module docstring).

    Parameters
    ----------
    params : TwinParams
    hard_limit_psig : float
        [psi gauge].
    z_max_mm : float
        Deepest compression of the run [mm].

    Returns
    -------
    float
    """
    e = params.environment
    p_lim_pa = (e.atmosphere_psia + hard_limit_psig) * PA_PER_PSI
    t_k = fahrenheit_to_kelvin(e.temperature_f)
    return (area_max_m2(params, z_max_mm) * 1e-3 * _SLPM_PER_M3_S * (p_lim_pa / STD_PRESSURE_PA)
            * (STD_TEMPERATURE_K / t_k))


def inlet_stuck_open_slpm(params: TwinParams, hard_limit_psig: float) -> float:
    """Flow of the inlet stuck fully open from the supply into a bladder at the limit [SLPM]
    (0 when the supply is at or below it).

    Parameters
    ----------
    params : TwinParams
    hard_limit_psig : float
        [psi gauge].

    Returns
    -------
    float
    """
    e = params.environment
    f_t = temperature_factor(e.temperature_f)
    q = lee_flow_slpm(e.atmosphere_psia + e.supply_psig, e.atmosphere_psia + hard_limit_psig,
                      params.inlet.lohm, e.lee_k, f_t)
    return max(float(q), 0.0)


def relief_slpm(params: TwinParams, hard_limit_psig: float) -> float:
    """The relief valve's flow at the limit, at the lift it has there, to atmosphere [SLPM]
    (0 without one, or below its cracking pressure).

    Parameters
    ----------
    params : TwinParams
    hard_limit_psig : float
        [psi gauge].

    Returns
    -------
    float
    """
    r, e = params.relief_valve, params.environment
    if not r.fitted:
        return 0.0
    lift = min(1.0, max(0.0, (hard_limit_psig - r.cracking_psig) / r.full_open_overpressure_psi))
    return lift * float(lee_flow_slpm(e.atmosphere_psia + hard_limit_psig, e.atmosphere_psia,
                                      r.lohm, e.lee_k, temperature_factor(e.temperature_f)))


def outlets_slpm(params: TwinParams, hard_limit_psig: float) -> float:
    """Both outlets fully open (the software's vent) at the limit, to the exhaust [SLPM].

    Parameters
    ----------
    params : TwinParams
    hard_limit_psig : float
        [psi gauge].

    Returns
    -------
    float
    """
    e = params.environment
    f_t = temperature_factor(e.temperature_f)
    c2 = sum(lee_coefficient(o.lohm, e.lee_k, f_t) for o in params.outlets)
    return max(0.0, float(lee_flow_coef(e.atmosphere_psia + hard_limit_psig,
                                        e.atmosphere_psia + e.exhaust_psig, c2)))


VENT_DISABLED_BY = frozenset({"outlets_stuck_closed", "power_loss", "pressure_stuck",
                              "pressure_drift", "stale"})
"""Declared faults after which the software vent is not counted (the outlets cannot open,
or the overpressure check reads a frozen, drifting or stale pressure)."""


def relief_fraction(faults: Sequence[Any] = ()) -> float:
    """The fraction of the relief valve's rated flow that the declared faults leave it.

    Parameters
    ----------
    faults : sequence of Fault
        The run's faults (:class:`pneuhaptic.sim.faults.Fault`).

    Returns
    -------
    float
        1 without a relief fault, 0 stuck closed, the smallest declared fraction reduced.
    """
    frac = 1.0
    for f in faults:
        if f.kind == "relief_stuck_closed":
            frac = 0.0
        elif f.kind == "relief_reduced":
            frac = min(frac, f.si_value)
    return frac


def dump_slpm(params: TwinParams, hard_limit_psig: float) -> float:
    """The normally-open dump valve's flow at the limit, to atmosphere, when open [SLPM]
    (0 without one).

    Parameters
    ----------
    params : TwinParams
    hard_limit_psig : float
        [psi gauge].

    Returns
    -------
    float
    """
    e = params.environment
    if not math.isfinite(params.dump_valve_lohm):
        return 0.0
    return max(0.0, float(lee_flow_slpm(e.atmosphere_psia + hard_limit_psig, e.atmosphere_psia,
                                        params.dump_valve_lohm, e.lee_k,
                                        temperature_factor(e.temperature_f))))


def assess(params: TwinParams, *, hard_limit_psig: float, rate_mm_s: float,
           z_max_mm: float = AREA_RANGE_MM, faults: Sequence[Any] = ()) -> Protection:
    """The gate's figures, without refusing (:func:`check_protection` refuses).

    Parameters
    ----------
    params : TwinParams
        The twin.
    hard_limit_psig : float
        The actuator layer's hard limit [psi gauge].
    rate_mm_s : float
        The run's fastest compression rate [mm/s] (:func:`fastest_compression_mm_s`).
    z_max_mm : float
        Deepest compression of the run [mm] (the contact area is the largest over
        ``0..max(z_max_mm, 20 mm)``).
    faults : sequence of Fault
        The run's declared faults; a fault of the relief valve reduces what it counts
        (module docstring).

    Returns
    -------
    Protection
    """
    if not (math.isfinite(rate_mm_s) and rate_mm_s >= 0):
        raise ParameterError(f"protection: rate_mm_s={rate_mm_s!r}: expected a finite rate >= 0 mm/s")
    if not math.isfinite(hard_limit_psig):
        raise ParameterError(f"protection: hard_limit_psig={hard_limit_psig!r}: expected finite")
    e, r = params.environment, params.relief_valve
    supply, lim = e.supply_psig, hard_limit_psig
    per = compression_slpm_per_mm_s(params, lim, z_max_mm)
    q_comp = per * rate_mm_s
    q_in = inlet_stuck_open_slpm(params, lim)
    need = q_in + q_comp
    at = f"at {rate_mm_s:.4g} mm/s"
    frac = relief_fraction(faults) if r.fitted else 0.0
    blind = {f.kind for f in faults} & VENT_DISABLED_BY
    if (r.fitted and frac < 1.0) or (not r.fitted and blind):
        return _assess_failed_relief(params, lim, rate_mm_s, z_max_mm, faults, frac, per,
                                     q_in, q_comp)
    if r.fitted:
        path, avail = "relief valve", relief_slpm(params, lim)
        max_rate = max(0.0, (avail - q_in) / per) if r.cracking_psig <= lim else 0.0
        if r.cracking_psig > lim:
            reason = (f"the relief valve cracks at {r.cracking_psig:g} psig, above the hard limit "
                      f"{lim:g} psig: it cannot hold the limit (supply {supply:g} psig, inlet "
                      f"stuck open {q_in:.3g} SLPM + compression {q_comp:.3g} SLPM {at} = "
                      f"{need:.3g} SLPM required); expected cracking <= {lim:g} psig")
        elif avail < need:
            reason = (f"the relief valve ({r.lohm:g} Lohm, cracking {r.cracking_psig:g} psig) "
                      f"passes {avail:.3g} SLPM at the hard limit {lim:g} psig; required "
                      f"{need:.3g} SLPM (inlet stuck open at the {supply:g} psig supply "
                      f"{q_in:.3g} + compression {q_comp:.3g} {at}): it holds at most "
                      f"{max_rate:.3g} mm/s at this supply")
        else:
            reason = ""
    else:
        path, avail = "outlets", outlets_slpm(params, lim)
        max_rate = avail / per if supply <= lim else 0.0
        if supply > lim:
            reason = (f"supply {supply:g} psig exceeds the hard limit {lim:g} psig and the twin "
                      f"has no relief valve ([relief_valve] lohm = inf): an inlet stuck open "
                      f"passes {q_in:.3g} SLPM at the limit; a controller run with a person on "
                      "the device needs one")
        elif avail < q_comp:
            reason = (f"no relief valve ([relief_valve] lohm = inf): both outlets fully open "
                      f"pass {avail:.3g} SLPM at the hard limit {lim:g} psig; the compression "
                      f"{at} requires {q_comp:.3g} SLPM (supply {supply:g} psig): the outlets "
                      f"hold at most {max_rate:.3g} mm/s; fit a relief valve or compress slower")
        else:
            reason = ""
    return Protection(hard_limit_psig=float(lim), rate_mm_s=float(rate_mm_s),
                      supply_psig=float(supply), path=path,
                      area_max_mm2=area_max_m2(params, z_max_mm) * 1e6, inlet_slpm=q_in,
                      compression_slpm=q_comp, required_slpm=need, available_slpm=avail,
                      max_rate_mm_s=float(max_rate), ok=not reason, reason=reason)


def _assess_failed_relief(params: TwinParams, lim: float, rate_mm_s: float, z_max_mm: float,
                          faults: Sequence[Any], frac: float, per: float, q_in: float,
                          q_comp: float) -> Protection:
    """:func:`assess` under a declared fault of the relief valve (module docstring)."""
    supply = params.environment.supply_psig
    kinds = {f.kind for f in faults}
    q_rel = frac * relief_slpm(params, lim)
    fault = "stuck closed" if frac == 0 else f"reduced to {frac:g} of its flow"
    what = (f"the relief valve is declared {fault}" if params.relief_valve.fitted else
            "the twin has no relief valve ([relief_valve] lohm = inf)")
    at = f"at {rate_mm_s:.4g} mm/s"
    need = q_in + q_comp
    if q_rel >= need and params.relief_valve.cracking_psig <= lim:
        path, avail, max_rate, reason = (f"relief valve ({fault})", q_rel,
                                         max(0.0, (q_rel - q_in) / per), "")
    else:
        vent_off = sorted(kinds & VENT_DISABLED_BY)
        q_vent = 0.0 if vent_off else outlets_slpm(params, lim)
        q_dump = dump_slpm(params, lim) if "power_loss" in kinds else 0.0
        avail = q_rel + q_vent + q_dump
        parts = [f"relief valve ({fault}) {q_rel:.3g}" if params.relief_valve.fitted else
                 "no relief valve 0",
                 f"software vent {q_vent:.3g}" + (f" (disabled by {', '.join(vent_off)})"
                                                  if vent_off else "")]
        if "power_loss" in kinds:
            parts.append(f"dump valve {q_dump:.3g}")
        held = [n for n, q in (("relief valve", q_rel), ("software vent", q_vent),
                               ("dump valve", q_dump)) if q > 0]
        path = ("failed relief valve: " if params.relief_valve.fitted else "no relief valve: ") + (
            " + ".join(held) if held else "nothing")
        max_rate = avail / per if supply <= lim else 0.0
        if supply > lim:
            reason = (f"{what} and the supply {supply:g} psig "
                      f"exceeds the hard limit {lim:g} psig: an inlet stuck open passes "
                      f"{q_in:.3g} SLPM at the limit, which only a working relief valve holds "
                      f"(it now passes {q_rel:.3g} SLPM); expected a supply <= {lim:g} psig")
        elif avail < q_comp:
            reason = (f"{what}: at the hard limit {lim:g} psig "
                      f"{' + '.join(parts)} = {avail:.3g} SLPM; the compression {at} requires "
                      f"{q_comp:.3g} SLPM: they hold at most {max_rate:.3g} mm/s")
        else:
            reason = ""
        need = q_comp
    return Protection(hard_limit_psig=float(lim), rate_mm_s=float(rate_mm_s),
                      supply_psig=float(supply), path=path,
                      area_max_mm2=area_max_m2(params, z_max_mm) * 1e6, inlet_slpm=q_in,
                      compression_slpm=q_comp, required_slpm=need, available_slpm=avail,
                      max_rate_mm_s=float(max_rate), ok=not reason, reason=reason)


def check_protection(params: TwinParams, *, hard_limit_psig: float, rate_mm_s: float,
                     z_max_mm: float = AREA_RANGE_MM, faults: Sequence[Any] = ()) -> Protection:
    """The protection gate: refuse a run whose worst case the twin cannot hold.

    Parameters
    ----------
    params : TwinParams
        The twin.
    hard_limit_psig : float
        The actuator layer's hard limit [psi gauge].
    rate_mm_s : float
        The run's fastest compression rate [mm/s].
    z_max_mm : float
        Deepest compression of the run [mm].
    faults : sequence of Fault
        The run's declared faults (:func:`assess`).

    Returns
    -------
    Protection
        The figures (the run may start).

    Raises
    ------
    ParameterError
        One line naming the required and available flows, the rate and the pressures.
    """
    p = assess(params, hard_limit_psig=hard_limit_psig, rate_mm_s=rate_mm_s, z_max_mm=z_max_mm,
               faults=faults)
    if not p.ok:
        raise ParameterError(p.reason)
    return p


def check_run(params: TwinParams, profile: Profile, hard_limit_psig: float,
              faults: Sequence[Any] = ()) -> Protection:
    """:func:`check_protection` for a run along ``profile`` (its fastest compression and
    its deepest point).

    Parameters
    ----------
    params : TwinParams
    profile : Profile
    hard_limit_psig : float
        [psi gauge].
    faults : sequence of Fault
        The run's declared faults (:func:`assess`).

    Returns
    -------
    Protection
    """
    return check_protection(params, hard_limit_psig=hard_limit_psig,
                            rate_mm_s=fastest_compression_mm_s(profile),
                            z_max_mm=float(profile.z_m.max()) * 1e3, faults=faults)


__all__ = ["AREA_RANGE_MM", "Protection", "area_max_m2", "assess", "check_protection",
           "check_run", "compression_slpm_per_mm_s", "dump_slpm", "fastest_compression_mm_s",
           "inlet_stuck_open_slpm", "outlets_slpm", "relief_fraction", "relief_slpm",
           "VENT_DISABLED_BY"]
