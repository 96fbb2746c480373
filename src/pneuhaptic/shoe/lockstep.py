"""The compiled lockstep loop: every bladder one control period, then the foot and the supply.

Per control tick ``k`` (``t = k dt``):

1. the foot's state gives each zone's compression ``z_i = h - theta x_i - phi y_i`` and
   rate (``h`` down, ``theta`` toe up, ``phi`` lateral side up; ``x_i, y_i`` from the
   centre of mass);
2. each zone's force at ``t``: the bladder's true force (:func:`pneuhaptic.sim.gas.bladder_force_n`
   of its state) or, for the reference foot, the terrain curve itself; plus the plantar
   tissue's damping while in contact;
3. the foot (mass, pitch and roll inertia) under the leg's load at the centre of pressure
   and the zone forces, one symplectic-Euler step with the dampers (bladder, plantar
   tissue, ankle) implicit, ``(M + dt C) v' = M v + dt Q``, since at 1 ms they would be
   unstable explicitly (in swing the leg holds the foot above the ground by a
   spring-damper);
4. the shared supply: the inlet mass flows of all bladders at the regulator's set pressure,
   at a probe and at a first secant estimate give the line pressure (two calls of
   :func:`pneuhaptic.physics.supply.relax_supply_pa`, as :func:`pneuhaptic.sim.gas.port_flows`
   does for one bladder), written into every bladder's plant array (``P.P_SUP_PSIA``) for
   this tick (each bladder's own supply terms are zeroed: the supply is shared here);
5. every bladder runs the one tick of the twin (:func:`pneuhaptic.sim.tick.tick`: sense,
   :func:`.kernel.shoe_step`, actuator layer, integrate, record) over the period, its
   compression following the foot linearly from ``z_i(t)`` to ``z_i(t + dt)``, at least 0
   (a bladder under a lifted sole is uncompressed, not stretched: its compression sensor
   reads 0 in swing) and at most the end stop, where the sole meets the bladder's base.
   The bladders run one after the other: a parallel loop's synchronisation at every 1 ms
   tick cost more than it gained on two shared cores.

A zone may hold ``n`` identical bladders in parallel (the paper: four under the heel);
they share the zone's controller and see the same compression, so one twin is simulated
and its force and air flow count ``n`` times.

The zones' elastic forces are those at the start of the tick (explicit coupling); at
1 kHz and the foot-on-sole modes (up to ~150 Hz in pitch) that is stable.
"""

from __future__ import annotations

import importlib.util
import sys
from typing import Any

import numpy as np

from ..codecache import sources_digest, write_if_changed
from ..jit import njit
from ..layout import Layout
from ..physics.lee import lee_flow_coef
from ..physics.supply import relax_supply_pa, supply_pressure_pa
from ..sim.gas import KG_S_PER_SLPM, bladder_force_n
from ..sim.layouts import VALVE_IN, VS, P, Y
from ..sim.loops import cache_dir
from ..sim.tick import NO_FAILURE, scratch, tick
from ..units import PA_PER_PSI
from .kernel import shoe_step

FOOT = Layout("FOOT", [
    ("mass_kg", 1), ("i_pitch", 1), ("i_roll", 1),  # [kg], [kg m^2]
    ("lift_m", 1),  # swing hold above contact [m]
    ("k_swing", 1), ("c_swing", 1),  # [N/m], [N s/m]
    ("k_rot", 1), ("c_rot", 1),  # swing ankle hold [N m/rad], [N m s/rad]
    ("c_rot_stance", 1),  # stance ankle damping [N m s/rad]
    ("z_stop_m", 1), ("k_stop", 1),  # bladder end stop: compression [m], stiffness [N/m]
    ("dt_s", 1),  # control period [s]
])
"""The foot's parameters for the loop."""
FP: Any = FOOT.enum

FOOT_STATE = Layout("FOOT_STATE", [("h_m", 1), ("theta", 1), ("phi", 1), ("hd", 1), ("thetad", 1),
                                   ("phid", 1)])
"""Foot state: sink of the centre of mass [m] (down +), pitch [rad] (toe up +), roll [rad]
(lateral up +), and their rates."""
FS: Any = FOOT_STATE.enum

