r"""The identifier's starting frequencies: poles from a Hankel subspace of the record.

Heavily oversampled records crowd every discrete pole near z = 1, where
default-size realisations fail. The subspace here uses a strided Hankel matrix
(stride m samples) for precise pole angles and a one-sample shift for the
branch of each angle (the alias), after projecting out what is not free
response: the rigid-body polynomial and a constant force's response, or, for
a persistent input, the input's row space (MOESP).

References
----------
.. [1] Juang, J.-N., Pappa, R. S. (1985). An eigensystem realization algorithm
   for modal parameter identification. J. Guidance 8(5), 620-627.
.. [2] Verhaegen, M., Dewilde, P. (1992). Subspace model identification, part 1:
   the output-error state-space model identification class of algorithms
   (MOESP). Int. J. Control 56(5), 1187-1210.
.. [3] Roy, R., Kailath, T. (1989). ESPRIT: estimation of signal parameters via
   rotational invariance techniques. IEEE Trans. ASSP 37(7), 984-995.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from physzeros.errors import IdentificationError

__all__ = ["Subspace", "ls_shift", "r_factor", "tail_plan", "tls"]

try:  # numpy's own LAPACK gufuncs, which numpy.linalg's svd, solve and eig call
    from numpy.linalg import _umath_linalg as _gufuncs

    _GUFUNCS = all(hasattr(_gufuncs, f) for f in ("svd_f", "solve", "eig"))
except ImportError:  # pragma: no cover - depends on the numpy build
    _GUFUNCS = False


def _linalg_errstate() -> np.errstate:
    """numpy.linalg's floating-point error policy around its gufuncs, with "invalid" (how a failed
    LAPACK call reports itself) raised instead of called back."""
    return np.errstate(invalid="raise", over="ignore", divide="ignore", under="ignore")


def _svd(a: np.ndarray):
    """``numpy.linalg.svd(a)`` (full matrices) of a float 2-D array: numpy's gufunc without its
    wrapper, the same routine on the same array (bit-identical, tested)."""
    if not _GUFUNCS or a.dtype != np.float64 or a.ndim != 2:
        return np.linalg.svd(a)
    try:
        with _linalg_errstate():
            return _gufuncs.svd_f(a, signature="d->ddd")
    except FloatingPointError:
        raise np.linalg.LinAlgError("SVD did not converge") from None


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.linalg.solve(a, b)`` for a square ``a`` and a 2-D ``b``, float or complex (bit-identical, tested)."""
    if not _GUFUNCS or a.ndim != 2 or b.ndim != 2 or a.shape[0] != a.shape[1]:
        return np.linalg.solve(a, b)
    cplx = np.iscomplexobj(a) or np.iscomplexobj(b)
    try:
        with _linalg_errstate():
            return _gufuncs.solve(a, b, signature="DD->D" if cplx else "dd->d")
    except FloatingPointError:
        raise np.linalg.LinAlgError("Singular matrix") from None


def _eig(a: np.ndarray):
    """``numpy.linalg.eig(a)`` of a real square array: ``(w, v)``, real where every eigenvalue is
    (numpy's own rule), bit-identical (tested)."""
    if not _GUFUNCS or a.dtype != np.float64 or a.ndim != 2 or a.shape[0] != a.shape[1]:
        return np.linalg.eig(a)
    if not np.isfinite(a).all():
        raise np.linalg.LinAlgError("Array must not contain infs or NaNs")
    try:
        with _linalg_errstate():
            w, v = _gufuncs.eig(a, signature="d->DD")
    except FloatingPointError:
        raise np.linalg.LinAlgError("Eigenvalues did not converge") from None
    if (w.imag == 0.0).all():
        return w.real, v.real
    return w, v


