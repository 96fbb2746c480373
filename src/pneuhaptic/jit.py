"""numba's ``njit`` and ``prange`` for the package's kernels, with the code cache installed.

Every module of pneuhaptic that defines a kernel takes ``njit`` (and ``prange``) from here
instead of from numba (``tests/test_architecture.py`` keeps it so). Importing this module
first runs :func:`pneuhaptic.codecache.install`, so every ``@njit(cache=True)`` function
of the package is decorated with numba's disk cache keyed on all the sources it compiles
in, whichever module is imported first; ``import pneuhaptic`` alone (the command line's
``--help``) imports neither numba nor a kernel.
"""

from __future__ import annotations

from numba import njit, prange

from .codecache import install

install()

__all__ = ["njit", "prange"]
