"""Reading a shoe's TOML file into a :class:`~pneuhaptic.shoe.config.ShoeConfig`, checked.

The defaults ship as package data (``shoe/shoe.toml``); a user's TOML file of the same form
replaces them (``pneuhaptic shoe --shoe FILE``). Unknown tables or fields, non-finite
numbers and shoes that make no sense (fewer than 3 zones, a body weight outside 20-2000 N,
...) are refused with one line naming the file and the field.
"""

from __future__ import annotations

import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path

from ..errors import ParameterError
from ..physics.supply import SupplyParams
from .config import Foot, Gait, Protection, Pulse, ShoeConfig, Zone, from_table


def _check(cfg: ShoeConfig, where: str) -> None:
    names = cfg.names
    if len(names) < 3 or len(set(names)) != len(names):
        raise ParameterError(f"{where}: expected at least 3 zones with distinct names, found {names}")
    for z in cfg.zones:
        if not z.area_cm2 > 0:
            raise ParameterError(f"{where}: zone {z.name!r} area_cm2 = {z.area_cm2}: expected > 0")
        if not (z.bladders >= 1 and float(z.bladders).is_integer()):
            raise ParameterError(f"{where}: zone {z.name!r} bladders = {z.bladders}: expected a "
                                 "whole number >= 1")
    f, g, p = cfg.foot, cfg.gait, cfg.pulse
    for n in ("mass_kg", "pitch_inertia_kg_m2", "roll_inertia_kg_m2", "length_m",
              "sole_stiffness_n_per_mm_cm2"):
        if not getattr(f, n) > 0:
            raise ParameterError(f"{where}: [foot] {n} = {getattr(f, n)}: expected > 0")
    if not 20.0 <= g.body_weight_n <= 2000.0:
        raise ParameterError(f"{where}: [gait] body_weight_n = {g.body_weight_n}: expected 20-2000 N")
    if not 40.0 <= g.cadence_steps_per_min <= 160.0:
        raise ParameterError(f"{where}: [gait] cadence_steps_per_min = {g.cadence_steps_per_min}: "
                             "expected 40-160 steps/min (walking)")
    if not 0.5 < g.stance_fraction < 0.8:
        raise ParameterError(f"{where}: [gait] stance_fraction = {g.stance_fraction}: expected "
                             "0.5-0.8 of the stride (walking has a double support)")
    if not 1 <= len(g.sine_coefficients) <= 12:
        raise ParameterError(f"{where}: [gait] sine_coefficients: expected 1-12 values")
    bad = sorted(set(p.zones) - set(names))
    if bad:
        raise ParameterError(f"{where}: [pulse] zones {bad} are not zones of the shoe {names}")
    pr = cfg.protection
    if not (pr.compression_rate_mm_s > 0 and pr.relief_lohm > 0 and 1 <= pr.rate_margin <= 10):
        raise ParameterError(f"{where}: [protection] compression_rate_mm_s = "
                             f"{pr.compression_rate_mm_s}, relief_lohm = {pr.relief_lohm} and "
                             f"rate_margin = {pr.rate_margin}: expected > 0, > 0 and 1-10")
    if not 0.0 <= p.duty <= 1.0 or not p.duration_s > 0:
        raise ParameterError(f"{where}: [pulse] duty {p.duty} must be 0-1 and duration_s > 0")


def supply_from_table(table: dict, where: str = "shoe") -> SupplyParams:
    """A :class:`~pneuhaptic.physics.supply.SupplyParams` from a ``[supply]`` table.

    Parameters
    ----------
    table : dict
        ``regulator_droop_pa_s_per_kg`` [Pa s/kg], ``line_linear_pa_s_per_kg`` [Pa s/kg],
        ``line_quadratic_pa_s2_per_kg2`` [Pa s^2/kg^2]; missing ones are 0.
    where : str
        File named in errors.

    Returns
    -------
    SupplyParams
    """
    names = [f.name for f in fields(SupplyParams)]
    bad = sorted(set(table) - set(names))
    if bad:
        raise ParameterError(f"{where}: [supply] unknown fields {bad}; expected {names}")
    try:
        return SupplyParams(**{k: float(v) for k, v in table.items()})
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{where}: [supply] {exc}") from None


def load_config(path: str | Path | None = None) -> ShoeConfig:
    """Read a shoe configuration (default: the shipped ``shoe/shoe.toml``).

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A TOML file with ``[foot]``, ``[gait]``, ``[pulse]`` and ``[[zone]]`` tables.

    Returns
    -------
    ShoeConfig

    Raises
    ------
    ParameterError
        A missing file or table, an unknown or missing field, a value out of range.
    """
    if path is None:
        text = (resources.files("pneuhaptic.shoe") / "shoe.toml").read_text()
        where = "shoe.toml (shipped)"
    else:
        p = Path(path)
        if not p.exists():
            raise ParameterError(f"{p}: shoe configuration not found")
        text, where = p.read_text(), str(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where}: not valid TOML ({exc})") from None
    for key in ("foot", "gait", "pulse", "zone"):
        if key not in data:
            raise ParameterError(f"{where}: missing [{key}] table")
    zones = tuple(from_table(Zone, z, "zone", where) for z in data["zone"])
    cfg = ShoeConfig(zones, from_table(Foot, data["foot"], "foot", where),
                     from_table(Gait, data["gait"], "gait", where),
                     from_table(Pulse, data["pulse"], "pulse", where),
                     supply_from_table(data.get("supply", {}), where),
                     from_table(Protection, data["protection"], "protection", where)
                     if "protection" in data else Protection())
    _check(cfg, where)
    return cfg


__all__ = ["Foot", "Gait", "Protection", "Pulse", "ShoeConfig", "Zone", "load_config", "supply_from_table"]
