r"""Linear recursions of order one and two in numpy: a blocked scan in place of ``scipy.signal.lfilter``.

The identifier runs every mode through a first- or second-order recursion
(:mod:`physzeros.identify.discrete`). ``scipy.signal.lfilter`` does that in C,
but ``import scipy.signal`` costs 0.7-0.9 s in a fresh process, more than the
shipped models' validations themselves; this module needs numpy only.

The recursion :math:`w_k = x_k - a_1 w_{k-1} - a_2 w_{k-2}` runs on a state
:math:`\sigma_k = A\sigma_{k-1} + e\,x_k` (order 1: :math:`\sigma = w`; order 2
the delta form :math:`\sigma = (w_k, w_k - w_{k-1})`, well conditioned at the
rigid-body mode's double pole :math:`z = 1`, where :math:`(w_{k-1}, w_{k-2})`
cancel), cut into blocks of :math:`L` samples. Inside block :math:`b`,

.. math::

    w_{bL+j} = \sum_{i \le j} h_{j-i}\, x_{bL+i} + o_j^\top S_{b-1},
    \qquad S_b = A^L S_{b-1} + E_b ,

with :math:`h` the impulse response, :math:`o_j^\top` the free response to
each unit state, :math:`S_b` the state at the end of block :math:`b` and
:math:`E_b` the block's own end state from rest. The block-end states of all
blocks are one matrix product; the carries :math:`S_b` are a recursion of
:math:`B = N/L` steps with the matrix :math:`A^L`, solved by recursive doubling
(Hillis-Steele: :math:`S_b \mathrel{+}= (A^L)^d S_{b-d}` for
:math:`d = 1, 2, 4, \dots`, :math:`\lceil\log_2 B\rceil` vector steps); a second
product gives every output, the numerator :math:`y = B(z) w` folded into its
columns. The powers :math:`A^j` and :math:`(A^L)^d` are formed in extended
precision (numpy's ``longdouble``) and rounded to double once each, so no
rounding compounds along the record: every output is a sum of :math:`L`
products plus :math:`\log_2 B` carries, against the :math:`N` chained products of
the direct recursion. Its error is accordingly smaller than ``lfilter``'s
(tests/test_recursion.py measures both against an extended-precision loop, on
records of 1e5 samples); where ``longdouble`` is plain double (some platforms)
the powers' rounding compounds over the :math:`\log_2 B` squarings instead.
A real input with complex coefficients runs in real BLAS (the complex
columns viewed as pairs of real ones). The one-pole form
:func:`pole_responses` runs many poles driven by one real input in one product.

References
----------
.. [1] W. D. Hillis, G. L. Steele, "Data parallel algorithms", Commun. ACM
   29(12), 1170-1183 (1986) (recursive doubling).
.. [2] G. E. Blelloch, "Prefix sums and their applications", CMU-CS-90-190
   (1990), Sec. 1.4 (first-order linear recurrences as scans).
.. [3] R. H. Middleton, G. C. Goodwin, *Digital Control and Estimation: A
   Unified Approach*, Prentice Hall (1990) (the delta operator, for poles near 1).
"""

from __future__ import annotations

import functools

import numpy as np

from physzeros.errors import InputError

__all__ = ["lfilter", "pole_responses"]

#: Samples per block: the products cost about L multiply-adds per sample, the
#: carries log2(N/L) vector steps (scripts/bench_startup.py --lfilter times it
#: against scipy's lfilter on 2,500-sample records).
BLOCK = 32

#: Below this magnitude a doubled carry factor (A^L)^d is set to 0: what it
#: multiplies is then below 1e-280 of the largest state, far under rounding.
_UNDERFLOW = 1e-280


