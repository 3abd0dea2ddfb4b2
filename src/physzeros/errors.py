"""Exceptions and warnings of physzeros.

Every error a user can cause derives from :class:`PhyszerosError` and from the
built-in exception that fits it, so ``except ValueError`` keeps working. The CLI
turns any :class:`PhyszerosError` into one line on stderr and exit status 2.
Messages name the thing, the value received and what is allowed.
"""

__all__ = [
    "PhyszerosError",
    "ModelError",
    "UnsupportedModelError",
    "SelectionError",
    "InputError",
    "NotPaperSystemError",
    "IdentificationError",
    "StudyError",
    "DataError",
    "PhyszerosWarning",
    "LinearizationWarning",
    "IdentificationWarning",
]


class PhyszerosError(Exception):
    """Base class of every error physzeros raises on bad input."""


class ModelError(PhyszerosError, ValueError):
    """An MJCF file or model that cannot be read or is physically invalid
    (malformed XML, non-positive mass, ...)."""


class UnsupportedModelError(ModelError):
    """A valid MuJoCo model outside what physzeros analyses: damping, friction
    loss, a non-force actuator, a non-displacement sensor, a constant force
    along a degree of freedom."""


class SelectionError(ModelError):
    """No actuator/sensor, several without a name to choose one, or an unknown
    name."""


class InputError(PhyszerosError, ValueError):
    """An argument outside its allowed range or of the wrong shape."""


class NotPaperSystemError(PhyszerosError, ValueError):
    """The model is not the paper's system (three modes, one rigid-body mode,
    nonzero rigid-body residue); the message says which condition fails."""


class IdentificationError(PhyszerosError, RuntimeError):
    """The record cannot support an identification: too short, clipped,
    non-finite, or an order that cannot be resolved."""


class DataError(PhyszerosError, ValueError):
    """A response file (CSV/NPZ) that cannot be read or has the wrong columns."""


class StudyError(PhyszerosError, ValueError):
    """A sweep study file with an unknown key, an empty range, ...; the message
    names the key and the line."""


class PhyszerosWarning(UserWarning):
    """Base class of physzeros' warnings."""


class LinearizationWarning(PhyszerosWarning):
    """The passive forces are not exactly linear in q: the model was linearised
    about qpos0."""


class IdentificationWarning(PhyszerosWarning):
    """The identification succeeded but something about it is doubtful (a weak
    mode, a large residual)."""
