r"""Replay logs through the exported C library and the Python kernel alike.

A log of an evaluation run (``pneuhaptic evaluate --out``) holds, at every control sample,
the readings the controller got (``time_s`` the controller's clock, ``age_s``, ``z_mm``,
``force_N``, ``pressure_psi`` gauge, float64) and the duties it commanded
(``cmd_duty_in_pct``, ``cmd_duty_out_pct``). :func:`verify_log` feeds the readings to the
C library (``pneuhaptic_step``: ``time_s = t - age``, ``now_s = t``) and to the Python
kernel :func:`~pneuhaptic.control.force_step.force_tracking_step` with the C's own unit
conversion (``z = z_mm / 1e3``, ``P = psi * PA_PER_PSI``, ``age = now - time``), step by
step, each free-running from its initial state, and compares the duties and the status.

Branch ties. The C build with ``-DPNEUHAPTIC_PROBE`` records at every step the smallest
relative distance ``|a - b| / max(|a|, |b|)`` of a branch quantity ``a`` to its threshold
``b``. A step where it is within the tie tolerance is a branch tie: the two sides may take
different branches for a rounding difference. Ties are counted; at a tie step the C state
is set to the Python kernel's (a resync, counted) so that one tie does not propagate, and
its duties are not counted in the maximum difference. The double build is compared with
tolerance ``1e-9`` over the quantities carrying state (those of the readings alone are
computed identically on both sides) and must give identical duties and status elsewhere.

Float32. The single-precision build (for an FPU without doubles) differs by rounding. The
bound :func:`float32_bound` on the duty difference at each step outside ties (tolerances
:data:`TIE_F32_INPUT`, :data:`TIE_F32_STATE`) is derived there; a step above it fails.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..control.force_step import FORCE_STATE, force_tracking_step
from ..control.signals import CMD, MEAS, C, M
from ..control.smc import initial_force_state
from ..errors import LogFormatError, PneuhapticError
from ..jit import njit
from ..units import PA_PER_PSI
from .bounds import float32_bound
from .build import CController, load
from .codegen import Export

TIE_F64 = 1e-9
"""Relative distance to a threshold within which a double step is a branch tie [-], for
the quantities carrying state (those of the readings alone are computed identically)."""
TIE_F32_INPUT = 1e-6
"""The same for the float32 build, quantities of the readings alone [-]: 16 float32
roundings (2^-24 each), more than their conversions (mm -> m, psi -> Pa -> psia) make."""
TIE_F32_STATE = 2e-3
"""The same for the float32 build, quantities carrying state [-]: the error of the
filtered force error relative to the dead zone, ``(2 / alpha + 4) u F_max / deadzone``
(:func:`float32_bound`; 1.3e-3 on C3's table with the 40 Hz filter at 1 kHz), rounded up."""
REQUIRED = ("time_s", "age_s", "z_mm", "force_N", "pressure_psi", "cmd_duty_in_pct",
            "cmd_duty_out_pct")
"""Log columns a replay needs."""


_N_MEAS, _N_CMD = MEAS.size, CMD.size


@njit(cache=True)
def _replay(params, state0, now, t_meas, z_mm, force, psi, res, states):  # pragma: no cover
    state = state0.copy()
    meas = np.zeros(_N_MEAS)
    out = np.zeros(_N_CMD)
    for k in range(now.size):
        meas[M.Z_M] = z_mm[k] / 1e3
        meas[M.FORCE_N] = force[k]
        meas[M.PRESSURE_PA] = psi[k] * PA_PER_PSI
        meas[M.FLOW_SLPM] = 0.0
        meas[M.AGE_S] = now[k] - t_meas[k]
        for j in range(_N_CMD):
            out[j] = 0.0
        out[C.DUTY_IN] = math.nan
        out[C.DUTY_OUT] = math.nan
        force_tracking_step(now[k], meas, params, state, out)
        res[k, 0] = out[C.DUTY_IN] * 100.0
        res[k, 1] = out[C.DUTY_OUT] * 100.0
        res[k, 2] = out[C.STATUS]
        res[k, 3] = out[C.Q_DES_M3S]
        states[k, :] = state


def python_replay(params: np.ndarray, now_s: np.ndarray, time_s: np.ndarray, z_mm: np.ndarray,
                  force_n: np.ndarray, pressure_psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Python kernel over a sequence of readings, from its initial state.

    Parameters
    ----------
    params : ndarray
        The controller's parameter array.
    now_s, time_s : ndarray, shape (n,)
        Controller clock and sample times [s].
    z_mm, force_n, pressure_psi : ndarray, shape (n,)
        Compression [mm], force [N], gauge pressure [psi].

    Returns
    -------
    res : ndarray, shape (n, 4)
        Inlet and outlet duty [%], status and desired flow [m^3/s] per step.
    states : ndarray, shape (n, FORCE_STATE.size)
        The state after each step.
    """
    n = now_s.size
    res = np.zeros((n, 4))
    states = np.zeros((n, FORCE_STATE.size))
    cols = [np.ascontiguousarray(a, float) for a in (now_s, time_s, z_mm, force_n, pressure_psi)]
    _replay(np.asarray(params, float), initial_force_state(), cols[0], cols[1], cols[2],
            cols[3], cols[4], res, states)
    return res, states


@dataclass
class Replay:
    """What :func:`verify_log` measured on one log.

    Attributes
    ----------
    log : str
        The log's path.
    n_steps : int
        Control samples replayed.
    n_branch_ties : int
        Steps at a branch tie (within the tie tolerance of a threshold).
    n_resyncs : int
        Tie steps at which the C output differed (its state then set to the kernel's).
    max_abs_duty_diff_pct : float
        Largest duty difference C - Python outside ties [% duty].
    max_bound_pct : float
        Largest bound on it over those steps [% duty] (0 for double; float32:
        :func:`float32_bound`).
    n_over_bound : int
        Steps outside ties where the difference exceeds its bound.
    status_mismatches : int
        Steps outside ties whose status differs.
    log_replay_max_diff_pct : float
        Largest difference of the Python replay from the log's commanded duties [% duty]
        (the readings pass through the log's mm/psi columns, so a difference of a few
        ulp, or at a branch tie more, is expected).
    ns_per_step : float
        Wall time of one C step, replaying the log in a C loop [ns].
    """

    log: str
    n_steps: int
    n_branch_ties: int
    n_resyncs: int
    max_abs_duty_diff_pct: float
    max_bound_pct: float
    n_over_bound: int
    status_mismatches: int
    log_replay_max_diff_pct: float
    ns_per_step: float


def read_replay_log(path: str | Path) -> pd.DataFrame:
    """A log's replay columns (:data:`REQUIRED`), float64, as written.

    Parameters
    ----------
    path : str or pathlib.Path
        ``.parquet`` or ``.csv`` log of an evaluation run.

    Returns
    -------
    pandas.DataFrame
    """
    p = Path(path)
    if not p.is_file():
        raise LogFormatError(f"{p}: no such log")
    try:
        frame = pd.read_parquet(p) if p.suffix == ".parquet" else pd.read_csv(p, comment="#")
    except Exception as exc:  # a file that is not a log: one line, not a traceback
        raise LogFormatError(f"{p}: cannot read it as a log ({exc})") from None
    missing = [c for c in REQUIRED if c not in frame.columns]
    if missing:
        raise LogFormatError(f"{p}: no column(s) {missing}; a replay needs the readings as the "
                             "controller got them and its commanded duties, as written by "
                             "`pneuhaptic evaluate --out`")
    return frame[list(REQUIRED)].astype(float)


def _diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.abs(a - b)
    both_nan = np.isnan(a) & np.isnan(b)
    d[both_nan] = 0.0
    d[np.isnan(d)] = np.inf
    return d


def time_steps(export: Export, cols: np.ndarray, work_dir: str | Path, reps: int = 5) -> float:
    """Wall time of one C step replaying ``cols`` in a C loop (best of ``reps``) [ns].

    Parameters
    ----------
    export : Export
        The exported controller.
    cols : ndarray, shape (n, 5)
        Rows of (time_s, now_s, z_mm, force_N, pressure_psi).
    work_dir : str or pathlib.Path
        Build folder.
    reps : int
        Repetitions.

    Returns
    -------
    float
    """
    import cffi

    from .build import STRICT_FLAGS, _cc, _run, source_tag

    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    harness = Path(__file__).parent / "templates" / "ph_replay.c"
    lib = work / f"libph_replay_{source_tag(export)}.so"
    _run([_cc("cc"), *STRICT_FLAGS, "-O2", "-shared", "-fPIC", f"-I{export.out_dir}",
          str(export.source), str(harness), "-o", str(lib), "-lm"], str(harness))
    ffi = cffi.FFI()
    real = "float" if export.float32 else "double"
    ffi.cdef(f"double ph_replay(const double *cols, long n, long reps, {real} *out);")
    h = ffi.dlopen(str(lib))
    data = np.ascontiguousarray(cols, dtype=np.float64)
    ptr = ffi.cast("double *", data.ctypes.data)
    n = data.shape[0]
    best = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        h.ph_replay(ptr, n, 1, ffi.NULL)
        best = min(best, time.perf_counter() - t0)
    return best / max(n, 1) * 1e9


def verify_log(export: Export, path: str | Path, work_dir: str | Path,
               cc: CController | None = None) -> Replay:
    """Replay one log through the C library and the Python kernel (module doc).

    Parameters
    ----------
    export : Export
        The exported controller (its parameters run the Python kernel too).
    path : str or pathlib.Path
        An evaluation log with :data:`REQUIRED` columns.
    work_dir : str or pathlib.Path
        Build folder.
    cc : CController, optional
        A probe build of the library to reuse.

    Returns
    -------
    Replay
    """
    frame = read_replay_log(path)
    now = frame["time_s"].to_numpy()
    t_meas = now - frame["age_s"].to_numpy()
    z, f, p = (frame[c].to_numpy() for c in ("z_mm", "force_N", "pressure_psi"))
    res, states = python_replay(export.params, now, t_meas, z, f, p)
    logged = np.column_stack([frame["cmd_duty_in_pct"], frame["cmd_duty_out_pct"]])
    log_diff = float(np.max(_diff(res[:, :2], logged))) if len(frame) else 0.0
    cc = load(export, work_dir, probe=True) if cc is None else cc
    cc.reset()
    tol_state = TIE_F32_STATE if export.float32 else TIE_F64
    tol_input = TIE_F32_INPUT if export.float32 else -1.0
    allowed = (float32_bound(export.params, z, p, f, res, states) if export.float32
               else np.zeros((now.size, 2)))
    dtype = np.float32 if export.float32 else np.float64
    ties = resyncs = mismatches = over_bound = 0
    worst = worst_bound = 0.0
    for k in range(now.size):
        cc.probe_reset()
        d_in, d_out, status = cc.step(k, t_meas[k], now[k], z[k], f[k], p[k])
        diff = max(_diff(np.array([d_in, d_out]), res[k, :2]))
        over = np.array([d_in, d_out]) - res[k, :2]
        excess = float(np.max(np.abs(over) - allowed[k])) if np.all(np.isfinite(over)) else np.inf
        if cc.probe_min(1) <= tol_state or cc.probe_min(0) <= tol_input:
            ties += 1
            if excess > 0.0 or status != int(res[k, 2]):
                resyncs += 1
                cc.x[:] = states[k].astype(dtype)
            continue
        worst = max(worst, float(diff))
        worst_bound = max(worst_bound, float(np.max(allowed[k])))
        over_bound += int(excess > 0.0)
        mismatches += int(status != int(res[k, 2]))
    cols = np.column_stack([t_meas, now, z, f, p])
    ns = time_steps(export, cols, work_dir)
    return Replay(str(path), int(now.size), ties, resyncs, worst, worst_bound, over_bound,
                  mismatches, log_diff, ns)


def verify(export: Export, logs: list[str | Path], work_dir: str | Path) -> dict:
    """Replay every log; the totals and each log's figures.

    Parameters
    ----------
    export : Export
        The exported controller.
    logs : list of str or pathlib.Path
        Evaluation logs of the same controller.
    work_dir : str or pathlib.Path
        Build folder.

    Returns
    -------
    dict
        ``n_steps``, ``n_branch_ties``, ``n_resyncs``, ``max_abs_duty_diff_pct``,
        ``ns_per_step`` (mean over the logs), ``status_mismatches``, ``max_bound_pct`` and
        ``n_over_bound`` (the allowed difference: 0 for double, :func:`float32_bound` for
        float32), ``log_replay_max_diff_pct``, ``precision``, ``tie_tolerance``, ``ok`` and
        ``logs`` (one dict per log).
    """
    if not logs:
        raise PneuhapticError("export verify: no log given")
    cc = load(export, work_dir, probe=True)
    reps = [verify_log(export, p, work_dir, cc) for p in logs]
    out: dict[str, Any] = {
        "n_steps": sum(r.n_steps for r in reps),
        "n_branch_ties": sum(r.n_branch_ties for r in reps),
        "n_resyncs": sum(r.n_resyncs for r in reps),
        "max_abs_duty_diff_pct": max(r.max_abs_duty_diff_pct for r in reps),
        "ns_per_step": float(np.mean([r.ns_per_step for r in reps])),
        "status_mismatches": sum(r.status_mismatches for r in reps),
        "max_bound_pct": max(r.max_bound_pct for r in reps),
        "n_over_bound": sum(r.n_over_bound for r in reps),
        "log_replay_max_diff_pct": max(r.log_replay_max_diff_pct for r in reps),
        "precision": "float32" if export.float32 else "double",
        "tie_tolerance": ({"inputs": TIE_F32_INPUT, "state": TIE_F32_STATE} if export.float32
                          else {"inputs": None, "state": TIE_F64}),
    }
    out["ok"] = bool(out["n_over_bound"] == 0 and out["status_mismatches"] == 0)
    out["logs"] = [asdict(r) for r in reps]
    return out
