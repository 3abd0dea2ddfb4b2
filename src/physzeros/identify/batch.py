r"""Identify many records at once: :func:`identify_many`, the batched twin of a loop of :func:`identify`.

A validation batch or a sweep's chunk holds many records of one model size.
Their lengths differ (each record spans two periods of its own slowest mode),
so their long arrays cannot be stacked; but the small matrices of the
subspace start have one size per model size: the triangular factor of the
Hankel matrix (one ``(2r+2, 2r+2)`` block per record, ``r`` block rows), the
shift-invariance (TLS-ESPRIT) problems at a rank ``q`` and the ``(q, q)``
eigenproblem of the poles. numpy's ``linalg`` runs a stack of such matrices
in one call, with the same LAPACK routine on each matrix as for one matrix,
so the results are the same bits. The RK4 angle inversion (Newton's method)
runs on all records' angles at once, each record stopping where it would
alone. The Gauss-Newton fit, the order choice, the pruning and the checks
then run record by record, from those starts, in the stages of
:func:`physzeros.identify.fit._identify` itself; where the warnings are
recorded (``caught``), its stages run apart, each over all records, so that
the small matrices between them stack too: the chosen fits' covariances (the
inverse of each scaled Jacobian's ``(p, p)`` triangle and its product with its
transpose, per parameter count ``p``) and the pruned fits' uncertainties (per
shape).

What runs batched, per group of records with equal factor sizes:

1. the SVD of each record's lean Hankel factor (``fit._ROWS_LEAN`` block
   rows; the singular values give the rank the lean start takes,
   :func:`physzeros.identify.fit._lean_free`);
2. the poles at that rank (two TLS SVDs, two solves, one eigen-decomposition
   per record, stacked);
3. the RK4 inversion of the flexible pole angles to frequencies;
4. with ``caught``, after every record's search: ``R^-1`` of each chosen fit's
   QR triangle (one dgesv stack), ``R^-1 R^-T`` (one matmul, syrk per matrix),
   the scaling (:func:`_covariances_many`); after every record's pruning, the
   unscaling of the covariances and the standard errors (:func:`_uncertainties_many`).

Whatever leaves that common path goes the single-record way with nothing
precomputed, inside the same call: a persistent input (its small subspace
comes first), a given order, a record without a rank gap (noise) or whose lean start
misses the precision floor (the full-size subspace then), a singular solve. The results equal a loop of
:func:`identify` bit for bit (tested), warnings included, in record order.

This module imports nothing that knows MJCF, M, K or MuJoCo.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Sequence

import numpy as np

from physzeros.cores import one_blas_thread
from physzeros.errors import IdentificationError, InputError
from physzeros.identify import discrete, fit, subspace
from physzeros.identify.fit import Identification
from physzeros.algebra.modal import ModalModel
from physzeros.algebra.integrators import canonical_integrator

__all__ = ["identify_many"]


def identify_many(
    records: Sequence,
    *,
    n_modes: int | None = None,
    rigid_body: bool | None = None,
    noise_floor: float | None = None,
    max_modes: int | None = None,
    errors: str = "raise",
    caught: list | None = None,
) -> list:
    r"""``[identify(u, y, dt, integrator=integrator, ...) for (u, y, dt, integrator) in records]``, batched.

    Parameters
    ----------
    records : sequence of (u, y, dt, integrator)
        Each as :func:`~physzeros.identify.identify` takes it: ``u`` (N,) in N,
        ``y`` (N,) in any displacement unit, ``dt`` in s, ``integrator`` a name
        of :data:`~physzeros.algebra.integrators.RECORD_INTEGRATORS`. Lengths,
        time steps and integrators may differ between records.
    n_modes, rigid_body, noise_floor, max_modes
        As in :func:`~physzeros.identify.identify`, the same for every record.
    errors : {"raise", "return"}
        What an :class:`~physzeros.errors.IdentificationError` of one record
        does: raise it (at the first such record, as the loop would), or stand
        in that record's place in the list (the others are identified all the
        same). An :class:`~physzeros.errors.InputError` always raises.
    caught : list, optional
        When given, each record's warnings are not issued but recorded: one
        list of :class:`warnings.WarningMessage` per record is appended to it,
        in record order (empty where nothing warned), so that a caller that
        does more per record can issue them in the loop's order. Without it
        the warnings are issued as the loop issues them.

    Returns
    -------
    list of Identification (or IdentificationError with ``errors="return"``)
        In the order of ``records``; equal to the loop's, bit for bit.

    Raises
    ------
    InputError
        A record that is not a 4-tuple, bad shapes, dt, integrator or option,
        or an unknown ``errors``.
    IdentificationError
        With ``errors="raise"``: the first record the identifier refuses.
    """
    if errors not in ("raise", "return"):
        raise InputError(f"errors must be 'raise' or 'return', got {errors!r}")
    records = list(records)
    out: list = [None] * len(records)
    todo: list[tuple[int, np.ndarray, np.ndarray, float, str, float | None]] = []
    extremes = _extremes(records)
    ext: list = []
    for i, r in enumerate(records):
        if not (isinstance(r, (tuple, list)) and len(r) == 4):
            raise InputError(f"record {i} must be a tuple (u, y, dt, integrator), got {type(r).__name__}")
        u, y, dt, integrator = r
        try:
            u, y, dt, nf = fit._validate(u, y, dt, integrator, n_modes, rigid_body, noise_floor, max_modes,
                                         extremes=extremes[i])
        except IdentificationError as exc:
            out[i] = exc  # raised at its turn below with errors="raise", as the loop would
            continue
        todo.append((i, u, y, dt, integrator, nf))
        ext.append(extremes[i])
    first_bad = next((i for i, e in enumerate(out) if e is not None), len(records))  # refused before any stage
    per: dict[int, list] = {}
    # without ``caught`` no catch_warnings at all: entering one resets the registry that shows a
    # repeated warning once, and the loop shows it once; with it, one for the whole batch, each
    # record's share of the log cut out after it (what a catch per record would hold)
    with contextlib.ExitStack() as stack:
        stack.enter_context(one_blas_thread)
        recs = [fit._scale(u, y, dt, integrator, nf, extremes=e) for (_, u, y, dt, integrator, nf), e in zip(todo, ext)]
        firsts = _first_starts(recs, n_modes, rigid_body, max_modes)
        if caught is None:
            for (i, u, y, dt, integrator, nf), rec, first in zip(todo, recs, firsts):
                if errors == "raise" and i > first_bad:
                    raise out[first_bad]
                try:
                    out[i] = fit._identify(u, y, dt, integrator, n_modes, rigid_body, nf, max_modes, rec=rec,
                                           lean=first)
                except IdentificationError as exc:
                    if errors == "raise":
                        raise
                    out[i] = exc
        else:
            log = stack.enter_context(warnings.catch_warnings(record=True))
            warnings.simplefilter("always")
            _staged(todo, recs, firsts, out, per, log, first_bad, errors, n_modes, rigid_body, max_modes)
    if errors == "raise" and first_bad < len(records):
        raise out[first_bad]
    if caught is not None:
        caught.extend(per.get(i, []) for i in range(len(records)))
    return out


def _extremes(records: list) -> list:
    """``(u.min(), u.max(), y.min(), y.max(), count_nonzero(y == y.max()), count_nonzero(y == y.min()))`` of each
    record whose ``u`` and ``y`` are float 1-D arrays of one nonzero length (None for the others:
    :func:`~physzeros.identify.fit._validate` finds them), by one ``reduceat`` each over the records'
    concatenation: a minimum or maximum is exact in any order, NaN propagating as in ``u.min()``, so each is
    the same value (tested), and a count is a count."""
    out: list = [None] * len(records)
    idx = [i for i, r in enumerate(records)
           if isinstance(r, (tuple, list)) and len(r) == 4 and type(r[0]) is np.ndarray and type(r[1]) is np.ndarray
           and r[0].dtype == np.float64 and r[1].dtype == np.float64 and r[0].ndim == 1 and r[0].shape == r[1].shape
           and r[0].size]
    if not idx:
        return out
    sizes = [records[i][0].size for i in idx]
    starts = np.cumsum(sizes) - sizes
    U = np.concatenate([records[i][0] for i in idx])
    Y = np.concatenate([records[i][1] for i in idx])
    ylo, yhi = np.minimum.reduceat(Y, starts), np.maximum.reduceat(Y, starts)
    # how many samples sit at each record's maximum and minimum (fit._validate's first test of clipping)
    at_hi = np.add.reduceat(Y == np.repeat(yhi, sizes), starts)
    at_lo = np.add.reduceat(Y == np.repeat(ylo, sizes), starts)
    cols = (np.minimum.reduceat(U, starts), np.maximum.reduceat(U, starts), ylo, yhi, at_hi.tolist(), at_lo.tolist())
    for j, i in enumerate(idx):
        out[i] = tuple(c[j] for c in cols)
    return out


def _staged(todo: list, recs: list, firsts: list, out: list, per: dict, log: list, first_bad: int, errors: str,
            n_modes, rigid_body, max_modes) -> None:
    """:func:`physzeros.identify.fit._identify` of each record in ``todo`` into ``out``, its stages apart: every
    record's search (:func:`~physzeros.identify.fit._searched`), the chosen fits' covariances in stacks
    (:func:`_covariances_many`), every record's pruning (:func:`~physzeros.identify.fit._pruned`), the
    uncertainties in stacks (:func:`_uncertainties_many`), then every record's checks, diagnosis and result
    (:func:`~physzeros.identify.fit._concluded`).

    Each record's warnings (its stages', in that order) go from ``log`` into ``per``; whatever a record's
    stage raises is raised (or, an IdentificationError with ``errors="return"``, stands in its place) at
    its turn in the last pass, as the loop raises it: the records before it finished, none after it.
    """
    states: dict[int, fit._Searched] = {}
    pruned: dict[int, fit._Pruned] = {}
    raised: dict[int, Exception] = {}

    def run(i: int, step, *args, **kwargs):
        """One record's stage: its value (None where it raised: kept for the record's turn), its warnings logged."""
        start = len(log)
        try:
            return step(*args, **kwargs)
        except Exception as exc:  # any error: raised again at its record's turn below
            raised[i] = exc
            return None
        finally:
            if len(log) > start:
                per.setdefault(i, []).extend(log[start:])

    for (i, u, y, dt, integrator, nf), rec, first in zip(todo, recs, firsts):
        if errors == "raise" and i > first_bad:
            break  # the loop raises there
        st = run(i, fit._searched, u, y, dt, integrator, n_modes, rigid_body, nf, max_modes, rec=rec, lean=first)
        if st is not None:
            states[i] = st
    covs = _stacked(log, _covariances_many, states)
    for i, st in states.items():
        pr = run(i, fit._pruned, st, covs.get(i))
        if pr is not None:
            pruned[i] = pr
    uncs = _stacked(log, _uncertainties_many, pruned, states)
    for i, u, y, dt, integrator, nf in todo:
        if errors == "raise" and i > first_bad:
            raise out[first_bad]
        if i not in raised:
            st, pr = states[i], pruned[i]
            unc = uncs.get(i)
            if unc is None:
                unc = run(i, fit._uncertainty, st.rec, pr.fit, pr.cov_s2)
            if i not in raised:
                out[i] = run(i, fit._concluded, st, pr, unc, y, dt, integrator, max_modes, nf, stacklevel=5)
        if i in raised:
            exc = raised[i]
            if errors == "raise" or not isinstance(exc, IdentificationError):
                raise exc
            out[i] = exc


def _stacked(log: list, step, *args) -> dict:
    """``step(*args)``, a stage stacked over the records (a dict by record); empty where it warned: a warning
    there belongs to no record's turn, so none is kept and each record computes its own, warning in its turn."""
    start = len(log)
    got = step(*args)
    if len(log) > start:
        del log[start:]
        return {}
    return got


