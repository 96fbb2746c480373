"""Declared layouts of every packed array the twin's kernels exchange, and their packing.

Each array has one :class:`~pneuhaptic.layout.Layout`; kernels index with its enum
(``prm[P.V0]``, ``y[Y.PRESSURE_PA]``, ``log[k, L.TIME_S]``), never with a literal, and
Python code fills by field name.

* :data:`PLANT` (enum ``P``): the twin's parameters in SI, one field per eq. 4 coefficient
  and one :data:`VALVE` sub-layout (enum ``V``) per valve (``inlet``, ``outlet1``,
  ``outlet2``, contiguous, so valve ``i`` starts at ``P.INLET + i * V.SIZE``);
* :data:`STATE` (``Y``): the ODE state (pressure, air mass, hysteresis, flow meter,
  cumulative mass in and out, the wall's viscoelastic force, the robot's deflection) and
  the load cell's sampled state;
* :data:`VSTATE` (``VS``): one row per valve of the valve state (lift, armature, pending
  event times, coil);
* :data:`PWM` (``W``): the PWM driver (next period start, latched duties, period count);
* :data:`SETUP` (``S``) then :data:`FAULT` rows (``F``): the experiment's plumbing and the
  injected faults (fault ``i`` starts at ``S.SIZE + i * F.SIZE``);
* :data:`TRUTH` (``T``): the twin's exact values at a sample;
* :data:`LOG` (``L``): one log row, the channels of :data:`CHANNELS`.

Planned extensions (so that later work adds fields rather than restructuring):

* a variable number of valves: a ``n_valves`` field in :data:`PLANT` and ``valves`` of
  ``N_VALVES_MAX * VALVE.size``; kernels already loop over valves by ``valve_base(i)``, and
  the actuator's drive vector (:data:`pneuhaptic.control.actuator.DRIVE`) gets one duty per
  PWM channel with a channel index per valve;
* a supply shared by several bladders: the supply pressure moves from :data:`PLANT` into a
  supply state (a reservoir pressure in :data:`STATE` of a supply "bladder" integrated by
  the batch loop), read by ``gas.port_flows`` instead of ``P.P_SUP_PSIA``;
* the compression z as a state of the plant (a foot or a robot with its own dynamics
  instead of the imposed profile): ``z_m`` and ``zdot_m_s`` fields appended to
  :data:`STATE`, with ``integrator.advance`` taking them from the state instead of
  ``profiles.profile_at`` when a plant flag says so.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control.actuator import ACT_STATE
from ..control.signals import CMD, MEAS
from ..errors import ParameterError
from ..layout import Layout
from ..physics.lee import lee_coefficient, temperature_factor
from ..units import PA_PER_PSI, fahrenheit_to_kelvin

if TYPE_CHECKING:
    from .params import TwinParams

VALVE = Layout("VALVE", [
    ("lohm", 1), ("coil_rise_time_s", 1), ("coil_decay_time_s", 1), ("pull_in_current_frac", 1),
    ("release_current_frac", 1), ("opening_time_s", 1), ("closing_time_s", 1)])
"""One valve's parameters (the fields of :class:`~pneuhaptic.sim.params.ValveParams`)."""
V: Any = VALVE.enum

VALVE_NAMES: tuple[str, ...] = ("inlet", "outlet1", "outlet2")
"""The valves in :data:`PLANT` order: 0 is the inlet, 1-2 the outlets (one PWM signal)."""
N_VALVES = len(VALVE_NAMES)
VALVE_IN, VALVE_OUT1, VALVE_OUT2 = range(N_VALVES)
"""Row of each valve in the valve state and its place among the plant's valve fields."""

