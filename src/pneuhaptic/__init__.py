"""pneuhaptic: identify, simulate and control soft pneumatic bladder actuators.

A digital twin of the Smart Shoe bladder bench (Baum and Minor), system identification
from bench logs, sliding-mode impedance control, and the paper's evaluation.
"""

__version__ = "0.1.0"
