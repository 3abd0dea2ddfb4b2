"""Compare two modal models: the analytic one and an identification of it (pure numpy/scipy).

:func:`compare` matches the modes one to one, the zeros with multiplicity, and
the structures, and holds each error to ``max(base tolerance, sigmas *
standard error)``: noise-free records meet the base tolerances by orders of
magnitude, noisy ones are judged against their own uncertainty. A model whose
structure the uncertainty cannot decide (moving an identified parameter by
``sigmas`` standard errors changes it, or the analytic model sits on a special
value of alpha_v) is flagged ``near_boundary`` and judged on its zeros, not on a
type flip.

Nothing here knows MJCF, M or K, or how the record was made: the experiment
around it is :mod:`physzeros.validate.experiment`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from physzeros.algebra.matching import match_zeros
from physzeros.algebra.modal import (
    ORIGIN,
    OMEGA_RTOL,
    RESIDUE_RTOL,
    ModalModel,
    S_roots_of,
    S_roots_rows,
    classify_roots,
    structure_of_roots,
)
from physzeros.algebra.paper import PaperView, structure_name
from physzeros.identify import Identification

__all__ = ["Tolerances", "ValidationErrors", "Comparison", "compare", "compare_many"]

#: A paper system this close (relative margin) to a special value of alpha_v is on it.
_ON_SPECIAL_MARGIN = 1e-6


@dataclass(frozen=True)
class Tolerances:
    """What "agree" means.

    Attributes
    ----------
    omega : float
        Relative error of each frequency (a rigid-body mode: against the largest).
    residue : float
        Error of each residue relative to the largest ``|residue|``.
    zeros : float
        Relative error of each zero.
    sigmas : float
        An error within this many standard errors also agrees (noisy records).

    The base values sit three orders of magnitude above what noise-free RK4
    records give (1e-9 / 1e-8, see ``scripts/bench_identify.py``) and far below
    what a changed spring does (a 1 % stiffness change moves a frequency by 0.5 %).
    """

    omega: float = 1e-6
    residue: float = 1e-5
    zeros: float = 1e-5
    sigmas: float = 6.0


@dataclass(frozen=True)
class ValidationErrors:
    """Largest errors, identified vs analytic (inf when the counts differ).

    Attributes
    ----------
    omega : float
        max relative error of the frequencies.
    residue : float
        max residue error relative to the largest analytic ``|residue|``.
    zeros : float
        max relative error of the zeros (0 when neither side has zeros).
    """

    omega: float
    residue: float
    zeros: float

    def to_dict(self) -> dict:
        return {"omega": self.omega, "residue": self.residue, "zeros": self.zeros}


@dataclass(frozen=True)
class Comparison:
    """The outcome of comparing an analytic modal model with an identification.

    Attributes
    ----------
    errors : ValidationErrors
    thresholds : ValidationErrors
        The limits the errors were held to (base tolerance or uncertainty, whichever is larger).
    analytic_structure, identified_structure : tuple of str
    structure_agrees : bool
    closed_form_agrees : bool or None
        The paper's closed form equals the roots of N(S) (analytic side; None when not a paper system).
    near_boundary : bool
        The structure is within the uncertainty of a change.
    agree : bool
        Every error within its limit, the structures equal (or near a
        boundary), and nothing undecided.
    reasons : tuple of str
        The errors beyond their limits and the differences (empty when none).
    undecided : tuple of str
        What the identification's precision cannot decide: a zero pair at the
        origin on one side matched by a pair of another type on the other
        within ``sigmas`` standard errors (or the zero tolerance) of it; a zero
        accepted only because its uncertainty exceeds its own size.
    """

    errors: ValidationErrors
    thresholds: ValidationErrors
    analytic_structure: tuple[str, ...]
    identified_structure: tuple[str, ...]
    structure_agrees: bool
    closed_form_agrees: bool | None
    near_boundary: bool
    agree: bool
    reasons: tuple[str, ...] = field(default=())
    undecided: tuple[str, ...] = field(default=())


def compare(
    truth: ModalModel,
    identification: Identification,
    *,
    paper: PaperView | None = None,
    tolerances: Tolerances = Tolerances(),
    minimal: ModalModel | None = None,
) -> Comparison:
    """Compare the analytic modal model ``truth`` with ``identification``.

    Parameters
    ----------
    truth : ModalModel
        The analytic side (its minimal form is compared).
    identification : Identification
        The identified side, with its standard errors.
    paper : PaperView, optional
        The paper's view of ``truth`` when it is a paper system: its closed
        form is checked against the roots, and a model on a special value of
        alpha_v is near a boundary.
    tolerances : Tolerances
        What counts as agreement.
    minimal : ModalModel, optional
        ``truth.minimal()``, when the caller has it already (not computed again).

    Returns
    -------
    Comparison
    """
    return _compare(truth, identification, paper, tolerances, minimal)


def compare_many(truths, identifications, *, papers, tolerances: Tolerances = Tolerances(), minimals=None) -> list:
    """:func:`compare` of each ``(truth, identification, paper)``, the perturbation moves of all of them solved at once.

    The identified models' moves by their standard errors (the zeros'
    uncertainty, the structure's) are a few dozen small N(S) per record; here
    every record's go through one batch
    (:func:`~physzeros.algebra.modal.S_roots_rows`), the same bits as each
    move's own solve, so each result equals :func:`compare`'s (tested).

    Parameters
    ----------
    truths, identifications, papers : sequences of one length
        As :func:`compare`'s ``truth``, ``identification`` and ``paper``.
    tolerances : Tolerances
    minimals : sequence of ModalModel or None, optional
        Each truth's minimal form, when the caller has it.

    Returns
    -------
    list
        One :class:`Comparison` per record, or the
        :class:`~physzeros.errors.PhyszerosError` its comparison raised.
    """
    from physzeros.errors import PhyszerosError

    identifications = list(identifications)
    minimals = [None] * len(identifications) if minimals is None else list(minimals)
    std_roots, st_roots, own_roots, unbounded = _moves_solved(identifications, tolerances.sigmas)
    # the zeros' standard errors of every record whose own roots and moves the batch solved, at once
    stds = _zero_stds([None if S is None or unb else S for S, unb in zip(own_roots, unbounded)], std_roots)
    moved = _structures_moved(own_roots, st_roots)
    # the modes' errors of the records whose truth's minimal form the caller gave, at once
    modes = (_mode_errors_many(minimals, identifications, tolerances) if MODES_AT_ONCE
             else [None] * len(identifications))
    out: list = []
    for truth, ident, paper, minimal, sd, st, own, zstd, flip, mode in zip(
            truths, identifications, papers, minimals, std_roots, st_roots, own_roots, stds, moved, modes):
        try:
            out.append(_compare_lean(truth, ident, paper, tolerances, minimal, sd, st, own, zstd, flip, mode))
        except PhyszerosError as exc:
            out.append(exc)
    return out


#: Whether :func:`compare_many` computes the modes' errors of its records at once (:func:`_mode_errors_many`);
#: False: each record's :func:`_mode_errors_lean`, the twin.
MODES_AT_ONCE = True


def _mode_errors_many(trues: list, identifications: list, tol: Tolerances) -> list:
    """:func:`_mode_errors_lean` (its twin, tested) of many records at once: per record ``(e_w, e_r, t_w, t_r,
    reasons)``, or None for a record left to it.

    ``trues[r]``: record r's true minimal form (None: left). The records whose models have n modes on both
    sides (n >= 1, finite, the standard errors of that shape) are stacked: the pairing :func:`_nearest_match`
    decides (each distance the same difference and abs, the same margin against the largest, which a stack's
    distances below 1e300 keep from overflowing in the twin's sum), then each error and limit by the twin's
    operations elementwise (its ``max(a, b)`` as ``where(b > a, b, a)``, its first maximum as ``argmax``'s). A
    record whose pairing is not decided so, or with a value not finite, or tolerances not Python floats, is
    left (the twin then answers, or hands it on as it does)."""
    out: list = [None] * len(trues)
    if not all(type(x) is float for x in (tol.omega, tol.residue, tol.sigmas)):
        return out
    if not (tol.omega > 0 and tol.residue > 0 and tol.zeros > 0 and 0 < tol.sigmas < math.inf):
        return out  # _compare_lean hands such tolerances to the twin
    groups: dict[int, list[int]] = {}
    for r, (true, ident) in enumerate(zip(trues, identifications)):
        if true is None:
            continue
        n = true.n_modes
        if (n and ident.model.n_modes == n and np.shape(ident.omega_std) == (n,)
                and np.shape(ident.residue_std) == (n,)):
            groups.setdefault(n, []).append(r)
    for n, recs in groups.items():
        ids = [identifications[r] for r in recs]
        tw = np.array([trues[r].omegas for r in recs])
        ta = np.array([trues[r].residues for r in recs])
        gw = np.array([i.model.omegas for i in ids])
        ga = np.array([i.model.residues for i in ids])
        sw = np.array([i.omega_std for i in ids], dtype=float)
        sa = np.array([i.residue_std for i in ids], dtype=float)
        R = len(recs)
        with np.errstate(all="ignore"):
            cost = np.abs(gw[:, :, None] - tw[:, None, :])  # cost[r, i, j] = |gw_i - tw_j|, as the twin's
            top = np.max(cost.reshape(R, -1), axis=1)
            ok = np.all(np.isfinite(cost.reshape(R, -1)), axis=1) & (top <= 1e300)
            if n == 1:
                perm = np.zeros((R, 1), dtype=int)
            else:
                best = np.min(cost, axis=2)
                perm = np.argmin(cost, axis=2)  # the first nearest, as list.index
                ties = ((cost - best[:, :, None]) <= (_MATCH_MARGIN * top)[:, None, None]).sum(axis=2)
                ok &= np.all(ties <= 1, axis=1) & np.all(np.sort(perm, axis=1) == np.arange(n), axis=1)
            ok &= np.all(np.isfinite(sw), axis=1) & np.all(np.isfinite(sa), axis=1) & np.all(np.isfinite(ga), axis=1)
            w_max, r_max = np.max(tw, axis=1), np.max(np.abs(ta), axis=1)
            ok &= (w_max > 0) & (r_max > 0) & np.isfinite(w_max) & np.isfinite(r_max)
            twp, tap = np.take_along_axis(tw, perm, axis=1), np.take_along_axis(ta, perm, axis=1)
            scale = np.where(twp > 0, twp, w_max[:, None])
            err_w = np.abs(gw - twp) / scale
            err_r = np.abs(ga - tap) / r_max[:, None]
            lw, lr = tol.sigmas * sw / scale, tol.sigmas * sa / r_max[:, None]
            lim_w = np.where(lw > tol.omega, lw, tol.omega)
            lim_r = np.where(lr > tol.residue, lr, tol.residue)
            ok &= np.all(np.isfinite(err_w) & np.isfinite(err_r) & np.isfinite(lim_w) & np.isfinite(lim_r), axis=1)
            at = np.arange(R)
            e_w, e_r = np.max(err_w, axis=1), np.max(err_r, axis=1)
            t_w = lim_w[at, np.argmax(err_w / lim_w, axis=1)]
            t_r = lim_r[at, np.argmax(err_r / lim_r, axis=1)]
            over_w, over_r = np.any(err_w > lim_w, axis=1), np.any(err_r > lim_r, axis=1)
        for r, good, a, b, c, d, ow, orr in zip(recs, ok.tolist(), e_w.tolist(), e_r.tolist(), t_w.tolist(),
                                                 t_r.tolist(), over_w.tolist(), over_r.tolist()):
            if good:
                reasons = [f"omega error {a:.3g} > {c:.3g}"] if ow else []
                if orr:
                    reasons.append(f"residue error {b:.3g} > {d:.3g}")
                out[r] = (a, b, c, d, reasons)
    return out


def _moves_solved_listed(identifications, sigmas) -> tuple[list, list, list, list]:
    """Per record: the roots of its zeros' moves (:func:`_std_moves`), of its structure moves
    (:func:`_structure_moves`) and its own (``None`` each where the batch leaves it), and whether a standard
    error was not finite; every record's rows in one :func:`_batched_roots` (the twin of :func:`_moves_solved`)."""
    rows: list = []
    spans = []
    unbounded = []
    for ident in identifications:
        got = ident.model
        std, unb = _std_moves(got, ident.omega_std, ident.residue_std)
        st = _structure_moves(got, ident.omega_std, ident.residue_std, sigmas)
        spans.append((len(rows), len(std), len(st)))
        unbounded.append(unb)
        rows += [(om, al, ident.degree_rtol) for om, al in std + st]
    # each identified model's own N(S) in the batch too, where it is a plain model (its S_roots is then the batch
    # row's: _batched_roots' rows are ModalModel(omegas, residues).S_roots(degree_rtol=...)'s bits; a row that is
    # not its own minimal form the batch leaves, None, and the model solves its own)
    own: list = []
    for ident in identifications:
        own.append(len(rows) if _plain(ident.model) else None)
        if own[-1] is not None:
            rows.append((ident.model.omegas, ident.model.residues, ident.degree_rtol))
    solved = _batched_roots(rows)
    return ([solved[at:at + n_std] for at, n_std, _ in spans],
            [solved[at + n_std:at + n_std + n_st] for at, n_std, n_st in spans],
            [None if k is None else solved[k] for k in own], unbounded)


def _moves_solved(identifications, sigmas) -> tuple[list, list, list, list]:
    """:func:`_moves_solved_listed` (its twin, tested) with the moves made as stacked rows: the records whose
    models have n modes (n >= 1, their standard errors of that shape) together, each move a copy of its
    record's row with one entry set, the entries and their order those of :func:`_std_moves` and
    :func:`_structure_moves` (the same additions and products, elementwise; ``max(0.0, x)`` as
    ``where(x > 0, x, 0)``), solved by :func:`_rows_roots` with the identified models' own rows; any other
    record goes to the twin."""
    k = len(identifications)
    std_roots: list = [None] * k
    st_roots: list = [None] * k
    own_roots: list = [None] * k
    unbounded: list = [False] * k
    groups: dict[int, list[int]] = {}
    rest = []
    for r, ident in enumerate(identifications):
        n = ident.model.n_modes
        if n and np.shape(ident.omega_std) == (n,) and np.shape(ident.residue_std) == (n,):
            groups.setdefault(n, []).append(r)
        else:
            rest.append(r)
    for n, recs in groups.items():
        ids = [identifications[r] for r in recs]
        V = np.concatenate([np.array([i.model.omegas for i in ids]), np.array([i.model.residues for i in ids])],
                           axis=1)  # (R, 2n): each record's omegas, then residues
        SD = np.concatenate([np.array([i.omega_std for i in ids], dtype=float),
                             np.array([i.residue_std for i in ids], dtype=float)], axis=1)
        R = len(recs)
        with np.errstate(invalid="ignore", over="ignore"):
            # the zeros' moves: each entry plus its standard error, those before the first that is not finite
            bad = ~np.isfinite(SD)
            unb = bad.any(axis=1)
            first = np.where(unb, np.argmax(bad, axis=1), 2 * n)
            keep_sd = (SD != 0.0) & (np.arange(2 * n) < first[:, None])
            new_sd = V + SD
            # the structure's: each entry -+ sigmas standard errors (a frequency > 0 kept >= 0), where it moves
            X = V[:, :, None] + np.array([-1.0 * sigmas, 1.0 * sigmas]) * SD[:, :, None]
            X[:, :n] = np.where(V[:, :n, None] > 0, np.where(X[:, :n] > 0.0, X[:, :n], 0.0), V[:, :n, None])
            keep_st = (X != V[:, :, None]).reshape(R, 4 * n)
        rs, ps = np.nonzero(keep_sd)
        rt, cs = np.nonzero(keep_st)
        plain = [_plain(i.model) for i in ids]
        mine = np.flatnonzero(plain)
        rows = np.concatenate([V[rs], V[rt], V[mine]])
        rows[np.arange(len(rs)), ps] = new_sd[rs, ps]
        rows[len(rs) + np.arange(len(rt)), cs // 2] = X.reshape(R, 4 * n)[rt, cs]
        rtol = [i.degree_rtol for i in ids]
        solved = _rows_roots(rows[:, :n], rows[:, n:], [rtol[r] for r in rs.tolist() + rt.tolist()]
                             + [rtol[r] for r in mine.tolist()])
        n_sd, n_st = np.bincount(rs, minlength=R).tolist(), np.bincount(rt, minlength=R).tolist()
        a, b, c = 0, len(rs), len(rs) + len(rt)
        for j, r in enumerate(recs):
            std_roots[r], st_roots[r] = solved[a:a + n_sd[j]], solved[b:b + n_st[j]]
            a, b = a + n_sd[j], b + n_st[j]
            if plain[j]:
                own_roots[r] = solved[c]
                c += 1
        for j, u in zip(recs, unb.tolist()):
            unbounded[j] = u
    if rest:
        for r, sd, st, own, unb in zip(rest, *_moves_solved_listed([identifications[r] for r in rest], sigmas)):
            std_roots[r], st_roots[r], own_roots[r], unbounded[r] = sd, st, own, unb
    return std_roots, st_roots, own_roots, unbounded


def _kind_code(R: np.ndarray) -> np.ndarray:
    """Each row of roots' structure as one integer (:func:`structure_of_roots`' counts of ORIGIN, MMP, RMP-RNMP
    and CMP-CNMP, 4 bits each: two structures are equal exactly when their codes are), rows of (m, d) complex."""
    zero = R == 0
    real = (R.imag == 0) & ~zero
    mmp = real & (R.real <= 0)
    counts = [zero.sum(axis=1), mmp.sum(axis=1), (real & ~mmp).sum(axis=1), (~(zero | real)).sum(axis=1) // 2]
    return counts[0] + 16 * counts[1] + 256 * counts[2] + 4096 * counts[3]


def _structures_moved(roots: list, moves: list) -> list:
    """:func:`_structure_uncertain` of many records at once, or None for a record left to it.

    ``roots[r]``: record r's own roots of N(S) (None: left), ``moves[r]``: its structure moves' roots
    (:func:`_structure_moves`' order; a record with one not solved is left: solving it may raise, in the
    twin's order). True where a move's structure differs from the record's own (the twin's ``any``: with
    every move solved nothing raises, so the order does not matter).

    Every root array of the chunk in one list, their structure codes (:func:`_kind_code`) one stack per degree;
    :func:`_structures_moved_by_degree` (the twin, tested) groups them by degree record by record.
    """
    out: list = [None] * len(roots)
    flat: list = []  # each kept record's own roots, then its moves'
    spans: list = []  # (record, where its own roots are, how many arrays)
    for r, (S, mv) in enumerate(zip(roots, moves)):
        if S is None or len(S) > 15 or any(m is None for m in mv):
            continue
        spans.append((r, len(flat), 1 + len(mv)))
        flat.append(S)
        flat += mv
    if not spans:
        return out
    degree = np.fromiter(map(len, flat), dtype=int, count=len(flat))
    codes = np.zeros(len(flat), dtype=np.int64)  # a root-free N(S) (degree 0): code 0
    for d in np.unique(degree).tolist():
        if d:
            at = np.flatnonzero(degree == d)
            codes[at] = _kind_code(np.array([flat[j] for j in at.tolist()], dtype=complex).reshape(len(at), d))
    code = codes.tolist()
    for r, at, k in spans:
        ref = code[at]
        out[r] = any(c != ref for c in code[at + 1:at + k])
    return out


def _structures_moved_by_degree(roots: list, moves: list) -> list:
    """:func:`_structures_moved` grouped by degree record by record (its twin)."""
    out: list = [None] * len(roots)
    by_d: dict[int, list] = {}  # roots of degree d: [(record, move roots)]
    for r, (S, mv) in enumerate(zip(roots, moves)):
        if S is None or any(m is None for m in mv) or len(S) > 15:
            continue
        out[r] = False
        for R, own in [(S, True)] + [(m, False) for m in mv]:
            by_d.setdefault(len(R), []).append((r, R, own))
    refs: dict[int, int] = {}
    codes: list = []  # (record, code, whether the record's own roots)
    for d, items in by_d.items():
        code = (_kind_code(np.array([R for _, R, _ in items], dtype=complex).reshape(len(items), d)).tolist()
                if d else [0] * len(items))
        codes += [(r, c, own) for (r, _, own), c in zip(items, code)]
    for r, c, own in codes:
        if own:
            refs[r] = c
    for r, c, own in codes:
        if not own and c != refs[r]:
            out[r] = True
    return out


def _zero_values_rows(R: np.ndarray) -> np.ndarray:
    """The zeros ``+-sqrt(S)`` of each row of roots ``R`` ((m, d) complex), as :func:`_zero_values` makes them
    but not sorted ((m, 2 d) complex: each root's pair side by side); numpy's square roots, as there."""
    re, im = R.real, R.imag
    zero = R == 0
    real = (im == 0) & ~zero
    neg, pos, cplx = real & (re <= 0), real & (re > 0), ~(zero | real)
    with np.errstate(invalid="ignore"):
        w = np.sqrt(np.where(neg, -re, 0.0))
        r = np.sqrt(np.where(pos, re, 0.0))
        root = np.sqrt(np.where(cplx, R, 0j))
    a, b = np.abs(root.real), root.imag
    lo = np.zeros(R.shape, dtype=complex)  # complex(0.0, -w), complex(-r, 0.0), complex(-a, -b); 0j at the origin
    hi = np.zeros(R.shape, dtype=complex)
    lo.real = np.where(pos, -r, np.where(cplx, -a, 0.0))
    lo.imag = np.where(neg, -w, np.where(cplx, -b, 0.0))
    hi.real = np.where(pos, r, np.where(cplx, a, 0.0))
    hi.imag = np.where(neg, w, np.where(cplx, b, 0.0))
    return np.concatenate([lo, hi], axis=1)


def _zero_stds(roots: list, moves: list) -> list:
    """:func:`_zero_std_lean` of many records at once, or None for a record left to it.

    ``roots[r]``: record r's own roots of N(S) (None: left), ``moves[r]``: its moves' roots (:func:`_std_moves`'
    order, bounded). Each move's zeros are paired with the record's (sorted as :func:`classify_roots` sorts)
    where each zero's nearest partner decides the assignment (as :func:`_nearest_match`, the pairing being
    a set of pairs, whatever order the move's zeros come in); the distances are numpy's complex abs of the
    same differences and their squares summed in the moves' order, so the same bits as the twin. A record
    whose moves change the degree, or any pairing the margin does not decide, is left (None).
    """
    out: list = [None] * len(roots)
    groups: dict[int, list[int]] = {}
    for r, (S, mv) in enumerate(zip(roots, moves)):
        if S is None or not len(S) or not mv or any(m is None or len(m) != len(S) for m in mv):
            continue
        groups.setdefault(len(S), []).append(r)
    for d, recs in groups.items():
        n = 2 * d
        base = [_zero_values(roots[r]) for r in recs]
        counts = [len(moves[r]) for r in recs]
        Z = _zero_values_rows(np.array([m for r in recs for m in moves[r]], dtype=complex).reshape(-1, d))
        B = np.repeat(np.array(base, dtype=complex), counts, axis=0)
        with np.errstate(invalid="ignore", over="ignore"):
            cost = np.abs(Z[:, :, None] - B[:, None, :])  # numpy's complex abs, as the twin's
            j = np.argmin(cost, axis=2)
            best = np.take_along_axis(cost, j[:, :, None], axis=2)[:, :, 0]
            top = np.max(cost.reshape(len(Z), -1), axis=1)
            ok = np.all(np.isfinite(cost.reshape(len(Z), -1)), axis=1)
            ok &= np.all(np.sort(j, axis=1) == np.arange(n), axis=1)
            if n > 1:
                second = np.partition(cost, 1, axis=2)[:, :, 1]
                ok &= np.all(second - best > _MATCH_MARGIN * top[:, None], axis=1)
        dz = np.zeros((len(Z), n))
        dz[np.arange(len(Z))[:, None], j] = best
        dz_rows, ok_rows = dz.tolist(), ok.tolist()
        at = 0
        for r, k in zip(recs, counts):
            if all(ok_rows[at:at + k]):
                var = [0.0] * n
                for row in dz_rows[at:at + k]:
                    var = [v + x * x for v, x in zip(var, row)]
                out[r] = [math.sqrt(v) for v in var]
            at += k
    return out


def _plain(model: ModalModel) -> bool:
    """Whether ``model`` is ``ModalModel(omegas, residues)`` with no optional field. Whether it is its own
    minimal form is :func:`_batched_roots`' row test (distinct frequencies beyond ``OMEGA_RTOL`` of the
    largest, no residue at most ``RESIDUE_RTOL`` of the largest: :meth:`ModalModel.minimal`'s rule for such
    a model); a row it does not solve is solved by the model itself."""
    return (model.residue_scales is None and model.residue_errors is None and model.structural_roots is None
            and model.structural_keep is None and model.relative_degree is None and model.leading_markov is None
            and model.degree_undecided is None and model.rigid_residue_zero is None)


def _compare_lean(truth: ModalModel, ident: Identification, paper: PaperView | None, tol: Tolerances,
                  minimal: ModalModel | None, solved_std: list, solved_structure: list, roots_i=None,
                  zstd: list | None = None, flip: bool | None = None, modes: tuple | None = None) -> Comparison:
    """:func:`_compare` (its twin, tested bit for bit) in Python floats: the modes and zeros paired by
    :func:`_nearest_match` where it decides the pairing (else ``linear_sum_assignment``, as there), the zeros'
    values without :class:`~physzeros.algebra.modal.Zero` objects where only their values are read, and
    ``roots_i``: the identified model's roots of N(S) when the batch solved them, ``zstd``: its zeros'
    standard errors when the batch computed them (:func:`_zero_stds`), ``flip``: whether a move by the error bars
    changes its structure, when the batch decided it (:func:`_structures_moved`), ``modes``: the modes' errors,
    limits and reasons when the batch computed them (:func:`_mode_errors_many`)."""
    if not (tol.omega > 0 and tol.residue > 0 and tol.zeros > 0 and 0 < tol.sigmas < math.inf):
        return _compare(truth, ident, paper, tol, minimal, solved_std, solved_structure)  # 0/0 and nan limits
    true = truth.minimal() if minimal is None else minimal
    got = ident.model
    reasons: list[str] = []
    roots_a = true.S_roots()
    if roots_i is None:
        roots_i = got.S_roots(degree_rtol=ident.degree_rtol)
    a_struct = structure_of_roots(roots_a)
    i_struct = structure_of_roots(roots_i)
    if modes is None:
        e_w, e_r, t_w, t_r = _mode_errors_lean(true, ident, tol, reasons)
    else:
        e_w, e_r, t_w, t_r, said = modes
        reasons += said
    undecided: list[str] = []
    za_z, zi_z = classify_roots(roots_a), classify_roots(roots_i)
    if len(za_z) != len(zi_z) or not za_z:
        e_z, t_z = _zero_errors(true, ident, tol, reasons, undecided, zeros=(za_z, zi_z), solved=solved_std)
    else:
        e_z, t_z = _zero_errors_lean(true, ident, tol, reasons, undecided, za_z, zi_z, solved_std, zstd)
    near = bool(
        (paper is not None and paper.margin is not None and paper.margin <= _ON_SPECIAL_MARGIN)
        or (flip if flip is not None else _structure_uncertain(got, ident.omega_std, ident.residue_std,
                                                                ident.degree_rtol, tol.sigmas, ref=i_struct,
                                                                solved=solved_structure))
    )
    return _comparison(a_struct, i_struct, near, paper, reasons, undecided, (e_w, e_r, e_z), (t_w, t_r, t_z))


#: :func:`_nearest_match` decides a pairing only when each nearest distance is this fraction of the largest
#: distance below the next nearest: far beyond the rounding of the distances (a few ulp), so the
#: assignment's optimum is that pairing whichever way the distances round.
_MATCH_MARGIN = 1e-9


def _nearest_match(a: list, d: list) -> list[int] | None:
    """The pairing ``linear_sum_assignment(|a_i - d_j|)`` finds, where each ``a_i``'s nearest ``d_j`` decides it.

    When every ``a_i`` has a nearest ``d_j`` closer by :data:`_MATCH_MARGIN` of the largest distance than its
    next nearest, and those ``j`` are distinct, that pairing is the assignment's unique optimum (any other
    moves at least two rows off their nearest): ``j`` of each ``i``, in order (the assignment's column
    indices; its rows are ``0..n-1``). None otherwise (ties, near ties, distances not finite): the caller
    runs the assignment itself. ``a``, ``d``: lists of one length >= 1 of floats or complex.
    """
    n = len(a)
    cost = [[abs(x - y) for y in d] for x in a]
    if not math.isfinite(sum(map(sum, cost))):  # a nan or inf distance (Python's max would skip a nan)
        return None
    top = max(map(max, cost))
    if n == 1:
        return [0]
    gap = _MATCH_MARGIN * top
    perm = []
    for r in cost:
        best = min(r)
        j = r.index(best)
        if sum(1 for x in r if x - best <= gap) > 1:  # a near tie (j itself counts once)
            return None
        perm.append(j)
    return perm if len(set(perm)) == n else None


def _mode_errors_lean(true: ModalModel, ident: Identification, tol: Tolerances, reasons: list[str]):
    """:func:`_mode_errors` in Python floats (the same operations in the same order; its twin)."""
    got = ident.model
    if got.n_modes != true.n_modes or not true.n_modes:
        return _mode_errors(true, ident, tol, reasons)
    tw, ta = true.omegas.tolist(), true.residues.tolist()
    gw, ga = got.omegas.tolist(), got.residues.tolist()
    perm = _nearest_match(gw, tw)
    if perm is None:
        return _mode_errors(true, ident, tol, reasons)
    sw, sa = ident.omega_std.tolist(), ident.residue_std.tolist()
    if not all(math.isfinite(x) for x in sw + sa + ga):
        return _mode_errors(true, ident, tol, reasons)
    w_max = max(tw)
    r_max = max(abs(x) for x in ta)
    if not (w_max > 0 and r_max > 0 and math.isfinite(w_max) and math.isfinite(r_max)):
        return _mode_errors(true, ident, tol, reasons)  # numpy's inf / nan where a Python float division raises
    err_w, err_r, lim_w, lim_r = [], [], [], []
    for i, j in enumerate(perm):
        scale = tw[j] if tw[j] > 0 else w_max
        err_w.append(abs(gw[i] - tw[j]) / scale)
        err_r.append(abs(ga[i] - ta[j]) / r_max)
        lim_w.append(max(tol.omega, tol.sigmas * sw[i] / scale))
        lim_r.append(max(tol.residue, tol.sigmas * sa[i] / r_max))
    e_w, e_r = max(err_w), max(err_r)
    t_w, t_r = lim_w[_argmax_ratio(err_w, lim_w)], lim_r[_argmax_ratio(err_r, lim_r)]
    if any(e > lim for e, lim in zip(err_w, lim_w)):
        reasons.append(f"omega error {e_w:.3g} > {t_w:.3g}")
    if any(e > lim for e, lim in zip(err_r, lim_r)):
        reasons.append(f"residue error {e_r:.3g} > {t_r:.3g}")
    return e_w, e_r, t_w, t_r


def _argmax_ratio(err: list, lim: list) -> int:
    """``np.argmax(err / lim)`` of finite lists with positive limits: the first index of the largest ratio."""
    ratios = [e / lim_ for e, lim_ in zip(err, lim)]
    return ratios.index(max(ratios))


def _zero_values(S_roots) -> list:
    """``[z.s for z in classify_roots(S_roots)]`` without the :class:`~physzeros.algebra.modal.Zero` objects
    (the same values, in the same order; the twin :func:`classify_roots`)."""
    out = []
    for S in np.asarray(S_roots).tolist():
        S = complex(S)
        if S == 0.0:
            out += [0j, 0j]
        elif S.imag == 0.0:
            x = S.real
            if x <= 0.0:
                w = math.sqrt(-x)  # np.sqrt's bits (correctly rounded, both)
                out += [complex(0.0, -w), complex(0.0, w)]
            else:
                r = math.sqrt(x)
                out += [complex(-r, 0.0), complex(r, 0.0)]
        else:
            root = complex(np.sqrt(complex(S)))  # numpy's complex square root, as classify_roots takes it
            a, b = abs(root.real), root.imag
            out += [complex(-a, -b), complex(a, b)]
    return sorted(out, key=lambda s: (abs(s), s.real, s.imag))


def _zero_errors_lean(true: ModalModel, ident: Identification, tol: Tolerances, reasons: list[str],
                      undecided: list[str], za_z: tuple, zi_z: tuple, solved: list, zstd: list | None = None):
    """:func:`_zero_errors` of two equal, nonzero counts of zeros in Python floats (its twin, tested): the
    pairings by :func:`_nearest_match` where it decides them, the distances through numpy's complex abs
    (its bits), the rest the same operations in the same order; any other case is handed to the twin.
    ``zstd``: the zeros' standard errors when the caller has them (:func:`_zero_stds`)."""
    got = ident.model
    za = [z.s for z in za_z]
    zi = [z.s for z in zi_z]
    twin = lambda: _zero_errors(true, ident, tol, reasons, undecided, zeros=(za_z, zi_z), solved=solved)  # noqa: E731
    if zstd is None:
        zstd = _zero_std_lean(got, ident.omega_std, ident.residue_std, ident.degree_rtol, zi, solved)
    perm = None if zstd is None else _nearest_match(zi, za)
    if zstd is None or perm is None:
        return twin()
    tw = true.omegas.tolist()
    w_scale = max(tw) if tw and max(tw) > 0 else 1.0
    diffs = [zi[i] - za[j] for i, j in enumerate(perm)] + [za[j] for j in perm]
    mags = np.abs(np.array(diffs, dtype=complex)).tolist()  # numpy's complex abs, as the twin's
    n = len(perm)
    dist, size = mags[:n], mags[n:]
    scale = [s if s > 0 else w_scale for s in size]
    err_z = [x / s for x, s in zip(dist, scale)]
    lim_z = [max(tol.zeros, tol.sigmas * zstd[i] / s) for i, s in zip(range(n), scale)]
    if not all(math.isfinite(x) for x in err_z) or any(math.isnan(x) for x in lim_z):
        return twin()
    _flag_undecided_zeros(list(enumerate(perm)), za_z, zi_z, za, zi, zstd, dist, scale, err_z, lim_z, w_scale, tol, undecided)
    e_z = max(err_z)
    t_z = lim_z[_argmax_ratio(err_z, lim_z)]
    if any(e > lim for e, lim in zip(err_z, lim_z)):
        reasons.append(f"zero error {e_z:.3g} > {t_z:.3g}")
    return e_z, t_z


def _zero_std_lean(model: ModalModel, omega_std, residue_std, degree_rtol, base: list, solved: list) -> list | None:
    """:func:`_zero_std` (its twin) in Python floats, for a model with zeros (``base``: their values, sorted as
    :meth:`~physzeros.algebra.modal.ModalModel.zeros`): each move's zeros paired with them by
    :func:`_nearest_match`, the distances through numpy's complex abs; None where a pairing is not decided
    that way (the caller runs the twin)."""
    moves, unbounded = _std_moves(model, omega_std, residue_std)
    solve = _solver(moves, degree_rtol, None, solved)
    n = len(base)
    diffs: list = []
    where: list = []
    for k in range(len(moves)):
        pert = _zero_values(solve(k))
        if len(pert) != n:
            return [math.inf] * n  # the degree itself is uncertain
        perm = _nearest_match(pert, base)
        if perm is None:
            return None
        diffs += [pert[i] - base[j] for i, j in enumerate(perm)]
        where.append(perm)
    if unbounded:
        return [math.inf] * n
    var = [0.0] * n
    if diffs:
        dz = np.abs(np.array(diffs, dtype=complex)).tolist()  # numpy's complex abs, as the twin's
        for k, perm in enumerate(where):
            row = dz[k * n:(k + 1) * n]
            add = [0.0] * n
            for i, j in enumerate(perm):
                add[j] = row[i]
            var = [v + a * a for v, a in zip(var, add)]
    return [math.sqrt(v) for v in var]


def _compare(truth: ModalModel, ident: Identification, paper: PaperView | None, tol: Tolerances,
             minimal: ModalModel | None, solved_std: list | None = None, solved_structure: list | None = None):
    """:func:`compare`; ``solved_std``, ``solved_structure``: the roots of the moves of
    :func:`_zero_std` and :func:`_structure_uncertain`, solved already (:func:`compare_many`)."""
    true = truth.minimal() if minimal is None else minimal
    got = ident.model
    reasons: list[str] = []

    # each side's roots of N(S) once: its structure and its zeros both come from them
    roots_a = true.S_roots()
    roots_i = got.S_roots(degree_rtol=ident.degree_rtol)
    a_struct = structure_of_roots(roots_a)
    i_struct = structure_of_roots(roots_i)
    e_w, e_r, t_w, t_r = _mode_errors(true, ident, tol, reasons)
    undecided: list[str] = []
    e_z, t_z = _zero_errors(true, ident, tol, reasons, undecided, zeros=(classify_roots(roots_a), classify_roots(roots_i)),
                            solved=solved_std)

    near = bool(
        (paper is not None and paper.margin is not None and paper.margin <= _ON_SPECIAL_MARGIN)
        or _structure_uncertain(got, ident.omega_std, ident.residue_std, ident.degree_rtol, tol.sigmas, ref=i_struct,
                                solved=solved_structure)
    )
    return _comparison(a_struct, i_struct, near, paper, reasons, undecided, (e_w, e_r, e_z), (t_w, t_r, t_z))


def _without_origin(structure: tuple[str, ...]) -> tuple[str, ...]:
    """The structure less its ORIGIN entries and the MMP / RMP-RNMP pairs that may stand for one."""
    return tuple(k for k in structure if k == "CMP-CNMP")


def _mode_errors(true: ModalModel, ident: Identification, tol: Tolerances, reasons: list[str]):
    """Largest frequency and residue errors, modes matched one to one, and the limits they were held to."""
    got = ident.model
    w_max = float(np.max(true.omegas)) if true.n_modes else 1.0
    r_max = float(np.max(np.abs(true.residues))) if true.n_modes else 1.0
    if got.n_modes != true.n_modes:
        reasons.append(f"{got.n_modes} modes identified, {true.n_modes} in the model")
        return np.inf, np.inf, tol.omega, tol.residue
    ia, ib = _match_modes(got, true)
    scale_w = np.where(true.omegas[ib] > 0, true.omegas[ib], w_max)
    err_w = np.abs(got.omegas[ia] - true.omegas[ib]) / scale_w
    err_r = np.abs(got.residues[ia] - true.residues[ib]) / r_max
    lim_w = np.maximum(tol.omega, tol.sigmas * ident.omega_std[ia] / scale_w)
    lim_r = np.maximum(tol.residue, tol.sigmas * ident.residue_std[ia] / r_max)
    e_w, e_r = float(err_w.max()), float(err_r.max())
    t_w, t_r = float(lim_w[np.argmax(err_w / lim_w)]), float(lim_r[np.argmax(err_r / lim_r)])
    if np.any(err_w > lim_w):
        reasons.append(f"omega error {e_w:.3g} > {t_w:.3g}")
    if np.any(err_r > lim_r):
        reasons.append(f"residue error {e_r:.3g} > {t_r:.3g}")
    return e_w, e_r, t_w, t_r


def _zero_errors(true: ModalModel, ident: Identification, tol: Tolerances, reasons: list[str],
                 undecided: list[str] | None = None, *, zeros: tuple | None = None, solved: list | None = None):
    """Largest zero error, zeros matched with multiplicity, and the limit it was held to.

    Each error is relative to the analytic zero's magnitude, or, for a zero at
    the origin (``ORIGIN``, ``s = 0``), to the largest analytic frequency: a
    distance from the origin has no scale of its own. ``undecided`` collects
    what the precision cannot decide (see :class:`Comparison`). ``zeros``:
    ``(true.zeros(), ident.model.zeros(degree_rtol=ident.degree_rtol))`` when
    the caller has them already; ``solved``: :func:`_zero_std`'s.
    """
    undecided = [] if undecided is None else undecided
    got = ident.model
    if zeros is None:
        zeros = (true.zeros(), got.zeros(degree_rtol=ident.degree_rtol))
    za_z, zi_z = zeros
    za = np.array([z.s for z in za_z])
    zi = np.array([z.s for z in zi_z])
    if za.size != zi.size:
        reasons.append(f"{zi.size} zeros identified, {za.size} in the model")
        return np.inf, tol.zeros
    if za.size == 0:
        return 0.0, tol.zeros
    w_scale = float(np.max(true.omegas)) if true.n_modes and np.max(true.omegas) > 0 else 1.0
    zstd = _zero_std(got, ident.omega_std, ident.residue_std, ident.degree_rtol, base=zi, solved=solved)
    ii, ia_, _ = match_zeros(zi, za)
    dist = np.abs(zi[ii] - za[ia_])
    scale = np.where(np.abs(za[ia_]) > 0, np.abs(za[ia_]), w_scale)
    err_z = dist / scale
    lim_z = np.maximum(tol.zeros, tol.sigmas * zstd[ii] / scale)
    _flag_undecided_zeros(list(zip(ii, ia_)), za_z, zi_z, za, zi, zstd, dist, scale, err_z, lim_z, w_scale, tol, undecided)
    e_z = float(err_z.max())
    t_z = float(lim_z[np.argmax(err_z / lim_z)])
    if np.any(err_z > lim_z):
        reasons.append(f"zero error {e_z:.3g} > {t_z:.3g}")
    return e_z, t_z


def _match_modes(a: ModalModel, b: ModalModel):
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(a.omegas[:, None] - b.omegas[None, :])
    return linear_sum_assignment(cost)


def _roots_of(omegas: np.ndarray, residues: np.ndarray, degree_rtol: float) -> np.ndarray:
    """``ModalModel(omegas, residues).S_roots(degree_rtol=...)``, without building models.

    The fast path for the perturbation loops below: the modes are sorted as
    ``ModalModel`` sorts them and, when they are already minimal (no equal
    frequencies, no negligible residue, all finite and >= 0: the case of an
    identified model moved by its standard errors), N(S) comes from
    :func:`~physzeros.algebra.modal.S_roots_of`, the same
    solver, so the result is bit-identical to its twin; any other case is
    handed to the twin itself (tested).
    """
    om = np.asarray(omegas, dtype=float).tolist()  # plain floats: n is a handful, numpy calls cost more
    al = np.asarray(residues, dtype=float).tolist()
    if not om or not all(math.isfinite(v) for v in om + al) or min(om) < 0.0:
        return ModalModel(omegas, residues).S_roots(degree_rtol=degree_rtol)
    order = sorted(range(len(om)), key=om.__getitem__)  # stable, as ModalModel's argsort
    om = [om[i] for i in order]
    al = [al[i] for i in order]
    top, amax = om[-1], max(abs(a) for a in al)
    if any(b - a <= OMEGA_RTOL * top for a, b in zip(om, om[1:])) or any(abs(a) <= RESIDUE_RTOL * amax for a in al):
        return ModalModel(omegas, residues).S_roots(degree_rtol=degree_rtol)
    return S_roots_of(np.array(om), np.array(al), degree_rtol=degree_rtol)  # the solver ModalModel.S_roots uses


def _model_roots(omegas: np.ndarray, residues: np.ndarray, degree_rtol: float) -> np.ndarray:
    """The slow, obvious twin of :func:`_roots_of`: through a ``ModalModel``."""
    return ModalModel(omegas, residues).S_roots(degree_rtol=degree_rtol)


def _batched_roots(rows: list) -> list:
    """:func:`_roots_of` of each ``(omegas, residues, degree_rtol)`` where the batch gives its bits, else None.

    The rows that are minimal as they stand (:func:`_roots_of`'s own test: sorted
    as ``ModalModel`` sorts, distinct finite frequencies >= 0, no negligible
    residue) are solved by :func:`~physzeros.algebra.modal.S_roots_rows`, one call
    per size (each row its own tolerance); None marks a row the caller solves itself
    (:func:`_roots_of`, when the loop reaches it, so refusals come in its order).
    """
    got: list = [None] * len(rows)
    groups: dict[int, list[int]] = {}
    for k, (om, _, _) in enumerate(rows):
        groups.setdefault(len(om), []).append(k)
    for n, idx in groups.items():
        if n == 0:
            continue
        om = np.array([rows[k][0] for k in idx], dtype=float)
        al = np.array([rows[k][1] for k in idx], dtype=float)
        for k, S in zip(idx, _rows_roots(om, al, [rows[k][2] for k in idx])):
            got[k] = S
    return got


def _rows_roots(om: np.ndarray, al: np.ndarray, rtols: list) -> list:
    """:func:`_batched_roots` of rows of one size n >= 1 stacked: ``om``, ``al`` (m, n) float64, ``rtols`` each
    row's degree tolerance; per row its roots, or None where the row is not minimal as it stands."""
    got: list = [None] * len(om)
    with np.errstate(all="ignore"):
        order = np.argsort(om, axis=1, kind="stable")  # as ModalModel (and _roots_of) sort
        om_s, al_s = np.take_along_axis(om, order, axis=1), np.take_along_axis(al, order, axis=1)
        ok = np.all(np.isfinite(om), axis=1) & np.all(np.isfinite(al), axis=1) & (np.min(om, axis=1) >= 0.0)
        top, amax = om_s[:, -1], np.max(np.abs(al_s), axis=1)
        ok &= ~np.any(np.diff(om_s, axis=1) <= OMEGA_RTOL * top[:, None], axis=1)
        ok &= ~np.any(np.abs(al_s) <= RESIDUE_RTOL * amax[:, None], axis=1)
    sel = np.flatnonzero(ok)
    if sel.size:
        for j, S in zip(sel.tolist(), S_roots_rows(om_s[sel], al_s[sel], degree_rtol=[rtols[j] for j in sel.tolist()])):
            got[j] = S
    return got


def _moved(model: ModalModel, changes: list) -> list:
    """The moved models ``[(omegas, residues)]`` of ``changes`` [(which, i, value)]: the model's
    values with entry i of ``which`` (0: omegas, 1: residues) set to value, one pair of lists of floats each."""
    om, al = model.omegas.tolist(), model.residues.tolist()
    out = []
    for which, i, value in changes:
        o, a = om[:], al[:]
        (o if which == 0 else a)[i] = float(value)
        out.append((o, a))
    return out


def _std_moves(model: ModalModel, omega_std, residue_std) -> tuple[list, bool]:
    """The moved models of :func:`_zero_std`, in its order, up to a standard error that is not finite
    (``(moves, True)`` then), each ``(omegas, residues)``."""
    changes: list[tuple[int, int, float]] = []
    for which, values, stds in ((0, model.omegas, omega_std), (1, model.residues, residue_std)):
        values = values.tolist()  # Python floats: the same sums as numpy's scalars, without their per-call cost
        for i, sd in enumerate(np.asarray(stds, dtype=float).tolist()):
            if not math.isfinite(sd):
                return _moved(model, changes), True
            if sd == 0.0:
                continue
            changes.append((which, i, values[i] + sd))
    return _moved(model, changes), False


def _structure_moves(model: ModalModel, omega_std, residue_std, sigmas) -> list:
    """The moved models of :func:`_structure_uncertain`, in its order: each parameter by +-sigmas standard errors."""
    changes: list[tuple[int, int, float]] = []
    for which, values, stds in ((0, model.omegas, omega_std), (1, model.residues, residue_std)):
        values = values.tolist()  # Python floats, as in _std_moves
        for i, sd in enumerate(np.asarray(stds, dtype=float).tolist()):
            for sign in (-1.0, 1.0):
                v = values[i]
                if which == 0:
                    new = max(0.0, v + sign * sigmas * sd) if v > 0 else v
                else:
                    new = v + sign * sigmas * sd
                # not moved (the rigid-body mode's frequency, a zero standard error): the model itself (its
                # fields are finite, so an equal entry is the whole array equal)
                if new == v:
                    continue
                changes.append((which, i, new))
    return _moved(model, changes)


def _solver(moves: list, degree_rtol, roots, solved: list | None):
    """Move k's roots: ``solved[k]`` where given (not None), else ``roots`` (default :func:`_roots_of`)."""
    roots = _roots_of if roots is None else roots

    def solve(k: int) -> np.ndarray:
        S = None if solved is None else solved[k]
        return roots(*moves[k], degree_rtol) if S is None else S

    return solve


def _zero_std(model: ModalModel, omega_std, residue_std, degree_rtol, *, roots=None,
              base: np.ndarray | None = None, solved: list | None = None) -> np.ndarray:
    """First-order standard errors of the zeros (sorted as ``model.zeros()``), by finite differences.

    Each parameter in turn is moved by one standard error; the zeros, matched
    with multiplicity, move by ``dz_i``; the standard error is
    ``sqrt(sum over parameters of dz^2)`` (inf when a move changes the degree).
    ``roots`` solves N(S) of one moved model (default :func:`_roots_of`;
    :func:`_model_roots` is the twin the tests compare with); ``solved``: the
    moves' roots already solved (:func:`compare_many`, None entries solved
    here). ``base``: the model's own zeros' ``s`` when the caller has them.
    """
    if base is None:
        base = np.array([z.s for z in model.zeros(degree_rtol=degree_rtol)])
    if base.size == 0:
        return np.zeros(0)
    moves, unbounded = _std_moves(model, omega_std, residue_std)
    solve = _solver(moves, degree_rtol, roots, solved)
    var = np.zeros(base.size)
    for k in range(len(moves)):
        pert = np.array([z.s for z in classify_roots(solve(k))])
        if pert.size != base.size:
            return np.full(base.size, np.inf)  # the degree itself is uncertain
        ia, ib, _ = match_zeros(pert, base)
        dz = np.zeros(base.size)
        dz[ib] = np.abs(pert[ia] - base[ib])
        var += dz**2
    if unbounded:
        return np.full(base.size, np.inf)
    return np.sqrt(var)


def _structure_uncertain(model: ModalModel, omega_std, residue_std, degree_rtol, sigmas, *, roots=None,
                         ref: tuple[str, ...] | None = None, solved: list | None = None) -> bool:
    """Whether moving any one parameter by +-sigmas standard errors changes the structure
    (``ref``: the model's own structure when the caller has it; ``roots``, ``solved`` as in :func:`_zero_std`)."""
    if ref is None:
        ref = model.structure(degree_rtol=degree_rtol)
    moves = _structure_moves(model, omega_std, residue_std, sigmas)
    solve = _solver(moves, degree_rtol, roots, solved)
    return any(structure_of_roots(solve(k)) != ref for k in range(len(moves)))


def _comparison(a_struct, i_struct, near: bool, paper, reasons: list, undecided: list, errors: tuple,
                thresholds: tuple) -> Comparison:
    """The Comparison of both paths (``_compare`` and ``_compare_lean``) from their errors and structures: the
    structure's and the closed form's reasons added to ``reasons``."""
    structure_agrees = a_struct == i_struct
    origin_only = bool(undecided) and _without_origin(a_struct) == _without_origin(i_struct)
    if not structure_agrees and not near and not origin_only:
        reasons.append(f"structure {structure_name(i_struct)} identified, {structure_name(a_struct)} in the model")
    closed = None
    if paper is not None:
        closed = tuple(paper.predicted) == a_struct
        if not closed:
            reasons.append(f"closed form predicts {structure_name(paper.predicted)}, roots give {structure_name(a_struct)}")
    return Comparison(
        errors=ValidationErrors(*errors),
        thresholds=ValidationErrors(*thresholds),
        analytic_structure=a_struct,
        identified_structure=i_struct,
        structure_agrees=structure_agrees,
        closed_form_agrees=closed,
        near_boundary=near,
        agree=not reasons and not undecided,
        reasons=tuple(reasons),
        undecided=tuple(undecided),
    )


def _origin_undecided(ta: str, ti: str, zi, za, tol: Tolerances) -> str:
    """Why a zero pair at the origin is undecided: one side (``ta`` the model's type, ``ti`` the record's) has
    ORIGIN, the other a zero (``za``, ``zi``, S) within the record's precision of it (both comparison paths)."""
    other, where = (ti, zi) if ta == ORIGIN else (ta, za)
    side = "the record gives" if ta == ORIGIN else "the model has"
    return (f"a zero pair at the origin: {'the model' if ta == ORIGIN else 'the record'} has ORIGIN, {side} "
            f"{other} at {float(np.abs(where)):.3g} rad/s, within {tol.sigmas:g} standard errors of it: the record's "
            "precision cannot decide ORIGIN against " + other)  # numpy's abs (a Python complex's may differ)


def _flag_undecided_zeros(pairs, za_z, zi_z, za, zi, zstd, dist, scale, err_z, lim_z, w_scale: float,
                          tol: Tolerances, undecided: list[str]) -> None:
    """What the record cannot decide about its paired zeros (both paths: ``_zero_errors``, its lean twin).

    ``pairs``: (identified index, analytic index) of each pairing, in order; ``dist``, ``scale``,
    ``err_z``, ``lim_z``: per pairing. A pair at the origin on one side only, within the record's
    precision, and a zero whose standard error exceeds 1/sigmas of its size are each flagged once
    (appended to ``undecided``); the first also zeroes its ``err_z`` entry in place.
    """
    flagged: set[str] = set()
    for k, (i, j) in enumerate(pairs):
        ta, ti = za_z[j].type, zi_z[i].type
        if (ta == ORIGIN) != (ti == ORIGIN):
            if dist[k] <= max(tol.sigmas * zstd[i], tol.zeros * w_scale) and "origin" not in flagged:
                flagged.add("origin")
                undecided.append(_origin_undecided(ta, ti, zi[i], za[j], tol))
                err_z[k] = 0.0  # judged by this flag, not by a relative distance
        elif err_z[k] > tol.zeros and lim_z[k] >= 1.0 and err_z[k] <= lim_z[k] and "wide" not in flagged:
            flagged.add("wide")
            undecided.append(
                f"the zero at {zi[i].real:.3g}{zi[i].imag:+.3g}j rad/s has a standard error ({zstd[i]:.3g}) beyond "
                f"1/{tol.sigmas:g} of its size ({scale[k]:.3g}): the record cannot place it")