def _covariances_many(states: dict) -> dict:
    """:func:`physzeros.identify.fit._covariance` of each state's chosen fit (by the state's key), the small
    algebra of the fits with one parameter count in stacks: each fit's Jacobian, its column scaling and the
    QR triangle of the scaled Jacobian as there, record by record (their lengths differ); then ``R^-1`` of
    every triangle in one stacked solve (numpy's gufunc runs LAPACK's dgesv on each matrix, as for one),
    ``R^-1 R^-T`` in one ``matmul`` (its loop calls BLAS on each matrix with the single product's operands,
    syrk), the scaling and ``s^2`` elementwise: the same bits (tested).

    Left out (the record computes its own at its turn, with the fallbacks and warnings): a fit with its own
    QR factor, a failed factor, a stack with a singular triangle, and any floating-point exception on the
    way (here they raise: nothing warns outside a record's turn).
    """
    out: dict = {}
    groups: dict[int, list] = {}
    with np.errstate(all="raise"):
        for i, st in states.items():
            f = st.chosen
            if f.fac is not None:
                continue  # the covariance from the fit's own factor, record by record
            n = st.rec.N
            p = f.n_cols
            try:
                s2 = f.rss / max(n - p, 1) + fit._rounding_floor2(n)  # fit._covariance's
                J = f.J
                sc = fit._column_norms(J)
                A = J / sc
            except FloatingPointError:
                continue
            groups.setdefault(p, []).append((i, f, n, s2, sc, A))
        for p, items in groups.items():
            tops = _r_tops([it[5] for it in items])  # each R's rows, in place (fit._r_of's factorisation)
            kept = [(it, t) for it, t in zip(items, tops) if t is not None]
            if not kept:
                continue
            try:
                R = np.stack([t for _, t in kept])
                R = np.where(fit._tri_mask(p, p), np.zeros(1), R)  # fit._r_of's triangle, every matrix at once
                Ri = np.linalg.solve(R, fit._eye(p))
                S = np.matmul(Ri, Ri.transpose(0, 2, 1))
                sc = np.stack([it[4] for it, _ in kept])
                s2 = np.array([it[3] for it, _ in kept])
                C = S / (sc[:, :, None] * sc[:, None, :]) * s2[:, None, None]
                for ((i, f, n, s2i, _, _), _), cov in zip(kept, C):
                    if f.rss <= (fit._ROUNDING_REGIME**2) * float(f.scale2):
                        cov = cov * n  # a residual at rounding level counts as ~1 sample (fit._covariance's)
                    out[i] = (cov, s2i)
            except (np.linalg.LinAlgError, FloatingPointError):  # a singular triangle: record by record
                for it, _ in kept:
                    out.pop(it[0], None)
    return out


