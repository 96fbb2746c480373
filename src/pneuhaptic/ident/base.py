"""The estimator contract shared by every estimator in :mod:`pneuhaptic.ident`.

``__init__`` stores hyperparameters only; ``fit(...)`` returns ``self``; fitted values end
in ``_``; ``predict`` and ``score`` work on data; ``model_`` is the frozen value in
:mod:`pneuhaptic.models` that controllers consume; ``save`` writes it as JSON and ``load``
reads a saved model back as that value (both here, once, for every estimator);
``repr`` shows the hyperparameters and, once fitted, the fitted summary.
Asking an unfitted estimator for any fitted value raises
:class:`~pneuhaptic.errors.NotFittedError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Generic, NoReturn, Protocol, TypeVar, Union, cast

from ..errors import LogFormatError, NotFittedError
from ..io.atomic import write_json_atomic

if TYPE_CHECKING:
    import pandas as pd

    from ..io.benchlog import BenchLog

LogInput = Union[str, Path, "pd.DataFrame", "BenchLog"]
"""What an estimator's ``fit_log`` (and ``compare``) reads: a log file, a DataFrame in the log
convention, or a :class:`~pneuhaptic.io.benchlog.BenchLog`."""

DEFAULT_SOURCE = "log"
"""The ``source`` an estimator's ``fit`` names when none is given: :func:`as_frame` then
takes the log's own name (its file)."""

_M = TypeVar("_M")  # an estimator's fitted value: its model_, a frozen dataclass in models/


class _JsonModel(Protocol):
    def to_json_dict(self) -> dict[str, Any]: ...


class Estimator(Generic[_M]):
    """Base of the estimators: any missing public attribute ending in ``_`` (a fitted
    value) raises :class:`~pneuhaptic.errors.NotFittedError` instead of ``AttributeError``;
    the saved form of the fit is that of ``model_`` (:meth:`to_json_dict`, :meth:`save`,
    :meth:`load`).

    An estimator names its fitted value's type twice: as the type argument
    (``class VolumeModel(Estimator[VolumeFit])``, for the type checker) and as
    :attr:`model_type` (for :meth:`load` at run time).

    Attributes
    ----------
    model_type : type
        The frozen value in :mod:`pneuhaptic.models` that ``model_`` is and :meth:`load`
        builds (its ``load(path)`` reads a file :meth:`save` wrote); set by each estimator.
    """

    model_type: ClassVar[type[Any]]
    fit_columns: ClassVar[tuple[str, ...] | None] = None
    """Log columns :meth:`fit_log` hands to ``fit`` as arrays, in order; None: ``fit`` takes
    the log's frame (and :meth:`log_columns` says what it must hold)."""
    if TYPE_CHECKING:  # each estimator defines it: a property, or an attribute fit sets
        @property
        def model_(self) -> _M: ...

    def __getattr__(self, name: str) -> NoReturn:
        if name.endswith("_") and not name.startswith("_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted yet ({name} is set "
                                 "by fit); call fit first")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def log_columns(self) -> list[str]:
        """The log columns a fit needs (the estimator's ``required_columns`` where it has one).

        Returns
        -------
        list of str
        """
        own = getattr(type(self), "required_columns", None)
        return list(own(self)) if own is not None else list(self.fit_columns or ())

    def fit_log(self, log: LogInput, *, source: str | None = None) -> Any:
        """Fit to a log given as a path, a DataFrame or a BenchLog (read by :func:`as_frame`).

        Parameters
        ----------
        log : str, Path, DataFrame or BenchLog
            The log, in the log convention (``z_mm``, ``pressure_psi``, ...).
        source : str, optional
            Name of the data in error messages (default: the log's file).

        Returns
        -------
        Estimator
            self, fitted (what ``fit`` returns).
        """
        frame, name = as_frame(log, self.log_columns(), source=source)
        fit = cast(Any, self).fit
        if self.fit_columns is None:
            return fit(frame, source=name)
        return fit(*(frame[c] for c in self.fit_columns), source=name)

    def to_json_dict(self) -> dict[str, Any]:
        """The saved JSON object: the fitted value's own (``model_.to_json_dict()``).

        Values are in paper units (this is an edge), the unit named in the key where there
        is one (``V0_mL``, ``dead_time_ms``, ...), as the model's ``to_json_dict``
        documents. An estimator whose saved form carries more than its fitted value (fit
        statistics, selection counts) overrides this.

        Returns
        -------
        dict
            JSON-serialisable object.

        Raises
        ------
        NotFittedError
            Before :meth:`fit`.
        """
        return cast(_JsonModel, self.model_).to_json_dict()

    def save(self, path: str | Path) -> None:
        """Write :meth:`to_json_dict` as JSON, atomically (:meth:`load` reads it back).

        Parameters
        ----------
        path : str or Path
            File to write.

        Raises
        ------
        NotFittedError
            Before :meth:`fit` (nothing is written).
        """
        write_json_atomic(path, self.to_json_dict())

    @classmethod
    def load(cls, path: str | Path) -> _M:
        """Read a model written by :meth:`save` as the fitted value, a :attr:`model_type`.

        Parameters
        ----------
        path : str or Path
            Model JSON file.

        Returns
        -------
        model_type
            As ``model_`` was when saved (``model_type.load(path)``; errors name the file
            and the key).
        """
        return cls.model_type.load(path)


def fitted_value(name: str, doc: str) -> Any:
    """A read-only fitted value: the attribute ``name`` of the estimator's ``model_``.

    Before :meth:`fit` reading it raises :class:`~pneuhaptic.errors.NotFittedError` (through
    ``model_``).

    Parameters
    ----------
    name : str
        Attribute of the frozen model.
    doc : str
        Docstring of the property.

    Returns
    -------
    property
    """
    return property(lambda self: getattr(self.model_, name), doc=doc)


def as_frame(log: Any, required: Any = (), *, source: str | None = None
             ) -> tuple[pd.DataFrame, str]:
    """The one place where estimators and ``compare`` take their input: a log as a DataFrame.

    Parameters
    ----------
    log : str, Path, DataFrame or BenchLog
        A file (read by :meth:`pneuhaptic.io.benchlog.BenchLog.read`, so every reading rule
        applies), a DataFrame in the log convention (used as it is) or a BenchLog (its
        :meth:`~pneuhaptic.io.benchlog.BenchLog.to_frame`).
    required : iterable of str
        Columns the caller needs; a missing one is refused naming it.
    source : str, optional
        Name for messages; None or :data:`DEFAULT_SOURCE` with a file or a BenchLog: its
        file (a DataFrame keeps the name given, "DataFrame" for None).

    Returns
    -------
    frame : DataFrame
        In the log convention.
    source : str
        The name to use in messages.

    Raises
    ------
    LogFormatError
        Not a log, or a required column missing.
    """
    import pandas as pd

    from ..io.benchlog import BenchLog

    required = list(required)
    if isinstance(log, (str, Path)):
        log = BenchLog.read(log, required=required)
    if isinstance(log, BenchLog):
        name = log.source or "BenchLog" if source in (None, DEFAULT_SOURCE) else str(source)
        frame = log.to_frame()
    elif isinstance(log, pd.DataFrame):
        name, frame = source or "DataFrame", log
    else:
        raise LogFormatError(f"expected a log (a path, a DataFrame or a BenchLog), found "
                             f"{type(log).__name__}")
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise LogFormatError(f"{name}: missing column(s) {missing}; found {list(frame.columns)}")
    return frame, name
