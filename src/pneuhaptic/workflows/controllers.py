"""The four force controllers an evaluation can run, their gains and the controller config.

* ``smc-paper``: the paper's law as printed (eqs. 10-13, the z / z-dot typo fixed) with the
  paper's gains (beta0 by curve and rate, mu = 5 N); the like-for-like row.
* ``smc``: the sound sliding mode of ``docs/control.md``, gains from :mod:`pneuhaptic.control.design`.
* ``pd``: the PD baseline, its gain from the same procedure.
* ``cascade``: the force-to-pressure cascade (:mod:`pneuhaptic.control.cascade`).

A controller config (``ctrl.toml``, written by ``pneuhaptic tune``) holds, per curve, the
design's dead time, bounds, gains and predictions (:meth:`pneuhaptic.control.design.Design.to_dict`).
:func:`design_inputs` gathers the identified models a design uses, from saved model files
or from a reproduction's fits; never from the twin's parameters (``params`` only gives
the bench settings a user knows: PWM frequency, sample rate, supply).
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import tomli_w

from ..control.design import GAIN_NAMES, TUNED, Design, DesignInputs, design
from ..control.smc import paper_gains
from ..errors import ParameterError
from ..models.controller import ControllerModels
from ..models.volume import VolumeFit
from ..terrain.curves import TerrainCurve

CONTROLLERS = ("smc-paper", "smc", "pd", "cascade")
"""Controller names of ``--controller``."""
_LAW = {"smc-paper": "smc", "smc": "smc", "pd": "pd", "cascade": "cascade"}


def _flow_stats(path: str | Path) -> tuple[float, float | None]:
    """Duty RMS error [%] and identification PWM frequency [Hz] from a flow model file."""
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ParameterError(f"{path}: cannot read the flow model ({exc})") from None
    rmse = d.get("rmse_pct")
    if not isinstance(rmse, (int, float)) or not math.isfinite(rmse):
        raise ParameterError(f"{path}: rmse_pct={rmse!r}: expected the map's duty RMS error in %"
                             " (a file written by identify flow --save)")
    hz = d.get("pwm_hz")
    return float(rmse), (float(hz) if isinstance(hz, (int, float)) and hz > 0 else None)


def design_inputs(models: ControllerModels, *, pwm_hz: float, duty_rmse_pct: tuple[float, float],
                  map_pwm_hz: float | None = None, volume: VolumeFit | None = None,
                  sample_rate_hz: float = 1000.0, margin: float | None = None,
                  valve_delay_s: float | None = None) -> DesignInputs:
    """Design inputs from identified models.

    Parameters
    ----------
    models : ControllerModels
        Identified models.
    pwm_hz : float
        PWM frequency the valves run at [Hz] (a bench setting).
    duty_rmse_pct : (float, float)
        Inlet and outlet maps' duty RMS error [%].
    map_pwm_hz : float, optional
        PWM frequency the maps were identified at [Hz] (their dead band is a fraction of
        its period); default ``pwm_hz``.
    volume : VolumeFit, optional
        Sealed-compression fit.
    sample_rate_hz : float
        Controller rate [Hz].
    margin : float, optional
        Gain margin (default :data:`pneuhaptic.control.design.DEFAULT_MARGIN`).
    valve_delay_s : float, optional
        An identified valve delay [s]; default the maps' dead band times their period.

    Returns
    -------
    DesignInputs
    """
    a = models.allocation
    if valve_delay_s is None:
        valve_delay_s = max(a.inlet.c, a.outlet.c) / 100.0 / (map_pwm_hz or pwm_hz)
    kw: dict[str, Any] = {} if margin is None else {"margin": margin}
    return DesignInputs(models, pwm_hz, duty_rmse_pct, volume, sample_rate_hz,
                        valve_delay_s=valve_delay_s, **kw)


def inputs_from_files(models: ControllerModels, flow_in: str | Path, flow_out: str | Path,
                      volume_model: str | Path | None, *, pwm_hz: float,
                      sample_rate_hz: float = 1000.0, margin: float | None = None,
                      valve_delay_s: float | None = None) -> DesignInputs:
    """:func:`design_inputs` with the maps' statistics read from their saved files.

    Parameters
    ----------
    models : ControllerModels
        Models built from the same files.
    flow_in, flow_out : str or pathlib.Path
        Saved maps (``identify flow --save``).
    volume_model : str or pathlib.Path, optional
        Saved volume fit.
    pwm_hz : float
        Valves' PWM frequency [Hz].
    sample_rate_hz : float
        Controller rate [Hz].
    margin : float, optional
        Gain margin [-].
    valve_delay_s : float, optional
        Identified valve delay [s].

    Returns
    -------
    DesignInputs
    """
    r_in, hz_in = _flow_stats(flow_in)
    r_out, hz_out = _flow_stats(flow_out)
    vol = VolumeFit.load(volume_model) if volume_model else None
    return design_inputs(models, pwm_hz=pwm_hz, duty_rmse_pct=(r_in, r_out),
                         map_pwm_hz=hz_in or hz_out, volume=vol, sample_rate_hz=sample_rate_hz,
                         margin=margin, valve_delay_s=valve_delay_s)


def tune(inp: DesignInputs, curves: Sequence[TerrainCurve],
         rates_mm_s: Sequence[float] = (2, 4, 8, 20)) -> dict[str, Any]:
    """The controller config: the design of every curve.

    Parameters
    ----------
    inp : DesignInputs
        Identified models.
    curves : sequence of TerrainCurve
        Curves.
    rates_mm_s : sequence of float
        Rates to predict [mm/s].

    Returns
    -------
    dict
        ``{"curves": {name: Design.to_dict()}}``.
    """
    designs: dict[str, Design] = {c.name: design(inp, c, tuple(rates_mm_s)) for c in curves}
    return {"curves": {n: d.to_dict() for n, d in designs.items()}}


def tune_identified(ident: Any, models: ControllerModels, params: Any) -> dict[str, Any]:
    """:func:`tune` for C1-C4 from a reproduction's fits (``workflows.identify.IdentifiedModels``).

    Parameters
    ----------
    ident : IdentifiedModels
        The fitted estimators (maps with their duty RMS error and PWM frequency, volume,
        and the valves' identified dead times, whose larger one is the valve delay).
    models : ControllerModels
        The controller models built from them.
    params : pneuhaptic.sim.params.TwinParams
        The bench (its PWM frequency and sample rate only).

    Returns
    -------
    dict
    """
    from ..terrain.curves import get_curve

    fi, fo = ident.flows["in"], ident.flows["out"]
    delays = getattr(ident, "delays", None) or {}
    valve_delay = max((d.dead_time_s_ for d in delays.values()), default=None)
    inp = design_inputs(models, pwm_hz=params.pwm_hz, duty_rmse_pct=(fi.rmse_pct_, fo.rmse_pct_),
                        map_pwm_hz=fi.pwm_hz or fo.pwm_hz, volume=ident.volume.model_,
                        sample_rate_hz=params.sensors.sample_rate_hz, valve_delay_s=valve_delay)
    return tune(inp, [get_curve(c) for c in ("C1", "C2", "C3", "C4")])


def default_config(models: ControllerModels, params: Any,
                   curves: Sequence[TerrainCurve]) -> dict[str, Any]:
    """A config designed from ``models`` alone, when no ``ctrl.toml`` is given.

    The maps' duty RMS error and the volume fit are unknown here, so the allocation error
    and the volume bound are taken as 0 (``tune`` with the model files is the sound
    route); the PWM frequency and the sample rate are the bench's settings.

    Parameters
    ----------
    models : ControllerModels
        Controller models.
    params : pneuhaptic.sim.params.TwinParams
        The bench (its PWM frequency and sample rate only).
    curves : sequence of TerrainCurve
        Curves.

    Returns
    -------
    dict
        :func:`tune` for the curves, marked ``"source": "models only"``.
    """
    inp = design_inputs(models, pwm_hz=params.pwm_hz, duty_rmse_pct=(0.0, 0.0),
                        sample_rate_hz=params.sensors.sample_rate_hz)
    unique = {c.name: c for c in curves}
    return {**tune(inp, list(unique.values())), "source": "models only"}


def write_config(path: str | Path, config: Mapping[str, Any]) -> Path:
    """Write a controller config as TOML.

    Parameters
    ----------
    path : str or pathlib.Path
        File.
    config : dict
        :func:`tune`.

    Returns
    -------
    pathlib.Path
    """
    from ..io.atomic import write_text_atomic

    return write_text_atomic(path, tomli_w.dumps(_tomlable(config)))


def _tomlable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _tomlable(v) for k, v in x.items() if v is not None}
    if isinstance(x, (list, tuple)):
        return [_tomlable(v) for v in x]
    return x


def read_config(path: str | Path) -> dict[str, Any]:
    """Read a controller config (``tune --out``), checking its gain names.

    Parameters
    ----------
    path : str or pathlib.Path
        TOML file.

    Returns
    -------
    dict

    Raises
    ------
    ParameterError
        Unreadable file, no ``curves`` table, or an unknown gain name (the message lists
        the valid names).
    """
    try:
        doc = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the controller config ({exc})") from None
    curves = doc.get("curves")
    if not isinstance(curves, dict) or not curves:
        raise ParameterError(f"{path}: expected a [curves.<name>] table per curve (written by "
                             "pneuhaptic tune --out)")
    for cname, c in curves.items():
        for law, gains in (c.get("gains") or {}).items():
            if law not in TUNED:
                raise ParameterError(f"{path}: curves.{cname}.gains.{law}: unknown controller; "
                                     f"expected one of {', '.join(TUNED)}")
            check_gain_names(gains, f"{path}: curves.{cname}.gains.{law}")
    return doc


def check_gain_names(gains: Mapping[str, Any], where: str) -> None:
    """Refuse unknown gain names, listing the valid ones.

    Parameters
    ----------
    gains : mapping
        Name -> value.
    where : str
        What to name in the error.

    Raises
    ------
    ParameterError
    """
    bad = [k for k in gains if k not in GAIN_NAMES]
    if bad:
        raise ParameterError(f"{where}: unknown gain {bad[0]!r}; valid names: "
                             + ", ".join(GAIN_NAMES))
    for k, v in gains.items():
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParameterError(f"{where}: {k}={v!r}: expected a finite number")


def controller_kwargs(name: str, curve: str, rate_mm_s: float,
                      config: Mapping[str, Any] | None,
                      overrides: Mapping[str, float] | None = None) -> dict[str, Any]:
    """ForceController keyword arguments for a controller on a curve at a rate.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLERS`.
    curve : str
        Curve name.
    rate_mm_s : float
        Compression rate [mm/s] (the paper's beta0 depends on it).
    config : mapping, optional
        Controller config (:func:`tune` or :func:`read_config`); required for the tuned
        controllers.
    overrides : mapping, optional
        ``--gain NAME=VALUE`` values (checked names), applied last.

    Returns
    -------
    dict
        ``law``, ``rho_form`` and the gains.

    Raises
    ------
    ParameterError
        Unknown controller, or no design for the curve.
    """
    if name not in CONTROLLERS:
        raise ParameterError(f"controller {name!r}: expected one of {', '.join(CONTROLLERS)}")
    kw: dict[str, Any] = {"law": _LAW[name]}
    if name == "smc-paper":
        beta0, mu = paper_gains(curve, rate_mm_s)
        kw.update(rho_form="paper", beta0_m3_s=beta0, mu_n=mu, clip_at_capacity=False)
    else:
        curves = (config or {}).get("curves", {})
        if curve not in curves:
            raise ParameterError(f"controller {name!r}: the controller config has no design for "
                                 f"curve {curve!r} (has: {', '.join(curves) or 'none'}); run "
                                 f"pneuhaptic tune --curve {curve}")
        kw.update(curves[curve]["gains"][name])
        if name == "smc":
            kw.update(rho_form="sound", clip_at_capacity=True)
    if overrides:
        check_gain_names(overrides, "--gain")
        kw.update(overrides)
    return kw


__all__ = ["CONTROLLERS", "check_gain_names", "controller_kwargs", "default_config", "design_inputs",
           "tune_identified",
           "inputs_from_files", "read_config", "tune", "write_config"]
