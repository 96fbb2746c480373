"""Fault injection in the twin: sensor, valve, supply and bladder faults with start and duration.

Syntax on the command line: ``KIND@START[:DURATION][=VALUE]`` with times in seconds and the
value in the unit the kind lists (``pneuhaptic faults``), e.g. ``force_stuck@5:2`` or
``leak@3=2000``. Without a duration the fault lasts to the end of the run.

What the force controller detects, by which check and how fast, is tabulated in
:mod:`pneuhaptic.control.detection` (:data:`~pneuhaptic.control.detection.DETECTION_TIMES`,
measured by ``tests/test_detection.py``); :func:`events` reports, per injected fault, its
true onset, the first detection and by which check, the safe state, a latch and the
recovery. Ordinary operation (the overpressure vent, the inflow limit) is not a detection.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..control.detection import DETECTION_TIMES
from ..control.signals import (
    ST_IMPLAUSIBLE,
    ST_INVALID,
    ST_LATCHED,
    ST_MASS_BALANCE,
    ST_SAFE,
    ST_STALE,
    STATUS_BITS,
)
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
    "relief_stuck_closed": (K.F_RELIEF_CLOSED, "-", 0.0, 1.0,
                            "relief valve stuck shut: passes nothing (latent until needed)"),
    "relief_reduced": (K.F_RELIEF_REDUCED, "fraction", 0.25, 1.0,
                       "relief valve clogged: passes this fraction (0-1) of its rated flow"),
}
RELIEF_FAULTS = {"relief_stuck_closed", "relief_reduced"}
"""Faults of the relief valve itself (the protection gate counts them,
:func:`pneuhaptic.sim.protection.assess`)."""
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
        if self.kind == "relief_reduced" and self.value is not None and not 0 <= self.value < 1:
            raise ParameterError(f"fault relief_reduced: {self.value!r} is the fraction of the "
                                 "rated flow the relief valve still passes: expected 0 <= value < 1")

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


FAULT_BITS = ST_INVALID | ST_STALE | ST_IMPLAUSIBLE | ST_MASS_BALANCE
"""Status bits that report a detected fault (the overpressure vent and the inflow limit are
ordinary operation, not detections)."""

DETECTED_BY = {
    "force_dropout": ST_INVALID, "pressure_dropout": ST_INVALID, "stale": ST_STALE,
    "force_stuck": ST_IMPLAUSIBLE, "pressure_stuck": ST_IMPLAUSIBLE,
    "force_drift": ST_IMPLAUSIBLE, "pressure_drift": ST_MASS_BALANCE | ST_IMPLAUSIBLE,
    "inlet_stuck_open": ST_MASS_BALANCE, "inlet_stuck_closed": ST_MASS_BALANCE,
    "outlets_stuck_open": ST_MASS_BALANCE, "outlets_stuck_closed": ST_MASS_BALANCE,
    "supply_loss": ST_MASS_BALANCE, "leak": ST_MASS_BALANCE, "power_loss": ST_MASS_BALANCE,
    "relief_stuck_closed": 0, "relief_reduced": 0,
}
"""The check expected to detect each kind (``expected`` in :func:`events`)."""


def events(time_s: np.ndarray, status: np.ndarray, faults: Sequence[Fault]) -> list[dict]:
    """Fault, detection, safe-state, latch and recovery events with their times [s].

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
        One per fault: its description plus ``onset_s`` (the true onset), ``detected_s``,
        ``latency_s``, ``detected_by`` (status names), ``expected`` (the check of
        :data:`DETECTED_BY` fired), ``safe_state_s``, ``latched_s`` and ``recovered_s``
        where they apply (None if never), and a ``note`` from
        :data:`~pneuhaptic.control.detection.DETECTION_TIMES` when it was not detected.
    """
    out = []
    st = status.astype(np.int64)
    # a detection is a fault bit that rises: a bit already set when a fault starts (an
    # earlier fault's detection) is not credited to it
    flags = st & FAULT_BITS
    rising = flags & ~np.concatenate([np.zeros(1, dtype=np.int64), flags[:-1]])
    for f in faults:
        ev = f.to_dict()
        ev["onset_s"] = f.start_s
        after = time_s >= f.start_s - 1e-9
        hit = np.flatnonzero(after & (rising != 0))
        ev["detected_s"] = float(time_s[hit[0]]) if hit.size else None
        ev["latency_s"] = (ev["detected_s"] - f.start_s) if hit.size else None
        first = int(rising[hit[0]]) if hit.size else 0
        ev["detected_by"] = [n for n, b in STATUS_BITS.items() if first & b]
        ev["expected"] = bool(first & DETECTED_BY.get(f.kind, 0))
        safe = np.flatnonzero(after & ((st & ST_SAFE) != 0))
        ev["safe_state_s"] = float(time_s[safe[0]]) if safe.size else None
        latch = np.flatnonzero(after & ((st & ST_LATCHED) != 0))
        ev["latched_s"] = float(time_s[latch[0]]) if latch.size else None
        if math.isfinite(f.end_s) and hit.size:
            clear = np.flatnonzero((time_s >= f.end_s) & ((st & (FAULT_BITS | ST_SAFE)) == 0))
            ev["recovered_s"] = float(time_s[clear[0]]) if clear.size else None
        if not hit.size:
            ev["note"] = DETECTION_TIMES[f.kind][1] if f.kind in DETECTION_TIMES else \
                "not detected (see pneuhaptic.control.detection)"
            held = int(flags[np.flatnonzero(after)[0]]) if after.any() else 0
            if held:
                ev["note"] += ("; the status already flagged " + ", ".join(
                    n for n, b in STATUS_BITS.items() if held & b) + " when it started (an "
                    "earlier detection), so no detection is credited to this fault")
        out.append(ev)
    return out