SUPPLY = Layout("SUPPLY", [("set_pa", 1), ("linear", 1), ("quadratic", 1), ("floor_pa", 1)])
"""The shared supply: set pressure [Pa abs], droop + laminar [Pa s/kg], turbulent
[Pa s^2/kg^2], floor (atmosphere) [Pa abs]."""
SP: Any = SUPPLY.enum

FOOT_LOG = Layout("FOOT_LOG", [("h_m", 1), ("theta", 1), ("phi", 1), ("supply_pa", 1),
                               ("inflow_kg_s", 1)])
"""One row of the foot log: the state at ``t`` and the supply of the tick."""
FL: Any = FOOT_LOG.enum


@njit(cache=True, inline="always")
def _zone(fs, lever, i):
    z = fs[FS.H_M] - fs[FS.THETA] * lever[i, 0] - fs[FS.PHI] * lever[i, 1]
    zd = fs[FS.HD] - fs[FS.THETAD] * lever[i, 0] - fs[FS.PHID] * lever[i, 1]
    return z, zd


@njit(cache=True, inline="always")
def _inflow_kg_s(prm2, y2, vs3, n_par, p_sup_psia):
    q = 0.0
    for b in range(prm2.shape[0]):
        x = vs3[b, VALVE_IN, VS.X]
        if x > 0.0:
            q += n_par[b] * x * lee_flow_coef(p_sup_psia, y2[b, Y.PRESSURE_PA] / PA_PER_PSI,
                                              prm2[b, P.LEE_IN])
    return q * KG_S_PER_SLPM


