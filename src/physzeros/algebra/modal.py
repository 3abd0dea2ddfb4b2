r"""The modal model of an undamped force-to-displacement transfer function.

.. math::

    G(s) = \sum_i \frac{\alpha_i}{s^2 + \omega_i^2}
         = \frac{N(S)}{D(S)}, \qquad S = s^2,

    N(S) = \sum_i \alpha_i \prod_{j \ne i} (S + \omega_j^2), \qquad
    D(S) = \prod_i (S + \omega_i^2).

Every root :math:`S^*` of :math:`N` gives a pair of zeros :math:`s = \pm\sqrt{S^*}`
and its type follows from :math:`S^*` alone: real negative
:math:`S^*` -> an MMP pair, real positive -> an RMP-RNMP pair, a complex
conjugate pair of roots -> a CMP-CNMP quartet, and :math:`S^* = 0` exactly -> an
ORIGIN pair (a double zero at s = 0: zero static gain). No tolerance on "is the
real part zero" is ever needed: the decision is made on :math:`S^*`, whose
imaginary part is exactly zero for a real root (the quadratic's discriminant
sign, or LAPACK's real eigenvalue solver for higher degrees, decide it).

Zeros at the origin
-------------------
A root :math:`S^* = 0` is a cancellation: :math:`N(0) = \sum_i \alpha_i
\prod_{j \ne i} \omega_j^2` is a sum of terms that nearly cancel (with a
rigid-body mode of nonzero residue it is the single term :math:`\alpha_R
\prod_j \omega_j^2` and never vanishes). It is decided exactly like a drop of
degree, by :data:`DEGREE_RTOL`: N's constant term counts as zero when its
magnitude is at most that fraction of the sum of its terms' magnitudes; it is
then set to exactly 0, so the root is exactly 0 and the pair is typed
``ORIGIN`` (structure entry ``"ORIGIN"``) instead of MMP or RMP-RNMP by the sign
of a rounding error. Both tests bound the same thing (the relative cancellation
of a sum of n products computed in floating point, a few ulp times n), so one
tolerance serves both. One difference: the constant term's terms are scaled as
if every residue had the largest one's magnitude,
:math:`\max_k|\alpha_k| \prod_{j \ne i} \omega_j^2`, because residues from
an eigen-decomposition are accurate to rounding of the largest residue
(:data:`RESIDUE_RTOL`), not of their own size: with a stiff spring the small
residue of a soft mode multiplies the large :math:`\omega^2` of the stiff one,
and its absolute error is not bounded by the plain sum of magnitudes (issue 9's
example with masses (4, 9, 0.03125) kg and springs (0.03125, 1662) N/m leaves
1.4e-9 of the plain sum, 6e-16 of this one). Callers that know their residues
less well (an identified model) pass their own tolerance, as ``origin_rtol``
or through ``degree_rtol``.

This module is pure numpy: it knows nothing of MuJoCo or simulation.

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system" (Rath, Cui and Awtar,
   ASME Letters in Dynamic Systems and Control, 2021), Sections 3-4; docs/theory.md, sections 1-2.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace
from typing import Sequence

import numpy as np

from physzeros._checks import readonly as _readonly
from physzeros.errors import InputError, ModelError

__all__ = [
    "ZERO_TYPES",
    "ORIGIN",
    "ALL_ZERO_TYPES",
    "UNDECIDED",
    "STRUCTURE_KINDS",
    "Zero",
    "ModalModel",
    "classify_roots",
    "structure_of_roots",
    "numerator_coefficients",
    "POLY_MAX_MODES",
    "pencil_S_roots",
    "S_root_errors",
    "rounding_of_modes",
    "S_roots_of",
    "roots_batched",
    "S_roots_rows",
    "RIGID_RTOL",
    "NETWORK_RTOL",
    "spring_network",
    "modes_of",
    "SpringTree",
    "spring_tree",
    "tree_S_roots",
    "tree_residues",
    "undecided_roots",
    "root_rounding_bounds",
    "decided_batched",
    "fill_S_roots_many",
    "undecided_by_roots_many",
    "undecided_many",
    "pair_deltas",
    "rigid_residue_zero",
    "structural_relative_degree",
    "first_markov_decided",
    "STRUCTURE_RTOL",
    "TWIN_RTOL",
]

#: The five zero types of the paper's Fig. 1.
ZERO_TYPES = ("MMP", "RMP", "RNMP", "CMP", "CNMP")
#: The type (and structure entry) of a zero pair at s = 0 exactly: N(S) has the
#: root S = 0 (zero static gain). Not one of the paper's five: its system, with
#: alpha_R != 0, has N(0) = alpha_R omega_u^2 omega_v^2 != 0.
ORIGIN = "ORIGIN"
#: Every type a :class:`Zero` can have: the paper's five and ORIGIN.
ALL_ZERO_TYPES = ZERO_TYPES + (ORIGIN,)
#: The type (and structure entry) of zeros whose type double precision leaves
#: open (:meth:`ModalModel.undecided`); a placement scan records them with it.
UNDECIDED = "UNDECIDED"
#: One entry of a structure: a root of N(S) (a pair) or a conjugate pair of roots (a quartet).
STRUCTURE_KINDS = ("CMP-CNMP", "MMP", "ORIGIN", "RMP-RNMP")

#: Default relative tolerance below which a residue counts as zero (the mode
#: cancels). A residue is judged against its own rounding scale where the model
#: has one (:attr:`ModalModel.residue_scales`, from the mode shapes: rounding in
#: the eigen-solve puts a few ulp of it into the residue, whatever the other
#: modes' residues), else against max|alpha| (identified or hand-made models).
#: 1e-10 catches exact cancellations (symmetry) at rounding level while keeping
#: any residue a model really has.
RESIDUE_RTOL = 1e-10
#: Default relative tolerance on equal frequencies (modes that merge); the
#: same reasoning as RESIDUE_RTOL for eigenvalues of a symmetric pencil.
OMEGA_RTOL = 1e-10
#: Default relative tolerance below which a leading coefficient of N(S) counts
#: as zero (a drop of degree: residues summing to zero). The coefficient is
#: compared with the sum of the magnitudes of its terms, so this is a bound on
#: the cancellation, not on the coefficient's size. The same test, with the
#: same tolerance, decides a constant term that counts as zero (a zero pair at
#: the origin, :data:`ORIGIN`): both are sums of n products of the data whose
#: rounding is a few ulp times n relative to the sum of magnitudes, so 1e-9
#: sits far above rounding (1e-13 for tens of modes) and far below any
#: cancellation a model has without being exactly zero by its structure.
DEGREE_RTOL = 1e-9


#: The message of a model whose zeros overflow double precision (issue 13: typed NaN zeros before).
_OVERFLOW = (
    "the zeros of this model are not finite in double precision: N(S) overflows (residues or "
    "frequencies too large, e.g. a gear of 1e200); rescale the actuator or sensor (gear, coef) or the units"
)


@dataclass(frozen=True)
class Zero:
    """One transmission zero.

    Attributes
    ----------
    s : complex
        Its location in the s-plane, rad/s.
    type : str
        One of :data:`ALL_ZERO_TYPES`: the paper's five, or ``"ORIGIN"`` (then ``s == 0``).
    """

    s: complex
    type: str

    def to_dict(self) -> dict:
        """``{"re": float, "im": float, "type": str}``, as in the JSON output."""
        return {"re": float(self.s.real), "im": float(self.s.imag), "type": self.type}


def _pairs_of_root(S: complex) -> list[Zero]:
    """The zeros s = +-sqrt(S) of one root S of N(S), typed from S alone."""
    if S == 0.0:
        return [Zero(0j, ORIGIN), Zero(0j, ORIGIN)]
    if S.imag == 0.0:
        x = S.real
        # math.sqrt: IEEE's correctly rounded square root, numpy's bits (tested), without its scalar's cost
        if x <= 0.0:
            w = math.sqrt(-x)
            return [Zero(complex(0.0, -w), "MMP"), Zero(complex(0.0, w), "MMP")]
        r = math.sqrt(x)
        return [Zero(complex(-r, 0.0), "RMP"), Zero(complex(r, 0.0), "RNMP")]
    root = np.sqrt(complex(S))  # principal root: real part > 0 for non-real S
    a, b = abs(root.real), root.imag
    return [Zero(complex(-a, -b), "CMP"), Zero(complex(a, b), "CNMP")]


def classify_roots(S_roots: Sequence[complex] | np.ndarray) -> tuple[Zero, ...]:
    """Zeros in the s-plane, with types, of the roots of N(S).

    Parameters
    ----------
    S_roots : sequence of complex
        Roots of N(S); complex roots must come in exact conjugate pairs (both
        are given, as ``numpy.roots`` gives them).

    Returns
    -------
    tuple of Zero
        Two zeros per root, sorted by magnitude, then real part, then imaginary part.
    """
    zeros = [z for S in S_roots for z in _pairs_of_root(complex(S))]
    return tuple(sorted(zeros, key=lambda z: (abs(z.s), z.s.real, z.s.imag)))


def structure_of_roots(S_roots: Sequence[complex] | np.ndarray) -> tuple[str, ...]:
    """The structure (sorted list of kinds) of the roots of N(S).

    One entry per real root ("ORIGIN" when S == 0 exactly, "MMP" when S < 0,
    "RMP-RNMP" when S > 0) and one per conjugate pair of roots ("CMP-CNMP").
    """
    out = []
    n_complex = 0
    for S in S_roots:
        S = complex(S)
        if S == 0.0:
            out.append(ORIGIN)
        elif S.imag == 0.0:
            out.append("MMP" if S.real <= 0.0 else "RMP-RNMP")
        else:
            n_complex += 1
    out.extend(["CMP-CNMP"] * (n_complex // 2))
    return tuple(sorted(out))


def numerator_coefficients(
    omegas: np.ndarray,
    residues: np.ndarray,
    *,
    degree_rtol: float | None = None,
    origin_rtol: float | None = None,
    residue_errors: np.ndarray | None = None,
    degree: int | None = None,
    leading: float | None = None,
) -> np.ndarray:
    """Coefficients of N(S), highest power first, negligible leading terms removed, negligible trailing ones 0.

    A leading coefficient is dropped (a drop of degree) when its magnitude is at
    most ``degree_rtol`` times the sum of the magnitudes of the terms that make
    it up. A trailing coefficient (the constant term, then the next while they
    are negligible) that passes the same kind of test with ``origin_rtol`` is
    set to exactly 0: N(S) then has the root S = 0 exactly, a zero pair at the
    origin (see the module docstring, which says why its terms are scaled by
    the largest residue). The coefficient left leading is never zeroed.

    With ``residue_errors`` (bounds on the rounding in each residue, as
    :meth:`ModalModel.from_modes` gives them) and no tolerance given, both
    tests ask instead whether the coefficient is zero to rounding: at most
    :data:`ROUNDING_MULTIPLE` times ``n eps sum|terms| + sum_i error_i
    |prod coefficient|``. A coefficient that is small but real (a transfer
    through a 1e-12 N/m spring: its zeros come from coefficients 1e-12 of
    their terms) then stays, where a relative tolerance would drop it.

    Parameters
    ----------
    omegas : (n,) ndarray, rad/s
    residues : (n,) ndarray
    degree_rtol : float or None
        Relative tolerance of the degree drop; None: the rounding test with
        ``residue_errors``, else :data:`DEGREE_RTOL`.
    origin_rtol : float or None
        Relative tolerance of a zero constant term; None: as ``degree_rtol``.
    residue_errors : (n,) ndarray or None
        Rounding bounds of the residues (:attr:`ModalModel.residue_errors`).
    degree : int or None
        N(S)'s degree as the physical matrices decide it (:func:`structural_relative_degree`):
        the leading coefficients above it are dropped instead of tested, so a
        leading coefficient below the rounding test is kept. Ignored (the tests
        decide) when the coefficient it leaves leading is not a finite nonzero number.
    leading : float or None
        With ``degree``: that leading coefficient as the matrices give it,
        :math:`(-1)^r h_r` (:attr:`ModalModel.leading_markov`; N = G D with D
        monic). It replaces the one formed from the residues where the two
        differ by more than :data:`TWIN_RTOL` of it (the residues' sum cancels
        to rounding); otherwise the residues' bits are kept.

    Returns
    -------
    (d + 1,) ndarray
        Coefficients of N(S), ``d <= n - 1``; an empty array when N is identically zero.
    """
    omegas = np.asarray(omegas, dtype=float)
    residues = np.asarray(residues, dtype=float)
    n = omegas.size
    if n == 0:
        return np.zeros(0)
    lam = (omegas**2).tolist()
    al = residues.tolist()
    rounding = residue_errors is not None and degree_rtol is None and origin_rtol is None
    amax = max(abs(a) for a in al)
    weight = [float(e) for e in residue_errors] if rounding else [amax] * n  # type: ignore[union-attr]
    coef = [0.0] * n
    scale = [0.0] * n
    reach = [0.0] * n  # sum_i weight_i * |coefficient k of prod_{j != i}|: the origin test's scale
    for i in range(n):  # alpha_i * prod_{j != i} (S + lam_j), in plain floats (n is small)
        p = [1.0]
        for j in range(n):
            if j != i:
                p = [a + lam[j] * b for a, b in zip(p + [0.0], [0.0] + p)]
        for k in range(n):
            t = al[i] * p[k]
            coef[k] += t
            scale[k] += abs(t)
            reach[k] += weight[i] * abs(p[k])
    if not all(math.isfinite(x) for x in coef + scale + reach):
        raise ModelError(_OVERFLOW)
    if rounding:
        eps_n = n * float(np.finfo(float).eps)
        bound = [ROUNDING_MULTIPLE * (eps_n * a + r) for a, r in zip(scale, reach)]
        drop_at, origin_at = bound, bound
    else:
        d_rtol = DEGREE_RTOL if degree_rtol is None else degree_rtol
        tol = d_rtol if origin_rtol is None else origin_rtol
        drop_at = [d_rtol * x for x in scale]
        origin_at = [tol * x for x in reach]
    k = 0
    if degree is not None and 0 <= n - 1 - degree < n and leading is not None and leading != 0.0:
        k = n - 1 - degree
        if abs(coef[k] - leading) > TWIN_RTOL * abs(leading):
            coef[k] = leading
    elif degree is not None and 0 <= n - 1 - degree < n and coef[n - 1 - degree] != 0.0:
        k = n - 1 - degree
    else:
        while k < n and abs(coef[k]) <= drop_at[k]:
            k += 1
    last = n - 1
    while last > k and abs(coef[last]) <= origin_at[last]:
        coef[last] = 0.0  # a root at S = 0 exactly: an ORIGIN pair
        last -= 1
    return np.array(coef[k:])


def _roots(coef: np.ndarray) -> np.ndarray:
    """Roots of a real polynomial; conjugate pairs exact, real roots with imag == 0."""
    d = coef.size - 1
    if d <= 0:
        return np.zeros(0, dtype=complex)
    if d == 1:
        return np.array([complex(-coef[1] / coef[0], 0.0)])
    if d == 2:
        a, b, c = coef
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
            r1 = q / a
            r2 = c / q if q != 0.0 else -b / a - r1
            return np.array([complex(r1, 0.0), complex(r2, 0.0)])
        re = -b / (2.0 * a)
        im = np.sqrt(-disc) / (2.0 * abs(a))
        return np.array([complex(re, im), complex(re, -im)])
    return np.roots(coef).astype(complex)


#: Minimal forms with at most this many modes take their zeros from N(S)'s
#: coefficients (:func:`numerator_coefficients`, then the quadratic formula or
#: a companion matrix): accurate to about 1e-13 there, and the long-standing
#: results of every three-mode model stay bit for bit. Larger ones take them
#: from a pencil built from the modes and residues (:func:`pencil_S_roots`):
#: the coefficients of a product of n factors are ill-conditioned for long
#: chains (zero errors of 2e-5 at 20 modes, spurious CNMP zeros from 23).
POLY_MAX_MODES = 4


def _sym_without(x: np.ndarray, K: int) -> tuple[np.ndarray, np.ndarray]:
    """Elementary symmetric polynomials e_0..e_K of x, of all of it and of x without each entry.

    Returns ``(e_all, e_wo)`` of shapes (K + 1,) and (n, K + 1). Built from
    the truncated products of the prefixes and suffixes of x, so there is no
    subtraction: for x >= 0 every number is a sum of products of one sign.
    """
    n = x.size
    pre = np.zeros((n + 1, K + 1))  # pre[i]: coefficients of prod_{j < i} (1 + x_j t), lowest first
    suf = np.zeros((n + 1, K + 1))  # suf[i]: of prod_{j >= i} (1 + x_j t)
    pre[0, 0] = suf[n, 0] = 1.0
    for j in range(n):
        pre[j + 1] = pre[j]
        pre[j + 1, 1:] += x[j] * pre[j, :-1]
        i = n - 1 - j
        suf[i] = suf[i + 1]
        suf[i, 1:] += x[i] * suf[i + 1, :-1]
    e_wo = np.zeros((n, K + 1))
    for a in range(K + 1):
        e_wo[:, a:] += pre[:n, a : a + 1] * suf[1:, : K + 1 - a]
    return pre[n], e_wo


def _degree_and_origin(
    lam: np.ndarray, al: np.ndarray, degree_rtol: float | None, origin_rtol: float | None,
    residue_errors: np.ndarray | None = None, forced_degree: int | None = None,
) -> tuple[int, int]:
    """``(degree, n_origin)`` of N(S) by the tests of :func:`numerator_coefficients`, without its coefficients.

    The leading coefficient of S^(n-1-k) is sum_i alpha_i e_k(lam without i);
    the coefficient of S^m, divided by the product P of the nonzero lam (so
    that nothing overflows), is sum_i alpha_i w_i e_(m - z_i)(mu without i)
    with mu = 1/lam over the nonzero lam, w_i = mu_i (1 for a rigid-body
    mode) and z_i = 1 when the rigid-body mode is among the j != i. Each is
    judged against the same scale as there (the sum of |terms|, or with every
    residue at max|alpha| for the origin). Only as many coefficients as the
    tests need are formed (one or two, for any model that is not degenerate).
    """
    n = lam.size
    rounding = residue_errors is not None and degree_rtol is None and origin_rtol is None
    err = np.asarray(residue_errors, dtype=float) if rounding else None
    eps_n = n * float(np.finfo(float).eps)
    d_rtol = DEGREE_RTOL if degree_rtol is None else degree_rtol
    o_rtol = d_rtol if origin_rtol is None else origin_rtol
    weight = np.full(n, float(np.max(np.abs(al))))
    # ---- leading coefficients: a drop of degree (decided by the matrices when forced_degree is given)
    drop, K = 0, 2
    if forced_degree is not None and 0 <= n - 1 - forced_degree < n:
        _, e_wo = _sym_without(lam, n - 1 - forced_degree)
        total = float(np.sum(al * e_wo[:, n - 1 - forced_degree]))
        if not math.isfinite(total):
            raise ModelError(_OVERFLOW)
        if total != 0.0:  # else no leading coefficient there in double precision: the tests decide
            return _origin(lam, al, forced_degree, err, eps_n, o_rtol, weight)
    while True:
        K = min(K, n - 1)
        _, e_wo = _sym_without(lam, K)
        while drop <= K:
            terms = al * e_wo[:, drop]
            total, size = float(np.sum(terms)), float(np.sum(np.abs(terms)))
            if not (math.isfinite(total) and math.isfinite(size)):
                raise ModelError(_OVERFLOW)
            if err is not None:
                at = ROUNDING_MULTIPLE * (eps_n * size + float(np.sum(err * e_wo[:, drop])))
            else:
                at = d_rtol * size
            if abs(total) <= at:
                drop += 1
            else:
                break
        if drop <= K or K == n - 1:
            break
        K *= 2
    degree = n - 1 - drop
    if degree <= 0:
        return max(degree, 0), 0
    return _origin(lam, al, degree, err, eps_n, o_rtol, weight)


def _origin(lam, al, degree, err, eps_n, o_rtol, weight) -> tuple[int, int]:
    """``(degree, n_origin)``: the trailing-coefficient tests of :func:`_degree_and_origin` for a known degree."""
    n = lam.size
    if degree <= 0:
        return max(degree, 0), 0
    # ---- trailing coefficients: roots at the origin
    pos = lam > 0.0
    mu = np.zeros(n)
    mu[pos] = 1.0 / lam[pos]
    rigid = np.flatnonzero(~pos)
    w = np.where(pos, mu, 1.0)
    n_origin, K = 0, 2
    while True:
        K = min(K, degree)
        e_all, e_pos_wo = _sym_without(mu[pos], K)
        e_wo = np.zeros((n, K + 1))
        e_wo[pos] = e_pos_wo
        e_wo[rigid] = e_all  # the rigid-body term: the product over all nonzero lam
        z = np.zeros(n, dtype=int)
        if rigid.size:
            z[pos] = 1  # (S + 0) is a factor of every other term
        while n_origin < min(K + 1, degree):
            m = n_origin
            idx = m - z
            ok = idx >= 0
            e = np.where(ok, e_wo[np.arange(n), np.clip(idx, 0, K)], 0.0)
            coef = float(np.sum(al * w * e))
            if err is not None:
                reach = ROUNDING_MULTIPLE * (eps_n * float(np.sum(np.abs(al) * w * e)) + float(np.sum(err * w * e)))
                at = reach
            else:
                reach = float(np.sum(weight * w * e))
                at = o_rtol * reach
            if not (math.isfinite(coef) and math.isfinite(reach)):
                raise ModelError(_OVERFLOW)
            if abs(coef) <= at:
                n_origin += 1
            else:
                break
        if n_origin < min(K + 1, degree) or K == degree or n_origin == degree:
            break
        K *= 2
    return degree, n_origin


def _secular_refine(lam: np.ndarray, a: np.ndarray, guess: np.ndarray) -> np.ndarray:
    """The roots of sum_i a_i/(S + lam_i) = 0 for a_i > 0, one in each (-lam_(i+1), -lam_i), by bisection.

    The function falls from +inf to -inf across each interval (its derivative
    is -sum a_i/(S + lam_i)^2 < 0), so each root is bracketed; ``guess`` (the
    compressed matrix's eigenvalues, absolute error a few ulp of max lam)
    narrows the brackets, and bisection (geometric while both ends are far
    apart and negative) finishes to a few ulp of the root itself. The roots are
    therefore strictly inside their intervals, so below 0 (MMP zeros) and
    interlacing the poles, whatever the spread of lam: with a soft mode next to
    a rigid-body mode the eigenvalue alone can round to the wrong side of 0.
    """
    lo, hi = -lam[1:].copy(), -lam[:-1].copy()
    g = np.clip(guess, lo, hi)

    def f(S):
        with np.errstate(divide="ignore"):
            return np.sum(a[None, :] / (S[:, None] + lam[None, :]), axis=1)

    inside = (g > lo) & (g < hi)
    up = f(np.where(inside, g, 0.5 * (lo + hi))) > 0.0
    lo = np.where(inside & up, g, lo)
    hi = np.where(inside & ~up, g, hi)
    eps = np.finfo(float).eps
    for _ in range(2200):  # the full exponent range; converged rows stop moving
        far = (hi < 0.0) & (lo < 4.0 * hi)
        mid = np.where(far, -np.sqrt(lo * hi), 0.5 * (lo + hi))
        done = (hi - lo <= 2.0 * eps * np.abs(mid)) | (mid <= lo) | (mid >= hi)
        if np.all(done):
            break
        up = f(mid) > 0.0
        lo = np.where(~done & up, mid, lo)
        hi = np.where(~done & ~up, mid, hi)
    return 0.5 * (lo + hi)


def pencil_S_roots(
    omegas: np.ndarray,
    residues: np.ndarray,
    *,
    degree_rtol: float | None = None,
    origin_rtol: float | None = None,
    residue_errors: np.ndarray | None = None,
    degree: int | None = None,
) -> np.ndarray:
    r"""Roots of N(S) of a minimal modal model from a pencil of its modes and residues.

    With :math:`\lambda_i = \omega_i^2`, :math:`\alpha_i = s_i z_i^2`
    (:math:`s_i = \pm 1`, :math:`z_i = \sqrt{|\alpha_i|}`) and
    :math:`J = \mathrm{diag}(s)`, the bordered matrix

    .. math::

        \det\begin{pmatrix} -\Lambda - S I & z \\ (J z)^T & 0 \end{pmatrix}
        = -\prod_j(-\lambda_j - S)\sum_i \frac{s_i z_i^2}{-\lambda_i - S}
        = (-1)^{n+1} N(S)

    (the Schur complement of the corner), so the roots of N are the finite
    eigenvalues of the symmetric pencil
    :math:`A - S B`, :math:`A = \begin{pmatrix} -J\Lambda & Jz \\ (Jz)^T & 0\end{pmatrix}`,
    :math:`B = \mathrm{diag}(J, 0)` (the first rows multiplied by J), the
    Rosenbrock pencil of the modal realisation :math:`(-\Lambda, z, Jz)`. QZ
    is backward stable for it: the roots are as accurate as the modes and
    residues make them, not as N's coefficients do.

    When all residues have one sign (a collocated pair, J = ±I), the roots
    are the eigenvalues of the compression of :math:`-\Lambda` to the plane
    orthogonal to z, :math:`Q^T(-\Lambda)Q`, with Q the last n - 1 columns of
    the Householder reflection that maps z to a multiple of :math:`e_1`: a
    symmetric matrix, so the roots are real and negative (MMP zeros) and
    interlace :math:`-\lambda_i` by Cauchy's theorem, exactly as the theory
    says, whatever n. Otherwise z is first scaled so that :math:`\max z_i^2 =
    \max\lambda_i` (the roots do not depend on that scale; QZ's backward error,
    relative to the pencil's norm, would otherwise swamp residues far below the
    :math:`\lambda_i`, as a gear of 1e-12 makes them).

    How many roots are finite (the degree of N, a drop of degree when the
    leading coefficients cancel) and how many are at the origin are decided
    by the tests of :func:`numerator_coefficients` with the same tolerances,
    on coefficients formed without overflow; the finite roots are the
    eigenvalues of largest :math:`|\beta|/|\alpha|`, and the ones nearest 0
    become exactly 0 at the origin.

    Parameters
    ----------
    omegas : (n,) ndarray, rad/s
        Distinct (a minimal form).
    residues : (n,) ndarray
        Nonzero.
    degree_rtol, origin_rtol : float
        As in :func:`numerator_coefficients`.
    residue_errors, degree : (n,) ndarray or None, int or None
        As in :func:`numerator_coefficients`.

    Returns
    -------
    (d,) complex ndarray
        Real roots have an imaginary part of exactly 0; complex ones come in
        exact conjugate pairs (LAPACK's real QZ), roots at the origin are 0.

    Raises
    ------
    ModelError
        The pencil gives a non-finite root (the data overflow double precision).
    """
    import scipy.linalg

    lam = np.asarray(omegas, dtype=float) ** 2
    al = np.asarray(residues, dtype=float)
    n = lam.size
    if n == 0:
        return np.zeros(0, dtype=complex)
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(al))):
        raise ModelError(_OVERFLOW)
    with np.errstate(over="ignore", invalid="ignore"):
        degree, n_origin = _degree_and_origin(lam, al, degree_rtol, origin_rtol, residue_errors, degree)
    if degree == 0:
        return np.zeros(0, dtype=complex)
    z = np.sqrt(np.abs(al))
    sgn = np.sign(al)
    if np.all(sgn == sgn[0]):
        # Householder v = z + |z| e_1 (z_1 > 0: no cancellation); H = I - 2 v v^T / v^T v
        v = z.copy()
        v[0] += float(np.linalg.norm(z))
        d = -lam
        Dv = d * v
        vv = float(v @ v)
        vDv = float(v @ Dv)
        C = np.diag(d) - (2.0 / vv) * (np.outer(v, Dv) + np.outer(Dv, v)) + (4.0 * vDv / vv**2) * np.outer(v, v)
        S = _secular_refine(lam, np.abs(al), scipy.linalg.eigvalsh(C[1:, 1:])).astype(complex)
    else:
        # the roots do not depend on the scale of the residues (N scales with them), but QZ's
        # backward error is relative to the pencil's norm: residues far below the omega^2 (a gear
        # of 1e-12) are then lost in it (roots off by O(1) at a spring ratio of 1e10); scaling z so
        # that max z^2 = max omega^2 keeps both in the norm
        top_lam, top_z = float(np.max(lam)), float(np.max(z))
        if top_lam > 0.0 and top_z > 0.0:
            z = z * (math.sqrt(top_lam) / top_z)
        Jz = sgn * z
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = np.diag(-sgn * lam)
        A[:n, n] = Jz
        A[n, :n] = Jz
        B = np.zeros((n + 1, n + 1))
        B[:n, :n] = np.diag(sgn)
        ab = scipy.linalg.eig(A, B, right=False, homogeneous_eigvals=True)
        a_, b_ = ab[0], ab[1]
        finite = np.abs(b_) / np.maximum(np.abs(a_) + np.abs(b_), np.finfo(float).tiny)
        order = np.argsort(-finite, kind="stable")[:degree]
        with np.errstate(divide="ignore", invalid="ignore"):
            S = (a_[order] / b_[order]).astype(complex)
        S = np.where(S.imag == 0.0, S.real + 0j, S)
    if S.size != degree or not np.all(np.isfinite(S)):
        raise ModelError(_OVERFLOW)
    if n_origin:
        near = np.argsort(np.abs(S), kind="stable")[:n_origin]
        S[near] = 0.0
    return S


def S_roots_of(
    omegas: np.ndarray,
    residues: np.ndarray,
    *,
    degree_rtol: float | None = None,
    origin_rtol: float | None = None,
    residue_errors: np.ndarray | None = None,
    degree: int | None = None,
    leading: float | None = None,
) -> np.ndarray:
    """Roots of N(S) of a minimal modal model: the one home of that choice.

    Up to :data:`POLY_MAX_MODES` modes, the roots of :func:`numerator_coefficients`
    (the tested twin of the other path); more, :func:`pencil_S_roots`.

    Parameters
    ----------
    omegas, residues : (n,) ndarray
        A minimal form (distinct frequencies, nonzero residues), sorted.
    degree_rtol, origin_rtol : float
        See :func:`numerator_coefficients`.
    residue_errors, degree, leading : (n,) ndarray or None, int or None, float or None
        See :func:`numerator_coefficients` (``leading`` is used by the coefficients' path only).
    """
    if np.size(omegas) <= POLY_MAX_MODES:
        return _roots(
            numerator_coefficients(
                omegas, residues, degree_rtol=degree_rtol, origin_rtol=origin_rtol, residue_errors=residue_errors,
                degree=degree, leading=leading,
            )
        )
    return pencil_S_roots(
        omegas, residues, degree_rtol=degree_rtol, origin_rtol=origin_rtol, residue_errors=residue_errors, degree=degree
    )


def fill_S_roots_many(models, minimals) -> list:
    """Compute :meth:`ModalModel.S_roots` of many models at once, into each model's memo: the models of one
    minimal size through :func:`S_roots_rows` (its rounding tests and the matrices' degree, the same bits
    as :meth:`ModalModel._S_roots`, tested). ``minimals``: each model's :meth:`ModalModel.minimal`.

    A model that has its roots already, takes them from its structure, has no rounding bounds, more than
    :data:`POLY_MAX_MODES` modes or a row the batch leaves (a coefficient not finite, a degree of 3 or more)
    is left as it is: its own :meth:`ModalModel.S_roots` computes them at its first call (and raises what it
    raises there). Returns the models whose memos it filled.
    """
    groups: dict = {}
    for model, m in zip(models, minimals):
        if (model.structural_roots is None and "_S_roots_memo" not in model.__dict__ and m.residue_errors is not None
                and 0 < m.n_modes <= POLY_MAX_MODES):
            groups.setdefault(m.n_modes, []).append((model, m))
    filled = []
    for items in groups.values():
        om = np.array([m.omegas for _, m in items])
        al = np.array([m.residues for _, m in items])
        er = np.array([m.residue_errors for _, m in items])
        got = S_roots_rows(om, al, residue_errors=er, degree=[m._matrix_degree(None, None) for _, m in items],
                           leading=[m._matrix_leading(None, None) for _, m in items])
        for (model, _), S in zip(items, got):
            if S is not None:
                object.__setattr__(model, "_S_roots_memo", _readonly(S, dtype=None))
                filled.append(model)
    return filled


def roots_batched(coef: np.ndarray) -> np.ndarray:
    """Roots of many real polynomials of one degree at once.

    Parameters
    ----------
    coef : (m, d + 1) ndarray
        Coefficients, highest power first; the leading ones must be nonzero.

    Returns
    -------
    (m, d) complex ndarray
        Eigenvalues of the stacked companion matrices (LAPACK's real solver:
        real roots have an imaginary part of exactly zero).
    """
    coef = np.asarray(coef, dtype=float)
    m, d1 = coef.shape
    d = d1 - 1
    if d == 0:
        return np.zeros((m, 0), dtype=complex)
    comp = np.zeros((m, d, d))
    comp[:, 0, :] = -coef[:, 1:] / coef[:, :1]
    if d > 1:
        idx = np.arange(d - 1)
        comp[:, idx + 1, idx] = 1.0
    return np.linalg.eigvals(comp).astype(complex)


def S_roots_rows(omegas: np.ndarray, residues: np.ndarray, *, degree_rtol=None, residue_errors=None,
                 degree=None, leading=None) -> list:
    """:func:`S_roots_of` of many minimal forms of one size at once, where its coefficients' path applies.

    The batched twin of ``S_roots_of(omegas[r], residues[r], degree_rtol=degree_rtol)``
    (without ``residue_errors``), or of ``S_roots_of(omegas[r], residues[r], residue_errors=residue_errors[r],
    degree=degree[r], leading=leading[r])`` (with them: the rounding tests and the matrices' degree, as
    :meth:`ModalModel.S_roots` asks): :func:`numerator_coefficients`'
    sums and tests and the quadratic formula of its roots, each operation the
    scalar path's on a column of rows, so each row's result is the same bits
    (tested). For the comparison's perturbation moves (a handful of modes,
    dozens of moves per record) and a chunk's analytic models (:func:`fill_S_roots_many`).

    Parameters
    ----------
    omegas, residues : (m, n) ndarray
        Row r is a minimal form: sorted frequencies (rad/s), nonzero residues.
    degree_rtol : float, None or (m,) sequence of them
        As in :func:`numerator_coefficients` (None: :data:`DEGREE_RTOL`), one for all rows or one per row;
        ignored with ``residue_errors``.
    residue_errors : (m, n) ndarray or None
        Each row's rounding bounds: the rounding tests of :func:`numerator_coefficients` (no tolerance).
    degree, leading : (m,) sequences of int or None, float or None; only with ``residue_errors``
        Each row's ``degree`` and ``leading`` of :func:`numerator_coefficients` (None: the tests decide).

    Returns
    -------
    list of m (complex ndarray or None)
        Row r's roots of N(S); None where a row takes another path
        (more than :data:`POLY_MAX_MODES` modes, a coefficient that is not
        finite, N(S) of degree 3 or more): the caller solves it with :func:`S_roots_of`.
    """
    om = np.asarray(omegas, dtype=float)
    al = np.asarray(residues, dtype=float)
    m, n = om.shape
    out: list = [None] * m
    if m == 0 or n == 0 or n > POLY_MAX_MODES:
        return out
    with np.errstate(all="ignore"):
        lam = om**2
        amax = np.max(np.abs(al), axis=1)
        # numerator_coefficients' loop with its operations in its order, on arrays: axis 0 the rows, axis 1
        # the mode i of alpha_i prod_{j != i} (S + lam_j), axis 2 the power; the product grows one factor
        # lam_j (j != i, ascending) at a time, as there: p <- [a + lam_j b for a, b in zip(p + [0], [0] + p)]
        others = lam[:, [[j for j in range(n) if j != i] for i in range(n)]]  # (m, n, n - 1)
        P = np.ones((m, n, 1))
        for t in range(n - 1):
            pad = np.zeros((m, n, 1))
            P = np.concatenate([P, pad], axis=2) + others[:, :, t, None] * np.concatenate([pad, P], axis=2)
        T = al[:, :, None] * P
        rounding = residue_errors is not None
        weight = np.asarray(residue_errors, dtype=float)[:, :, None] if rounding else amax[:, None, None]
        W = weight * np.abs(P)
        aT = np.abs(T)
        C, Sc, R = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
        for i in range(n):  # the sums over the modes in the loop's order (coef[k] += t, ...)
            C, Sc, R = C + T[:, i], Sc + aT[:, i], R + W[:, i]
        finite = np.all(np.isfinite(C), axis=1) & np.all(np.isfinite(Sc), axis=1) & np.all(np.isfinite(R), axis=1)
        if rounding:  # zero to rounding: ROUNDING_MULTIPLE (n eps sum|terms| + sum_i error_i |prod coefficient|)
            bound = ROUNDING_MULTIPLE * (n * float(np.finfo(float).eps) * Sc + R)
            drop_at, origin_at = bound, bound
        else:
            rtols = degree_rtol if isinstance(degree_rtol, (list, tuple, np.ndarray)) else [degree_rtol] * m
            d_rtol = np.array([DEGREE_RTOL if r is None else r for r in rtols], dtype=float)[:, None]
            drop_at, origin_at = d_rtol * Sc, d_rtol * R
        kept = np.abs(C) > drop_at  # the leading coefficients at most drop_at go
        first = np.where(kept.any(axis=1), np.argmax(kept, axis=1), n)
        C = C.copy()
        if rounding and degree is not None:  # the matrices' degree: its leading coefficient stays (see there)
            for r, (dg, lead) in enumerate(zip(degree, leading if leading is not None else [None] * m)):
                kd = None if dg is None else n - 1 - int(dg)
                if kd is None or not 0 <= kd < n:
                    continue
                if lead is not None and lead != 0.0:
                    finite[r] &= math.isfinite(lead)  # else the coefficients' own path (its refusal)
                    first[r] = kd
                    if abs(float(C[r, kd]) - lead) > TWIN_RTOL * abs(lead):
                        C[r, kd] = lead
                elif C[r, kd] != 0.0:
                    first[r] = kd
        still = np.ones(m, dtype=bool)
        for col in range(n - 1, 0, -1):  # trailing coefficients at most origin_at are 0: roots at S = 0
            zero = still & (col > first) & (np.abs(C[:, col]) <= origin_at[:, col])
            C[zero, col] = 0.0
            still &= zero
        deg = n - 1 - first
        for r in np.flatnonzero(finite & (deg <= 0)).tolist():
            out[r] = np.zeros(0, dtype=complex)
        lin = np.flatnonzero(finite & (deg == 1))
        if lin.size:
            c0, c1 = C[lin, n - 2], C[lin, n - 1]
            S = np.zeros((lin.size, 1), dtype=complex)
            S.real[:, 0] = -c1 / c0
            for r, row in zip(lin.tolist(), S):
                out[r] = row
        quad = np.flatnonzero(finite & (deg == 2))
        if quad.size:
            a, b, c = C[quad, n - 3], C[quad, n - 2], C[quad, n - 1]
            disc = b * b - 4.0 * a * c
            q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
            r1 = q / a
            r2 = np.where(q != 0.0, c / q, -b / a - r1)
            re = -b / (2.0 * a)
            im = np.sqrt(-disc) / (2.0 * np.abs(a))
            real = disc >= 0.0
            S = np.zeros((quad.size, 2), dtype=complex)
            S.real[:, 0] = np.where(real, r1, re)
            S.real[:, 1] = np.where(real, r2, re)
            S.imag[:, 0] = np.where(real, 0.0, im)
            S.imag[:, 1] = np.where(real, 0.0, -im)
            for r, row in zip(quad.tolist(), S):
                out[r] = row
    return out


#: For a stiffness matrix that is not a spring network (:func:`spring_network`):
#: eigenvalues of the mass-normalised K at most this fraction of the largest
#: are rigid-body modes (omega = 0 exactly). A symmetric eigensolver's absolute
#: error is a few ulp of the largest eigenvalue, and a stiffness from finite
#: differences a few more, so 1e-10 sits well above both.
RIGID_RTOL = 1e-10
#: A spring network's K has off-diagonals <= 0 and row sums >= 0 (springs to
#: ground); an entry or row sum within this fraction of the diagonal is
#: rounding (MuJoCo's finite-difference stiffness of a linear tendon is exact
#: to a few ulp of the diagonal), so 1e-12 keeps any spring a model has that
#: double precision can represent next to the others on its DoF.
NETWORK_RTOL = 1e-12
#: The symmetric eigensolver gives the frequencies when the flexible
#: eigenvalues span at most this ratio (its relative error on the smallest is
#: about n eps times the ratio: 3e-11 measured at 1e6, so 1e2 keeps it near
#: 1e-14); beyond it a spring network's frequencies come from a Jacobi SVD of
#: its edge matrix, accurate to a few ulp whatever the ratio. The shipped
#: models span about 4 and keep eigh's results bit for bit.
EIGH_MAX_SPREAD = 1e2


def spring_network(K: np.ndarray, *, rtol: float = NETWORK_RTOL):
    """``K`` as a network of springs: ``(edges, grounds)``, or None when it is not one.

    A symmetric K is a spring network when every off-diagonal entry is <= 0
    and every row sums to >= 0 (within ``rtol`` of the diagonal):
    ``K = sum_edges k (e_i - e_j)(e_i - e_j)^T + sum_grounds g e_i e_i^T``
    (a weighted graph Laplacian plus springs to ground), as for any chain of
    slide joints joined by fixed tendons or joint springs.

    Returns
    -------
    edges : list of (i, j, k)
        i < j, k > 0 (N/m).
    grounds : list of (i, g)
        g > 0 (N/m).
    """
    n = K.shape[0]
    d = np.diag(K)
    if np.any(d < 0) or not np.allclose(K, K.T, rtol=0.0, atol=rtol * max(float(np.max(np.abs(d), initial=0.0)), 1e-300)):
        return None
    edges, grounds, weak = [], [], []
    for i in range(n):
        for j in range(i + 1, n):
            kij = 0.5 * (K[i, j] + K[j, i])
            tol = rtol * np.sqrt(d[i] * d[j])
            if kij > tol:
                return None
            if kij < -tol:
                edges.append((i, j, -float(kij)))
            elif kij < 0.0:
                weak.append((i, j, -float(kij)))
    if weak:
        # an entry within rtol of its diagonals is rounding unless both its rows need it: a weak
        # spring (8e-13 N/m beside 0.5 N/m) leaves each end's row sum unexplained by the others
        # (beyond rounding of the row's sum, 8 n ulp of its diagonal)
        rest = [float(d[i]) - sum(k for a, b, k in edges if i in (a, b)) for i in range(n)]
        ulp = 8.0 * n * np.finfo(float).eps
        edges += [(i, j, k) for i, j, k in weak if rest[i] > ulp * d[i] and rest[j] > ulp * d[j]]
        edges.sort()
    for i in range(n):
        g = float(d[i]) - sum(k for a, b, k in edges if i in (a, b))
        if g < -rtol * d[i]:
            return None
        if g > rtol * d[i]:
            grounds.append((i, g))
    return edges, grounds


def _finite_network(K: np.ndarray, rtol: float = NETWORK_RTOL):
    """:func:`spring_network` of a K known to be finite, in Python floats: the same answer bit for bit.

    Every test there is one IEEE operation on doubles (a sum, a product, a
    correctly rounded square root, a comparison), which Python's floats do
    exactly as numpy's scalars; ``allclose`` with ``rtol=0`` on finite entries
    is ``|K - K^T| <= atol``. :meth:`ModalModel.from_matrices` builds a
    3-mass chain's network with it once (numpy's calls on 3 x 3 arrays cost
    more than the arithmetic); tests/test_modal_fast.py holds it to its twin.
    """
    rows = K.tolist()
    n = len(rows)
    d = [rows[i][i] for i in range(n)]
    atol = rtol * max(max((abs(x) for x in d), default=0.0), 1e-300)
    if any(x < 0 for x in d) or any(abs(rows[i][j] - rows[j][i]) > atol for i in range(n) for j in range(n)):
        return None
    edges, grounds, weak = [], [], []
    for i in range(n):
        for j in range(i + 1, n):
            kij = 0.5 * (rows[i][j] + rows[j][i])
            tol = rtol * math.sqrt(d[i] * d[j])
            if kij > tol:
                return None
            if kij < -tol:
                edges.append((i, j, -kij))
            elif kij < 0.0:
                weak.append((i, j, -kij))
    if weak:  # as in spring_network
        rest = [d[i] - sum(k for a, b, k in edges if i in (a, b)) for i in range(n)]
        ulp = 8.0 * n * float(np.finfo(float).eps)
        edges += [(i, j, k) for i, j, k in weak if rest[i] > ulp * d[i] and rest[j] > ulp * d[j]]
        edges.sort()
    for i in range(n):
        g = d[i] - sum(k for a, b, k in edges if i in (a, b))
        if g < -rtol * d[i]:
            return None
        if g > rtol * d[i]:
            grounds.append((i, g))
    return edges, grounds


def _components(n: int, edges) -> list[list[int]]:
    parent = list(range(n))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for i, j, _ in edges:
        parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def _check_weak_couplings(K: np.ndarray, groups: list[list[int]], free: list[list[int]]) -> None:
    """Refuse a K whose rigid-body modes hinge on a coupling below :data:`NETWORK_RTOL`.

    :func:`spring_network` reads an off-diagonal entry within ``NETWORK_RTOL``
    of its diagonals as rounding (a finite-difference stiffness has such
    entries, of either sign, on DoFs that are coupled anyway). An entry that is
    nonzero there and is the only link between two groups that would otherwise
    each be free decides whether they are one body or two: a spring of 8e-13
    N/m next to 0.5 N/m ones is a soft mode at 1e-6 rad/s, and calling it rigid
    cancels a real zero. Double precision cannot tell that spring from
    rounding of its neighbours, so this is a clear refusal, not a guess.
    Entries of exactly 0 (DoFs that do not interact) are never in doubt.
    """
    if len(free) < 2:
        return
    where = {i: k for k, g in enumerate(groups) for i in g}
    is_free = {where[g[0]] for g in free}
    n = K.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            kij = 0.5 * (K[i, j] + K[j, i])
            gi, gj = where[i], where[j]
            if kij != 0.0 and gi != gj and gi in is_free and gj in is_free:
                raise ModelError(
                    f"the coupling {-kij:.3g} between DoFs {i + 1} and {j + 1} is below double precision's "
                    f"resolution next to their stiffnesses ({K[i, i]:.3g}, {K[j, j]:.3g}): whether they move "
                    "as one body cannot be decided; make that spring stiffer relative to the others "
                    f"(at least {NETWORK_RTOL:g} of them) or remove it"
                )


def _edge_svd(Gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Singular values and left singular vectors of the edge matrix ``Gt`` (n x edges), by LAPACK's ``dgejsv``.

    The one home of the accurate solve of :func:`modes_of` and :func:`tree_S_roots`:
    relative accuracy whatever the spread of the springs (column scaling).
    """
    from scipy.linalg.lapack import dgejsv

    n = Gt.shape[0]
    if Gt.shape[1] <= n:  # a forest, or as many springs as DoFs: tall, columns scaled by sqrt(k)
        sva, u, _, work, _, info = dgejsv(Gt, joba=4, jobu=0, jobv=3, jobr=0, jobt=0, jobp=0)
    else:  # loops: the transpose is tall with rows scaled by sqrt(k), which dgejsv's row pivoting handles
        sva, _, u, work, _, info = dgejsv(np.ascontiguousarray(Gt.T), joba=4, jobu=3, jobv=0, jobr=0, jobt=0, jobp=1)
    if info != 0:  # pragma: no cover - dgejsv fails only on invalid arguments
        raise ModelError(f"the Jacobi SVD of the springs failed (LAPACK info {info})")
    return sva * (work[0] / work[1]), u


def modes_of(M: np.ndarray, K: np.ndarray, *, rigid_rtol: float = RIGID_RTOL) -> tuple[np.ndarray, np.ndarray]:
    r"""Frequencies (rad/s, ascending) and M-orthonormal mode shapes of :math:`K\phi = \omega^2 M\phi`.

    Rigid-body modes are decided by structure where K is a spring network
    (:func:`spring_network`): one per connected group of DoFs with no spring
    to ground, its shape the group's indicator (exact), never by a threshold
    on an eigenvalue, so no stiffness ratio turns a flexible mode rigid. The
    flexible frequencies come from ``scipy.linalg.eigh`` when they span at most
    :data:`EIGH_MAX_SPREAD`; beyond, from the singular values of the edge
    matrix :math:`G^T = L^{-1}B^T\mathrm{diag}(\sqrt{k})` (M = L L^T, B the
    incidence matrix of the springs, grounds as one-ended edges), computed by
    LAPACK's preconditioned Jacobi SVD ``dgejsv``, whose relative accuracy does
    not depend on the spread of k (column scaling): k12 = 1, k23 = 1e12 N/m on
    masses (1, 1.5, 2) kg give 1.1338934190276817 rad/s (1.1338934 exact),
    where eigh gives 1.13387 and, before, a threshold called it rigid.

    For any other K, eigenvalues at most ``rigid_rtol`` of the largest are rigid.

    Parameters
    ----------
    M : (n, n) ndarray, kg, symmetric positive definite
    K : (n, n) ndarray, N/m, symmetric positive semi-definite

    Returns
    -------
    omegas : (n,) ndarray, rad/s; 0 exactly for a rigid-body mode
    phi : (n, n) ndarray
        Columns are the mode shapes, :math:`\Phi^T M \Phi = I`.

    Raises
    ------
    ModelError
        M not positive definite, K with a negative eigenvalue.
    """
    return _modes_of(M, K, rigid_rtol, spring_network(K))


def _modes_of(M: np.ndarray, K: np.ndarray, rigid_rtol: float, net, *,
              finite: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """:func:`modes_of` with K's :func:`spring_network` ``net`` given (computed once by :meth:`ModalModel.from_matrices`);
    ``finite``: M and K are known finite (eigh's own check is skipped; the same numbers)."""
    import scipy.linalg

    n = M.shape[0]
    try:
        lam, phi = scipy.linalg.eigh(K, M, check_finite=not finite)
    except np.linalg.LinAlgError:
        raise ModelError("the mass matrix is not positive definite: every DoF needs a positive mass") from None
    except ValueError as exc:  # pragma: no cover - inputs are checked finite by the caller
        raise ModelError(f"the eigen-solve failed: {exc}") from None
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(phi))):
        raise ModelError(
            "the eigen-solve overflows double precision: masses or springs too large or too small "
            "(e.g. 1e308); rescale the units"
        )
    if net is None:
        scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
        rigid = np.abs(lam) <= rigid_rtol * scale
        if np.any(lam[~rigid] < 0):
            raise ModelError(
                f"the stiffness matrix has a negative eigenvalue {lam[~rigid].min():.6g}: springs must be non-negative"
            )
        return np.sqrt(np.where(rigid, 0.0, lam)), phi
    edges, grounds = net
    groups = _components(n, edges)
    free = [g for g in groups if not any(i in g for i, _ in grounds)]
    _check_weak_couplings(K, groups, free)
    r = len(free)
    flex = lam[r:]
    if r == n or (flex.size and flex[0] > 0 and flex[-1] <= EIGH_MAX_SPREAD * flex[0]):
        lam = lam.copy()
        lam[:r] = 0.0  # the structural rigid-body modes; eigh's shapes for them are kept
        return np.sqrt(np.maximum(lam, 0.0)), phi
    # the accurate path: singular values of the edge matrix
    L = np.linalg.cholesky(M)
    Bt = _edge_matrix(n, edges, grounds)
    Gt = scipy.linalg.solve_triangular(L, Bt, lower=True)
    sig, u = _edge_svd(Gt)
    order = np.argsort(sig, kind="stable")[::-1][: n - r][::-1]  # the n - r flexible modes, ascending
    shapes = scipy.linalg.solve_triangular(L.T, u[:, order], lower=False)  # phi = L^-T u
    rigid_shapes = np.zeros((n, r))
    for k_, g in enumerate(free):
        rigid_shapes[g, k_] = 1.0
    # M-orthonormalise the rigid-body shapes (disjoint groups: already orthogonal when M is diagonal)
    C = np.linalg.cholesky(rigid_shapes.T @ M @ rigid_shapes) if r else np.zeros((0, 0))
    rigid_shapes = scipy.linalg.solve_triangular(C, rigid_shapes.T, lower=True).T if r else rigid_shapes
    omegas = np.concatenate([np.zeros(r), sig[order]])
    return omegas, np.column_stack([rigid_shapes, shapes])


