"""One walk of the shoe: build the bladders' twins and controllers, run the lockstep loop.

Long module: the walk and its protection gate (the probe walk that measures the walker's
zone compression rates, and the per-zone check) share the walk's setup.

Variants (:data:`VARIANTS`): ``shoe`` (force estimated from pressure and compression,
heel pulse), ``no_pulse`` (the same without the pulse), ``load_cell`` (the idealised shoe:
controllers read a load cell, with the pulse) and ``reference`` (the same foot on the real
terrain: the zone curves themselves, no bladders).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from ..control.smc import ForceController, paper_gains
from ..errors import ParameterError, PneuhapticWarning
from ..models.controller import ControllerModels
from ..physics.supply import SupplyParams
from ..sim.backend import BenchSetup, bench_actuator
from ..sim.integrator import initial_state
from ..sim.layouts import CHANNELS, LOG, PLANT, pack_plant
from ..sim.params import TwinParams
from ..sim.protection import Protection, check_protection
from ..sim.result import NumericalFailure, numerical_failure
from ..sim.sensors import seed_rng
from ..sim.tick import NO_FAILURE
from ..sim.valves import initial_valves
from ..terrain.curves import TerrainCurve
from ..units import PA_PER_PSI
from .config import ShoeConfig
from .gait import WalkingLoad, walking_load
from .kernel import pack_shoe_params, pack_shoe_state
from .lockstep import FL, FOOT, FOOT_LOG, FOOT_STATE, SUPPLY, run_lockstep
from .terrain import Z_GRID_MM, ZoneTerrain

Variant = Literal["shoe", "no_pulse", "load_cell", "reference"]
VARIANTS: tuple[str, ...] = ("shoe", "no_pulse", "load_cell", "reference")
GAINS_CURVE, GAINS_RATE_MM_S = "C1", 20.0
"""The paper's gains used for every zone: those of C1 at 20 mm/s (its fastest rate)."""


@dataclass
class ShoeRun:
    """One walk.

    Attributes
    ----------
    variant : str
        One of :data:`VARIANTS`.
    names : list of str
        Zone names, in bladder order.
    load : WalkingLoad
        The gait load (time base, stance flags, contacts).
    zone_z_m, zone_f_n : ndarray, shape (n_ticks, n_zones)
        True compression [m] and force on the foot [N] per zone.
    pitch_rad, roll_rad, sink_m : ndarray, shape (n_ticks,)
        Foot pitch (toe up +), roll (lateral up +) [rad] and sink of its centre [m].
    supply_pa : ndarray, shape (n_ticks,)
        Supply line pressure [Pa abs] (NaN for the reference).
    logs : dict of str to pandas.DataFrame
        Per-bladder twin log (the channels of ``sim.layouts.CHANNELS``); empty for the
        reference.
    """

    variant: str
    names: list[str]
    load: WalkingLoad
    zone_z_m: np.ndarray
    zone_f_n: np.ndarray
    pitch_rad: np.ndarray
    roll_rad: np.ndarray
    sink_m: np.ndarray
    supply_pa: np.ndarray
    logs: dict[str, pd.DataFrame]


def shoe_supply(cfg_supply: SupplyParams, params: TwinParams) -> SupplyParams:
    """The shared supply: the twin's ``[supply]`` if it has a non-ideal one, else the shoe's.

    Parameters
    ----------
    cfg_supply : SupplyParams
        The shoe configuration's supply.
    params : TwinParams
        The twin.

    Returns
    -------
    SupplyParams
    """
    twin = getattr(params, "supply", None)
    if isinstance(twin, SupplyParams) and not twin.ideal:
        return twin
    return cfg_supply


def shoe_twin(cfg: ShoeConfig, params: TwinParams) -> TwinParams:
    """Every bladder's twin in the shoe: ``params`` with the shoe's own relief valve
    (``[protection] relief_lohm``; a twin whose relief valve passes more keeps its own).

    Parameters
    ----------
    cfg : ShoeConfig
    params : TwinParams

    Returns
    -------
    TwinParams
    """
    r = params.relief_valve
    if r.lohm <= cfg.protection.relief_lohm:
        return params
    return params.replace(relief_valve=dataclasses.replace(r, lohm=cfg.protection.relief_lohm))


