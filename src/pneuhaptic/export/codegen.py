"""Generate the C99 library of a force controller: ``pneuhaptic_ctrl.c`` and ``.h``.

The C is a hand-written mirror of the compiled step kernel
(:func:`pneuhaptic.control.force_step.force_tracking_step` and the kernels it inlines),
kept as a template in ``templates/`` (package data). This module fills it in from the
controller's packed parameter array and the declared :class:`~pneuhaptic.layout.Layout`
of every array the kernel indexes, so the C offsets (``PH_P_DT_S``, ``PH_S_MB``,
``PH_MS_FLAG``, ...) are the Python kernel's, and every number (parameters, the curve
table, the kernels' constants) is written as a C99 hexadecimal literal: the double build
holds exactly the Python values. A JSON sidecar (:data:`SIDECAR`) keeps the parameter
array, the sample rate and the configuration, so ``export verify`` can run the Python
kernel on the same parameters.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from string import Template

import numpy as np

from .. import __version__
from ..control import detection, gas_temperature, mass_balance, safeguards, signals
from ..control.allocation import ALLOC
from ..control.base import CompiledController
from ..control.curve_table import curve_layout
from ..control.detection import DETECT_PARAMS, DETECT_STATE
from ..control.force_model import COEF
from ..control.force_step import (
    FORCE_STATE,
    LAW_CASCADE,
    LAW_PD,
    RHO_PAPER,
    RHO_SOUND,
    force_params_layout,
    force_tracking_step,
)
from ..control.force_step import P as FP
from ..control.mass_balance import MB_PARAMS, MB_STATE
from ..control.signals import CMD
from ..errors import ParameterError
from ..io.atomic import write_text_atomic
from ..io.strict_json import to_json
from ..layout import Layout
from ..physics.lee import CHOKED_RATIO
from ..units import M3S_PER_LPM, PA_PER_PSI, STD_PRESSURE_PA

HEADER = "pneuhaptic_ctrl.h"
SOURCE = "pneuhaptic_ctrl.c"
SIDECAR = "pneuhaptic_ctrl.json"
"""File names written into the export folder."""

STATUS_NAMES = ("invalid", "overpressure", "inflow_limit", "stale", "implausible", "safe",
                "mass_balance", "latched", "rho_clipped")
"""Status bits the exported step can set (:mod:`pneuhaptic.control.signals`)."""


def c_literal(value: float) -> str:
    """A C99 literal that holds ``value`` exactly (hexadecimal floating constant).

    Parameters
    ----------
    value : float
        A finite number or +-inf.

    Returns
    -------
    str

    Examples
    --------
    >>> c_literal(0.5), c_literal(-2.0), c_literal(float("inf"))
    ('0x1.0000000000000p-1', '-0x1.0000000000000p+1', 'HUGE_VAL')
    """
    v = float(value)
    if math.isnan(v):
        raise ParameterError("a controller parameter is NaN; cannot export it")
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    return v.hex()


def _defines(prefix: str, layout: Layout) -> list[str]:
    lines = [f"#define PH_{prefix}_{f.upper()} {layout.offset(f)}" for f in layout.fields]
    return lines + [f"#define PH_{prefix}_SIZE {layout.size}"]


def layouts(n_curve: int) -> dict[str, Layout]:
    """The layouts the C indexes, by the prefix of their ``#define`` names.

    Parameters
    ----------
    n_curve : int
        Points of the desired-force table.

    Returns
    -------
    dict of str to Layout
        ``P`` (parameters), ``K`` (eq. 4), ``A`` (allocation), ``B`` (mass balance),
        ``DP`` (detection), ``T`` (curve table), ``S`` (state), ``MS``, ``DS``, ``C``
        (command vector).
    """
    return {"P": force_params_layout(n_curve), "K": COEF, "A": ALLOC, "B": MB_PARAMS,
            "DP": DETECT_PARAMS, "T": curve_layout(n_curve), "S": FORCE_STATE, "MS": MB_STATE,
            "DS": DETECT_STATE, "C": CMD}


def _constants() -> list[str]:
    real = {
        "PA_PER_PSI": PA_PER_PSI, "STD_PRESSURE_PA": STD_PRESSURE_PA,
        "M3S_PER_LPM": M3S_PER_LPM, "CHOKED_RATIO": CHOKED_RATIO,
        "Z_MIN_M": safeguards.Z_RANGE_M[0], "Z_MAX_M": safeguards.Z_RANGE_M[1],
        "F_MIN_N": safeguards.F_RANGE_N[0], "F_MAX_N": safeguards.F_RANGE_N[1],
        "PG_MAX_PA": safeguards.P_MAX_PSIG * PA_PER_PSI,
        "LIVE_SAMPLES": detection.LIVE_SAMPLES, "LIVE_ARMED": detection.LIVE_ARMED,
        "DUTY_MARGIN": mass_balance.DUTY_MARGIN, "SPILL_DUTY": mass_balance.SPILL_DUTY,
        "PG_MARGIN_PSI": mass_balance.P_MARGIN_PSI,
        "OVERRIDE_LATENCY_S": mass_balance.OVERRIDE_LATENCY_S,
        "SAFE_VENT": safeguards.SAFE_VENT, "LAW_PD": LAW_PD, "RHO_SOUND": RHO_SOUND,
        "RHO_PAPER": RHO_PAPER, "MM3_PER_M3_SCALE": 1e-3 / PA_PER_PSI,  # physics/geometry.py's
        "THETA_MIN": gas_temperature.THETA_BOUNDS[0],
        "THETA_MAX": gas_temperature.THETA_BOUNDS[1]}
    lines = [f"#define PH_{k} R({c_literal(v)})" for k, v in real.items()]
    lines.append(f"#define PH_LATCH_MAX {detection.LATCH_MAX}")
    for name in STATUS_NAMES:
        lines.append(f"#define PH_ST_{name.upper()} PNEUHAPTIC_ST_{name.upper()}")
    return lines


def _status_defines() -> str:
    return "\n".join(f"#define PNEUHAPTIC_ST_{n.upper()} {signals.STATUS_BITS[n]}L"
                     for n in STATUS_NAMES)


@dataclass(frozen=True)
class Export:
    """An exported controller: its files and what the C was made from.

    Attributes
    ----------
    out_dir : pathlib.Path
        The folder holding :data:`HEADER`, :data:`SOURCE` and :data:`SIDECAR`.
    params : ndarray
        The parameter array baked into the C (float64, layout ``force_params_layout``).
    sample_rate_hz : float
        The control rate the parameters were packed for [Hz].
    float32 : bool
        Whether the library computes in single precision.
    """

    out_dir: Path
    params: np.ndarray
    sample_rate_hz: float
    float32: bool

    @property
    def source(self) -> Path:
        """The C source file."""
        return self.out_dir / SOURCE

    @property
    def header(self) -> Path:
        """The header file."""
        return self.out_dir / HEADER


def export_controller(built: CompiledController, sample_rate_hz: float, out_dir: str | Path, *,
                      float32: bool = False, summary: str = "") -> Export:
    """Write the C library of a built force controller.

    Parameters
    ----------
    built : CompiledController
        ``ForceController(...).build(sample_rate_hz)``; its kernel must be
        :func:`~pneuhaptic.control.force_step.force_tracking_step`.
    sample_rate_hz : float
        The control rate it was built for [Hz].
    out_dir : str or pathlib.Path
        Folder to write into (created).
    float32 : bool
        Single-precision arithmetic (for an FPU without doubles, e.g. Cortex-M4F); the
        clock, the PWM period, the stale timeout and the latch window stay double.
    summary : str
        One line naming the controller, written into the file headers.

    Returns
    -------
    Export
    """
    if built.kernel is not force_tracking_step:
        raise ParameterError(f"export: controller {built.name!r} has no C export; only the "
                             "force controller (smc, smc-paper, pd) is exported")
    params = np.asarray(built.params, dtype=float)
    if params[FP.LAW] == LAW_CASCADE:
        raise ParameterError("export: the cascade controller has no C export (yet); export "
                             "smc, smc-paper or pd")
    n_curve = int(params[FP.CURVE])
    lay = layouts(n_curve)
    if params.size != lay["P"].size:
        raise ParameterError(f"export: parameter array of {params.size} values, expected "
                             f"{lay['P'].size} for a {n_curve}-point curve")
    defines = [line for prefix, layout in lay.items() for line in _defines(prefix, layout)]
    mb = FP.MB
    time_params = [
        f"#define PH_PWM_PERIOD_S {c_literal(params[mb + MB_PARAMS.offset('pwm_period_s')])}",
        f"#define PH_STALE_S {c_literal(params[FP.STALE_S])}",
        f"#define PH_LATCH_WINDOW_S "
        f"{c_literal(params[FP.DETECT + DETECT_PARAMS.offset('latch_window_s')])}"]
    p_lines = [f"    R({c_literal(v)}), /* {i} */" for i, v in enumerate(params)]
    dt = float(params[FP.DT_S])
    law = "PD" if params[FP.LAW] == LAW_PD else "sliding-mode"
    subs = {
        "version": __version__, "summary": summary or "a force controller",
        "precision": "float32 (single precision; time in double)" if float32 else
        "double (bit for bit the Python kernel's)",
        "float_define": "#define PNEUHAPTIC_FLOAT32 1" if float32 else
        "/* double build (define PNEUHAPTIC_FLOAT32 for single precision: regenerate with --float32) */",
        "law": law, "rate_hz": f"{sample_rate_hz:g}", "period_ms": f"{dt * 1e3:g}",
        "pwm_hz": f"{1.0 / params[mb]:g}" if params[mb] > 0 else "any",
        "stale_ms": f"{params[FP.STALE_S] * 1e3:g}", "state_size": str(FORCE_STATE.size),
        "status_defines": _status_defines(), "defines": "\n".join(defines),
        "constants": "\n".join(_constants()), "params": "\n".join(p_lines),
        "time_params": "\n".join(time_params)}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tdir = resources.files("pneuhaptic.export") / "templates"
    for name in (HEADER, SOURCE):
        text = Template((tdir / f"{name}.in").read_text()).substitute(subs)
        write_text_atomic(out / name, text)
    meta = {"generator": f"pneuhaptic {__version__}", "sample_rate_hz": sample_rate_hz,
            "float32": float32, "summary": summary, "controller": built.metadata,
            "params": [float(v) for v in params]}
    write_text_atomic(out / SIDECAR, to_json(meta, indent=1) + "\n")
    return Export(out, params, sample_rate_hz, float32)


def load_export(out_dir: str | Path) -> Export:
    """Read an export folder's sidecar (:data:`SIDECAR`).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        A folder written by :func:`export_controller`.

    Returns
    -------
    Export
    """
    d = Path(out_dir)
    side = d / SIDECAR
    for f in (side, d / SOURCE, d / HEADER):
        if not f.is_file():
            raise ParameterError(f"{d}: no {f.name}; expected a folder written by "
                                 "`pneuhaptic export c --out DIR`")
    try:
        meta = json.loads(side.read_text())
        params = np.asarray(meta["params"], dtype=float)
        return Export(d, params, float(meta["sample_rate_hz"]), bool(meta["float32"]))
    except (ValueError, KeyError, TypeError) as exc:
        raise ParameterError(f"{side}: not a pneuhaptic export sidecar ({exc})") from None
