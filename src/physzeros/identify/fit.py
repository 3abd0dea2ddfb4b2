r"""Black-box identification of an undamped modal model from one force-displacement record.

The record is a held force :math:`u_k` over :math:`[t_k, t_k + \Delta t)` and
the displacement :math:`y_k` read at :math:`t_k`, before step :math:`k`, from
rest. An undamped system's response is exactly

.. math::

    y_k = \sum_i \alpha_i\, h_k(\omega_i), \qquad h(\omega) = H_\omega(z)\,u,

with :math:`H_\omega` the integrator's exact map of one unit mode
(:mod:`physzeros.identify.discrete`; the rigid-body mode is :math:`\omega = 0`). For fixed
:math:`\omega` the residues are a linear least-squares problem, so:

1. *Start.* A strided Hankel matrix of the free response (after the input
   ends, or after differencing a step), or its projection orthogonal to the
   input (MOESP) when the input never ends, gives the extended observability
   matrix; shift invariance over ``m`` samples (ESPRIT) gives
   :math:`p^m` precisely and over one sample gives :math:`p` without aliasing.
   The stride ``m`` spreads the rows over half the record, so the crowded
   poles near :math:`z = 1` of an oversampled record separate.
2. *Refine.* Gauss-Newton on the variable-projection functional
   :math:`\|y - \Phi(\omega)\Phi(\omega)^+ y\|^2` over the flexible
   :math:`\omega` only (Kaufman's Jacobian), residues re-solved at every step.
3. *Order.* A noise-free record goes straight to the order its Hankel
   singular values show (they drop below 1e-9 of the largest after the rank)
   and stops there when that fit reaches the precision floor; a small Hankel
   matrix is tried first (8 block rows: a free response's flexible modes at
   their exact rank, a persistent input's over a short window), the full one
   when that finds no gap or no fit at the floor. Otherwise orders
   grow from one while an F-test says the residual drops by more than noise
   could, with no fixed cap: the search stops at the precision floor, at a
   given noise floor, after two orders that do not beat the best (one at the
   noise), at N/4 samples per parameter, or when the record's Hankel matrix
   holds no more poles (its rows grow on demand). The rigid-body mode's
   column is always fitted and kept when its residue is significant.
4. *Prune.* Modes whose residue is not significant (:math:`|\alpha| < 3\sigma_\alpha`)
   are rejected and the rest refitted; standard errors come from
   :math:`\mathrm{cov} = s^2 (J^TJ)^{-1}` of the final joint Jacobian. No
   significant residue and no significant fit at all (pure noise, a static
   gain) is an error.
5. *Offset and diagnosis.* A record whose :math:`y_0` is not 0 within the
   noise (a sensor reading a rest value) gets a constant output offset as one
   more linear parameter. A residual above 0.3 of the signal, or far from
   white (lag-1 autocorrelation beyond :math:`5/\sqrt N`), draws a warning
   that names the likely cause: a damped or nonlinear record.

This module imports nothing that knows MJCF, M, K or MuJoCo.

References
----------
.. [1] G. H. Golub, V. Pereyra, "The differentiation of pseudo-inverses and
   nonlinear least squares problems whose variables separate", SIAM J. Numer.
   Anal. 10(2), 413-432 (1973).
.. [2] L. Kaufman, "A variable projection method for solving separable
   nonlinear least squares problems", BIT 15, 49-57 (1975).
.. [3] R. Roy, T. Kailath, "ESPRIT - estimation of signal parameters via
   rotational invariance techniques", IEEE Trans. ASSP 37(7), 984-995 (1989).
.. [4] Y. Hua, T. K. Sarkar, "Matrix pencil method for estimating parameters
   of exponentially damped/undamped sinusoids in noise", IEEE Trans. ASSP
   38(5), 814-824 (1990).
.. [5] J.-N. Juang, R. S. Pappa, "An eigensystem realization algorithm for
   modal parameter identification and model reduction", J. Guidance 8(5),
   620-627 (1985).
.. [6] M. Verhaegen, P. Dewilde, "Subspace model identification, Part 1: the
   output-error state-space model identification class of algorithms",
   Int. J. Control 56(5), 1187-1210 (1992).
.. [7] docs/theory.md (the integrators' exact maps and the identification).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple, cast

import numpy as np
from scipy.linalg import lapack
from scipy.special import fdtri

from physzeros.identify import discrete
from physzeros._checks import readonly as _readonly
from physzeros.algebra.integrators import RECORD_INTEGRATORS, canonical_integrator
from physzeros.identify.discrete import (
    mode_responses_and_derivatives,
    omegas_from_angles,
)
from physzeros.errors import IdentificationError, IdentificationWarning, InputError
from physzeros.algebra.modal import ModalModel, Zero
from physzeros.cores import one_blas_thread
from physzeros.identify.subspace import Subspace, tail_plan
from physzeros.identify.subspace import _solve as _linalg_solve
from physzeros.identify.subspace import _triu

__all__ = [
    "Identification",
    "OrderTrial",
    "RejectedMode",
    "identify",
    "PRECISION_FLOOR",
]

#: Relative RMS residual at which a noise-free record counts as fitted exactly
#: (float64 simulation and the recursions agree to ~1e-13 over a few thousand
#: steps; a mode contributing less than this is not resolvable).
PRECISION_FLOOR = 1e-10
#: False-alarm probability of the F-test that admits one more mode.
_F_ALPHA = 1e-6
#: A residue is significant when |alpha| >= _Z_RESIDUE * std(alpha).
_Z_RESIDUE = 3.0
#: Standard deviations of sum(alpha) inside which N(S) drops degree.
_Z_DEGREE = 5.0
#: A pole pair turning by less than this over the record is the rigid-body mode (rad).
_RIGID_TURN = 1.0
#: Rounding floor of the residual RMS, in units of sqrt(N) eps times RMS(y).
_ROUNDING = 10.0
#: Relative residual below which the misfit is rounding, not noise.
_ROUNDING_REGIME = 1e-9
#: Fewest samples per fitted parameter.
_SAMPLES_PER_PARAM = 4
_EPS = float(np.finfo(float).eps)
_TINY = float(np.finfo(float).tiny)  # (numpy.finfo is a call of its own: ~0.5 us each time)


@dataclass(frozen=True)
class RejectedMode:
    """A mode the fit found but the data do not support.

    Attributes
    ----------
    omega : float, rad/s
    residue : float
        Its fitted residue (units of the model's residues).
    residue_std : float
        Standard error of the residue.
    reason : str
        Why it was dropped.
    """

    omega: float
    residue: float
    residue_std: float
    reason: str


@dataclass(frozen=True)
class OrderTrial:
    """One fitted order of the order search.

    Attributes
    ----------
    n_modes : int
        Modes fitted, the rigid-body mode included.
    rigid_body : bool
        Whether one of them is the rigid-body mode.
    fit_residual : float
        :math:`\\|y - \\hat y\\| / \\|y\\|`.
    f_statistic : float
        F statistic of this order against the previous one (nan for the first).
    omegas : (n_modes,) ndarray, rad/s
    """

    n_modes: int
    rigid_body: bool
    fit_residual: float
    f_statistic: float
    omegas: np.ndarray


@dataclass(frozen=True)
class Identification:
    r"""An identified modal model with its uncertainty and how it was chosen.

    Attributes
    ----------
    model : ModalModel
        Minimal form: only the modes the data support, ascending frequency.
    omega_std : (n_modes,) ndarray, rad/s
        Standard errors of ``model.omegas`` (0 for the rigid-body mode, whose
        frequency is 0 by hypothesis).
    residue_std : (n_modes,) ndarray
        Standard errors of ``model.residues``.
    covariance : (2 n_modes, 2 n_modes) ndarray
        :math:`s^2 (J^TJ)^{-1}` of ``(omegas, residues)``, in that order.
    fit_residual : float
        :math:`\|y - \hat y\|/\|y\|` of the model's response to the same input.
    noise_std : float
        :math:`s = \|y - \hat y\|/\sqrt{N - n_p}`, units of y.
    n_modes_selected : int
        The order the search settled on (before rejected modes were dropped).
    order_rule : str
        How the order was chosen.
    order_trials : tuple of OrderTrial
        Residual against order, every order fitted (one, when a noise-free
        record went straight to its Hankel rank's order).
    rejected : tuple of RejectedMode
    rigid_body : bool
        Whether the model has the rigid-body mode.
    degree_rtol : float
        Tolerance for the degree drop of N(S):
        :math:`5\,\sigma(\sum\alpha_i)/\sum|\alpha_i|` (at least 100 eps), the
        relative size below which the leading coefficient is indistinguishable
        from zero; pass it to ``model.numerator`` / ``zeros`` / ``structure``.
    integrator : str
    dt : float, s
    n_samples : int
    success : bool
    status : int
        1: converged, residual at the noise or precision floor; 2: converged
        with a warning (see ``message``); 0: did not converge.
    message : str
    offset : float or None, units of y
        The constant output offset fitted when the record does not start from
        rest (:math:`y_k = c + \sum_i \alpha_i h_k(\omega_i)`); None for a
        record from rest.
    offset_std : float or None, units of y
        Its standard error; None with ``offset``.
    """

    model: ModalModel
    omega_std: np.ndarray
    residue_std: np.ndarray
    covariance: np.ndarray
    fit_residual: float
    noise_std: float
    n_modes_selected: int
    order_rule: str
    order_trials: tuple
    rejected: tuple
    rigid_body: bool
    degree_rtol: float
    integrator: str
    dt: float
    n_samples: int
    success: bool
    status: int
    message: str
    offset: float | None = None
    offset_std: float | None = None

    def zeros(self) -> tuple[Zero, ...]:
        """Zeros of the identified model, degree drop decided with :attr:`degree_rtol`."""
        return self.model.zeros(degree_rtol=self.degree_rtol)

    def structure(self) -> tuple[str, ...]:
        """Zero structure of the identified model, decided with :attr:`degree_rtol`."""
        return self.model.structure(degree_rtol=self.degree_rtol)

    def numerator(self) -> np.ndarray:
        """N(S) of the identified model, decided with :attr:`degree_rtol`."""
        return self.model.numerator(degree_rtol=self.degree_rtol)

    def to_dict(self) -> dict:
        """``{"modes": [{"omega", "residue", "omega_std", "residue_std"}, ...], "zeros", "structure",
        "fit_residual", "message"}``: the ``identified`` object of the JSON outputs; with
        ``"offset"`` and ``"offset_std"`` (units of y) only when an offset was fitted."""
        m = self.model
        d = {
            "modes": [
                {"omega": float(w), "residue": float(a), "omega_std": float(sw), "residue_std": float(sa)}
                for w, a, sw, sa in zip(m.omegas, m.residues, self.omega_std, self.residue_std)
            ],
            "zeros": [z.to_dict() for z in self.zeros()],
            "structure": list(self.structure()),
            "fit_residual": float(self.fit_residual),
            "message": self.message,
        }
        if self.offset is not None:
            d["offset"] = float(self.offset)
            d["offset_std"] = float(self.offset_std) if self.offset_std is not None else None
        return d

    def response(self, u) -> np.ndarray:
        """The identified model's response to the force ``u`` ((N,), held over each step).

        Sampled as the record was (:attr:`dt`, :attr:`integrator`, pre-step
        instants), so ``y - response(u)`` is the fit's residual; (N,) ndarray,
        units of y; the fitted :attr:`offset` included.
        """
        u = np.asarray(u, dtype=float)
        c = 0.0 if self.offset is None else self.offset
        if self.model.n_modes == 0:
            return np.full(u.size, c)
        h = discrete.mode_responses(self.model.omegas, u, self.dt, integrator=self.integrator)
        return self.model.residues @ h + c


def _modes_from_poles(theta: np.ndarray, N: int) -> tuple[bool, np.ndarray]:
    """(rigid-body pair present, flexible angles) from pole angles per sample."""
    if theta.dtype == np.float64 and theta.ndim == 1 and theta.size <= 16:
        # a small subspace's few angles: the same products and comparisons on Python floats
        th = theta.tolist()
        near = [abs(x) * N < _RIGID_TURN for x in th]
        return any(near), np.array(sorted(x for x, z in zip(th, near) if not z and 0 < x < np.pi), dtype=float)
    near0 = np.abs(theta) * N < _RIGID_TURN
    rigid = bool(near0.any())
    flex = np.sort(theta[(~near0) & (theta > 0) & (theta < np.pi)])
    return rigid, flex


# ------------------------------------------------------------------ the fit
@dataclass
class _Fit:
    omegas: np.ndarray  # flexible only, rad/s
    rigid: bool
    alpha: np.ndarray  # scaled units: rigid first, then the flexible residues, then the offset
    rss: float
    #: J's columns: flexible omegas, rigid residue, flexible residues, offset; or ``(dPhi, a_flex, Phi)``, from which
    #: :attr:`J` makes it on first read (``column_stack([dPhi * a_flex, Phi])``, the same expression: a fit whose
    #: covariance comes from its QR factor reads only its width, :attr:`n_cols`)
    J_: np.ndarray | tuple
    converged: bool
    scale2: float = 1.0  # ||y||^2 of the fitted record
    offset: bool = False  # whether the last linear parameter is a constant output offset
    fac: tuple | None = None  # _qr_solve's factor of [Phi, dPhi] at the fit's columns, when it made it

    @property
    def n_modes(self) -> int:
        """Modes fitted, the rigid-body mode included."""
        return self.omegas.size + int(self.rigid)

    @property
    def J(self) -> np.ndarray:
        """The Jacobian ``[dPhi a_flex, Phi]`` at the fit (made on first read, then kept)."""
        if isinstance(self.J_, tuple):
            dPhi, af, Phi = self.J_
            self.J_ = np.column_stack([dPhi * af, Phi])
        return self.J_

    @property
    def n_cols(self) -> int:
        """Columns of :attr:`J`: the parameters fitted (without making J)."""
        if isinstance(self.J_, tuple):
            return self.J_[0].shape[1] + self.J_[2].shape[1]
        return self.J_.shape[1]


def _columns(omegas, rigid_col, u, dt, integrator, offset=False):
    """Phi = [rigid column, unit-mode responses, ones] (the ones only for an offset) and dh/domega."""
    h, dh = mode_responses_and_derivatives(omegas, u, dt, integrator=integrator)
    return _stack(h, rigid_col, offset), dh.T


def _stack(h: np.ndarray, rigid_col, offset: bool) -> np.ndarray:
    """Phi from the (k, N) mode responses: numpy's stacking decides its memory order (mostly
    Fortran's), which the column norms' sums follow, so every path builds it this one way."""
    Phi = h.T if rigid_col is None else np.column_stack([rigid_col, h.T])
    if offset:
        Phi = np.column_stack([Phi, np.ones(h.shape[1])])
    return Phi


def _lstsq(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.lstsq(A, b, rcond=None)[0]`` for a tall A and a vector b: LAPACK's dgelsd called directly.

    The same routine with the same cutoff (eps max(m, n)) and workspace query,
    without numpy's wrapper, which costs twice the solve at these sizes
    (~35 against ~15 us for 88 x 5); bit-identical to it (tested). Any other
    shape goes to numpy itself.
    """
    m, n = A.shape
    if not (m >= n >= 1 and b.ndim == 1):
        return np.linalg.lstsq(A, b, rcond=None)[0]
    cond = _EPS * m
    key = (m, n)
    work = _GELSD_WORK.get(key)
    if work is None:
        lwork, liwork, info = lapack.dgelsd_lwork(m, n, 1, cond)
        if info != 0:  # pragma: no cover - only for invalid arguments
            return np.linalg.lstsq(A, b, rcond=None)[0]
        work = _GELSD_WORK[key] = (int(lwork), int(liwork))
    x, _, _, info = lapack.dgelsd(A, b, work[0], work[1], cond=cond)
    if info != 0:
        raise np.linalg.LinAlgError("SVD did not converge in Linear Least Squares")
    return x[:n]


def _column_norms(A: np.ndarray) -> np.ndarray:
    """``numpy.linalg.norm(A, axis=0)`` with zero norms set to 1 (the solves' column scaling).

    numpy's own expression (the squares summed along axis 0 in A's memory order, then the
    root) without its wrapper; bit-identical to it (tested).
    """
    sc = np.sqrt(np.add.reduce(A * A, axis=0))
    if 0.0 in sc.tolist():  # (numpy's all(): a NaN counts as nonzero, and is no 0.0 here either)
        sc[sc == 0] = 1.0
    return sc


#: dgelsd's workspace sizes per matrix shape (the query costs a call of its own).
_GELSD_WORK: dict[tuple[int, int], tuple[int, int]] = {}


def _solve(Phi, y, *, lstsq=_lstsq):
    """Residues of ``y`` on the columns of Phi (scaled to unit norm for the solve) and the residual.

    ``lstsq=lambda A, b: np.linalg.lstsq(A, b, rcond=None)[0]`` is the twin the tests compare with.
    """
    sc = _column_norms(Phi)
    a = lstsq(Phi / sc, y) / sc
    r = y - Phi @ a
    return a, r


def _varpro(u, y, dt, integrator, omegas0, rigid_col, *, max_iter=30, offset=False, columns=None, first=None,
            lean_stop=False, take_small=False, qr=False, take=None, chord=None, values=None):
    """Gauss-Newton on the variable-projection functional over the flexible omegas.

    The linear parameters are the rigid-body residue (when ``rigid_col`` is
    given), the flexible residues and, with ``offset``, a constant output offset.
    ``columns(omegas)`` gives ``(Phi, dPhi)`` as :func:`_columns` does (default:
    :func:`_columns` itself, the twin of :meth:`_Record.columns`); ``first``, when given, is
    its value at ``omegas0``, already computed.

    ``lean_stop``: stop without evaluating a step that rounding cannot resolve
    (every frequency's step at most ``_STEP_ROUNDING`` of it), and without
    halving a rejected full step below ``_STEP_FLAT`` of the frequencies (the
    functional is flat there to rounding). Without it (the twin) such steps
    are evaluated and halved, which moves the frequencies by rounding only.
    ``take_small`` (with ``lean_stop``): a step of at most ``take`` (None: ``_STEP_TAKE``) of
    every frequency is taken, not dropped, without evaluating it: the
    frequencies and the linear parameters move by the step, the residual by
    its linearisation, and the fit stops there (the next step would be at
    rounding). The twin (``lean_stop=False``) evaluates it and re-solves the
    linear parameters: the same fit to rounding (tested).
    ``qr``: each evaluation's solves from one Householder QR of ``[Phi, dPhi]`` (:func:`_qr_solve`, a third of
    the two SVD-based least-squares solves' work on a few hundred samples and more) where its triangle is
    well conditioned, else the SVD-based solves as without it (the twin: the same fit to rounding, tested).
    ``chord`` (with ``take_small`` and ``qr``; ``values(omegas)`` giving Phi alone): a step above ``take`` but
    at most ``chord`` of every frequency is evaluated without derivatives and followed by one chord step
    (:func:`_chord`: the next Gauss-Newton step from the first evaluation's QR factor), taken unevaluated and
    the fit stopped there where that step is within ``take`` and the chord's error within rounding; else the
    step is evaluated in full as without ``chord`` (the twin: the same fit to rounding, tested).
    """
    if columns is None:
        def columns(wv):
            return _columns(wv, rigid_col, u, dt, integrator, offset)
    w = np.array(omegas0, dtype=float)
    k = w.size
    nr = 0 if rigid_col is None else 1
    Phi, dPhi = columns(w) if first is None else first
    qr = qr and k > 0
    fac = _qr_solve(Phi, dPhi, y) if qr else None
    a, r = fac[:2] if fac is not None else _solve(Phi, y)
    rss = float(r @ r)
    converged = k == 0
    for _ in range(max_iter if k else 0):
        # J where it is read (the SVD-based step, a step taken unevaluated), else not made
        J = None
        step = _qr_step(fac, a, nr, k) if fac is not None else None
        if step is None:
            J = np.column_stack([dPhi * a[nr : nr + k], Phi])
            sc = _column_norms(J)
            try:
                step = _lstsq(J / sc, r) / sc
            except np.linalg.LinAlgError:
                break
        dw = step[:k]
        t = 1.0
        accepted = False
        if lean_stop:
            wl = w.tolist()  # numpy.max(abs(dw) / maximum(w, 1e-300)) in Python floats (NaN passes through)
            rel_step = _nanmax([abs(d) / (x if (x >= 1e-300 or x != x) else 1e-300) for d, x in zip(dw.tolist(), wl)])
            limit = (_STEP_TAKE if take is None else take) if take_small else _STEP_ROUNDING
            if take_small and (_nanmax(wl) * y.size * dt * rel_step) ** 2 / 2 > _SECOND_ORDER_MAX:
                limit = _STEP_ROUNDING  # a long record of a fast mode: its step's second order is evaluated
            if rel_step <= limit:
                converged = True
                if take_small:
                    # a step this small taken unevaluated: its linearisation is exact to second order
                    # (~(omega T)^2 rel_step^2, below ~4e-13 of the record at _STEP_TAKE), so the
                    # linear parameters move by the step's own increments and the residual by J
                    # step; Phi and dPhi stay (they move by rel_step of themselves, nothing that
                    # the covariance would see)
                    if J is None:
                        J = np.column_stack([dPhi * a[nr : nr + k], Phi])
                    w = w + dw
                    a = a + step[k:]
                    r = r - J @ step
                    rss = float(r @ r)
                break
            if chord is not None and values is not None and fac is not None and take_small and rel_step <= chord:
                got = _chord(values, y, w, a, step, fac, dPhi, nr, k, rss, rel_step,
                             _nanmax(wl) * y.size * dt, _STEP_TAKE if take is None else take)
                if got is not None:
                    w, a, r, rss = got
                    converged = True
                    break
        for trial in range(8):
            if lean_stop and trial == 1 and rel_step <= _STEP_FLAT:
                break  # the full step did not descend, and it is at the level of rounding
            wt = np.abs(w + t * dw)
            try:
                with np.errstate(all="ignore"):
                    Pt, dPt = columns(wt)
                    if not (np.isfinite(Pt).all() and np.isfinite(dPt).all()):
                        raise FloatingPointError
                    fac_t = _qr_solve(Pt, dPt, y) if qr else None
                    at, rt = fac_t[:2] if fac_t is not None else _solve(Pt, y)
            except (InputError, FloatingPointError, np.linalg.LinAlgError):
                t *= 0.5
                continue
            rsst = float(rt @ rt)
            if np.isfinite(rsst) and rsst <= rss:
                accepted = True
                break
            t *= 0.5
        if not accepted:
            converged = True  # no descent left: at the minimum to rounding
            break
        small = (np.abs(t * dw) <= 1e-13 * np.maximum(w, 1e-300)).all()
        w, Phi, dPhi, a, r = wt, Pt, dPt, at, rt
        fac = fac_t if qr else None
        drop = (rss - rsst) / max(rss, 1e-300)
        rss = rsst
        if small or drop < 1e-10:
            converged = True
            break
    J = (dPhi, a[nr : nr + k], Phi)  # made on first read (_Fit.J)
    wl = w.tolist()
    if k > 1 and not all(x < z for x, z in zip(wl, wl[1:])):  # not in order yet: sort (else the same arrays)
        order = np.argsort(w)
    else:
        order = None
    if order is not None and not (order[1:] > order[:-1]).all():
        J = np.column_stack([dPhi * a[nr : nr + k], Phi])
        w = w[order]
        a = np.concatenate([a[:nr], a[nr : nr + k][order], a[nr + k :]])
        J = np.column_stack([J[:, :k][:, order], J[:, k : k + nr], J[:, k + nr : 2 * k + nr][:, order], J[:, 2 * k + nr :]])
        fac = None  # its columns in the unsorted order
    return _Fit(w, rigid_col is not None, a, rss, J, converged, float(y @ y), offset, fac if qr else None)


def _nanmax(values: list) -> float:
    """``float(numpy.max(values))`` of a non-empty list of floats: the largest, NaN where one is NaN
    (numpy's maximum propagates it), without making an array (a Gauss-Newton step's few frequencies)."""
    for v in values:
        if v != v:
            return v
    return max(values)


def _qr_solve(Phi: np.ndarray, dPhi: np.ndarray, y: np.ndarray) -> tuple | None:
    """``(a, r, R, c)``: the least-squares linear parameters ``a`` of ``y`` on Phi and the residual
    ``r = y - Phi a`` (:func:`_solve`'s, to rounding), from one Householder QR of ``A = [Phi, dPhi]``
    (``R`` its triangle, ``c = Q^T y``'s first rows), kept for :func:`_qr_step`; None where a column of
    ``A`` keeps less than ``_QR_COND`` of its norm in the triangle (nearly dependent columns: the
    SVD-based solves decide there, as without the QR).

    Householder QR solves a full-rank least-squares problem backward stably, as the SVD does, and its
    errors do not depend on the columns' scaling; the first columns' factor is Phi's own (Householder
    reflects column by column), so one factorisation serves both the residues and the Gauss-Newton step.
    """
    N, n = Phi.shape
    k = dPhi.shape[1]
    p = n + k
    if N < p + 1:
        return None
    A = np.empty((N, p), order="F")
    A[:, :n] = Phi
    A[:, n:] = dPhi
    norms = np.sqrt(np.add.reduce(A * A, axis=0))
    fq, tau, _, info = lapack.dgeqrf(A, overwrite_a=1)
    if info != 0:  # pragma: no cover - only for invalid arguments
        return None
    d = np.abs(fq.diagonal()[:p])
    if not (d > _QR_COND * norms).all():
        return None
    c, _, info = lapack.dormqr("L", "T", fq, tau, y[:, None], max(64, p))
    if info != 0:  # pragma: no cover - only for invalid arguments
        return None
    R = _triu(fq[:p, :p])  # numpy.triu's own where and mask, without its wrapper (the same bits)
    c = c[:p, 0]
    a = lapack.dtrtrs(R[:n, :n], c[:n])[0]
    return a, y - Phi @ a, R, c, fq, tau


def _chord(values, y: np.ndarray, w: np.ndarray, a: np.ndarray, step: np.ndarray, fac: tuple, dPhi: np.ndarray,
           nr: int, k: int, rss: float, rel_step: float, wT: float, take: float) -> tuple | None:
    """A Gauss-Newton step evaluated without derivatives, then one chord step: ``(w, a, r, rss)``, or None.

    The step ``step`` (``[d omegas, d linear parameters]`` at ``w``, ``a``, at most ``rel_step`` of every
    frequency) is taken and only Phi is evaluated there (``values``: half the mode responses' recursions,
    and no QR): the residual ``r1 = y - Phi1 a1`` at the step's own linear parameters ``a1``, which must not
    exceed the residual before (``rss``). The next step comes from the first evaluation's factor
    (:func:`_qr_solve`'s ``fac`` at ``w``: ``Q^T r1`` by its reflectors, the triangle scaled by ``a1``): the
    Jacobian at ``w`` instead of at ``w + d omegas``, which differ by ~``wT rel_step`` of themselves
    (``wT``: the largest omega times the record's length), so that step is off by that fraction of
    itself. It is taken unevaluated, as :func:`_varpro`'s ``take_small`` takes one, where it is at most
    ``take`` of every frequency, its second order within ``_SECOND_ORDER_MAX`` and its error
    ``wT rel_step rel_step2`` within ``_STEP_ROUNDING`` (the precision the Gauss-Newton stop resolves);
    else None (the caller evaluates the step in full). A step from ``rel_step`` converges as
    ``rel_step2 ~ wT rel_step^2``, so the test holds up to ``rel_step`` ~3e-6 on two periods (wT <= ~60).
    The linear parameters move by the chord step's increments and the residual by its linearisation
    (``Phi1`` for the linear parameters, the first ``dPhi`` for the frequencies).
    """
    w1 = np.abs(w + step[:k])
    a1 = a + step[k:]
    try:
        with np.errstate(all="ignore"):
            P1 = values(w1)
            if not np.isfinite(P1).all():
                return None
    except (InputError, FloatingPointError):
        return None
    r1 = y - P1 @ a1
    rss1 = float(r1 @ r1)
    if not rss1 <= rss:
        return None  # not a descent (or not finite): the full evaluation decides, with its halving
    _, _, R, _, fq, tau = fac
    p = R.shape[0]
    n = p - k
    af = a1[nr : nr + k]
    if not af.all():
        return None
    c1, _, info = lapack.dormqr("L", "T", fq, tau, r1[:, None], max(64, p))
    if info != 0:  # pragma: no cover - only for invalid arguments
        return None
    Rs = R.copy()
    Rs[:, n:] *= af
    sol = lapack.dtrtrs(Rs, c1[:p, 0])[0]
    da, dw = sol[:n], sol[n:]
    rel2 = _nanmax([abs(d) / (x if (x >= 1e-300 or x != x) else 1e-300) for d, x in zip(dw.tolist(), w1.tolist())])
    if not (rel2 <= take and (wT * rel2) ** 2 / 2 <= _SECOND_ORDER_MAX and wT * rel_step * rel2 <= _STEP_ROUNDING):
        return None
    r2 = r1 - P1 @ da - dPhi @ (af * dw)
    return w1 + dw, a1 + da, r2, float(r2 @ r2)


def _qr_step(fac: tuple, a: np.ndarray, nr: int, k: int) -> np.ndarray | None:
    """The Gauss-Newton step ``[d omegas, d linear parameters]`` of :func:`_varpro` from :func:`_qr_solve`'s
    factor at the residues ``a``: the least-squares solution of ``J step = r``, ``J = [dPhi a_flex, Phi]``.

    ``[Phi, dPhi diag(a_flex)] = Q R diag(1, a_flex)`` (a diagonal scaling keeps the triangle), and the
    right-hand side is ``Q^T r = c - R[:, :n] a``: its first rows the rounding of the residues' own solve
    (the correction form), the rest ``Q^T y``'s projection along dPhi. None where a residue is 0 (then
    its column of J is, and the SVD-based solve takes the minimum-norm step).
    """
    R, c = fac[2:4]
    n = R.shape[0] - k
    af = a[nr : nr + k]
    if not af.all():
        return None
    Rs = R.copy()
    Rs[:, n:] *= af
    rhs = c - R[:, :n] @ a
    sol = lapack.dtrtrs(Rs, rhs)[0]
    return np.concatenate([sol[n:], sol[:n]])


#: :func:`_qr_solve` falls back to the SVD-based solves where a column keeps less than this fraction of
#: its norm in the QR's triangle (its distance from the other columns' span, relative: a condition
#: number beyond ~1e10 for that column, far beyond what a resolvable mode's columns come to).
_QR_COND = 1e-10


#: A Gauss-Newton step below this fraction of every frequency is not evaluated with ``lean_stop``
#: (the precision of the minimum itself; the twin's test for a step too small to go on).
_STEP_ROUNDING = 1e-13
#: With ``take_small`` too, a Gauss-Newton step below this fraction of every frequency is taken without
#: evaluating it. Its second-order terms: in the residual, ~(omega T)^2 times its square (omega T <= ~60
#: over two periods of the slowest of modes up to 5x apart), at most ~4e-13 of the record, 250x below
#: the precision floor that decides whether the fit is kept; in the frequencies, ~omega T times its
#: square, ~1e-14 of them, below the rounding of a simulated record's two periods (1e-13 .. 1e-12).
#: The lean starts are within it (a free response's at 1e-15 .. 2e-12, a persistent input's small
#: subspace mostly at 1e-12 .. 1e-8). Gauss-Newton evaluations per record on scripts/bench_identify.py's
#: chains against _STEP_ROUNDING's: pulse 1.11 -> 1.00, random 2.02 -> 1.14, chirp 2.77 -> 2.00,
#: multisine 2.41 -> 1.70 (at 1e-9: 1.00, 1.32, 2.23, 1.91, the same accuracy maxima to 4 digits).
_STEP_TAKE = 1e-8
#: The largest second-order term, ``(omega_max T rel_step)^2 / 2`` of the record, that a step taken
#: unevaluated may leave in the residual (the bounds above assume omega_max T <= ~60): a fifth of the
#: precision floor that decides whether a fit is kept. A longer record of a faster mode (a step's
#: linearisation worse than this) evaluates its step, as without ``take_small``.
_SECOND_ORDER_MAX = 0.2 * PRECISION_FLOOR
#: The small persistent-input start's ``_STEP_TAKE`` (:func:`_small_jump`): its starts are mostly at
#: 1e-12 .. 1e-6 of the frequencies (a chirp's median ~6e-7), so a tenfold larger step is taken unevaluated.
#: Its second-order terms at this bound: in the residual ~(omega T)^2 / 2 times its square, at most
#: ~2e-11 of the record (omega T <= ~60), 5x below the precision floor; in the frequencies ~omega T
#: times its square, <= 6e-13 of them. Measured on the 132 persistent-input records of
#: scripts/bench_identify.py against ``_STEP_TAKE``'s: omega moves by at most 5.7e-14 of itself (0.13 of
#: its standard error), the residues by 2.5e-13 of the largest, the accuracy maxima to 3 digits stay;
#: Gauss-Newton evaluations per record random 1.16 -> 1.07, chirp 2.00 -> 1.80, multisine 1.68 -> 1.50
#: (at 3e-7 omega moved by 5.7e-13, 0.76 standard errors; at 1e-6 the random and multisine maxima rose).
_STEP_TAKE_SMALL = 1e-7
#: The small persistent-input start's largest step evaluated without derivatives and followed by a chord
#: step (:func:`_chord`): a chirp's start is at ~1e-7 .. 1e-6 of its frequencies (in 8-sample rows the
#: weakest mode sits at 1e-11 .. 1e-9 of the largest singular value), one step from there must be evaluated,
#: and its next step (~wT rel_step^2) passes the chord's tests up to ~3e-6 on two periods; above this bound
#: the evaluation that would be wasted on a failed test is not tried.
_STEP_CHORD = 4e-6
#: A rejected full step below this fraction of the frequencies is not halved with ``lean_stop``.
_STEP_FLAT = 1e-11


def _covariance(fit: _Fit, n: int) -> tuple[np.ndarray, float]:
    """cov of (flexible omegas, residues) in scaled units and s^2."""
    p = fit.n_cols
    # rounding floor: the record and the recursions each carry ~eps per step,
    # accumulated like a random walk and far from white; without it a fit at
    # machine precision would claim error bars below its actual error
    s2 = fit.rss / max(n - p, 1) + _rounding_floor2(n)
    cov = _covariance_of_factor(fit, s2)
    if cov is None:
        J = fit.J
        sc = _column_norms(J)  # numpy.linalg.norm(J, axis=0)'s arithmetic, zeros set to 1
        R = _r_of(J / sc)
        try:
            Ri = _linalg_solve(R, _eye(p))
        except np.linalg.LinAlgError:
            Ri = np.linalg.pinv(R)
        cov = (Ri @ Ri.T) / (sc[:, None] * sc[None, :]) * s2  # numpy.outer's product
    if fit.rss <= (_ROUNDING_REGIME**2) * float(fit.scale2):
        # a residual at rounding level is no white noise: it is one accumulated error,
        # correlated over the whole record, so it counts as ~1 sample, not N
        cov = cov * n
    return cov, s2


def _rounding_floor2(n: int):
    """``(_ROUNDING * numpy.sqrt(n) * _EPS) ** 2``, :func:`_covariance`'s rounding floor of s^2 for ``n`` samples
    (the same numpy scalar, made once per record length)."""
    v = _FLOOR2.get(n)
    if v is None:
        v = (_ROUNDING * np.sqrt(n) * _EPS) ** 2
        if len(_FLOOR2) >= 4096:  # records come in a few thousand lengths at most; bound the cache all the same
            _FLOOR2.clear()
        _FLOOR2[n] = v
    return v


_FLOOR2: dict[int, float] = {}


def _covariance_of_factor(fit: _Fit, s2: float) -> np.ndarray | None:
    """``s2 (J^T J)^-1`` from the fit's own QR factor (:func:`_qr_solve`), None without one: ``J`` is
    ``[dPhi a_flex, Phi]``, whose triangle is the factor's ``R diag(1, a_flex)`` with the columns
    permuted, so the covariance is that triangle's inverse times its transpose, permuted back (the
    same matrix as the QR of J itself to rounding, tested; a zero residue leaves it to that QR)."""
    if fit.fac is None:
        return None
    R = fit.fac[2]
    k = fit.omegas.size
    n = R.shape[0] - k
    af = fit.alpha[int(fit.rigid) : int(fit.rigid) + k]
    if not af.all():
        return None
    Rs = R.copy()
    Rs[:, n:] *= af
    Ri, info = lapack.dtrtri(Rs, lower=0)
    if info != 0 or not np.isfinite(Ri).all():
        return None
    idx = _J_ORDER.get((n, k))
    if idx is None:  # J's order: the omegas first (made once per shape)
        idx = _J_ORDER[(n, k)] = np.concatenate([np.arange(n, n + k), np.arange(n)])
        idx.flags.writeable = False
    Ri = Ri[idx]
    return (Ri @ Ri.T) * s2


#: :func:`_covariance_of_factor`'s row order per (linear parameters, frequencies).
_J_ORDER: dict[tuple[int, int], np.ndarray] = {}


def _r_of(A: np.ndarray) -> np.ndarray:
    """``numpy.linalg.qr(A, mode="r")`` of a float (m, n) array that may be overwritten (a temporary): numpy's
    own gufunc (geqrf on A's values) and upper triangle, without its wrapper's checks and copy; the same
    bits (tested). Without the gufunc, numpy itself."""
    if not _QR_GUFUNC or A.dtype != np.float64 or A.ndim != 2:
        return cast(np.ndarray, np.linalg.qr(A, mode="r"))
    m, n = A.shape
    mn = min(m, n)
    with np.errstate(invalid="raise", over="ignore", divide="ignore", under="ignore"):
        try:
            _gufuncs.qr_r_raw(A, signature="d->d")
        except FloatingPointError:
            raise np.linalg.LinAlgError("Incorrect argument found while performing QR factorization") from None
    return np.where(_tri_mask(mn, n), np.zeros(1, A.dtype), A[:mn, :])


def _tri_mask(m: int, n: int) -> np.ndarray:
    """numpy.triu's mask of an (m, n) array, where it puts zeros (read-only, made once per shape)."""
    mask = _TRIU.get((m, n))
    if mask is None:
        mask = _TRIU[(m, n)] = np.tri(m, n, k=-1, dtype=bool)
        mask.flags.writeable = False
    return mask


def _eye(p: int) -> np.ndarray:
    """``numpy.eye(p)``, read-only, made once per size (the covariance's right-hand side)."""
    e = _EYES.get(p)
    if e is None:
        e = _EYES[p] = np.eye(p)
        e.flags.writeable = False
    return e


try:  # numpy's LAPACK gufuncs, which numpy.linalg.qr calls
    from numpy.linalg import _umath_linalg as _gufuncs

    _QR_GUFUNC = hasattr(_gufuncs, "qr_r_raw")
except ImportError:  # pragma: no cover - depends on the numpy build
    _QR_GUFUNC = False
_TRIU: dict[tuple[int, int], np.ndarray] = {}
_EYES: dict[int, np.ndarray] = {}


# ------------------------------------------------------------- validation
def _validate(u, y, dt, integrator, n_modes, rigid_body, noise_floor, max_modes, *, extremes: tuple | None = None):
    """The checks of :func:`identify` on its arguments: ``(u, y, dt, noise_floor)`` as the stages take them, or
    :class:`InputError` / :class:`IdentificationError` (``extremes``: ``(u.min(), u.max(), y.min(), y.max())``
    when the caller has them, the batch's, optionally followed by how many samples equal ``y.max()`` and
    ``y.min()``)."""
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.ndim != 1 or y.ndim != 1 or u.shape != y.shape:
        raise InputError(f"u and y must be 1-D of one length, got shapes {u.shape} and {y.shape}")
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a finite time step > 0 s, got {dt!r}")
    if not isinstance(integrator, str):
        raise InputError(f"integrator must be one of {RECORD_INTEGRATORS}, got {integrator!r}")
    canonical_integrator(integrator)
    if n_modes is not None and (isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1):
        raise InputError(f"n_modes must be a positive integer or None, got {n_modes!r}")
    if rigid_body is not None and not isinstance(rigid_body, (bool, np.bool_)):
        raise InputError(f"rigid_body must be True, False or None, got {rigid_body!r}")
    if noise_floor is not None:
        noise_floor = float(noise_floor)
        if not (np.isfinite(noise_floor) and noise_floor >= 0):
            raise InputError(f"noise_floor must be a finite RMS noise level >= 0 (units of y), got {noise_floor!r}")
    if max_modes is not None and (isinstance(max_modes, bool) or not isinstance(max_modes, (int, np.integer)) or max_modes < 1):
        raise InputError(f"max_modes must be a positive integer or None, got {max_modes!r}")
    N = y.size
    # each array's extremes once: a NaN propagates through max and min and an infinity is one of them,
    # so an array is finite where both are; and it is zero throughout where both are 0
    if extremes is not None:
        ulo, uhi, ylo, yhi = extremes[:4]
        counts = extremes[4:]  # how many samples sit at the maximum and at the minimum, when given
    else:
        ulo, uhi, ylo, yhi = (u.min(), u.max(), y.min(), y.max()) if N else (0.0, 0.0, 0.0, 0.0)
        counts = ()
    finite_u = math.isfinite(ulo) and math.isfinite(uhi)
    if not (finite_u and math.isfinite(ylo) and math.isfinite(yhi)):
        bad = "u" if not finite_u else "y"
        raise IdentificationError(f"the record's {bad} has non-finite values (NaN or infinity)")
    if N < 16:
        raise IdentificationError(f"record of {N} samples is too short: need at least 16")
    if uhi == 0 and ulo == 0:
        raise IdentificationError("the input u is zero throughout: the record holds no response to identify")
    if yhi == 0 and ylo == 0:
        raise IdentificationError("the output y is zero throughout: nothing observable to identify")
    for j, (name, v) in enumerate((("maximum", yhi), ("minimum", ylo))):
        if v == 0.0:
            continue
        if counts and counts[j] < 3:
            continue  # (the count below, given)
        at = y == v
        if np.count_nonzero(at) < 3:
            continue  # no run of three: the usual case, decided by one count
        eq = np.concatenate([[False], at, [False]])
        edges = np.flatnonzero(np.diff(eq.astype(np.int8)))
        runs = edges[1::2] - edges[::2]
        if runs.size and runs.max() >= 3:
            raise IdentificationError(
                f"y sits at its {name} {v:.6g} for {int(runs.max())} consecutive samples: "
                "the signal looks clipped or saturated"
            )
    return u, y, dt, noise_floor


def _noise_hint(y: np.ndarray) -> float:
    r"""Robust RMS of white noise on an oversampled record: the MAD of its 4th difference.

    :math:`\Delta^4` of a smooth signal is :math:`O((\omega\Delta t)^4)`; of white
    noise it has variance :math:`\binom{8}{4}\sigma^2 = 70\sigma^2`. An upper bound
    for noise-free data; used only to steer the order search, never for error bars.
    """
    d4 = y
    for _ in range(4):  # numpy.diff(y, 4): four first differences, the same subtractions
        d4 = d4[1:] - d4[:-1]
    return float(1.4826 * _median(np.abs(d4 - _median(d4))) / np.sqrt(70.0))


def _median(x: np.ndarray) -> float:
    """``numpy.median`` of a finite, non-empty 1-D float array: the middle order statistic, or the
    mean of the two, from one partition (numpy's own steps without its wrapper; the same value,
    tested; :func:`_noise_hint` checks it against numpy's)."""
    n = x.size
    h = n // 2
    if n % 2:
        return float(np.partition(x, h)[h])
    part = np.partition(x, (h - 1, h))
    return float((part[h - 1] + part[h]) / 2.0)


def _f_stat(rss0, rss1, dp, dof):
    if rss1 <= 0:
        return np.inf
    return max(rss0 - rss1, 0.0) / dp / (rss1 / dof)


# ------------------------------------------------------------------- public
def identify(
    u,
    y,
    dt: float,
    *,
    integrator: str = "zoh",
    n_modes: int | None = None,
    rigid_body: bool | None = None,
    noise_floor: float | None = None,
    max_modes: int | None = None,
) -> Identification:
    r"""Identify :math:`G(s) = \sum_i \alpha_i/(s^2 + \omega_i^2)` from one record.

    Parameters
    ----------
    u : (N,) array_like, N
        Force held over :math:`[t_k, t_k + \Delta t)`.
    y : (N,) array_like, m (any displacement unit)
        Displacement at :math:`t_k`, before step k; from rest (:math:`y_0 = 0`),
        or from rest plus a constant sensor offset: when :math:`y_0` is not 0
        within the noise, the offset is fitted as one more linear parameter
        (:attr:`Identification.offset`, with its standard error) and a warning
        says so.
    dt : float, s
        Time step.
    integrator : str
        The map that made the record: ``"zoh"`` (exact dynamics, a physical
        experiment), ``"RK4"``, ``"Euler"``, ``"implicitfast"``, ``"implicit"``.
    n_modes : int, optional
        Number of modes to fit, the rigid-body mode included; automatic when None.
    rigid_body : bool, optional
        Force the rigid-body mode in (True) or out (False); detected when None.
    noise_floor : float, optional
        RMS of the measurement noise on y (units of y), when known; the order
        search then stops at the first order whose residual reaches it.
    max_modes : int, optional
        Largest order the automatic search tries; None (default): as high as
        the record supports. The search stops at the first of: the residual at
        the precision floor (:data:`PRECISION_FLOOR` of the signal); the
        residual at ``noise_floor``; two orders in a row that the F-test
        (false-alarm rate 1e-6, Bonferroni over the record) does not find
        better than the best so far (one, once the residual is at the noise);
        a parameter count above N / 4; no more poles in the record's Hankel
        matrix; ``max_modes``. Noise-free records go straight to the order the
        Hankel singular values show (they drop below 1e-9 of the largest after
        it) and stop there when that fit reaches the precision floor.

    Returns
    -------
    Identification

    Raises
    ------
    InputError
        Bad shapes, dt, integrator name or option.
    IdentificationError
        Non-finite or clipped data, an input or output that is zero throughout,
        too short a record (fewer than 4 samples per parameter, or less than
        half a period of the lowest flexible mode found), no order that fits,
        or no modal response (every residue within 3 standard errors of zero
        and the whole fit no better than no model by the F-test: pure noise,
        or a static gain).

    Warns
    -----
    IdentificationWarning
        The residual stays above the noise floor at the largest order, the fit
        did not converge, the record does not start from rest (an offset was
        fitted), or the residual is not explained by the model: above 0.3 of
        the signal's RMS, or not white (lag-1 autocorrelation beyond 5/sqrt(N));
        the warning names the likely cause, a damped or nonlinear record.

    Notes
    -----
    With :math:`\Phi(\omega)` the matrix of unit-mode responses (columns
    :math:`h(\omega_i)`), the residues solve
    :math:`\min_\alpha \|y - \Phi\alpha\|`, and the frequencies minimise the
    variable-projection functional

    .. math::

        r(\omega) = \|(I - \Phi(\omega)\Phi(\omega)^+)\,y\|^2 .

    Standard errors are :math:`\sqrt{\mathrm{diag}\,s^2(J^TJ)^{-1}}` with
    :math:`J = [\partial\Phi/\partial\omega\,\alpha,\ \Phi]` and
    :math:`s^2 = r/(N - n_p)`: white-noise theory, so they are as good as the
    noise is white.

    References
    ----------
    .. [1] Golub & Pereyra (1973); Kaufman (1975); Roy & Kailath (1989);
       Hua & Sarkar (1990); Verhaegen & Dewilde (1992): see the module docstring.
    """
    u, y, dt, noise_floor = _validate(u, y, dt, integrator, n_modes, rigid_body, noise_floor, max_modes)
    with one_blas_thread:
        return _identify(u, y, dt, integrator, n_modes, rigid_body, noise_floor, max_modes)


def _identify(u, y, dt, integrator, n_modes, rigid_body, noise_floor, max_modes, jump=True,
              small=True, *, rec: _Record | None = None, lean: _Starts | None = None) -> Identification:
    """The stages in turn: scale, subspace start, order search, choice, pruning, checks, uncertainty, diagnosis.

    ``jump=False`` is the slow twin of the Hankel-rank shortcut (:func:`_jump`):
    the order search from one mode up, as the identifier did before it.
    ``small=False`` is the twin of the small first subspaces (a persistent
    input's ``_ROWS_SMALL`` block rows, :func:`_small_jump`; a free response's
    ``_ROWS_LEAN``, :func:`_lean_free`): the shortcut from the full-size
    subspace only (the same model to rounding, tested).

    ``rec`` (:func:`_scale` of the record) and ``lean`` (the free response's
    lean ``_Starts`` that :func:`_lean_free` would build) come already made
    from the batched identifier (:mod:`physzeros.identify.batch`), which also
    runs the stages apart (:func:`_searched`, then :func:`_finished`'s
    :func:`_pruned`, :func:`_uncertainty` and :func:`_concluded`), each over
    all its records.
    """
    state = _searched(u, y, dt, integrator, n_modes, rigid_body, noise_floor, max_modes, jump, small, rec=rec, lean=lean)
    return _finished(state, y, dt, integrator, max_modes, noise_floor, stacklevel=4)


class _Searched(NamedTuple):
    """What :func:`_identify` knows before the pruning: the record, the order search and its choice (a tuple:
    made once per record, at a tenth of a frozen dataclass's cost)."""

    rec: _Record
    search: _Search
    chosen: _Fit
    rule: str
    still_drops: bool


def _searched(u, y, dt, integrator, n_modes, rigid_body, noise_floor, max_modes, jump=True, small=True, *,
              rec: _Record | None = None, lean: _Starts | None = None) -> _Searched:
    """:func:`_identify`'s first half: scale, subspace start, order search and choice."""
    rec = _scale(u, y, dt, integrator, noise_floor) if rec is None else rec
    given = n_modes is not None
    lo, hi, n_modes0 = _orders(rec, n_modes, max_modes)
    # the rigid-body mode: its column is linear, so with rigid_body=None it is always
    # fitted and kept only when its residue is significant (the pruning)
    rigid = True if rigid_body is None else bool(rigid_body)
    search = None
    if jump and not given and small:
        # (a lean start given by the batch is a free response's: the batch decided as this line does)
        if lean is None and tail_plan(rec.us, n_rows=_rows(rec, _Starts.rows_for(n_modes0)), head=rec.head)[0] == "MOESP":
            # a persistent input's noise-free record of a small system jumps from a subspace of few
            # rows over a short window (a tenth of the LQ factor's work); when that finds no rank or
            # no fit at the precision floor, all runs as before
            try:
                search = _small_jump(rec, rigid, hi)
            except IdentificationError:  # too short for this start: the full one decides, as before
                search = None
        else:
            # a free response (or a constant force's tail): the lean start, a Hankel matrix of few rows
            # at its exact rank; when that finds no rank or no fit at the precision floor, all runs as before
            try:
                search = _lean_free(rec, rigid, hi, lean)
            except IdentificationError:
                search = None
    if search is None:
        starts = _Starts(rec, n_modes0)
        if jump and not given:
            search = _jump(rec, starts, rigid, hi)
        if search is None:
            search = _search_order(rec, starts, lo, hi, rigid, given)
    chosen, rule, still_drops = _choose(rec, search, given)
    return _Searched(rec, search, chosen, rule, still_drops)


def _finished(state: _Searched, y, dt, integrator, max_modes, noise_floor, cov_s2: tuple | None = None, *,
              stacklevel: int = 3) -> Identification:
    """:func:`_identify`'s second half: pruning, checks, uncertainty, diagnosis (``cov_s2``: :func:`_covariance`
    of ``state.chosen``, when already computed: the batched identifier's, stacked; ``stacklevel``: the
    warnings' frame, the caller of :func:`identify` or of the batch)."""
    pruned = _pruned(state, cov_s2)
    return _concluded(state, pruned, _uncertainty(state.rec, pruned.fit, pruned.cov_s2), y, dt, integrator, max_modes,
                      noise_floor, stacklevel=stacklevel + 1)


class _Pruned(NamedTuple):
    """:func:`_prune`'s final fit (resolvable: :func:`_check_resolvable` passed), its rejected modes and its
    :func:`_covariance` (None: not computed yet)."""

    fit: _Fit
    rejected: list
    cov_s2: tuple | None


def _pruned(state: _Searched, cov_s2: tuple | None = None) -> _Pruned:
    """:func:`_finished`'s pruning and resolution check (``cov_s2``: see :func:`_finished`)."""
    fit, rejected, cov_s2 = _prune(state.rec, state.chosen, cov_s2)
    _check_resolvable(state.rec, fit)
    return _Pruned(fit, rejected, cov_s2)


def _concluded(state: _Searched, pruned: _Pruned, unc: _Uncertainty, y, dt, integrator, max_modes, noise_floor, *,
               stacklevel: int = 3) -> Identification:
    """:func:`_finished` after :func:`_pruned`: ``unc`` (:func:`_uncertainty` of the pruned fit), the significance
    check, the diagnosis and its warnings, the :class:`Identification` (``stacklevel``: see :func:`_finished`)."""
    rec, search, chosen, rule, still_drops = state.rec, state.search, state.chosen, state.rule, state.still_drops
    n_selected = chosen.n_modes
    fit, rejected = pruned.fit, pruned.rejected
    _check_significant(rec, fit, unc)
    warns = _diagnose(rec, y, fit, unc, still_drops and search.last, max_modes, noise_floor)
    n = unc.model.n_modes
    status = 1 if not warns else 2
    if not fit.converged:
        status = 0
    msg = "; ".join(warns) if warns else f"identified {n} modes; {rule}"
    for w in warns:
        warnings.warn(w, IdentificationWarning, stacklevel=stacklevel)  # the caller of identify()
    return Identification(
        model=unc.model,
        omega_std=_readonly(unc.omega_std),
        residue_std=_readonly(unc.residue_std),
        covariance=_readonly(unc.covariance),
        fit_residual=float(np.sqrt(fit.rss) / rec.ynorm),
        noise_std=float(np.sqrt(unc.s2) * rec.yscale),
        n_modes_selected=n_selected,
        order_rule=rule,
        order_trials=tuple(search.trials),
        rejected=tuple(rejected),
        rigid_body=bool(fit.rigid),
        degree_rtol=unc.degree_rtol,
        integrator=str(integrator),
        dt=dt,
        n_samples=rec.N,
        success=status > 0,
        status=status,
        message=msg,
        offset=unc.offset,
        offset_std=unc.offset_std,
    )


def _orders(rec: _Record, n_modes, max_modes) -> tuple[int, int, int]:
    """``(lo, hi, n_modes0)``: the orders the search may fit and the modes the first subspace's rows are sized for."""
    if n_modes is not None:
        return int(n_modes), int(n_modes), int(n_modes)
    # as high as the record supports: the search stops on its own rules (see _search_order)
    hi = int(max_modes) if max_modes is not None else max(1, rec.N // (2 * _SAMPLES_PER_PARAM))
    return 1, hi, min(hi, _ROWS_MODES)


# ------------------------------------------------------------- the stages
@dataclass(frozen=True)
class _Record:
    """The record as every stage sees it: scaled to unit force peak and unit output RMS.

    Attributes
    ----------
    us, ys : (N,) ndarray
        ``u / uscale`` and ``y / yscale``.
    dt : float, s
    integrator : str
    uscale : float
        max|u|, units of u.
    yscale : float
        RMS of y, units of y.
    ynorm : float
        :math:`\\|y_s\\|`.
    sigma_known : float or None
        The given noise floor in scaled units.
    hint : float or None
        The noise the search steers by, scaled: ``sigma_known`` or :func:`_noise_hint`; None until
        :attr:`sigma_hint` first reads it (a noise-free record from rest that the lean starts fit to
        the precision floor never does, and skips its two partitions of the record).
    rigid_col : (N,) ndarray
        The rigid-body mode's response to ``us``.
    offset : bool
        Whether a constant output offset is fitted (the record does not start from rest).
    kind : str
        The canonical integrator name (:func:`~physzeros.algebra.integrators.canonical_integrator`;
        derived from ``integrator`` when not given).
    head : int
        :func:`~physzeros.identify.discrete.input_head` of ``us`` (derived with ``kind``).
    quiet : bool or None
        :func:`_quiet_start` of the unscaled record (:func:`_scale` decides it; None: not known,
        :func:`_diagnose` decides it again).
    """

    us: np.ndarray
    ys: np.ndarray
    dt: float
    integrator: str
    uscale: float
    yscale: float
    ynorm: float
    sigma_known: float | None
    hint: float | None
    rigid_col: np.ndarray
    offset: bool = False
    kind: str = ""
    head: int = 0
    quiet: bool | None = None

    def __post_init__(self):
        if not self.kind:  # a record made without them: derived here, as _scale does
            object.__setattr__(self, "kind", canonical_integrator(self.integrator))
            object.__setattr__(self, "head", discrete.input_head(self.us))

    @property
    def sigma_hint(self) -> float:
        """The noise the search steers by, scaled: ``sigma_known`` or :func:`_noise_hint` of ``ys``
        (computed on first read, then kept: the same value as computing it at once)."""
        h = self.hint
        if h is None:
            h = _noise_hint(self.ys)
            object.__setattr__(self, "hint", h)
        return h

    @property
    def N(self) -> int:
        return int(self.ys.size)

    @property
    def T(self) -> float:
        """Record length, s."""
        return self.N * self.dt

    def fit(self, omegas0, rigid: bool, first: tuple | None = None, lean_stop: bool = False,
            take_small: bool = False, by_mode: bool = False, qr: bool = False, take: float | None = None,
            chord: float | None = None) -> _Fit:
        """Variable projection from the flexible ``omegas0``, the rigid-body column in or out
        (``first``: :meth:`columns` at ``omegas0``, when already computed; ``lean_stop``: see :func:`_varpro`;
        ``by_mode``: see :meth:`columns`; ``qr``, ``take``, ``chord``: see :func:`_varpro`)."""
        return _varpro(
            self.us, self.ys, self.dt, self.integrator, omegas0, self.rigid_col if rigid else None, offset=self.offset,
            columns=lambda w: self.columns(w, rigid, by_mode=by_mode), first=first, lean_stop=lean_stop,
            take_small=take_small, qr=qr, take=take, chord=chord,
            values=None if chord is None else (lambda w: self.columns(w, rigid, derivatives=False, by_mode=by_mode)[0]),
        )

    def columns(self, omegas: np.ndarray, rigid: bool, *, derivatives: bool = True, by_mode: bool = False):
        """:func:`_columns` of this record (``(Phi, dPhi)``; ``dPhi`` None without ``derivatives``), bit for bit.

        The lean twin: the record's integrator and input head are known once
        (:func:`~physzeros.identify.discrete.responses_planned`); Phi is stacked
        as :func:`_columns` stacks it, so the same values in the same memory
        order (tested). ``by_mode``: the modes' modal form in scalar arithmetic
        (:func:`~physzeros.identify.discrete.modal_form_by_mode`: rounding-level, not bit for bit).
        """
        return self.stacked(discrete.responses_planned(omegas, self.us, self.dt, self.kind, self.head, derivatives,
                                                       by_mode), rigid)

    def stacked(self, h_dh: tuple, rigid: bool) -> tuple:
        """``(Phi, dPhi)`` of :meth:`columns` from the mode responses ``(h, dh)`` (``dh`` may be None)."""
        h, dh = h_dh
        return _stack(h, self.rigid_col if rigid else None, self.offset), (dh.T if dh is not None else None)

    def n_params(self, n_flex: int, rigid: bool) -> int:
        """Parameters of a fit: two per flexible mode, one for the rigid-body mode and for the offset."""
        return 2 * n_flex + int(rigid) + int(self.offset)

    def s_of(self, fit: _Fit) -> float:
        """The fit's residual RMS per degree of freedom, scaled units."""
        return float(np.sqrt(fit.rss / max(self.N - fit.n_cols, 1)))

    def better(self, big: _Fit, small: _Fit) -> tuple[bool, float]:
        """Is ``big`` (more parameters) significantly better than ``small``? (verdict, F statistic).

        F-test at false-alarm rate ``_F_ALPHA / N`` (a new mode's frequency is
        searched over ~N/2 independent values: Bonferroni), against the given
        noise floor when there is one; never once ``small`` is at the precision floor.
        """
        N = self.N
        dp = big.n_cols - small.n_cols
        if dp <= 0:
            return False, np.nan
        dof = max(N - big.n_cols, 1)
        if self.sigma_known is not None:
            sig2 = max(big.rss / dof, self.sigma_known**2)
            f = max(small.rss - big.rss, 0.0) / dp / sig2
        else:
            f = _f_stat(small.rss, big.rss, dp, dof)
        if np.sqrt(small.rss) / self.ynorm <= PRECISION_FLOOR:
            return False, f
        return f > float(fdtri(dp, dof, 1 - _F_ALPHA / N)), f


def _scale(u, y, dt, integrator, noise_floor, *, extremes: tuple | None = None) -> _Record:
    """The stages' view of the record (scaled; noise hint; rigid-body column; offset or not). ``extremes``:
    ``(u.min(), u.max(), y.min(), y.max())`` when known (then max|u| and max|y| are the larger of their
    magnitudes: the same values)."""
    if extremes is None:
        uscale = float(np.abs(u).max())
        ymax = None
    else:
        uscale = float(max(abs(extremes[0]), abs(extremes[1])))
        ymax = max(abs(extremes[2]), abs(extremes[3]))
    yscale = float(np.sqrt(np.add.reduce(y * y) / y.size))  # numpy.mean's sum and division
    us, ys = u / uscale, y / yscale
    sigma_known = None if noise_floor is None else noise_floor / yscale
    kind = canonical_integrator(integrator)
    rigid_col = discrete.rigid_response(us, dt, kind)
    rec = _Record(
        us=us,
        ys=ys,
        dt=dt,
        integrator=integrator,
        uscale=uscale,
        yscale=yscale,
        ynorm=float(np.sqrt(ys.dot(ys))),  # numpy.linalg.norm's arithmetic for a vector
        sigma_known=sigma_known,
        hint=sigma_known,  # None: the noise hint on first read (_Record.sigma_hint)
        rigid_col=rigid_col,
        kind=kind,
        head=discrete.input_head(us),
    )
    # the noise hint only where y[0] is beyond the thresholds that do not depend on it (_from_rest)
    quiet = _quiet_start(y, noise_floor, ymax)
    object.__setattr__(rec, "quiet", quiet)
    if not quiet and not _from_rest(y, float(rec.sigma_hint) * yscale, noise_floor):
        object.__setattr__(rec, "offset", True)
    return rec


def _from_rest(y: np.ndarray, noise: float, noise_floor: float | None) -> bool:
    """Whether y[0] is 0 within the noise: every mode's response is 0 at the first instant.

    ``noise`` is the noise seen in the data (units of y); the threshold is 5
    of it, 5 of the given noise floor, or 1e-6 of max|y|, whichever is largest.
    """
    return not abs(y[0]) > max(5 * noise, 1e-6 * np.abs(y).max(), 5 * (noise_floor or 0.0))


def _quiet_start(y: np.ndarray, noise_floor: float | None, ymax=None) -> bool:
    """Whether y[0] is 0 within :func:`_from_rest`'s thresholds that do not depend on the noise seen
    (1e-6 of max|y|, 5 of the given noise floor): then :func:`_from_rest` holds whatever the noise
    (``ymax``: max|y|, when known)."""
    return not abs(y[0]) > max(1e-6 * (np.abs(y).max() if ymax is None else ymax), 5 * (noise_floor or 0.0))


class _Starts:
    """The Hankel subspace that gives starting values, grown on demand to the rank an order needs."""

    def __init__(self, rec: _Record, n_modes: int, *, n_rows: int | None = None, grow: bool = True,
                 window: int = 24, columns: int | None = None, sub: Subspace | None = None, ls: bool = False,
                 blocked: bool = False):
        """``sub``: the subspace :func:`_subspace` gives for these rows, already built (the batched identifier's);
        ``ls``, ``blocked``: its poles by least squares, its factor by a blocked QR
        (:class:`~physzeros.identify.subspace.Subspace`'s ``ls``, ``blocked``)."""
        self.rec = rec
        self.sub = sub if sub is not None else _subspace(
            rec, n_rows=self.rows_for(n_modes) if n_rows is None else n_rows, window=window, columns=columns, ls=ls,
            blocked=blocked)
        self.full = not grow  # the record (or the caller) allows no more rows
        #: flexible starts per rank of the current subspace (:meth:`flexible`)
        self.flex: dict[int, np.ndarray] = {}
        #: the columns at a start :func:`_pick` chose, by (rigid, the start's bytes) (:meth:`columns_at`)
        self.first: dict[tuple, tuple] = {}

    def columns_at(self, w0: np.ndarray, rigid: bool) -> tuple | None:
        """:meth:`_Record.columns` at the start ``w0``, when :func:`_pick` computed them (taken once), else None."""
        return self.first.pop((rigid, w0.tobytes()), None) if self.first else None

    @staticmethod
    def rows_for(n_modes: int) -> int:
        """Block rows asked for ``n_modes`` modes at first."""
        return max(2 * n_modes + 4, 12)

    def grow(self, q: int) -> bool:
        """Rebuild with rows for rank ``q`` (at least twice as many); False when the record allows no more."""
        if self.full:
            return False
        r_old = self.sub.r
        try:
            sub = _subspace(self.rec, n_rows=max(q + 4, 2 * r_old))
        except IdentificationError:
            sub = None
        if sub is None or sub.r <= r_old:
            self.full = True
            return False
        self.sub = sub
        self.flex = {}
        self.first = {}
        return True

    def flexible(self, q: int) -> np.ndarray:
        """:func:`_flexible_start` of the current subspace at rank ``q``, computed once per rank."""
        w = self.flex.get(q)
        if w is None:
            w = self.flex[q] = _flexible_start(self.rec, self.sub, q)
        return w

    def supports(self, q: int) -> bool:
        """Whether a rank-``q`` subspace is available, growing it when needed."""
        while q > self.sub.r:
            if not self.grow(q):
                return False
        return True


def _rows(rec: _Record, n_rows: int) -> int:
    """``n_rows`` block rows as far as the record allows."""
    return min(n_rows, max(4, (rec.N // 2 - 2) // 2))


def _subspace(rec: _Record, *, n_rows: int, window: int = 24, columns: int | None = None, ls: bool = False,
              blocked: bool = False) -> Subspace:
    """The Hankel start with ``n_rows`` block rows, as far as the record allows."""
    n_rows = _rows(rec, n_rows)
    try:
        return Subspace(rec.us, rec.ys, n_rows=n_rows, offset=rec.offset, window=window, columns=columns, ls=ls,
                        blocked=blocked, head=rec.head)
    except np.linalg.LinAlgError as exc:  # pragma: no cover - SVD failure on finite data is rare
        raise IdentificationError(f"the subspace start failed: {exc}") from None


def _flexible_start(rec: _Record, sub: Subspace, q: int) -> np.ndarray:
    """The flexible omegas (rad/s, ascending) of the rank-``q`` poles."""
    _, flex = _modes_from_poles(sub.poles(q)[0], rec.N)
    flex = flex[flex < 1.5]  # a pole near z = -1 is no oscillating mode of an oversampled record
    return omegas_from_angles(flex, rec.dt, integrator=rec.integrator)


def _start(rec: _Record, starts: _Starts, n: int, rigid: bool) -> np.ndarray | None:
    """Starting flexible omegas (rad/s) for ``n`` modes from the subspace; None when it has too few."""
    want = n - int(rigid)
    if want < 0:
        return None
    if want == 0:
        return np.zeros(0)
    for q in (2 * n, 2 * n + 1, 2 * n + 2, 2 * n + 3):
        if not starts.supports(q):
            break
        w = starts.flexible(q)
        if w.size >= want:
            return w if w.size == want else _pick(w, want, rec, rigid, starts.first)
    return None


#: Hankel singular values below this fraction of the largest are rounding, not signal
#: (float64 records of a few thousand steps put rounding at 1e-16 .. 1e-11 of the largest).
_RANK_GAP = 1e-9
#: The small start's first rank gap (then ``_RANK_GAP``'s rank, when it differs and this one's fit misses the
#: precision floor): in 8-sample rows a mode weakly excited (a chirp that reaches it late) leaves singular
#: values of 1e-11 .. 1e-9 above the rounding (1e-16 .. 1e-13). On the 132 noise-free persistent-input records
#: of scripts/bench_identify.py (RK4, and again zoh) the two ranks differ on 22, and this one's fit reaches
#: the floor on all 22 (``_RANK_GAP``'s on 7); the floor decides either way, and a miss costs one fit.
_RANK_GAP_SMALL = 1e-12
#: Modes the Hankel rows are sized for at first; they grow when an order needs more.
_ROWS_MODES = 6
#: Block rows of the small subspace the shortcut tries first: ranks up to 8 (three flexible modes
#: and the rigid-body pair), enough for the chains of the paper; a larger rank uses the full rows.
_ROWS_SMALL = 8
#: Samples per block row the small subspace's output rows span with a persistent input (the full
#: one: 24); the shortcut's fit must still reach the precision floor, else the full subspace is used.
_WINDOW_SMALL = 8
#: Columns (time instants, every s-th: between this and twice as many) of the small subspace's
#: factorisation, above its 76 rows of input lags and outputs (58 + 18), so that its work no longer
#: grows with the record: 0.36 -> 0.20 ms per record against 200 columns, with the same fallbacks
#: (none) and Gauss-Newton evaluations (2.0 random, 2.8 chirp, 2.4 multisine) on the benchmark's chains.
_COLUMNS_SMALL = 120


#: Block rows of the lean start of a free response (:func:`_lean_free`): ranks up to 6 (three flexible
#: modes), enough for the chains of the paper; a larger rank, or no gap, uses the full rows.
_ROWS_LEAN = 8


def _lean_rank(sub: Subspace) -> int | None:
    """The rank :func:`_lean_free` takes its start at: the flexible modes' pairs below ``_RANK_GAP``, when
    there is such a gap inside the rows (None where there is none, or the rank is odd: no free response)."""
    sv = sub.sv.tolist()  # numpy.count_nonzero(sv > _RANK_GAP * sv[0]): the same product and comparisons
    cut = _RANK_GAP * sv[0]
    q = len([x for x in sv if x > cut])
    return None if (q == 0 or q % 2 or q >= sub.r) else q


def _lean_free(rec: _Record, rigid: bool, hi: int, starts: _Starts | None = None) -> _Search | None:
    """The shortcut for a free response's noise-free record: a Hankel matrix of ``_ROWS_LEAN`` block rows,
    its poles at the rank of its singular values' gap (``_RANK_GAP``), refined with ``lean_stop`` and ``take_small``; None
    where there is no gap below the rows, the rank's poles are not its flexible modes, or the fit misses
    the precision floor (then the full subspace decides, as before).

    The free-response subspace holds the flexible modes alone (the rigid-body polynomial is projected
    out): rank ``2 k`` for ``k`` flexible modes, so their starts come at that rank with no candidate to
    pick. ``starts``: that subspace already built (the batched identifier's, with the columns at the start
    in its ``first`` when it computed them). The twin is the full-size
    start (``small=False`` in :func:`_identify`): the same minimum of the same functional, so the same
    model to rounding (tested).
    """
    if starts is None:
        starts = _Starts(rec, 0, n_rows=_ROWS_LEAN, grow=False, ls=True)
    sub = starts.sub
    if sub.path == "MOESP":
        return None
    q = _lean_rank(sub)
    if q is None:
        return None  # no gap inside the rows (noise, or more modes than they hold)
    w0 = starts.flexible(q)
    n = w0.size + int(rigid)
    if w0.size != q // 2 or not 1 <= n <= hi or rec.N < _SAMPLES_PER_PARAM * rec.n_params(w0.size, rigid):
        return None
    fit = rec.fit(w0, rigid, first=starts.columns_at(w0, rigid), lean_stop=True, take_small=True)
    return _at_floor(rec, fit, rigid)


def _small_jump(rec: _Record, rigid: bool, hi: int, *, ls: bool = True, by_mode: bool = True,
                qr: bool = True, take: float | None = None, blocked: bool = True, chord: bool = True) -> _Search | None:
    """:func:`_jump` from the small persistent-input subspace (``_ROWS_SMALL`` block rows over
    ``_WINDOW_SMALL`` samples per row, ``_COLUMNS_SMALL`` columns), its ranks at ``_RANK_GAP_SMALL``
    then ``_RANK_GAP``, refined with ``lean_stop`` and ``take_small``; None where no fit reaches the
    precision floor.

    ``ls``: the subspace's shift equations by least squares (:func:`~physzeros.identify.subspace.ls_shift`,
    a third of the TLS's work; the poles at rank ``q`` are those of a noise-free record to rounding, and
    the start's own precision in 8-sample rows is ~1e-12 .. 1e-6 of the frequencies anyway);
    ``ls=False`` is the TLS twin (the same fit to rounding, tested). ``by_mode``: the fit's mode responses from
    the modal form computed mode by mode in scalar arithmetic
    (:func:`~physzeros.identify.discrete.modal_form_by_mode`, 36 us less per evaluation under RK4);
    ``by_mode=False`` is its array twin (the same fit to rounding, tested). ``qr``: the fit's solves from one QR
    per evaluation (:func:`_varpro`); ``qr=False`` its SVD-based twin (the same fit to rounding, tested).
    ``take``: the largest relative step taken unevaluated (None: ``_STEP_TAKE_SMALL``, read at the call);
    ``take=_STEP_TAKE`` is the twin with the pulses' bound (the same fit to rounding, tested).
    ``blocked``: the subspace's input-lag factor by a blocked QR (:func:`~physzeros.identify.subspace.r_factor`'s
    dgeqrt, 0.6-0.7x dgeqrf's time); ``blocked=False`` is the dgeqrf twin (the same fit to rounding, tested).
    ``chord``: a step up to ``_STEP_CHORD`` of the frequencies evaluated without derivatives and followed by a
    chord step from the first factor (:func:`_chord`: a chirp's second evaluation at half its cost);
    ``chord=False`` is the twin that evaluates it in full (the same fit to rounding, tested)."""
    starts = _Starts(rec, 0, n_rows=_ROWS_SMALL, grow=False, window=_WINDOW_SMALL, columns=_COLUMNS_SMALL, ls=ls,
                     blocked=blocked)
    return _jump(rec, starts, rigid, hi, lean_stop=True, gaps=(_RANK_GAP_SMALL, None), take_small=True,
                 by_mode=by_mode, qr=qr, take=_STEP_TAKE_SMALL if take is None else take,
                 chord=_STEP_CHORD if chord else None)


def _jump(rec: _Record, starts: _Starts, rigid: bool, hi: int, lean_stop: bool = False,
          gaps: tuple = (None,), take_small: bool = False, by_mode: bool = False, qr: bool = False,
          take: float | None = None, chord: float | None = None) -> _Search | None:
    """The shortcut of the order search: straight to the order the Hankel singular values show.

    A noise-free record's singular values drop by many decades after its rank
    (below ``_RANK_GAP`` of the largest); the rank counts the modes (a pair per
    flexible mode; with a persistent input the rigid-body pair is in it too, so
    the flexible poles at that rank are counted). The search's own fit at that order (same start, same
    refinement) is kept when its residual reaches the precision floor, where
    the search from one mode up stops too, with the same fit and rule;
    otherwise (noise, a mode too weak for the gap, more modes than the first
    rows show) None, and the search runs from one mode up. Only ``order_trials`` differs: it holds the one order.
    ``lean_stop`` (the small persistent-input start only) refines without the
    steps rounding cannot resolve (:func:`_varpro`): the same minimum to rounding.
    ``gaps``: the rank gaps tried in turn (None: ``_RANK_GAP``), each rank once,
    until one fit reaches the precision floor. ``chord``: see :func:`_varpro`.
    """
    sv = starts.sub.sv
    tried: set[int] = set()
    for gap in gaps:
        q = int(np.count_nonzero(sv > (_RANK_GAP if gap is None else gap) * sv[0]))
        if q in tried:
            continue
        tried.add(q)
        search = _jump_at(rec, starts, rigid, hi, q, lean_stop, take_small, by_mode, qr, take, chord)
        if search is not None:
            return search
    return None


def _jump_at(rec: _Record, starts: _Starts, rigid: bool, hi: int, q: int, lean_stop: bool,
             take_small: bool = False, by_mode: bool = False, qr: bool = False,
             take: float | None = None, chord: float | None = None) -> _Search | None:
    """:func:`_jump` at the rank ``q``: the fit at the order it shows, kept at the precision floor, else None."""
    sv = starts.sub.sv
    if q == sv.size:
        return None  # no gap among the singular values: noise, or more modes than rows
    if q == 0 or not starts.supports(q):
        return None
    if starts.sub.path == "MOESP":
        # the rigid-body pair is in this subspace: count the flexible poles (cached for the start)
        n = starts.flexible(q).size + int(rigid)
    else:
        # the free response's rigid-body polynomial is projected out: each flexible mode is a pair
        n = q // 2 + int(rigid)
    if not 1 <= n <= hi:
        return None
    w0 = _start(rec, starts, n, rigid)
    if w0 is None or rec.N < _SAMPLES_PER_PARAM * rec.n_params(w0.size, rigid):
        return None
    fit = rec.fit(w0, rigid, first=starts.columns_at(w0, rigid), lean_stop=lean_stop, take_small=take_small,
                  by_mode=by_mode, qr=qr, take=take, chord=chord)
    return _at_floor(rec, fit, rigid)


def _retry_starts(rec: _Record, fit: _Fit, prev: _Fit, w0: np.ndarray, rigid: bool) -> _Fit:
    """The best of ``fit`` and fits from more starts, when the subspace start left the order unexplained.

    The starts: the previous order's frequencies plus the new pole farthest from
    them, and each previous mode split in two by half the Rayleigh resolution
    (close modes the subspace merged).
    """
    unexplained = rec.s_of(fit) > 2.0 * rec.sigma_hint
    if not (unexplained and (fit.rss > 0.25 * prev.rss or not rec.better(fit, prev)[0]) and w0.size > prev.omegas.size):
        return fit
    p = prev.omegas
    starts = []
    if p.size:
        tiny = np.finfo(float).tiny
        dist = np.min(np.abs(np.log((w0[:, None] + tiny) / (p[None, :] + tiny))), axis=1)
        starts.append(np.append(p, w0[np.argmax(dist)]))
        for i, wi in enumerate(p):
            d = min(0.5 * np.pi / rec.T, 0.3 * wi)
            starts.append(np.concatenate([np.delete(p, i), [wi - d, wi + d]]))
    for s0 in starts:
        alt = rec.fit(np.sort(s0), rigid)
        if alt.rss < fit.rss:
            fit = alt
    return fit


@dataclass
class _Search:
    """What the order search fitted: every order in turn, and why it stopped ("" when by misses)."""

    fits: list
    trials: list
    rule: str
    last: int = 0  # the largest order the search tried (or found no start for)


def _search_order(rec: _Record, starts: _Starts, lo: int, hi: int, rigid: bool, given: bool) -> _Search:
    """Fit orders ``lo .. hi`` (modes, the rigid-body mode included when ``rigid``).

    Stops at the first of: the precision floor; the given noise floor; misses,
    orders that do not beat the best so far by the F-test (one miss when the
    residual is at the noise, else two); a record too short for more
    parameters (``_SAMPLES_PER_PARAM`` samples each); a Hankel matrix of the
    record that holds no more poles (its rows cannot grow, or two orders in a
    row above ``_ROWS_MODES`` find no starting values); ``hi``.
    """
    N = rec.N
    nr = int(rigid)
    fits: list[_Fit] = []
    trials: list[OrderTrial] = []
    rule = ""
    misses = no_start = 0
    last = lo
    for n in range(lo, hi + 1):
        last = n
        w0 = _start(rec, starts, n, rigid)
        if w0 is None:
            if given:
                raise IdentificationError(f"could not find starting values for n_modes={n} from the record")
            no_start += 1
            if (starts.full and 2 * n > starts.sub.r) or (n > _ROWS_MODES and no_start >= 2):
                break  # the record's Hankel matrix holds no poles for more modes
            continue
        no_start = 0
        p_count = rec.n_params(w0.size, rigid)
        if N < _SAMPLES_PER_PARAM * p_count:
            if given or not fits:
                raise IdentificationError(
                    f"record of {N} samples is too short for {n} modes ({p_count} parameters): "
                    f"need at least {_SAMPLES_PER_PARAM} samples per parameter"
                )
            rule = f"record length ({N} samples) limits the order to {fits[-1].omegas.size + nr} modes"
            break
        fit = rec.fit(w0, rigid, first=starts.columns_at(w0, rigid))
        if fits:
            fit = _retry_starts(rec, fit, fits[-1], w0, rigid)
        f = rec.better(fit, fits[-1])[1] if fits else np.nan
        rel = np.sqrt(fit.rss) / rec.ynorm
        trials.append(OrderTrial(fit.omegas.size + nr, rigid, float(rel), float(f), _readonly(np.concatenate([[0.0] * nr, fit.omegas]))))
        if given:
            fits.append(fit)
            rule = "n_modes given"
            break
        best_prev = min(fits, key=lambda g: g.rss) if fits else None
        if best_prev is not None and not rec.better(fit, best_prev)[0]:
            misses += 1
        else:
            misses = 0
        fits.append(fit)
        if rel <= PRECISION_FLOOR:
            rule = f"residual {rel:.2g} at the precision floor {PRECISION_FLOOR:g}"
            break
        if rec.sigma_known is not None and rec.s_of(fit) <= 1.05 * rec.sigma_known:
            rule = "residual reached the given noise floor"
            break
        if misses >= (1 if rec.s_of(fit) <= 2.0 * rec.sigma_hint else 2):
            break
    if not fits:
        raise IdentificationError("no order could be fitted to the record")
    return _Search(fits, trials, rule, last)


def _choose(rec: _Record, search: _Search, given: bool) -> tuple[_Fit, str, bool]:
    """(the smallest order that no larger order beats significantly, the order rule, residual still dropping at the last order)."""
    fits = search.fits
    chosen = fits[-1]
    for i, g in enumerate(fits):
        if not any(rec.better(h, g)[0] for h in fits[i + 1 :]):
            chosen = g
            break
    if search.rule:
        return chosen, search.rule, False
    if chosen is fits[-1] and not given and len(fits) > 1 and rec.better(fits[-1], fits[-2])[0]:
        return chosen, f"largest order tried ({search.last} modes)", True
    return chosen, f"F-test (false-alarm rate {_F_ALPHA:g}): more modes do not lower the residual beyond noise", False


def _residue_z(fit: _Fit, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(residues, their standard errors, |residue| / standard error), scaled units, rigid first; no offset."""
    k = fit.omegas.size
    n = fit.n_modes
    alpha = fit.alpha[:n]
    a_std = np.sqrt(np.maximum(np.diag(cov)[k : k + n], 0.0))
    z = np.abs(alpha) / np.where(a_std > 0, a_std, _TINY)
    return alpha, a_std, z


def _none_weak(fit: _Fit, cov: np.ndarray) -> bool:
    """Whether :func:`_prune` finds no weak residue in ``fit`` (its test in Python floats: the same
    IEEE operations as :func:`_residue_z` and the comparisons, for the usual case of a fit to keep);
    False also where a value is not finite or there is no residue (the array test decides then)."""
    k = fit.omegas.size
    n = fit.n_modes
    alpha = fit.alpha[:n].tolist()
    var = cov.diagonal()[k : k + n].tolist()
    if not alpha or not all(math.isfinite(x) for x in alpha + var):
        return False
    amax = max(abs(a) for a in alpha)
    for a, v in zip(alpha, var):
        std = math.sqrt(v) if v > 0.0 else 0.0  # numpy.sqrt(numpy.maximum(v, 0))
        if abs(a) / (std if std > 0 else _TINY) < _Z_RESIDUE or abs(a) <= 1e-12 * amax:
            return False
    return True


def _prune(rec: _Record, fit: _Fit, first: tuple | None = None) -> tuple[_Fit, list[RejectedMode], tuple | None]:
    """Drop the least significant mode (:math:`|\\alpha| < 3\\sigma_\\alpha`, or below 1e-12 of the largest)
    and refit, until every mode left is significant or none would be.

    Returns the final fit, the rejected modes, and the final fit's
    :func:`_covariance` when it was computed here (else None). ``first``: :func:`_covariance` of ``fit``,
    when already computed.
    """
    rejected: list[RejectedMode] = []
    cov_s2 = None
    for _ in range(fit.n_modes):
        cov_s2 = _covariance(fit, rec.N) if first is None else first
        first = None
        cov = cov_s2[0]
        if _none_weak(fit, cov):
            return fit, rejected, cov_s2
        nr = int(fit.rigid)
        alpha, a_std, z = _residue_z(fit, cov)
        amax = np.max(np.abs(alpha)) if alpha.size else 0.0
        weak = (z < _Z_RESIDUE) | (np.abs(alpha) <= 1e-12 * amax)
        if not np.any(weak) or weak.sum() == weak.size:
            return fit, rejected, cov_s2
        i = int(np.argmin(z))
        om_all = np.concatenate([[0.0] * nr, fit.omegas])
        rejected.append(
            RejectedMode(
                float(om_all[i]),
                float(alpha[i] * rec.yscale / rec.uscale),
                float(a_std[i] * rec.yscale / rec.uscale),
                f"residue {alpha[i] * rec.yscale / rec.uscale:.3g} is within {_Z_RESIDUE:g} standard errors "
                f"({a_std[i] * rec.yscale / rec.uscale:.3g}) of zero: not supported by the data",
            )
        )
        if i < nr:
            fit = rec.fit(fit.omegas, False)
        else:
            fit = rec.fit(np.delete(fit.omegas, i - nr), fit.rigid)
    return fit, rejected, None


def _check_resolvable(rec: _Record, fit: _Fit) -> None:
    """Refuse a fit whose lowest flexible mode turns less than half a period, or with too few samples per parameter."""
    N, T = rec.N, rec.T
    if fit.omegas.size and fit.omegas[0] * T < np.pi:
        raise IdentificationError(
            f"the lowest flexible mode found, omega = {fit.omegas[0]:.6g} rad/s, completes "
            f"{fit.omegas[0] * T / (2 * np.pi):.3g} periods in the record ({T:.6g} s): need at least half a period"
        )
    n_par = fit.n_cols
    if N < _SAMPLES_PER_PARAM * n_par:
        raise IdentificationError(
            f"record of {N} samples is too short for {n_par} parameters: need {_SAMPLES_PER_PARAM} samples per parameter"
        )


def _check_significant(rec: _Record, fit: _Fit, unc: _Uncertainty) -> None:
    """Refuse a model that is not modal at all: no residue significant and the whole fit no better
    than no model (F-test at ``_F_ALPHA``); pure noise, or a static gain.

    Both conditions: residues can all be insignificant one by one while the
    model explains the record to rounding (two modes closer than the record
    resolves share one response); that is a resolution limit, not noise.
    """
    # |residue| / std >= _Z_RESIDUE for some mode (Python floats: the same division and comparison)
    if fit.n_modes and any(abs(a) / (s if s > 0 else _TINY) >= _Z_RESIDUE
                           for a, s in zip(unc.model.residues.tolist(), unc.residue_std.tolist())):
        return
    z = np.abs(unc.model.residues) / np.where(unc.residue_std > 0, unc.residue_std, _TINY)
    N, p = rec.N, fit.n_cols
    dof = max(N - p, 1)
    total = rec.ynorm**2
    f = max(total - fit.rss, 0.0) / max(p, 1) / max(fit.rss / dof, _TINY * total)
    if fit.n_modes and f > float(fdtri(max(p, 1), dof, 1 - _F_ALPHA)):
        return
    raise IdentificationError(
        f"no mode is significant: every residue is within {_Z_RESIDUE:g} standard errors of zero "
        f"(largest |residue|/std {np.max(z, initial=0.0):.2g}) and the model explains "
        f"{100 * max(1 - fit.rss / total, 0.0):.2g} % of the record, no more than noise would; "
        "the record looks like noise or a static gain, not a modal response"
    )


@dataclass(frozen=True)
class _Uncertainty:
    """The final fit in physical units with its covariance (see :class:`Identification`)."""

    model: ModalModel
    covariance: np.ndarray
    omega_std: np.ndarray
    residue_std: np.ndarray
    degree_rtol: float
    s2: float  # residual variance per degree of freedom, scaled units
    offset: float | None  # units of y; None when not fitted
    offset_std: float | None


def _uncertainty(rec: _Record, fit: _Fit, cov_s2: tuple | None = None) -> _Uncertainty:
    """Unscale the fit and its covariance (``cov_s2``, :func:`_covariance` of ``fit``, computed when None)
    into (omegas incl. rigid, residues) order; the degree-drop tolerance."""
    cov, s2 = _covariance(fit, rec.N) if cov_s2 is None else cov_s2
    k = fit.omegas.size
    nr = int(fit.rigid)
    n = nr + k
    ratio = rec.yscale / rec.uscale
    omegas = np.concatenate([[0.0] * nr, fit.omegas])
    residues = fit.alpha[:n] * ratio
    offset = offset_std = None
    if fit.offset:
        offset = float(fit.alpha[n] * rec.yscale)
        offset_std = float(np.sqrt(max(cov[k + n, k + n], 0.0)) * rec.yscale)
        cov = cov[: k + n, : k + n]
    C = np.zeros((2 * n, 2 * n))
    scale = np.array([1.0] * k + [ratio] * n)  # ones for the omegas, the residues' unit ratio
    C[nr:, nr:] = cov * (scale[:, None] * scale[None, :])  # flexible omegas, then residues: all but the rigid omega
    d = C.diagonal()
    omega_std = np.sqrt(np.maximum(d[:n], 0.0))
    residue_std = np.sqrt(np.maximum(d[n:], 0.0))
    Ca = C[n:, n:]
    sum_std = float(np.sqrt(max(Ca.sum(), 0.0)))
    denom = float(np.abs(residues).sum()) or 1.0
    degree_rtol = max(_Z_DEGREE * sum_std / denom, 100 * _EPS)
    return _Uncertainty(
        ModalModel._trusted(omegas, residues), C, omega_std, residue_std, float(degree_rtol), float(s2), offset, offset_std
    )


#: A residual whose RMS is above this fraction of the signal's is not explained by the model.
_UNEXPLAINED = 0.3
#: Standard deviations of the residual's lag-1 autocorrelation (1/sqrt(N) for white noise)
#: beyond which the residual is not white.
_Z_WHITE = 5.0


def _diagnose(rec: _Record, y: np.ndarray, fit: _Fit, unc: _Uncertainty, still_drops: int, max_modes, noise_floor) -> list[str]:
    """Warnings about the fit: not converged, order maybe higher, residual not explained, not from rest.

    ``still_drops`` is the last order tried when the residual was still dropping there, else 0.
    """
    warns: list[str] = []
    s2 = unc.s2
    if not fit.converged:
        warns.append("Gauss-Newton stopped at its iteration limit before converging")
    rel = float(np.sqrt(fit.rss) / rec.ynorm)
    if still_drops and np.sqrt(s2) > 2.0 * rec.sigma_hint and rel > PRECISION_FLOOR:
        limit = "max_modes" if max_modes is not None else "the record's Hankel matrix gives starting values for"
        warns.append(
            f"the residual still drops at {still_drops} modes and stays above the noise: the order may be higher than {limit}"
        )
    noise_std = float(np.sqrt(s2) * rec.yscale)
    if noise_floor is not None and noise_std > 3 * noise_floor and rel > PRECISION_FLOOR:
        warns.append(f"residual RMS {noise_std:.3g} is above 3x the given noise floor {noise_floor:.3g}")
    if rel > _ROUNDING_REGIME:
        warns.extend(_unexplained(rec, fit, rel))
    if unc.offset is not None:
        warns.append(
            f"y[0] = {y[0]:.6g} is not 0: the record does not start from rest; fitted a constant output offset "
            f"{unc.offset:.6g} +- {unc.offset_std:.2g} (subtract it, or start the record before the force, to avoid it)"
        )
    elif not (rec.quiet if rec.quiet is not None else _quiet_start(y, noise_floor)):
        # (else at rest whatever the noise: no hint needed; _scale decided it on the same y)
        # judged against the noise seen in the data itself (sigma_hint), not the fit's residual:
        # an offset inflates the residual and would hide itself
        noise_seen = min(noise_std, float(rec.sigma_hint) * rec.yscale)
        if not _from_rest(y, noise_seen, noise_floor):
            warns.append(
                f"y[0] = {y[0]:.6g} is not 0 (noise {noise_seen:.3g}): the record may not start from rest "
                "(subtract the initial displacement, or start the record before the force)"
            )
    return warns


def _unexplained(rec: _Record, fit: _Fit, rel: float) -> list[str]:
    """A warning when the residual is near the signal or far from white (lag-1 autocorrelation)."""
    N = rec.N
    Phi = _columns(fit.omegas, rec.rigid_col if fit.rigid else None, rec.us, rec.dt, rec.integrator, fit.offset)[0]
    e = rec.ys - Phi @ fit.alpha
    ee = float(e @ e)
    rho = float(e[1:] @ e[:-1]) / ee if ee > 0 else 0.0
    cause = "the record may be damped or nonlinear, which this undamped linear model cannot fit"
    if rel > _UNEXPLAINED:
        return [f"the model explains little of the record (residual {rel:.2g} of the signal RMS): {cause}"]
    if abs(rho) * np.sqrt(N) > _Z_WHITE:
        return [
            f"the residual is not white noise (lag-1 autocorrelation {rho:.2f}, white noise stays within "
            f"{_Z_WHITE / np.sqrt(N):.2g}): {cause}, or a mode was missed"
        ]
    return []


def _pick(w: np.ndarray, want: int, rec: _Record, rigid: bool, keep: dict | None = None) -> np.ndarray:
    r"""The ``want`` candidate frequencies that carry most of the record's energy.

    One linear least-squares fit of all candidates' residues; each candidate's
    weight is :math:`|\alpha_i|\,\|h(\omega_i)\|`. With ``keep`` (a dict), the
    chosen modes' columns ``(Phi, dPhi)``, as :meth:`_Record.columns` gives
    them for the returned frequencies (each mode's response is computed row by
    row, the same bits among any other modes; tested), are stored under
    ``(rigid, frequencies' bytes)``, so that the fit from them need not
    compute them again.
    """
    h, dh = discrete.responses_planned(w, rec.us, rec.dt, rec.kind, rec.head, keep is not None)
    Phi = h.T if not rigid else np.column_stack([h.T, rec.rigid_col])
    if rec.offset:
        Phi = np.column_stack([Phi, np.ones(rec.N)])
    a, _ = _solve(Phi, rec.ys)
    weight = np.abs(a[: w.size]) * np.linalg.norm(h, axis=1)
    top = np.argsort(weight)[::-1][:want]
    chosen = np.sort(w[top])
    if keep is not None and dh is not None:
        sel = top[np.argsort(w[top], kind="stable")]
        if np.array_equal(w[sel], chosen):
            keep[(rigid, chosen.tobytes())] = (_stack(h[sel], rec.rigid_col if rigid else None, rec.offset), dh[sel].T)
    return chosen


def _at_floor(rec: _Record, fit: _Fit, rigid: bool) -> _Search | None:
    """A one-fit search from ``fit`` where its residual is at the precision floor, else None (the lean
    starts' acceptance: :func:`_lean_free`, :func:`_jump_at`)."""
    rel = math.sqrt(fit.rss) / rec.ynorm  # numpy.sqrt's correctly rounded root, in Python floats
    if not rel <= PRECISION_FLOOR:
        return None
    # (the omegas, the rigid-body mode's 0 first: from a list, the same values as concatenating)
    trial = OrderTrial(fit.n_modes, rigid, float(rel), np.nan, _readonly([0.0] * int(rigid) + fit.omegas.tolist()))
    return _Search([fit], [trial], f"residual {rel:.2g} at the precision floor {PRECISION_FLOOR:g}")