PLANT = Layout("PLANT", [
    ("p_atm", 1),  # atmospheric pressure [Pa abs]
    ("p_sup", 1),  # supply [Pa abs]
    ("p_exh", 1),  # exhaust [Pa abs]
    ("t_amb", 1),  # ambient and supply temperature [K]
    ("n_poly", 1),  # polytropic exponent [-]
    ("heat_rate", 1),  # 1 / heat transfer time [1/s]
    ("v0", 1),  # volume at z = 0 [m^3]
    ("c1", 1), ("c2", 1), ("c3", 1), ("c4", 1), ("c5", 1),  # eq. 4: z, z^2, zP, z^3, z^2 P
    ("c6", 1),  # the twin's z^3 P term
    ("damping", 1),  # [N s/m]
    ("hyst_off", 1),  # [N]
    ("hyst_ratio", 1),  # [-]
    ("hyst_len", 1),  # [m]
    ("leak_lohm", 1),  # [Lohm]
    ("k_gas", 1),  # Lee gas constant
    ("f_t", 1),  # Lee temperature factor
    ("pwm_period", 1),  # [s]
    *((name, VALVE.size) for name in VALVE_NAMES),
    ("f_noise", 1), ("f_res", 1),  # load cell [N]
    ("p_noise", 1), ("p_res", 1),  # pressure sensor [Pa]
    ("p_min", 1), ("p_max", 1),  # pressure sensor range, gauge [Pa]; readings saturate
    ("z_noise", 1), ("z_res", 1),  # encoder [m]
    ("flow_fs", 1), ("flow_noise", 1),  # flow meter [SLPM]
    ("flow_tau", 1),  # [s]
    ("ctrl_dt", 1),  # control period [s]
    ("h_max", 1),  # largest integrator step [s]
    # derived constants for the hot loop (Lee law with 2 K f_T / L folded in, psia)
    ("lee_in", 1), ("lee_out1", 1), ("lee_out2", 1), ("lee_leak", 1),
    ("p_sup_psia", 1), ("p_exh_psia", 1), ("p_atm_psia", 1),
    ("hyst_len_inv", 1),  # [1/m]
    ("flow_tau_inv", 1),  # [1/s]
    ("method", 1),  # 4 = RK4, 2 = Heun
    ("relief_crack_psia", 1),  # relief valve cracking pressure [psia]
    ("relief_span_inv", 1),  # 1 / (full-open pressure - cracking pressure) [1/psi]
    ("lee_relief", 1),  # relief valve 2 K f_T / L fully open [SLPM/psi]; 0 = none
    ("lee_dump", 1),  # normally-open dump valve 2 K f_T / L [SLPM/psi]; 0 = none
    ("dump_open", 1),  # 1 while the dump valve is de-energised (open)
    # bench mechanisms (sim/mechanisms.py, physics/supply.py); each 0 when off
    ("sup_on", 1),  # 1 when the supply droops (non-ideal regulator or line)
    ("sup_lin", 1),  # regulator droop + laminar line drop [Pa/(kg/s)]
    ("sup_quad", 1),  # turbulent supply line drop [Pa/(kg/s)^2]
    ("visco_k", 1),  # Maxwell branch stiffness of the wall [N/m]
    ("visco_tau_inv", 1),  # 1 / its relaxation time [1/s]
    ("robot_on", 1),  # 1 when the AFS robot is compliant
    ("robot_k", 1),  # robot stiffness [N/m]
    ("robot_cb_inv", 1),  # 1 / (robot damping + bladder damping) [m/(N s)]
    ("lc_on", 1),  # 1 when the load cell has second-order dynamics
    ("lc_a11", 1), ("lc_a12", 1), ("lc_a21", 1), ("lc_a22", 1),  # its discrete A
    ("lc_b1", 1), ("lc_b2", 1),  # and B (x = (force [N], rate [N/s]))
    ("line_delay", 1),  # transport delay of the valve line [s]
])
"""The plant parameter array (units in the comments of the declaration)."""
P: Any = PLANT.enum

for _i, _name in enumerate(VALVE_NAMES):  # valve i starts at P.INLET + i * V.SIZE
    assert PLANT.offset(_name) == PLANT.offset("inlet") + _i * VALVE.size

