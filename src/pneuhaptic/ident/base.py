"""The estimator contract shared by every estimator in :mod:`pneuhaptic.ident`.

``__init__`` stores hyperparameters only; ``fit(...)`` returns ``self``; fitted values end
in ``_``; ``predict`` and ``score`` work on data; ``model_`` is the frozen value in
:mod:`pneuhaptic.models` that controllers consume; ``load`` reads a saved model back as
that value; ``repr`` shows the hyperparameters and, once fitted, the fitted summary.
Asking an unfitted estimator for any fitted value raises
:class:`~pneuhaptic.errors.NotFittedError`.
"""

from __future__ import annotations

from typing import Any, NoReturn

from ..errors import NotFittedError


class Estimator:
    """Base of the estimators: any missing public attribute ending in ``_`` (a fitted
    value) raises :class:`~pneuhaptic.errors.NotFittedError` instead of ``AttributeError``.
    """

    def __getattr__(self, name: str) -> NoReturn:
        if name.endswith("_") and not name.startswith("_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted yet ({name} is set "
                                 "by fit); call fit first")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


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
