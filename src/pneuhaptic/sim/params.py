"""Parameters of the digital twin of the paper's bench, and where each value comes from.

All parameters live in frozen dataclasses whose field names carry their unit. They are
validated on construction (a :class:`~pneuhaptic.errors.ParameterError` names the field,
the value and what was expected), load from and save to TOML, and are packed into a flat
``float64`` array for the compiled kernels (:func:`pack_plant`).

Calibration map (parameter -> experiment that fixes it). Table 1 of the paper is held out:
nothing here was tuned to it.

* ``force_poly_mm_psi``: the paper's eq. 4, i.e. the quasi-static force at regulated
  pressures (bench ``force``). The pressure-to-force area ``dF/dP`` of that polynomial is
  the contact area, and integrating it gives the volume change (``geometry``).
* ``volume_uncompressed_m3`` = 70 mL: a moulded bladder of about 60 mm diameter and 25 mm
  height plus its manifold passages; it must exceed the 42.8 mL that the eq. 4 contact
  area sweeps over 20 mm. It sets the pressure gain ``n P / V`` of the sweep (Fig. 8).
* hysteresis and damping: loading/unloading loops of fabric-reinforced silicone are a few
  percent of the force; together with the load-cell noise they bring the R^2 of an eq. 4
  fit to twin data down to about the paper's 0.988 (bench ``force``).
* valve Lohm ratings: eqs. 6-7 at 100 % duty give the fully open resistance, 285 Lohm for
  the two outlet valves together (2 x 570 Lohm) and 445 Lohm for the inlet valve.
* valve coil and armature times: the dead band of eqs. 6-7 at 40 Hz PWM (c = 12.6 % out,
  16 % in, i.e. 3.2 ms and 4.0 ms of a 25 ms period) is set by the pull-in time (coil
  time constant and pull-in current), the convexity (b < 1) by the current the coil stores
  during longer pulses, which delays the release. The coil time constants and pull-in
  fractions were fitted by ``tools/calibrate_valves.py`` (the paper's flow procedure on
  the twin, scored by how well eqs. 6-7 predict its duty); armature travel (1.5 ms open,
  1.0 ms close) and the release current (20 %) are typical of small 2-way solenoid valves
  and held fixed. Pull-in delays of 3-5 ms are of the order that such valves quote.
* sensors: a 0-25 psi gauge pressure transducer with 12-bit conversion and 0.01 psi
  noise; the AFS load cell at 0.5 N noise and 0.1 N resolution; the AFS encoder at 1 um;
  the Omron D6F-20A6 flow meter, 0-20 L/min full scale, 50 ms response.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np
import tomli_w

from .. import paper
from ..errors import ParameterError
from ..physics.geometry import swept_volume_m3
from ..physics.lee import K_AIR
from ..units import PA_PER_PSI, STANDARD_ATMOSPHERE_PSIA

PAPER_EQ4_MM_PSI: tuple[float, float, float, float, float] = tuple(  # type: ignore[assignment]
    paper.EQ4_COEFFICIENTS[k] for k in ("z", "z2", "zP", "z3", "z2P"))
"""The paper's eq. 4 coefficients for the basis (z, z^2, zP, z^3, z^2 P), z [mm], P [psig]."""


def _check_positive(obj: Any, name: str, *, allow_inf: bool = False,
                    allow_zero: bool = False) -> None:
    value = getattr(obj, name)
    ok = isinstance(value, (int, float)) and not math.isnan(value)
    if ok and math.isinf(value):
        ok = allow_inf and value > 0
    elif ok:
        ok = value >= 0 if allow_zero else value > 0
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        extra = " (or inf)" if allow_inf else ""
        raise ParameterError(
            f"{type(obj).__name__}.{name}={value!r}: expected a finite number {bound}{extra}")


def _check_finite(obj: Any, name: str) -> None:
    value = getattr(obj, name)
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"{type(obj).__name__}.{name}={value!r}: expected a finite number")


