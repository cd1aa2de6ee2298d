"""Named records: each core's state and parameters declared once, as a NumPy structured dtype.

A kernel reads ``st["setpoint"]`` or ``prm["opening_ratio"]``; numba lowers a constant
field name of a record to a fixed offset, and without numba the same code runs on NumPy's
records (``np.void``, a view into its array), so there is no hand-typed offset to keep in
step with a list.  A fleet's state is ``np.zeros(n, DTYPE)``; one craft's is a row of it.

A parameter record is generated from its parameter dataclass (:class:`Layout`): one field
per dataclass field, of the default's type (a float, an int, a bool), under the same name;
a text field becomes the number the kernel takes (``convert``), a field the kernel does not
read is left out (``omit``), a quantity computed from the fields is added (``derived``).
test/test_records.py checks that every field is read by a kernel and every name a kernel
reads is declared, and that a record built from a dataclass holds each field by name.

numba's limits (0.68): a nested record, a sub-array field and an array of records inside a
record are supported, a sub-array of booleans is not (a flag array is ``np.uint8``), and a
0-d array is no record (pass ``arr[i]``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

#: the kind of a flag array (numba does not lower a sub-array of booleans)
FLAGS = np.uint8


def ring_dtype(depth: int, shape: tuple[int, ...] | None = ()) -> np.dtype:
    """A stamped ring of the newest ``depth`` values: its head (next slot), count, stamps
    [s] and values of ``shape`` each (None: stamps only)."""
    fields: list[tuple] = [("head", np.int64), ("count", np.int64),
                           ("stamp", np.float64, (depth,))]
    if shape is not None:
        fields.append(("value", np.float64, (depth, *shape)))
    return np.dtype(fields)


def new_record(dtype: np.dtype) -> np.void:
    """One zeroed record of ``dtype`` (a view into an array of one, as a kernel takes it)."""
    return np.zeros(1, dtype)[0]


_KINDS = {bool: np.bool_, int: np.int64, float: np.float64}


@dataclasses.dataclass(frozen=True)
class Layout:
    """The parameter record of a parameter dataclass ``cls``: its fields by name
    (:attr:`dtype`), with ``convert`` {field: (record field, kind, function of the
    value)}, ``omit`` (fields no kernel reads) and ``derived`` {record field: (kind,
    function of the dataclass)}."""

    cls: type
    convert: Mapping[str, tuple[str, Any, Callable[[Any], Any]]] = dataclasses.field(
        default_factory=dict)
    omit: tuple[str, ...] = ()
    derived: Mapping[str, tuple[Any, Callable[[Any], Any]]] = dataclasses.field(
        default_factory=dict)

    @property
    def dtype(self) -> np.dtype:
        """The record's dtype, in the dataclass's field order (derived fields last)."""
        fields = []
        for f in dataclasses.fields(self.cls):
            if f.name in self.omit:
                continue
            if f.name in self.convert:
                name, kind, _ = self.convert[f.name]
                fields.append((name, kind))
                continue
            kind = _KINDS.get(type(f.default))
            if kind is None:
                raise TypeError(f"{self.cls.__name__}.{f.name}: a {type(f.default).__name__} "
                                "field needs a conversion to be a record field")
            fields.append((f.name, kind))
        fields += [(name, kind) for name, (kind, _) in self.derived.items()]
        return np.dtype(fields)

    def fill(self, rec: np.void, p: Any) -> None:
        """Write the fields of ``p`` (a ``cls``) into the record ``rec``, by name."""
        if not isinstance(p, self.cls):
            raise TypeError(f"expected a {self.cls.__name__}, got {type(p).__name__}")
        for f in dataclasses.fields(self.cls):
            if f.name in self.omit:
                continue
            value = getattr(p, f.name)
            if f.name in self.convert:
                name, _, function = self.convert[f.name]
                rec[name] = function(value)
            else:
                rec[f.name] = value
        for name, (_, function) in self.derived.items():
            rec[name] = function(p)

    def record(self, p: Any) -> np.void:
        """A new record of ``p``'s parameters."""
        rec = new_record(self.dtype)
        self.fill(rec, p)
        return rec

    def records(self, p: Any) -> np.ndarray:
        """A new array of one record of ``p``'s parameters (what a core's row kernel takes
        from Python: numba takes an array of records in well under a microsecond, a record
        alone in tens of them)."""
        out = np.zeros(1, self.dtype)
        self.fill(out[0], p)
        return out


class RecordedParams:
    """A stepped core's ``params`` attribute: reading it gives the parameter dataclass as
    last set; setting it also rebuilds the core's ``_records``, the array of one record
    of them (:meth:`Layout.records`) its row kernels take.  The core's state is not
    touched."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        self.__doc__ = (f"The {layout.cls.__name__} (setting them rebuilds the kernel's "
                        "parameter record and keeps the state).")

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        return self if obj is None else obj._params

    def __set__(self, obj: Any, p: Any) -> None:
        obj._params = p
        obj._records = self.layout.records(p)