def _r_tops(As: list) -> list:
    """The first ``n`` rows of each (m, n) float array after :func:`physzeros.identify.fit._r_of`'s factorisation
    of it in place (numpy's geqrf gufunc, under its floating-point policy, once for all), the triangle and the
    reflectors' rows above it (None where the factorisation failed, or m < n: fit._r_of itself then)."""
    out: list = [None] * len(As)
    if not fit._QR_GUFUNC:
        return out
    with subspace._linalg_errstate():
        for j, A in enumerate(As):
            m, n = A.shape
            if A.dtype != np.float64 or m < n:
                continue
            try:
                fit._gufuncs.qr_r_raw(A, signature="d->d")
            except FloatingPointError:
                continue
            out[j] = A[:n, :]
    return out


def _uncertainties_many(pruned: dict, states: dict) -> dict:
    """:func:`physzeros.identify.fit._uncertainty` of each pruned fit with its covariance (by key), the fits of
    one shape (flexible modes, rigid-body mode, no offset) in stacks: every operation elementwise, or a sum
    over each record's own rows whose order numpy keeps in a stack (the same bits, tested); the model of each
    record made as there. Left out (computed at its turn): a fit with an offset or without its covariance,
    and a group where a floating-point exception occurs."""
    out: dict = {}
    groups: dict[tuple[int, int], list[int]] = {}
    for i, pr in pruned.items():
        if pr.cov_s2 is not None and not pr.fit.offset:
            groups.setdefault((pr.fit.omegas.size, int(pr.fit.rigid)), []).append(i)
    for (k, nr), idx in groups.items():
        n = nr + k
        K = len(idx)
        fits = [pruned[i].fit for i in idx]
        try:
            with np.errstate(all="raise"):
                ratio = np.array([states[i].rec.yscale / states[i].rec.uscale for i in idx])
                om = np.zeros((K, n))
                if k:
                    om[:, nr:] = np.stack([f.omegas for f in fits])
                res = np.stack([f.alpha[:n] for f in fits]) * ratio[:, None]
                scale = np.ones((K, k + n))  # ones for the omegas, each record's unit ratio for the residues
                scale[:, k:] = ratio[:, None]
                C = np.zeros((K, 2 * n, 2 * n))
                C[:, nr:, nr:] = np.stack([pruned[i].cov_s2[0] for i in idx]) * (scale[:, :, None] * scale[:, None, :])
                d = C.diagonal(axis1=1, axis2=2)
                omega_std = np.sqrt(np.maximum(d[:, :n], 0.0))
                residue_std = np.sqrt(np.maximum(d[:, n:], 0.0))
                sums = C[:, n:, n:].sum(axis=(1, 2))
                denoms = np.abs(res).sum(axis=1)
                for j, i in enumerate(idx):
                    sum_std = float(np.sqrt(max(sums[j], 0.0)))
                    denom = float(denoms[j]) or 1.0
                    degree_rtol = max(fit._Z_DEGREE * sum_std / denom, 100 * fit._EPS)
                    out[i] = fit._Uncertainty(ModalModel._trusted(om[j], res[j]), C[j], omega_std[j], residue_std[j],
                                              float(degree_rtol), float(pruned[i].cov_s2[1]), None, None)
        except FloatingPointError:
            for i in idx:
                out.pop(i, None)
    return out