@dataclass(frozen=True)
class BladderParams:
    """The bladder: geometry, quasi-static force, damping, hysteresis and gas.

    Attributes
    ----------
    volume_uncompressed_m3 : float
        Gas volume at z = 0 including manifold passages [m^3].
    force_poly_mm_psi : tuple of 5 float
        Quasi-static force F(z, P) = c1 z + c2 z^2 + c3 z P + c4 z^3 + c5 z^2 P with z [mm],
        P gauge [psi], F [N] (the paper's eq. 4 by default).
    force_z3p_n_per_mm3_psi : float
        A small z^3 P term that eq. 4's basis lacks (area growth at deep compression);
        part of the "unmodelled" force the fit cannot capture [N/(mm^3 psi)].
    damping_n_s_per_m : float
        Equivalent viscous damping b_eq of walls and air [N s/m].
    hysteresis_offset_n, hysteresis_ratio : float
        Half-width of the loading/unloading loop: offset [N] plus a fraction of the
        quasi-static force [-].
    hysteresis_length_m : float
        Compression over which the loop half-width is reached after a reversal [m]
        (Dahl-type friction model).
    polytropic_exponent : float
        n in dP/dt = n P/V (Q - dV/dt); 1.4 is adiabatic air, 1.0 isothermal.
    heat_transfer_time_s : float
        Time constant of gas temperature relaxing to ambient [s]; inf = adiabatic walls.
    leak_lohm : float
        Resistance of a leak to atmosphere [Lohm]; inf = sealed.
    """

    volume_uncompressed_m3: float = 70e-6
    force_poly_mm_psi: tuple[float, float, float, float, float] = PAPER_EQ4_MM_PSI
    force_z3p_n_per_mm3_psi: float = 5e-5
    damping_n_s_per_m: float = 150.0
    hysteresis_offset_n: float = 2.0
    hysteresis_ratio: float = 0.04
    hysteresis_length_m: float = 0.4e-3
    polytropic_exponent: float = 1.4
    heat_transfer_time_s: float = math.inf
    leak_lohm: float = math.inf

    def __post_init__(self) -> None:
        _check_positive(self, "volume_uncompressed_m3")
        if len(self.force_poly_mm_psi) != 5 or not all(
                isinstance(c, (int, float)) and math.isfinite(c) for c in self.force_poly_mm_psi):
            raise ParameterError(
                f"BladderParams.force_poly_mm_psi={self.force_poly_mm_psi!r}: expected 5 finite "
                "coefficients for the basis (z, z^2, zP, z^3, z^2 P)")
        object.__setattr__(self, "force_poly_mm_psi", tuple(float(c) for c in self.force_poly_mm_psi))
        _check_finite(self, "force_z3p_n_per_mm3_psi")
        _check_positive(self, "damping_n_s_per_m", allow_zero=True)
        _check_positive(self, "hysteresis_offset_n", allow_zero=True)
        _check_positive(self, "hysteresis_ratio", allow_zero=True)
        _check_positive(self, "hysteresis_length_m")
        if not (isinstance(self.polytropic_exponent, (int, float))
                and 1.0 <= self.polytropic_exponent <= 1.67):
            raise ParameterError(
                f"BladderParams.polytropic_exponent={self.polytropic_exponent!r}: expected "
                "1.0 (isothermal) to 1.67 (monatomic adiabatic); air is 1.4")
        _check_positive(self, "heat_transfer_time_s", allow_inf=True)
        _check_positive(self, "leak_lohm", allow_inf=True)


@dataclass(frozen=True)
class ValveParams:
    """One on/off solenoid valve driven by PWM.

    The driver energises the coil for ``duty * period`` at the start of each PWM period.
    The coil current (as a fraction of its steady value) rises and decays exponentially
    with the coil's time constants. The armature pulls in when the current reaches
    ``pull_in_current_frac`` and then lifts over ``opening_time_s``; it releases when the
    current has decayed to ``release_current_frac`` and closes over ``closing_time_s``.
    Consequences that the paper's flow maps show: a pulse shorter than the pull-in time
    does not open the valve (the dead band), a longer pulse stores more current and so
    holds the valve open longer after switch-off (the convex duty-to-flow curve, b < 1 in
    eqs. 6-7), and with a short off-time the valve never drops out. The flow is that of the
    Lohm rating scaled by the lift fraction.

    Attributes
    ----------
    lohm : float
        Flow resistance when fully open [Lohm].
    coil_rise_time_s, coil_decay_time_s : float
        Time constants of the coil current when energised and when switched off [s].
    pull_in_current_frac, release_current_frac : float
        Current fractions at which the armature pulls in and drops out [-],
        0 < release < pull-in < 1.
    opening_time_s, closing_time_s : float
        Armature travel times [s].
    """

    lohm: float
    coil_rise_time_s: float
    coil_decay_time_s: float
    pull_in_current_frac: float
    release_current_frac: float
    opening_time_s: float
    closing_time_s: float

    def __post_init__(self) -> None:
        _check_positive(self, "lohm")
        for name in ("coil_rise_time_s", "coil_decay_time_s", "opening_time_s",
                     "closing_time_s"):
            _check_positive(self, name)
            if getattr(self, name) > 0.05:
                raise ParameterError(
                    f"ValveParams.{name}={getattr(self, name)!r} s: expected a switching time "
                    "below 0.05 s (solenoid valves switch in milliseconds)")
        if not 0 < self.release_current_frac < self.pull_in_current_frac < 1:
            raise ParameterError(
                f"ValveParams: release_current_frac={self.release_current_frac!r} and "
                f"pull_in_current_frac={self.pull_in_current_frac!r}: expected "
                "0 < release < pull-in < 1")

    @property
    def pull_in_delay_s(self) -> float:
        """Pull-in delay from a de-energised coil [s]."""
        return self.coil_rise_time_s * math.log(1.0 / (1.0 - self.pull_in_current_frac))


