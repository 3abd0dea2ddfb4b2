"""Validation: the analytic modal model against the one identified from a simulation.

Modules
-------
comparison   compare two modal models: errors, zero matching, structures, verdict (pure)
experiment   the experiment around it: design the record, simulate in MuJoCo, identify, compare
noise        measurement noise at an SNR measured on the vibration
damped       the comparison of damped models

The names below are loaded on first use (PEP 562), so that importing the pure
:mod:`~physzeros.validate.comparison` does not load MuJoCo.
"""

import importlib
from typing import TYPE_CHECKING, Any

_HOMES = {
    "Tolerances": "physzeros.validate.comparison",
    "ValidationErrors": "physzeros.validate.comparison",
    "Comparison": "physzeros.validate.comparison",
    "compare": "physzeros.validate.comparison",
    "compare_many": "physzeros.validate.comparison",
    "Validation": "physzeros.validate.experiment",
    "validation_of": "physzeros.validate.experiment",
    "record_steps": "physzeros.validate.experiment",
    "validate": "physzeros.validate.experiment",
    "validate_mjmodel": "physzeros.validate.experiment",
    "validate_many": "physzeros.validate.experiment",
    "ValidationPool": "physzeros.validate.experiment",
    "close_default_pools": "physzeros.validate.experiment",
}

__all__ = list(_HOMES)

if TYPE_CHECKING:  # pragma: no cover
    from physzeros.validate.comparison import Comparison, Tolerances, ValidationErrors, compare, compare_many
    from physzeros.validate.experiment import (
        Validation,
        ValidationPool,
        close_default_pools,
        record_steps,
        validate,
        validate_many,
        validate_mjmodel,
        validation_of,
    )


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'physzeros.validate' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value
