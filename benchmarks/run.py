"""Speed benchmarks of the twin; one JSON object per line on stdout.

``make bench`` (``.venv/bin/python benchmarks/run.py``) runs the twin rows, in under two
minutes on two cores once the loops are compiled:

* ``closed_loop_single``: the full twin (gas dynamics, three PWM valves with coil and
  armature dynamics, hysteresis, sensors with noise) under the sliding-mode force
  controller on C1 at 1 kHz, 40 Hz PWM, the 20 mm compression triangle at 2 mm/s
  (20 simulated seconds), event-landing RK4 with steps of at most 1 ms;
* ``closed_loop_fixed_50us``: the same run with the step capped at 50 us, the fixed 20 kHz
  grid that event landing replaces (``speedup_of_event_landing`` is relative to it);
* ``batch``: 1,000 such bladders with spread parameters (volume, Lohm ratings, coil time
  constant) at 20 mm/s, 2 simulated seconds each, in parallel on all cores;
* ``c_reference``: the plain-C loop of ../shared/bench-reference (``BENCH_REFERENCE``
  names another ``bladder.c``), built with gcc and timed in the same run, single and batch;
  ``ratio_vs_c`` is the single run's real-time factor over the C loop's and
  ``batch_ratio_vs_c`` the C batch's wall time over the twin's (above 1: the twin is
  faster), when those rows ran in the same invocation.

``make bench-all`` (``benchmarks/run.py --all``) adds the long rows:

* ``shoe_10_steps``: the Smart Shoe (five bladder twins with their controllers, the foot
  and the shared supply in lockstep at 1 kHz) walking 10 steps over a stone under the
  lateral heel, one variant (the estimated-force shoe); compilation and the cached eq. 4
  identification excluded (the issue's target: under 10 s on 2 cores);
* ``calibrate_paper_protocol``: ``pneuhaptic calibrate`` on the paper's full protocol (force,
  volume, outlet and inlet flow, 40 Hz sweep logs of a twin with V0, Lohm ratings, switching
  times and heat-transfer time perturbed by 10-40 %), the logs made first and not timed;
  ``wall_s`` is the calibration (the issue's budget: 2 minutes on 2 cores);
* ``design_sweep``: design-study throughput (:mod:`pneuhaptic.studies`): a Latin hypercube
  of designs over every lever, each through the shortened protocol (flow tests, pressure
  sweep and eq. 8 bandwidth, force and volume tests, one C1 tracking run at 20 mm/s), on a
  Dask ``LocalCluster`` of 1 and 2 worker processes; designs per minute and seconds per
  design. ``BENCH_DESIGNS`` sets the sample size (default 60);
* ``design_short_vs_full``: the shortened protocol's bandwidth against the full protocol's
  on 17 designs (the start and a Latin hypercube of 16);
* ``device_loop_twin``, ``device_loop_serial_pty``: the host's 1 kHz absolute-deadline loop
  (``pneuhaptic run``) on the wall clock, C3 at 8 mm/s for 5 s, on the twin in-process and
  as the serial backend against ``pneuhaptic emulate --pty`` in another process
  (``period_mean_us``, ``jitter_std_us``, ``p99_abs_err_us``, ``max_abs_err_us``,
  ``deadline_misses``, with the machine's load average); ``device_frame_python``: the
  Python cost of one sensor frame, encoded and decoded;
* ``export_c``: the exported C controller (``pneuhaptic export c``, C3 at 20 mm/s, 1 kHz)
  replaying a recorded evaluation run: ``ns_per_step`` (double and float32, x86, -O2),
  x86 instructions per step (``valgrind --tool=callgrind``, libm included), and for the
  float32 build on Cortex-M4F (where arm-none-eabi-gcc and qemu-arm are installed) the
  code and data size and the estimated cycles per step at 168 MHz
  (:mod:`pneuhaptic.export.cost`), with the core's load at 1 and 10 kHz;
* ``compile`` (one row per kernel family, then ``family: "total"``): numba's first-call
  compile time of each family of kernels (``benchmarks/compile_probe.py``: the generated
  closed loop per controller kernel, the generic loop, the Python prototype's tick, the
  serial and parallel batch, the shoe's lockstep loop, calibrate's replays, the sealed
  ODEs, export verify's replay, the device loop on the twin, the Lee-law helpers), all in
  one fresh process with an empty temporary ``NUMBA_CACHE_DIR`` and ``PNEUHAPTIC_LOOP_DIR``
  (``cold_s``, ``cold_cpu_s``), then in a second fresh process with the cache the first
  filled (``warm_s``: loading from the cache), with ``specialisations`` (signatures added
  to pneuhaptic's dispatchers) and what numba compiled; ``docs/architecture.md``, "Compile
  time", keeps the table (``BENCH_COMPILE_FAMILIES=a,b`` measures only those families);
* ``compile_reproduce_quick``: ``pneuhaptic reproduce --quick`` with an empty cache and
  again with the cache it filled (another output folder, so no log is reused): the wall
  and CPU time of each and the share of the cold run that is compiling.

``--only NAME[,NAME]`` runs the named rows (row names as above, or ``device_loops`` for
the three device rows; ``--list`` prints them). ``realtime_factor`` is simulated seconds
(of one bladder, summed over the batch) per wall second, with compilation excluded
(``compile_s``). The machine's 1-minute load average is printed on stderr at the start and
the end (the rows are under whatever else runs).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

warnings.simplefilter("ignore")

from pneuhaptic.control.smc import ForceController  # noqa: E402
from pneuhaptic.sim.params import TwinParams  # noqa: E402
from pneuhaptic.sim.profiles import Profile  # noqa: E402
from pneuhaptic.sim.simulate import simulate, simulate_batch  # noqa: E402
from pneuhaptic.terrain.curves import get_curve  # noqa: E402

REFERENCE = Path(os.environ.get("BENCH_REFERENCE") or Path(__file__).resolve().parents[2]
                 / "shared" / "bench-reference" / "bladder.c")
"""The plain-C reference loop (read only; built into a temporary folder)."""
PROBE = Path(__file__).with_name("compile_probe.py")


def _median_time(fn: Callable[[], Any], min_reps: int = 3,
                 min_s: float = 1.0) -> tuple[float, Any]:
    times: list[float] = []
    out = None
    start = time.perf_counter()
    while len(times) < min_reps or time.perf_counter() - start < min_s:
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if len(times) >= 50:
            break
    return float(np.median(times)), out


def single_case(max_step_s: float):
    params = TwinParams(max_step_s=max_step_s)
    profile = Profile.triangle(20.0, rate_mm_s=2.0)
    ctrl = ForceController(get_curve("C1")).build(params.sensors.sample_rate_hz)
    return params, profile, ctrl


def bench_single(name: str, max_step_s: float, min_s: float) -> dict:
    params, profile, ctrl = single_case(max_step_s)
    t0 = time.perf_counter()
    simulate(profile, ctrl, params=params)
    first = time.perf_counter() - t0
    wall, result = _median_time(lambda: simulate(profile, ctrl, params=params), min_s=min_s)
    sim_s = profile.duration_s
    return {"name": name, "sim_s": sim_s, "wall_s": wall, "realtime_factor": sim_s / wall,
            "compile_s": max(0.0, first - wall), "max_step_s": max_step_s,
            "max_force_N": float(np.max(result["force_true_N"]))}


def bench_batch(n: int = 1000) -> dict:
    base = TwinParams()
    rng = np.random.default_rng(1)
    params_list, ctrls = [], []
    curve = get_curve("C1")
    ctrl = ForceController(curve, beta0_m3_s=5e-5).build(base.sensors.sample_rate_hz)
    for _ in range(n):
        b = base.bladder
        v0 = b.volume_uncompressed_m3 * rng.uniform(0.85, 1.15)
        inlet = base.inlet.__class__(**{**base.inlet.__dict__,
                                        "lohm": base.inlet.lohm * rng.uniform(0.9, 1.1),
                                        "coil_rise_time_s": base.inlet.coil_rise_time_s
                                        * rng.uniform(0.9, 1.1)})
        outs: Any = tuple(o.__class__(**{**o.__dict__, "lohm": o.lohm * rng.uniform(0.9, 1.1)})
                     for o in base.outlets)
        params_list.append(TwinParams(bladder=b.__class__(**{**b.__dict__,
                                                             "volume_uncompressed_m3": v0}),
                                      inlet=inlet, outlets=outs))
        ctrls.append(ctrl)
    profile = Profile.triangle(20.0, rate_mm_s=20.0)
    t0 = time.perf_counter()
    simulate_batch(profile, ctrls[:4], params_list[:4])
    first = time.perf_counter() - t0
    wall, res = _median_time(lambda: simulate_batch(profile, ctrls, params_list), min_reps=3,
                             min_s=1.0)
    sim_s = profile.duration_s
    return {"name": "batch", "n_bladders": n, "sim_s": sim_s, "wall_s": wall,
            "realtime_factor": sim_s * n / wall, "compile_s": max(0.0, first),
            "threads": os.cpu_count(), "mean_max_force_N": float(res.force_N.max(axis=1).mean())}


def bench_shoe(n_steps: int = 10) -> dict:
    from pneuhaptic.shoe.config_file import load_config
    from pneuhaptic.shoe.identify import shoe_models
    from pneuhaptic.shoe.run import simulate_shoe
    from pneuhaptic.shoe.terrain import parse_terrain

    params = TwinParams()
    cfg = load_config()
    zt = parse_terrain("stone@heel_lateral", cfg)
    models = shoe_models(params)
    t0 = time.perf_counter()
    simulate_shoe(cfg, zt, n_steps=1, params=params, models=models)
    first = time.perf_counter() - t0
    wall, run = _median_time(lambda: simulate_shoe(cfg, zt, n_steps=n_steps, params=params,
                                                   models=models), min_reps=3, min_s=1.0)
    sim_s = float(run.load.t_s[-1])
    return {"name": "shoe_10_steps", "n_bladders": len(cfg.zones), "steps": n_steps,
            "sim_s": sim_s, "wall_s": wall, "realtime_factor": sim_s * len(cfg.zones) / wall,
            "compile_s": max(0.0, first), "threads": os.cpu_count(), "target_wall_s": 10.0}


def bench_c_reference() -> dict:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None or not REFERENCE.exists():
        return {"name": "c_reference",
                "skipped": "no C compiler (gcc, cc)" if cc is None else f"no {REFERENCE}"}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "bladder"
        subprocess.run([cc, "-O2", "-ffp-contract=off", "-fopenmp", "-o", str(exe),
                        str(REFERENCE), "-lm"], check=True, capture_output=True)
        out = subprocess.run([str(exe), "time", "2", "1.0", "5"], check=True,
                             capture_output=True, text=True).stdout
        single = json.loads(out)
        out = subprocess.run([str(exe), "batch", "1000", "20", str(os.cpu_count()), "16", "0",
                              "3"], check=True, capture_output=True, text=True).stdout
        batch = json.loads(out)
    rtf = 1e9 / (single["ns_per_step"] * 20000)
    return {"name": "c_reference", "sim_s": 20.0, "wall_s": single["median_s"],
            "realtime_factor": rtf, "compile_s": 0.0, "ns_per_step": single["ns_per_step"],
            "batch_wall_s": batch["median_s"], "n_bladders": 1000}


def bench_calibrate() -> dict:
    from pneuhaptic.procedures import catalog as pr
    from pneuhaptic.workflows.calibrate import calibrate
    from pneuhaptic.workflows.calibrate_space import apply, get

    base = TwinParams()
    truth = apply(base, {"bladder.volume_uncompressed_m3": base.bladder.volume_uncompressed_m3 * 1.25,
                         "inlet.lohm": base.inlet.lohm * 1.2, "outlets.lohm": base.outlets[0].lohm * 0.85,
                         "inlet.coil_rise_time_s": base.inlet.coil_rise_time_s * 1.3,
                         "outlets.opening_time_s": base.outlets[0].opening_time_s * 1.2,
                         "bladder.heat_transfer_time_s": base.bladder.heat_transfer_time_s * 1.4})
    logs = {"force": pr.force_test(truth).frame, "volume": pr.volume_test(truth).frame,
            "flow_out": pr.outlet_flow_test(truth).frame, "flow_in": pr.inlet_flow_test(truth).frame,
            "sweep": pr.sweep_test(truth).frame}
    cal = calibrate(logs)
    fitted = {k: v for s in cal.stages for k, v in s.values.items()}
    err = {k: abs(fitted[k] / get(truth, k) - 1.0) for k in
           ("bladder.volume_uncompressed_m3", "inlet.lohm", "outlets.lohm",
            "inlet.coil_rise_time_s", "outlets.opening_time_s", "bladder.heat_transfer_time_s")}
    return {"name": "calibrate_paper_protocol", "wall_s": cal.elapsed_s,
            "samples": int(sum(len(f) for f in logs.values())), "threads": os.cpu_count(),
            "max_rel_error": max(err.values()), "worst": max(err, key=err.__getitem__),
            "residuals": cal.residuals}
def bench_device_loops(duration_s: float = 5.0) -> list[dict]:
    """The host's 1 kHz absolute-deadline loop on the wall clock (pneuhaptic run): on the twin
    in-process, and as the serial backend against ``pneuhaptic emulate --pty`` in another
    process; plus the Python cost of one sensor frame (encode + decode)."""
    from pneuhaptic.device import protocol as pr
    from pneuhaptic.device.host import SerialBackend
    from pneuhaptic.device.links import SerialLink
    from pneuhaptic.device.realtime import SimClock, WallClock, run_loop
    from pneuhaptic.device.session import build_controller, run_on, twin_backend
    from pneuhaptic.models.controller import ControllerModels

    params, models = TwinParams(), ControllerModels()
    ctrl = build_controller("C3", 8.0, params, models)
    run_loop(twin_backend(8.0, 0.01, params), ctrl, 5, SimClock())  # compile before timing
    rows = []
    twin = run_on(twin_backend(8.0, duration_s, params), ctrl, duration_s, WallClock(), models)
    rows.append({"name": "device_loop_twin", "duration_s": duration_s, **twin.timing,
                 "load_avg_1min": os.getloadavg()[0]})
    emu = subprocess.Popen([sys.executable, "-m", "pneuhaptic", "emulate", "--pty", "--json",
                            "--duration", str(duration_s + 1.0)], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    try:
        assert emu.stdout is not None  # stdout=PIPE
        path = emu.stdout.readline().strip()
        link = SerialLink(path)
        clock = WallClock()
        host = SerialBackend(link, clock, name=path)
        host.connect()
        res = run_on(host, ctrl, duration_s, clock, models)
        link.close()
        emu.communicate(timeout=120)
    finally:
        if emu.poll() is None:
            emu.kill()
    rows.append({"name": "device_loop_serial_pty", "duration_s": duration_s, **res.timing,
                 "link_events": res.events, "load_avg_1min": os.getloadavg()[0]})
    fields = dict(time_us=123456, z_um=15000, force_mn=80000, pressure_pa=40000, flow_mslpm=0,
                  valid=15, status=1, duty_seq=7, rx_errors=0, duty_in=2500, duty_out=0)
    n = 20000
    t0 = time.perf_counter()
    for i in range(n):
        pr.decode(pr.encode(pr.SENSOR, i, **fields)[:-1])
    rows.append({"name": "device_frame_python", "us_per_encode_decode": (time.perf_counter() - t0) / n * 1e6})
    return rows


def bench_export_c() -> dict | None:
    if shutil.which("cc") is None:
        return None
    from pneuhaptic.export import cost
    from pneuhaptic.export.codegen import export_controller
    from pneuhaptic.export.inloop import case_controller
    from pneuhaptic.export.verify import time_steps
    from pneuhaptic.models.controller import ControllerModels
    from pneuhaptic.workflows.cases import EvaluationCase, run_case

    params, models = TwinParams(), ControllerModels()
    frame = run_case(EvaluationCase(get_curve("C3"), 20.0), params, models).frame
    now = frame["time_s"].to_numpy()
    cols = np.column_stack([now - frame["age_s"].to_numpy(), now, frame["z_mm"], frame["force_N"],
                            frame["pressure_psi"]])
    built = case_controller("C3", 20.0, params, models).build(1000.0)
    row: dict = {"name": "export_c", "n_steps": int(now.size)}
    with tempfile.TemporaryDirectory() as tmp:
        for tag, f32 in (("double", False), ("float32", True)):
            ex = export_controller(built, 1000.0, Path(tmp) / tag, float32=f32)
            row[f"ns_per_step_{tag}"] = time_steps(ex, cols, Path(tmp) / f"b_{tag}", reps=20)
            if cost.available("valgrind"):
                row[f"x86_instructions_per_step_{tag}"] = cost.callgrind_per_step(
                    ex, cols, Path(tmp) / f"cg_{tag}")
            if f32 and cost.available("arm-none-eabi-gcc"):
                row["m4f_size_bytes"] = cost.arm_size(ex, Path(tmp) / "m4")
                if cost.available("qemu-arm"):
                    row["m4f"] = cost.arm_cycles(ex, cols[1000:3000], Path(tmp) / "m4c")
    return row
def bench_design(n: int | None = None, workers: tuple[int, ...] = (1, 2)) -> list[dict]:
    """Designs per minute of a design sweep on a Dask LocalCluster of 1 and 2 workers."""
    from distributed import Client, LocalCluster

    from pneuhaptic.studies.runner import run_sweep
    from pneuhaptic.studies.spec import parse_spec

    n = int(os.environ.get("BENCH_DESIGNS", "60")) if n is None else n
    spec = parse_spec(design_levers_lhs(n, 11))
    rows = []
    for w in workers:
        with tempfile.TemporaryDirectory() as tmp, \
                LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                             dashboard_address=None) as cluster, Client(cluster) as client:
            # warm the workers (import, compiled loops from the disk cache) outside the timing
            run_sweep(parse_spec({"levers": {"pwm_hz": [40.0]}}), Path(tmp) / "warm",
                      scheduler=client, task_designs=1)
            t0 = time.perf_counter()
            table = run_sweep(spec, Path(tmp) / "out", scheduler=client,
                              task_designs=max(1, (n + 1) // (4 * w)))
            wall = time.perf_counter() - t0
        ok = int((table["status"] == "ok").sum())
        rows.append({"name": "design_sweep", "workers": w, "n_designs": len(table), "n_ok": ok,
                     "wall_s": wall, "designs_per_min": 60.0 * len(table) / wall,
                     "s_per_design_per_worker": wall * w / len(table),
                     "median_eval_s": float(table["eval_s"].median()),
                     "median_cpu_s": float(table["cpu_s"].median()),
                     "load_average_1min": os.getloadavg()[0]})
    return rows


def design_levers_lhs(n: int, seed: int) -> dict:
    """A Latin-hypercube sweep table over every design lever (the benchmark's and docs' ranges)."""
    return {"sweep": {"sampling": "lhs", "samples": n, "seed": seed}, "levers": {
        "supply_psig": {"min": 10, "max": 30}, "exhaust_psig": {"min": -10, "max": 0},
        "inlet_lohm": {"min": 150, "max": 445, "log": True},
        "outlet_lohm": {"min": 200, "max": 570, "log": True}, "n_outlets": [1, 2, 3, 4],
        "pwm_hz": {"min": 20, "max": 150, "log": True}, "switching_scale": {"min": 0.4, "max": 1.5},
        "volume_ml": {"min": 50, "max": 90}, "stiffness_scale": {"min": 0.5, "max": 1.5}}}


def bench_design_agreement(n: int = 16, seed: int = 3) -> dict:
    """Bandwidth of the short protocol against the full one on a sample of designs.

    Each protocol identifies its own flow maps and plant; the bandwidth is the design row's
    (eq. 8, or the measured -3 dB frequency where eq. 8 is refused: ``bandwidth_source``).
    """
    from pneuhaptic.errors import PneuhapticError, PneuhapticWarning
    from pneuhaptic.studies.evaluate import PROTOCOLS, identify_flows, identify_plant, measure_bandwidth
    from pneuhaptic.studies.levers import apply_levers, lever_values
    from pneuhaptic.studies.spec import parse_spec

    base = TwinParams()
    start = lever_values(base)
    rel, rel_eq8, failed, cpu = [], [], 0, {"full": 0.0, "short": 0.0}
    sources = {"eq8": 0, "measured": 0}
    eq8_vs_measured = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        for v in parse_spec(design_levers_lhs(n, seed)).designs(start):
            p = apply_levers(base, {k: x for k, x in v.items() if x != start[k]})
            row: dict[str, Any] = {}
            for name in ("full", "short"):
                c0 = time.process_time()
                P = PROTOCOLS[name]
                try:
                    row[name] = measure_bandwidth(p, identify_flows(p, P), P, plant=identify_plant(p, P))
                except PneuhapticError:
                    row[name] = None
                cpu[name] += time.process_time() - c0
            if row["full"] is None or row["short"] is None:
                failed += 1
                continue
            full, short = row["full"], row["short"]
            sources[full["bandwidth_source"]] += 1
            rel.append(short["bandwidth_hz"] / full["bandwidth_hz"] - 1.0)
            if full["bandwidth_source"] == short["bandwidth_source"] == "eq8":
                rel_eq8.append(short["bandwidth_hz"] / full["bandwidth_hz"] - 1.0)
                eq8_vs_measured.append(full["bandwidth_measured_hz"] / full["bandwidth_hz"] - 1.0)
    r = np.abs(np.array(rel))
    m = np.array(eq8_vs_measured)
    return {"name": "design_short_vs_full", "n_designs": n + 1, "n_compared": int(r.size),
            "n_unmeasurable": failed, "bandwidth_source_full": sources,
            "max_abs_rel": float(r.max()), "median_abs_rel": float(np.median(r)),
            "n_within_3pct": int((r <= 0.03).sum()),
            "max_abs_rel_eq8_only": float(np.abs(rel_eq8).max()) if rel_eq8 else float("nan"),
            "measured_over_eq8_minus_1": {"min": float(np.nanmin(m)), "median": float(np.nanmedian(m)),
                                          "max": float(np.nanmax(m)),
                                          "n_no_crossing": int(np.isnan(m).sum())}
            if np.isfinite(m).any() else {},
            "cpu_s_per_design": {k: c / (n + 1) for k, c in cpu.items()}}


def bench_compile() -> list[dict]:
    """First-call compile time per kernel family, cold (empty cache) and warm (its cache)."""
    families = os.environ.get("BENCH_COMPILE_FAMILIES") or "all"
    with tempfile.TemporaryDirectory(prefix="pneuhaptic-compile-") as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba"),
               "PNEUHAPTIC_LOOP_DIR": str(Path(tmp) / "loops"), "PYTHONWARNINGS": "ignore"}
        passes = {}
        for label in ("cold", "warm"):
            load0 = os.getloadavg()[0]
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, str(PROBE), families], env=env, check=True,
                                 stdout=subprocess.PIPE, text=True).stdout
            rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
            passes[label] = {"process_s": time.perf_counter() - t0, "rows": rows,
                             "load_avg_1min": [load0, os.getloadavg()[0]]}
        # sizes read before the temporary folder goes
        saved = [(f.suffix, f.stat().st_size) for f in Path(tmp).rglob("*")
                 if f.suffix in (".nbi", ".nbc")]
    total = compile_rows(passes["cold"], passes["warm"])
    total[-1]["cache_entries"] = sum(suffix == ".nbc" for suffix, _ in saved)
    total[-1]["cache_mb"] = sum(size for _, size in saved) / 1e6
    return total


def compile_rows(cold: dict, warm: dict) -> list[dict]:
    """The ``compile`` rows from a cold and a warm pass of ``compile_probe.py``.

    Parameters
    ----------
    cold, warm : dict
        ``rows`` (the probe's JSON objects), ``process_s`` (the process's wall time [s]) and
        ``load_avg_1min`` (at its start and end).

    Returns
    -------
    list of dict
        One row per family and the total.
    """
    result = []
    for c, w in zip(cold["rows"], warm["rows"], strict=True):
        result.append({"name": "compile", "family": c["family"], "what": c["what"],
                       "cold_s": c["compile_s"], "cold_cpu_s": c["compile_cpu_s"],
                       "warm_s": w["compile_s"], "warm_cpu_s": w["compile_cpu_s"],
                       "specialisations": c["specialisations"],
                       "specialisations_warm": w["specialisations"],
                       "compiled_s": {k: v for k, v in c["compiled"].items() if v > 0.0},
                       "dispatchers": c["dispatchers"], "cache_hits_warm": w["cache_hits"]})
    total: dict[str, Any] = {"name": "compile", "family": "total"}
    for key in ("cold_s", "cold_cpu_s", "warm_s", "warm_cpu_s", "specialisations",
                "specialisations_warm"):
        total[key] = sum(r[key] for r in result)
    total.update({"import_s": {"cold": cold["rows"][0]["import_s"],
                               "warm": warm["rows"][0]["import_s"]},
                  "process_s": {"cold": cold["process_s"], "warm": warm["process_s"]},
                  "load_avg_1min": {"cold": cold["load_avg_1min"], "warm": warm["load_avg_1min"]},
                  "commit": _commit(), "threads": os.cpu_count()})
    return [*result, total]


def bench_compile_reproduce() -> dict:
    """``pneuhaptic reproduce --quick`` with an empty cache, then warm: the compile share."""
    row: dict = {"name": "compile_reproduce_quick"}
    with tempfile.TemporaryDirectory(prefix="pneuhaptic-reproduce-") as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba"),
               "PNEUHAPTIC_LOOP_DIR": str(Path(tmp) / "loops"), "MPLBACKEND": "Agg"}
        for label in ("cold", "warm"):
            load0 = os.getloadavg()[0]
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "pneuhaptic", "reproduce", "--quick",
                                   "--out", str(Path(tmp) / label)], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if done.returncode != 0:
                sys.stderr.write(done.stderr)
                done.check_returncode()
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            row[f"{label}_s"] = time.perf_counter() - t0
            row[f"{label}_cpu_s"] = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
            row[f"load_avg_1min_{label}"] = [load0, os.getloadavg()[0]]
    row["compile_s"] = row["cold_s"] - row["warm_s"]
    row["compile_share_of_cold"] = row["compile_s"] / row["cold_s"]
    row["compile_cpu_s"] = row["cold_cpu_s"] - row["warm_cpu_s"]
    row["commit"] = _commit()
    return row


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(Path(__file__).parent), "rev-parse", "--short",
                               "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _emit(row: dict) -> None:
    print(json.dumps(row), flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Speed benchmarks of the twin (see the module docstring for the rows).")
    parser.add_argument("--all", action="store_true",
                        help="also the long rows (shoe, calibrate, design sweep, short vs full, "
                             "device loops, export, compile times)")
    parser.add_argument("--only", metavar="NAME[,NAME]",
                        help="run only these rows (in the usual order); see --list")
    parser.add_argument("--list", action="store_true", help="print the row names and exit")
    args = parser.parse_args(argv)
    if args.list:
        for name in ROWS:
            print(f"{name}{'' if name in DEFAULT else '  (--all)'}")
        return 0
    if args.only:
        chosen = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = [n for n in chosen if n not in ROWS]
        if unknown:
            parser.error(f"--only {args.only!r}: unknown rows {unknown}; expected some of "
                         f"{list(ROWS)}")
        names = [n for n in ROWS if n in chosen]
    else:
        names = list(ROWS) if args.all else list(DEFAULT)
    print(f"load average (1 min) at start: {os.getloadavg()[0]:.2f}", file=sys.stderr)
    done: dict[str, dict] = {}
    for name in names:
        for row in ROWS[name](done):
            done[row["name"]] = row
            _emit(row)
    print(f"load average (1 min) at end: {os.getloadavg()[0]:.2f}", file=sys.stderr)
    return 0


def _single(done: dict) -> list[dict]:
    return [bench_single("closed_loop_single", 1e-3, min_s=2.0)]


def _fixed(done: dict) -> list[dict]:
    fixed = bench_single("closed_loop_fixed_50us", 50e-6, min_s=1.0)
    if "closed_loop_single" in done:
        fixed["speedup_of_event_landing"] = (done["closed_loop_single"]["realtime_factor"]
                                             / fixed["realtime_factor"])
    return [fixed]


def _c_reference(done: dict) -> list[dict]:
    c = bench_c_reference()
    if "skipped" not in c:
        if "closed_loop_single" in done:
            c["ratio_vs_c"] = done["closed_loop_single"]["realtime_factor"] / c["realtime_factor"]
        if "batch" in done:
            c["batch_ratio_vs_c"] = c["batch_wall_s"] / done["batch"]["wall_s"]
    return [c]


def _optional(fn: Callable[[], dict | None], name: str, why: str) -> Callable[[dict], list[dict]]:
    def run(done: dict) -> list[dict]:
        row = fn()
        return [row if row is not None else {"name": name, "skipped": why}]
    return run


ROWS: dict[str, Callable[[dict], list[dict]]] = {
    "closed_loop_single": _single,
    "closed_loop_fixed_50us": _fixed,
    "batch": lambda done: [bench_batch()],
    "c_reference": _c_reference,
    "shoe_10_steps": lambda done: [bench_shoe()],
    "calibrate_paper_protocol": lambda done: [bench_calibrate()],
    "design_sweep": lambda done: bench_design(),
    "design_short_vs_full": lambda done: [bench_design_agreement()],
    "device_loops": lambda done: bench_device_loops(),
    "export_c": _optional(lambda: bench_export_c(), "export_c", "no C compiler (cc)"),
    "compile": lambda done: bench_compile(),
    "compile_reproduce_quick": lambda done: [bench_compile_reproduce()],
}
"""Every row (or group of rows) in the order they run; each gets the rows run before it."""
DEFAULT = ("closed_loop_single", "closed_loop_fixed_50us", "batch", "c_reference")
"""What ``make bench`` runs."""


if __name__ == "__main__":
    sys.exit(main())