STATE = Layout("STATE", [
    ("pressure_pa", 1),  # bladder pressure [Pa abs]
    ("mass_kg", 1),  # air mass in the bladder [kg]
    ("hysteresis", 1),  # Dahl hysteresis variable in [-1, 1]
    ("meter_slpm", 1),  # flow meter's filtered reading [SLPM]
    ("mass_in_kg", 1),  # cumulative mass in (inlet and regulator port) [kg]
    ("mass_out_kg", 1),  # cumulative mass out (outlets and leak) [kg]
    ("visco_n", 1),  # force of the wall's Maxwell branch [N]
    ("defl_m", 1),  # robot deflection: commanded minus plate compression [m]
    ("lc_force_n", 1),  # load cell reading before noise [N] (sampled, not integrated)
    ("lc_rate_n_s", 1),  # its rate [N/s]
    ("lc_input_n", 1),  # the true force at the previous sample [N]
    ("lc_ready", 1),  # 1 once the load cell state is initialised
])
"""The ODE state ``y``."""
Y: Any = STATE.enum

VSTATE = Layout("VSTATE", [
    ("x", 1),  # lift [0-1]
    ("armature", 1),  # armature drive (0/1)
    ("fall_s", 1),  # coil switch-off time [s abs], inf = none pending
    ("pull_s", 1),  # pending pull-in time [s]
    ("release_s", 1),  # pending release time [s]
    ("coil", 1),  # coil energised (0/1)
    ("current", 1),  # coil current at the last switching [fraction]
    ("t_last_s", 1),  # time of the last switching [s]
    ("rise_s", 1),  # pending coil switch-on delayed by the line [s], inf = none
    ("rise_fall_s", 1),  # the switch-off time that goes with it [s]
])
"""One row of the valve state ``vs`` (shape (N_VALVES, VSTATE.size))."""
VS: Any = VSTATE.enum

PWM = Layout("PWM", [("next_start_s", 1), ("duty_in", 1), ("duty_out", 1), ("periods", 1),
                     ("actuator", ACT_STATE.size)])
"""The PWM driver: next period start [s], latched inlet/outlet duty [0-1], periods begun,
and the state of the actuator layer in front of it (:data:`~pneuhaptic.control.actuator.ACT_STATE`
at ``W.ACTUATOR``), so that it persists across the chunks a loop runs."""
W: Any = PWM.enum

SETUP = Layout("SETUP", [
    ("reg_psia", 1),  # regulator port set pressure [psia]
    ("reg_lee", 1),  # regulator port 2 K f_T / L [SLPM/psi]; 0 = not connected
    ("meter_port", 1),  # 0 none, 1 in the supply line (inlet), 2 on the outlet port
    ("n_fault", 1),  # number of FAULT rows that follow
])
"""The setup array's head; ``n_fault`` :data:`FAULT` rows follow it."""
S: Any = SETUP.enum

FAULT = Layout("FAULT", [("kind", 1), ("start_s", 1), ("end_s", 1), ("value", 1),
                         ("memory", 1)])
"""One injected fault: kind code, start and end [s], value [SI], memory (NaN = unset)."""
F: Any = FAULT.enum

# fault kind codes in ``F.KIND`` (see pneuhaptic.sim.faults for names, parameters and units)
F_FORCE_NOISE, F_PRESSURE_NOISE, F_FORCE_DROPOUT, F_PRESSURE_DROPOUT = 1, 2, 3, 4
F_FORCE_STUCK, F_PRESSURE_STUCK, F_FORCE_DRIFT, F_PRESSURE_DRIFT, F_STALE = 5, 6, 7, 8, 9
F_INLET_OPEN, F_INLET_CLOSED, F_OUTLETS_OPEN, F_OUTLETS_CLOSED = 10, 11, 12, 13
F_SUPPLY_LOSS, F_LEAK, F_POWER_LOSS = 14, 15, 16
F_RELIEF_CLOSED, F_RELIEF_REDUCED = 17, 18  # the relief valve stuck shut / passing a fraction

