"""Small checks and conversions shared by the public boundaries (private).

Validate once, where a user's value comes in; these give every module the
same wording.
"""

from __future__ import annotations

import math

import numpy as np

from physzeros.errors import InputError


def readonly(a, dtype=float) -> np.ndarray:
    """A read-only copy of ``a`` (``dtype=None`` keeps its type)."""
    arr = np.array(a, dtype=dtype, copy=True)
    arr.flags.writeable = False
    return arr


def finite_number(value, name: str, hint: str = "") -> float:
    """``value`` as a finite float, or :class:`InputError` naming ``name`` (and ``hint``)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {x!r}" + (f"; {hint}" if hint else ""))
    return x