def check_shoe(cfg: ShoeConfig, params: TwinParams, hard_limit_psig: float = 12.0) -> Protection:
    """The protection gate for the shoe's bladders (:func:`shoe_twin`) at the walker's
    fastest zone compression (``[protection] compression_rate_mm_s``), down to the bladders'
    end stop.

    Parameters
    ----------
    cfg : ShoeConfig
    params : TwinParams
        The twin as given (before :func:`shoe_twin`).
    hard_limit_psig : float
        [psi gauge].

    Returns
    -------
    Protection

    Raises
    ------
    ParameterError
        One line: required vs available flow, the rate, the pressures.
    """
    try:
        return check_protection(shoe_twin(cfg, params), hard_limit_psig=hard_limit_psig,
                                rate_mm_s=cfg.protection.compression_rate_mm_s,
                                z_max_mm=cfg.foot.bladder_stop_mm)
    except ParameterError as exc:
        raise ParameterError(f"shoe [protection]: {exc}") from None


def _zone_rates_mm_s(zone_z_m: np.ndarray, dt: float) -> np.ndarray:
    """Each zone's fastest compression in contact [mm/s], shape (n_zones,)."""
    if zone_z_m.shape[0] < 2:
        return np.zeros(zone_z_m.shape[1])
    rate = np.diff(zone_z_m, axis=0) / dt * 1e3
    rate[0.5 * (zone_z_m[1:] + zone_z_m[:-1]) <= 0.0] = 0.0
    return np.maximum(rate.max(axis=0), 0.0)


def _check_walk_rate(cfg: ShoeConfig, zone_z_m: np.ndarray, dt: float,
                     checked_mm_s: float) -> None:
    """Warn when the walk compressed a zone faster than the gate held (in contact)."""
    top = float(_zone_rates_mm_s(zone_z_m, dt).max(initial=0.0))
    if top > checked_mm_s:
        warnings.warn(f"the walk compressed a zone at {top:.4g} mm/s, faster than the "
                      f"{checked_mm_s:g} mm/s the protection gate checked ([protection] "
                      "compression_rate_mm_s, rate_margin): raise them and size the relief "
                      "valve for it", PneuhapticWarning, stacklevel=3)


def walker_rates_mm_s(cfg: ShoeConfig, terrain: ZoneTerrain, params: TwinParams,
                      models: ControllerModels, variant: str = "shoe", *, n_steps: int = 10,
                      seed: int = 0, load: WalkingLoad | None = None) -> dict[str, float]:
    """Each zone's fastest compression under this walker [mm/s], from a probe walk.

    The walker (``cfg.gait``: body weight, cadence, the GRF series and the heel-strike
    transient) walks the run's steps on the twin of the shoe, without the gate (0.14 s for
    10 steps); the zones' compression rates in contact are what the relief valves must
    hold. The first stances alone under-read them (default walker, lateral heel: 356 mm/s
    over 4 steps, 616 over 10: the later landings come from a full swing).

    Parameters
    ----------
    cfg : ShoeConfig
    terrain : ZoneTerrain
    params : TwinParams
        The bladders' twin (:func:`shoe_twin` applied).
    models : ControllerModels
    variant : str
        The controllers' variant (:data:`VARIANTS`, not ``"reference"``).
    n_steps : int
        Steps of the walk (the run's).
    seed : int
        Sensor noise seed.
    load : WalkingLoad, optional
        A load to use instead of the gait's.

    Returns
    -------
    dict
        Zone name -> rate [mm/s].
    """
    probe = simulate_shoe(cfg, terrain, n_steps=n_steps, variant=variant, params=params,
                          models=models, seed=seed, load=load, _gate=False)
    dt = 1.0 / params.sensors.sample_rate_hz
    return dict(zip(cfg.names, (float(r) for r in _zone_rates_mm_s(probe.zone_z_m, dt)),
                    strict=True))


def check_walker(cfg: ShoeConfig, params: TwinParams, rates_mm_s: dict[str, float],
                 hard_limit_psig: float = 12.0) -> dict[str, Protection]:
    """The protection gate per zone at the walker's rate: the larger of ``[protection]
    compression_rate_mm_s`` and ``rate_margin`` times the zone's probe rate.

    Parameters
    ----------
    cfg : ShoeConfig
    params : TwinParams
        The twin as given (before :func:`shoe_twin`).
    rates_mm_s : dict
        Zone name -> fastest compression (:func:`walker_rates_mm_s`) [mm/s].
    hard_limit_psig : float
        [psi gauge].

    Returns
    -------
    dict
        Zone name -> :class:`~pneuhaptic.sim.protection.Protection`.

    Raises
    ------
    ParameterError
        One line naming the zone, the walker and the gate's figures.
    """
    pr, g = cfg.protection, cfg.gait
    out = {}
    for name, rate in rates_mm_s.items():
        checked = max(pr.compression_rate_mm_s, pr.rate_margin * rate)
        try:
            out[name] = check_protection(shoe_twin(cfg, params), hard_limit_psig=hard_limit_psig,
                                         rate_mm_s=checked, z_max_mm=cfg.foot.bladder_stop_mm)
        except ParameterError as exc:
            raise ParameterError(
                f"shoe [protection] zone {name}: the walker ({g.body_weight_n:g} N, "
                f"{g.cadence_steps_per_min:g} steps/min) compresses it at {rate:.4g} mm/s, "
                f"checked at {checked:.4g} mm/s (x{pr.rate_margin:g}): {exc}") from None
    return out


