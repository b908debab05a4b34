"""Parameter plumbing: frozen dataclasses for users, NamedTuples for the compiled loop.

Every controller's parameters are a frozen dataclass (validated, documented, varied with
``dataclasses.replace``). The compiled loop reads the same numbers from a NamedTuple with
the same field names, made once per class by :func:`kernel_view`, so that the compiled code
reads ``gains.tau_xy`` rather than ``gains[3]``.
"""

from __future__ import annotations

import collections
import math
from dataclasses import astuple, fields
from typing import Any

from lab.model.errors import ParameterError


def kernel_view(cls: type) -> type:
    """A NamedTuple class with the float fields of the dataclass ``cls``."""
    names = [f.name for f in fields(cls)]
    return collections.namedtuple(cls.__name__ + "Kernel", names, module=cls.__module__)


def to_kernel(obj: Any, view: type) -> Any:
    """The NamedTuple view of a parameter dataclass instance (all fields as floats)."""
    return view(*(float(v) for v in astuple(obj)))


def require_positive(prefix: str, obj: Any, *names: str) -> None:
    """Raise :class:`ParameterError` unless each named field is a finite number > 0."""
    for name in names:
        value = getattr(obj, name)
        if not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
            raise ParameterError(f"{prefix}.{name}", value, "must be a finite number > 0")


def require_finite(prefix: str, obj: Any) -> None:
    """Raise :class:`ParameterError` for any field that is not a finite number."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{prefix}.{f.name}", value, "must be a number")
        if not math.isfinite(value):
            raise ParameterError(f"{prefix}.{f.name}", value, "must be finite (no NaN/inf)")
