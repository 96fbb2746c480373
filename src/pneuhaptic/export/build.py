"""Compile an exported controller with the system C compiler and load it with cffi.

:func:`check_compiles` compiles ``pneuhaptic_ctrl.c`` as a firmware author would, with
:data:`STRICT_FLAGS` (strict C99, every warning an error, no fused multiply-add);
:func:`load` builds a shared library with the same flags plus ``-O2 -fPIC`` (optionally the
branch-tie probe, ``-DPNEUHAPTIC_PROBE``) and opens it with cffi's ABI mode, returning a
:class:`CController` that steps it from Python.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from ..control.force_step import FORCE_STATE
from ..errors import PneuhapticError
from .codegen import Export

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off")
"""The flags the exported library must compile with."""

_CDEF = """
typedef struct { uint32_t seq; double time_s; double now_s; REAL z_mm; REAL force_N;
    REAL pressure_psi; } pneuhaptic_meas;
typedef struct { uint32_t seq; REAL duty_in_pct; REAL duty_out_pct; REAL q_des_lpm;
    REAL force_des_N; uint32_t status; } pneuhaptic_cmd;
typedef struct { REAL x[NSTATE]; uint32_t last_seq; } pneuhaptic_state;
void pneuhaptic_init(pneuhaptic_state *s);
void pneuhaptic_step(pneuhaptic_state *s, const pneuhaptic_meas *m, pneuhaptic_cmd *c);
void pneuhaptic_reset_latch(pneuhaptic_state *s);
"""
_PROBE_CDEF = "void pneuhaptic_probe_reset(void);\ndouble pneuhaptic_probe_min(int kind);\n"


def source_tag(export: Export) -> str:
    """A short hash of the exported source: a library's file name, since a process cannot
    open two different libraries under one path (``dlopen`` returns the first).

    Parameters
    ----------
    export : Export
        The exported controller.

    Returns
    -------
    str
        12 hexadecimal digits.
    """
    return hashlib.sha256(export.source.read_bytes()).hexdigest()[:12]


def _cc(cc: str) -> str:
    if shutil.which(cc) is None:
        raise PneuhapticError(f"C compiler {cc!r}: not found on PATH (install gcc or clang)")
    return cc


def _run(cmd: list[str], what: str) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise PneuhapticError(f"{what}: {cmd[0]} failed: {res.stderr.strip()}")


def check_compiles(export: Export, work_dir: str | Path, cc: str = "cc") -> Path:
    """Compile the library to an object file with :data:`STRICT_FLAGS`.

    Parameters
    ----------
    export : Export
        The exported controller.
    work_dir : str or pathlib.Path
        Folder for the object file.
    cc : str
        The C compiler.

    Returns
    -------
    pathlib.Path
        The object file.
    """
    obj = Path(work_dir) / "pneuhaptic_ctrl.o"
    obj.parent.mkdir(parents=True, exist_ok=True)
    _run([_cc(cc), *STRICT_FLAGS, "-O2", "-c", str(export.source), "-o", str(obj)],
         str(export.source))
    return obj


class CController:
    """A compiled exported controller, stepped from Python through cffi.

    Parameters
    ----------
    ffi, lib : cffi objects
        The FFI and the opened library.
    float32 : bool
        Whether the library computes in single precision.
    probe : bool
        Whether it was built with the branch-tie probe.
    """

    def __init__(self, ffi: Any, lib: Any, float32: bool, probe: bool) -> None:
        self.ffi, self.lib, self.float32, self.probe = ffi, lib, float32, probe
        self.state = ffi.new("pneuhaptic_state *")
        self.meas = ffi.new("pneuhaptic_meas *")
        self.cmd = ffi.new("pneuhaptic_cmd *")
        self._x = np.frombuffer(ffi.buffer(self.state.x),
                                dtype=np.float32 if float32 else np.float64)
        lib.pneuhaptic_init(self.state)

    def reset(self) -> None:
        """``pneuhaptic_init``: the initial state."""
        self.lib.pneuhaptic_init(self.state)

    @property
    def x(self) -> np.ndarray:
        """The kernel state (layout ``FORCE_STATE``), a view: writing it sets the C state."""
        return self._x

    def step(self, seq: int, time_s: float, now_s: float, z_mm: float, force_n: float,
             pressure_psi: float) -> tuple[float, float, int]:
        """One ``pneuhaptic_step``.

        Parameters
        ----------
        seq : int
            Sequence number.
        time_s, now_s : float
            Sample time and controller clock [s].
        z_mm, force_n, pressure_psi : float
            Compression [mm], force [N], gauge pressure [psi].

        Returns
        -------
        duty_in_pct, duty_out_pct : float
            Commanded duties [%].
        status : int
            Status bits.
        """
        m = self.meas
        m.seq = seq & 0xFFFFFFFF
        m.time_s, m.now_s = time_s, now_s
        m.z_mm, m.force_N, m.pressure_psi = z_mm, force_n, pressure_psi
        self.lib.pneuhaptic_step(self.state, m, self.cmd)
        c = self.cmd
        return c.duty_in_pct, c.duty_out_pct, int(c.status)

    def probe_min(self, kind: int) -> float:
        """Smallest relative distance of a branch quantity to its threshold since the last
        :meth:`probe_reset` [-] (probe builds only; exact equality is not counted).

        Parameters
        ----------
        kind : {0, 1}
            0: quantities of the current readings alone (a double replay computes them
            identically on both sides); 1: quantities that carry the controller's state.
        """
        return float(self.lib.pneuhaptic_probe_min(kind))

    def probe_reset(self) -> None:
        """Restart the probe (probe builds only)."""
        self.lib.pneuhaptic_probe_reset()


def load(export: Export, work_dir: str | Path, *, probe: bool = False, cc: str = "cc",
         opt: str = "-O2") -> CController:
    """Compile the library as a shared object and open it.

    Parameters
    ----------
    export : Export
        The exported controller.
    work_dir : str or pathlib.Path
        Folder for the shared object.
    probe : bool
        Build with the branch-tie probe (``-DPNEUHAPTIC_PROBE``).
    cc : str
        The C compiler.
    opt : str
        Optimisation flag.

    Returns
    -------
    CController
    """
    import cffi

    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    lib_path = work / f"libpneuhaptic_ctrl{'_probe' if probe else ''}_{source_tag(export)}.so"
    cmd = [_cc(cc), *STRICT_FLAGS, opt, "-shared", "-fPIC", str(export.source), "-o",
           str(lib_path), "-lm"]
    if probe:
        cmd.insert(1, "-DPNEUHAPTIC_PROBE")
    _run(cmd, str(export.source))
    ffi = cffi.FFI()
    real = "float" if export.float32 else "double"
    ffi.cdef(_CDEF.replace("REAL", real).replace("NSTATE", str(FORCE_STATE.size))
             + (_PROBE_CDEF if probe else ""))
    return CController(ffi, ffi.dlopen(str(lib_path)), export.float32, probe)
