"""An independent reference for the zeros of small chains: exact rationals, then mpmath at 50 digits.

The zeros of :math:`G(s) = c^T (K + S M)^{-1} b`, :math:`S = s^2`, are the roots of

.. math::

    p(S) = c^T \\operatorname{adj}(K + S M)\\, b
         = -\\det\\begin{pmatrix} K + S M & b \\\\ c^T & 0 \\end{pmatrix},

a polynomial of degree at most n - 1. Its coefficients are computed exactly, in
:class:`fractions.Fraction` from the float inputs (every float is a rational),
by cofactor expansion of the bordered matrix with polynomial entries, so no
ratio of masses or springs loses a digit, and a coefficient that vanishes (a
drop of degree) is exactly 0. The roots then come from ``mpmath.polyroots`` at
50 digits. This shares nothing with the package: no eigen-solve, no modes, no
residues. Unlike the package's minimal form, p keeps the roots of cancelled
modes (a mode that drops out of G leaves the factor :math:`S + \\omega^2` in
both p and the denominator), which the comparison accounts for.
"""

from __future__ import annotations

import inspect
from fractions import Fraction
from functools import lru_cache

import numpy as np

DPS = 50


def _padd(p, q):
    n = max(len(p), len(q))
    return [(p[i] if i < len(p) else 0) + (q[i] if i < len(q) else 0) for i in range(n)]


def _pmul(p, q):
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        if a:
            for j, b in enumerate(q):
                out[i + j] += a * b
    return out


def _exact(x) -> Fraction:
    """A Fraction as is; any other number as the rational its float is."""
    return x if isinstance(x, Fraction) else Fraction(float(x))


def adjugate_numerator(M, K, b, c) -> list[Fraction]:
    """Exact coefficients of p(S) = c^T adj(K + S M) b, lowest power first."""
    n = len(b)
    F = Fraction
    # bordered (n + 1) x (n + 1) matrix, entries as polynomials in S (lowest first)
    q = _exact
    A = [[[q(K[i][j]), q(M[i][j])] for j in range(n)] + [[q(b[i])]] for i in range(n)]
    A.append([[q(c[j])] for j in range(n)] + [[F(0)]])
    size = n + 1

    @lru_cache(maxsize=None)
    def det(row: int, cols: int):
        if row == size:
            return (F(1),)
        total = [F(0)]
        sign = 1
        for j in range(size):
            if cols >> j & 1:
                continue
            e = A[row][j]
            if any(e):
                sub = det(row + 1, cols | (1 << j))
                term = _pmul(list(e), list(sub))
                total = _padd(total, term if sign > 0 else [-x for x in term])
            sign = -sign
        return tuple(total)

    p = [-x for x in det(0, 0)]
    while len(p) > 1 and p[-1] == 0:
        p.pop()
    return p


def exact_S_roots(M, K, b, c) -> np.ndarray:
    """Roots of p(S), complex, to about 1e-45 relative (50 digits; polyroots' error estimate is checked)."""
    import mpmath as mp

    p = adjugate_numerator(M, K, b, c)
    if len(p) <= 1:
        return np.zeros(0, dtype=complex)
    with mp.workdps(DPS):
        asc = [mp.mpf(x.numerator) / x.denominator for x in p]
        # mpmath >= 1.4 takes coefficients lowest first with asc=True (descending is deprecated); 1.3 has no asc
        if "asc" in inspect.signature(mp.polyroots).parameters:
            roots, err = mp.polyroots(asc, maxsteps=400, extraprec=4 * DPS, error=True, asc=True)
        else:
            roots, err = mp.polyroots(asc[::-1], maxsteps=400, extraprec=4 * DPS, error=True)
        roots = roots if isinstance(roots, list) else [roots]
        assert err < mp.mpf(10) ** -30 * max(1, max(abs(r) for r in roots)), "mpmath did not converge"
        return np.array([complex(r) for r in roots])


def chain_MK(masses, springs, *, armature=None) -> tuple[list, list]:
    """M = diag(masses + armature) and K, the Laplacian of serial springs, as nested lists of floats.

    The diagonal of K is left to exact arithmetic (each row is the sum of its
    springs as rationals), so K is the chain's, not its float rounding.
    """
    n = len(masses)
    arm = [0.0] * n if armature is None else list(armature)
    M = [[Fraction(0)] * n for _ in range(n)]
    for i in range(n):
        M[i][i] = Fraction(float(masses[i])) + Fraction(float(arm[i]))
    K = [[Fraction(0)] * n for _ in range(n)]
    for i, k in enumerate(springs):
        k = Fraction(float(k))
        K[i][i] += k
        K[i + 1][i + 1] += k
        K[i][i + 1] -= k
        K[i + 1][i] -= k
    return M, K