class Subspace:
    """Observability subspace of a record; poles at any rank from one SVD."""

    def __init__(self, u: np.ndarray, y: np.ndarray, *, n_rows: int, offset: bool = False, lq: bool = True,
                 window: int = 24, columns: int | None = None, ls: bool = False, blocked: bool = False,
                 head: int | None = None):
        """Subspace of the record ``(u, y)`` with ``n_rows`` block rows (fewer when the record is short).

        With a persistent input the output rows span at most ``window`` samples
        per block row (and a quarter of the record): the input's lags over that
        span are projected out, so the factorisation's work grows with its square.

        With ``offset`` a constant on y is projected out too (the free-response
        path removes constants already; the MOESP path adds a row of ones to
        the input's rows). ``lq=False`` is the slow twin of the MOESP path's
        projection: the input's row space from the eigenvectors of its Gram
        matrix (rank-revealing, 3-4x the work of the LQ factor).

        ``columns``: with a persistent input, the factorisation takes every
        s-th column (time instant), ``s = ncol // columns``, so that between
        ``columns`` and twice as many remain (None: all). The data equation
        (outputs = observability times states plus Toeplitz times inputs)
        holds column by column, so a noise-free record's subspace is the same
        from any columns whose states and inputs keep full rank; the work
        falls with the columns.

        ``ls``: the shift-invariance equations of the poles solved by least squares
        (:func:`ls_shift`, the normal equations) instead of total least squares
        (:func:`tls`): the same poles to rounding on a noise-free record at its exact
        rank, at a third of the work (the lean start's; the TLS is the twin).

        ``blocked``: the MOESP factor by :func:`r_factor`'s ``blocked`` QR (dgeqrt; the same subspace to
        rounding, the small persistent-input start's; dgeqrf is the twin).

        ``head``: :func:`~physzeros.identify.discrete.input_head` of ``u`` when known (:func:`tail_plan`).
        """
        path, m, r, R = _factor(u, y, n_rows=n_rows, offset=offset, lq=lq, window=window, columns=columns,
                                blocked=blocked, head=head)
        Us, s, _ = _svd(R.T)
        self._set(y.size, path, m, r, Us, s, ls)

    def _set(self, N: int, path: str, m: int, r: int, Us: np.ndarray, s: np.ndarray, ls: bool = False) -> None:
        self.N = N
        self.ls = ls
        self.path = path
        self.m = m
        self.r = r
        self.U = Us
        self.sv = s
        self._poles: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    @classmethod
    def from_svd(cls, N: int, path: str, m: int, r: int, Us: np.ndarray, s: np.ndarray, ls: bool = False) -> "Subspace":
        """The subspace of a record of ``N`` samples from its factor's SVD: :func:`_factor`'s ``(path, m, r)``
        and ``numpy.linalg.svd(R.T)``'s ``(U, s)`` (the batched identifier stacks those SVDs)."""
        self = cls.__new__(cls)
        self._set(N, path, m, r, Us, s, ls)
        return self

    def poles(self, q: int) -> tuple[np.ndarray, np.ndarray]:
        """Unaliased pole angles per sample (rad) and |pole| at rank q (computed once per q)."""
        if q not in self._poles:
            self._poles[q] = self._poles_at(q)
        return self._poles[q]

    def _poles_at(self, q: int) -> tuple[np.ndarray, np.ndarray]:
        r, m = self.r, self.m
        G = self.U[:, :q]
        Ge, Go = G[: r + 1], G[r + 1 :]
        shift = ls_shift if self.ls else tls
        Pm = shift(Ge[:-1], Ge[1:])
        P1 = shift(Ge, Go)
        mu, V = _eig(Pm.T)  # Ge[1:] = Ge[:-1] Pm: right-multiplication, transpose
        return _angles(mu, V, P1, m)