#: A pole the minimal form cancels must match a root of the full numerator
#: :math:`c^T\operatorname{adj}(K + SM)\,b` of :func:`tree_S_roots` to this
#: fraction of :math:`\omega^2` (both are eigenvalues of spring networks from the
#: Jacobi SVD, accurate to a few hundred ulp at any ratio); a pole that matches
#: none means the two solves disagree on the model, and the structure is not used.
STRUCTURE_RTOL = 1e-9
#: Where the structure's roots (:meth:`ModalModel.with_structure`) and the
#: pencil's or coefficients' agree (as many, all real, each within this
#: fraction of its own size), the latter's bits are kept: the twins agree to
#: about 1e-13 on well-conditioned chains, and the shipped models and results
#: stay bit for bit what they were.
TWIN_RTOL = 1e-10


@dataclass(frozen=True)
class SpringTree:
    """A spring network without loops on a diagonal mass matrix (:func:`spring_tree`).

    Attributes
    ----------
    masses : (n,) ndarray, kg
        The diagonal of M.
    edges : tuple of (i, j, k)
        The springs, i < j, k > 0 (N/m); at most one path joins two DoFs.
    grounds : tuple of (i, g)
        Springs to ground, g > 0 (N/m).
    """

    masses: np.ndarray
    edges: tuple
    grounds: tuple


