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

import copy
import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np
import tomli_w

from ..errors import ParameterError
from ..physics.geometry import swept_volume_m3
from ..physics.supply import SupplyParams
from ..units import PA_PER_PSI
from .components import (
    PAPER_EQ4_MM_PSI,
    BladderParams,
    EnvironmentParams,
    ReliefValveParams,
    SensorParams,
    ValveParams,
    _check_positive,
    _default_inlet,
    _default_outlets,
)
from .mechanisms import LineParams, LoadCellParams, RobotParams, ValveSpreadParams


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
    relief_valve : ReliefValveParams
        The mechanical relief valve on the bladder (``[relief_valve]``; fitted by default).
    dump_valve_lohm : float
        A normally-open dump valve to atmosphere that opens when the valves lose power
        (fault ``power_loss``) [Lohm]; inf (default) = none fitted.
    supply : SupplyParams
        Regulator droop and supply-line drop (``[supply]``; ideal by default).
    robot : RobotParams
        Compliance of the AFS robot (``[robot]``; rigid by default).
    load_cell : LoadCellParams
        Second-order load cell (``[load_cell]``; ideal by default).
    line : LineParams
        Tube between the valves and the bladder (``[line]``; none by default).
    valve_spread : ValveSpreadParams
        Seeded valve-to-valve variability (``[valve_spread]``; none by default).
    """

    bladder: BladderParams = field(default_factory=BladderParams)
    inlet: ValveParams = field(default_factory=_default_inlet)
    outlets: tuple[ValveParams, ValveParams] = field(default_factory=_default_outlets)
    environment: EnvironmentParams = field(default_factory=EnvironmentParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    pwm_hz: float = 40.0
    max_step_s: float = 1e-3
    integrator: Literal["rk4", "rk2"] = "rk4"
    relief_valve: ReliefValveParams = field(default_factory=ReliefValveParams)
    dump_valve_lohm: float = math.inf
    supply: SupplyParams = field(default_factory=SupplyParams)
    robot: RobotParams = field(default_factory=RobotParams)
    load_cell: LoadCellParams = field(default_factory=LoadCellParams)
    line: LineParams = field(default_factory=LineParams)
    valve_spread: ValveSpreadParams = field(default_factory=ValveSpreadParams)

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
        _check_positive(self, "dump_valve_lohm", allow_inf=True)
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
        d = _plain(self)
        d["bladder"]["force_poly_mm_psi"] = list(self.bladder.force_poly_mm_psi)
        d["outlets"] = [_plain(v) for v in self.outlets]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "parameters") -> TwinParams:
        """Build from a nested dict; unknown or mistyped keys raise ParameterError.

        Parameters
        ----------
        data : dict
            Tables as in the TOML file (missing keys keep their defaults).
        source : str
            Name of the source for error messages (a file name).
        """
        if not isinstance(data, dict):
            raise ParameterError(f"{source}: expected a table of parameters, found {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        _reject_unknown(data, known, source, "top level")
        kwargs: dict[str, Any] = {}
        sub = {"bladder": BladderParams, "inlet": ValveParams,
               "environment": EnvironmentParams, "sensors": SensorParams,
               "relief_valve": ReliefValveParams, "supply": SupplyParams,
               "robot": RobotParams, "load_cell": LoadCellParams, "line": LineParams,
               "valve_spread": ValveSpreadParams}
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
        """Write these parameters to a TOML file.

        Parameters
        ----------
        path : str or Path
            The file.
        """
        from ..io.atomic import write_text_atomic

        write_text_atomic(path, self.to_toml())

    @classmethod
    def load(cls, path: str | Path) -> TwinParams:
        """Read parameters from a TOML file (missing keys keep their defaults; an empty
        file is refused).

        Parameters
        ----------
        path : str or Path
            The file.
        """
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ParameterError(f"{p}: cannot read parameter file ({exc.strerror})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{p}: not valid TOML: {exc}") from None
        if not data:  # a 0-byte or empty file (an interrupted write) is not the default twin
            raise ParameterError(f"{p}: the parameter file is empty ({len(text.encode())} bytes, "
                                 "no tables); expected the twin's TOML (pneuhaptic params write)")
        return cls.from_dict(data, source=str(p))


_ATOMS = (float, int, str, bool, type(None))
_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def _plain(obj: Any) -> Any:
    """``dataclasses.asdict`` of the parameter dataclasses, without its deep copy of every
    number (the same dict; a batch run records one per bladder)."""
    cls = type(obj)
    if cls in _ATOMS:
        return obj
    names = _FIELD_NAMES.get(cls)
    if names is None and dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        names = _FIELD_NAMES[cls] = tuple(f.name for f in fields(obj))
    if names is not None:
        return {n: _plain(getattr(obj, n)) for n in names}
    if cls in (list, tuple):
        return cls(_plain(v) for v in obj)
    if cls is dict:
        return {_plain(k): _plain(v) for k, v in obj.items()}
    return copy.deepcopy(obj)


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
           "ReliefValveParams", "SupplyParams", "RobotParams", "LoadCellParams", "LineParams",
           "ValveSpreadParams",
           "EnvironmentParams", "SensorParams", "TwinParams", "PAPER_EQ4_MM_PSI"]