def _angles(mu: np.ndarray, V: np.ndarray, P1: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Unaliased pole angles per sample and |pole| from the m-step poles ``mu`` (eigenvectors ``V``) and the
    one-step shift ``P1``: its rough poles in the same eigenbasis choose each angle's branch."""
    try:
        rough = _solve(V, P1.T @ V).diagonal()  # (numpy.diag's values, without its wrapper)
    except np.linalg.LinAlgError:
        rough = np.linalg.eigvals(P1.T)
    return _branches(mu, rough, m), np.abs(mu) ** (1.0 / m)


def _branches(mu: np.ndarray, rough: np.ndarray, m) -> np.ndarray:
    """The angles per sample of the m-step poles ``mu`` on the branch each rough one-step pole ``rough`` picks
    (``m`` an int, or one per row of stacked ``mu``: elementwise arithmetic, the same numbers row by row,
    tested; the poles' m-th roots are not, numpy's power with a broadcast exponent can differ in the last bit)."""
    ang_m = np.arctan2(mu.imag, mu.real)  # numpy.angle's own arithmetic, without its wrapper
    ang_1 = np.arctan2(rough.imag, rough.real)
    lbranch = np.round((ang_1 * m - ang_m) / (2 * np.pi))
    return (ang_m + 2 * np.pi * lbranch) / m



def _factor(u: np.ndarray, y: np.ndarray, *, n_rows: int, offset: bool, lq: bool, window: int,
            columns: int | None = None, blocked: bool = False, head: int | None = None):
    """``(path, m, r, R)``: the subspace's plan and the small triangular factor whose SVD it takes
    (see :class:`Subspace`; split out so that a batch of records can stack the SVDs; ``head``: see
    :func:`tail_plan`)."""
    N = y.size
    path, k0, r = tail_plan(u, n_rows=n_rows, head=head)
    L = N - k0
    if path != "MOESP":
        z = y[k0:]
        m = max(1, (L // 2 - 1) // r)
        ncol = L - (r * m + 1)
        # rows z[i m :][:ncol] (i = 0 .. r), then the same one sample later: one C-ordered copy
        # of two strided views (the values and memory order of stacking the slices)
        H = np.empty((2 * (r + 1), ncol))
        z = np.ascontiguousarray(z)
        step = z.itemsize
        # strided views on z's own memory (numpy.lib.stride_tricks.as_strided's view, without its wrapper)
        H[: r + 1] = np.ndarray((r + 1, ncol), z.dtype, z, 0, (m * step, step))
        H[r + 1 :] = np.ndarray((r + 1, ncol), z.dtype, z, step, (m * step, step))
        # remove 1, j, j^2 along the columns: the fixed forced response of a constant
        # force and the rigid-body mode's polynomial, which would otherwise dominate
        # the subspace; the flexible modes' states keep full rank
        P = _polynomial_basis(ncol)
        H = H - (H @ P) @ P.T
    else:
        W = min(N // 4, window * r)
        m = max(1, (W - 2) // r)
        span = r * m + 2  # lags 0 .. r m + 1 in the output rows
        ncol = N - span
        if ncol < 2 * (2 * r + 2):
            raise IdentificationError(
                f"record of {N} samples is too short for a subspace start with a persistent input"
            )
        # every s-th column when they are more than asked for (the column count stays >= columns)
        s = max(1, ncol // columns) if columns else 1
        # rows y[i m :: s][:ncol'] (i = 0 .. r), the same one sample later, and u[l :: s][:ncol']
        # (l = 0 .. span - 1): strided views on the records' own memory, copied in C order (the
        # values and memory order of stacking the slices, tested)
        y = np.ascontiguousarray(y, dtype=float)
        u = np.ascontiguousarray(u, dtype=float)
        n_s = len(range(0, ncol, s))
        step = y.itemsize
        p = span + int(offset)
        if lq and n_s >= p + 2 * (r + 1):
            # MOESP's LQ (below) with [U^T H^T] written from the strided views straight into LAPACK's order:
            # the same values in the same places as through U and H (the same R, tested), two copies fewer
            A = np.empty((n_s, p + 2 * (r + 1)), order="F")
            A[:, :span] = np.ndarray((span, n_s), u.dtype, u, 0, (step, s * step)).T
            if offset:
                A[:, span] = 1.0
            A[:, p : p + r + 1] = np.ndarray((r + 1, n_s), y.dtype, y, 0, (m * step, s * step)).T
            A[:, p + r + 1 :] = np.ndarray((r + 1, n_s), y.dtype, y, step, (m * step, s * step)).T
            return path, m, r, r_factor(A, overwrite=True, blocked=blocked)[p:, p:]
        H = np.empty((2 * (r + 1), n_s))
        H[: r + 1] = np.ndarray((r + 1, n_s), y.dtype, y, 0, (m * step, s * step))
        H[r + 1 :] = np.ndarray((r + 1, n_s), y.dtype, y, step, (m * step, s * step))
        U = np.array(np.ndarray((span, n_s), u.dtype, u, 0, (step, s * step)))
        ncol = n_s
        if offset:
            U = np.vstack([U, np.ones(ncol)])
    if path == "MOESP" and lq and ncol >= U.shape[0] + H.shape[0]:
        # MOESP's LQ: the R factor of [U^T H^T]; its trailing block is that of H's rows
        # projected orthogonal to U's row space (and to whatever directions Householder
        # picks where U is rank-deficient, which leaves H's column space as it is)
        p = U.shape[0]
        A = np.empty((ncol, p + H.shape[0]), order="F")  # [U^T H^T] made in LAPACK's order: no more copies
        A[:, :p] = U.T
        A[:, p:] = H.T
        R = r_factor(A, overwrite=True, blocked=blocked)[p:, p:]
    else:
        if path == "MOESP":
            H = _project_out(H, U)
        # H = R^T Q^T: the left singular vectors of H are those of R^T (a small SVD)
        R = r_factor(H.T, overwrite=True)  # H is this function's own
    return path, m, r, R


def tail_plan(u: np.ndarray, *, n_rows: int, head: int | None = None) -> tuple[str, int, int]:
    """Which subspace :class:`Subspace` builds for the input ``u`` with ``n_rows`` block rows.

    Returns ``(path, k0, r)``: ``"free response"`` or ``"constant force"``
    when the force is constant from sample ``k0`` on for long enough (a third
    of the record and ~4 samples per row), else ``"MOESP"``; ``r`` the block
    rows it uses. ``head``: :func:`~physzeros.identify.discrete.input_head` of ``u``, when the
    caller knows it (a force that ends at 0: its tail starts there, without the scan).
    """
    N = u.size
    # the longest tail over which the force is constant: there the windows of the
    # record are free responses plus one fixed forced response (zero for a zero force)
    c = u[-1]
    if N >= 2 and u[-2] != c:  # the force changes at its last step (a persistent input): no scan
        k0 = N - 1
    elif head is not None and c == 0.0:  # the last sample that differs from 0 is the head's last
        k0 = head
    else:
        nz = np.flatnonzero(u != c)
        k0 = int(nz[-1]) + 1 if nz.size else 0
    L = N - k0
    # a short free tail takes fewer rows (each row needs ~4 samples of it); the
    # order search then stops at the rank they allow
    r_free = min(n_rows, L // 4 - 2)
    r = r_free if (L >= N // 3 and r_free >= 4) else n_rows
    if L >= max(N // 3, 4 * (r + 2)):
        return ("free response" if c == 0.0 else "constant force"), k0, r
    return "MOESP", k0, r


def _polynomial_basis(ncol: int) -> np.ndarray:
    """Orthonormal basis (ncol, 3) of 1, j, j^2 over ``ncol`` columns (read-only; computed once per ncol)."""
    P = _POLY.get(ncol)
    if P is None:
        jj = np.linspace(-1.0, 1.0, ncol)
        P, _ = np.linalg.qr(np.column_stack([np.ones(ncol), jj, jj * jj]))
        P.flags.writeable = False
        if len(_POLY) >= 256:  # records come in a few lengths; bound the cache all the same
            _POLY.clear()
        _POLY[ncol] = P
    return P


_POLY: dict[int, np.ndarray] = {}


def _project_out(H: np.ndarray, U: np.ndarray) -> np.ndarray:
    """H's rows projected orthogonal to the row space of U (rank from U U^T's eigenvalues, 1e-12)."""
    uu, su, _ = np.linalg.svd(U @ U.T, hermitian=True)
    keep = su > su[0] * 1e-12 if su[0] > 0 else np.zeros_like(su, dtype=bool)
    base = U.T @ uu[:, keep] / np.sqrt(su[keep])  # orthonormal basis of U's row space
    return H - (H @ base) @ base.T


def r_factor(A: np.ndarray, *, overwrite: bool = False, blocked: bool = False) -> np.ndarray:
    """R of ``A = QR`` for a tall ``A`` (LAPACK's dgeqrf on A's own Fortran-ordered memory, no Q).

    The lean twin of ``numpy.linalg.qr(A, mode="r")`` (equal up to rounding, tested):
    it skips numpy's copy into Fortran order, which costs as much as the
    factorisation at these sizes. ``overwrite``: ``A`` is the caller's temporary and a
    Fortran-ordered one is factorised in place (no copy at all; the same numbers).
    ``blocked``: LAPACK's dgeqrt instead (``_QRT_BLOCK`` columns per block, each panel by its
    recursive factorisation, dgeqrt3, rich in matrix products), the same Householder
    reflections in another order: the same R to rounding (tested), 0.6-0.7x dgeqrf's time on
    the small persistent-input start's 120-240 x 76 factor (dgeqrf's panels are matrix-vector work).
    """
    if blocked:
        qr, _, info = lapack.dgeqrt(min(_QRT_BLOCK, *A.shape), np.asfortranarray(A), overwrite_a=int(overwrite))
    else:
        qr, _, _, info = lapack.dgeqrf(np.asfortranarray(A), overwrite_a=int(overwrite))
    if info != 0:  # pragma: no cover - only for invalid arguments
        raise np.linalg.LinAlgError(f"QR factorisation failed with info = {info}")
    p = A.shape[1]
    return _triu(qr[:p, :p])


#: Columns per block of :func:`r_factor`'s ``blocked`` factorisation: on the 120-240 x 76 factor of the small
#: persistent-input start, wall us (best of 400, interleaved) dgeqrf 91 / 136 / 178 against 70 / 88 / 110 at 8,
#: 71 / 91 / 112 at 16, 78 / 99 / 124 at 32 (120 / 180 / 239 rows; OpenBLAS, one thread).
_QRT_BLOCK = 8


def _triu(a: np.ndarray) -> np.ndarray:
    """``numpy.triu(a)`` of a float 2-D array: numpy's own ``where`` with its mask, the mask made once per shape."""
    mask = _TRIU.get(a.shape)
    if mask is None:
        mask = _TRIU[a.shape] = np.tri(a.shape[0], a.shape[1], k=-1, dtype=bool)
        mask.flags.writeable = False
    return np.where(mask, np.zeros(1, a.dtype), a)


_TRIU: dict[tuple[int, ...], np.ndarray] = {}


def ls_shift(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Least-squares X of A X = B from the normal equations ``(A^T A) X = A^T B`` (A of orthonormal-like
    columns: the observability subspace's rows, condition ~1-10, so squared ~1e2: no precision lost at
    the 1e-9 rank gap); :func:`tls` where they are singular."""
    try:
        return _solve(A.T @ A, A.T @ B)
    except np.linalg.LinAlgError:
        return tls(A, B)


def tls(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Total-least-squares solution X of A X = B (TLS-ESPRIT; Roy & Kailath 1989)."""
    q = A.shape[1]
    _, _, Vh = _svd(np.hstack([A, B]))
    V = Vh.T
    V12, V22 = V[:q, q:], V[q:, q:]
    try:
        return -_solve(V22.T, V12.T).T
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, B, rcond=None)[0]