def _valve(lohm: float, rise_s: float, decay_s: float, pull_frac: float,
           opening_s: float) -> ValveParams:
    return ValveParams(lohm=lohm, coil_rise_time_s=rise_s, coil_decay_time_s=decay_s,
                       pull_in_current_frac=pull_frac, release_current_frac=0.2,
                       opening_time_s=opening_s, closing_time_s=1.0e-3)


# Values from tools/calibrate_valves.py (rounded). The search drove both valves to a fast
# coil with a high pull-in threshold, i.e. an almost fixed pull-in delay (3.0 ms outlet,
# 4.9 ms inlet) and a slow armature lift (about 5 ms): the paper's convex maps are better
# explained by partial lift on short pulses than by current stored in the coil.
def _default_inlet() -> ValveParams:
    return _valve(445.0, 1.12e-3, 0.65e-3, 0.987, 4.93e-3)


def _default_outlets() -> tuple[ValveParams, ValveParams]:
    # two nominally equal valves; 3 % spread of the coil time constants as between parts
    return (_valve(570.0, 0.664e-3, 1.01e-3, 0.989, 5.27e-3),
            _valve(570.0, 0.684e-3, 1.04e-3, 0.989, 5.27e-3))


@dataclass(frozen=True)
class EnvironmentParams:
    """Atmosphere, supply and gas.

    Attributes
    ----------
    atmosphere_psia : float
        Local atmospheric pressure [psia] (sea level :data:`~pneuhaptic.units.STANDARD_ATMOSPHERE_PSIA`;
        Salt Lake City about 12.6).
    supply_psig : float
        Regulated supply pressure behind the inlet valve [psi gauge].
    exhaust_psig : float
        Pressure behind the outlet valves [psi gauge]; 0 vents to atmosphere, negative is a
        vacuum reservoir.
    temperature_f : float
        Supply and ambient temperature [degF].
    lee_k : float
        Gas constant of the Lee law (271 for air).
    """

    atmosphere_psia: float = STANDARD_ATMOSPHERE_PSIA
    supply_psig: float = paper.SUPPLY_PSIG
    exhaust_psig: float = 0.0
    temperature_f: float = 70.0
    lee_k: float = K_AIR

    def __post_init__(self) -> None:
        _check_positive(self, "atmosphere_psia")
        _check_finite(self, "supply_psig")
        _check_finite(self, "exhaust_psig")
        _check_finite(self, "temperature_f")
        _check_positive(self, "lee_k")
        if self.supply_psig <= 0:
            raise ParameterError(
                f"EnvironmentParams.supply_psig={self.supply_psig!r}: the supply must be above "
                "atmospheric pressure to fill the bladder through the inlet valve")
        if self.exhaust_psig + self.atmosphere_psia <= 0:
            raise ParameterError(
                f"EnvironmentParams.exhaust_psig={self.exhaust_psig!r}: an absolute exhaust "
                f"pressure below 0 psia is impossible (atmosphere {self.atmosphere_psia} psia)")
        if self.exhaust_psig >= self.supply_psig:
            raise ParameterError(
                f"EnvironmentParams.exhaust_psig={self.exhaust_psig!r}: expected below the "
                f"supply ({self.supply_psig} psig)")
        if self.temperature_f <= -459.67:
            raise ParameterError(
                f"EnvironmentParams.temperature_f={self.temperature_f!r}: below absolute zero")


