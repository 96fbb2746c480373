"""Command-line interface: ``pneuhaptic <command> ...``."""

from .app import build_parser, main

__all__ = ["build_parser", "main"]