def _blocks(N: int) -> tuple[int, int]:
    L = max(1, min(BLOCK, N))
    return L, -(-N // L)


def _padded(v: np.ndarray, size: int) -> np.ndarray:
    if v.shape[-1] == size:
        return v
    out = np.zeros(v.shape[:-1] + (size,), dtype=v.dtype)
    out[..., : v.shape[-1]] = v
    return out


def _toeplitz(col: np.ndarray, L: int) -> np.ndarray:
    r"""``T[..., i, j] = col[..., j - i]`` (0 for j < i), (..., L, L): a read-only view.

    ``col`` (..., L) holds the kernel at lags 0..L-1.
    """
    z = np.zeros(col.shape[:-1] + (2 * L,), dtype=col.dtype)
    z[..., L:] = col
    s = z.strides[-1]
    view = np.lib.stride_tricks.as_strided(
        z[..., L:], shape=col.shape[:-1] + (L, L), strides=z.strides[:-1] + (-s, s), writeable=False
    )
    return view


def _as_real_columns(W: np.ndarray) -> np.ndarray:
    """(K, J) complex -> (K, 2J) float, columns (re, im) interleaved: a real row vector times it,
    viewed back as complex, is the complex product (no complex arithmetic on the real side)."""
    return np.ascontiguousarray(W).view(float)


def _product(V: np.ndarray, W: np.ndarray) -> np.ndarray:
    """V @ W with V real and W complex done in real BLAS; otherwise the plain product."""
    if np.iscomplexobj(W) and not np.iscomplexobj(V):
        return (V @ _as_real_columns(W)).view(complex)
    return V @ W


def _fir(b: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``v_k = sum_i b_i x_(k-i)`` (x_k = 0 for k < 0), the numerator of :func:`lfilter`."""
    v = np.zeros(x.shape, dtype=np.result_type(b, x, float))
    for i, bi in enumerate(b):
        if bi != 0 and i < x.size:
            v[i:] += bi * x[: x.size - i]
    return v


def lfilter(b, a, x) -> np.ndarray:
    r"""``scipy.signal.lfilter(b, a, x)`` for 1-D ``x`` and filters of order <= 2, from rest.

    .. math::

        a_0 y_k = \sum_{i} b_i x_{k-i} - \sum_{i \ge 1} a_i y_{k-i}

    Parameters
    ----------
    b : (m,) array_like, real or complex, ``m <= 3``
    a : (n + 1,) array_like, real or complex, ``n <= 2``, ``a[0] != 0``
    x : (N,) array_like, real or complex

    Returns
    -------
    (N,) ndarray
        Float where ``b``, ``a`` and ``x`` are real, else complex.

    Raises
    ------
    InputError
        An order above 2, ``a[0] == 0`` or ``x`` not 1-D.
    """
    b = np.atleast_1d(np.asarray(b))
    a = np.atleast_1d(np.asarray(a))
    x = np.asarray(x)
    if b.ndim != 1 or a.ndim != 1 or b.size > 3 or a.size > 3 or b.size == 0 or a.size == 0:
        raise InputError(f"lfilter takes orders <= 2 (b, a of 1 to 3 coefficients), got b {b.shape}, a {a.shape}")
    if x.ndim != 1:
        raise InputError(f"lfilter filters a 1-D sequence, got shape {x.shape}")
    if a[0] == 0:
        raise InputError("lfilter needs a[0] != 0 (the output's own coefficient)")
    dtype = np.result_type(b, a, x, float)
    if x.size == 0:
        return np.zeros(0, dtype=dtype)
    b = b / a[0]
    a = a[1:] / a[0]
    while a.size and a[-1] == 0:
        a = a[:-1]
    x = x.astype(np.result_type(x, float), copy=False)
    if a.size == 0:
        return _fir(b, x).astype(dtype, copy=False)
    if b.size - 1 > a.size:  # the numerator reaches further back than the state: a zero a_2 carries w_(k-2)
        a = np.append(a, 0.0)
    return _filter(b, a, x).astype(dtype, copy=False)


def _carry_factors(M: np.ndarray, B: int) -> list[np.ndarray]:
    """M^1, M^2, M^4, ... (< B) by squaring M (extended precision), each rounded to double once.

    A squaring chain in double would compound M's own rounding d-fold in M^d, a
    coherent error the direct recursion does not make. A factor below
    ``_UNDERFLOW`` is set to 0 (what it multiplies is far under rounding).
    """
    Md = M
    out = []
    d = 1
    while d < B:
        f = Md.astype(complex if np.iscomplexobj(M) else float)
        f[np.abs(f) < _UNDERFLOW] = 0.0
        out.append(f)
        Md = Md @ Md
        d *= 2
    return out


def _scan(factors: list[np.ndarray], E: np.ndarray) -> np.ndarray:
    """``S_b = M S_(b-1) + E_b`` from rest, E (B, n), by recursive doubling with ``factors`` = M^(2^k)."""
    S = np.array(E)
    d = 1
    if S.shape[1] == 1:
        s = S[:, 0]
        for Md in factors:
            s[d:] += Md[0, 0] * s[:-d]
            d *= 2
        return S
    for Md in factors:
        S[d:] += S[:-d] @ Md.T
        d *= 2
    return S


def _scan_poles(q: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``s_b = q s_(b-1) + e_b`` along the last axis from rest for each pole; q (P,) extended, e (P, B) complex.

    Recursive doubling, the factors q^(2^k) squared in extended precision.
    """
    s = np.array(e, dtype=complex)
    qd = q
    d = 1
    while d < s.shape[-1]:
        f = qd.astype(complex)
        f[np.abs(f) < _UNDERFLOW] = 0.0
        s[:, d:] += f[:, None] * s[:, :-d]
        qd = qd * qd
        d *= 2
    return s


def _tables(a: np.ndarray, L: int):
    r"""Kernels and carry map of :math:`y_k = v_k - a_1 y_{k-1} [- a_2 y_{k-2}]` for blocks of L.

    Order 2 is carried in the delta form, state :math:`\sigma_k = (y_k, \Delta_k = y_k - y_{k-1})`:
    :math:`\Delta_k = a_2\Delta_{k-1} - c\,y_{k-1} + v_k`, :math:`y_k = y_{k-1} + \Delta_k`,
    :math:`c = 1 + a_1 + a_2`, i.e. :math:`\sigma_k = A\sigma_{k-1} + (1, 1)^\top v_k`,
    :math:`A = ((1 - c, a_2), (-c, a_2))` (near the double pole at 1, the rigid-body
    mode's, :math:`(y_{k-1}, y_{k-2})` would cancel; :math:`c` is exact there).
    Order 1: :math:`\sigma_k = y_k`, :math:`A = -a_1`. The powers :math:`A^j`,
    :math:`j \le L`, are formed in extended precision (running products).

    Returns ``K`` (n, L) the state's kernels at lags 0..L-1 (float or complex),
    ``O`` (n, L) the output's free response to each unit state, and ``M`` = A^L
    (n, n) in extended precision, unrounded (its squares must not compound a rounding).
    """
    ext = np.clongdouble if np.iscomplexobj(a) else np.longdouble
    dtype = np.result_type(a, float)
    ae = a.astype(ext)
    if a.size == 1:
        pw = np.empty(L + 1, dtype=ext)
        pw[0] = 1.0
        pw[1:] = -ae[0]
        np.cumprod(pw, out=pw)
        return pw[None, :L].astype(dtype), pw[None, 1:].astype(dtype), pw[None, L : L + 1]
    c = (1 + ae[0]) + ae[1]
    A = np.array([[1 - c, ae[1]], [-c, ae[1]]], dtype=ext)
    P = np.empty((L + 1, 2, 2), dtype=ext)       # A^0 .. A^L by doubling: P[m:2m] = P[:m] A^m
    P[0] = np.eye(2)
    P[1] = A
    m = 2
    while m <= L:
        Am = P[m - 1] @ A
        k = min(m, L + 1 - m)
        P[m : m + k] = P[:k] @ Am
        m += k
    K = (P[:L, :, 0] + P[:L, :, 1]).T           # A^m (1, 1)^T
    O = P[1:, 0, :].T                            # first row of A^(j+1)
    return K.astype(dtype), O.astype(dtype), P[L]


@functools.lru_cache(maxsize=64)
def _prepared(a_bytes: bytes, dtype: str, L: int, levels: int):
    """The tables of one recursion and block length, cached (the identifier filters many records with
    the same rigid-body coefficients): kernels, the output's columns and the carry factors."""
    a = np.frombuffer(a_bytes, dtype=dtype)
    n = a.size
    K, O, M = _tables(a, L)
    # columns of w_t, t = -2 .. L-1, over the rows [v_b (L) | state carried in (n)]
    Wext = np.zeros((L + n, L + 2), dtype=K.dtype)
    Wext[:L, 2:] = _toeplitz(K[0], L)
    Wext[L:, 2:] = O
    Wext[L, 1] = 1.0                      # w_(-1) = the carried state's first component
    if n == 2:
        Wext[L, 0], Wext[L + 1, 0] = 1.0, -1.0   # w_(-2) = w_(-1) - Delta_(-1)
    ends = np.ascontiguousarray(K[:, ::-1].T)    # state kernels at lag L-1-i: the block's end state
    factors = _carry_factors(M, 2**levels)
    for arr in (K, O, M, Wext, ends, *factors):
        arr.setflags(write=False)
    return Wext, ends, factors


def _filter(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """y = B(z) w, w = x / A(z), from rest, blocked (the module's docstring); b.size <= a.size + 1."""
    n = a.size
    N = x.size
    L, B = _blocks(N)
    levels = int(np.ceil(np.log2(B))) if B > 1 else 0
    Wext, ends, factors = _prepared(np.ascontiguousarray(a).tobytes(), a.dtype.str, L, levels)
    # y_j = sum_i b_i w_(j-i): the numerator folded into the output's columns
    Wy = b[0] * Wext[:, 2:]
    for i in range(1, b.size):
        if b[i] != 0:
            Wy = Wy + b[i] * Wext[:, 2 - i : 2 - i + L]
    Vx = np.zeros((B, L), dtype=x.dtype)
    _fill_rows(Vx, x, L)
    if B == 1:
        return _product(Vx, np.ascontiguousarray(Wy[:L])).reshape(-1)[:N]
    S = _scan(factors, _product(Vx, ends))               # the state at each block's end
    if np.iscomplexobj(S) and not np.iscomplexobj(x):
        # real input, complex state: its real and imaginary parts are real rows, o and i*o
        Vaug = np.zeros((B, L + 2 * n))
        Vaug[:, :L] = Vx
        Vaug[1:, L:] = S[:-1].view(float)
        W = np.empty((L + 2 * n, L), dtype=complex)
        W[:L] = Wy[:L]
        W[L::2] = Wy[L:]
        W[L + 1 :: 2] = 1j * Wy[L:]
    else:
        Vaug = np.zeros((B, L + n), dtype=np.result_type(x, S))
        Vaug[:, :L] = Vx
        Vaug[1:, L:] = S[:-1]
        W = Wy
    return _product(Vaug, np.ascontiguousarray(W)).reshape(-1)[:N]


def _fill_rows(V: np.ndarray, v: np.ndarray, L: int) -> None:
    """V (B, L) <- v cut into rows of L samples, zero-padded at the end."""
    N = v.size
    full = N // L
    V[:full] = v[: full * L].reshape(full, L)
    if full < V.shape[0]:
        V[full, : N - full * L] = v[full * L :]


def pole_responses(p, u, *, derivatives: bool) -> tuple[np.ndarray, np.ndarray | None]:
    r""":math:`g = G u` and :math:`g_2 = G g` for many poles at once, :math:`G = z^{-1}/(1 - p z^{-1})`.

    That is :math:`g_{k+1} = p\,g_k + u_k` and :math:`g_{2,k+1} = p\,g_{2,k} + g_k`
    from rest (:math:`g_0 = g_{2,0} = 0`), every pole driven by the same real input.
    Blocks as :func:`lfilter`; the in-block kernels :math:`p^{m-1}` and
    :math:`(m-1)p^{m-2}` (lag :math:`m`) of all poles are one real matrix
    product, the carries into block :math:`b` (:math:`g` and :math:`g_2` at its
    first sample, :math:`G_b, H_b`) two scalar scans:
    :math:`G_{b+1} = p^L G_b + e_b`,
    :math:`H_{b+1} = p^L H_b + L p^{L-1} G_b + f_b`.

    Parameters
    ----------
    p : (P,) array_like, complex
        Poles.
    u : (N,) array_like, real
    derivatives : bool
        Also return :math:`g_2`.

    Returns
    -------
    g : (P, N) complex ndarray
    g2 : (P, N) complex ndarray or None
    """
    p = np.asarray(p, dtype=complex).reshape(-1)
    u = np.asarray(u, dtype=float)
    P, N = p.size, u.size
    if P == 0 or N == 0:
        z = np.zeros((P, N), dtype=complex)
        return z, (z.copy() if derivatives else None)
    L, B = _blocks(N)
    pw = np.empty((P, L + 1), dtype=np.clongdouble)        # p^0 .. p^L, one running product in extended precision
    pw[:, 0] = 1.0
    pw[:, 1:] = p[:, None]
    np.cumprod(pw, axis=1, out=pw)
    q = pw[:, L]
    pw = pw.astype(complex)
    nk = 2 if derivatives else 1
    kern = np.zeros((P, nk, L + 1), dtype=complex)         # kernels at lags 0..L
    kern[:, 0, 1:] = pw[:, :L]                             # p^(m-1)
    if derivatives:
        kern[:, 1, 2:] = np.arange(1, L) * pw[:, : L - 1]  # (m-1) p^(m-2)
    U = _padded(u, B * L).reshape(B, L)
    # pass 1: e_b, f_b = the kernels at lag L - i (the value one past the block's end)
    ends = _product(U, np.ascontiguousarray(kern[:, :, L:0:-1].transpose(2, 0, 1)).reshape(L, P * nk))
    ends = ends.reshape(B, P, nk)
    G = np.zeros((P, B), dtype=complex)
    G[:, 1:] = _scan_poles(q, ends[:-1, :, 0].T)
    if derivatives:
        H = np.zeros((P, B), dtype=complex)
        H[:, 1:] = _scan_poles(q, (L * pw[:, L - 1])[:, None] * G[:, :-1] + ends[:-1, :, 1].T)
    # pass 2: rows [u_b | Re G_b, Im G_b per pole | Re H_b, Im H_b per pole]
    ncarry = P * nk
    W = np.zeros((L + 2 * ncarry, P, nk, L), dtype=complex)
    W[:L] = _toeplitz(kern[:, :, :L], L).transpose(2, 0, 1, 3)   # [i, p, k, j] = kern_k(j - i)
    rows = L + 2 * nk * np.arange(P)
    # G_b enters g as p^j G_b and g2 as j p^(j-1) G_b; H_b enters g2 as p^j H_b
    W[rows, np.arange(P), 0] = pw[:, :L]
    W[rows + 1, np.arange(P), 0] = 1j * pw[:, :L]
    carries = [G]
    if derivatives:
        jp = np.zeros((P, L), dtype=complex)
        jp[:, 1:] = kern[:, 1, 2 : L + 1]                  # j p^(j-1) = kernel 2 at lag j + 1
        W[rows, np.arange(P), 1] = jp
        W[rows + 1, np.arange(P), 1] = 1j * jp
        W[rows + 2, np.arange(P), 1] = pw[:, :L]
        W[rows + 3, np.arange(P), 1] = 1j * pw[:, :L]
        carries = [G, H]
    C = np.stack(carries, axis=2)                          # (P, B, nk)
    Uaug = np.empty((B, L + 2 * ncarry))
    Uaug[:, :L] = U
    Uaug[:, L:] = np.ascontiguousarray(C.transpose(1, 0, 2)).reshape(B, ncarry).view(float)
    Y = (Uaug @ W.reshape(L + 2 * ncarry, -1).view(float)).view(complex).reshape(B, P, nk, L)
    Y = Y.transpose(2, 1, 0, 3).reshape(nk, P, B * L)[:, :, :N]
    return Y[0], (Y[1] if derivatives else None)