def _plant(params: TwinParams) -> np.ndarray:
    prm = pack_plant(params)
    for name in ("sup_on", "sup_lin", "sup_quad"):  # the twin's own supply: shared here
        if name in PLANT.fields:
            prm[PLANT.offset(name)] = 0.0
    return prm


def _foot_arrays(cfg: ShoeConfig, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = cfg.foot
    fprm = FOOT.pack(mass_kg=f.mass_kg, i_pitch=f.pitch_inertia_kg_m2, i_roll=f.roll_inertia_kg_m2,
                     lift_m=f.swing_lift_mm * 1e-3, k_swing=f.swing_stiffness_n_per_m,
                     c_swing=f.swing_damping_n_s_per_m, k_rot=f.swing_rot_stiffness_n_m_per_rad,
                     c_rot=f.swing_rot_damping_n_m_s_per_rad,
                     c_rot_stance=f.stance_rot_damping_n_m_s_per_rad,
                     z_stop_m=f.bladder_stop_mm * 1e-3, k_stop=f.stop_stiffness_n_per_m, dt_s=dt)
    fs = FOOT_STATE.pack(h_m=-f.swing_lift_mm * 1e-3)
    c_tissue = f.tissue_damping_n_s_per_m_cm2 * cfg.areas_cm2()
    return fprm, fs, c_tissue


def simulate_shoe(cfg: ShoeConfig, terrain: ZoneTerrain, *, n_steps: int = 10,
                  variant: str = "shoe", params: TwinParams | None = None,
                  models: ControllerModels | None = None, supply: SupplyParams | None = None,
                  seed: int = 0, load: WalkingLoad | None = None,
                  _gate: bool = True) -> ShoeRun:
    """Walk ``n_steps`` steps on ``terrain`` with the shoe (or the reference foot).

    Parameters
    ----------
    cfg : ShoeConfig
        Zones, foot, gait, pulse.
    terrain : ZoneTerrain
        The curve under each zone.
    n_steps : int
        Steps of the walker (this foot lands every second one).
    variant : str
        One of :data:`VARIANTS`.
    params : TwinParams, optional
        Every bladder's twin (default: the calibrated bench), fitted with the shoe's relief
        valve (:func:`shoe_twin`).
    models : ControllerModels, optional
        The controllers' identified models (required unless ``variant="reference"``;
        :func:`pneuhaptic.shoe.identify.shoe_models` builds them from bench logs).
    supply : SupplyParams, optional
        The shared supply (default: :func:`shoe_supply` of an ideal configuration).
    seed : int
        Sensor noise seed (bladder ``i`` gets ``seed + i``).
    load : WalkingLoad, optional
        A load to use instead of the configured gait's.
    _gate : bool
        Pass the walker's protection gate first (:func:`check_walker`); False only for the
        gate's own probe walk (:func:`walker_rates_mm_s`).

    Returns
    -------
    ShoeRun

    Raises
    ------
    ParameterError
        An unknown variant, too few steps, missing models, or bladders the protection gate
        refuses (:func:`check_shoe`).
    """
    if variant not in VARIANTS:
        raise ParameterError(f"variant={variant!r}: expected one of {list(VARIANTS)}")
    if not 1 <= int(n_steps) <= 1000:
        raise ParameterError(f"--steps {n_steps}: expected 1-1000 steps")
    params = TwinParams() if params is None else params
    checked = cfg.protection.compression_rate_mm_s
    if variant != "reference":  # bladders on a foot: the shoe's relief valves, the gate
        params = shoe_twin(cfg, params)
        check_shoe(cfg, params)
        if _gate and models is not None:  # each zone at this walker's own rate
            rates = walker_rates_mm_s(cfg, terrain, params, models, variant, n_steps=n_steps,
                                      seed=seed, load=load)
            check_walker(cfg, params, rates)
            checked = max(checked, cfg.protection.rate_margin * max(rates.values()))
    dt = 1.0 / params.sensors.sample_rate_hz
    load = walking_load(cfg.gait, n_steps, dt, cfg.foot.length_m) if load is None else load
    n = load.t_s.size
    nb = len(cfg.zones)
    lever = cfg.xy()
    fprm, fs, c_tissue = _foot_arrays(cfg, dt)
    cop = np.column_stack([load.cop_x_m - cfg.foot.centre_x_m, load.cop_y_m - cfg.foot.centre_y_m])
    ref_f = np.array([c.force_at(Z_GRID_MM) for c in terrain.curves])
    prm0 = _plant(params)
    prm2 = np.tile(prm0, (nb, 1))
    sup = supply or shoe_supply(cfg.supply, params)
    env = params.environment
    sup_arr = SUPPLY.pack(set_pa=(env.atmosphere_psia + env.supply_psig) * PA_PER_PSI,
                          linear=sup.linear_pa_s_per_kg(), quadratic=sup.line_quadratic_pa_s2_per_kg2,
                          floor_pa=env.atmosphere_psia * PA_PER_PSI)
    setup = BenchSetup().pack(params)
    y2 = np.tile(initial_state(prm0), (nb, 1))
    vs0, pwm0 = initial_valves()
    vs3 = np.tile(vs0, (nb, 1, 1))
    pwm2 = np.tile(pwm0, (nb, 1))
    rng2 = np.stack([seed_rng(seed + i) for i in range(nb)])
    mode = 1 if variant == "reference" else 0
    if mode == 0:
        if models is None:
            raise ParameterError("simulate_shoe: the bladders' controllers need identified models "
                                 "(pneuhaptic.shoe.identify.shoe_models)")
        cparams2, cstate2, aprm = _controllers(cfg, terrain, params, models, variant)
    else:
        cparams2, cstate2, aprm = np.zeros((nb, 1)), np.zeros((nb, 1)), bench_actuator(params)
    logs = np.zeros((nb, n if mode == 0 else 1, LOG.size))
    zone_z = np.zeros((n, nb))
    zone_f = np.zeros((n, nb))
    foot_log = np.full((n, FOOT_LOG.size), math.nan)
    fails = np.full(3, NO_FAILURE, dtype=np.int64)
    run_lockstep(mode, n, fprm, fs, lever, cfg.bladders(), c_tissue, Z_GRID_MM, ref_f, load.force_n, cop,
                 load.stance.astype(float), sup_arr, prm2, setup, aprm, y2, vs3, pwm2, cparams2,
                 cstate2, rng2, logs, zone_z, zone_f, foot_log, fails)
    if fails[0] != NO_FAILURE:
        raise NumericalFailure(numerical_failure(float(fails[0]) * dt, int(fails[1]),
                                                 bladder=int(fails[2])))
    if mode == 0 and _gate:
        _check_walk_rate(cfg, zone_z, dt, checked)
    frames = ({} if mode else
              {name: pd.DataFrame(logs[i], columns=list(CHANNELS)) for i, name in enumerate(cfg.names)})
    return ShoeRun(variant, cfg.names, load, zone_z, zone_f, foot_log[:, FL.THETA],
                   foot_log[:, FL.PHI], foot_log[:, FL.H_M], foot_log[:, FL.SUPPLY_PA], frames)


def _controllers(cfg: ShoeConfig, terrain: ZoneTerrain, params: TwinParams,
                 models: ControllerModels, variant: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    estimate = variant != "load_cell"
    pulse = cfg.pulse
    beta0, mu = paper_gains(GAINS_CURVE, GAINS_RATE_MM_S)
    rows_p, rows_s = [], []
    hard = 12.0
    for zone, zone_curve in zip(cfg.zones, terrain.curves, strict=True):
        # each of the zone's bladders renders its share of the zone's curve
        curve = TerrainCurve(zone_curve.name, zone_curve.z_mm, zone_curve.force_n / zone.bladders,
                             zone_curve.description)
        # without a load cell the frozen-reading check on the force is meaningless (the
        # estimate is exactly 0 in every swing), so it is off for the estimated variants
        ctrl = ForceController(curve, models=models, beta0_m3_s=beta0, mu_n=mu,
                               pwm_hz=params.pwm_hz, frozen_samples=0 if estimate else 30)
        hard = ctrl.hard_limit_psig
        built = ctrl.build(params.sensors.sample_rate_hz)
        duty = pulse.duty if (variant != "no_pulse" and zone.name in pulse.zones) else 0.0
        rows_p.append(pack_shoe_params(built.params, estimate=estimate, pulse_duty=duty,
                                       pulse_s=pulse.duration_s, contact_mm=pulse.contact_mm,
                                       rearm_mm=pulse.rearm_mm))
        rows_s.append(pack_shoe_state(built.state0))
    check_shoe(cfg, params, hard)  # at the controllers' own hard limit
    return np.array(rows_p), np.array(rows_s), bench_actuator(params, hard_limit_psig=hard)


__all__ = ["GAINS_CURVE", "GAINS_RATE_MM_S", "VARIANTS", "ShoeRun", "Variant",
           "check_shoe", "check_walker", "shoe_supply", "shoe_twin", "simulate_shoe",
           "walker_rates_mm_s"]