@njit
def lockstep_body(mode, n_ticks, fprm, fs, lever, n_par, c_tissue, ref_z_mm, ref_f, load, cop, stance,
                 sup, prm2, setup, aprm, y2, vs3, pwm2, cparams2, cstate2, rng2, logs, zone_z,
                 zone_f, foot_log, fails):
    """Run ``n_ticks`` control periods of the shoe (``mode`` 0) or the reference foot (1).

    Not cached itself: :func:`run_lockstep` compiles it into a digest-stamped cached module.

    Parameters
    ----------
    mode : int
        0: the bladders carry the foot; 1: the reference (the terrain curves themselves).
    n_ticks : int
        Control periods.
    fprm : ndarray, shape (FOOT.size,)
    fs : ndarray, shape (FOOT_STATE.size,)
        Foot state (updated).
    lever : ndarray, shape (n_zones, 2)
        Zone centres from the centre of mass [m].
    n_par : ndarray, shape (n_zones,)
        Bladders in parallel per zone (one twin, one controller; they see the same
        compression and command) [-].
    c_tissue : ndarray, shape (n_zones,)
        Plantar damping per zone [N s/m].
    ref_z_mm : ndarray, shape (n_grid,)
        Compressions of the reference curves [mm].
    ref_f : ndarray, shape (n_zones, n_grid)
        Terrain curve per zone [N].
    load : ndarray, shape (n_ticks,)
        The leg's vertical load [N].
    cop : ndarray, shape (n_ticks, 2)
        Centre of pressure from the centre of mass [m].
    stance : ndarray, shape (n_ticks,)
        1 in stance, 0 in swing.
    sup : ndarray, shape (SUPPLY.size,)
    prm2 : ndarray, shape (n_zones, PLANT.size)
        Plant per bladder (``P.P_SUP_PSIA`` rewritten each tick).
    setup, aprm : ndarray
        Setup and actuator arrays (shared).
    y2, vs3, pwm2, cparams2, cstate2, rng2 : ndarray
        Per-bladder plant, valve, PWM, controller and noise state (updated).
    logs : ndarray, shape (n_zones, n_ticks, LOG.size)
        Per-bladder logs (mode 0).
    zone_z, zone_f : ndarray, shape (n_ticks, n_zones)
        True compression [m] and force on the foot [N] of each zone at each tick.
    foot_log : ndarray, shape (n_ticks, FOOT_LOG.size)
    fails : ndarray of int64, shape (3,)
        Receives the failing tick, the failed state fields' bits and the bladder when a
        bladder's integration fails (:func:`~pneuhaptic.sim.tick.tick`); the walk stops
        there (its later samples are left as they were). Left at
        :data:`~pneuhaptic.sim.tick.NO_FAILURE` when the walk ran to the end.
    """
    nb = lever.shape[0]
    dt = fprm[FP.DT_S]
    kt2 = np.zeros((nb, 2))
    kz2 = np.zeros((nb, 2))
    amat = np.zeros((3, 3))
    rhs = np.zeros(3)
    for k in range(n_ticks):
        t = k * dt
        # the elastic forces explicitly, the dampers implicitly: (M + dt C) v' = M v + dt Q
        for a in range(3):
            rhs[a] = 0.0
            for b in range(3):
                amat[a, b] = 0.0
        for i in range(nb):
            z, zd = _zone(fs, lever, i)
            f = 0.0
            c = 0.0
            if z > 0.0:
                if mode == 0:
                    zb = min(z, fprm[FP.Z_STOP_M])
                    f = n_par[i] * bladder_force_n(y2[i], zb * 1e3, 0.0, prm2[i])
                    if z > zb:  # the sole on the bladder's end stop
                        f += fprm[FP.K_STOP] * (z - zb)
                    else:
                        c = n_par[i] * prm2[i, P.DAMPING]
                else:
                    f = np.interp(z * 1e3, ref_z_mm, ref_f[i])
                c += c_tissue[i]
                if zd < 0.0 and c * -zd > f:  # unloading dampers cannot pull the sole down
                    c = max(f, 0.0) / -zd
            zone_z[k, i] = z
            zone_f[k, i] = f + c * zd
            jac0 = 1.0
            jac1 = -lever[i, 0]
            jac2 = -lever[i, 1]
            rhs[0] -= f * jac0
            rhs[1] -= f * jac1
            rhs[2] -= f * jac2
            if c > 0.0:
                amat[0, 0] += c * jac0 * jac0
                amat[0, 1] += c * jac0 * jac1
                amat[0, 2] += c * jac0 * jac2
                amat[1, 1] += c * jac1 * jac1
                amat[1, 2] += c * jac1 * jac2
                amat[2, 2] += c * jac2 * jac2
        fl = load[k]
        rhs[0] += fl
        rhs[1] -= cop[k, 0] * fl
        rhs[2] -= cop[k, 1] * fl
        if stance[k] > 0.0:
            amat[1, 1] += fprm[FP.C_ROT_STANCE]
            amat[2, 2] += fprm[FP.C_ROT_STANCE]
        else:
            rhs[0] -= fprm[FP.K_SWING] * (fs[FS.H_M] + fprm[FP.LIFT_M])
            rhs[1] -= fprm[FP.K_ROT] * fs[FS.THETA]
            rhs[2] -= fprm[FP.K_ROT] * fs[FS.PHI]
            amat[0, 0] += fprm[FP.C_SWING]
            amat[1, 1] += fprm[FP.C_ROT]
            amat[2, 2] += fprm[FP.C_ROT]
        amat[1, 0] = amat[0, 1]
        amat[2, 0] = amat[0, 2]
        amat[2, 1] = amat[1, 2]
        foot_log[k, FL.H_M] = fs[FS.H_M]
        foot_log[k, FL.THETA] = fs[FS.THETA]
        foot_log[k, FL.PHI] = fs[FS.PHI]
        for i in range(nb):
            kz2[i, 0] = min(max(_zone(fs, lever, i)[0], 0.0), fprm[FP.Z_STOP_M])
        mass = (fprm[FP.MASS_KG], fprm[FP.I_PITCH], fprm[FP.I_ROLL])
        vel = (fs[FS.HD], fs[FS.THETAD], fs[FS.PHID])
        for a in range(3):
            rhs[a] = mass[a] * vel[a] + dt * rhs[a]
            for b in range(3):
                amat[a, b] *= dt
            amat[a, a] += mass[a]
        v_new = np.linalg.solve(amat, rhs)
        fs[FS.HD] = v_new[0]
        fs[FS.THETAD] = v_new[1]
        fs[FS.PHID] = v_new[2]
        fs[FS.H_M] += fs[FS.HD] * dt
        fs[FS.THETA] += fs[FS.THETAD] * dt
        fs[FS.PHI] += fs[FS.PHID] * dt
        if mode != 0:
            continue
        set_pa = sup[SP.SET_PA]
        q_set = _inflow_kg_s(prm2, y2, vs3, n_par, set_pa / PA_PER_PSI)
        probe = supply_pressure_pa(set_pa, q_set, sup[SP.LINEAR], sup[SP.QUADRATIC], sup[SP.FLOOR_PA])
        q_probe = _inflow_kg_s(prm2, y2, vs3, n_par, probe / PA_PER_PSI)
        lin = sup[SP.LINEAR]
        quad = sup[SP.QUADRATIC]
        floor = sup[SP.FLOOR_PA]
        p1 = relax_supply_pa(set_pa, set_pa, q_set, probe, q_probe, lin, quad, floor)
        q1 = _inflow_kg_s(prm2, y2, vs3, n_par, p1 / PA_PER_PSI)
        p_sup = relax_supply_pa(set_pa, probe, q_probe, p1, q1, lin, quad, floor)
        foot_log[k, FL.SUPPLY_PA] = p_sup
        foot_log[k, FL.INFLOW_KG_S] = _inflow_kg_s(prm2, y2, vs3, n_par, p_sup / PA_PER_PSI)
        for i in range(nb):
            prm2[i, P.P_SUP_PSIA] = p_sup / PA_PER_PSI
            kz2[i, 1] = min(max(_zone(fs, lever, i)[0], 0.0), fprm[FP.Z_STOP_M])
            kt2[i, 0] = t
            kt2[i, 1] = t + dt
        for b in range(nb):
            k_fail, bad = tick(k, 1, prm2[b], setup, aprm, kt2[b], kz2[b], y2[b], vs3[b], pwm2[b],
                               shoe_step, cparams2[b], cstate2[b], rng2[b], scratch(), logs[b], k, 1)
            if k_fail != NO_FAILURE:  # no non-finite state goes on into the foot
                fails[0] = k_fail
                fails[1] = bad
                fails[2] = b
                return


