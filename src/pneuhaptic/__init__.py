"""pneuhaptic: identify, simulate and control soft pneumatic bladder actuators.

A digital twin of the Smart Shoe bladder bench (Baum and Minor), system identification
from bench logs, sliding-mode impedance control, and the paper's evaluation.

Importing the package imports nothing else: numba and the kernels load with the modules
that use them (each kernel module takes ``njit`` from :mod:`pneuhaptic.jit`, which installs
the code cache of :mod:`pneuhaptic.codecache` first).
"""

__version__ = "0.1.0"

__all__ = ["BenchLog", "__version__"]


def __getattr__(name: str) -> object:
    """``pneuhaptic.BenchLog``, imported on first use (importing the package stays free)."""
    if name == "BenchLog":  # by name, so that the package root stays below every layer
        from importlib import import_module

        return import_module(".io.benchlog", __name__).BenchLog
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
