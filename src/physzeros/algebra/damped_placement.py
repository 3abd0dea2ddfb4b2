r"""Placements under the model's damping: the scan of :mod:`physzeros.algebra.placement` re-ranked
by the zeros of :math:`M q'' + C q' + K q = b u,\ y = c^T q`.

Each placement of the undamped scan (its b and c) gets the transfer zeros of
the damped model: from the Rayleigh closed form
(:func:`~physzeros.algebra.damping.rayleigh_zeros`) when
:func:`~physzeros.algebra.damping.rayleigh_fit` finds :math:`C = aM + bK`,
from the Rosenbrock pencil (:func:`~physzeros.algebra.damping.transfer_zeros`)
otherwise; each typed by :func:`~physzeros.algebra.damping.zero_type`.

The flag
--------
``turned_nmp``: the undamped types are decided and say minimum phase (no RNMP or CNMP zero)
but a damped zero is in the open right half plane. Non-proportional damping
can do this (a single damper can move an undamped MMP pair across the
imaginary axis), and a validator that trusts the undamped types calls such a
placement minimum phase. For such placements the damped zeros are followed
from the undamped ones (:func:`~physzeros.algebra.damping.damped_zeros`), so
``turned_from`` names the undamped types that crossed. A pencil zero within
:data:`~physzeros.algebra.damping.ORIGIN_RTOL` of the frequency scale of the origin is typed
``ORIGIN`` by :func:`~physzeros.algebra.damping.zero_type` (a double zero at the origin is split by
QZ by about sqrt(eps)). ``turned_mp`` is the
reverse (an undamped NMP zero moved into the left half plane by the damping).

The ranking
-----------
Damped minimum-phase placements first, in the undamped ranking's order (its
margin is the undamped model's), those minimum phase only thanks to the
damping (``turned_mp``) after the others; then damped NMP placements, fewer
NMP zeros first, then the smallest largest real part of an NMP zero (the most
lightly NMP, rad/s, compared at 9 significant digits), then the undamped
order.

This module is pure numpy/scipy.

References
----------
.. [1] S. Rath, S. Awtar, "On the zeros of three-DoF damped flexible
   systems", J. Sound and Vibration (2023).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from physzeros.algebra.damping import (
    ORIGIN_RTOL,  # re-exported: its home is damping, where zero_type applies it
    DampedZero,
    Rayleigh,
    damped_zeros,
    rayleigh_fit,
    rayleigh_zeros,
    transfer_zeros,
    zero_type,
)
from physzeros.algebra.placement import Placement
from physzeros.errors import InputError

__all__ = ["ORIGIN_RTOL", "DampedPlacement", "damped_placement_zeros", "evaluate_damped", "rank_damped"]

_NMP = ("CNMP", "RNMP")
_DIGITS = 9


@dataclass(frozen=True)
class DampedPlacement:
    """One placement under the model's damping.

    Attributes
    ----------
    rank : int
        1 is best under damping (module docstring, "The ranking").
    placement : Placement
        The undamped evaluation (its ``rank`` is the undamped rank).
    damping : Rayleigh
        The damping kind (with a, 1/s, and b, s, when C = a M + b K).
    zeros : (k,) complex ndarray, rad/s
        The damped transfer zeros, sorted by magnitude.
    types : tuple of str
        Their types (:data:`physzeros.algebra.damping.DAMPED_ZERO_TYPES`).
    n_nmp_zeros : int
        Damped zeros of type CNMP or RNMP.
    min_abs_re : float or None, rad/s
        Smallest ``|Re s|`` of a damped zero (None without zeros).
    min_abs_re_side : str or None
        "left", "right" or "axis" (on a tie "axis", then "right").
    max_nmp_re : float or None, rad/s
        Largest real part of an NMP zero (None when minimum phase).
    turned_nmp : bool
        Undamped minimum phase, damped NMP.
    turned_mp : bool
        Undamped NMP, damped minimum phase.
    turned_from : tuple of DampedZero
        For a ``turned_nmp`` placement, its NMP zeros with the undamped zero
        each continues from; empty otherwise.
    """

    rank: int
    placement: Placement
    damping: Rayleigh
    zeros: np.ndarray
    types: tuple[str, ...]
    n_nmp_zeros: int
    min_abs_re: float | None
    min_abs_re_side: str | None
    max_nmp_re: float | None
    turned_nmp: bool
    turned_mp: bool
    turned_from: tuple[DampedZero, ...] = ()

    @property
    def nmp(self) -> bool:
        """A damped zero is in the open right half plane."""
        return self.n_nmp_zeros > 0

    def to_dict(self) -> dict:
        """The ``"damped"`` object of ``physzeros placement --json`` on a damped model."""
        return {
            "rank": self.rank,
            "damping": self.damping.to_dict(),
            "zeros": [{"re": float(z.real), "im": float(z.imag), "type": t} for z, t in zip(self.zeros, self.types)],
            "nmp": self.nmp,
            "n_nmp_zeros": self.n_nmp_zeros,
            "min_abs_re": self.min_abs_re,
            "min_abs_re_side": self.min_abs_re_side,
            "max_nmp_re": self.max_nmp_re,
            "turned_nmp": self.turned_nmp,
            "turned_mp": self.turned_mp,
            "turned_from": [z.to_dict() for z in self.turned_from],
        }


def damped_placement_zeros(M, C, K, b, c, *, rayleigh: Rayleigh | None = None, modal=None) -> np.ndarray:
    """Transfer zeros (rad/s) of one placement under damping C: the Rayleigh closed form when C = aM + bK
    (``modal`` is then the undamped ModalModel of the placement), else the pencil."""
    ray = rayleigh if rayleigh is not None else rayleigh_fit(M, C, K)
    if ray.kind == "rayleigh" and modal is not None:
        return rayleigh_zeros(modal, float(ray.a or 0.0), float(ray.b or 0.0))
    return transfer_zeros(M, C, K, b, c)


def _side(z: np.ndarray, types: Sequence[str]) -> tuple[float | None, str | None]:
    if z.size == 0:
        return None, None
    absre = np.abs(z.real)
    low = float(absre.min())
    near = [t for a, t in zip(absre, types) if a == low]
    if any(t in ("MMP", "ORIGIN") for t in near):
        return low, "axis"
    if any(t in _NMP for t in near):
        return low, "right"
    return low, "left"


def evaluate_damped(M, C, K, placement: Placement, *, rayleigh: Rayleigh | None = None) -> DampedPlacement:
    """One undamped placement evaluated under damping C (N s/m); ``rank`` 0 until :func:`rank_damped`."""
    ray = rayleigh if rayleigh is not None else rayleigh_fit(M, C, K)
    z = damped_placement_zeros(M, C, K, placement.b, placement.c, rayleigh=ray, modal=placement.modal)
    om = np.asarray(placement.modal.omegas, dtype=float)
    scale = float(om.max()) if om.size and om.max() > 0 else 1.0
    types = tuple(zero_type(s, scale=scale) for s in z)
    n_nmp = sum(t in _NMP for t in types)
    low, side = _side(z, types)
    nmp_re = [float(s.real) for s, t in zip(z, types) if t in _NMP]
    # "the undamped types say minimum phase" is a claim only where they are decided
    turned_nmp = n_nmp > 0 and not placement.nmp and placement.undecided is None
    turned_from: tuple[DampedZero, ...] = ()
    if turned_nmp:  # which undamped zeros crossed: follow them (a homotopy, only where the flag is up)
        turned_from = tuple(d for d in damped_zeros(M, C, K, placement.b, placement.c) if d.nmp)
    return DampedPlacement(rank=0, placement=placement, damping=ray, zeros=z, types=types, n_nmp_zeros=int(n_nmp),
                           min_abs_re=low, min_abs_re_side=side, max_nmp_re=max(nmp_re) if nmp_re else None,
                           turned_nmp=turned_nmp, turned_mp=placement.nmp and n_nmp == 0, turned_from=turned_from)


def _key(d: DampedPlacement, index: int) -> tuple:
    if not d.nmp:
        return (0, d.turned_mp, d.placement.rank, index)
    re = float(f"{d.max_nmp_re:.{_DIGITS}g}") if d.max_nmp_re is not None else math.inf
    return (1, d.n_nmp_zeros, re, d.placement.rank, index)


def rank_damped(M, C, K, placements: Sequence[Placement]) -> tuple[DampedPlacement, ...]:
    """Every placement under damping C, ranked best first (module docstring).

    Parameters
    ----------
    M : (n, n) array, kg
    C : (n, n) array, N s/m (N m s/rad for hinge DoFs)
    K : (n, n) array, N/m
    placements : sequence of Placement
        The undamped scan (:func:`physzeros.algebra.placement.scan_placements`), ranked.

    Returns
    -------
    tuple of DampedPlacement

    Raises
    ------
    InputError
        C is not (n, n), finite, symmetric and positive semi-definite.
    """
    M = np.asarray(M, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    if C.shape != M.shape or not np.all(np.isfinite(C)):
        raise InputError(f"C must be a finite ({M.shape[0]}, {M.shape[0]}) matrix, got shape {C.shape}")
    cn = float(np.linalg.norm(C))
    if cn and (np.linalg.norm(C - C.T) > 1e-12 * cn or float(np.linalg.eigvalsh(0.5 * (C + C.T)).min()) < -1e-12 * cn):
        raise InputError("C must be symmetric positive semi-definite (viscous damping dissipates): got a negative "
                         "or asymmetric damping matrix")
    ray = rayleigh_fit(M, C, K)
    evaluated = [evaluate_damped(M, C, K, p, rayleigh=ray) for p in placements]
    order = sorted(range(len(evaluated)), key=lambda i: _key(evaluated[i], i))
    return tuple(replace(evaluated[i], rank=r + 1) for r, i in enumerate(order))
