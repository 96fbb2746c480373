"""The cost of a design sweep, estimated from its spec before any design is built.

A sweep's memory grows with its number of designs: each is a lever dict and an id while
the sweep is planned (:meth:`~pneuhaptic.studies.spec.SweepSpec.designs`; measured with
``tracemalloc`` at 0.85-0.98 kB per design for 2,500-20,000 designs), and a 36-column row of
the result table, held in the store's parts, the table and the spec's selection. The
estimate takes 2.5 kB per design plus the 0.5 GB of a worker's loaded libraries, so 1e8
Latin-hypercube samples (which grew to 14.5 GB before this check) are refused within a
second at the default 4 GB budget. Time: :data:`CPU_S_PER_DESIGN` CPU seconds per design
(the example spec's measured figure, one tracked case) times the tracked cases (an upper
bound: the whole figure counted per case), per worker.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .spec import SweepSpec

BYTES_PER_DESIGN = 2500.0
"""Estimated memory per design [bytes] (module docstring)."""
BASE_BYTES = 0.5e9
"""Memory of the process before any design [bytes]."""
CPU_S_PER_DESIGN = 1.1
"""CPU time of one design on the short protocol with one tracked case [s] (measured
0.98-1.14 CPU-s per design over 1,001 designs of ``examples/design_lhs.toml``,
``docs/design.md``; 398 MB peak RSS there, within :data:`BASE_BYTES`)."""


@dataclass(frozen=True)
class SweepBudget:
    """What a sweep will take.

    Attributes
    ----------
    n_designs : int
        Designs, the starting one included (before duplicates are removed: an upper bound).
    memory_bytes : float
        Estimated peak memory [bytes].
    cpu_s : float
        Estimated CPU time [s].
    wall_s : float
        Estimated wall time on ``jobs`` workers [s].
    """

    n_designs: int
    memory_bytes: float
    cpu_s: float
    wall_s: float


def count_designs(spec: SweepSpec) -> int:
    """The number of designs of ``spec`` without building them (the starting design
    included; duplicates not removed, so an upper bound).

    Parameters
    ----------
    spec : SweepSpec

    Returns
    -------
    int
    """
    if spec.sampling == "grid":
        return 1 + math.prod(len(lv.values) if lv.values else lv.num for lv in spec.levers)
    return 1 + int(spec.samples)


def estimate(spec: SweepSpec, jobs: int = 1) -> SweepBudget:
    """Memory and time of a sweep (module docstring).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    jobs : int
        Workers.

    Returns
    -------
    SweepBudget
    """
    n = count_designs(spec)
    cases = max(1, len(spec.tracking.curves) * len(spec.tracking.rates_mm_s))
    cpu = n * CPU_S_PER_DESIGN * cases
    return SweepBudget(n_designs=n, memory_bytes=BASE_BYTES + n * BYTES_PER_DESIGN, cpu_s=cpu,
                       wall_s=cpu / max(1, int(jobs)))


__all__ = ["BASE_BYTES", "BYTES_PER_DESIGN", "CPU_S_PER_DESIGN", "SweepBudget",
           "count_designs", "estimate"]