def match_zeros(got_S, exact_S, cancelled_omegas, *, rtol: float, atol=0.0, cancel_rtol: float) -> str | None:
    """None when the package's roots of N(S) agree with the exact roots of p(S), else what differs.

    Every root the package gives must be within ``rtol * |S*| + atol`` of its
    own exact root S* (matched one to one, nearest first; ``atol`` a number or
    one per root); every exact root left over
    must lie within ``cancel_rtol`` of :math:`-\\omega^2` of a mode the package
    calls cancelled (a pole and zero that coincide), one per cancelled mode.
    """
    ex = list(np.asarray(exact_S, dtype=complex))
    got = np.asarray(got_S, dtype=complex)
    atols = np.broadcast_to(np.asarray(atol, dtype=float), got.shape)
    # pairs matched nearest first (in units of each root's tolerance), so a loose root cannot take
    # the exact root of a tight one
    pairs = sorted(
        (abs(S - e) / (rtol * abs(e) + t + 1e-300), i, j) for i, (S, t) in enumerate(zip(got, atols)) for j, e in enumerate(ex)
    )
    used_g: set[int] = set()
    used_e: set[int] = set()
    for d, i, j in pairs:
        if i in used_g or j in used_e:
            continue
        S, e = got[i], ex[j]
        if not (d <= 1.0 or (S == 0 and abs(e) <= 1e-30)):
            return f"root {S} is {abs(S - e):.3g} from the nearest free exact root {e} (rtol {rtol:g}, atol {atols[i]:.3g}; exact {exact_S})"
        used_g.add(i)
        used_e.add(j)
    for i, S in enumerate(got):
        if i not in used_g:
            return f"root {S} has no exact counterpart (exact: {exact_S})"
    ex = [e for j, e in enumerate(ex) if j not in used_e]
    poles = [-(float(w) ** 2) for w in cancelled_omegas]
    for e in ex:
        d = [abs(e - P) / max(abs(P), abs(e), 1e-300) for P in poles]
        if not d or min(d) > cancel_rtol:
            return f"exact root {e} is missing and no cancelled pole is near it (cancelled {list(cancelled_omegas)})"
        poles.pop(int(np.argmin(d)))
    return None


def mp_roots(omegas, residues, dps: int, *, maxsteps: int = 2000) -> np.ndarray:
    """Roots of N(S) = sum_i alpha_i prod_{j != i} (S + omega_j^2), from its coefficients in mpmath at ``dps`` digits."""
    import inspect

    import mpmath as mp

    with mp.workdps(dps):
        lam = [mp.mpf(float(w)) ** 2 for w in omegas]
        al = [mp.mpf(float(a)) for a in residues]
        n = len(lam)
        coef = [mp.mpf(0)] * n
        for i in range(n):
            p = [mp.mpf(1)]
            for j in range(n):
                if j != i:
                    p = [x + lam[j] * y for x, y in zip(p + [mp.mpf(0)], [mp.mpf(0)] + p)]
            for k in range(n):
                coef[k] += al[i] * p[k]
        # mpmath 1.4 deprecates coefficients given highest power first and takes them lowest
        # first with asc=True; 1.3 has no asc and takes them highest first
        kw = {"asc": True} if "asc" in inspect.signature(mp.polyroots).parameters else {}
        c = coef[::-1] if kw else coef
        return np.array([complex(r) for r in mp.polyroots(c, maxsteps=maxsteps, extraprec=4 * dps, **kw)])


def exact_MK(m, springs):
    """M and K in rationals: springs as ((i, j, k), ...), K the Laplacian summed exactly."""
    n = len(m)
    M = [[Fraction(0)] * n for _ in range(n)]
    K = [[Fraction(0)] * n for _ in range(n)]
    for i in range(n):
        M[i][i] = Fraction(float(m[i]))
    for i, j, k in springs:
        k = Fraction(float(k))
        K[i][i] += k
        K[j][j] += k
        K[i][j] -= k
        K[j][i] -= k
    return M, K


#: An exact zero within this fraction of a pole may be reported as cancelled with it (the
#: package cancels a pole-zero pair that double precision cannot separate;
#: scripts/adversarial_extreme.py accepts the same). Used by :func:`exact_structures`.
CANCEL_RTOL = 1e-9


def exact_structures(M, K, b, c) -> set[tuple[str, ...]]:
    """The structures an exact answer may have: that of the minimal G decided in rationals (no
    rounding anywhere), and the same less any MMP pairs within CANCEL_RTOL of a pole."""
    import sympy as sp

    S = sp.Symbol("S")
    n = len(b)
    p = adjugate_numerator(M, K, b, c)
    P = sp.Poly([sp.Rational(x.numerator, x.denominator) for x in reversed(p)], S, domain="QQ")
    if P.is_zero:
        return {()}
    A = sp.Matrix(n, n, lambda i, j: sp.Rational(K[i][j].numerator, K[i][j].denominator)
                  + S * sp.Rational(M[i][j].numerator, M[i][j].denominator))
    D = sp.Poly(A.det(method="berkowitz"), S, domain="QQ")
    N = sp.quo(P, sp.gcd(P, D))
    out = []
    while N.degree() > 0 and N.eval(0) == 0:
        out.append("ORIGIN")
        N = sp.quo(N, sp.Poly(S, S, domain="QQ"))
    near = 0
    if N.degree() > 0:
        real = N.real_roots()
        poles = [p.evalf(50) for p in D.real_roots() if p != 0]
        for r in real:
            out.append("MMP" if r < 0 else "RMP-RNMP")
            x = r.evalf(50)
            if r < 0 and any(abs(x - q) <= CANCEL_RTOL * abs(q) for q in poles):
                near += 1
        out += ["CMP-CNMP"] * ((N.degree() - len(real)) // 2)
    ok = set()
    for j in range(near + 1):
        s = list(out)
        for _ in range(j):
            s.remove("MMP")
        ok.add(tuple(sorted(s)))
    return ok