def _first_starts(recs: list, n_modes, rigid_body, max_modes) -> list:
    """The lean first ``_Starts`` of each record that takes one first (a free response or a constant
    force's tail, automatic order: :func:`physzeros.identify.fit._lean_free`), built in stacks; None for
    the others."""
    firsts: list = [None] * len(recs)
    if n_modes is not None:
        return firsts  # a given order makes no jump: the loop's way
    rigid = True if rigid_body is None else bool(rigid_body)
    parts: dict[tuple, list] = {}
    for j, rec in enumerate(recs):
        _, _, n0 = fit._orders(rec, n_modes, max_modes)
        if subspace.tail_plan(rec.us, n_rows=fit._rows(rec, fit._Starts.rows_for(n0)), head=rec.head)[0] == "MOESP":
            continue  # a persistent input tries its small subspace first
        try:
            path, m, r, R = subspace._factor(rec.us, rec.ys, n_rows=fit._rows(rec, fit._ROWS_LEAN), offset=rec.offset,
                                             lq=True, window=24, head=rec.head)
        except (np.linalg.LinAlgError, IdentificationError):
            continue  # the loop's way raises what it raises
        if path == "MOESP":
            continue  # the lean start takes no persistent input (the loop's way returns at once)
        parts.setdefault(R.shape, []).append((j, path, m, r, R))
    subs: dict[int, subspace.Subspace] = {}
    for group in parts.values():
        try:
            Us, ss, _ = np.linalg.svd(np.stack([R.T for *_, R in group]))
        except np.linalg.LinAlgError:  # pragma: no cover - SVD failure on finite data is rare
            continue
        for (j, path, m, r, _), U, s in zip(group, Us, ss):
            subs[j] = subspace.Subspace.from_svd(recs[j].N, path, m, r, U, s, ls=True)
    for j, sub in subs.items():
        firsts[j] = fit._Starts(recs[j], 0, grow=False, sub=sub)
    _prefill_poles(recs, firsts)
    _prefill_columns(recs, firsts, rigid)
    return firsts


