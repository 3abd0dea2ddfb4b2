r"""Zeros and poles of viscously damped chains: the pencil, the Rayleigh closed form, the damped modal model.

.. math::

    M q'' + C q' + K q = b u, \qquad y = c^T q, \qquad
    G(s) = c^T (M s^2 + C s + K)^{-1} b.

*Poles* are the eigenvalues of the first-order pencil :math:`(A, E)` with
:math:`x = (q, v)`, :math:`A = [[0, I], [-K, -C]]`, :math:`E = \mathrm{diag}(I, M)`
(rigid-body poles included). *Zeros* are the finite generalised eigenvalues of
the Rosenbrock pencil

.. math::

    \begin{bmatrix} A & B \\ C_y & 0 \end{bmatrix}
    - s \begin{bmatrix} E & 0 \\ 0 & 0 \end{bmatrix}, \qquad
    B = (0, b), \quad C_y = (c^T, 0),

with the zeros that cancel an invisible mode (zero residue) removed, so that
they are the zeros of the transfer function, as for undamped models
(``ModalModel.minimal``). The pencil's infinite eigenvalues are discarded on
``|beta| <= INFINITE_RTOL * |alpha|`` after the frequency axis is scaled by
the largest undamped frequency (:func:`pencil_zeros`).

*Rayleigh damping* :math:`C = a M + b K` has a closed form, the independent
twin of the pencil (docs/theory.md, "Viscous damping"): with
:math:`\lambda = (s^2 + a s)/(1 + b s)`,
:math:`G(s) = G_\text{undamped}(\lambda)/(1 + b s)`, so every root
:math:`S^*` of the undamped :math:`N(S)` gives the two zeros of
:math:`s^2 + (a - b S^*) s - S^* = 0`, and :math:`n - \deg N - 1` more zeros
sit at :math:`s = -1/b` (:func:`rayleigh_zeros`, :func:`rayleigh_zeros_batched`).

*The damped modal model* (:class:`DampedModalModel`) is the form shared with
the black-box identifier:

.. math::

    G(s) = \frac{\alpha_R}{s^2} + \frac{\beta_R}{s}
         + \sum_i \frac{r_i}{s - p_i},

poles :math:`p_i \ne 0` in conjugate pairs with conjugate (complex) residues
:math:`r_i`, real poles with real residues. Its zeros come from the pencil of
its own real block realisation, a twin of the matrix pencil.

Types of a damped zero: ``CMP``/``CNMP`` (complex, left/right half plane),
``RMP``/``RNMP`` (real, left/right), ``ORIGIN`` (at 0), and ``MMP`` only for a
zero on the imaginary axis to rounding (:data:`AXIS_RTOL`); a zero within
:data:`ORIGIN_RTOL` of the frequency scale is at the origin (QZ splits a double
zero there by about sqrt(eps)) and is reported at exactly 0. Real or complex is
decided by LAPACK's real eigenvalue solver (a real eigenvalue has an
imaginary part of exactly zero). ``undamped_type`` is the type of the undamped
zero a damped zero continues from as the damping is scaled to zero
(:func:`track_zeros`), or None when it comes in from infinity.

This module is pure numpy/scipy.

References
----------
.. [1] H. H. Rosenbrock, *State-space and Multivariable Theory*, Nelson (1970):
   the system matrix and invariant zeros.
.. [2] A. Emami-Naeini, P. Van Dooren, "Computation of zeros of linear
   multivariable systems", Automatica 18(4), 415-430 (1982).
.. [3] S. Rath, S. Awtar, "On the zeros of three-DoF damped flexible
   systems", J. Sound and Vibration (2023).
.. [4] Lord Rayleigh, *The Theory of Sound*, vol. 1, sec. 97 (1877):
   proportional damping keeps the undamped mode shapes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from physzeros._checks import readonly as _readonly
from physzeros.algebra.modal import DEGREE_RTOL, RESIDUE_RTOL, ModalModel
from physzeros.cores import one_blas_thread
from physzeros.errors import InputError, ModelError

__all__ = [
    "DAMPED_ZERO_TYPES",
    "DAMPING_KINDS",
    "INFINITE_RTOL",
    "AXIS_RTOL",
    "ORIGIN_RTOL",
    "RAYLEIGH_RTOL",
    "DampedZero",
    "DampedModalModel",
    "Rayleigh",
    "ZeroTrack",
    "first_order",
    "poles",
    "pencil_zeros",
    "transfer_zeros",
    "rayleigh_fit",
    "rayleigh_zeros",
    "rayleigh_zeros_batched",
    "rayleigh_response",
    "zero_type",
    "damping_ratios",
    "track_zeros",
    "damped_zeros",
    "DampedAnalysis",
    "damped_analysis",
]

#: Types of a damped zero (``MMP`` only on the imaginary axis to rounding).
DAMPED_ZERO_TYPES = ("CMP", "CNMP", "RMP", "RNMP", "ORIGIN", "MMP")
#: What :func:`rayleigh_fit` can say about C.
DAMPING_KINDS = ("none", "rayleigh", "non-proportional")
#: A generalised eigenvalue alpha/beta of the frequency-scaled pencil is infinite
#: when |beta| <= INFINITE_RTOL |alpha|: QZ returns a simple infinite eigenvalue with
#: |beta| ~ 1e-16 |alpha|, but a double one (a Jordan block at infinity: the
#: numerator's leading coefficients cancel, e.g. weights of disjoint support) split
#: by ~sqrt(eps) ~ 1.5e-8, which reads as a spurious pair of zeros at ~1e7-1e8
#: times the frequency scale (a random 4-mass chain with a damper on every spring
#: got a CNMP pair at 3.6e7 times its largest frequency). 1e-6 is the origin's
#: tolerance (ORIGIN_RTOL) seen through s -> 1/s, 60x above that split: a zero
#: beyond 1e6 times the largest undamped frequency counts as at infinity.
INFINITE_RTOL = 1e-6
#: The same test on the pencil of a modal model's own realisation
#: (:meth:`DampedModalModel.zeros`): that realisation is minimal and its degree
#: drop is removed by count (:meth:`DampedModalModel.relative_degree`), so only
#: simple infinite eigenvalues (|beta| ~ 1e-16 |alpha|) are left to discard, and
#: an identified model's far zeros keep their own uncertainty (a noisy zero far out
#: is dropped there, by its standard error, not by this cut).
REALIZATION_INFINITE_RTOL = 1e-10
#: A damped zero is on the imaginary axis (MMP) when |Re s| <= AXIS_RTOL |s|: rounding of a
#: backward-stable QZ is a few ulp of the pencil's norm.
AXIS_RTOL = 1e-12
#: A damped zero is at the origin (ORIGIN) when |s| <= ORIGIN_RTOL times the frequency scale: a
#: double zero there (a sensor blind to a static deflection, or one of the pair cancelling an
#: invisible pole at 0, e.g. a relative sensor on a chain damped to ground) comes out of QZ split
#: by about sqrt(eps) ~ 1.5e-8 of the scale, in any direction, and would otherwise be typed CNMP
#: or RNMP; 1e-6 leaves a factor of 60 above that. The one home of the rule: the analysis, the
#: identified types and damped placement all type through :func:`zero_type`.
ORIGIN_RTOL = 1e-6
#: C counts as a M + b K when the least-squares residual is at most RAYLEIGH_RTOL
#: times ||C||_F: MuJoCo stores the damping exactly and linear springs give K
#: to rounding, so a proportional C fits to ~1e-15, a non-proportional one to O(1).
RAYLEIGH_RTOL = 1e-9


# ---------------------------------------------------------------- the pencils


def _as_system(M, C, K, b, c):
    M = np.asarray(M, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    b = np.asarray(b, dtype=float).ravel()
    c = np.asarray(c, dtype=float).ravel()
    n = M.shape[0] if M.ndim == 2 else -1
    if M.shape != (n, n) or C.shape != (n, n) or K.shape != (n, n) or b.shape != (n,) or c.shape != (n,):
        raise ModelError(
            f"matrices must be M, C, K (n,n) and b, c (n,); got {M.shape}, {C.shape}, {K.shape}, {b.shape}, {c.shape}"
        )
    return M, C, K, b, c


def _frequency_scale(M: np.ndarray, K: np.ndarray, C: np.ndarray) -> float:
    """The largest undamped frequency (rad/s), or the largest damping rate when K = 0; 1 when both vanish."""
    lam = scipy.linalg.eigvalsh(K, M)
    w = float(np.sqrt(max(float(np.max(np.abs(lam))), 0.0)))
    if w > 0.0:
        return w
    d = float(np.max(np.abs(scipy.linalg.eigvals(C, M))))
    return d if d > 0.0 else 1.0


def first_order(M, C, K, b, c) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""The first-order form :math:`E x' = A x + B u`, :math:`y = C_y x` with :math:`x = (q, q')`.

    Returns
    -------
    A, E : (2n, 2n) ndarray
    B : (2n,) ndarray
    Cy : (2n,) ndarray
    """
    M, C, K, b, c = _as_system(M, C, K, b, c)
    n = b.size
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    E = np.zeros((2 * n, 2 * n))  # block_diag(I, M), assembled directly
    E[:n, :n] = np.eye(n)
    E[n:, n:] = M
    return A, E, np.concatenate([np.zeros(n), b]), np.concatenate([c, np.zeros(n)])


