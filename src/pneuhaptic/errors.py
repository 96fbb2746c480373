"""Exceptions for user mistakes: the CLI prints their message and exits non-zero."""

from __future__ import annotations


class PneuhapticError(Exception):
    """Base class of errors caused by user input (files, flags, parameters)."""


class ParameterError(PneuhapticError, ValueError):
    """A parameter is missing, of the wrong type or physically impossible."""


class LogFormatError(PneuhapticError, ValueError):
    """A log file cannot be read or lacks what a command needs."""


class IdentificationError(PneuhapticError, ValueError):
    """The data given cannot identify the requested model."""


class NotFittedError(PneuhapticError, AttributeError):
    """An estimator was asked for a fitted value before :meth:`fit` was called."""


class PneuhapticWarning(UserWarning):
    """Data was excluded or adjusted; the message says how much and why."""