METER_PORTS: dict[str, float] = {"none": 0.0, "inlet": 1.0, "outlet": 2.0}
"""``BenchSetup.flow_meter`` -> ``S.METER_PORT`` code."""

TRUTH = Layout("TRUTH", [("z_m", 1), ("zdot_m_s", 1), ("force_n", 1), ("pressure_pa", 1),
                         ("temperature_k", 1)])
"""The twin's exact compression, velocity, force, gauge pressure and gas temperature."""
T: Any = TRUTH.enum

M: Any = MEAS.enum
"""The measurement vector's enum (:data:`pneuhaptic.control.signals.MEAS`)."""
C: Any = CMD.enum
"""The command vector's enum (:data:`pneuhaptic.control.signals.CMD`)."""

CHANNELS: tuple[str, ...] = (
    "time_s", "z_mm", "force_N", "pressure_psi", "flow_lpm", "duty_in_pct", "duty_out_pct",
    "q_des_lpm", "force_des_N", "z_true_mm", "force_true_N", "pressure_true_psi",
    "flow_in_lpm", "flow_out_lpm", "temperature_K", "status",
    "age_s", "cmd_duty_in_pct", "cmd_duty_out_pct",
)
"""Log channels, in column order: the readings as the controller got them (``z_mm``,
``force_N``, ``pressure_psi`` gauge, ``flow_lpm``, and their ``age_s``, 0 unless stale), the
applied duties (``duty_*_pct``, after the actuator layer) and the controller's own
(``cmd_duty_*_pct``; NaN where it wrote none), then the twin's true values."""
LOG = Layout("LOG", [(c, 1) for c in CHANNELS])
"""One log row."""
L: Any = LOG.enum
N_CH = LOG.size


def valve_row(valve: object) -> np.ndarray:
    """A valve's parameters packed by field name.

    Parameters
    ----------
    valve : ValveParams
        The valve.

    Returns
    -------
    ndarray, shape (VALVE.size,)
    """
    return VALVE.pack({f.name: getattr(valve, f.name)
                       for f in dataclasses.fields(valve)})  # type: ignore[arg-type]