def _prefill_columns(recs: list, firsts: list, rigid: bool) -> None:
    """The columns ``(Phi, dPhi)`` at each record's lean start (the fit's first evaluation), into its
    ``_Starts.first``: the modes' :func:`~physzeros.identify.discrete._modal_form` of all records of one
    integrator in one elementwise call (the same bits as record by record), the responses record by record."""
    todo: dict[str, list] = {}
    for j, st in enumerate(firsts):
        if st is None or len(st.flex) != 1:
            continue
        ((q, w),) = st.flex.items()
        rec = recs[j]
        if w.size != q // 2 or w.size == 0 or not discrete.complex_form(w, rec.dt, rec.kind):
            continue  # _lean_free does not fit from it, or the general way computes its columns
        todo.setdefault(rec.kind, []).append((j, w))
    for kind, items in todo.items():
        W = np.concatenate([w for _, w in items])
        DT = np.repeat([recs[j].dt for j, _ in items], [w.size for _, w in items])  # each mode its record's dt
        p, dp, r, dr = discrete._modal_form(W, DT, kind, kind)
        at = 0
        forms = []
        for j, w in items:
            b = at + w.size
            forms.append((p[at:b], dp[at:b], r[at:b], dr[at:b]))
            at = b
        tails = _free_responses_many(forms, [recs[j] for j, _ in items])
        for (j, w), form, h_dh in zip(items, forms, tails):
            rec = recs[j]
            if h_dh is None:
                h_dh = discrete.responses_of_modal_form(form, rec.us, rec.head, True)
            firsts[j].first[(rigid, w.tobytes())] = rec.stacked(h_dh, rigid)