@dataclass(frozen=True)
class SensorParams:
    """Sensors of the bench, sampled at the controller rate.

    Attributes
    ----------
    sample_rate_hz : float
        Controller and logging rate [Hz].
    force_noise_n, force_resolution_n : float
        Load cell white noise (standard deviation) and quantisation step [N].
    pressure_noise_psi, pressure_resolution_psi : float
        Pressure transducer noise and quantisation [psi]; it reads gauge pressure.
    z_noise_mm, z_resolution_mm : float
        AFS displacement noise and encoder resolution [mm].
    flow_full_scale_lpm, flow_noise_lpm, flow_time_constant_s : float
        Flow meter (Omron D6F-20A6 style): full scale [SLPM], noise [SLPM] and first-order
        response time [s]. It reads forward flow only and saturates at full scale.
    """

    sample_rate_hz: float = 1000.0
    force_noise_n: float = 0.5
    force_resolution_n: float = 0.1
    pressure_noise_psi: float = 0.01
    pressure_resolution_psi: float = 25.0 / 4096.0
    z_noise_mm: float = 0.002
    z_resolution_mm: float = 0.001
    flow_full_scale_lpm: float = 20.0
    flow_noise_lpm: float = 0.05
    flow_time_constant_s: float = 0.05

    def __post_init__(self) -> None:
        _check_positive(self, "sample_rate_hz")
        if self.sample_rate_hz > 20000:
            raise ParameterError(
                f"SensorParams.sample_rate_hz={self.sample_rate_hz!r}: expected at most 20 kHz")
        for f in fields(self):
            if f.name != "sample_rate_hz":
                _check_positive(self, f.name, allow_zero=True)
        _check_positive(self, "flow_full_scale_lpm")
        _check_positive(self, "flow_time_constant_s")