def spring_tree(M: np.ndarray, K: np.ndarray) -> SpringTree | None:
    """``(M, K)`` as a :class:`SpringTree`, or None when M is not diagonal or K is not a spring network without loops.

    Chains of slide joints (the paper's system without its cross spring k13)
    are trees; a cross spring closes a loop.
    """
    M = np.asarray(M, dtype=float)
    K = np.asarray(K, dtype=float)
    n = M.shape[0]
    d = np.diag(M).copy()
    if np.any(M - np.diag(d)) or np.any(d <= 0):
        return None
    return _tree_of(d, spring_network(K))


def _tree_of(d: np.ndarray, net) -> SpringTree | None:
    """The :class:`SpringTree` of masses ``d`` (kg, a diagonal M's) and a spring network ``net``, or None (no network, a loop)."""
    if net is None:
        return None
    n = d.size
    edges, grounds = net
    if len(edges) != n - len(_components(n, edges)):
        return None  # a loop
    return SpringTree(masses=_readonly(d), edges=tuple(edges), grounds=tuple(grounds))


def _edge_matrix(n: int, edges, grounds) -> np.ndarray:
    r"""The columns :math:`\sqrt{k}\,(e_j - e_i)` of each spring and :math:`\sqrt{g}\,e_i` of each spring to ground: :math:`K = B^T B`."""
    cols = []
    for i, j, k in edges:
        v = np.zeros(n)
        v[i], v[j] = -1.0, 1.0
        cols.append(np.sqrt(k) * v)
    for i, g in grounds:
        v = np.zeros(n)
        v[i] = 1.0
        cols.append(np.sqrt(g) * v)
    return np.column_stack(cols)


def _network_lambdas(m: np.ndarray, edges, grounds) -> np.ndarray:
    r"""Eigenvalues :math:`\omega^2` (ascending) of a spring network on masses ``m``; 0 exactly for each free group."""
    n = m.size
    r = sum(1 for g in _components(n, edges) if not any(i in g for i, _ in grounds))
    if r == n:
        return np.zeros(n)
    Gt = _edge_matrix(n, edges, grounds) / np.sqrt(m)[:, None]  # L^-1 B^T diag(sqrt k), L = M^1/2
    sig, _ = _edge_svd(Gt)
    sig = np.sort(sig)[::-1][: n - r]
    return np.concatenate([np.zeros(r), np.sort(sig**2)])