def pack_plant(params: TwinParams) -> np.ndarray:
    """Pack twin parameters into the SI array the kernels read (layout :data:`PLANT`).

    Parameters
    ----------
    params : TwinParams
        The twin.

    Returns
    -------
    ndarray, shape (PLANT.size,)
    """
    b, e, s, r = params.bladder, params.environment, params.sensors, params.relief_valve
    sup, rob, line = params.supply, params.robot, params.line
    inlet, out1, out2 = params.valve_spread.apply((params.inlet, *params.outlets))
    lc = params.load_cell.discrete(1.0 / s.sample_rate_hz)
    h_max = params.max_step_s
    robot_cb = rob.damping_n_s_per_m + b.damping_n_s_per_m
    if rob.enabled:
        if robot_cb <= 0.0:
            raise ParameterError(
                "RobotParams: a compliant robot (stiffness_n_per_m="
                f"{rob.stiffness_n_per_m!r}) needs damping: robot damping_n_s_per_m plus "
                "BladderParams.damping_n_s_per_m must be > 0")
        # explicit steps resolve the plate's time constant (c + b) / k
        h_max = min(h_max, robot_cb / rob.stiffness_n_per_m)
    if line.delay_s >= 1.0 / params.pwm_hz:
        raise ParameterError(
            f"LineParams: transport delay {line.delay_s * 1e3:.2f} ms (length_m="
            f"{line.length_m!r}): expected below one PWM period ({1e3 / params.pwm_hz:.2f} ms)")
    k_gas = e.lee_k
    f_t = temperature_factor(e.temperature_f)
    c = b.force_poly_mm_psi
    return PLANT.pack(
        p_atm=e.atmosphere_psia * PA_PER_PSI,
        p_sup=(e.atmosphere_psia + e.supply_psig) * PA_PER_PSI,
        p_exh=(e.atmosphere_psia + e.exhaust_psig) * PA_PER_PSI,
        t_amb=fahrenheit_to_kelvin(e.temperature_f),
        n_poly=b.polytropic_exponent,
        heat_rate=1.0 / b.heat_transfer_time_s,
        v0=b.volume_uncompressed_m3 + line.volume_m3,
        c1=c[0], c2=c[1], c3=c[2], c4=c[3], c5=c[4],
        c6=b.force_z3p_n_per_mm3_psi,
        damping=b.damping_n_s_per_m,
        hyst_off=b.hysteresis_offset_n,
        hyst_ratio=b.hysteresis_ratio,
        hyst_len=b.hysteresis_length_m,
        leak_lohm=b.leak_lohm,
        k_gas=k_gas,
        f_t=f_t,
        pwm_period=1.0 / params.pwm_hz,
        inlet=valve_row(inlet),
        outlet1=valve_row(out1),
        outlet2=valve_row(out2),
        f_noise=s.force_noise_n,
        f_res=s.force_resolution_n,
        p_noise=s.pressure_noise_psi * PA_PER_PSI,
        p_res=s.pressure_resolution_psi * PA_PER_PSI,
        p_min=s.pressure_min_psig * PA_PER_PSI,
        p_max=s.pressure_max_psig * PA_PER_PSI,
        z_noise=s.z_noise_mm * 1e-3,
        z_res=s.z_resolution_mm * 1e-3,
        flow_fs=s.flow_full_scale_lpm,
        flow_noise=s.flow_noise_lpm,
        flow_tau=s.flow_time_constant_s,
        ctrl_dt=1.0 / s.sample_rate_hz,
        h_max=h_max,
        lee_in=lee_coefficient(inlet.lohm, k_gas, f_t),
        lee_out1=lee_coefficient(out1.lohm, k_gas, f_t),
        lee_out2=lee_coefficient(out2.lohm, k_gas, f_t),
        lee_leak=lee_coefficient(b.leak_lohm, k_gas, f_t),
        p_sup_psia=e.atmosphere_psia + e.supply_psig,
        p_exh_psia=e.atmosphere_psia + e.exhaust_psig,
        p_atm_psia=e.atmosphere_psia,
        hyst_len_inv=1.0 / b.hysteresis_length_m,
        flow_tau_inv=1.0 / s.flow_time_constant_s,
        method=4.0 if params.integrator == "rk4" else 2.0,
        relief_crack_psia=e.atmosphere_psia + r.cracking_psig,
        relief_span_inv=1.0 / r.full_open_overpressure_psi,
        lee_relief=lee_coefficient(r.lohm, k_gas, f_t),
        lee_dump=lee_coefficient(params.dump_valve_lohm, k_gas, f_t),
        sup_on=0.0 if sup.ideal else 1.0,
        sup_lin=sup.linear_pa_s_per_kg(),
        sup_quad=sup.line_quadratic_pa_s2_per_kg2,
        visco_k=b.viscoelastic_stiffness_n_per_m,
        visco_tau_inv=1.0 / b.viscoelastic_time_s,
        robot_on=1.0 if rob.enabled else 0.0,
        robot_k=rob.stiffness_n_per_m if rob.enabled else 0.0,
        robot_cb_inv=1.0 / robot_cb if robot_cb > 0.0 else 0.0,
        lc_on=1.0 if params.load_cell.enabled else 0.0,
        lc_a11=lc[0], lc_a12=lc[1], lc_a21=lc[2], lc_a22=lc[3], lc_b1=lc[4], lc_b2=lc[5],
        line_delay=line.delay_s,
    )
