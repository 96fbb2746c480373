"""The shoe's configuration: zones (one bladder each), foot plate, gait, heel-strike pulse.

The defaults ship as package data (``shoe/shoe.toml``), read by
:func:`pneuhaptic.shoe.config_file.load_config` (a user's file: ``pneuhaptic shoe --shoe
FILE``). Sources of the numbers:
``docs/shoe.md``. Coordinates: x forward from the back of the heel, y lateral (a right
foot), both [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..physics.supply import SupplyParams


@dataclass(frozen=True)
class Zone:
    """One zone of the sole, carried by one bladder.

    Attributes
    ----------
    name : str
        Zone name (``heel_lateral``, ...).
    x_m, y_m : float
        Centre of the zone: forward from the heel, lateral [m].
    area_cm2 : float
        Contact area of the zone [cm^2]; the sole's stiffness scales with it.
    bladders : float
        Identical bladders in parallel under the zone, driven by one controller [-].
    """

    name: str
    x_m: float
    y_m: float
    area_cm2: float
    bladders: float = 1.0


@dataclass(frozen=True)
class Foot:
    """The rigid foot plate and the leg that holds it in swing.

    Attributes
    ----------
    mass_kg : float
        Foot plus shoe [kg].
    pitch_inertia_kg_m2, roll_inertia_kg_m2 : float
        Inertia about the centre of mass [kg m^2].
    centre_x_m, centre_y_m : float
        Centre of mass [m].
    length_m : float
        Foot length [m] (the centre of pressure moves along it).
    sole_stiffness_n_per_mm_cm2 : float
        Shoe-sole stiffness per contact area [N/mm per cm^2].
    tissue_damping_n_s_per_m_cm2 : float
        Plantar soft-tissue damping per contact area [N s/m per cm^2].
    swing_lift_mm : float
        Height above contact the leg holds the foot at in swing [mm].
    swing_stiffness_n_per_m, swing_damping_n_s_per_m : float
        The leg's vertical hold in swing [N/m], [N s/m].
    swing_rot_stiffness_n_m_per_rad, swing_rot_damping_n_m_s_per_rad : float
        The ankle's hold of pitch and roll in swing [N m/rad], [N m s/rad].
    stance_rot_damping_n_m_s_per_rad : float
        The ankle's rotational damping in stance [N m s/rad].
    bladder_stop_mm : float
        Compression at which the sole meets the bladders' base (the end stop) [mm].
    stop_stiffness_n_per_m : float
        Stiffness of that end stop [N/m].
    """

    mass_kg: float
    pitch_inertia_kg_m2: float
    roll_inertia_kg_m2: float
    centre_x_m: float
    centre_y_m: float
    length_m: float
    sole_stiffness_n_per_mm_cm2: float
    tissue_damping_n_s_per_m_cm2: float
    swing_lift_mm: float
    swing_stiffness_n_per_m: float
    swing_damping_n_s_per_m: float
    swing_rot_stiffness_n_m_per_rad: float
    swing_rot_damping_n_m_s_per_rad: float
    stance_rot_damping_n_m_s_per_rad: float
    bladder_stop_mm: float
    stop_stiffness_n_per_m: float


@dataclass(frozen=True)
class Gait:
    """Normal walking: one foot's vertical GRF as a sine series over its stance.

    Attributes
    ----------
    body_weight_n : float
        Body weight [N].
    cadence_steps_per_min : float
        Steps per minute (two steps per stride) [1/min].
    stance_fraction : float
        Stance duration as a fraction of the stride [-].
    sine_coefficients : tuple of float
        ``a_k`` of ``F(s) = BW sum_k a_k sin(k pi s)``, ``s`` the stance phase [body weights].
    hst_amplitude_bw : float
        Peak of the heel-strike transient [body weights].
    hst_peak_s : float
        Time of its peak after contact [s] (its raised-cosine pulse lasts twice that).
    cop_start_frac, cop_end_frac : float
        Centre of pressure at contact and toe-off, as fractions of the foot length [-].
    cop_start_y_m, cop_end_y_m : float
        Its lateral position at contact and toe-off [m].
    """

    body_weight_n: float
    cadence_steps_per_min: float
    stance_fraction: float
    sine_coefficients: tuple[float, ...]
    hst_amplitude_bw: float
    hst_peak_s: float
    cop_start_frac: float
    cop_end_frac: float
    cop_start_y_m: float
    cop_end_y_m: float

    @property
    def step_period_s(self) -> float:
        """Step period, half a stride [s]."""
        return 60.0 / self.cadence_steps_per_min

    @property
    def stance_s(self) -> float:
        """Stance duration of one foot [s]."""
        return self.stance_fraction * 2.0 * self.step_period_s


@dataclass(frozen=True)
class Pulse:
    """The open-loop heel-strike pulse added to the inlet command at contact.

    Attributes
    ----------
    duty : float
        Inlet duty added [0-1]; 0 turns the pulse off.
    duration_s : float
        Pulse length [s] (shorter than a PWM period: it bypasses the PWM latch).
    contact_mm : float
        Measured compression that counts as contact [mm].
    rearm_mm : float
        Below this measured compression the zone is off the ground [mm].
    zones : tuple of str
        Zones that get the pulse.
    """

    duty: float
    duration_s: float
    contact_mm: float
    rearm_mm: float
    zones: tuple[str, ...]


@dataclass(frozen=True)
class Protection:
    """What holds each bladder of the shoe at the hard limit under the walker (the
    ``[protection]`` table; :mod:`pneuhaptic.sim.protection`).

    Every bladder of the shoe has its own relief valve, sized for the walker's fastest
    zone compression with its outlets stuck closed: the bench bladder's (180 Lohm, 40 SLPM
    at 12 psig, 128 mm/s) cannot hold the heel strikes of normal walking (up to 616 mm/s at
    contact on the default walker, ``docs/safety.md``).

    Attributes
    ----------
    compression_rate_mm_s : float
        Least zone compression rate the gate checks [mm/s]. The rate checked per zone is
        the larger of this and ``rate_margin`` times the zone's fastest compression on a
        probe walk of this walker (:func:`pneuhaptic.shoe.run.walker_rates_mm_s`: its body
        weight, cadence and gait, before the run); a walk that compresses faster than the
        rate checked warns after the run.
    relief_lohm : float
        Each bladder's relief valve fully open [Lohm] (cracking and accumulation: the
        twin's); a twin whose relief valve passes more keeps its own.
    rate_margin : float
        Factor on the probe walk's rates (a person's strides vary about the model gait's).
    """

    compression_rate_mm_s: float = 750.0
    relief_lohm: float = 25.0
    rate_margin: float = 1.25


@dataclass(frozen=True)
class ShoeConfig:
    """Zones, foot, gait and pulse.

    Attributes
    ----------
    zones : tuple of Zone
    foot : Foot
    gait : Gait
    pulse : Pulse
    supply : pneuhaptic.physics.supply.SupplyParams
        The shoe's shared supply (regulator droop and line drop).
    protection : Protection
        Each bladder's relief valve and the compression rate it must hold.
    """

    zones: tuple[Zone, ...]
    foot: Foot
    gait: Gait
    pulse: Pulse
    supply: SupplyParams
    protection: Protection = Protection()

    @property
    def names(self) -> list[str]:
        """Zone names, in bladder order."""
        return [z.name for z in self.zones]

    def xy(self) -> np.ndarray:
        """Zone centres relative to the centre of mass, shape (n_zones, 2) [m]."""
        f = self.foot
        return np.array([[z.x_m - f.centre_x_m, z.y_m - f.centre_y_m] for z in self.zones])

    def bladders(self) -> np.ndarray:
        """Bladders in parallel per zone, shape (n_zones,) [-]."""
        return np.array([z.bladders for z in self.zones])

    def areas_cm2(self) -> np.ndarray:
        """Contact areas, shape (n_zones,) [cm^2]."""
        return np.array([z.area_cm2 for z in self.zones])

    def replace_gait(self, **kw: Any) -> ShoeConfig:
        """The same shoe with gait fields replaced (e.g. ``cadence_steps_per_min``)."""
        import dataclasses

        return dataclasses.replace(self, gait=from_table(Gait, {**dataclasses.asdict(self.gait), **kw},
                                                     "gait", "keywords"))


def from_table(cls: Any, table: dict, section: str, where: str) -> Any:
    """One section of a shoe's TOML file as the dataclass ``cls``, its fields checked.

    Parameters
    ----------
    cls : type
        The section's dataclass (:class:`Zone`, :class:`Foot`, :class:`Gait`, ...).
    table : dict
        The section's table.
    section : str
        The section's name, for messages.
    where : str
        The file, for messages.

    Returns
    -------
    object
        The ``cls`` instance.

    Raises
    ------
    ParameterError
        Unknown or missing fields, or a value that is not a finite number.
    """
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(table) - set(names))
    missing = [n for n in names if n not in table and n != "bladders"]
    if unknown or missing:
        raise ParameterError(f"{where}: [{section}] expected fields {names}; "
                             f"unknown {unknown}, missing {missing}")
    out: dict[str, Any] = {}
    for n in names:
        if n not in table:
            continue
        v = table[n]
        if n in ("name",):
            out[n] = str(v)
        elif n in ("zones",):
            out[n] = tuple(str(x) for x in v)
        elif n == "sine_coefficients":
            out[n] = tuple(float(x) for x in v)
        else:
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"{where}: [{section}] {n} = {v!r}: expected a finite number")
            out[n] = float(v)
    return cls(**out)