@dataclass(frozen=True)
class TwinParams:
    """Everything the twin needs: bladder, valves, environment, PWM, sensors.

    Attributes
    ----------
    bladder : BladderParams
    inlet : ValveParams
        The inlet valve from the supply.
    outlets : tuple of 2 ValveParams
        The two outlet valves to the exhaust, driven by one PWM signal.
    environment : EnvironmentParams
    sensors : SensorParams
    pwm_hz : float
        PWM frequency of the valve drivers [Hz] (the paper used 10-50 Hz).
    max_step_s : float
        Largest integrator step [s]; steps also land on every valve switching edge.
    integrator : {"rk4", "rk2"}
        Classical Runge-Kutta or Heun's method between events.
    """

    bladder: BladderParams = field(default_factory=BladderParams)
    inlet: ValveParams = field(default_factory=_default_inlet)
    outlets: tuple[ValveParams, ValveParams] = field(default_factory=_default_outlets)
    environment: EnvironmentParams = field(default_factory=EnvironmentParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    pwm_hz: float = 40.0
    max_step_s: float = 1e-3
    integrator: Literal["rk4", "rk2"] = "rk4"

    def __post_init__(self) -> None:
        if self.integrator not in ("rk4", "rk2"):
            raise ParameterError(f"TwinParams.integrator={self.integrator!r}: expected 'rk4' or 'rk2'")
        if len(self.outlets) != 2:
            raise ParameterError(f"TwinParams.outlets: expected 2 valves, found {len(self.outlets)}")
        object.__setattr__(self, "outlets", tuple(self.outlets))
        _check_positive(self, "pwm_hz")
        if not 1.0 <= self.pwm_hz <= 500.0:
            raise ParameterError(f"TwinParams.pwm_hz={self.pwm_hz!r}: expected 1-500 Hz")
        _check_positive(self, "max_step_s")
        if self.max_step_s > 1.0 / self.sensors.sample_rate_hz:
            raise ParameterError(
                f"TwinParams.max_step_s={self.max_step_s!r}: expected at most one control "
                f"period ({1.0 / self.sensors.sample_rate_hz} s)")
        c = self.bladder.force_poly_mm_psi
        z = np.linspace(0.5, 20.0, 40)
        area = c[2] * z + c[4] * z**2 + self.bladder.force_z3p_n_per_mm3_psi * z**3
        if np.any(area <= 0):
            bad = float(z[np.argmax(area <= 0)])
            raise ParameterError(
                f"BladderParams.force_poly_mm_psi={c!r}: the pressure-to-force area dF/dP is not "
                f"positive at z = {bad:.1f} mm; a pressurised bladder must push on the robot over "
                "the 0-20 mm workspace")
        if float(area.max()) / PA_PER_PSI > self.bladder.volume_uncompressed_m3 / 5e-3:
            raise ParameterError(
                f"BladderParams: the contact area reaches {area.max() / PA_PER_PSI * 1e6:.0f} mm^2, "
                f"larger than a bladder of {self.bladder.volume_uncompressed_m3 * 1e6:.0f} mL can "
                "present (its volume over a 5 mm minimum height)")
        b = self.bladder
        swept = swept_volume_m3(20.0, b.force_poly_mm_psi[2], b.force_poly_mm_psi[4],
                                b.force_z3p_n_per_mm3_psi)
        if swept >= self.bladder.volume_uncompressed_m3:
            raise ParameterError(
                f"BladderParams.volume_uncompressed_m3={self.bladder.volume_uncompressed_m3!r}: "
                f"the contact area of the force model sweeps {swept:.3g} m^3 over 20 mm, so the "
                "volume would turn negative; expected a larger volume")

    def replace(self, **changes: Any) -> TwinParams:
        """Return a copy with top-level fields replaced (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    # -- TOML -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict (TOML-ready)."""
        d = dataclasses.asdict(self)
        d["bladder"]["force_poly_mm_psi"] = list(self.bladder.force_poly_mm_psi)
        d["outlets"] = [dataclasses.asdict(v) for v in self.outlets]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "parameters") -> TwinParams:
        """Build from a nested dict; unknown or mistyped keys raise ParameterError."""
        if not isinstance(data, dict):
            raise ParameterError(f"{source}: expected a table of parameters, found {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        _reject_unknown(data, known, source, "top level")
        kwargs: dict[str, Any] = {}
        sub = {"bladder": BladderParams, "inlet": ValveParams,
               "environment": EnvironmentParams, "sensors": SensorParams}
        for key, value in data.items():
            if key in sub:
                kwargs[key] = _build(sub[key], value, source, key)
            elif key == "outlets":
                if not isinstance(value, list) or len(value) != 2:
                    raise ParameterError(
                        f"{source}: [outlets]: expected an array of 2 valve tables ([[outlets]]), "
                        f"found {value!r}")
                kwargs[key] = tuple(_build(ValveParams, v, source, f"outlets[{i}]")
                                    for i, v in enumerate(value))
            elif key == "integrator":
                kwargs[key] = str(value)
            else:
                kwargs[key] = _number(value, source, key)
        try:
            return cls(**kwargs)
        except ParameterError as exc:
            raise ParameterError(f"{source}: {exc}") from None

    def to_toml(self) -> str:
        """TOML text of these parameters."""
        return tomli_w.dumps(self.to_dict())

    def save(self, path: str | Path) -> None:
        """Write these parameters to a TOML file."""
        Path(path).write_text(self.to_toml())

    @classmethod
    def load(cls, path: str | Path) -> TwinParams:
        """Read parameters from a TOML file (missing keys keep their defaults)."""
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ParameterError(f"{p}: cannot read parameter file ({exc.strerror})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{p}: not valid TOML: {exc}") from None
        return cls.from_dict(data, source=str(p))


def _reject_unknown(data: dict[str, Any], known: set[str], source: str, where: str) -> None:
    unknown = sorted(set(data) - known)
    if unknown:
        raise ParameterError(
            f"{source}: unknown parameter(s) {unknown} in {where}; expected some of {sorted(known)}")


def _number(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{source}: {key}={value!r}: expected a number")
    return float(value)


def _build(cls: type, value: Any, source: str, where: str) -> Any:
    if not isinstance(value, dict):
        raise ParameterError(f"{source}: [{where}]: expected a table, found {value!r}")
    known = {f.name for f in fields(cls)}
    _reject_unknown(value, known, source, f"[{where}]")
    kwargs: dict[str, Any] = {}
    for k, v in value.items():
        if k == "force_poly_mm_psi":
            if not isinstance(v, list):
                raise ParameterError(f"{source}: [{where}] {k}={v!r}: expected an array of 5 numbers")
            kwargs[k] = tuple(_number(c, source, f"{where}.{k}") for c in v)
        else:
            kwargs[k] = _number(v, source, f"{where}.{k}")
    base = cls() if cls is not ValveParams else None
    try:
        if base is None:
            missing = known - set(kwargs)
            if missing:
                raise ParameterError(f"[{where}]: missing valve parameter(s) {sorted(missing)}")
            return cls(**kwargs)
        return dataclasses.replace(base, **kwargs)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None


# -- packing for the kernels: the layout and pack_plant live in pneuhaptic.sim.layouts
from .layouts import PLANT, VALVE, P, pack_plant  # noqa: E402

VALVE_SIZE = VALVE.size
"""Packed fields per valve (layout :data:`~pneuhaptic.sim.layouts.VALVE`)."""

__all__ = ["PLANT", "VALVE", "P", "pack_plant", "BladderParams", "ValveParams",
           "EnvironmentParams", "SensorParams", "TwinParams", "PAPER_EQ4_MM_PSI"]