_TEMPLATE = """\
# Generated by pneuhaptic.shoe.lockstep; do not edit.
# sources digest {digest}
from numba import njit

from pneuhaptic.shoe.lockstep import lockstep_body


@njit(cache=True)
def run_lockstep(mode, n_ticks, fprm, fs, lever, n_par, c_tissue, ref_z_mm, ref_f, load, cop,
                 stance, sup, prm2, setup, aprm, y2, vs3, pwm2, cparams2, cstate2, rng2, logs,
                 zone_z, zone_f, foot_log, fails):
    lockstep_body(mode, n_ticks, fprm, fs, lever, n_par, c_tissue, ref_z_mm, ref_f, load, cop,
                  stance, sup, prm2, setup, aprm, y2, vs3, pwm2, cparams2, cstate2, rng2, logs,
                  zone_z, zone_f, foot_log, fails)
"""
_COMPILED: list[Any] = []


def _digest() -> str:
    """The sources digest of this module and all it imports (the controller, twin, layouts)."""
    return sources_digest(__file__)


def run_lockstep(*args: Any) -> None:
    """:func:`lockstep_body`, compiled once and cached on disk under a digest of its sources.

    numba's disk cache checks only the cached function's own file, so a change in the
    controller, the twin or the layouts it inlines (``control/``, ``sim/``, ``physics/``)
    would otherwise run stale machine code against newly packed arrays (after #13 the
    force controller read its parameters at the old offsets and every bladder went
    implausible). As :mod:`pneuhaptic.sim.loops` does for the bench loops, a tiny module
    stamped with :func:`pneuhaptic.codecache.sources_digest` of this file (it and every
    source of the package it imports, transitively) is written into
    :func:`pneuhaptic.sim.loops.cache_dir` (rewritten only when the digest changes) and
    its cached wrapper is run.

    Parameters
    ----------
    *args
        The arguments of :func:`lockstep_body`, in its order (arrays updated in place).
    """
    _compiled()(*args)


def _compiled() -> Any:
    """The cached wrapper of the stamped module (written and imported once; compiled lazily)."""
    if not _COMPILED:
        name = "pneuhaptic_shoe_lockstep"
        path = cache_dir() / f"{name}.py"
        write_if_changed(path, _TEMPLATE.format(digest=_digest()))
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
        _COMPILED.append(mod.run_lockstep)
    return _COMPILED[0]


__all__ = ["FL", "FOOT", "FOOT_LOG", "FOOT_STATE", "FP", "FS", "SP", "SUPPLY", "lockstep_body",
           "run_lockstep"]
