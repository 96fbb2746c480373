"""The sweep file (``design sweep SPEC.toml``) and the designs it expands to.

.. code-block:: toml

    [sweep]
    sampling = "grid"        # "grid": every combination; "lhs": Latin hypercube
    samples = 200            # lhs only: number of designs
    seed = 0                 # lhs sample seed and the twin's sensor noise seed
    protocol = "short"       # "short" or "full" (pneuhaptic.studies.evaluate.PROTOCOLS)
    task_designs = 200       # designs per Dask task

    [tracking]               # the Table 1 subset run for every design
    curves = ["C1"]
    rates_mm_s = [20]
    cycles = 1
    hold_s = 0.5
    controller = "smc"       # smc (default), smc-paper, pd, cascade: tuned per design

    [levers]                 # names: pneuhaptic.studies.levers.LEVERS
    supply_psig = [10, 20, 30]                 # a list: these values
    pwm_hz = {min = 40, max = 120, num = 3}    # grid: num values; lhs: a range
    outlet_lohm = {min = 200, max = 570, log = true}

A grid takes every combination of the lists (a range needs ``num``); a Latin hypercube
(``scipy.stats.qmc.LatinHypercube``) draws ``samples`` points, a range uniformly (or in
log when ``log = true``), a list as equally likely choices. Integer levers are rounded.
Levers not named keep the starting design's values, and the starting design itself is
always the first design (``n_changes = 0``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from .. import __version__
from ..errors import ParameterError
from ..workflows.controllers import CONTROLLERS
from .evaluate import PROTOCOLS, Tracking
from .levers import LEVERS, check_lever, lever_values

RESULT_SCHEMA = 4
"""Version of what a design's row holds; part of every design id, so rows recorded by an
older evaluation are never mixed into a newer sweep."""
_SWEEP_KEYS = {"sampling", "samples", "seed", "protocol", "task_designs"}
_TRACK_KEYS = {"curves", "rates_mm_s", "cycles", "hold_s", "controller"}


@dataclass(frozen=True)
class LeverRange:
    """The values a lever takes in a sweep.

    Attributes
    ----------
    name : str
        Lever name (:data:`~pneuhaptic.studies.levers.LEVERS`).
    values : tuple of float
        Explicit values (a list in the spec); empty for a range.
    lo, hi : float
        Range ends in the lever's unit (a ``{min, max}`` table).
    num : int
        Grid points over the range (0: unset).
    log : bool
        Space or sample the range logarithmically.
    """

    name: str
    values: tuple[float, ...] = ()
    lo: float = math.nan
    hi: float = math.nan
    num: int = 0
    log: bool = False

    def grid(self) -> list[float]:
        """The grid values [lever unit]."""
        if self.values:
            return list(self.values)
        if self.num < 1:
            raise ParameterError(
                f"[levers] {self.name}: a grid needs a list of values or num = N in its range")
        space = np.geomspace if self.log else np.linspace
        return [float(v) for v in space(self.lo, self.hi, self.num)]

    def sample(self, u: np.ndarray) -> np.ndarray:
        """Map uniform samples in [0, 1) to this lever's values [lever unit].

        Parameters
        ----------
        u : numpy.ndarray
            Uniform samples in [0, 1).
        """
        if self.values:
            idx = np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)
            return np.asarray(self.values)[idx]
        if self.log:
            return np.exp(np.log(self.lo) + u * (np.log(self.hi) - np.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file.

    Attributes
    ----------
    levers : tuple of LeverRange
        The levers swept.
    sampling : str
        ``"grid"`` or ``"lhs"``.
    samples : int
        Latin-hypercube designs.
    seed : int
        Sampling and sensor noise seed.
    protocol : str
        Procedure lengths (:data:`~pneuhaptic.studies.evaluate.PROTOCOLS`).
    task_designs : int
        Designs per Dask task.
    tracking : Tracking
        The Table 1 subset.
    source : str
        The file (for messages).
    """

    levers: tuple[LeverRange, ...]
    sampling: str = "grid"
    samples: int = 0
    seed: int = 0
    protocol: str = "short"
    task_designs: int = 200
    tracking: Tracking = field(default_factory=Tracking)
    source: str = "spec"

    def designs(self, start: dict[str, float]) -> list[dict[str, float]]:
        """Every design's lever values, the starting design first, duplicates removed.

        Parameters
        ----------
        start : dict
            The starting design's lever values (:func:`~pneuhaptic.studies.levers.lever_values`).

        Returns
        -------
        list of dict
            Lever name -> value for every lever of :data:`~pneuhaptic.studies.levers.LEVERS`.
        """
        rows: list[dict[str, float]] = []
        names = [lv.name for lv in self.levers]
        if self.sampling == "grid":
            for combo in itertools.product(*(lv.grid() for lv in self.levers)):
                rows.append(dict(zip(names, combo, strict=True)))
        else:
            u = qmc.LatinHypercube(d=len(self.levers), seed=self.seed).random(self.samples)
            cols = [lv.sample(u[:, i]) for i, lv in enumerate(self.levers)]
            rows = [{n: float(c[j]) for n, c in zip(names, cols, strict=True)}
                    for j in range(self.samples)]
        out, seen = [], set()
        for r in [{}, *rows]:
            full = {**start, **{k: (round(v) if LEVERS[k].integer else float(v)) for k, v in r.items()}}
            key = design_key(full)
            if key not in seen:
                seen.add(key)
                out.append(full)
        return out

    def settings(self) -> dict[str, Any]:
        """What every design's result depends on besides its levers (for its id)."""
        t = self.tracking
        return {"schema": RESULT_SCHEMA, "software": __version__,
                "protocol": dataclasses.asdict(PROTOCOLS[self.protocol]),
                "seed": self.seed, "curves": list(t.curves),
                "rates_mm_s": list(t.rates_mm_s), "cycles": t.cycles, "hold_s": t.hold_s,
                "law": t.law}


