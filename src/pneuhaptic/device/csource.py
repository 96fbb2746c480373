"""The device's C sources: write them next to the exported controller, build them for tests.

``pneuhaptic_device.c`` and ``pneuhaptic_device.h`` (``csrc/``) are the firmware side of the
protocol (:mod:`.firmware` is their Python reference). :func:`write_device_sources` copies
them into a directory (``pneuhaptic export device --out DIR``, or the C export's directory);
:func:`build_device` compiles them with the system C compiler in strict C99 and loads them
with cffi (ABI mode), so tests drive the C device with frames from Python in device time.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

from ..errors import PneuhapticError
from ..io.atomic import write_bytes_atomic

SOURCES = ("pneuhaptic_device.c", "pneuhaptic_device.h")
"""The files written by :func:`write_device_sources`."""
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
"""Flags the C device must build with."""

CDEF = """
typedef struct { uint32_t heartbeat_timeout_us; int32_t pressure_limit_pa;
    int32_t release_margin_pa; uint16_t sample_rate_hz; uint16_t caps; uint8_t n_valves;
} pneuhaptic_dev_config;
typedef struct { int32_t z_um; int32_t force_mn; int32_t pressure_pa; int32_t flow_mslpm;
    uint8_t valid; } pneuhaptic_dev_sensors;
typedef struct { uint16_t duty_in; uint16_t duty_out; uint16_t status; } pneuhaptic_dev_valves;
typedef struct { pneuhaptic_dev_config cfg; uint8_t buf[66]; uint16_t len;
    uint8_t overflow, connected, bad_version, have_duty, limiting; uint32_t t_duty_us;
    uint16_t duty_in, duty_out, duty_seq, tx_seq;
    uint16_t err_frame, err_seq, err_stale, err_range, err_state; } pneuhaptic_dev;
uint16_t pneuhaptic_crc16(const uint8_t *data, size_t n);
void pneuhaptic_dev_default_config(pneuhaptic_dev_config *c);
void pneuhaptic_dev_init(pneuhaptic_dev *d, const pneuhaptic_dev_config *c);
size_t pneuhaptic_dev_rx(pneuhaptic_dev *d, const uint8_t *data, size_t n, uint32_t now_us,
                         uint8_t *tx, size_t tx_cap);
size_t pneuhaptic_dev_tick(pneuhaptic_dev *d, uint32_t now_us, const pneuhaptic_dev_sensors *s,
                           pneuhaptic_dev_valves *v, uint8_t *tx, size_t tx_cap);
"""


def source_dir() -> Path:
    """The directory of the packaged C sources.

    Returns
    -------
    pathlib.Path
    """
    return Path(__file__).with_name("csrc")


def write_device_sources(out_dir: str | Path) -> list[Path]:
    """Copy the device's C files into ``out_dir`` (created if missing).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Target directory (e.g. the one ``pneuhaptic export c --out`` wrote).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in SOURCES:
        write_bytes_atomic(out / name, (source_dir() / name).read_bytes())
        written.append(out / name)
    return written


def compile_device(work_dir: str | Path, cc: str = "cc") -> Path:
    """Compile the device into a shared library with :data:`CFLAGS`.

    Parameters
    ----------
    work_dir : str or pathlib.Path
        Where the sources are copied and the library is written.
    cc : str
        The C compiler.

    Returns
    -------
    pathlib.Path
        The shared library.

    Raises
    ------
    PneuhapticError
        No compiler, or the sources do not compile cleanly (the compiler's message).
    """
    work = Path(work_dir)
    src = write_device_sources(work)[0]
    lib = work / "libpneuhaptic_device.so"
    if shutil.which(cc) is None:
        raise PneuhapticError(f"C compiler {cc!r}: not found on PATH")
    cmd = [cc, *CFLAGS, "-shared", "-fPIC", str(src), "-o", str(lib)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise PneuhapticError(f"{src.name}: {cc} failed: {res.stderr.strip()}")
    return lib


def build_device(work_dir: str | Path, cc: str = "cc") -> tuple[Any, Any]:
    """Compile the device and load it with cffi (ABI mode).

    Parameters
    ----------
    work_dir : str or pathlib.Path
        Build directory.
    cc : str
        The C compiler.

    Returns
    -------
    ffi : cffi.FFI
    lib : the loaded library (``pneuhaptic_dev_*`` functions)
    """
    import cffi

    ffi = cffi.FFI()
    ffi.cdef(CDEF)
    return ffi, ffi.dlopen(str(compile_device(work_dir, cc)))
