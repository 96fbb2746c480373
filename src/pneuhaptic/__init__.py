"""pneuhaptic: identify, simulate and control soft pneumatic bladder actuators.

A digital twin of the Smart Shoe bladder bench (Baum and Minor), system identification
from bench logs, sliding-mode impedance control, and the paper's evaluation.
"""

__version__ = "0.1.0"

from .codecache import install as _install_code_cache

# before any module defines a kernel: numba's disk cache of pneuhaptic's kernels is keyed on
# every source of the package they import, not only their own file (see codecache)
_install_code_cache()