#: :func:`_free_responses_many` stacks records whose lengths are within this factor of the group's shortest.
_STACK_LENGTH_RATIO = 1.25


def _free_responses_many(forms: list, recs: list) -> list:
    """``discrete.responses_of_modal_form(form, rec.us, rec.head, True)`` of each record whose force ends
    early (the free tail's path, ``0 < head <= _HEAD_MAX < N``), the records of one head in one stack of
    their modes (padded to the longest record; every operation elementwise or a running product along a
    row, so each row's numbers are its record's alone: the same bits, tested); None for the others.

    Each record's ``(h, dh)`` is a C-ordered copy of its rows, as the one-record path makes them.
    """
    out: list = [None] * len(forms)
    by_head: dict[int, list[int]] = {}
    for i, rec in enumerate(recs):
        if 0 < rec.head <= discrete._HEAD_MAX and rec.us.size > rec.head and forms[i][0].size:
            by_head.setdefault(rec.head, []).append(i)
    stacks = []
    for head, idx in by_head.items():  # records of similar lengths together (little padding)
        idx.sort(key=lambda i: recs[i].us.size)
        while idx:
            top = _STACK_LENGTH_RATIO * recs[idx[0]].us.size
            k = next((k for k, i in enumerate(idx) if recs[i].us.size > top), len(idx))
            stacks.append((head, idx[:k]))
            idx = idx[k:]
    for head, idx in stacks:
        p, dp, r, dr = (np.concatenate([forms[i][k] for i in idx]) for k in range(4))
        sizes = [forms[i][0].size for i in idx]
        # each mode's row of its record's head (the same values as broadcasting it per record)
        U = np.repeat(np.stack([recs[i].us[:head] for i in idx]), sizes, axis=0)
        Ns = [recs[i].us.size for i in idx]
        N = max(Ns)
        n = p.size
        # discrete._free_tail on the stack: the head's recursion, then the free tail's running products
        # (each product with its operands in the one-record order, written into its place: no temporaries)
        g = np.empty((n, N), dtype=complex)
        g2 = np.empty_like(g)
        gk = np.zeros(n, dtype=complex)
        g2k = np.zeros(n, dtype=complex)
        for k in range(head):
            g[:, k] = gk
            g2[:, k] = g2k
            g2k = p * g2k + gk
            gk = p * gk + U[:, k]
        P = np.empty((n, N - head), dtype=complex)
        P[:, 0] = 1.0
        P[:, 1:] = p[:, None]
        np.cumprod(P, axis=1, out=P)
        np.multiply(gk[:, None], P, out=g[:, head:])
        np.multiply(g2k[:, None], P, out=g2[:, head:])
        if N - head > 1:
            jj = np.arange(1, N - head)
            jg = np.multiply(jj, gk[:, None])
            np.multiply(jg, P[:, :-1], out=jg)
            np.add(g2[:, head + 1 :], jg, out=g2[:, head + 1 :])
        # discrete.responses_of_modal_form's combination in one complex buffer: r g, then dr g + (r dp) g2
        # (g2's own memory takes its product: it is read no more)
        t = np.multiply(r[:, None], g)
        h = np.multiply(t.real, 2.0)
        np.multiply(dr[:, None], g, out=t)
        np.multiply((r * dp)[:, None], g2, out=g2)
        np.add(t, g2, out=t)
        dh = np.multiply(t.real, 2.0)
        at = 0
        for i, m, Ni in zip(idx, sizes, Ns):
            out[i] = (np.ascontiguousarray(h[at : at + m, :Ni]), np.ascontiguousarray(dh[at : at + m, :Ni]))
            at += m
    return out


