"""Run the twin: one bladder in closed loop, a batch of bladders, or a Python controller."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from .. import __version__
from ..control.base import CompiledController
from ..errors import ParameterError
from ..io.logs import StreamingLog
from ..physics.lee import temperature_factor
from ..units import PA_PER_PSI
from . import kernels as K
from .faults import events as fault_events
from .faults import pack_faults
from .loops import batch_for, loop_for
from .params import TwinParams, pack_plant
from .profiles import Profile
from .result import SimulationResult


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
    flow_meter: Literal["none", "inlet", "outlet"] = "none"
    initial_psig: float = 0.0
    faults: tuple = ()

    def pack(self, params: TwinParams) -> np.ndarray:
        """The setup array the kernels read."""
        s = np.zeros(K.S_SIZE)
        p_atm = params.environment.atmosphere_psia
        if self.regulator_psig is not None:
            if self.regulator_psig + p_atm <= 0:
                raise ParameterError(f"BenchSetup.regulator_psig={self.regulator_psig}: below vacuum")
            if not self.regulator_lohm > 0:
                raise ParameterError(f"BenchSetup.regulator_lohm={self.regulator_lohm}: expected > 0")
            s[K.S_REG_PSIA] = p_atm + self.regulator_psig
            k_ft = params.environment.lee_k * temperature_factor(params.environment.temperature_f)
            s[K.S_REG_LEE] = 2.0 * k_ft / self.regulator_lohm
        ports = {"none": 0.0, "inlet": 1.0, "outlet": 2.0}
        if self.flow_meter not in ports:
            raise ParameterError(
                f"BenchSetup.flow_meter={self.flow_meter!r}: expected one of {list(ports)}")
        s[K.S_METER_PORT] = ports[self.flow_meter]
        s[K.S_NFAULT] = len(self.faults)
        return np.concatenate([s, pack_faults(self.faults)])


def _prepare(params: TwinParams, profile: Profile, setup: BenchSetup, duration_s: float | None):
    prm = pack_plant(params)
    dur = profile.duration_s if duration_s is None else float(duration_s)
    if not dur > 0:
        raise ParameterError(f"duration_s={duration_s!r}: expected > 0 s")
    n_ticks = int(round(dur * params.sensors.sample_rate_hz))
    p0 = (params.environment.atmosphere_psia + setup.initial_psig) * PA_PER_PSI
    y = K.initial_state(prm, profile.z_m[0], p0)
    vs, pwm = K.initial_valves()
    return prm, setup.pack(params), y, vs, pwm, n_ticks


def _metadata(params: TwinParams, controller_meta: dict, setup: BenchSetup, seed: int,
              profile: Profile, extra: dict | None) -> dict:
    meta = {
        "software": f"pneuhaptic {__version__}",
        "backend": "twin",
        "started_unix_s": time.time(),
        "seed": seed,
        "controller": controller_meta,
        "setup": {**asdict(setup), "faults": [f.to_dict() for f in setup.faults]},
        "profile": {"n_knots": int(profile.t_s.size), "duration_s": profile.duration_s,
                    "max_z_mm": float(profile.z_m.max() * 1e3)},
        "params": params.to_dict(),
    }
    if extra:
        meta.update(extra)
    return meta


def simulate(profile: Profile, controller: CompiledController, *,
             params: TwinParams | None = None, setup: BenchSetup | None = None,
             duration_s: float | None = None, seed: int = 0,
             metadata: dict | None = None, stream_to: str | Path | None = None,
             chunk_s: float = 1.0) -> SimulationResult:
    """Run the compiled closed loop of one bladder.

    Parameters
    ----------
    profile : Profile
        Compression z(t) imposed by the AFS robot.
    controller : CompiledController
        Step kernel called at the sensor sample rate.
    params : TwinParams, optional
        Twin parameters (defaults: the calibrated bench).
    setup : BenchSetup, optional
        Regulator, flow meter and initial pressure.
    duration_s : float, optional
        Simulated time [s]; defaults to the profile's duration.
    seed : int
        Seed of the sensor noise.
    stream_to : path, optional
        Record the log to this file while the run goes: every ``chunk_s`` of simulated time
        the new samples are appended (and flushed to disk) to ``<name>.partial.csv``, so a
        crash, kill or Ctrl-C keeps everything up to the last chunk; at the end the final
        log is written atomically (CSV or Parquet by suffix) with its JSON sidecar and the
        partial file is removed.
    chunk_s : float
        Streaming chunk [s of simulated time].

    Returns
    -------
    SimulationResult
    """
    params = TwinParams() if params is None else params
    setup = BenchSetup() if setup is None else setup
    prm, st, y, vs, pwm, n_ticks = _prepare(params, profile, setup, duration_s)
    meta = _metadata(params, controller.metadata, setup, seed, profile, metadata)
    log = np.zeros((n_ticks, K.N_CH))
    state = controller.state0.copy()
    rng = K.seed_rng(seed)
    chunk = n_ticks if stream_to is None else max(1, int(round(chunk_s * params.sensors.sample_rate_hz)))
    writer = None if stream_to is None else StreamingLog(stream_to, K.CHANNELS, meta)
    loop = loop_for(controller.kernel)
    k0 = 0
    try:
        while k0 < n_ticks:
            n = min(chunk, n_ticks - k0)
            part = log[k0:k0 + n]
            loop(prm, st, profile.t_s, profile.z_m, y, vs, pwm, controller.params, state, k0, n,
                 rng, part)
            if writer is not None:
                writer.append(part)
            k0 += n
    except BaseException:
        if writer is not None:
            writer.close(complete=False)
        raise
    if setup.faults:
        meta["events"] = fault_events(log[:, 0], log[:, K.CHANNELS.index("status")], setup.faults)
    result = SimulationResult(log, K.CHANNELS, meta)
    if writer is not None:
        writer.close(complete=True)
        result.to_csv(stream_to) if Path(stream_to).suffix != ".parquet" else result.to_parquet(stream_to)
        writer.remove_partial()
    return result


def simulate_python(profile: Profile,
                    controller: Callable[[float, np.ndarray, np.ndarray], None], *,
                    params: TwinParams | None = None, setup: BenchSetup | None = None,
                    duration_s: float | None = None, seed: int = 0,
                    name: str = "python") -> SimulationResult:
    """Run the twin with a controller written in plain Python.

    The plant, sensors and logging are the same compiled pieces as :func:`simulate`; only
    the controller call is interpreted, once per sample. Slower, but any Python code can
    be tried before it is written as a kernel.

    Parameters
    ----------
    controller : callable
        ``controller(t, meas, out)``: read ``meas`` (compression [m], force [N], gauge
        pressure [Pa], flow [SLPM]) and fill ``out`` (inlet duty 0-1, outlet duty 0-1,
        desired flow [m^3/s], desired force [N], status).
    """
    params = TwinParams() if params is None else params
    setup = BenchSetup() if setup is None else setup
    prm, st, y, vs, pwm, n_ticks = _prepare(params, profile, setup, duration_s)
    dt = prm[K.P.CTRL_DT]
    log = np.zeros((n_ticks, K.N_CH))
    rng = K.seed_rng(seed)
    meas = np.zeros(K.M_SIZE)
    truth = np.zeros(5)
    out = np.zeros(K.O_SIZE)
    cmd = np.zeros(2)
    seg = np.zeros(1, dtype=np.int64)
    seg_s = np.zeros(1, dtype=np.int64)
    work = np.zeros((8, K.N_STATE))
    kt, kz = profile.t_s, profile.z_m
    for k in range(n_ticks):
        t = k * dt
        K.sample_sensors(t, y, prm, st, kt, kz, seg_s, rng, meas, truth)
        out[:] = 0.0
        controller(t, meas, out)
        K.sanitize_command(out)
        cmd[0] = out[K.O_DUTY_IN]
        cmd[1] = out[K.O_DUTY_OUT]
        m4, m5 = y[4], y[5]
        K.advance(t, (k + 1) * dt, y, vs, pwm, cmd, prm, st, kt, kz, seg, work)
        K._record(log, k, t, meas, truth, out, m4, m5, y, dt)
    return SimulationResult(log, K.CHANNELS, _metadata(params, {"kind": name}, setup, seed,
                                                        profile, None))


@dataclass
class BatchResult:
    """Traces of a batch run.

    Attributes
    ----------
    time_s : ndarray, shape (n_samples,)
    force_N : ndarray, shape (n_bladders, n_samples)
        Measured force [N].
    pressure_psi : ndarray, shape (n_bladders, n_samples)
        True gauge pressure [psi].
    """

    time_s: np.ndarray
    force_N: np.ndarray
    pressure_psi: np.ndarray


def simulate_batch(profile: Profile, controllers: list[CompiledController],
                   params_list: list[TwinParams], *, setup: BenchSetup | None = None,
                   duration_s: float | None = None, seed: int = 0,
                   decimate: int = 1) -> BatchResult:
    """Run many bladders in parallel (one thread per core), one controller each.

    All controllers must share one kernel (their parameter arrays may differ but must
    have one length). Use for design studies and Monte Carlo.
    """
    if len(controllers) != len(params_list) or not params_list:
        raise ParameterError("simulate_batch: expected one controller per parameter set (and at least one)")
    kernel = controllers[0].kernel
    if any(c.kernel is not kernel for c in controllers):
        raise ParameterError("simulate_batch: all controllers must use the same kernel")
    setup = BenchSetup() if setup is None else setup
    prms, y0s = [], []
    n_ticks = None
    for p in params_list:
        prm, st, y, _, _, nt = _prepare(p, profile, setup, duration_s)
        if n_ticks is not None and nt != n_ticks:
            raise ParameterError("simulate_batch: all parameter sets must share one sample rate")
        n_ticks = nt
        prms.append(prm)
        y0s.append(y)
    assert n_ticks is not None
    cparams = np.stack([c.params for c in controllers])
    cstates = np.stack([c.state0 for c in controllers])
    nb = len(params_list)
    n_out = (n_ticks + decimate - 1) // decimate
    force = np.zeros((nb, n_out))
    pressure = np.zeros((nb, n_out))
    seeds = np.array([K.seed_rng(seed + i)[0] for i in range(nb)], dtype=np.uint64)
    batch_for(kernel)(np.stack(prms), st, profile.t_s, profile.z_m, np.stack(y0s), cparams, cstates,
                      n_ticks, seeds, decimate, force, pressure)
    dt = 1.0 / params_list[0].sensors.sample_rate_hz
    return BatchResult(np.arange(n_out) * dt * decimate, force, pressure)


def warm_up(*controllers: CompiledController) -> None:
    """Compile the loop for these controllers now (before forking worker processes, which
    then inherit the compiled code instead of compiling it once each)."""
    for c in controllers:
        simulate(Profile.hold(0.002), c, params=TwinParams())