def tree_S_roots(tree: SpringTree, i: int, j: int) -> np.ndarray | None:
    r"""All roots of :math:`c^T\operatorname{adj}(K + SM)\,b` for a force on DoF i and a sensor on DoF j of a tree.

    For a matrix whose off-diagonal pattern is a tree (here :math:`K + SM`,
    M diagonal), the cofactor expansion along the unique path P from i to j
    gives [1]_

    .. math::

        \operatorname{adj}(K + SM)_{ji} = (-1)^{|P|-1}\prod_{(u,v) \in P}(K_{uv})
            \det\big((K + SM)_{V \setminus P}\big)
          = \prod_{(u,v) \in P} k_{uv}\;\prod_{T} \det(K_T + S M_T),

    (:math:`K_{uv} = -k_{uv}`), the last product over the sub-networks T left
    when the path's DoFs are removed, each clamped where it hung off the path
    (the spring to the path becomes a spring to ground). So the roots are
    :math:`S = -\omega^2` for every frequency of those clamped sub-networks: real
    and negative (MMP zeros, or none when P covers the tree), computed by the
    Jacobi SVD of their edge matrices (:func:`modes_of`'s accurate path), to a
    few ulp of each root whatever the ratios of masses and springs. Collocated
    (i = j): the network clamped at i, whose frequencies interlace the poles.

    Returns
    -------
    (n - |P|,) complex ndarray or None
        Real (imag exactly 0), ascending; roots of poles that cancel are
        included (they are frequencies of both the model and a sub-network).
        None when i and j are not connected (G = 0).

    References
    ----------
    .. [1] docs/theory.md, sections 3-4 (the clamped-chain zeros of a serial
       chain); the expansion is the standard one of the determinant of a
       matrix with an acyclic pattern (each term of the Leibniz sum is a set
       of disjoint cycles of the graph, which for a tree are edges and fixed points).
    """
    f = _tree_factor(tree, i, j)
    return None if f is None else f[1]


def _tree_factor(tree: SpringTree, i: int, j: int) -> tuple[float, np.ndarray] | None:
    r""":math:`\operatorname{adj}(K + SM)_{ji} = \kappa \prod_\rho (S - \rho)` of a tree (:func:`tree_S_roots`): ``(kappa, roots)``.

    :math:`\kappa` is the product of the springs on the path from i to j
    times the masses off it (the leading coefficients of the clamped
    sub-networks' determinants); ``roots`` as :func:`tree_S_roots` returns
    them. None when i and j are not connected.
    """
    n = tree.masses.size
    adj: dict[int, list[int]] = {v: [] for v in range(n)}
    for a, b_, _ in tree.edges:
        adj[a].append(b_)
        adj[b_].append(a)
    parent = {i: -1}
    queue = [i]
    while queue:
        v = queue.pop()
        for w in adj[v]:
            if w not in parent:
                parent[w] = v
                queue.append(w)
    if j not in parent:
        return None
    path = set()
    v = j
    while v != -1:
        path.add(v)
        v = parent[v]
    rest = [v for v in range(n) if v not in path]
    # a tree has no chord: the edges with both ends on the path are the path's
    kappa = math.prod(k for a, b_, k in tree.edges if a in path and b_ in path) * math.prod(tree.masses[rest].tolist())
    local = {v: t for t, v in enumerate(rest)}
    sub = [(local[a], local[b_], k) for a, b_, k in tree.edges if a in local and b_ in local]
    clamp = [(local[v], g) for v, g in tree.grounds if v in local]
    clamp += [(local[b_] if a in path else local[a], k) for a, b_, k in tree.edges if (a in path) != (b_ in path)]
    m = tree.masses[rest]
    lams = [np.zeros(0)]
    for g in _components(len(rest), sub):
        idx = {v: t for t, v in enumerate(g)}
        e = [(idx[a], idx[b_], k) for a, b_, k in sub if a in idx]
        gr = [(idx[v], k) for v, k in clamp if v in idx]
        lams.append(_network_lambdas(m[g], e, gr))
    return float(kappa), np.sort(-np.concatenate(lams)).astype(complex)


#: Each eigenvalue of :func:`tree_residues`' factors from the Jacobi SVD (the clamped
#: sub-networks' omega^2, and the model's where the spread exceeds EIGH_MAX_SPREAD) is taken as
#: accurate to this many n eps of itself: measured against mpmath at 60 digits on 300 random
#: serial chains of 3 to 5 masses with ratios to 1e12, the worst was 1.2e4 n eps (graded edge
#: matrices lose some of the SVD's relative accuracy), so 2^16 leaves a factor 5.6.
TREE_SVD_ULPS = 65536.0
#: Where :func:`modes_of` used the symmetric eigensolver (flexible eigenvalues within
#: EIGH_MAX_SPREAD of each other), the model's omega^2 are taken as accurate to this many n eps
#: of the largest (measured worst on the same chains: 0.58).
TREE_EIGH_ULPS = 8.0


def tree_residues(tree: SpringTree, omegas, b, c) -> tuple[np.ndarray, np.ndarray] | None:
    r"""Each mode's residue from the tree's products, and a bound on its rounding: ``(residues, errors)``, or None.

    With :math:`N(S) = \sum_{i,j} b_i c_j \operatorname{adj}(K + SM)_{ji}`, each
    adjugate entry :math:`\kappa_{ij}\prod_\rho (S - \rho)` (:func:`_tree_factor`)
    and :math:`\det(K + SM) = \prod_k m_k \prod_k (S + \lambda_k)`,

    .. math::

        \alpha_l = \frac{N(-\lambda_l)}{\prod_k m_k \prod_{k \ne l} (\lambda_k - \lambda_l)},

    a sum of products whose factors are differences of accurate eigenvalues
    (:data:`TREE_SVD_ULPS`, :data:`TREE_EIGH_ULPS`). Unlike the eigen-solve's :math:`(c^T\phi_l)(b^T\phi_l)`,
    whose rounding is a few ulp of the largest entries of the shapes, this is
    accurate relative to its own terms: a light mass's stiff local mode,
    observable to 1e-15 of its rounding scale through a heavy mass, gets its
    true residue where the eigen-solve's is below its rounding bound. ``errors``
    bounds each result to first order (each factor's relative error
    :math:`(\delta_x + \delta_y)/|x - y|`, summed over the terms' sizes); a mode
    whose :math:`\lambda_l` is not simple gets NaN (its residue is not this quotient).

    Parameters
    ----------
    tree : SpringTree
    omegas : (n,) array, rad/s (the model's, ascending, as :func:`modes_of` gives them)
    b, c : (n,) arrays, actuator and sensor weights

    Returns
    -------
    residues, errors : (n,) ndarrays (1/kg), or None when the sizes do not match
    """
    om = np.asarray(omegas, dtype=float)
    b = np.asarray(b, dtype=float).ravel()
    c = np.asarray(c, dtype=float).ravel()
    n = tree.masses.size
    if om.size != n or b.size != n or c.size != n:
        return None
    eps = float(np.finfo(float).eps)
    lam = om**2
    flex = lam[lam > 0]
    eigh = flex.size and flex[-1] <= EIGH_MAX_SPREAD * flex[0]
    d_lam = (TREE_EIGH_ULPS * n * eps * float(flex[-1]) * (lam > 0)) if eigh else TREE_SVD_ULPS * n * eps * lam
    terms = []
    for i in np.flatnonzero(b):
        for j in np.flatnonzero(c):
            f = _tree_factor(tree, int(i), int(j))
            if f is not None:
                terms.append((float(b[i] * c[j]) * f[0], -f[1].real))  # the clamped omega^2 (>= 0)
    res, err = np.full(n, np.nan), np.full(n, np.nan)
    mass = math.prod(tree.masses.tolist())
    for l in range(n):
        others = np.delete(np.arange(n), l)
        gaps = lam[others] - lam[l]
        if np.any(gaps == 0):
            continue
        den = mass * math.prod(gaps.tolist())
        den_low = mass * math.prod((np.abs(gaps) - d_lam[others] - d_lam[l]).tolist())  # |den| at least this
        vals, errs = [], []
        for coef, w2 in terms:
            diff = w2 - lam[l]
            d = TREE_SVD_ULPS * n * eps * w2 + d_lam[l]  # each factor's error (a factor may be 0.0)
            v = coef * math.prod(diff.tolist())
            vals.append(v)
            # |product of (x +- e)| - |product of x|: exact in the errors, so a zero factor counts
            errs.append(abs(coef) * (math.prod((np.abs(diff) + d).tolist()) - math.prod(np.abs(diff).tolist()))
                        + 2 * n * eps * abs(v))
        num, num_err = math.fsum(vals), math.fsum(errs) + 2 * n * eps * math.fsum(abs(v) for v in vals)
        if not den_low > 0:
            continue  # a gap within its own error: the quotient is not decided
        a = num / den
        e = (abs(num) + num_err) / den_low - abs(a)  # the largest |N| over the smallest |den|, less |a|
        if math.isfinite(a) and math.isfinite(e):
            res[l], err[l] = a, max(e, 0.0) + 2 * n * eps * abs(a)
    return res, err


def _point(v: np.ndarray) -> int | None:
    nz = np.flatnonzero(v)
    return int(nz[0]) if nz.size == 1 else None


def _roots_array(S_roots) -> np.ndarray:
    """Roots of N(S) as an array: real (float) when given real, so that many real roots are
    judged in real arithmetic (the same numbers: a real d has |d + 0j| = |d|, (d + 0j)^2 = d^2);
    else complex."""
    S = np.asarray(S_roots)
    return S.astype(float) if np.isrealobj(S) else S.astype(complex)


def _solver_errors(omegas, residues, S_roots) -> np.ndarray:
    r"""First-order bounds on each root's error from a backward stable solve of the balanced pencil.

    Entry perturbations of ``n eps`` times the pencil's norm: every :math:`\omega_i^2` by
    ``n eps max(omega^2)`` (absolute: not relative to its own size), every residue by
    ``2 n eps sqrt(|alpha_i| max|alpha|)``; as :func:`S_root_errors` carries them to a root.
    Works along the last axis: ``(..., n)`` modes and ``(..., d)`` roots of many models at once.
    """
    lam = np.asarray(omegas, dtype=float) ** 2
    al = np.asarray(residues, dtype=float)
    S = _roots_array(S_roots)
    return _carried(lam, al, S, [_solver_perturbation(lam, al)])[0]


