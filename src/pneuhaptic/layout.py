"""Declared layouts of packed float arrays: one field list, offsets and sizes derived from it.

The compiled kernels exchange flat ``float64`` arrays (parameters, states, measurement and
command vectors, log rows). Each such array has exactly one :class:`Layout`, declared once
as an ordered list of named fields with their sizes; offsets, the total size and an
:class:`enum.IntEnum` of the offsets (which numba reads as compile-time constants) are
derived from it. Kernels index with the enum (``prm[P.V0]``), never with a literal, and
Python code packs and unpacks by name (:meth:`Layout.pack`, :meth:`Layout.unpack`).

Examples
--------
>>> STATE = Layout("STATE", [("pressure_pa", 1), ("coef", 3)])
>>> STATE.size, STATE.offset("coef"), STATE.length("coef")
(4, 1, 3)
>>> S = STATE.enum
>>> int(S.PRESSURE_PA), int(S.COEF), int(S.SIZE)
(0, 1, 4)
>>> STATE.pack(pressure_pa=1e5, coef=(1.0, 2.0, 3.0)).tolist()
[100000.0, 1.0, 2.0, 3.0]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from enum import IntEnum
from typing import Any

import numpy as np


class Layout:
    """An ordered list of named fields of a flat float64 array.

    Parameters
    ----------
    name : str
        Name of the array (used for the enum and in error messages).
    fields : sequence of (str, int)
        Field names (lower case, unit-suffixed where they carry a unit) and their lengths
        (>= 1). Offsets follow in order.
    """

    def __init__(self, name: str, fields: Sequence[tuple[str, int]]) -> None:
        offsets: dict[str, int] = {}
        lengths: dict[str, int] = {}
        k = 0
        for field, n in fields:
            if field in offsets:
                raise ValueError(f"Layout {name}: field {field!r} declared twice")
            if int(n) < 1:
                raise ValueError(f"Layout {name}: field {field!r} has length {n}; expected >= 1")
            offsets[field] = k
            lengths[field] = int(n)
            k += int(n)
        self.name = name
        self.fields: tuple[str, ...] = tuple(offsets)
        self._offsets = offsets
        self._lengths = lengths
        self.size = k
        members = {f.upper(): o for f, o in offsets.items()}
        if "SIZE" in members:
            raise ValueError(f"Layout {name}: 'size' is reserved")
        members["SIZE"] = k
        self.enum: Any = IntEnum(name, members)  # type: ignore[misc]

    def __repr__(self) -> str:
        return f"Layout({self.name!r}, {len(self.fields)} fields, size {self.size})"

    def offset(self, field: str) -> int:
        """Offset of ``field`` [index].

        Parameters
        ----------
        field : str
            A declared field name.
        """
        return self._offsets[self._known(field)]

    def length(self, field: str) -> int:
        """Number of values of ``field``.

        Parameters
        ----------
        field : str
            A declared field name.
        """
        return self._lengths[self._known(field)]

    def slice(self, field: str) -> slice:
        """The index range of ``field``.

        Parameters
        ----------
        field : str
            A declared field name.
        """
        o = self.offset(field)
        return slice(o, o + self._lengths[field])

    def _known(self, field: str) -> str:
        if field not in self._offsets:
            raise KeyError(f"Layout {self.name} has no field {field!r}; fields: {list(self.fields)}")
        return field

    def zeros(self) -> np.ndarray:
        """A zero array of this layout's size."""
        return np.zeros(self.size)

    def pack(self, values: Mapping[str, Any] | None = None, /, **kw: Any) -> np.ndarray:
        """An array with the named fields set (others zero).

        Parameters
        ----------
        values : mapping, optional
            Field name -> scalar or sequence of the field's length.
        **kw
            More fields by keyword (the same rule).

        Returns
        -------
        ndarray, shape (size,)
        """
        out = self.zeros()
        items = {**(values or {}), **kw}
        unknown = sorted(set(items) - set(self.fields))
        if unknown:
            raise KeyError(f"Layout {self.name}: unknown field(s) {unknown}; fields: {list(self.fields)}")
        for field, v in items.items():
            if type(v) is float and self._lengths[field] == 1:  # the common case, fast
                out[self._offsets[field]] = v
                continue
            arr = np.atleast_1d(np.asarray(v, dtype=float))
            if arr.size != self._lengths[field]:
                raise ValueError(f"Layout {self.name}.{field}: expected {self._lengths[field]} "
                                 f"value(s), found {arr.size}")
            out[self.slice(field)] = arr
        return out

    def unpack(self, array: np.ndarray) -> dict[str, float | np.ndarray]:
        """Field name -> value (a float for length-1 fields, an array otherwise).

        Parameters
        ----------
        array : ndarray, shape (..., >= size)
            A packed array of this layout.
        """
        a = np.asarray(array)
        if a.shape[-1] < self.size:
            raise ValueError(f"Layout {self.name}: expected at least {self.size} values, "
                             f"found {a.shape[-1]}")
        return {f: (float(a[self.offset(f)]) if self._lengths[f] == 1 else a[self.slice(f)].copy())
                for f in self.fields}
