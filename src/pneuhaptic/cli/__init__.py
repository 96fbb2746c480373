"""Command-line interface: ``pneuhaptic <command> ...``."""

from .main import main

__all__ = ["main"]