def _sorted(z: np.ndarray) -> np.ndarray:
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((z.imag, z.real, np.abs(z)))]


def poles(M, C, K) -> np.ndarray:
    """All poles (rad/s): the eigenvalues of the first-order pencil, rigid-body ones included.

    Returns
    -------
    (2n,) complex ndarray
        Sorted by magnitude, then real part, then imaginary part.
    """
    n = np.asarray(M).shape[0]
    A, E, _, _ = first_order(M, C, K, np.zeros(n), np.zeros(n))
    return _sorted(scipy.linalg.eigvals(A, E))


def _finite_eigs(P: np.ndarray, Q: np.ndarray, scale: float, rtol: float = INFINITE_RTOL) -> np.ndarray:
    """Finite generalised eigenvalues of (P, Q), P's state block scaled by 1/scale before QZ."""
    ab = scipy.linalg.eigvals(P, Q, homogeneous_eigvals=True)
    alpha, beta = ab[0], ab[1]
    finite = np.abs(beta) > rtol * np.abs(alpha)
    return alpha[finite] / beta[finite] * scale


def _statespace_zeros(A: np.ndarray, E: np.ndarray, B: np.ndarray, Cy: np.ndarray, scale: float,
                      rtol: float = INFINITE_RTOL) -> np.ndarray:
    """Finite zeros of the Rosenbrock pencil of (A, E, B, Cy), frequencies in units of ``scale``."""
    m = A.shape[0]
    P = np.zeros((m + 1, m + 1))
    P[:m, :m] = A / scale
    P[:m, m] = B / scale
    P[m, :m] = Cy
    Q = np.zeros((m + 1, m + 1))
    Q[:m, :m] = E
    return _finite_eigs(P, Q, scale, rtol)


def pencil_zeros(M, C, K, b, c) -> np.ndarray:
    """Invariant zeros (rad/s): every finite generalised eigenvalue of the Rosenbrock pencil.

    These include the zeros that cancel an invisible mode; :func:`transfer_zeros`
    removes them.

    Returns
    -------
    complex ndarray, sorted
    """
    M, C, K, b, c = _as_system(M, C, K, b, c)
    A, E, B, Cy = first_order(M, C, K, b, c)
    return _sorted(_statespace_zeros(A, E, B, Cy, _frequency_scale(M, K, C)))