def _prefill_poles(recs: list, firsts: list) -> None:
    """Poles and flexible starts at each record's lean rank (:func:`physzeros.identify.fit._lean_rank`),
    stacked by (rows, rank), into its ``_Starts``."""
    groups: dict[tuple[int, int], list[int]] = {}
    for j, st in enumerate(firsts):
        if st is None:
            continue
        q = fit._lean_rank(st.sub)
        if q is not None:
            groups.setdefault((st.sub.U.shape[0], q), []).append(j)
    flex_todo: list[tuple[int, int, np.ndarray]] = []
    for (_, q), js in groups.items():
        subs = [firsts[j].sub for j in js]
        poles = _poles_many(subs, q)
        ok = [(j, sub, pq) for j, sub, pq in zip(js, subs, poles) if pq is not None]  # (None: the loop's way,
        for j, sub, pq in ok:  # a singular solve takes its fallback there)
            sub._poles[q] = pq
        if not ok:
            continue
        # fit._flexible_start's angles of every record at once: fit._modes_from_poles's flexible angles
        # (not within the rigid-body turn, in (0, pi)), ascending, those below 1.5; the same comparisons
        # on the same values, each record's kept angles sorted within its own row (the others to its end)
        theta = np.stack([pq[0] for _, _, pq in ok])
        N = np.array([float(recs[j].N) for j, _, _ in ok])
        keep = ~(np.abs(theta) * N[:, None] < fit._RIGID_TURN) & (theta > 0) & (theta < np.pi)
        rows = np.sort(np.where(keep, theta, np.inf), axis=1)
        for (j, _, _), row, n in zip(ok, rows, (rows < 1.5).sum(axis=1).tolist()):
            flex_todo.append((j, q, row[:n]))
    for (j, q, _), w in zip(flex_todo, _omegas_many([(f, recs[j].dt, recs[j].integrator) for j, q, f in flex_todo])):
        firsts[j].flex[q] = w


def _ls_many(A: np.ndarray, B: np.ndarray) -> np.ndarray | None:
    """:func:`physzeros.identify.subspace.ls_shift` of a stack of problems ``A[i] X = B[i]``: the products
    ``A[i].T @ A[i]`` and ``A[i].T @ B[i]`` in one ``matmul`` each (its loop calls BLAS on each matrix with
    the pointers, strides and routine of the single-record 2-D product, syrk for the first, so the same
    bits: tested), the normal equations solved in one stack (None when one is singular: then each record
    computes its own, with the fallback)."""
    At = A.transpose(0, 2, 1)
    try:
        return np.linalg.solve(np.matmul(At, A), np.matmul(At, B))
    except np.linalg.LinAlgError:
        return None


def _poles_many(subs: list, q: int) -> list:
    """``sub.poles(q)`` of least-squares subspaces with one row count, stacked; an entry is None where one solve
    of that stack is singular (then the record computes its own, with the fallbacks)."""
    r = subs[0].r
    # the records' U (each C-ordered, as one record's SVD gives it) in one C-ordered stack: each slice
    # ``G[i]`` has the strides of ``subs[i].U[:, :q]``
    G = np.stack([s.U for s in subs])[:, :, :q]
    Pm = _ls_many(G[:, :r], G[:, 1 : r + 1])
    P1 = _ls_many(G[:, : r + 1], G[:, r + 1 :])
    if Pm is None or P1 is None:
        return [None] * len(subs)
    mus, Vs = np.linalg.eig(np.swapaxes(Pm, 1, 2))  # the stack's gufunc: complex results for every matrix
    out: list = [None] * len(subs)
    real = (mus.imag == 0.0).all(axis=1)
    for i in np.flatnonzero(real):  # numpy.linalg.eig returns real arrays for a matrix with real eigenvalues alone
        out[i] = subspace._angles(mus[i].real, Vs[i].real, P1[i], subs[i].m)
    idx = np.flatnonzero(~real)
    if idx.size:
        try:  # the rough poles' products and solves in one stack each (the matmul as _ls_many's)
            X = np.linalg.solve(Vs[idx], np.matmul(P1[idx].transpose(0, 2, 1), Vs[idx]))
        except np.linalg.LinAlgError:
            X = None
        if X is None:
            for i in idx:
                out[i] = subspace._angles(mus[i], Vs[i], P1[i], subs[i].m)
        else:
            m = np.array([float(subs[i].m) for i in idx])[:, None]
            theta = subspace._branches(mus[idx], X.diagonal(axis1=1, axis2=2), m)
            mods = np.abs(mus[idx])
            roots: dict[int, np.ndarray] = {}  # the m-th roots of the records of one m in one power (a scalar
            for mi in {subs[i].m for i in idx}:  # exponent, elementwise on each row: the bits of a row alone)
                rows = m[:, 0] == float(mi)
                roots[mi] = mods[rows] ** (1.0 / mi)
            at = dict.fromkeys(roots, 0)
            for k, i in enumerate(idx):
                mi = subs[i].m
                out[i] = (theta[k], roots[mi][at[mi]])
                at[mi] += 1
    return out


