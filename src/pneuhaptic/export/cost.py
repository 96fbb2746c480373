"""Cost of one exported controller step: x86 instructions (callgrind) and Cortex-M4F size and
cycles (arm-none-eabi-gcc, qemu-arm).

* :func:`callgrind_per_step`: the replay harness (``templates/ph_replay.c``) under
  ``valgrind --tool=callgrind --toggle-collect=pneuhaptic_step``: instructions executed
  inside the step (and what it calls, libm included) per step.
* :func:`arm_size`: the library compiled for Cortex-M4F (``-mcpu=cortex-m4 -mthumb
  -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2``), ``arm-none-eabi-size`` of the object (code,
  with the curve and the parameters as read-only data) and of a linked image (with the
  newlib libm and soft-double routines it pulls in).
* :func:`arm_cycles`: a bare-metal harness over recorded readings, run by ``qemu-arm`` one
  instruction per block with the execution trace on; every executed instruction is looked
  up in the disassembly and costed with the Cortex-M4 timings of the ARM TRM
  (:data:`M4_CYCLES`: loads 2, taken branches 3, ``VDIV``/``VSQRT`` 14, divides 12, the rest
  1; pipelining of consecutive loads and flash wait states ignored, so it is an estimate).
  The difference of a run with ``n`` steps and one with none, over ``n``, is the cost of
  a step.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import numpy as np

from ..io.atomic import write_text_atomic
from .build import STRICT_FLAGS
from .codegen import Export

M4_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2")
"""Cortex-M4F code generation (single-precision FPU, hard-float ABI)."""
M4_CYCLES = {"ldr": 2, "str": 2, "ldrd": 3, "strd": 3, "vldr": 2, "vstr": 2, "vdiv": 14,
             "vsqrt": 14, "sdiv": 12, "udiv": 12, "vmla": 3, "vmls": 3, "vfma": 3, "vfms": 3,
             "vnmla": 3, "vnmls": 3}
"""Cycles of the Cortex-M4 instructions that take more than one (ARM Cortex-M4 TRM, tables
3-1 and 7-1; worst case of a range); multiple loads/stores 1 + N, branches 3 when taken."""
_TEMPLATES = Path(__file__).parent / "templates"


def available(tool: str) -> bool:
    """Whether ``tool`` is on PATH.

    Parameters
    ----------
    tool : str
        Executable name.

    Returns
    -------
    bool
    """
    return shutil.which(tool) is not None


def _run(cmd: list[str]) -> str:
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f"{cmd[0]}: {res.stderr.strip()[-400:]}")
    return res.stdout


def callgrind_per_step(export: Export, cols: np.ndarray, work_dir: str | Path) -> float:
    """x86 instructions per ``pneuhaptic_step`` (callgrind, libm included).

    Parameters
    ----------
    export : Export
        The exported controller.
    cols : ndarray, shape (n, 5)
        Readings (time_s, now_s, z_mm, force_N, pressure_psi) to replay.
    work_dir : str or pathlib.Path
        Build folder.

    Returns
    -------
    float
        Instructions per step.
    """
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    exe = work / "ph_replay"
    _run(["cc", *STRICT_FLAGS, "-O2", "-DPH_REPLAY_MAIN", f"-I{export.out_dir}",
          str(export.source), str(_TEMPLATES / "ph_replay.c"), "-o", str(exe), "-lm"])
    data = work / "cols.f64"
    np.ascontiguousarray(cols, dtype=np.float64).tofile(data)
    out = work / "callgrind.out"
    _run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
          "--toggle-collect=pneuhaptic_step", str(exe), str(data), "1"])
    m = re.search(r"^(?:summary|totals):\s+(\d+)", out.read_text(), re.M)
    if m is None:
        raise RuntimeError(f"{out}: no callgrind summary")
    return int(m.group(1)) / cols.shape[0]


def arm_size(export: Export, work_dir: str | Path) -> dict:
    """Cortex-M4F code and data size of the library [bytes].

    Parameters
    ----------
    export : Export
        The exported controller (the float32 build is the M4F's).
    work_dir : str or pathlib.Path
        Build folder.

    Returns
    -------
    dict
        ``object`` and ``linked`` (a minimal image with libm), each ``text`` (code and
        read-only data: the curve and parameters), ``data``, ``bss``; and
        ``state_bytes``, the size of ``pneuhaptic_state``.
    """
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    obj = work / "pneuhaptic_ctrl_m4.o"
    _run(["arm-none-eabi-gcc", *M4_FLAGS, *STRICT_FLAGS, "-c", str(export.source), "-o", str(obj)])
    elf = _arm_harness(export, work, np.zeros((1, 5)), n_steps=1)

    def size(path: Path) -> dict:
        line = _run(["arm-none-eabi-size", str(path)]).splitlines()[1].split()
        return {"text": int(line[0]), "data": int(line[1]), "bss": int(line[2])}

    real = 4 if export.float32 else 8
    from ..control.force_step import FORCE_STATE

    return {"object": size(obj), "linked": size(elf), "state_bytes": FORCE_STATE.size * real + 4}


def _arm_harness(export: Export, work: Path, cols: np.ndarray, n_steps: int) -> Path:
    rows = ",\n".join("{" + ", ".join(float(v).hex() for v in r) + "}" for r in cols)
    data = work / f"ph_data_{n_steps}.h"
    write_text_atomic(data, f"static const double PH_COLS[{cols.shape[0]}][5] = {{\n{rows}\n}};\n"
                    f"#define PH_N {n_steps}\n")
    src = work / "ph_arm_main.c"
    write_text_atomic(src, _ARM_MAIN)
    elf = work / f"ph_arm_{n_steps}.elf"
    _run(["arm-none-eabi-gcc", *M4_FLAGS, "-std=c99", "-ffp-contract=off", "-nostartfiles",
          "--specs=nosys.specs", f"-I{export.out_dir}", f"-include{data}", str(src),
          str(export.source), "-lm", "-o", str(elf)])
    return elf


_ARM_MAIN = r"""
#include "pneuhaptic_ctrl.h"
/* bare-metal harness for qemu-arm (Linux user mode): step over PH_COLS, exit by syscall */
volatile ph_real ph_sink;
void _start(void);
static void ph_exit(int code)
{
    register int r0 __asm__("r0") = code;
    register int r7 __asm__("r7") = 1;
    __asm__ volatile("svc 0" : : "r"(r0), "r"(r7));
    for (;;) {
    }
}
void _start(void)
{
    pneuhaptic_state s;
    pneuhaptic_meas m;
    pneuhaptic_cmd c;
    int k;
    pneuhaptic_init(&s);
    for (k = 0; k < PH_N; k++) {
        m.seq = (uint32_t)k;
        m.time_s = PH_COLS[k][0];
        m.now_s = PH_COLS[k][1];
        m.z_mm = (ph_real)PH_COLS[k][2];
        m.force_N = (ph_real)PH_COLS[k][3];
        m.pressure_psi = (ph_real)PH_COLS[k][4];
        pneuhaptic_step(&s, &m, &c);
        ph_sink = c.duty_in_pct + c.duty_out_pct;
    }
    ph_exit(0);
}
"""


def _cost(mnemonic: str, operands: str, taken: bool) -> int:
    base = mnemonic.split(".")[0]
    for suffix in ("eq", "ne", "cs", "cc", "mi", "pl", "hi", "ls", "ge", "lt", "gt", "le"):
        if base.endswith(suffix) and base[:-2] in ("b", "bx", "bl", "ldr", "str", "mov", "add"):
            base = base[:-2]
    if base in ("push", "pop", "ldm", "stm", "ldmia", "stmia", "stmdb", "vpush", "vpop",
                "vldmia", "vstmia", "vstmdb", "vldm", "vstm"):
        regs = operands[operands.find("{") + 1: operands.find("}")]
        n = 0
        for part in regs.split(","):
            lo_hi = re.findall(r"\d+", part)
            n += int(lo_hi[1]) - int(lo_hi[0]) + 1 if "-" in part and len(lo_hi) == 2 else 1
        return 1 + n + (3 if base == "pop" and "pc" in regs else 0)
    if base.startswith(("ldr", "str")) and base not in M4_CYCLES:
        return 2
    if base in ("b", "bl", "blx", "bx", "cbz", "cbnz", "tbb", "tbh"):
        return 3 if taken else 1
    return M4_CYCLES.get(base, 1)


def _trace_cycles(elf: Path, work: Path) -> tuple[int, int]:
    dis: dict[int, tuple[str, str, int]] = {}
    for line in _run(["arm-none-eabi-objdump", "-d", str(elf)]).splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+([0-9a-f]{4})(?: ([0-9a-f]{4}))?\s+(\S+)\s*(.*)", line)
        if m:
            size = 4 if m.group(3) else 2
            dis[int(m.group(1), 16)] = (m.group(4), m.group(5), size)
    log = work / f"{elf.stem}.trace"
    _run(["qemu-arm", "-cpu", "max", "-singlestep", "-d", "nochain,exec", "-D", str(log),
          str(elf)])
    pcs = [int(m.group(1), 16) for m in
           re.finditer(r"^Trace \d+: \S+ \[[0-9a-f]+/([0-9a-f]+)/", log.read_text(), re.M)]
    log.unlink()
    counts: Counter = Counter()
    for pc, nxt in zip(pcs, pcs[1:] + [0], strict=True):
        ins = dis.get(pc)
        if ins is None:
            counts[("?", "", False)] += 1
            continue
        counts[(ins[0], ins[1], nxt != pc + ins[2])] += 1
    cycles = sum(n * _cost(mn, ops, taken) for (mn, ops, taken), n in counts.items())
    return len(pcs), cycles


def arm_cycles(export: Export, cols: np.ndarray, work_dir: str | Path, *,
               clock_hz: float = 168e6) -> dict:
    """Estimated Cortex-M4F instructions and cycles per step (module doc).

    Parameters
    ----------
    export : Export
        The exported controller (float32 for the M4F's FPU).
    cols : ndarray, shape (n, 5)
        Readings (time_s, now_s, z_mm, force_N, pressure_psi) to step over.
    work_dir : str or pathlib.Path
        Build folder.
    clock_hz : float
        Core clock [Hz] for the load figures.

    Returns
    -------
    dict
        ``instructions_per_step``, ``cycles_per_step`` (the estimate), ``us_per_step`` at
        ``clock_hz`` and ``load_1khz``, ``load_10khz``: the fraction of the core a step at
        1 and 10 kHz takes.
    """
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    n = cols.shape[0]
    i1, c1 = _trace_cycles(_arm_harness(export, work, cols, n), work)
    i0, c0 = _trace_cycles(_arm_harness(export, work, cols, 0), work)
    ins, cyc = (i1 - i0) / n, (c1 - c0) / n
    return {"instructions_per_step": ins, "cycles_per_step": cyc,
            "us_per_step": cyc / clock_hz * 1e6, "clock_mhz": clock_hz / 1e6,
            "load_1khz": cyc * 1e3 / clock_hz, "load_10khz": cyc * 1e4 / clock_hz}