def _keep_smallest(z: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` zeros of smallest magnitude (a conjugate pair has one magnitude, so stays whole)."""
    z = _sorted(z)
    if z.size <= count:
        return z
    return z[:count]


def _remove_nearest(z: np.ndarray, targets: list[complex]) -> np.ndarray:
    left = [complex(x) for x in np.asarray(z, dtype=complex)]
    for t in targets:
        if not left:
            break
        k = int(np.argmin([abs(x - t) for x in left]))
        left.pop(k)
    return np.array(left, dtype=complex)


def transfer_zeros(M, C, K, b, c, *, residue_rtol: float = RESIDUE_RTOL) -> np.ndarray:
    """Zeros of the transfer function (rad/s): the pencil's, less those cancelling invisible modes.

    A mode is invisible when its residue is at most ``residue_rtol`` times the
    largest (:meth:`DampedModalModel.from_matrices`); the pencil zero nearest
    to each of its poles is removed (two at the origin for an invisible
    rigid-body mode).

    Returns
    -------
    complex ndarray, sorted
    """
    z = pencil_zeros(M, C, K, b, c)
    modal = DampedModalModel.from_matrices(M, C, K, b, c, residue_rtol=residue_rtol)
    return _sorted(_remove_nearest(z, modal.invisible_poles()))


# ----------------------------------------------------------- the modal model


@dataclass(frozen=True)
class DampedModalModel:
    r"""Poles and residues of :math:`G(s) = \alpha_R/s^2 + \beta_R/s + \sum_i r_i/(s - p_i)`.

    Attributes
    ----------
    poles : (m,) complex ndarray, rad/s
        Nonzero poles, closed under conjugation (complex ones in conjugate
        pairs), sorted by magnitude then imaginary part.
    residues : (m,) complex ndarray
        Their residues, conjugate for conjugate poles (m per N s^2 for a
        translation chain: 1/kg times rad/s).
    alpha_R : float
        Coefficient of 1/s^2 (the rigid-body residue, 1/kg for a translation chain).
    beta_R : float
        Coefficient of 1/s (a pole at the origin, e.g. a free mass damped to ground).
    """

    poles: np.ndarray
    residues: np.ndarray
    alpha_R: float = 0.0
    beta_R: float = 0.0
    #: poles from_matrices dropped as invisible (rad/s); not part of the model's identity
    invisible: tuple[complex, ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self):
        p = np.atleast_1d(np.asarray(self.poles, dtype=complex))
        r = np.atleast_1d(np.asarray(self.residues, dtype=complex))
        if p.ndim != 1 or r.shape != p.shape:
            raise InputError(f"poles and residues must be 1-D of one length, got shapes {p.shape} and {r.shape}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            raise InputError("poles and residues must be finite: got NaN or infinity")
        if np.any(p == 0):
            raise InputError("a pole at the origin belongs in alpha_R (1/s^2) or beta_R (1/s), not in poles")
        order = np.lexsort((p.imag, np.abs(p)))
        object.__setattr__(self, "poles", _readonly(p[order], dtype=complex))
        object.__setattr__(self, "residues", _readonly(r[order], dtype=complex))
        object.__setattr__(self, "alpha_R", float(self.alpha_R))
        object.__setattr__(self, "beta_R", float(self.beta_R))

    @classmethod
    def from_matrices(cls, M, C, K, b, c, *, residue_rtol: float = RESIDUE_RTOL,
                      rigid_rtol: float = 1e-10) -> "DampedModalModel":
        r"""The modal form of :math:`(M, C, K, b, c)`, invisible modes (relative residue <= ``residue_rtol``) dropped.

        The rigid-body subspace (null space of both K and C, to ``rigid_rtol``
        of their largest eigenvalue) decouples: it gives :math:`\alpha_R =
        \sum (c^T u)(b^T u)` over M-orthonormal rigid vectors u. The rest is
        the first-order eigenproblem on the M-orthogonal complement, with
        residues :math:`r_i = (C_y V)_i (V^{-1} B)_i` from the eigenvector
        matrix V; a pole within ``rigid_rtol`` of the frequency
        scale of the origin enters :math:`\beta_R`.
        """
        M, C, K, b, c = _as_system(M, C, K, b, c)
        n = b.size
        L = np.linalg.cholesky(M)
        Li = scipy.linalg.solve_triangular(L, np.eye(n), lower=True)
        # mass-normalised coordinates: q = L^-T x
        Kt = Li @ K @ Li.T
        Ct = Li @ C @ Li.T
        bt, ct = Li @ b, Li @ c
        S = np.vstack([Kt, Ct])
        _, sv, vt = np.linalg.svd(S)
        smax = max(float(sv[0]) if sv.size else 0.0, np.finfo(float).tiny)
        rank = int(np.sum(sv > rigid_rtol * smax))
        R = vt[rank:].T  # orthonormal rigid vectors in x
        # their orthogonal complement (the identity when nothing is rigid: a rotation costs digits)
        F = np.linalg.qr(R, mode="complete")[0][:, R.shape[1]:] if R.size else np.eye(n)
        alpha_R = float(np.sum((ct @ R) * (bt @ R))) if R.size else 0.0
        scale = _frequency_scale(M, K, C)
        poles_, res = np.zeros(0, complex), np.zeros(0, complex)
        beta_R = 0.0
        if rank:
            Kf, Cf = F.T @ Kt @ F, F.T @ Ct @ F
            bf, cf = F.T @ bt, F.T @ ct
            A = np.block([[np.zeros((rank, rank)), np.eye(rank)], [-Kf, -Cf]])
            B = np.concatenate([np.zeros(rank), bf])
            Cy = np.concatenate([cf, np.zeros(rank)])
            lam, V = np.linalg.eig(A)
            r = (Cy @ V) * np.linalg.solve(V, B)
            at0 = np.abs(lam) <= rigid_rtol * scale
            beta_R = float(np.sum(r[at0]).real)
            poles_, res = lam[~at0], r[~at0]
            # conjugate symmetry exactly: real poles real residues
            real = lam[~at0].imag == 0.0
            res = np.where(real, res.real, res)
        all_mag = np.concatenate([np.abs(res), [abs(alpha_R) / scale, abs(beta_R)]]) if res.size else np.array(
            [abs(alpha_R) / scale, abs(beta_R)])
        top = max(float(np.max(all_mag)), np.finfo(float).tiny)
        keep = np.abs(res) > residue_rtol * top
        a_keep = alpha_R if abs(alpha_R) / scale > residue_rtol * top else 0.0
        b_keep = beta_R if abs(beta_R) > residue_rtol * top else 0.0
        dropped = [complex(p) for p in poles_[~keep]]
        if R.size and a_keep == 0.0:
            dropped += [0j] * (2 * R.shape[1])
        if b_keep == 0.0 and rank:
            dropped += [0j] * int(np.sum(np.abs(lam) <= rigid_rtol * scale))
        return cls(poles_[keep], res[keep], a_keep, b_keep, invisible=tuple(dropped))

    def invisible_poles(self) -> list[complex]:
        """Poles (rad/s) that :meth:`from_matrices` dropped as invisible (empty for a model built otherwise)."""
        return list(self.invisible)

    @property
    def n_states(self) -> int:
        """Order of the minimal realisation."""
        return int(self.poles.size) + (2 if self.alpha_R != 0.0 else (1 if self.beta_R != 0.0 else 0))

    def all_poles(self) -> np.ndarray:
        """Every pole (rad/s), those at the origin included, sorted."""
        k = 2 if self.alpha_R != 0.0 else (1 if self.beta_R != 0.0 else 0)
        return _sorted(np.concatenate([np.zeros(k, complex), self.poles]))

    def realization(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A real block realisation ``(A, B, Cy)``: a rotation block per conjugate pair, 1x1 per real pole,
        a scaled Jordan block for the rigid-body terms."""
        blocks, Bs, Cs = [], [], []
        w = self.frequency_scale()
        if self.alpha_R != 0.0:
            # alpha_R/s^2 + beta_R/s with the chain's 1 scaled to w (balanced against the other blocks)
            blocks.append(np.array([[0.0, w], [0.0, 0.0]]))
            Bs.append([0.0, 1.0])
            Cs.append([self.alpha_R / w, self.beta_R])
        elif self.beta_R != 0.0:
            blocks.append(np.zeros((1, 1)))
            Bs.append([1.0])
            Cs.append([self.beta_R])
        for p, r in zip(self.poles, self.residues):
            if p.imag == 0.0:
                blocks.append(np.array([[p.real]]))
                Bs.append([1.0])
                Cs.append([r.real])
            elif p.imag > 0.0:
                # z' = p z + u, y = 2 Re(r z) in z = x1 + j x2: a rotation block, as well scaled as p
                blocks.append(np.array([[p.real, -p.imag], [p.imag, p.real]]))
                Bs.append([1.0, 0.0])
                Cs.append([2.0 * r.real, -2.0 * r.imag])
        if not blocks:
            return np.zeros((0, 0)), np.zeros(0), np.zeros(0)
        # scipy.linalg.block_diag's matrix, assembled directly (it costs more than the zeros' QZ here)
        n = sum(bl.shape[0] for bl in blocks)
        A = np.zeros((n, n))
        k = 0
        for bl in blocks:
            m = bl.shape[0]
            A[k : k + m, k : k + m] = bl
            k += m
        return A, np.concatenate(Bs), np.concatenate(Cs)

    def frequency_scale(self) -> float:
        """The largest pole magnitude, rad/s (1 when there is none)."""
        return float(np.max(np.abs(self.poles))) if self.poles.size else 1.0

    def relative_degree(self, *, degree_rtol: float = DEGREE_RTOL) -> int:
        r"""The first k with a non-negligible Markov parameter :math:`h_k = C_y A^{k-1} B`.

        :math:`h_k = \beta_R [k=1] + \alpha_R [k=2] + \sum_i r_i p_i^{k-1}` counts as
        zero when it is at most ``degree_rtol`` times the sum of its terms'
        magnitudes (the degree drop of ``ModalModel.numerator``); frequencies
        are scaled by :meth:`frequency_scale` first. ``n_states + 1`` when
        every one vanishes (G = 0).
        """
        w = self.frequency_scale()
        p, r = self.poles / w, self.residues / w
        for k in range(1, self.n_states + 1):
            terms = list(r * p ** (k - 1))
            if k == 1:
                terms.append(self.beta_R / w)
            if k == 2:
                terms.append(self.alpha_R / w**2)
            h = complex(np.sum(terms))
            if abs(h) > degree_rtol * float(np.sum(np.abs(terms))):
                return k
        return self.n_states + 1

    def zeros(self, *, degree_rtol: float = DEGREE_RTOL) -> np.ndarray:
        """Zeros (rad/s) from the pencil of :meth:`realization`, sorted.

        There are ``n_states - relative_degree`` of them: the pencil's finite
        eigenvalues beyond that count are rounding images of a degree drop
        (:meth:`relative_degree`) and are discarded, the largest first.
        """
        A, B, Cy = self.realization()
        if A.size == 0:
            return np.zeros(0, complex)
        count = max(self.n_states - self.relative_degree(degree_rtol=degree_rtol), 0)
        z = _sorted(_statespace_zeros(A, np.eye(A.shape[0]), B, Cy, self.frequency_scale(),
                                      REALIZATION_INFINITE_RTOL))
        return _keep_smallest(z, count)

    def __call__(self, s) -> np.ndarray:
        """G(s) at complex s (array-like)."""
        s = np.asarray(s, dtype=complex)
        out = self.alpha_R / s**2 + self.beta_R / s
        for p, r in zip(self.poles, self.residues):
            out = out + r / (s - p)
        return out

    def damping_ratios(self) -> tuple[np.ndarray, np.ndarray]:
        """``(omega, zeta)`` of each pole with Im >= 0: omega = |p| rad/s, zeta = -Re p / |p|."""
        p = self.poles[self.poles.imag >= 0]
        return damping_ratios(p)

    def to_dict(self) -> dict:
        """``{"rigid_body": {"alpha", "beta"}, "modes": [{"omega", "zeta", "pole", "residue"}, ...]}`` (Im p >= 0)."""
        modes = []
        for p, r in zip(self.poles, self.residues):
            if p.imag < 0:
                continue
            w, z = damping_ratios(np.array([p]))
            modes.append({"omega": float(w[0]), "zeta": float(z[0]),
                          "pole": {"re": float(p.real), "im": float(p.imag)},
                          "residue": {"re": float(r.real), "im": float(r.imag)}})
        return {"rigid_body": {"alpha": self.alpha_R, "beta": self.beta_R}, "modes": modes}


def damping_ratios(p) -> tuple[np.ndarray, np.ndarray]:
    """``omega = |p|`` (rad/s) and ``zeta = -Re p / |p|`` of poles ``p`` (zeta = 1 for a real negative pole)."""
    p = np.asarray(p, dtype=complex)
    w = np.abs(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(w > 0, -p.real / np.where(w > 0, w, 1.0), 0.0)
    return w, z


# ---------------------------------------------------------------- the types


def zero_type(s: complex, *, scale: float) -> str:
    """Type of one damped zero (see the module docstring); ``scale`` rad/s sets the origin's tolerance.

    ``ORIGIN`` when ``|s| <= ORIGIN_RTOL * scale``, ``MMP`` when ``|Re s| <= AXIS_RTOL |s|``,
    else by the half plane and whether ``s`` is real (``|Im s| <= ORIGIN_RTOL |s|``: QZ splits a
    double real zero, e.g. the Rayleigh zeros at -1/b, into a pair by ~sqrt(eps)).
    """
    s = complex(s)
    if abs(s) <= ORIGIN_RTOL * scale:
        return "ORIGIN"
    if abs(s.real) <= AXIS_RTOL * abs(s):
        return "MMP"
    if abs(s.imag) <= ORIGIN_RTOL * abs(s):  # real, or a double real zero QZ split into a pair
        return "RMP" if s.real < 0 else "RNMP"
    return "CMP" if s.real < 0 else "CNMP"


@dataclass(frozen=True)
class DampedZero:
    """One zero of a damped model.

    Attributes
    ----------
    s : complex, rad/s
    type : str
        One of :data:`DAMPED_ZERO_TYPES`.
    undamped_type : str or None
        The type (``MMP``, ``RMP``, ``RNMP``, ``CMP``, ``CNMP``) of the
        undamped zero it continues from as the damping is scaled to 0; None
        when it comes in from infinity.
    undamped_s : complex or None, rad/s
        That undamped zero.
    """

    s: complex
    type: str
    undamped_type: str | None
    undamped_s: complex | None = None

    @property
    def nmp(self) -> bool:
        """In the open right half plane."""
        return self.type in ("CNMP", "RNMP")

    def to_dict(self) -> dict:
        """``{"re", "im", "type", "undamped_type", "undamped": {"re", "im"} or null}``."""
        u = self.undamped_s
        return {"re": float(self.s.real), "im": float(self.s.imag), "type": self.type,
                "undamped_type": self.undamped_type,
                "undamped": None if u is None else {"re": float(u.real), "im": float(u.imag)}}


# ------------------------------------------------------------------ Rayleigh


@dataclass(frozen=True)
class Rayleigh:
    """Whether C = a M + b K.

    Attributes
    ----------
    kind : str
        One of :data:`DAMPING_KINDS`.
    a : float or None, 1/s
        Mass-proportional coefficient (None unless ``kind == "rayleigh"``).
    b : float or None, s
        Stiffness-proportional coefficient (None unless ``kind == "rayleigh"``).
    residual : float
        ``||C - a M - b K||_F / ||C||_F`` of the least-squares fit (0 for no damping).
    """

    kind: str
    a: float | None
    b: float | None
    residual: float

    def to_dict(self) -> dict:
        """``{"kind", "a", "b", "rayleigh_residual"}``."""
        return {"kind": self.kind, "a": self.a, "b": self.b, "rayleigh_residual": self.residual}


def rayleigh_fit(M, C, K, *, rtol: float = RAYLEIGH_RTOL) -> Rayleigh:
    """Least squares ``C ~ a M + b K`` over all entries; Rayleigh when the residual is <= ``rtol`` ||C||_F.

    A coefficient whose term is below ``rtol`` of ||C||_F is set to exactly 0
    (mass- or stiffness-proportional damping).
    """
    M = np.asarray(M, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    cn = float(np.linalg.norm(C))
    if cn == 0.0:
        return Rayleigh("none", None, None, 0.0)
    X = np.column_stack([M.ravel(), K.ravel()])
    coef, *_ = np.linalg.lstsq(X, C.ravel(), rcond=None)
    a, b = float(coef[0]), float(coef[1])
    if abs(a) * np.linalg.norm(M) <= rtol * cn:
        a = 0.0
    if abs(b) * np.linalg.norm(K) <= rtol * cn:
        b = 0.0
    res = float(np.linalg.norm(C - a * M - b * K)) / cn
    if res <= rtol:
        return Rayleigh("rayleigh", a, b, res)
    return Rayleigh("non-proportional", None, None, res)


def rayleigh_zeros(modal: ModalModel, a: float, b: float) -> np.ndarray:
    r"""Zeros (rad/s) of :math:`G_\text{undamped}(\lambda)/(1 + b s)`, the closed-form twin of the pencil.

    Parameters
    ----------
    modal : ModalModel
        The undamped model (its minimal form is used).
    a : float, 1/s
    b : float, s

    Returns
    -------
    complex ndarray, sorted
        Two zeros per root :math:`S^*` of N(S) (roots of
        :math:`s^2 + (a - b S^*) s - S^* = 0`) and :math:`n - \deg N - 1` at
        :math:`-1/b` when b > 0.
    """
    mm = modal.minimal()
    S = mm.S_roots()
    out = _quadratic_zeros(S[None, :], np.array([a]), np.array([b]))[0]
    n_extra = mm.n_modes - S.size - 1
    if b > 0 and n_extra > 0:
        out = np.concatenate([out, np.full(n_extra, -1.0 / b, dtype=complex)])
    return _sorted(out)


def _quadratic_zeros(S: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Roots of s^2 + (a - b S) s - S for each S: (m, k) roots and (m,) a, b -> (m, 2k)."""
    S = np.asarray(S, dtype=complex)
    p = (a[:, None] - b[:, None] * S)  # s^2 + p s + q
    q = -S
    disc = np.sqrt(p * p - 4.0 * q)
    # the stable form: the larger root first, the other from the product q
    sgn = np.where((np.conj(p) * disc).real >= 0, 1.0, -1.0)
    big = -0.5 * (p + sgn * disc)
    with np.errstate(invalid="ignore", divide="ignore"):
        small = np.where(big != 0, q / np.where(big != 0, big, 1.0), -p - big)
    out = np.concatenate([big, small], axis=1)
    # real roots of real S with a real discriminant: exactly real, as LAPACK gives them
    real = (S.imag == 0) & ((p * p - 4.0 * q).real >= 0)
    realmask = np.concatenate([real, real], axis=1)
    return np.where(realmask, out.real + 0j, out)


def rayleigh_zeros_batched(S_roots: np.ndarray, a, b, *, n_modes: int) -> np.ndarray:
    r"""Rayleigh zeros of many configurations at once (the vectorised closed form for sweeps).

    Parameters
    ----------
    S_roots : (m, k) complex ndarray
        Roots of each configuration's undamped N(S), all of degree k.
    a, b : (m,) array_like or float
        Rayleigh coefficients, 1/s and s.
    n_modes : int
        Modes of each (minimal) undamped model; ``n_modes - k - 1`` zeros
        sit at -1/b (NaN where b = 0).

    Returns
    -------
    (m, 2k + max(n_modes - k - 1, 0)) complex ndarray
        Unsorted; the last columns are the -1/b zeros.
    """
    S = np.atleast_2d(np.asarray(S_roots, dtype=complex))
    m = S.shape[0]
    a = np.broadcast_to(np.asarray(a, dtype=float), (m,))
    b = np.broadcast_to(np.asarray(b, dtype=float), (m,))
    out = _quadratic_zeros(S, a, b)
    n_extra = max(int(n_modes) - S.shape[1] - 1, 0)
    if n_extra:
        with np.errstate(divide="ignore"):
            extra = np.where(b > 0, -1.0 / np.where(b > 0, b, 1.0), np.nan).astype(complex)
        out = np.concatenate([out, np.repeat(extra[:, None], n_extra, axis=1)], axis=1)
    return out


def rayleigh_response(modal: ModalModel, a: float, b: float, s) -> np.ndarray:
    r""":math:`G(s) = G_\text{undamped}(\lambda)/(1 + b s)`, :math:`\lambda = (s^2 + a s)/(1 + b s)`, at complex s."""
    s = np.asarray(s, dtype=complex)
    lam = (s * s + a * s) / (1.0 + b * s)
    return modal(np.sqrt(lam + 0j)) / (1.0 + b * s)


# ----------------------------------------------------------- the homotopy


@dataclass(frozen=True)
class ZeroTrack:
    """Zeros of ``(M, t C, K, b, c)`` followed along the damping scale t.

    Attributes
    ----------
    scales : (k,) ndarray
        The damping scales t, ascending from 0.
    branches : (n_branches, k) complex ndarray, rad/s
        One row per zero; NaN where the zero does not exist (at infinity).
    undamped_types : tuple of (str or None)
        The undamped type of each branch (its zero at t = 0), None for a
        branch that comes in from infinity.
    """

    scales: np.ndarray
    branches: np.ndarray
    undamped_types: tuple[str | None, ...]

    def to_dict(self) -> dict:
        """``{"scales": [...], "branches": [{"undamped_type", "re": [...], "im": [...]}]}`` (NaN -> null)."""
        def f(x):
            return None if not np.isfinite(x) else float(x)

        return {"scales": [float(t) for t in self.scales],
                "branches": [{"undamped_type": u, "re": [f(x) for x in br.real], "im": [f(x) for x in br.imag]}
                             for br, u in zip(self.branches, self.undamped_types)]}


def track_zeros(M, C, K, b, c, scales, *, max_refine: int = 12) -> ZeroTrack:
    """Follow the transfer zeros of ``(M, t C, K, b, c)`` as t runs over ``scales`` (ascending, from 0).

    At t = 0 the zeros and types are the undamped model's
    (:meth:`ModalModel.zeros`). Each step matches the zeros to the previous
    step's (``scipy.optimize.linear_sum_assignment`` on the chordal distance
    of ``s`` over the frequency scale, rectangular when zeros come in from or
    go out to infinity) and is halved, up to ``max_refine`` times, while a zero
    moves by more than a quarter of its chordal distance to its nearest other
    zero (zeros within ORIGIN_RTOL of each other count as one multiple zero,
    which QZ splits by ~sqrt(eps): a zero from infinity, or such a pair, no
    longer forces every step to its finest, 91 s -> 0.02 s on a 3-mass chain
    with a double zero at -1/b).
    """
    M, C, K, b, c = _as_system(M, C, K, b, c)
    t = np.asarray(scales, dtype=float)
    if t.ndim != 1 or t.size < 1 or t[0] != 0.0 or np.any(np.diff(t) <= 0):
        raise InputError("scales must be an ascending 1-D array starting at 0")
    # BLAS on one thread: a pencil of a few states per step, far too small for OpenBLAS's threads
    # (which cost 10-100x on a loaded machine: physzeros.cores)
    with one_blas_thread:
        return _track(M, C, K, b, c, t, max_refine)


def _snap_origin(z: np.ndarray, scale: float) -> np.ndarray:
    """Zeros within ORIGIN_RTOL of the scale set to 0: a double zero at the origin comes out of QZ
    split by ~sqrt(eps), and is one point."""
    return np.where(np.abs(z) <= ORIGIN_RTOL * scale, 0j, z)


def _chord(a: np.ndarray, b: np.ndarray, scale: float) -> np.ndarray:
    """The chordal distance of a/scale and b/scale (<= 1): a zero coming in from infinity moves far
    in s but little here, so it neither forces a continuation's step down nor confuses its matching."""
    a, b = a / scale, b / scale
    return np.abs(a - b) / np.sqrt((1.0 + np.abs(a) ** 2) * (1.0 + np.abs(b) ** 2))


def _separation(z: np.ndarray, scale: float) -> np.ndarray:
    """Each zero's chordal distance to its nearest other zero (1 when alone), at least ORIGIN_RTOL.

    Zeros closer than ORIGIN_RTOL are one multiple zero to QZ (split by ~sqrt(eps)): members of such
    a cluster do not bound each other's step (swapping them changes nothing)."""
    if z.size < 2:
        return np.ones(z.size)
    d = _chord(z[:, None], z[None, :], scale)
    d[d < ORIGIN_RTOL] = np.inf
    d[np.diag_indices_from(d)] = np.inf
    return np.maximum(np.minimum(np.min(d, axis=1), 1.0), ORIGIN_RTOL)


def _track(M, C, K, b, c, t: np.ndarray, max_refine: int) -> ZeroTrack:
    und = ModalModel.from_matrices(M, K, b, c).zeros()
    cur = np.array([z.s for z in und], dtype=complex)
    types: list[str | None] = [z.type for z in und]
    rows: list[list[complex]] = [[z] for z in cur]
    alive = list(range(len(cur)))  # branch index of each current zero
    scale = _frequency_scale(M, K, C)

    def at(tt: float) -> np.ndarray:
        return _snap_origin(transfer_zeros(M, tt * C, K, b, c), scale)

    def chord(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _chord(a, b, scale)

    from scipy.optimize import linear_sum_assignment  # here, not at import: an undamped run never loads scipy.optimize

    def match(prev: np.ndarray, new: np.ndarray):
        if prev.size == 0 or new.size == 0:
            return np.zeros(0, int), np.zeros(0, int)
        return linear_sum_assignment(chord(prev[:, None], new[None, :]))

    def sep(z: np.ndarray) -> np.ndarray:
        return _separation(z, scale)

    for k in range(1, t.size):
        t0, t1 = t[k - 1], t[k]
        sub = [t1]
        tt_prev = t0
        while sub:
            tt = sub[0]
            new = at(tt)
            i, j = match(cur, new)
            # each zero may move at most a quarter of the way to its nearest neighbour per step
            too_far = bool(np.any(chord(cur[i], new[j]) > 0.25 * sep(cur)[i])) if i.size else False
            if too_far and (tt - tt_prev) > (t1 - t0) / 2**max_refine:
                sub.insert(0, 0.5 * (tt_prev + tt))
                continue
            sub.pop(0)
            nxt_alive, nxt = [], []
            for ii, jj in zip(i, j):
                nxt_alive.append(alive[ii])
                nxt.append(new[jj])
            for jj in sorted(set(range(new.size)) - set(j.tolist())):  # from infinity
                rows.append([complex(np.nan, np.nan)] * k)
                types.append(None)
                nxt_alive.append(len(rows) - 1)
                nxt.append(new[jj])
            if tt == t1:
                done = set()
                for br, z in zip(nxt_alive, nxt):
                    rows[br].append(complex(z))
                    done.add(br)
                for br in range(len(rows)):
                    if br not in done:
                        rows[br].append(complex(np.nan, np.nan))
            cur, alive = np.array(nxt, dtype=complex), nxt_alive
            tt_prev = tt
    branches = np.array(rows, dtype=complex).reshape(len(rows), t.size)
    return ZeroTrack(scales=_readonly(t), branches=_readonly(branches, dtype=complex), undamped_types=tuple(types))


def damped_zeros(M, C, K, b, c, *, steps: int | None = None) -> tuple[DampedZero, ...]:
    """The typed transfer zeros of a damped model, each with the undamped zero it continues from.

    The zeros at t = 1 of the damping scaled by t from 0, matched step by step to
    the undamped zeros at t = 0. ``steps=None`` (the default) takes adaptive
    steps (:func:`_continue_zeros`: a secant predictor, the step doubled while
    every zero lands within a quarter of the zeros' separation of its
    prediction, halved otherwise); an integer ``steps`` is its slow twin,
    :func:`track_zeros` over ``t = 0, geomspace(1e-6, 1, steps)`` (the step
    halving refines where zeros move fast). Both give the zeros of t = 1 from
    the same pencil, so they differ at most in which undamped zero a damped one
    is said to continue from (tested equal on the shipped models and random chains).
    """
    M, C, K, b, c = _as_system(M, C, K, b, c)
    scale = _frequency_scale(M, K, C)
    if steps is None:
        with one_blas_thread:  # small matrices: see track_zeros
            ends = _continue_zeros(M, C, K, b, c, scale)
    else:
        track = track_zeros(M, C, K, b, c, np.concatenate([[0.0], np.geomspace(1e-6, 1.0, steps)]))
        ends = [(br[-1], u, br[0]) for br, u in zip(track.branches, track.undamped_types)]
    out = []
    for z, u, z0 in _split_pairs(ends):
        if not np.isfinite(z):
            continue
        t = zero_type(z, scale=scale)
        # a double zero QZ split by ~sqrt(eps) is one point: the origin, as undamped, or a real one
        z = 0j if t == "ORIGIN" else complex(z.real, 0.0) if t in ("RMP", "RNMP") else complex(z)
        out.append(DampedZero(z, t, u, None if u is None else complex(z0)))
    return tuple(sorted(out, key=lambda d: (abs(d.s), d.s.real, d.s.imag)))


def _split_pairs(ends: list) -> list:
    """``ends`` with one convention where a conjugate pair of undamped zeros has met on the real
    axis and split into two real zeros: nothing tells which continues which (the two paths are
    mirror images), so the real zero nearer the origin is said to continue the upper one."""
    ends = list(ends)
    for a in range(len(ends)):
        for b in range(a + 1, len(ends)):
            (za, ua, wa), (zb, ub, wb) = ends[a], ends[b]
            if (ua is None or ub is None or complex(za).imag != 0.0 or complex(zb).imag != 0.0
                    or complex(wa).imag == 0.0 or complex(wa) != complex(wb).conjugate()):
                continue
            lo, hi = sorted((za, zb), key=abs)
            up, down = (wa, wb) if complex(wa).imag > 0 else (wb, wa)
            ends[a], ends[b] = (lo, ua, up), (hi, ub, down)
    return ends


#: :func:`_continue_zeros`: after a step taken at the first try, the next reaches t this many times further
#: (1e-6, 1e-3, 1: three pencils where the zeros move smoothly).
GROWTH = 1000.0


def _continue_zeros(M, C, K, b, c, scale: float, *, first: float = 1e-6,
                    min_step: float = 2.0**-24) -> list[tuple[complex, str | None, complex]]:
    """``(zero at t = 1, undamped type or None, undamped zero or NaN)`` of each zero of ``(M, t C, K, b, c)``
    followed from t = 0 (the fast path of :func:`damped_zeros`).

    The first step is to t = ``first`` (where :func:`track_zeros`' grid starts), each later one
    to a secant prediction of every zero through its last two positions. A step is taken when
    every zero lands (``linear_sum_assignment`` on the chordal distance to the predictions,
    :func:`_chord`) within a quarter of its chordal distance to its nearest other zero, now and
    predicted, of its prediction (:func:`_separation`, the criterion of :func:`track_zeros`, which
    has no predictor; a split double zero or one from infinity does not shrink it); a refused step is
    cut to a quarter (down to ``min_step``, where it is taken as it is). After a step taken at
    the first try the next one reaches :data:`GROWTH` times further in t, after one that needed
    cuts twice as far. Zeros that come in from infinity start a branch without an undamped
    origin; zeros that go out to infinity end theirs.
    """
    und = ModalModel.from_matrices(M, K, b, c).zeros()
    cur = np.array([z.s for z in und], dtype=complex)
    origin: list[int | None] = list(range(cur.size))  # index into und of each current zero
    prev: np.ndarray | None = None  # each current zero's position at t_prev (secant predictor)
    from scipy.optimize import linear_sum_assignment  # here, not at import (see _track)

    t, t_prev, h = 0.0, 0.0, first
    refused = False
    nan = complex(np.nan, np.nan)

    while t < 1.0:
        t1 = min(1.0, t + h)
        new = _snap_origin(transfer_zeros(M, t1 * C, K, b, c), scale)
        pred = cur if prev is None else cur + (cur - prev) * ((t1 - t) / (t - t_prev))
        if cur.size and new.size:
            i, j = linear_sum_assignment(_chord(pred[:, None], new[None, :], scale))
        else:
            i = j = np.zeros(0, int)
        # each zero within a quarter of its chordal distance to its nearest neighbour (now and predicted)
        limit = 0.25 * np.minimum(_separation(cur, scale), _separation(pred, scale))
        miss = bool(np.any(_chord(pred[i], new[j], scale) > limit[i])) if i.size else False
        if miss and h > min_step:
            h *= 0.25
            refused = True
            continue
        came = sorted(set(range(new.size)) - set(j.tolist()))  # from infinity
        origin = [origin[ii] for ii in i] + [None] * len(came)
        # the predictor needs two positions of every zero: none while a zero has only one
        prev = None if came else cur[i]
        cur = np.concatenate([new[j], new[came]])
        t_prev, t = t, t1
        h = 2.0 * h if refused else GROWTH * t  # after a clean step, try t up by GROWTH
        refused = False
    return [(complex(z), None if o is None else und[o].type, nan if o is None else complex(und[o].s))
            for z, o in zip(cur, origin)]


# ------------------------------------------------------------- the analysis


@dataclass(frozen=True)
class DampedAnalysis:
    """Everything the analysis says about a damped model.

    Attributes
    ----------
    damping : Rayleigh
        The damping kind, with a (1/s) and b (s) when C = a M + b K.
    modal : DampedModalModel
        Poles and (complex) residues, invisible modes dropped.
    poles : (2n,) complex ndarray, rad/s
        Every pole of the first-order pencil, rigid-body and invisible ones included.
    zeros : tuple of DampedZero
        The transfer zeros from the Rosenbrock pencil, typed, with their undamped origin.
    """

    damping: Rayleigh
    modal: DampedModalModel
    poles: np.ndarray
    zeros: tuple[DampedZero, ...]

    @property
    def nmp_count(self) -> int:
        """Zeros in the open right half plane."""
        return sum(z.nmp for z in self.zeros)

    def structure(self) -> tuple[str, ...]:
        """The zero types, sorted."""
        return tuple(sorted(z.type for z in self.zeros))

    def to_dict(self) -> dict:
        """The damped fields of ``analyze --json`` (see README, "Damped models")."""
        d: dict[str, Any] = {"damping": self.damping.to_dict()}
        d.update(self.modal.to_dict())
        d["poles"] = [{"re": float(p.real), "im": float(p.imag)} for p in self.poles]
        d["zeros"] = [z.to_dict() for z in self.zeros]
        d["structure"] = list(self.structure())
        d["nmp_count"] = self.nmp_count
        d["nmp_from_undamped"] = sorted({z.undamped_type or "infinity" for z in self.zeros if z.nmp})
        return d


def damped_analysis(M, C, K, b, c) -> DampedAnalysis:
    """Poles, modal form, typed zeros and the damping kind of ``(M, C, K, b, c)``."""
    M, C, K, b, c = _as_system(M, C, K, b, c)
    with one_blas_thread:  # small matrices: see track_zeros
        return DampedAnalysis(
            damping=rayleigh_fit(M, C, K),
            modal=DampedModalModel.from_matrices(M, C, K, b, c),
            poles=_readonly(poles(M, C, K), dtype=complex),
            zeros=damped_zeros(M, C, K, b, c),
        )