def _solver_perturbation(lam: np.ndarray, al: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(residue perturbations (..., 1, n), omega^2 perturbations (..., 1, 1))`` of :func:`_solver_errors`."""
    n = lam.shape[-1]
    eps = np.finfo(float).eps
    e = 2.0 * n * eps * np.sqrt(np.abs(al) * np.max(np.abs(al), axis=-1, keepdims=True, initial=0.0))
    dl = n * eps * np.max(lam, axis=-1, keepdims=True, initial=0.0)
    return e[..., None, :], dl[..., None]


def _modes_perturbation(lam: np.ndarray, er: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(residue perturbations (..., 1, n), omega^2 perturbations (..., 1, n))`` of :func:`S_root_errors`."""
    dlam = 4.0 * lam.shape[-1] * np.finfo(float).eps * lam
    return er[..., None, :], dlam[..., None, :]


def _carried(lam: np.ndarray, al: np.ndarray, S: np.ndarray, perturbations) -> list[np.ndarray]:
    r"""Perturbations of the residues and the :math:`\omega^2` carried to each root to first order
    (the formula of :func:`S_root_errors`), one array per ``(d_alpha, d_lambda)`` pair; shared work
    (the distances to the poles, :math:`G'(S^*)`) done once."""
    out = []
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d = S[..., :, None] + lam[..., None, :]
        ad = np.abs(d)
        ad2 = ad**2
        aal = np.abs(al)[..., None, :]
        den = np.abs(np.sum(al[..., None, :] / d**2, axis=-1))
        for da, dlam in perturbations:
            num = np.sum(da / ad + aal * dlam / ad2, axis=-1)
            r = num / den
            r = np.where(np.isfinite(r), r, np.inf)
            out.append(np.where(S == 0, 0.0, r))
    return out


def root_rounding_bounds(omegas, residues, residue_errors, S_roots) -> np.ndarray:
    """The bound :func:`undecided_roots` holds each root of N(S) to: :data:`ROUNDING_MULTIPLE` times
    the modes' rounding (:func:`S_root_errors`) plus the solver's (:func:`_solver_errors`); same units
    as S, 0 for a root at the origin. Works along the last axis, as both do."""
    lam = np.asarray(omegas, dtype=float) ** 2
    al = np.asarray(residues, dtype=float)
    er = np.asarray(residue_errors, dtype=float)
    S = _roots_array(S_roots)
    if S.ndim == 1 and lam.ndim == 1 and al.shape == lam.shape == er.shape and 0 < lam.size < 8:
        return np.array(_rounding_bounds_of(lam, al, er, S), dtype=float)
    modes, solver = _carried(lam, al, S, [_modes_perturbation(lam, er), _solver_perturbation(lam, al)])
    return ROUNDING_MULTIPLE * (modes + solver)


def _rounding_bounds_of(lam: np.ndarray, al: np.ndarray, er: np.ndarray, S: np.ndarray) -> list[float]:
    """:func:`root_rounding_bounds` of one model of 1 to 7 modes (its twin: :func:`_carried`'s arrays), a list.

    The complex part (the distances ``S + lambda``, their numpy abs, ``G'(S)``) stays in numpy, one call each;
    the two perturbations' real sums run in Python floats, each operation numpy's in its order (a sum of
    fewer than 8 terms left to right from 0; a zero distance or ``G'`` makes the bound inf, as numpy's inf
    and nan do there), so the same bits (tests/test_compare_lean.py).
    """
    n = lam.size
    eps = float(np.finfo(float).eps)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d = S[:, None] + lam[None, :]
        ad = np.abs(d).tolist()
        den = np.abs(np.sum(al[None, :] / d**2, axis=-1)).tolist()
    lam_l, al_l, er_l = lam.tolist(), al.tolist(), er.tolist()
    aal = [abs(x) for x in al_l]
    amax = max([0.0, *aal])
    c_modes = 4.0 * n * eps  # _modes_perturbation's 4.0 * n * eps * lam, left to right
    dlam_modes = [c_modes * x for x in lam_l]
    c_solver = 2.0 * n * eps
    e_solver = [c_solver * math.sqrt(x * amax) for x in aal]
    dl_solver = n * eps * max([0.0, *lam_l])
    out = []
    for k, S_k in enumerate(S.tolist()):
        if S_k == 0:
            out.append(0.0)
            continue
        row, g = ad[k], den[k]
        if g == 0.0 or any(x == 0.0 for x in row):
            out.append(math.inf)  # numpy's x / 0 (inf, or nan for 0 / 0) in a sum or the ratio: not finite, so inf
            continue
        total = 0.0
        for da, dlam in ((er_l, dlam_modes), (e_solver, [dl_solver] * n)):
            num = 0.0
            for i in range(n):
                num += da[i] / row[i] + aal[i] * dlam[i] / (row[i] * row[i])
            r = num / g
            total += r if math.isfinite(r) else math.inf
        out.append(ROUNDING_MULTIPLE * total)
    return out


def undecided_roots(omegas, residues, residue_errors, S_roots) -> str | None:
    r"""Why rounding leaves the type or existence of a root of N(S) undecided, or None.

    With :math:`\delta_k` = :data:`ROUNDING_MULTIPLE` times the first-order
    bound of :func:`S_root_errors` (the modes' rounding) plus that of a backward
    stable solve of the balanced pencil (:func:`_solver_errors`), a root is undecided when

    - it is real and :math:`\delta_k \ge |S_k|`: it may be on either side of 0
      (MMP or RMP-RNMP), or anywhere up to twice its size;
    - it is complex and :math:`\delta_k \ge |\operatorname{Im} S_k|`: it may be
      a pair of real roots (a CMP-CNMP quartet or two real pairs);
    - it is real and within :math:`\delta_k + \delta_l` of another real root:
      the two may be a complex pair.

    A root at the origin (decided by the origin test) and a model whose
    residues have one sign (its roots are real and interlace the poles by
    Cauchy's theorem, :func:`pencil_S_roots`) are never undecided.
    """
    al = np.asarray(residues, dtype=float)
    S = np.asarray(S_roots, dtype=complex)
    if S.size == 0 or np.all(al > 0) or np.all(al < 0):
        return None
    # the modes' rounding, plus the solver's: QZ on the balanced pencil (and the companion matrix)
    # is backward stable, entries off by a few ulp of its norm, so each omega^2 by n eps max(omega^2)
    # and each sqrt|alpha| by n eps max sqrt|alpha|, carried to each root to first order as above
    err = root_rounding_bounds(omegas, al, residue_errors, S).tolist()  # Python floats: the same comparisons
    R = S.tolist()

    def at(x: complex) -> str:
        return f"S = {x.real:.6g}" + (f"{x.imag:+.3g}j" if x.imag else "")

    for k in range(len(R)):
        x = R[k]
        if x == 0:
            continue
        if x.imag == 0 and err[k] >= abs(x.real):
            return (f"double precision cannot decide the zero pair at {at(x)}: its rounding bound {err[k]:.2g} "
                    "reaches its distance from 0, so its type (MMP or RMP-RNMP) and even its existence are "
                    "open; the masses, springs or weights span too many orders of magnitude for this "
                    "actuator/sensor pair: rescale them or use a point actuator and sensor on a chain")
        if x.imag != 0 and err[k] >= abs(x.imag):
            return (f"double precision cannot decide the zeros at {at(x)}: its rounding bound {err[k]:.2g} "
                    "reaches its imaginary part, so it may be a CMP-CNMP quartet or two real pairs; the "
                    "modes are too close or the ratios too extreme for this actuator/sensor pair: change "
                    "them or use a point actuator and sensor on a chain")
    real = [k for k in range(len(R)) if R[k].imag == 0 and R[k] != 0]
    real.sort(key=lambda k: R[k].real)
    for a, b_ in zip(real, real[1:]):
        if abs(R[b_].real - R[a].real) <= err[a] + err[b_]:
            return (f"double precision cannot decide the zero pairs at {at(R[a])} and "
                    f"{at(R[b_])}: their rounding bounds ({err[a]:.2g}, {err[b_]:.2g}) overlap, so "
                    "they may be two MMP or RMP-RNMP pairs or one CMP-CNMP quartet; the modes are too close "
                    "or the ratios too extreme for this actuator/sensor pair: change them or use a point "
                    "actuator and sensor on a chain")
    return None


def decided_batched(residues, S_roots, bounds, *, margin: float = 1.0) -> np.ndarray:
    """Where :func:`undecided_roots` decides every root, with room to spare, for many models at once.

    Parameters
    ----------
    residues : (..., n) ndarray
    S_roots : (..., d) complex ndarray
        Real roots with imag exactly 0, as :func:`S_roots_of` gives them.
    bounds : (..., d) ndarray
        :func:`root_rounding_bounds` of those roots.
    margin : float
        Each of the three tests of :func:`undecided_roots` must pass with the bounds
        multiplied by this (1: exactly its decision).

    Returns
    -------
    (...,) bool ndarray
        True where every root's type and existence are decided (or the residues have one sign).
    """
    al = np.asarray(residues, dtype=float)
    S = _roots_array(S_roots)
    err = margin * np.asarray(bounds, dtype=float)
    real = S.imag == 0
    with np.errstate(invalid="ignore"):
        ok = np.where(S == 0, True, np.where(real, err < np.abs(S.real), err < np.abs(S.imag)))
        ok = np.all(ok, axis=-1)
        if S.shape[-1] > 1:  # two real roots within their bounds of each other may be a complex pair
            x = np.where(real & (S != 0), S.real, np.nan)
            gap = np.abs(x[..., :, None] - x[..., None, :])
            tot = err[..., :, None] + err[..., None, :]
            close = (gap <= tot) & ~np.eye(S.shape[-1], dtype=bool)
            ok &= ~np.any(close, axis=(-2, -1))
    return ok | np.all(al > 0, axis=-1) | np.all(al < 0, axis=-1)


#: :meth:`ModalModel._undecided_early`'s mark: the roots of N(S) decide (:func:`undecided_roots`).
_BY_ROOTS = object()
#: :func:`undecided_many` clears a model at once only where :func:`decided_batched` decides it with its
#: bounds this much larger: the stacked bounds (:func:`_carried`'s arrays) are the one-model ones
#: (:func:`_rounding_bounds_of`) to the bit, tested, and this margin keeps the clearing exact even were
#: they a few ulp apart; a model it does not clear gets :func:`undecided_roots` itself.
CLEAR_MARGIN = 1.0 + 1e-9


def undecided_many(models, minimals) -> list:
    """``[m.undecided(minimal=mm) for m, mm in zip(models, minimals)]``, the roots' rounding tests of the
    models of one size and root count at once (:func:`undecided_by_roots_many`); the models decided before
    their roots get :meth:`ModalModel.undecided`'s early answer (tests/test_modal_many.py). An entry of
    ``minimals`` may be None (the model's :meth:`ModalModel.minimal`, where its answer needs it)."""
    out: list = [None] * len(models)
    todo = []
    for i, (model, m) in enumerate(zip(models, minimals)):
        early = model._undecided_early(m)
        if early is _BY_ROOTS:
            todo.append((i, model.minimal() if m is None else m))  # a memo: computed there already
        else:
            out[i] = early
    for (i, _), why in zip(todo, undecided_by_roots_many([models[i] for i, _ in todo], [m for _, m in todo])):
        out[i] = why
    return out


def undecided_by_roots_many(models, minimals) -> list:
    """:meth:`ModalModel.undecided` of models whose roots decide (``_undecided_early`` is :data:`_BY_ROOTS`),
    stacked by size and root count.

    Each model's :meth:`ModalModel.S_roots` is read (its memo, when computed already: the caller computes it
    where its errors belong). The models :func:`decided_batched` decides with :data:`CLEAR_MARGIN` get None
    (every root decided with room, so :func:`undecided_roots` says None too); the others get
    :func:`undecided_roots` itself.
    """
    out: list = [None] * len(models)
    groups: dict = {}
    for i, (model, m) in enumerate(zip(models, minimals)):
        S = model.S_roots()
        groups.setdefault((m.n_modes, S.size), []).append((i, m, S))
    for items in groups.values():
        om = np.array([m.omegas for _, m, _ in items])
        al = np.array([m.residues for _, m, _ in items])
        er = np.array([m.residue_errors for _, m, _ in items])
        S = np.array([S for *_, S in items], dtype=complex).reshape(len(items), -1)
        ok = decided_batched(al, S, root_rounding_bounds(om, al, er, S), margin=CLEAR_MARGIN)
        for (i, m, Si), cleared in zip(items, ok.tolist()):
            out[i] = None if cleared else undecided_roots(m.omegas, m.residues, m.residue_errors, Si)
    return out


def pair_deltas(omegas, residues) -> np.ndarray:
    """:func:`_pair_delta` of every flexible mode over all the others, along the last axis (inf for a rigid-body mode).

    The quantity :data:`PAIR_RTOL` judges: a mode's zero's first-order distance from its
    pole, relative to its frequency squared.
    """
    lam = np.asarray(omegas, dtype=float) ** 2
    al = np.asarray(residues, dtype=float)
    n = lam.shape[-1]
    d = lam[..., None, :] - lam[..., :, None]  # [i, j] = lam_j - lam_i
    off = ~np.eye(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        g = np.abs(np.sum(np.where(off & (d != 0), al[..., None, :] / np.where(d != 0, d, 1.0), 0.0), axis=-1))
        out = np.abs(al) / (lam * g)
    return np.where((lam > 0) & np.isfinite(out) & (lam * g > 0), out, np.inf)


#: A mode with a rounding bound (:attr:`ModalModel.residue_errors`) cancels when
#: its residue is at most this many times that bound: zero to rounding (an
#: exact symmetry leaves about one bound's worth, measured 1e-17 of the scale
#: against bounds of 1e-15). Anything larger is a residue the model has, however
#: small next to the others': a transfer through a 1e-12 N/m spring has all its
#: flexible residues at 1e-12 of their scales, and its zeros depend on them.
ROUNDING_MULTIPLE = 4.0
#: A kept mode whose zero lies within this fraction of its pole (first order, on
#: S = s^2: :math:`|\alpha_i| / (\lambda_i |\sum_{j \ne i} \alpha_j / (\lambda_j - \lambda_i)|)`)
#: cancels in double precision: the two coincide to a few hundred ulp, about
#: what the frequencies themselves are accurate to, so the zero could not be
#: placed on either side of its pole. Residues that are real but tiny do this
#: (a mode localised far from the actuator of a long random chain, observable
#: to 1e-9 of its scale), never a mode whose residue is merely small next to a
#: stiff mode's (a light mass's soft modes keep their zeros at 0.3 of their
#: frequency from the poles). Models with scales only; never a rigid-body mode.
PAIR_RTOL = 1e-13
#: Where rounding leaves open whether a mode cancels, cancelling it is still
#: a safe answer when even the largest residue rounding allows would put its
#: zero within this of its pole: the standard of two frequencies within
#: :data:`OMEGA_RTOL` being one (a relative gap r in omega is 2r in omega^2).
UNDECIDED_RTOL = 2.0 * OMEGA_RTOL


def _pair_delta(om: np.ndarray, al: np.ndarray, i: int, others: list[int], a_i: float) -> float:
    r"""The first-order distance of mode i's zero from its pole, relative to its frequency squared.

    :math:`|\alpha_i| / (\lambda_{ref} |\sum_j \alpha_j / (\lambda_j - \lambda_i)|)` over the
    modes ``others``, with residue ``a_i``; :math:`\lambda_{ref} = \lambda_i`, or the
    smallest nonzero one of ``others`` for a rigid-body mode. inf when the sum
    vanishes (the zero is not near the pole).
    """
    lam_i = float(om[i]) ** 2
    lam = om[others] ** 2
    a = al[others]
    d = lam - lam_i
    pos = lam > 0
    ref = lam_i if lam_i > 0 else (float(np.min(lam[pos])) if np.any(pos) else 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        g = abs(float(np.sum(np.where(d != 0, a / np.where(d != 0, d, 1.0), 0.0))))
    den = ref * g
    if not (den > 0.0 and math.isfinite(den)):
        return math.inf
    out = abs(a_i) / den
    return out if math.isfinite(out) else math.inf


def _pair_delta_of(om: list, al: list, i: int, others: list[int], a_i: float) -> float:
    """:func:`_pair_delta` (its twin, tested) of Python floats ``om``, ``al`` (lists): the same IEEE operations in
    numpy's order (its sum of fewer than 8 terms runs left to right from 0; ``|x|`` drops the sign of a zero sum);
    8 others or more go through the twin (numpy sums them pairwise)."""
    if len(others) >= 8:
        return _pair_delta(np.array(om), np.array(al), i, others, a_i)
    lam_i = float(om[i]) ** 2
    lam = [om[j] * om[j] for j in others]  # an array's ** 2 is x * x
    pos = [x for x in lam if x > 0]
    ref = lam_i if lam_i > 0 else (min(pos) if pos else 0.0)
    g = 0.0
    for j, x in zip(others, lam):
        d = x - lam_i
        g += al[j] / d if d != 0 else 0.0
    den = ref * abs(g)
    if not (den > 0.0 and math.isfinite(den)):
        return math.inf
    out = abs(a_i) / den
    return out if math.isfinite(out) else math.inf


def _resolvable(om: np.ndarray, al: np.ndarray, keep: list[int]) -> list[int]:
    """``keep`` without the modes whose zero coincides with their pole in double precision (:data:`PAIR_RTOL`).

    Dropping one mode moves the others' zeros a little, so the test repeats
    on what is left until nothing more drops.
    """
    keep = list(keep)
    omf, alf = om.tolist(), al.tolist()  # Python floats: _pair_delta_of
    while len(keep) > 1:
        # a rigid-body mode never: a zero near S = 0 is not "equal" to 0 in relative terms (the origin
        # test decides a zero at 0 exactly)
        drop = [
            i
            for i in keep
            if omf[i] > 0.0 and _pair_delta_of(omf, alf, i, [j for j in keep if j != i], alf[i]) <= PAIR_RTOL
        ]
        if not drop:
            break
        keep = [i for i in keep if i not in drop]
    return keep


def S_root_errors(omegas, residues, residue_errors, S_roots) -> np.ndarray:
    r"""First-order bounds (same units as S) on the error of each root of N(S) from rounding in the modes.

    A root :math:`S^*` of :math:`G(S) = \sum_i \alpha_i / (S + \lambda_i)`
    moves by :math:`\delta S = -\sum_i \delta G_i / G'(S^*)` when the data
    move; with :math:`|\delta\alpha_i| \le e_i` (``residue_errors``) and
    :math:`|\delta\lambda_i| \le 4 n \epsilon \lambda_i`,

    .. math::

        |\delta S| \le \frac{\sum_i e_i / |S^* + \lambda_i|
                       + |\alpha_i|\,|\delta\lambda_i| / |S^* + \lambda_i|^2}
                      {|\sum_i \alpha_i / (S^* + \lambda_i)^2|}.

    A root at the origin (0 exactly, decided by the origin test) gets 0. Works along the last
    axis: ``(..., n)`` modes and ``(..., d)`` roots of many models at once.
    """
    lam = np.asarray(omegas, dtype=float) ** 2
    al = np.asarray(residues, dtype=float)
    er = np.asarray(residue_errors, dtype=float)
    S = _roots_array(S_roots)
    return _carried(lam, al, S, [_modes_perturbation(lam, er)])[0]


def _rounding_of_residues(omegas: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """A bound on the rounding in each residue: ``2 n eps scale_i / gap_i`` (see :meth:`ModalModel.from_modes`).

    A mode shape computed in double precision is off by about eps over the
    relative gap to its nearest mode (eigenvectors of close eigenvalues mix;
    the Jacobi SVD of :func:`modes_of` keeps that bound at any spread, eigh
    within a factor of its spread, at most :data:`EIGH_MAX_SPREAD`), so its
    residue by twice that fraction of its scale (both factors); n counts the
    terms of the dot products. Two rigid-body modes (omega = 0 by structure,
    exact shapes) are at relative gap 1. Works along the last axis: ``(..., n)``
    arrays of many models at once.
    """
    omegas = np.asarray(omegas, dtype=float)
    scales = np.asarray(scales, dtype=float)
    n = omegas.shape[-1]
    if n < 2:
        return 2.0 * n * np.finfo(float).eps * scales
    lam = omegas**2
    diff = np.abs(lam[..., :, None] - lam[..., None, :])
    tot = lam[..., :, None] + lam[..., None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(tot > 0, diff / np.where(tot > 0, tot, 1.0), 1.0)
    rel[..., np.arange(n), np.arange(n)] = np.inf
    gap = np.minimum(np.min(rel, axis=-1), 1.0)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        err = 2.0 * n * np.finfo(float).eps * scales / gap
    return np.where(np.isfinite(err), err, np.finfo(float).max)


def rounding_of_modes(omegas, x, y, row_c, row_b, *, small: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(residue_scales, residue_errors)`` of modes with sensor and actuator factors ``x``, ``y``.

    The one home of the rule :meth:`ModalModel.from_modes` states:
    ``scale_i = max(X |y_i|, Y |x_i|)`` with ``X = row_c`` (the sum of
    ``|c_j|`` times the norm of row j of the mode shapes) and ``Y = row_b``,
    and the rounding bound of :func:`_rounding_of_residues`. Works along the
    last axis, with ``row_c``, ``row_b`` of shape ``(...)`` or ``(..., 1)``. ``small``: one model's
    bounds in Python floats where it has few modes (:func:`_rounding_of_few`; the same bits).
    """
    X = np.asarray(row_c, dtype=float)
    Y = np.asarray(row_b, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        scales = np.maximum(X * np.abs(y), Y * np.abs(x))
    if small:
        few = _rounding_of_few(omegas, scales)
        if few is not None:
            return scales, few
    return scales, _rounding_of_residues(omegas, scales)


def _rounding_of_few(omegas, scales) -> np.ndarray | None:
    """:func:`_rounding_of_residues` of one model of 2 to 8 modes in Python floats, or None (another shape, or
    frequencies whose squares overflow): the same IEEE operations one by one (x * x, |a - b| / (a + b), min, the
    bound's products in numpy's order), so the same bits (tests/test_modal_fast.py); numpy's calls on 3-element
    arrays cost more than the arithmetic."""
    om, sc = np.asarray(omegas, dtype=float), np.asarray(scales, dtype=float)
    n = om.shape[-1]
    if om.ndim != 1 or sc.shape != om.shape or not 2 <= n <= 8:
        return None
    lam = [w * w for w in om.tolist()]
    if not all(math.isfinite(v) for v in lam):
        return None
    k = 2.0 * n * float(np.finfo(float).eps)
    big = float(np.finfo(float).max)
    out = []
    for i, s in enumerate(sc.tolist()):
        gap = 1.0
        for j in range(n):
            if j != i:
                tot = lam[i] + lam[j]
                gap = min(gap, abs(lam[i] - lam[j]) / tot if tot > 0 else 1.0)
        e = k * s / gap if gap != 0.0 else math.inf
        out.append(e if math.isfinite(e) else big)
    return np.array(out, dtype=float)


#: A Markov parameter h_k is nonzero when it exceeds this multiple of its rounding
#: bound ``(k + 2) n eps |c| (|M^-1| |K|)^k |M^-1| |b|`` (:func:`structural_relative_degree`):
#: every product in it carries at most (k + 2) n roundings of eps each.
MARKOV_MULTIPLE = 8.0

#: :meth:`ModalModel.minimal` keeps a mode whose residue is within rounding of zero
#: when its term :math:`|\alpha_i| \omega_i^{2r}` is more than this fraction of the
#: matrices' first nonzero Markov parameter :math:`|h_r|`: a mode that cancels carries
#: none of it, and the rounding of the others' terms is far below this share.
MARKOV_SHARE = 1e-6


def _rounding_zeroed(v: np.ndarray) -> np.ndarray:
    """``v`` with its entries of at most eps of its largest set to 0 (along the last axis: a row per model).

    Such entries are rounding of the inputs (a linearised sensor's -2e-17 beside
    weights of 1), not structure: :func:`structural_relative_degree` and
    :func:`rigid_residue_zero` take them as zero, as the coefficient tests do.
    """
    v = np.asarray(v, dtype=float)
    with np.errstate(all="ignore"):
        return np.where(np.abs(v) <= np.finfo(float).eps * np.max(np.abs(v), axis=-1, keepdims=True, initial=0.0), 0.0, v)


@functools.lru_cache(maxsize=4)  # keys are K's bytes: a few models' worth
def _free_groups(K_bytes: bytes, n: int) -> tuple[list[int], ...] | None:
    """The groups of DoFs without a spring to ground of the spring network K (given as its bytes), or None."""
    return _free_of(n, spring_network(np.frombuffer(K_bytes, dtype=float).reshape(n, n)))


def _free_of(n: int, net) -> tuple[list[int], ...] | None:
    """The groups of DoFs without a spring to ground of a spring network ``net`` on n DoFs, or None (no network)."""
    if net is None:
        return None
    edges, grounds = net
    return tuple(g for g in _components(n, edges) if not any(i in g for i, _ in grounds))


def rigid_residue_zero(M, K, b, c) -> bool | None:
    r"""Whether the rigid-body modes' residue is exactly 0 by structure, from the matrices.

    Where K is a spring network (:func:`spring_network`), the rigid-body modes
    span the indicators :math:`\mathbf 1_g` of its groups without a spring to
    ground (exactly, whatever the ratios: :func:`modes_of`), so their residue is
    exactly 0 when :math:`c^T \mathbf 1_g = 0` for every such group, or
    :math:`b^T \mathbf 1_g = 0` for every one, or (M diagonal: the groups'
    modes are M-orthogonal) one of the two in each group. The sums are exact
    (``math.fsum`` is correctly rounded, so it is 0 only for an exact 0), after
    the weights' entries within eps of their largest are taken as zero
    (:func:`_rounding_zeroed`). Weights of 0.1, 0.2 and -0.3 do not sum to 0 in
    binary: their exact residue is about 1e-17 of the others', and a zero pair
    lies that close to S = 0.

    Returns
    -------
    bool or None
        True: exactly 0 (b or c is orthogonal to the rigid-body modes); False:
        not provably 0; None: no rigid-body mode, or K is not a spring network
        (its rigid-body modes are not known by structure).
    """
    M = np.asarray(M, dtype=float)
    K = np.ascontiguousarray(K, dtype=float)
    free = _free_groups(K.tobytes(), K.shape[0])  # once per K (a placement scan asks for every pair)
    if not free:
        return None
    b = _rounding_zeroed(np.asarray(b, dtype=float).ravel())
    c = _rounding_zeroed(np.asarray(c, dtype=float).ravel())
    return _rigid_zero(free, b.tolist(), c.tolist(), lambda: not np.any(M - np.diag(np.diag(M))))


def _rigid_zero(free, b: list, c: list, diagonal) -> bool:
    """:func:`rigid_residue_zero`'s test on its (nonempty) free groups, weights ``b``, ``c`` already
    rounding-zeroed (lists of floats), ``diagonal()`` whether M is diagonal (asked only when needed)."""
    zb = [math.fsum([b[i] for i in g]) == 0.0 for g in free]
    zc = [math.fsum([c[i] for i in g]) == 0.0 for g in free]
    if all(zb) or all(zc):
        return True
    return bool(diagonal() and all(x or y for x, y in zip(zb, zc)))


def _markov_bound(k, n: int, size):
    """The rounding bound of the Markov parameter h_k of n DoFs whose product of absolute values is ``size`` (:data:`MARKOV_MULTIPLE`)."""
    return MARKOV_MULTIPLE * (k + 2) * n * np.finfo(float).eps * size


def first_markov_decided(masses, b, c, *, margin: float = 1.0) -> np.ndarray:
    r"""Where :func:`structural_relative_degree` finds r = 0 with ``margin`` to spare, for many diagonal-M models at once.

    :math:`h_0 = c^T M^{-1} b = \sum_i c_i b_i / m_i` against ``margin`` times
    its rounding bound, the weights' entries within eps of their largest taken
    as zero, as there: rows where this holds have r = 0 in the slow way too
    (the two differ by a few ulp of the bound at most).

    Parameters
    ----------
    masses : (n, d) array, kg (the diagonal of M per row)
    b, c : (n, d) arrays, actuator and sensor weights
    margin : float

    Returns
    -------
    (n,) bool ndarray
    """
    m = np.asarray(masses, dtype=float)
    with np.errstate(all="ignore"):
        b, c = _rounding_zeroed(b), _rounding_zeroed(c)
        v = b / m
        h = np.sum(c * v, axis=-1)
        size = np.sum(np.abs(c) * np.abs(v), axis=-1)
        return np.abs(h) > margin * _markov_bound(0, m.shape[-1], size)


def structural_relative_degree(M, K, b, c) -> tuple[int | None, float | None, str | None]:
    r"""The relative degree r of :math:`c^T (K + S M)^{-1} b` in S, from the matrices: ``(r, h_r, None)`` or ``(None, None, reason)``.

    The expansion at infinity is :math:`\sum_k (-1)^k h_k S^{-(k+1)}` with the
    Markov parameters :math:`h_k = c^T (M^{-1}K)^k M^{-1} b`; r is the first k
    with :math:`h_k \ne 0` and N(S) has degree n - 1 - r (the degree of the
    minimal form's N is its number of modes minus 1 minus r: r is a property
    of G). Each :math:`h_k` is judged against its own rounding bound
    (:data:`MARKOV_MULTIPLE`): above it, nonzero; the product of absolute
    values exactly 0 (structurally zero: no path of springs from the actuator
    to the sensor in k steps), zero; else double precision cannot decide and
    the reason says so. For point weights on a connected spring network r is
    the graph distance between the two DoFs (the shortest paths' products
    share one sign), which this finds. The iterates are rescaled at each step
    so that nothing overflows. An entry of b or c at most eps of its vector's
    largest, or an off-diagonal K_ij at most eps sqrt(K_ii K_jj), is taken as
    zero: it is rounding of the inputs (a linearised sensor), not a path.

    :math:`h_r` (units of the residues times (rad/s)^(2r)) is
    :math:`\sum_i \alpha_i \omega_i^{2r}` of the modal form: :meth:`ModalModel.minimal`
    keeps a mode that carries a share of it, whatever its residue's rounding test says.

    Returns ``(None, None, None)`` when every :math:`h_k`, k < n, is zero (G is
    identically zero) or M cannot be inverted.
    """
    M = np.asarray(M, dtype=float)
    K = np.asarray(K, dtype=float)
    b = np.asarray(b, dtype=float).ravel()
    c = np.asarray(c, dtype=float).ravel()
    with np.errstate(all="ignore"):
        b, c = _rounding_zeroed(b), _rounding_zeroed(c)
        diagonal = bool(np.count_nonzero(M - np.diag(np.diag(M))) == 0 and np.all(np.diag(M) > 0))
    return _relative_degree(M, K, b, c, diagonal)


def _without_rounding_couplings(K: np.ndarray, *, small: bool = False) -> np.ndarray:
    """K with its off-diagonal entries of at most eps sqrt(|K_ii K_jj|) set to 0 (:func:`structural_relative_degree`).

    ``small``: entry by entry in Python floats (the same IEEE operations, so the same bits: tested), which
    costs less than numpy's calls on a 3 x 3 K.
    """
    eps = float(np.finfo(float).eps)
    n = K.shape[0]
    if small and K.shape == (n, n):
        rows = K.tolist()
        d = [math.sqrt(abs(rows[i][i])) for i in range(n)]
        return np.array([[0.0 if i != j and abs(x) <= eps * (d[i] * d[j]) else x for j, x in enumerate(row)]
                         for i, row in enumerate(rows)], dtype=float).reshape(K.shape)
    with np.errstate(all="ignore"):
        dd = np.sqrt(np.abs(np.diag(K)))
        return np.where((np.abs(K) <= eps * np.outer(dd, dd)) & ~np.eye(n, dtype=bool), 0.0, K)


def _relative_degree(M: np.ndarray, K: np.ndarray, b: np.ndarray, c: np.ndarray,
                     diagonal: bool) -> tuple[int | None, float | None, str | None]:
    """:func:`structural_relative_degree` of weights ``b``, ``c`` already rounding-zeroed, ``diagonal``:
    whether M is diagonal with positive masses (what :meth:`ModalModel.from_matrices` knows already)."""
    n = b.size
    with np.errstate(all="ignore"):
        K = _without_rounding_couplings(K, small=n <= 8)
        if diagonal:
            Minv = np.diag(1.0 / np.diag(M))
        else:
            try:
                Minv = np.linalg.inv(M)
            except np.linalg.LinAlgError:
                return None, None, None
        A, absA = Minv @ K, np.abs(Minv) @ np.abs(K)
        v, w = Minv @ b, np.abs(Minv) @ np.abs(b)
        top_all = 1.0  # the product of the rescalings: h_k = (c @ v) * top_all
        abs_c = np.abs(c)
        for k in range(n):
            h, size = float(c @ v), float(abs_c @ w)
            if not (math.isfinite(h) and math.isfinite(size)):
                return None, None, None
            if size == 0.0:
                pass  # structurally zero
            elif abs(h) > _markov_bound(k, n, size):
                return k, h * top_all, None
            else:
                return None, None, (
                    f"double precision cannot decide N(S)'s degree: the Markov parameter h_{k} = {h:.3g} "
                    f"is within rounding ({_markov_bound(k, n, size):.2g}) of zero, so whether "
                    "N(S) has a zero pair at large |S| is open; rescale the masses, springs or weights, "
                    "or use a point actuator and sensor"
                )
            top = float(w.max()) if w.size else 0.0
            if top == 0.0 or not math.isfinite(top):
                return None, None, None
            v, w = (A @ v) / top, (absA @ w) / top
            top_all *= top
    return None, None, None


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` (a fresh array of this module's own) made read-only in place."""
    a.flags.writeable = False
    return a


def _checked_matrices(M, K, b, c) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(M, K, b, c)`` of :meth:`ModalModel.from_matrices` as float arrays, or its ModelError (shapes, non-finite entries)."""
    M = np.asarray(M, dtype=float)
    K = np.asarray(K, dtype=float)
    b = np.asarray(b, dtype=float).ravel()
    c = np.asarray(c, dtype=float).ravel()
    n = M.shape[0] if M.ndim == 2 else -1
    if M.shape != (n, n) or K.shape != (n, n) or b.shape != (n,) or c.shape != (n,):
        raise ModelError(
            f"matrices must be M (n,n), K (n,n), b (n,), c (n,); got {M.shape}, {K.shape}, {b.shape}, {c.shape}"
        )
    for name, arr in (("mass matrix M", M), ("stiffness matrix K", K), ("actuator weights b", b), ("sensor weights c", c)):
        if not np.isfinite(arr).all():
            raise ModelError(f"the {name} has NaN or infinite entries: every mass, spring and weight must be finite")
    return M, K, b, c


def _zeroed_weights(v: np.ndarray) -> np.ndarray:
    """:func:`_rounding_zeroed` of one finite 1-D weight vector in Python floats (the same bits: one product, comparisons)."""
    vl = v.tolist()
    top = float(np.finfo(float).eps) * max([0.0, *map(abs, vl)])
    return np.array([0.0 if abs(x) <= top else x for x in vl], dtype=float)


def _residues_of_modes(omegas: np.ndarray, phi, b, c, *, small: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(residues, residue_scales, residue_errors)`` of :meth:`ModalModel.from_modes`, or its ModelError (overflow);
    ``small``: the rounding bounds of a few modes in Python floats (:func:`_rounding_of_few`, the same bits)."""
    phi = np.asarray(phi, dtype=float)
    b = np.asarray(b, dtype=float).ravel()
    c = np.asarray(c, dtype=float).ravel()
    with np.errstate(over="ignore", invalid="ignore"):
        x, y = c @ phi, b @ phi
        residues = x * y
        rows = np.sqrt(np.add.reduce(phi * phi, axis=1))  # sqrt(diag(M^-1)): np.linalg.norm(phi, axis=1)'s own steps
        scales, errors = rounding_of_modes(omegas, x, y, float(np.abs(c) @ rows), float(np.abs(b) @ rows), small=small)
    if not (np.isfinite(residues).all() and np.isfinite(scales).all()):
        raise ModelError(_OVERFLOW.replace("N(S) overflows", "the residues overflow"))
    return residues, scales, errors


#: The memos a :class:`ModalModel` keeps of its own pure functions (never pickled).
_MEMOS = ("_minimal_memo", "_reduce_memo", "_S_roots_memo")
#: :meth:`ModalModel.minimal`'s memo for a model that is its own minimal form: the model itself would be
#: a reference cycle, which only the cyclic collector frees (one per validated model).
_ITSELF = object()


@dataclass(frozen=True)
class ModalModel:
    r"""Frequencies and residues of :math:`G(s) = \sum_i \alpha_i / (s^2 + \omega_i^2)`.

    Attributes
    ----------
    omegas : (n_modes,) ndarray, rad/s, ascending, >= 0
        Natural frequencies; 0 for a rigid-body mode.
    residues : (n_modes,) ndarray
        Modal residues :math:`\alpha_i = (c^T\phi_i)(b^T\phi_i)` with
        mass-normalised mode shapes; units of displacement per force times
        rad^2/s^2 (m/(N s^2) for a translation chain, i.e. 1/kg).

    residue_scales : (n_modes,) ndarray or None
        Each residue's own rounding scale, same units (:meth:`from_modes`):
        rounding in the eigen-solve puts a few ulp of it into :math:`\alpha_i`,
        whatever the other modes' residues. :meth:`minimal` cancels a mode
        whose residue is at most :data:`RESIDUE_RTOL` of its own scale (the
        mode is unobservable or uncontrollable to that fraction of what
        rounding can resolve). None (an identified or hand-made model): of the
        largest residue instead.
    residue_errors : (n_modes,) ndarray or None
        A bound on the rounding in each residue, same units: ``2 n eps`` times
        the scale over the mode's relative gap to its nearest neighbour (the
        shapes of close modes mix). Where it reaches the cancellation threshold
        and the residue lies within it of that threshold, double precision
        cannot decide whether the mode cancels: :meth:`minimal` raises
        :class:`~physzeros.errors.ModelError`. None: not checked.
    structural_roots : (d,) complex ndarray or None
        The roots of N(S) of the minimal form as the model's structure decides
        them (:meth:`with_structure`: a tree of springs driven and sensed at
        single DoFs, whose zeros are frequencies of clamped sub-networks);
        :meth:`S_roots` returns them, and they are never undecided
        (:meth:`undecided`). None: the roots come from the modes and residues.
    structural_keep : (n_modes,) bool ndarray or None
        Which modes stay in G as the structure decides it (a pole cancels when
        it is a root of the full numerator), where that differs from the
        rounding rules of :meth:`minimal` (a mode observable to 1e-12 of its
        scale through a 1e12 N/m spring is real); :meth:`minimal` keeps these.
    relative_degree : int or None
        The relative degree r of G in S as the physical matrices decide it
        (:func:`structural_relative_degree`, :meth:`from_matrices`): the
        minimal form's N(S) has degree n_modes - 1 - r, and :meth:`S_roots`
        keeps that many roots instead of testing the leading coefficient
        against rounding (a leading coefficient below its rounding test that
        is real stays). None: the leading coefficients are tested.
    leading_markov : float or None
        The first nonzero Markov parameter :math:`h_r = \sum_i \alpha_i
        \omega_i^{2r}` from the matrices (units of the residues times
        (rad/s)^(2r)): :meth:`minimal` keeps a mode whose residue is within
        rounding of zero but that carries more than :data:`MARKOV_SHARE` of it.
    degree_undecided : str or None
        Why double precision cannot decide N(S)'s degree from the matrices (a
        Markov parameter within its rounding bound of zero); :meth:`undecided`
        reports it. None: decided, or not known.
    rigid_residue_zero : bool or None
        Whether the rigid-body modes' residue is exactly 0 by the matrices'
        structure (:func:`rigid_residue_zero`): False (not provably 0) makes a
        model whose rigid-body mode :meth:`minimal` drops as zero to rounding
        undecided (:meth:`undecided`: the exact residue may be 1e-21, with a
        zero pair that near S = 0). None: not known (no matrices, or K not a
        spring network).

    Construction sorts the modes by frequency and makes the arrays read-only.
    Models from :meth:`from_matrices` and :meth:`from_modes` carry both
    optional fields; ``ModalModel(omegas, residues)`` carries neither.
    """

    omegas: np.ndarray
    residues: np.ndarray
    residue_scales: np.ndarray | None = None
    residue_errors: np.ndarray | None = None
    structural_roots: np.ndarray | None = None
    structural_keep: np.ndarray | None = None
    relative_degree: int | None = None
    leading_markov: float | None = None
    degree_undecided: str | None = None
    rigid_residue_zero: bool | None = None

    def __post_init__(self):
        om = np.atleast_1d(np.asarray(self.omegas, dtype=float))
        al = np.atleast_1d(np.asarray(self.residues, dtype=float))
        if om.ndim != 1 or al.shape != om.shape:
            raise InputError(
                f"omegas and residues must be 1-D of one length, got shapes {om.shape} and {al.shape}"
            )
        if not (np.isfinite(om).all() and np.isfinite(al).all()):
            raise InputError("omegas and residues must be finite: got NaN or infinity")
        if (om < 0).any():
            raise InputError(f"omegas must be >= 0 rad/s, got {om[om < 0][0]!r}")
        order = np.argsort(om, kind="stable")
        object.__setattr__(self, "omegas", _frozen(om[order]))  # fancy indexing copies: no second copy
        object.__setattr__(self, "residues", _frozen(al[order]))
        for field in ("residue_scales", "residue_errors"):
            v = getattr(self, field)
            if v is None:
                continue
            v = np.atleast_1d(np.asarray(v, dtype=float))
            if v.shape != om.shape or not np.isfinite(v).all() or (v < 0).any():
                raise InputError(f"{field} must be finite, >= 0 and one per mode ({om.size}), got {v!r}")
            object.__setattr__(self, field, _frozen(v[order]))
        if self.structural_roots is not None:
            r = np.atleast_1d(np.asarray(self.structural_roots, dtype=complex))
            if r.ndim != 1 or not np.all(np.isfinite(r)):
                raise InputError(f"structural_roots must be a finite 1-D array, got {r!r}")
            object.__setattr__(self, "structural_roots", _readonly(r, dtype=complex))
        if self.structural_keep is not None:
            kp = np.atleast_1d(np.asarray(self.structural_keep, dtype=bool))
            if kp.shape != om.shape:
                raise InputError(f"structural_keep must have one entry per mode ({om.size}), got {kp!r}")
            object.__setattr__(self, "structural_keep", _readonly(kp[order], dtype=bool))
        if self.leading_markov is not None and not math.isfinite(float(self.leading_markov)):
            raise InputError(f"leading_markov must be finite, got {self.leading_markov!r}")
        if self.relative_degree is not None and not (0 <= int(self.relative_degree) < max(om.size, 1)):
            raise InputError(f"relative_degree must be in 0..{max(om.size - 1, 0)}, got {self.relative_degree!r}")

    @classmethod
    def _trusted(cls, omegas: np.ndarray, residues: np.ndarray, residue_scales: np.ndarray | None = None,
                 residue_errors: np.ndarray | None = None, **extra) -> "ModalModel":
        """``cls(omegas, residues, residue_scales, residue_errors, **extra)`` for the float arrays this module's
        constructors compute: the same model (its fields the same bits), its checks in Python floats.

        Where the arrays are 1-D float64 of one length, finite, the frequencies >= 0 and already ascending
        (the stable sort is then the identity), the scales and errors >= 0, and neither structural field is
        given, each array is stored as the read-only copy :meth:`__post_init__` stores; anything else (what
        it would reorder, convert or refuse) goes through ``cls(...)`` itself, with its errors.
        """
        arrays = [a for a in (omegas, residues, residue_scales, residue_errors) if a is not None]
        lm, rd = extra.get("leading_markov"), extra.get("relative_degree")
        ok = (set(extra) <= set(_FIELDS[4:])
              and all(type(a) is np.ndarray and a.dtype == np.float64 and a.ndim == 1 and a.shape == omegas.shape
                      for a in arrays)
              and extra.get("structural_roots") is None and extra.get("structural_keep") is None
              and (lm is None or (type(lm) is float and math.isfinite(lm)))
              and (rd is None or (type(rd) is int and 0 <= rd < max(omegas.size, 1))))
        if ok:
            om = omegas.tolist()
            ok = (all(x >= 0.0 for x in om) and all(a <= b for a, b in zip(om, om[1:]))
                  and all(math.isfinite(x) for a in arrays for x in a.tolist())
                  and all(x >= 0.0 for a in arrays[2:] for x in a.tolist()))
        if not ok:
            return cls(omegas, residues, residue_scales, residue_errors, **extra)
        model = object.__new__(cls)
        values = {"omegas": omegas, "residues": residues, "residue_scales": residue_scales,
                  "residue_errors": residue_errors, **extra}
        for name in _FIELDS:
            v = values.get(name)
            object.__setattr__(model, name, _frozen(v.copy()) if isinstance(v, np.ndarray) else v)
        return model

    # ------------------------------------------------------------ construction
    @classmethod
    def from_matrices(cls, M, K, b, c, *, rigid_rtol: float = RIGID_RTOL) -> "ModalModel":
        r"""Modal model of :math:`M q'' + K q = b u,\ y = c^T q`.

        Solves :math:`K\phi = \omega^2 M\phi` with mass-normalised mode shapes
        (:func:`modes_of`: rigid-body modes decided structurally when K is a
        spring network, frequencies accurate to stiffness or mass ratios of
        1e12 and more).

        Parameters
        ----------
        M : (n, n) array, symmetric positive definite (kg)
        K : (n, n) array, symmetric positive semi-definite (N/m)
        b, c : (n,) arrays, actuator and sensor weights
        rigid_rtol : float
            For a K that is not a spring network only: eigenvalues at most this
            fraction of the largest are rigid-body modes (:data:`RIGID_RTOL`).

        Raises
        ------
        ModelError
            M not positive definite, K not positive semi-definite, bad shapes,
            non-finite numbers, or residues that overflow double precision.
        """
        M, K, b, c = _checked_matrices(M, K, b, c)
        # K's spring network once (modes_of, the tree and the rigid-body groups each asked for it), the
        # checks on 3 x 3 arrays in Python floats and one construction: the twin's bits (_from_matrices_twin)
        net = _finite_network(K)
        omegas, phi = _modes_of(M, K, rigid_rtol, net, finite=True)
        rows = M.tolist()
        n = len(rows)
        off_zero = all(rows[i][j] == 0.0 for i in range(n) for j in range(n) if i != j)
        diagonal = off_zero and all(rows[i][i] > 0 for i in range(n))
        tree = _tree_of(np.diag(M).copy(), net) if diagonal else None
        residues, scales, errors = _residues_of_modes(omegas, phi, b, c, small=True)
        bz, cz = _zeroed_weights(b), _zeroed_weights(c)
        r, h, why = _relative_degree(M, K, bz, cz, diagonal)
        free = _free_of(n, net)
        rigid = _rigid_zero(free, bz.tolist(), cz.tolist(), lambda: off_zero) if free else None
        model = cls._trusted(omegas, residues, scales, errors, relative_degree=r, leading_markov=h,
                             degree_undecided=why, rigid_residue_zero=rigid)
        return model.with_tree_residues(tree, b, c).with_structure(tree, b, c)

    @classmethod
    def from_matrices_many(cls, M, K, b, c, *, rigid_rtol: float = RIGID_RTOL) -> list["ModalModel"]:
        """``[ModalModel.from_matrices(M[i], K[i], b[i], c[i]) for i in range(k)]`` for stacks of one size: the same
        models, bit for bit (every field, and the answers of :meth:`minimal`, :meth:`S_roots` and :meth:`undecided`).

        The models that stacked tests clear (finite, a diagonal M, a spring network K without weak or unresolved
        couplings, frequencies within eigh's spread, N(S)'s degree decided by the matrices, no overflow) are built
        together: one LAPACK solve each, the rest a few numpy calls on the stack (each matrix of a stacked
        ``matmul`` is multiplied as alone: tests/test_modal_many.py holds the bits). Every other model is
        :meth:`from_matrices` itself, so every refusal keeps its words; the first raises, as the loop would.

        Parameters
        ----------
        M, K : (k, n, n) arrays (kg, N/m)
        b, c : (k, n) arrays, actuator and sensor weights
        rigid_rtol : float
            As in :meth:`from_matrices`.
        """
        M, K = np.asarray(M, dtype=float), np.asarray(K, dtype=float)
        b, c = np.asarray(b, dtype=float), np.asarray(c, dtype=float)
        return [cls.from_matrices(M[i], K[i], b[i], c[i], rigid_rtol=rigid_rtol) if m is None else m
                for i, m in enumerate(cls._stacked(M, K, b, c, rigid_rtol=rigid_rtol))]

    @classmethod
    def _stacked(cls, M, K, b, c, *, rigid_rtol: float = RIGID_RTOL) -> list:
        """The models :meth:`from_matrices_many` builds together, None where :meth:`from_matrices` itself must
        answer (its refusal, in the caller's turn: :func:`~physzeros.physics.analysis.analyze_many`)."""
        M, K = np.asarray(M, dtype=float), np.asarray(K, dtype=float)
        b, c = np.asarray(b, dtype=float), np.asarray(c, dtype=float)
        if M.ndim != 3 or not M.shape[0]:
            return [None] * len(M)
        return _stacked_models(cls, M, K, b, c, rigid_rtol)

    @classmethod
    def _from_matrices_twin(cls, M, K, b, c, *, rigid_rtol: float = RIGID_RTOL) -> "ModalModel":
        """:meth:`from_matrices` the slow way, each step from the public functions (its tested twin)."""
        M, K, b, c = _checked_matrices(M, K, b, c)
        omegas, phi = modes_of(M, K, rigid_rtol=rigid_rtol)
        tree = spring_tree(M, K)
        model = cls.from_modes(omegas, phi, b, c).with_matrices(M, K, b, c).with_tree_residues(tree, b, c)
        return model.with_structure(tree, b, c)

    def with_tree_residues(self, tree: SpringTree | None, b, c) -> "ModalModel":
        """This model with the spring tree's residues (:func:`tree_residues`) for the modes rounding leaves at zero.

        A mode whose residue is within :data:`ROUNDING_MULTIPLE` of its rounding
        bound (:attr:`residue_errors`) would cancel as zero to rounding; where the
        tree's products decide its residue nonzero (beyond the same multiple of
        their own bound), that residue and bound replace the eigen-solve's, so the
        mode and its zero stay (a light mass's stiff mode observable to 1e-15 of its
        scale, its zero 1e-8 of its frequency squared from its pole). Every other
        mode keeps its bits. Point weights on both sides are left to
        :meth:`with_structure` (their zeros are exact); so are models without a
        tree or rounding bounds.

        Parameters
        ----------
        tree : SpringTree or None
            :func:`spring_tree` of the model's M and K.
        b, c : (n,) arrays
            The actuator and sensor weights the model was built with.
        """
        b = np.asarray(b, dtype=float).ravel()
        c = np.asarray(c, dtype=float).ravel()
        if tree is None or self.residue_errors is None or (_point(b) is not None and _point(c) is not None):
            return self
        al, er = self.residues, self.residue_errors
        weak = np.abs(al) <= ROUNDING_MULTIPLE * er
        if not weak.any():
            return self
        got = tree_residues(tree, self.omegas, b, c)
        if got is None:
            return self
        ra, re = got
        with np.errstate(invalid="ignore"):
            better = weak & np.isfinite(ra) & np.isfinite(re) & (np.abs(ra) > ROUNDING_MULTIPLE * re)
        if not better.any():
            return self
        return replace(self, residues=np.where(better, ra, al), residue_errors=np.where(better, re, er))

    def with_matrices(self, M, K, b, c) -> "ModalModel":
        """This model with what its matrices decide beyond the modes: N(S)'s degree and the rigid-body residue.

        :attr:`relative_degree`, :attr:`leading_markov` and :attr:`degree_undecided`
        from :func:`structural_relative_degree`, :attr:`rigid_residue_zero` from
        :func:`rigid_residue_zero`: what :meth:`from_matrices` adds to
        :meth:`from_modes`, for a model whose modes were solved elsewhere (a
        sweep's batched chains, a placement scan's one solve). ``M`` (kg),
        ``K`` (N/m), ``b``, ``c`` as in :meth:`from_matrices`.
        """
        r, h, why = structural_relative_degree(M, K, b, c)
        return replace(self, relative_degree=r, leading_markov=h, degree_undecided=why,
                       rigid_residue_zero=rigid_residue_zero(M, K, b, c))

    def with_structure(self, tree: SpringTree | None, b, c) -> "ModalModel":
        r"""This model with :attr:`structural_roots` from a spring tree, where the structure decides them.

        Applies when ``tree`` is given and ``b``, ``c`` each have one nonzero
        entry (a point force on DoF i, a point sensor on DoF j): the roots of
        the full numerator are the frequencies of the sub-networks off the path
        from i to j (:func:`tree_S_roots`), accurate to a few ulp whatever the
        ratios, where N(S)'s leading coefficients from the residues cancel (a
        1e-12 kg mass between i and j). Each pole :meth:`minimal` removes takes
        away the root on it (:data:`STRUCTURE_RTOL`). Where the roots of the
        modes and residues agree with these (:data:`TWIN_RTOL`), their bits
        are kept. Otherwise (no tree, other weights, a removed pole that is no
        root, an undecided cancellation) the model is returned as it is.

        Parameters
        ----------
        tree : SpringTree or None
            :func:`spring_tree` of the model's M and K.
        b, c : (n,) arrays
            The actuator and sensor weights the model was built with.
        """
        b = np.asarray(b, dtype=float).ravel()
        c = np.asarray(c, dtype=float).ravel()
        i, j = _point(b), _point(c)
        if tree is None or i is None or j is None or self.residue_errors is None or b.size != tree.masses.size:
            return self
        full = tree_S_roots(tree, i, j)
        if full is None:
            return self
        # which poles cancel, by structure: a group of m equal frequencies leaves m - 1 roots of the
        # full numerator on it when it stays in G, m when it cancels (its factor is in both N and D)
        roots = full.real.tolist()
        keep = np.ones(self.n_modes, dtype=bool)
        for g in self._groups(OMEGA_RTOL):
            lam = float(self.omegas[g[0]]) ** 2
            on = [k for k, r in enumerate(roots) if abs(r + lam) <= STRUCTURE_RTOL * lam]
            on.sort(key=lambda k: abs(roots[k] + lam))
            if len(on) < len(g) - 1:
                return self  # the two solves disagree on this model: no structural answer
            cancels = len(on) >= len(g)
            # a pole that stays in G but whose residue is 0.0 in double precision (a mode 1e-17 of
            # its scale observable through the stiffest spring) is left out of the minimal form: its
            # zeros are still the structure's, but no residue of it can be reported
            keep[g] = not cancels and math.fsum(float(self.residues[k]) for k in g) != 0.0
            for k in sorted(on[: len(g) if cancels else len(g) - 1], reverse=True):
                roots.pop(k)
        tree_roots = np.array(sorted(roots), dtype=complex)
        try:
            mm = self.minimal()
            same = np.array_equal(np.sort(mm.omegas), np.sort(self.omegas[keep]))
        except ModelError:
            same = False  # rounding could not decide a cancellation; the structure does
        if same:
            try:
                S = S_roots_of(mm.omegas, mm.residues, residue_errors=mm.residue_errors)
            except ModelError:
                S = None
            if S is not None and S.size == tree_roots.size and np.all(S.imag == 0):
                a, t = np.sort(S.real), np.sort(tree_roots.real)
                if np.all(np.abs(a - t) <= TWIN_RTOL * np.abs(t)):
                    return replace(self, structural_roots=S)
            return replace(self, structural_roots=tree_roots)
        return replace(self, structural_roots=tree_roots, structural_keep=keep)

    @classmethod
    def from_modes(cls, omegas, phi, b, c) -> "ModalModel":
        r"""Modal model of mass-normalised modes :math:`(\omega, \Phi)` with actuator ``b`` and sensor ``c``.

        Residues :math:`\alpha_i = x_i y_i`, :math:`x_i = c^T\phi_i`,
        :math:`y_i = b^T\phi_i`. Rounding in the eigen-solve perturbs entry j of
        every mode shape by a few ulp of row j of :math:`\Phi` (whose norm is
        :math:`\sqrt{(M^{-1})_{jj}}`, as :math:`\Phi\Phi^T = M^{-1}`), so
        :math:`x_i` by a few ulp of :math:`X = \sum_j |c_j|\,\|\Phi_{j,:}\|`
        and :math:`y_i` of :math:`Y` (the same with b), whatever the mode. The
        residue's scale is :math:`s_i = \max(X|y_i|, Y|x_i|)`, so that
        :math:`|\alpha_i| \le r s_i` says exactly "the mode is unobservable
        (:math:`|x_i| \le r X`) or uncontrollable (:math:`|y_i| \le r Y`)".
        A light mass's stiff local mode has a huge residue but leaves the
        soft modes' scales alone: collocated on a 1e-10 kg mass, a soft mode's
        residue is 1e-11 of the largest residue but 6e-6 of its own scale.
        The rounding bound (:attr:`residue_errors`) is
        :math:`2 n \epsilon s_i / g_i`, :math:`g_i` the relative gap
        :math:`\min_{j \ne i} |\lambda_i - \lambda_j| / (\lambda_i + \lambda_j)`
        of :math:`\lambda = \omega^2` (at most 1).

        Parameters
        ----------
        omegas : (n,) array, rad/s
        phi : (d, n) array
            Columns are the mode shapes, :math:`\Phi^T M \Phi = I` (as :func:`modes_of` gives them).
        b, c : (d,) arrays, actuator and sensor weights

        Raises
        ------
        ModelError
            Residues or scales that overflow double precision.
        """
        omegas = np.asarray(omegas, dtype=float)
        return cls(omegas, *_residues_of_modes(omegas, phi, b, c))

    # ------------------------------------------------------------- properties
    @property
    def n_modes(self) -> int:
        """Number of modes (terms of the sum)."""
        return int(self.omegas.size)

    @property
    def has_rigid_body_mode(self) -> bool:
        """True when the lowest frequency is exactly 0."""
        return self.n_modes > 0 and self.omegas[0] == 0.0

    def minimal(self, *, residue_rtol: float = RESIDUE_RTOL, omega_rtol: float = OMEGA_RTOL) -> "ModalModel":
        """The minimal form: equal frequencies merged, zero-residue modes removed.

        Modes whose frequencies differ by at most ``omega_rtol * max(omegas)``
        (``omega_rtol`` times the larger of the two for a model with
        :attr:`residue_errors`, whose frequencies are accurate relative to
        their own size) merge into one with the summed residue, scale and
        rounding bound (their first frequency is kept); then modes that cancel out of G are removed:

        - a mode that is unobservable or uncontrollable, ``|alpha_i| <=
          residue_rtol * residue_scales[i]`` (each against its own rounding
          scale) or, for a model without scales, ``|alpha_i| <= residue_rtol *
          max|alpha|``;
        - for a model with scales, also a mode whose zero coincides with its
          pole in double precision (:data:`PAIR_RTOL`).

        See :data:`RESIDUE_RTOL` and :data:`OMEGA_RTOL` for why the defaults are what they are.

        Raises
        ------
        ModelError
            Double precision cannot decide whether a mode cancels: its rounding
            bound (:attr:`residue_errors`) reaches the threshold, its residue
            lies within that bound of it, and either answer changes the zeros.
        """
        default = residue_rtol == RESIDUE_RTOL and omega_rtol == OMEGA_RTOL
        if default and "_minimal_memo" in self.__dict__:
            memo = self.__dict__["_minimal_memo"]
            return self if memo is _ITSELF else memo
        m = self._minimal(residue_rtol, omega_rtol)
        if default:  # a pure function of the frozen fields (read-only arrays): computed once per model
            object.__setattr__(self, "_minimal_memo", _ITSELF if m is self else m)
        return m

    def _minimal(self, residue_rtol: float = RESIDUE_RTOL, omega_rtol: float = OMEGA_RTOL, *,
                 reuse: bool = True) -> "ModalModel":
        """:meth:`minimal`, computed afresh (the twin of its memo, tested bit for bit).

        With ``reuse``, a model that is its own minimal form (nothing merged, nothing
        cancelled, no structural keep, its degree kept) is returned itself: its fields
        are the ones a new model would have. ``reuse=False`` builds the new model (the twin).
        """
        groups, om, al, sc, er, keep = self._reduce(residue_rtol, omega_rtol)
        # the relative degree is G's, so the minimal form's too, unless rounding removed so many modes
        # that it no longer fits (then the coefficient tests decide, as without matrices)
        fits = self.relative_degree is not None and self.relative_degree < max(keep.size, 1)
        if (reuse and len(groups) == self.n_modes and keep.size == self.n_modes and self.structural_keep is None
                and (self.relative_degree is None or fits)):
            return self
        return ModalModel._trusted(
            om[keep], al[keep], None if sc is None else sc[keep], None if er is None else er[keep],
            structural_roots=self.structural_roots,
            structural_keep=None if self.structural_keep is None else np.ones(keep.size, dtype=bool),
            relative_degree=self.relative_degree if fits else None,
            leading_markov=self.leading_markov if fits else None,
            degree_undecided=self.degree_undecided, rigid_residue_zero=self.rigid_residue_zero,
        )

    def __getstate__(self):
        """Pickled without the memos of :meth:`minimal`, :meth:`_reduce` and :meth:`S_roots` (recomputed on first use)."""
        return {k: v for k, v in self.__dict__.items() if k not in _MEMOS}

    def _groups(self, omega_rtol: float) -> list[list[int]]:
        """Indices of the modes whose frequencies merge (:meth:`minimal`), in order."""
        om_all = self.omegas.tolist()
        top = max(om_all) if om_all else 0.0
        groups: list[list[int]] = []
        # equal frequencies: within omega_rtol of the largest, or, for a model with rounding
        # bounds (its frequencies accurate to a few ulp of their own size), of the pair's own
        # size, so a soft mode 1e-10 of the stiffest one stays apart from a rigid-body mode
        own = self.residue_errors is not None
        for i, w in enumerate(om_all):
            if groups and abs(w - om_all[groups[-1][0]]) <= omega_rtol * (w if own else top):
                groups[-1].append(i)
            else:
                groups.append([i])
        return groups

    def _reduce(self, residue_rtol: float, omega_rtol: float):
        """``(groups, omegas, residues, scales, errors, keep)`` of the merged modes, keep the indices :meth:`minimal` keeps
        (at the default tolerances computed once per model, as :meth:`minimal`; callers only read them)."""
        default = residue_rtol == RESIDUE_RTOL and omega_rtol == OMEGA_RTOL
        if default and "_reduce_memo" in self.__dict__:
            return self.__dict__["_reduce_memo"]
        out = self._reduced(residue_rtol, omega_rtol)
        if default:
            object.__setattr__(self, "_reduce_memo", out)
        return out

    def _reduced(self, residue_rtol: float, omega_rtol: float):
        """:meth:`_reduce`, computed afresh."""
        om_all = self.omegas.tolist()
        groups = self._groups(omega_rtol)

        def merged(v):
            if v is None:
                return None
            v = v.tolist()
            return np.array([math.fsum(v[i] for i in g) if len(g) > 1 else v[g[0]] for g in groups], dtype=float)

        om = np.array([om_all[g[0]] for g in groups], dtype=float)
        al, sc, er = merged(self.residues), merged(self.residue_scales), merged(self.residue_errors)
        if er is not None and sc is not None and any(len(g) > 1 for g in groups):
            # the sum over a merged group is the residue of their invariant subspace: its rounding
            # depends on the gaps to the other groups, not on the tiny gap inside it
            er = _rounding_of_residues(om, sc)
        if self.structural_keep is not None:  # decided by structure (with_structure)
            keep = [k for k, g in enumerate(groups) if self.structural_keep[g[0]]]
            return groups, om, al, sc, er, np.array(keep, dtype=int)
        if er is not None:
            thr = ROUNDING_MULTIPLE * er  # zero to rounding
        elif sc is not None:
            thr = residue_rtol * sc
        else:
            thr = np.full(om.size, residue_rtol * (float(np.max(np.abs(al))) if al.size else 0.0))
        keep = [i for i in range(om.size) if abs(al[i]) > thr[i]]
        if sc is not None:
            keep = _resolvable(om, al, keep)
        if self.relative_degree is not None and self.leading_markov:
            # a residue within rounding of zero that carries a share of the matrices' h_r = sum alpha_i
            # omega_i^(2r) is real (a mode 1e-16 observable through a 1e-5 N/m cross spring): keep it
            r, h = int(self.relative_degree), abs(float(self.leading_markov))
            kept = set(keep)
            gone = [i for i in range(om.size) if i not in kept and abs(al[i]) <= thr[i] and al[i] != 0.0]
            if gone:  # the shares only where a mode went (most models keep every mode)
                with np.errstate(over="ignore", invalid="ignore"):
                    share = np.abs(al) * om ** (2.0 * r)
                keep = sorted(keep + [i for i in gone if math.isfinite(float(share[i])) and share[i] > MARKOV_SHARE * h])
        if er is not None and sc is not None:
            kept = set(keep)
            for i in range(om.size):
                if i in kept or abs(float(al[i])) > thr[i] or er[i] <= residue_rtol * sc[i]:
                    continue  # kept, dropped as a pair that coincides, or zero to rounding of a separated mode
                # rounding is beyond residue_rtol of the scale (close modes mix their shapes) and the
                # residue is within it of zero: the mode cancels only if the largest residue rounding
                # allows would still leave its zero on its pole; else double precision cannot decide
                if _pair_delta(om, al, i, keep, abs(float(al[i])) + float(thr[i])) > UNDECIDED_RTOL:
                    raise ModelError(
                        f"double precision cannot decide whether the mode at {om[i]:.6g} rad/s cancels: its "
                        f"residue {al[i]:.3g} is within rounding ({thr[i]:.2g}) of zero and another mode is "
                        "too close in frequency to separate their shapes; change the masses or springs so "
                        "that the modes are apart, or move the actuator or sensor"
                    )
        return groups, om, al, sc, er, np.array(keep, dtype=int)

    def cancelled_omegas(self, *, residue_rtol: float = RESIDUE_RTOL) -> np.ndarray:
        """Frequencies (rad/s) of the modes :meth:`minimal` removes (they cancel out of G), ascending."""
        groups, _, _, _, _, keep = self._reduce(residue_rtol, OMEGA_RTOL)
        kept = set(keep.tolist())
        gone = [i for k, g in enumerate(groups) if k not in kept for i in g]
        return self.omegas[gone].copy()

    # ------------------------------------------------------------------ zeros
    def numerator(self, *, degree_rtol: float | None = None, origin_rtol: float | None = None) -> np.ndarray:
        """Coefficients of N(S) of the minimal form, highest power of S first (:func:`numerator_coefficients`).

        Beyond :data:`POLY_MAX_MODES` modes these coefficients are ill-conditioned
        as a way to the zeros: :meth:`S_roots` takes them from a pencil instead.
        """
        m = self.minimal()
        return numerator_coefficients(
            m.omegas, m.residues, degree_rtol=degree_rtol, origin_rtol=origin_rtol, residue_errors=m.residue_errors,
            degree=m._matrix_degree(degree_rtol, origin_rtol), leading=m._matrix_leading(degree_rtol, origin_rtol),
        )

    def _matrix_leading(self, degree_rtol: float | None, origin_rtol: float | None) -> float | None:
        """N(S)'s leading coefficient (-1)^r h_r from the matrices (:attr:`leading_markov`), or None."""
        if self._matrix_degree(degree_rtol, origin_rtol) is None or self.leading_markov is None:
            return None
        return float(self.leading_markov) * (-1.0) ** int(self.relative_degree or 0)

    def _matrix_degree(self, degree_rtol: float | None, origin_rtol: float | None) -> int | None:
        """N(S)'s degree as :attr:`relative_degree` decides it (this model taken as minimal), or None: the tests decide."""
        if self.relative_degree is None or degree_rtol is not None or origin_rtol is not None:
            return None
        return self.n_modes - 1 - self.relative_degree

    def denominator(self) -> np.ndarray:
        """Coefficients of D(S) of the minimal form, highest power of S first."""
        return np.poly(-self.minimal().omegas ** 2)

    def S_roots(self, *, degree_rtol: float | None = None, origin_rtol: float | None = None) -> np.ndarray:
        """Roots of N(S) of the minimal form (complex; real roots have imag == 0; a root at the origin is 0 exactly).

        ``degree_rtol`` decides a drop of degree, ``origin_rtol`` (None: the
        same) a zero constant term (:func:`numerator_coefficients`).
        """
        if self.structural_roots is not None and degree_rtol is None and origin_rtol is None:
            return self.structural_roots.copy()
        default = degree_rtol is None and origin_rtol is None
        if default and "_S_roots_memo" in self.__dict__:  # the analysis, its undecided test and the comparison ask
            return self.__dict__["_S_roots_memo"].copy()
        S = self._S_roots(degree_rtol, origin_rtol)
        if default:  # a pure function of the frozen fields, as the minimal form (kept read-only; callers get copies)
            object.__setattr__(self, "_S_roots_memo", _readonly(S, dtype=None))
        return S

    def _S_roots(self, degree_rtol: float | None = None, origin_rtol: float | None = None) -> np.ndarray:
        """:meth:`S_roots` from the modes and residues, computed afresh (the twin of its memo)."""
        m = self.minimal()
        return S_roots_of(
            m.omegas, m.residues, degree_rtol=degree_rtol, origin_rtol=origin_rtol, residue_errors=m.residue_errors,
            degree=m._matrix_degree(degree_rtol, origin_rtol), leading=m._matrix_leading(degree_rtol, origin_rtol),
        )

    def undecided(self, S_roots: np.ndarray | None = None, *, minimal: "ModalModel | None" = None) -> str | None:
        """Why double precision leaves a zero's type or existence open (:func:`undecided_roots`), or None.

        Only for a model with rounding bounds (:attr:`residue_errors`) whose
        roots do not come from its structure (:attr:`structural_roots`):
        ``analyze`` refuses such a model with this reason, and
        :func:`~physzeros.algebra.placement.scan_placements` records such a
        placement as undecided. ``S_roots``: :meth:`S_roots`, and ``minimal``:
        :meth:`minimal`, when already computed.
        """
        early = self._undecided_early(minimal)
        if early is not _BY_ROOTS:
            return early
        m = self.minimal() if minimal is None else minimal  # computed there already (a memo)
        S = self.S_roots() if S_roots is None else S_roots
        return undecided_roots(m.omegas, m.residues, m.residue_errors, S)

    def _undecided_early(self, minimal: "ModalModel | None" = None):
        """:meth:`undecided`'s answer before the roots (None, or the reason), or :data:`_BY_ROOTS` where
        :func:`undecided_roots` of the minimal form decides (``minimal``: :meth:`minimal`, when computed
        already; else computed here, where :meth:`undecided` needs it first)."""
        if self.structural_roots is not None or self.residue_errors is None:
            return None
        if self.degree_undecided is not None:
            return self.degree_undecided
        m = self.minimal() if minimal is None else minimal
        if self.rigid_residue_zero is False and self.has_rigid_body_mode and not m.has_rigid_body_mode:
            rigid = self.omegas == 0.0
            a = math.fsum(self.residues[rigid].tolist())
            bound = ROUNDING_MULTIPLE * math.fsum(self.residue_errors[rigid].tolist())
            return (f"double precision cannot decide whether the rigid-body mode cancels: its residue {a:.3g} is "
                    f"within rounding ({bound:.2g}) of zero, but the actuator and sensor weights are not "
                    "orthogonal to it (neither sums to exactly 0 over the free masses), so a zero pair near "
                    "S = 0 is open; make the weights sum to exactly 0 (binary fractions such as 0.5, -0.25) "
                    "or clearly away from it")
        return _BY_ROOTS

    def zeros(self, *, degree_rtol: float | None = None, origin_rtol: float | None = None) -> tuple[Zero, ...]:
        """Transmission zeros of the minimal form, typed (see :func:`classify_roots`); tolerances as :meth:`S_roots`."""
        return classify_roots(self.S_roots(degree_rtol=degree_rtol, origin_rtol=origin_rtol))

    def structure(self, *, degree_rtol: float | None = None, origin_rtol: float | None = None) -> tuple[str, ...]:
        """Sorted tuple of "CMP-CNMP" / "MMP" / "ORIGIN" / "RMP-RNMP", one per pair or quartet."""
        return structure_of_roots(self.S_roots(degree_rtol=degree_rtol, origin_rtol=origin_rtol))

    # ------------------------------------------------------------- evaluation
    def __call__(self, s) -> np.ndarray:
        """G(s) at complex ``s`` (rad/s), any shape."""
        s = np.asarray(s, dtype=complex)
        S = s[..., None] ** 2
        return np.sum(self.residues / (S + self.omegas**2), axis=-1)

    def frequency_response(self, omega) -> np.ndarray:
        r"""The real-valued :math:`G(j\omega) = \sum_i \alpha_i/(\omega_i^2 - \omega^2)`.

        Parameters
        ----------
        omega : array_like, rad/s
            Frequencies away from the poles (inf at a pole).
        """
        w2 = np.asarray(omega, dtype=float)[..., None] ** 2
        with np.errstate(divide="ignore"):
            return np.sum(self.residues / (self.omegas**2 - w2), axis=-1)

    def transfer_function(self):
        """The minimal form as a ``control.TransferFunction`` in s.

        N(S) and D(S) become polynomials in s by S = s**2.
        """
        import control

        def in_s(p):
            out = np.zeros(2 * p.size - 1)
            out[::2] = p
            return out

        num = self.numerator()
        if num.size == 0:
            num = np.zeros(1)
        return control.tf(in_s(num), in_s(self.denominator()))

    def to_dict(self) -> dict:
        """``{"modes": [{"omega", "residue"}, ...], "zeros": [...], "structure": [...]}``."""
        return {
            "modes": [{"omega": float(w), "residue": float(a)} for w, a in zip(self.omegas, self.residues)],
            "zeros": [z.to_dict() for z in self.zeros()],
            "structure": list(self.structure()),
        }


#: :class:`ModalModel`'s fields in order (:meth:`ModalModel._trusted` sets each).
_FIELDS = tuple(f.name for f in fields(ModalModel))


def _unchecked(cls, values: dict, *, as_is: bool = False) -> "ModalModel":
    """A :class:`ModalModel` of ``values`` (its fields by name, absent ones None) whose checks the caller made:
    each array stored as a read-only copy, as :meth:`ModalModel._trusted` stores it; with ``as_is``, the
    arrays are rows of read-only stacks the caller made and nobody else holds (:func:`_stacked_group`),
    stored as they are: the same values and flags (tested)."""
    model = object.__new__(cls)
    for name in _FIELDS:
        v = values.get(name)
        object.__setattr__(model, name, _frozen(v.copy()) if isinstance(v, np.ndarray) and not as_is else v)
    return model


#: Whether :func:`_stacked_group` stores each model's rows of its read-only stacks as they are; False: each
#: row copied (:func:`_unchecked`'s read-only copy), the twin.
ROWS_AS_IS = True


def _stacked_models(cls, M: np.ndarray, K: np.ndarray, b: np.ndarray, c: np.ndarray, rigid_rtol: float) -> list:
    """The stacked part of :meth:`ModalModel.from_matrices_many`: per model its :meth:`~ModalModel.from_matrices`
    model, or None where that method itself must answer (a refusal, or what these stacked tests do not clear).

    Each step is :meth:`~ModalModel.from_matrices`'s own on a stack: the checks of :func:`_checked_matrices`,
    the network of :func:`_finite_network` (the same IEEE operations elementwise, its sums in its order), the
    solve of :func:`_modes_of` (``scipy.linalg.eigh``'s LAPACK call ``dsygvd``, as it makes it), the residues of
    :func:`_residues_of_modes` and the Markov degree of :func:`_relative_degree` by stacked ``matmul`` (each
    matrix multiplied as alone) and the checks of :meth:`ModalModel._trusted`. A model is cleared only where
    every branch it takes is the common one (a diagonal M, a spring network with one free group or none and
    no weak coupling, flexible frequencies within :data:`EIGH_MAX_SPREAD`, the degree decided); the tree's
    steps (:meth:`~ModalModel.with_tree_residues`, :meth:`~ModalModel.with_structure`) are the model's own calls.
    ``rigid_rtol`` decides only for a K that is no spring network, which the one-model path answers.
    """
    k = M.shape[0]
    out: list = [None] * k
    n = M.shape[1] if M.ndim == 3 else 0
    if n < 2 or M.shape != (k, n, n) or K.shape != (k, n, n) or b.shape != (k, n) or c.shape != (k, n):
        return out
    eps = float(np.finfo(float).eps)
    off = ~np.eye(n, dtype=bool)
    iu, ju = np.triu_indices(n, 1)
    with np.errstate(all="ignore"):
        ok = (np.isfinite(M).all(axis=(1, 2)) & np.isfinite(K).all(axis=(1, 2))
              & np.isfinite(b).all(axis=1) & np.isfinite(c).all(axis=1))
        m = np.diagonal(M, axis1=1, axis2=2)
        ok &= ~(M[:, off] != 0.0).any(axis=1) & (m > 0).all(axis=1)  # a diagonal M of positive masses
        # _finite_network: symmetric to atol, no positive coupling, no weak one
        d = np.diagonal(K, axis1=1, axis2=2)
        atol = NETWORK_RTOL * np.maximum(np.max(np.abs(d), axis=1), 1e-300)
        ok &= (d >= 0).all(axis=1) & (np.abs(K - K.transpose(0, 2, 1)) <= atol[:, None, None]).all(axis=(1, 2))
        kij = (0.5 * (K + K.transpose(0, 2, 1)))[:, iu, ju]
        tol = NETWORK_RTOL * np.sqrt(d[:, iu] * d[:, ju])
        edge = kij < -tol
        ok &= ~(kij > tol).any(axis=1) & ~(~edge & (kij < 0.0)).any(axis=1)
    by_edges: dict = {}
    for i in np.flatnonzero(ok).tolist():
        by_edges.setdefault(edge[i].tobytes(), []).append(i)
    for idx in by_edges.values():
        q = np.flatnonzero(edge[idx[0]]).tolist()
        pairs = [(int(iu[p]), int(ju[p])) for p in q]
        ks = -kij[idx][:, q]  # (g, edges): each spring's k, N/m
        with np.errstate(all="ignore"):
            dg = d[idx]
            g = np.empty_like(dg)
            for i in range(n):  # the spring to ground: the diagonal less the springs on the DoF, summed in order
                acc = np.zeros(len(idx))
                for e, (a, bb) in enumerate(pairs):
                    if i in (a, bb):
                        acc = acc + ks[:, e]
                g[:, i] = dg[:, i] - acc
            fine = ~(g < -NETWORK_RTOL * dg).any(axis=1)
            ground = g > NETWORK_RTOL * dg
        by_grounds: dict = {}
        for r_, i in enumerate(idx):
            if fine[r_]:
                by_grounds.setdefault(ground[r_].tobytes(), []).append(r_)
        for rows in by_grounds.values():
            gd = np.flatnonzero(ground[rows[0]]).tolist()
            comps = _components(n, [(a, bb, 0.0) for a, bb in pairs])
            free = [grp for grp in comps if not any(i in grp for i in gd)]
            if len(free) > 1:
                continue  # _check_weak_couplings decides: the one-model path
            nets = [([(a, bb, float(ks[r_, e])) for e, (a, bb) in enumerate(pairs)],
                     [(i, float(g[r_, i])) for i in gd]) for r_ in rows]
            _stacked_group(cls, [idx[r_] for r_ in rows], nets, tuple(free), M, K, b, c, m, out, eps)
    return out


def _stacked_group(cls, idx: list, nets: list, free: tuple, M, K, b, c, m, out: list, eps: float) -> None:
    """:func:`_stacked_models` for models ``idx`` of one spring pattern (their networks ``nets``, free groups
    ``free``): fills ``out[i]`` with each model cleared."""
    from scipy.linalg.lapack import dsygvd

    n = M.shape[1]
    r = len(free)
    g = len(idx)
    lam = np.empty((g, n))
    P = np.empty((g, n, n))  # P[j] = phi_j^T: Phi[j] below is phi_j in its own (Fortran) layout, as eigh returns it
    good = np.ones(g, dtype=bool)
    for j, i in enumerate(idx):
        w, v, info = dsygvd(K[i], M[i], itype=1, jobz="V", uplo="L")  # scipy.linalg.eigh(K, M)'s own call
        if info != 0:
            good[j] = False
            continue
        lam[j], P[j] = w, v.T
    Phi = P.transpose(0, 2, 1)
    with np.errstate(all="ignore"):
        good &= np.isfinite(lam).all(axis=1) & np.isfinite(P).all(axis=(1, 2))
        flex = lam[:, r:]
        if r < n:
            good &= (flex[:, 0] > 0) & (flex[:, -1] <= EIGH_MAX_SPREAD * flex[:, 0])
        lam[:, :r] = 0.0
        om = np.sqrt(np.maximum(lam, 0.0))
        bs, cs = b[idx], c[idx]
        x = np.matmul(cs[:, None, :], Phi)[:, 0, :]
        y = np.matmul(bs[:, None, :], Phi)[:, 0, :]
        al = x * y
        rows = np.sqrt(np.add.reduce(Phi * Phi, axis=2))
        X = np.matmul(np.abs(cs)[:, None, :], rows[:, :, None])[:, 0, 0]
        Y = np.matmul(np.abs(bs)[:, None, :], rows[:, :, None])[:, 0, 0]
        sc = np.maximum(X[:, None] * np.abs(y), Y[:, None] * np.abs(x))
        er = _rounding_of_residues(om, sc)
        good &= np.isfinite(al).all(axis=1) & np.isfinite(sc).all(axis=1) & np.isfinite(er).all(axis=1)
        good &= (om[:, 1:] >= om[:, :-1]).all(axis=1) & (sc >= 0).all(axis=1) & (er >= 0).all(axis=1)
        # _relative_degree of the rounding-zeroed weights, M diagonal
        bz = np.where(np.abs(bs) <= eps * np.max(np.abs(bs), axis=1, keepdims=True, initial=0.0), 0.0, bs)
        cz = np.where(np.abs(cs) <= eps * np.max(np.abs(cs), axis=1, keepdims=True, initial=0.0), 0.0, cs)
        Kg = K[idx]
        dd = np.sqrt(np.abs(np.diagonal(Kg, axis1=1, axis2=2)))
        Kz = np.where((np.abs(Kg) <= eps * (dd[:, :, None] * dd[:, None, :])) & ~np.eye(n, dtype=bool), 0.0, Kg)
        Minv = np.zeros((g, n, n))
        Minv[:, np.arange(n), np.arange(n)] = 1.0 / m[idx]
        absMinv = np.abs(Minv)
        A, absA = np.matmul(Minv, Kz), np.matmul(absMinv, np.abs(Kz))
        v = np.matmul(Minv, bz[:, :, None])[:, :, 0]
        w = np.matmul(absMinv, np.abs(bz)[:, :, None])[:, :, 0]
        top_all = np.ones(g)
        abs_c = np.abs(cz)
        rd = np.full(g, -1)
        hr = np.zeros(g)
        active = good.copy()
        for kk in range(n):
            h = np.matmul(cz[:, None, :], v[:, :, None])[:, 0, 0]
            size = np.matmul(abs_c[:, None, :], w[:, :, None])[:, 0, 0]
            bad = active & ~(np.isfinite(h) & np.isfinite(size))
            zero = active & ~bad & (size == 0.0)
            dec = active & ~bad & ~zero & (np.abs(h) > _markov_bound(kk, n, size))
            rd[dec], hr[dec] = kk, h[dec] * top_all[dec]
            good &= ~(active & ~zero & ~dec)  # not finite, or within rounding of zero: the one-model path's words
            active = zero & good
            if not active.any():
                break
            top = np.max(w, axis=1)
            good &= ~(active & ((top == 0.0) | ~np.isfinite(top)))
            active &= good
            v = np.matmul(A, v[:, :, None])[:, :, 0] / top[:, None]
            w = np.matmul(absA, w[:, :, None])[:, :, 0] / top[:, None]
            top_all = top_all * top
        good &= ~active & (rd >= 0) & np.isfinite(hr)  # an h_r that overflows: the one-model path refuses it
        points = (np.count_nonzero(bs, axis=1) == 1) & (np.count_nonzero(cs, axis=1) == 1)
        weak = (np.abs(al) <= ROUNDING_MULTIPLE * er).any(axis=1)
    rd_l, hr_l = rd.tolist(), hr.tolist()
    stacks = (om, al, sc, er)
    as_is = ROWS_AS_IS and all(type(a) is np.ndarray and a.base is None and a.dtype == np.float64 for a in stacks)
    if as_is:
        for a in stacks:  # nobody else holds them: each model's rows are stored as they are
            a.flags.writeable = False
    for j in np.flatnonzero(good).tolist():
        i = idx[j]
        rigid = _rigid_zero(free, bz[j].tolist(), cz[j].tolist(), lambda: True) if free else None
        model = _unchecked(cls, {"omegas": om[j], "residues": al[j], "residue_scales": sc[j], "residue_errors": er[j],
                                 "relative_degree": rd_l[j], "leading_markov": hr_l[j], "rigid_residue_zero": rigid},
                           as_is=as_is)
        if points[j] or weak[j]:  # the tree's steps, as from_matrices takes them (else both return the model itself)
            tree = _tree_of(np.diag(M[i]).copy(), nets[j])
            model = model.with_tree_residues(tree, b[i], c[i]).with_structure(tree, b[i], c[i])
        out[i] = model