def _omegas_many(items: list) -> list[np.ndarray]:
    """``omegas_from_angles(theta, dt, integrator=...)`` for each ``(theta, dt, integrator)``: the RK4
    records' Newton iterations all at once (:func:`_newton_rk4_flat`), their caps and their division by
    each record's dt elementwise on the concatenation (each record's slice of it: the same bits as alone);
    the others one by one."""
    out: list = [None] * len(items)
    rk4 = []
    for k, (th, dt, integrator) in enumerate(items):
        if canonical_integrator(integrator) == "rk4" and th.size:
            rk4.append(k)
        else:
            out[k] = discrete.omegas_from_angles(th, dt, integrator=integrator)
    if rk4:
        x_hi = discrete._X_MAX_RK4
        cap = discrete._angle_rk4(np.array([x_hi]))[0]
        sizes = [items[k][0].size for k in rk4]
        th = np.minimum(np.abs(np.concatenate([np.asarray(items[k][0], dtype=float) for k in rk4])), cap)
        w = np.abs(_newton_rk4_flat(th, sizes, x_hi)) / np.repeat([float(items[k][1]) for k in rk4], sizes)
        at = 0
        for k, m in zip(rk4, sizes):
            out[k] = w[at : at + m]
            at += m
    return out


def _newton_rk4_many(ths: list[np.ndarray], x_hi: float) -> list[np.ndarray]:
    """``discrete._newton_rk4(th, x_hi)`` for each (non-empty) ``th``: :func:`_newton_rk4_flat` of their
    concatenation, cut into records."""
    sizes = [t.size for t in ths]
    x = _newton_rk4_flat(np.concatenate(ths), sizes, x_hi)
    cuts = np.cumsum(sizes)[:-1]
    return [part.copy() for part in np.split(x, cuts)]


def _newton_rk4_flat(th: np.ndarray, sizes: list, x_hi: float) -> np.ndarray:
    """``discrete._newton_rk4`` of each record's (non-empty) angles, the records' ``sizes`` consecutive in ``th``,
    on the one array: the results in the same places.

    Each record keeps its own stopping rule: it stops at the first iteration
    where all its iterates are fixed (or their steps below 1e-16 of them), or
    where all repeat the iterate two back (a 2-cycle: the parity of the last
    iteration decides), else after ``_NEWTON_RK4`` iterations; the iterates
    of the others do not matter to it (every operation is elementwise).
    """
    n_rec = len(sizes)
    ends = np.cumsum(sizes)
    starts = ends - np.asarray(sizes)
    x = th.copy()
    prev = None
    res = np.empty_like(th)
    active = np.ones(n_rec, dtype=bool)
    n_iter = discrete._NEWTON_RK4
    for it in range(n_iter):
        x2 = x * x
        re = 1.0 - x2 / 2.0 + x2 * x2 / 24.0
        im = x - x2 * x / 6.0
        d = (re * (1.0 - x2 / 2.0) - im * (-x + x2 * x / 6.0)) / (re * re + im * im)
        step = (discrete._angle_rk4(x) - th) / d
        x_new = np.clip(x - step, 0.0, x_hi)
        fixed = np.logical_and.reduceat(x_new == x, starts) | np.logical_and.reduceat(
            np.abs(step) <= 1e-16 * np.maximum(np.abs(x_new), 1e-300), starts)
        cyc = np.logical_and.reduceat(x_new == prev, starts) if prev is not None else np.zeros(n_rec, dtype=bool)
        for k in np.flatnonzero(active & (fixed | cyc)):
            a, b = starts[k], ends[k]
            res[a:b] = x_new[a:b] if fixed[k] or (n_iter - 1 - it) % 2 == 0 else x[a:b]
            active[k] = False
        if not active.any():
            break
        prev, x = x, x_new
    for k in np.flatnonzero(active):
        res[starts[k] : ends[k]] = x[starts[k] : ends[k]]
    return res