def design_key(values: dict[str, float]) -> str:
    """A canonical text of a design's lever values (12 significant digits).

    Parameters
    ----------
    values : dict
        Lever name -> value.
    """
    return json.dumps({k: float(f"{values[k]:.12g}") for k in sorted(values)})


def design_id(values: dict[str, float], settings: dict[str, Any], base_hash: str) -> str:
    """Stable id of one design's result: its levers, the sweep settings and the start.

    Parameters
    ----------
    values : dict
        Lever values.
    settings : dict
        :meth:`SweepSpec.settings`.
    base_hash : str
        Hash of the starting twin parameters.

    Returns
    -------
    str
        16 hex digits.
    """
    text = design_key(values) + json.dumps(settings, sort_keys=True) + base_hash
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _number(v: Any, where: str, *, integer: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(f"{where}={v!r}: expected a finite number")
    if integer and not float(v).is_integer():
        raise ParameterError(f"{where}={v!r}: expected a whole number")
    return float(v)


def _lever(name: str, value: Any, source: str, sampling: str) -> LeverRange:
    lv = check_lever(name, f"{source}: [levers]")
    where = f"{source}: [levers] {name}"
    if isinstance(value, list):
        if not value:
            raise ParameterError(f"{where}: expected at least one value, found []")
        return LeverRange(name, tuple(_number(v, where, integer=lv.integer) for v in value))
    if not isinstance(value, dict):
        raise ParameterError(f"{where}={value!r}: expected a list of values or a table "
                             "{min = ..., max = ...}")
    unknown = sorted(set(value) - {"min", "max", "num", "log"})
    if unknown or "min" not in value or "max" not in value:
        raise ParameterError(f"{where}: expected keys min, max (and num, log), found {sorted(value)}")
    lo, hi = _number(value["min"], f"{where}.min"), _number(value["max"], f"{where}.max")
    if not lo < hi:
        raise ParameterError(f"{where}: expected min < max, found {lo} and {hi}")
    log = bool(value.get("log", False))
    if log and lo <= 0:
        raise ParameterError(f"{where}: a log range needs min > 0, found {lo}")
    num = int(_number(value.get("num", 0), f"{where}.num", integer=True))
    if sampling == "grid" and num < 1:
        raise ParameterError(f"{where}: a grid range needs num = N (>= 1) or a list of values")
    return LeverRange(name, (), lo, hi, num, log)


def parse_spec(data: dict[str, Any], source: str = "spec") -> SweepSpec:
    """Build a :class:`SweepSpec` from the parsed TOML tables.

    Parameters
    ----------
    data : dict
        ``{"sweep": {...}, "tracking": {...}, "levers": {...}}``.
    source : str
        File name for messages.

    Returns
    -------
    SweepSpec

    Raises
    ------
    pneuhaptic.errors.ParameterError
        Unknown tables or keys, bad values; the message names the file and key.
    """
    unknown = sorted(set(data) - {"sweep", "tracking", "levers"})
    if unknown:
        raise ParameterError(f"{source}: unknown table(s) {unknown}; expected [sweep], [tracking], [levers]")
    sw, tr, lev = data.get("sweep", {}), data.get("tracking", {}), data.get("levers", {})
    for name, table, keys in (("sweep", sw, _SWEEP_KEYS), ("tracking", tr, _TRACK_KEYS)):
        if not isinstance(table, dict):
            raise ParameterError(f"{source}: [{name}]: expected a table")
        bad = sorted(set(table) - keys)
        if bad:
            raise ParameterError(f"{source}: [{name}]: unknown key(s) {bad}; expected some of {sorted(keys)}")
    if not isinstance(lev, dict) or not lev:
        raise ParameterError(f"{source}: [levers]: expected at least one lever, e.g. pwm_hz = [40, 80]; "
                             f"levers: {sorted(LEVERS)}")
    sampling = sw.get("sampling", "grid")
    if sampling not in ("grid", "lhs"):
        raise ParameterError(f"{source}: [sweep] sampling={sampling!r}: expected 'grid' or 'lhs'")
    samples = int(_number(sw.get("samples", 0), f"{source}: [sweep] samples", integer=True))
    if sampling == "lhs" and samples < 1:
        raise ParameterError(f"{source}: [sweep] samples={samples}: a Latin hypercube needs samples >= 1")
    protocol = sw.get("protocol", "short")
    if protocol not in PROTOCOLS:
        raise ParameterError(f"{source}: [sweep] protocol={protocol!r}: expected one of {sorted(PROTOCOLS)}")
    task = int(_number(sw.get("task_designs", 200), f"{source}: [sweep] task_designs", integer=True))
    if task < 1:
        raise ParameterError(f"{source}: [sweep] task_designs={task}: expected >= 1")
    curves = tr.get("curves", ["C1"])
    rates = tr.get("rates_mm_s", [20.0])
    if not isinstance(curves, list) or not curves or not all(isinstance(c, str) for c in curves):
        raise ParameterError(f"{source}: [tracking] curves={curves!r}: expected a list of curve names")
    if not isinstance(rates, list) or not rates:
        raise ParameterError(f"{source}: [tracking] rates_mm_s={rates!r}: expected a list of rates")
    rate_v = tuple(_number(r, f"{source}: [tracking] rates_mm_s") for r in rates)
    if any(not 0 < r <= 200 for r in rate_v):
        raise ParameterError(f"{source}: [tracking] rates_mm_s={rates!r}: expected rates in 0-200 mm/s")
    cycles = int(_number(tr.get("cycles", 1), f"{source}: [tracking] cycles", integer=True))
    hold = _number(tr.get("hold_s", 0.5), f"{source}: [tracking] hold_s")
    if cycles < 1 or hold < 0:
        raise ParameterError(f"{source}: [tracking]: expected cycles >= 1 and hold_s >= 0")
    law = tr.get("controller", "smc")
    if law not in CONTROLLERS:
        raise ParameterError(f"{source}: [tracking] controller={law!r}: expected one of {list(CONTROLLERS)}")
    levers = tuple(_lever(k, v, source, sampling) for k, v in lev.items())
    return SweepSpec(levers, sampling, samples, int(_number(sw.get("seed", 0), f"{source}: [sweep] seed",
                                                            integer=True)),
                     protocol, task, Tracking(tuple(curves), rate_v, cycles, hold, law), source)


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep file.

    Parameters
    ----------
    path : str or Path
        TOML file.

    Returns
    -------
    SweepSpec
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read the sweep file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p}: not valid TOML: {exc}") from None
    return parse_spec(data, str(p))


__all__ = ["LeverRange", "SweepSpec", "design_id", "design_key", "lever_values", "load_spec",
           "parse_spec"]
