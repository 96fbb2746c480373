"""Fault injection in the twin: sensor, valve, supply and bladder faults with start and duration.

Syntax on the command line: ``KIND@START[:DURATION][=VALUE]`` with times in seconds and the
value in the unit the kind lists (``pneuhaptic faults``), e.g. ``force_stuck@5:2`` or
``leak@3=2000``. Without a duration the fault lasts to the end of the run.

What the force controller can detect, and how fast (tested in ``tests/test_faults.py``):

* dropout (NaN) and out-of-range readings: at the next sample (one control period);
* stale sensors (``stale``): after the staleness timeout plus one period;
* stuck and drifting force or pressure readings: by the plausibility check of the measured
  force against the identified force model at the measured pressure, once the disagreement
  exceeds its tolerance for its persistence time: a stuck reading while the bladder moves
  within about 0.5 s, a drift once it has accumulated past the tolerance. A stuck reading
  of a bladder at rest is undetectable (it is still the right value);
* outlets stuck closed while the robot compresses the sealed bladder: through the
  overpressure it causes (hard limit);
* noise bursts are not faults to the controller (the 40 Hz filter and dead zone absorb
  them); inlet stuck open or closed, outlets stuck open, supply loss and leaks are not
  detected as such: the controller keeps closing the loop on force, which compensates a
  leak and a stuck-open outlet within the valves' authority, and the tracking error shows
  the rest.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..control.signals import ST_IMPLAUSIBLE, ST_INVALID, ST_OVERPRESSURE, ST_SAFE, ST_STALE
from ..errors import ParameterError
from ..units import PA_PER_PSI
from . import layouts as K
from .layouts import FAULT

# name -> (code, value unit, default value, scale to SI, description)
KINDS: dict[str, tuple[int, str, float, float, str]] = {
    "force_noise": (K.F_FORCE_NOISE, "N", 20.0, 1.0, "extra white noise on the load cell (std)"),
    "pressure_noise": (K.F_PRESSURE_NOISE, "psi", 0.5, PA_PER_PSI,
                       "extra white noise on the pressure sensor (std)"),
    "force_dropout": (K.F_FORCE_DROPOUT, "-", 0.0, 1.0, "load cell reads NaN"),
    "pressure_dropout": (K.F_PRESSURE_DROPOUT, "-", 0.0, 1.0, "pressure sensor reads NaN"),
    "force_stuck": (K.F_FORCE_STUCK, "-", 0.0, 1.0, "load cell reading frozen at its value"),
    "pressure_stuck": (K.F_PRESSURE_STUCK, "-", 0.0, 1.0, "pressure reading frozen"),
    "force_drift": (K.F_FORCE_DRIFT, "N/s", 50.0, 1.0, "load cell bias growing at this rate"),
    "pressure_drift": (K.F_PRESSURE_DRIFT, "psi/s", 2.0, PA_PER_PSI,
                       "pressure bias growing at this rate"),
    "stale": (K.F_STALE, "-", 0.0, 1.0, "no new sensor samples (readings keep their last value)"),
    "inlet_stuck_open": (K.F_INLET_OPEN, "-", 0.0, 1.0, "inlet valve fully open"),
    "inlet_stuck_closed": (K.F_INLET_CLOSED, "-", 0.0, 1.0, "inlet valve shut"),
    "outlets_stuck_open": (K.F_OUTLETS_OPEN, "-", 0.0, 1.0, "both outlet valves fully open"),
    "outlets_stuck_closed": (K.F_OUTLETS_CLOSED, "-", 0.0, 1.0, "both outlet valves shut"),
    "supply_loss": (K.F_SUPPLY_LOSS, "-", 0.0, 1.0, "supply pressure falls to atmospheric"),
    "leak": (K.F_LEAK, "Lohm", 3000.0, 1.0, "a leak from the bladder to atmosphere"),
    "power_loss": (K.F_POWER_LOSS, "-", 0.0, 1.0,
                   "valve power lost: every valve de-energised (normally closed: sealed)"),
}
SENSOR_FAULTS = {"force_dropout", "pressure_dropout", "force_stuck", "pressure_stuck",
                 "force_drift", "pressure_drift", "stale"}


@dataclass(frozen=True)
class Fault:
    """One injected fault.

    Attributes
    ----------
    kind : str
        A key of :data:`KINDS`.
    start_s : float
        Start [s].
    duration_s : float
        Duration [s]; inf lasts to the end of the run.
    value : float or None
        Size in the kind's unit (``pneuhaptic faults``); None takes the default.
    """

    kind: str
    start_s: float
    duration_s: float = math.inf
    value: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(f"fault kind {self.kind!r}: expected one of {sorted(KINDS)}")
        if not (math.isfinite(self.start_s) and self.start_s >= 0):
            raise ParameterError(f"fault {self.kind}: start {self.start_s!r} s must be >= 0")
        if not self.duration_s > 0:
            raise ParameterError(f"fault {self.kind}: duration {self.duration_s!r} s must be > 0")
        if self.value is not None and not math.isfinite(self.value):
            raise ParameterError(f"fault {self.kind}: value {self.value!r} must be finite")
        if self.kind == "leak" and self.value is not None and self.value <= 0:
            raise ParameterError(f"fault leak: {self.value!r} Lohm must be > 0")

    @property
    def end_s(self) -> float:
        """End [s] (inf for a permanent fault)."""
        return self.start_s + self.duration_s

    @property
    def si_value(self) -> float:
        """The value in SI for the kernel."""
        _, _, default, scale, _ = KINDS[self.kind]
        return (default if self.value is None else self.value) * scale

    @classmethod
    def parse(cls, text: str) -> Fault:
        """Parse ``KIND@START[:DURATION][=VALUE]``.

        Parameters
        ----------
        text : str
            The ``--fault`` value (times in s, the value in the kind's unit).

        Returns
        -------
        Fault
        """
        m = re.fullmatch(r"\s*([a-z_]+)@([0-9.eE+-]+)(?::([0-9.eE+-]+))?(?:=([0-9.eE+-]+))?\s*", text)
        if not m:
            raise ParameterError(f"--fault {text!r}: expected KIND@START[:DURATION][=VALUE], e.g. "
                                 "force_stuck@5:2 (times in s)")
        try:
            start = float(m.group(2))
            dur = float(m.group(3)) if m.group(3) else math.inf
            val = float(m.group(4)) if m.group(4) else None
        except ValueError:
            raise ParameterError(f"--fault {text!r}: times and value must be numbers") from None
        return cls(m.group(1), start, dur, val)

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {"kind": self.kind, "start_s": self.start_s,
                "end_s": None if math.isinf(self.end_s) else self.end_s,
                "value": self.value if self.value is not None else KINDS[self.kind][2],
                "unit": KINDS[self.kind][1]}


def pack_faults(faults: Sequence[Fault]) -> np.ndarray:
    """Fault rows for the setup array (layout ``FAULT``; memory NaN = unset).

    Parameters
    ----------
    faults : sequence of Fault

    Returns
    -------
    ndarray, shape (len(faults) * FAULT.size,)
    """
    rows = [FAULT.pack(kind=KINDS[f.kind][0], start_s=f.start_s, end_s=f.end_s,
                       value=f.si_value, memory=math.nan) for f in faults]
    return np.concatenate(rows) if rows else np.zeros(0)


def describe() -> str:
    """The ``pneuhaptic faults`` listing."""
    lines = [f"{'kind':<22} {'value unit':<10} {'default':>8}  description"]
    for name, (_, unit, default, _, desc) in KINDS.items():
        lines.append(f"{name:<22} {unit:<10} {default:>8g}  {desc}")
    lines.append("")
    lines.append("syntax: --fault KIND@START[:DURATION][=VALUE]  (times in s)")
    return "\n".join(lines)


DETECTED_BY = {
    "force_dropout": ST_INVALID, "pressure_dropout": ST_INVALID, "stale": ST_STALE,
    "force_stuck": ST_IMPLAUSIBLE, "pressure_stuck": ST_IMPLAUSIBLE,
    "force_drift": ST_IMPLAUSIBLE, "pressure_drift": ST_IMPLAUSIBLE,
    "outlets_stuck_closed": ST_OVERPRESSURE,
}


def events(time_s: np.ndarray, status: np.ndarray, faults: Sequence[Fault]) -> list[dict]:
    """Fault, detection, safe-state and recovery events with their times [s].

    Parameters
    ----------
    time_s : ndarray, shape (n_samples,)
        Sample times [s].
    status : ndarray, shape (n_samples,)
        The log's status channel (bit field of the ``ST_*`` flags).
    faults : sequence of Fault
        The injected faults.

    Returns
    -------
    list of dict
        One per fault: its description plus ``detected_s``, ``latency_s``,
        ``safe_state_s`` and ``recovered_s`` where they apply (None if never).
    """
    out = []
    st = status.astype(np.int64)
    for f in faults:
        ev = f.to_dict()
        bit = DETECTED_BY.get(f.kind)
        after = time_s >= f.start_s - 1e-9
        if bit is not None:
            hit = np.flatnonzero(after & ((st & bit) != 0))
            ev["detected_s"] = float(time_s[hit[0]]) if hit.size else None
            ev["latency_s"] = (ev["detected_s"] - f.start_s) if hit.size else None
            safe = np.flatnonzero(after & ((st & ST_SAFE) != 0))
            ev["safe_state_s"] = float(time_s[safe[0]]) if safe.size else None
            if math.isfinite(f.end_s) and hit.size:
                clear = np.flatnonzero((time_s >= f.end_s) & ((st & (bit | ST_SAFE)) == 0))
                ev["recovered_s"] = float(time_s[clear[0]]) if clear.size else None
        else:
            ev["detected_s"] = None
            ev["note"] = "not detected as such (see pneuhaptic.sim.faults)"
        out.append(ev)
    return out
