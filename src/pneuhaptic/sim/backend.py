"""The seam between a control loop and what it drives: the :class:`Backend` protocol and the
twin behind it (:class:`TwinBackend`), with the bench plumbing (:class:`BenchSetup`).

A backend is read at a sample time, written a command, and advanced to the next sample.
The twin implements it with the same compiled pieces the compiled loops inline
(:mod:`pneuhaptic.sim.sensors`, :mod:`pneuhaptic.control.actuator`,
:mod:`pneuhaptic.sim.integrator`); :meth:`TwinBackend.run` drives it with a Python
controller through the one tick function (:func:`pneuhaptic.sim.tick.tick`'s ``py_func``),
which is the Python-prototype path of :func:`pneuhaptic.sim.simulate.simulate_python`.
The compiled loops (:mod:`pneuhaptic.sim.loops`) do not go through the protocol, so it
costs them nothing. A hardware backend (a real-time loop on the rig) implements the same
three methods; the actuator layer then runs on its side of ``write``.

Planned, so later work adds rather than restructures:

* a variable number of valves: ``write`` takes the command vector whatever its duties, and
  the twin's plant array carries the valve count (:mod:`pneuhaptic.sim.layouts`);
* a supply shared by several bladders: a ``MultiTwinBackend`` over the batch arrays, one
  measurement and command row per bladder, with the supply pressure as a shared state;
* the compression as a plant state: ``read`` reports it from the state instead of the
  profile, and the profile becomes the robot's set point (an input of ``advance``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from ..control.actuator import ACTUATOR, DRIVE, actuate, default_actuator
from ..control.signals import CMD, MEAS
from ..errors import ParameterError
from ..physics.lee import lee_coefficient, temperature_factor
from ..units import PA_PER_PSI
from .faults import pack_faults
from .integrator import advance, initial_state
from .layouts import LOG, METER_PORTS, SETUP, TRUTH, P, W, Y, pack_plant
from .params import TwinParams
from .profiles import Profile
from .result import NumericalFailure, numerical_failure
from .sensors import sample_sensors, seed_rng
from .tick import NO_FAILURE, RATES, SEG_INTEGRATOR, SEG_SENSORS, record, scratch, tick
from .valves import initial_valves

ACT_P_HARD = ACTUATOR.offset("p_hard_pa")

PythonController = Callable[[float, np.ndarray, np.ndarray], None]
"""``controller(t, meas, out)``: time [s], measurement (MEAS), command to fill (CMD)."""

FlowMeter = Literal["none", "inlet", "outlet"]


@dataclass(frozen=True)
class BenchSetup:
    """How the bench is plumbed for an experiment (not a property of the bladder).

    Attributes
    ----------
    regulator_psig : float or None
        Connect a relieving pressure regulator at this gauge pressure [psi] to the bladder
        (the force and outlet-flow tests hold the bladder at regulated pressures).
    regulator_lohm : float
        Resistance of the regulator connection [Lohm].
    flow_meter : {"none", "inlet", "outlet"}
        Where the flow meter sits: in the supply line (inlet valve flow) or on the outlet
        port (both outlet valves).
    initial_psig : float
        Bladder gauge pressure at t = 0 [psi].
    faults : tuple of Fault
        Faults injected during the run (:mod:`pneuhaptic.sim.faults`).
    """

    regulator_psig: float | None = None
    regulator_lohm: float = 60.0
    flow_meter: FlowMeter = "none"
    initial_psig: float = 0.0
    faults: tuple = ()

    def pack(self, params: TwinParams) -> np.ndarray:
        """The setup array the kernels read (layout ``SETUP``, then the fault rows).

        Parameters
        ----------
        params : TwinParams
            The twin (atmosphere and Lee constants of the regulator port).

        Returns
        -------
        ndarray, shape (SETUP.size + len(faults) * FAULT.size,)
        """
        env = params.environment
        fields: dict[str, float] = {"n_fault": float(len(self.faults))}
        if self.regulator_psig is not None:
            if self.regulator_psig + env.atmosphere_psia <= 0:
                raise ParameterError(f"BenchSetup.regulator_psig={self.regulator_psig}: below vacuum")
            if not self.regulator_lohm > 0:
                raise ParameterError(f"BenchSetup.regulator_lohm={self.regulator_lohm}: expected > 0")
            fields["reg_psia"] = env.atmosphere_psia + self.regulator_psig
            fields["reg_lee"] = lee_coefficient(self.regulator_lohm, env.lee_k,
                                                temperature_factor(env.temperature_f))
        if self.flow_meter not in METER_PORTS:
            raise ParameterError(
                f"BenchSetup.flow_meter={self.flow_meter!r}: expected one of {list(METER_PORTS)}")
        fields["meter_port"] = METER_PORTS[self.flow_meter]
        return np.concatenate([SETUP.pack(fields), pack_faults(self.faults)])


def prepare(params: TwinParams, profile: Profile, setup: BenchSetup,
            duration_s: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray, int]:
    """The packed arrays and initial state of a run.

    Parameters
    ----------
    params : TwinParams
    profile : Profile
        Compression z(t).
    setup : BenchSetup
    duration_s : float or None
        Simulated time [s]; None takes the profile's duration.

    Returns
    -------
    prm : ndarray, shape (PLANT.size,)
    setup : ndarray
        Setup array with fault rows.
    y : ndarray, shape (STATE.size,)
    vs : ndarray, shape (N_VALVES, VSTATE.size)
    pwm : ndarray, shape (PWM.size,)
    n_ticks : int
    """
    prm = pack_plant(params)
    dur = profile.duration_s if duration_s is None else float(duration_s)
    if not dur > 0:
        raise ParameterError(f"duration_s={duration_s!r}: expected > 0 s")
    n_ticks = int(round(dur * params.sensors.sample_rate_hz))
    p0 = (params.environment.atmosphere_psia + setup.initial_psig) * PA_PER_PSI
    y = initial_state(prm, profile.z_m[0], p0)
    vs, pwm = initial_valves()
    return prm, setup.pack(params), y, vs, pwm, n_ticks




class Backend(Protocol):
    """What a control loop needs from the plant it drives (twin or hardware).

    Parameters
    ----------
    sample_period_s : float
        The control period [s] (attribute).
    """

    sample_period_s: float

    def read(self, t_s: float, meas: np.ndarray) -> None:
        """Fill ``meas`` with the readings at ``t_s``.

        Parameters
        ----------
        t_s : float
            Sample time [s].
        meas : ndarray, shape (MEAS.size,)
            Compression [m], force [N], gauge pressure [Pa], flow [SLPM], age [s].
        """

    def write(self, out: np.ndarray) -> None:
        """Apply the command ``out`` (through the actuator layer).

        Parameters
        ----------
        out : ndarray, shape (CMD.size,)
            Inlet and outlet duty [0-1], desired flow [m^3/s], desired force [N], status.
        """

    def advance(self, t_end_s: float) -> None:
        """Run the plant under the last command up to ``t_end_s``.

        Parameters
        ----------
        t_end_s : float
            End time [s]; the next sample.
        """


def bench_actuator(params: TwinParams, *, hard_limit_psig: float = 12.0,
                   safe_mode: str = "vent") -> np.ndarray:
    """The actuator layer's parameters for a twin's bench (its supply, atmosphere, sensor
    range and sample rate; the margin terms are the layer's identified defaults).

    Parameters
    ----------
    params : TwinParams
        The twin whose bench the actuator drives.
    hard_limit_psig : float
        Hard limit on the bladder's gauge pressure [psi].
    safe_mode : {"vent", "rate"}
        How a safe-state vent empties the bladder (see
        :func:`~pneuhaptic.control.actuator.default_actuator`).

    Returns
    -------
    ndarray
        The ``ACTUATOR`` parameter array.
    """
    env, sen = params.environment, params.sensors
    return default_actuator(hard_limit_psig=hard_limit_psig, supply_psig=env.supply_psig,
                            p_atm_psia=env.atmosphere_psia, sensor_range_psig=sen.pressure_max_psig,
                            sample_rate_hz=sen.sample_rate_hz, safe_mode=safe_mode)


class TwinBackend:
    """The twin as a :class:`Backend`, logging every sample (layout ``LOG``).

    Parameters
    ----------
    params : TwinParams
        Twin parameters.
    profile : Profile
        Compression z(t) imposed by the AFS robot.
    setup : BenchSetup, optional
        Regulator, flow meter, initial pressure, faults.
    duration_s : float, optional
        Simulated time [s]; defaults to the profile's duration (sets ``n_ticks``).
    seed : int
        Seed of the sensor noise.
    person_on_device : bool
        Pass the protection gate first (:func:`~pneuhaptic.sim.protection.check_run`, against
        the actuator layer's hard limit); False only for bench runs with nobody on the device.
    """

    def __init__(self, params: TwinParams, profile: Profile, *, setup: BenchSetup | None = None,
                 duration_s: float | None = None, seed: int = 0,
                 person_on_device: bool = True) -> None:
        setup = BenchSetup() if setup is None else setup
        self.aprm = bench_actuator(params)
        if person_on_device:  # every loop on the twin (Python, emulated device, C in the loop)
            from .protection import check_run

            check_run(params, profile, float(self.aprm[ACT_P_HARD]) / PA_PER_PSI, setup.faults)
        self.prm, self.setup, self.y, self.vs, self.pwm, self.n_ticks = prepare(
            params, profile, setup, duration_s)
        self.kt, self.kz = profile.t_s, profile.z_m
        self.rng = seed_rng(seed)
        self.sample_period_s = float(self.prm[P.CTRL_DT])
        self.log = np.zeros((self.n_ticks, LOG.size))
        self.work = scratch()
        self.k = 0
        self._meas, self._truth = MEAS.zeros(), TRUTH.zeros()
        self._out, self._drive = CMD.zeros(), DRIVE.zeros()
        self._t = 0.0
        self._cmd = (np.nan, np.nan)  # the controller's duties at the last write [0-1]

    def read(self, t_s: float, meas: np.ndarray) -> None:
        """Fill ``meas`` with the readings at ``t_s`` (see :meth:`Backend.read`).

        Parameters
        ----------
        t_s : float
            Sample time [s].
        meas : ndarray, shape (MEAS.size,)
        """
        seg_s = self.work[SEG_SENSORS]
        sample_sensors(t_s, self.y, self.prm, self.setup, self.kt, self.kz, seg_s, self.rng,
                       self._meas, self._truth)
        meas[:] = self._meas
        self._t = t_s

    def write(self, out: np.ndarray) -> None:
        """Sanitise and apply ``out`` (see :meth:`Backend.write`).

        Parameters
        ----------
        out : ndarray, shape (CMD.size,)
            Sanitised in place by the actuator layer.
        """
        self._cmd = (float(out[CMD.enum.DUTY_IN]), float(out[CMD.enum.DUTY_OUT]))
        actuate(self._t, self._meas, out, self.aprm, self.pwm, int(W.ACTUATOR), self._drive)
        self._out[:] = out

    def advance(self, t_end_s: float) -> None:
        """Integrate to ``t_end_s`` and log the sample read last (see :meth:`Backend.advance`).

        Parameters
        ----------
        t_end_s : float
            End time [s].
        """
        m_in0, m_out0 = self.y[Y.MASS_IN_KG], self.y[Y.MASS_OUT_KG]
        bad = advance(self._t, t_end_s, self.y, self.vs, self.pwm, self._drive, self.prm,
                      self.setup, self.kt, self.kz, self.work[SEG_INTEGRATOR],
                      self.work[RATES])[1]
        if bad:  # the state stays finite; the run cannot go on
            raise NumericalFailure(numerical_failure(self._t, int(bad)))
        if self.k < self.n_ticks:
            record(self.log, self.k, self._t, self._meas, self._truth, self._out, m_in0, m_out0,
                   self.y, self.sample_period_s, *self._cmd)
        self.k += 1

    def run(self, controller: PythonController) -> np.ndarray:
        """Run all ticks with a Python controller through the one tick function.

        The controller gets a copy of the readings each tick; the actuator layer and the log
        use the tick's own.

        Parameters
        ----------
        controller : callable
            ``controller(t, meas, out)``.

        Returns
        -------
        ndarray, shape (n_ticks, LOG.size)
            The log.
        """
        # the controller reads its own copy: what it writes into it changes neither what the
        # actuator layer acts on nor what the log records (both keep the tick's readings)
        view = MEAS.zeros()

        def step(t: float, meas: np.ndarray, cparams: np.ndarray, cstate: np.ndarray,
                 out: np.ndarray) -> None:
            view[:] = meas
            controller(t, view, out)

        empty = np.zeros(0)
        k_fail, bad = tick.py_func(self.k, self.n_ticks - self.k, self.prm, self.setup,
                                   self.aprm, self.kt, self.kz, self.y, self.vs, self.pwm, step,
                                   empty, empty, self.rng, self.work, self.log, self.k, 1)
        if k_fail != NO_FAILURE:
            self.k = k_fail
            raise NumericalFailure(numerical_failure(k_fail * self.sample_period_s, bad),
                                   self.log[:k_fail])
        self.k = self.n_ticks
        return self.log



