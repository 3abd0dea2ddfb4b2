r"""The rows of one chunk of a sweep: a pure function of the study and the chunk's index.

:func:`evaluate_chunk` computes them wherever an executor
(:mod:`physzeros.studies.executors`) puts it; :mod:`physzeros.studies.store` writes them.
For a chain base the modes of the whole chunk come from the closed form of
:func:`physzeros.algebra.chain_modes.chain_modes`; for an MJCF base every
configuration is linearised through MuJoCo. Then :func:`paper_columns` gives
the paper's view of every row, vectorised:

.. math::

    \kappa = \alpha_u/\alpha_v, \quad \eta = \omega_u/\omega_v, \quad
    \alpha_{v,\mathrm{break}} = \frac{1-\eta^2}{(\eta + \sqrt{-\kappa})^2}, \quad
    \alpha_{v,\mathrm{rejoin}} = \frac{1-\eta^2}{(\eta - \sqrt{-\kappa})^2}, \quad
    \alpha_{v,\mathrm{trans}} = \frac{-1}{1+\kappa},

and the structure by :func:`physzeros.algebra.paper.classify_closed_form`. Rows that
are not the paper's system (a cancelled mode, equal frequencies,
alpha_R = 0), and rows whose answer the closed form does not decide within
:data:`GATE_MARGIN` of its rounding (extreme ratios, a boundary), are finished one
by one through :class:`~physzeros.algebra.modal.ModalModel` as ``analyze`` does:
the chain's own :meth:`~physzeros.algebra.modal.ModalModel.from_matrices` (N(S)'s
degree from the Markov parameters, the rigid-body residue's structure, the
spring tree's zeros for a chain without k13 driven and sensed at single
masses), the undecided rule (a null ``structure``, the reason in
``paper_reason``), then :func:`~physzeros.algebra.paper.paper_view`. An MJCF
configuration that ``analyze`` refuses as undecided is such a row too (the
analysis kept with ``keep_undecided``), and depth "validate" does not simulate
it (its reasons say why; a damped row's verdict is ``unresolved``). The
columns are listed in :mod:`physzeros.studies.sweep`; depth "validate" adds those of
:mod:`physzeros.studies.validation`.

A damped study (:attr:`Study.damped <physzeros.studies.schema.Study.damped>`) adds
:func:`damped_columns`: for a chain base the zeros of
:math:`C = aM + bK` from the Rayleigh closed form of the whole chunk at once
(:func:`chain_rayleigh_zeros`: the undamped N(S) roots batched, then
:func:`physzeros.algebra.damping.rayleigh_zeros_batched`), whose tested twin is
the Rosenbrock pencil (:func:`physzeros.algebra.damping.transfer_zeros`) row by
row; for an MJCF base every configuration's damped analysis
(:func:`physzeros.algebra.damping.damped_analysis`, through
``analyze_mjmodel``). The undamped columns (``omega_*``, ``alpha_*``, the
paper's view) stay those of the model with its damping removed.

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system" (Rath, Cui and Awtar, ASME Letters in Dynamic Systems and Control, 2021),
   docs/theory.md, sections 3 and 4.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from physzeros.algebra.chain_modes import chain_modes
from physzeros.algebra.damping import AXIS_RTOL, DAMPING_KINDS, rayleigh_zeros, rayleigh_zeros_batched
from physzeros.errors import ModelError, NotPaperSystemError, StudyError
from physzeros.algebra.chain import ChainSpec, chain_matrices
from physzeros.algebra.modal import (
    DEGREE_RTOL,
    OMEGA_RTOL,
    PAIR_RTOL,
    RESIDUE_RTOL,
    ROUNDING_MULTIPLE,
    STRUCTURE_RTOL,
    ModalModel,
    decided_batched,
    first_markov_decided,
    pair_deltas,
    root_rounding_bounds,
    structure_of_roots,
)
from physzeros.algebra.paper import STRUCTURES, structure_name, classify_closed_form, paper_view, paper_views, special_values_array, structure_code
from physzeros.studies.configurations import chain_arrays, mjcf_model_for
from physzeros.studies.schema import ChainBase, Study

__all__ = [
    "GATE_MARGIN",
    "STRUCTURE_NAMES",
    "ChunkResult",
    "evaluate_chunk",
    "paper_columns",
    "damped_columns",
    "chain_rayleigh_zeros",
    "rayleigh_of_zeta",
    "zero_summary",
    "SIDES",
]

#: A row of the paper's system keeps the closed form only where its answer has this much room
#: (:func:`paper_columns`): each residue above this many times the cancellation threshold of
#: :meth:`~physzeros.algebra.modal.ModalModel.minimal`, each pair delta above this many times
#: :data:`~physzeros.algebra.modal.PAIR_RTOL`, N(S)'s leading and constant coefficients this far
#: above both degree tests, and each root of N(S) decided by the undecided rule with its rounding
#: bound multiplied by this. Every other row is finished the slow way, as ``analyze`` would.
GATE_MARGIN = 16.0
#: The ``structure`` strings, indexed by ``structure_code``.
STRUCTURE_NAMES = tuple(structure_name(s) for s in STRUCTURES)
_CASES = ("a", "b", "c", "d")
_PANELS = ("top", "bottom")
_NEAREST = ("break-away", "re-join", "transition")
#: ``min_abs_re_side``: the half plane of the zero nearest the imaginary axis
#: ("axis" when it is on it to AXIS_RTOL, as zero_type's MMP and ORIGIN).
SIDES = ("left", "right", "axis")


@dataclass(frozen=True)
class ChunkResult:
    """The rows of one chunk and what they cost.

    Attributes
    ----------
    index : int
        Chunk index.
    table : pyarrow.Table
        One row per configuration of the chunk, in order.
    seconds : float, s
        Wall time of :func:`evaluate_chunk`.
    mujoco_seconds : float, s
        Of which inside MuJoCo (linearisation or simulation).
    identify_seconds : float, s
        Of which identifying and comparing (depth "validate").
    """

    index: int
    table: pa.Table
    seconds: float
    mujoco_seconds: float = 0.0
    identify_seconds: float = 0.0


def evaluate_chunk(study: Study, index: int, *, nthread: int = 1) -> ChunkResult:
    """Compute the rows of chunk ``index`` of ``study`` (a pure function of both).

    Parameters
    ----------
    study : Study
    index : int
        ``0 <= index < study.n_chunks``.
    nthread : int
        Threads MuJoCo may use for a batch of simulations (depth "validate").

    Returns
    -------
    ChunkResult
    """
    t0 = time.perf_counter()
    start, stop = study.chunk_bounds(index)
    n = stop - start
    params = study.configurations(start, stop)
    cols: dict[str, object] = {"config": np.arange(start, stop, dtype=np.int64)}
    cols.update(params)
    t_mj = 0.0
    analyses = None
    if isinstance(study.base, ChainBase):
        arr = chain_arrays(study, params, n)
        omegas, residues, scales, errors = chain_modes(
            arr["masses"], arr["k12"], arr["k23"], arr["k13"], arr["b"], arr["c"], rounding=True
        )
    else:
        from physzeros.physics.analysis import analyze_mjmodel

        base_model = study.base.load()
        analyses = []
        t1 = time.perf_counter()
        for i in range(n):
            m = mjcf_model_for(base_model, study, params, i)
            # a configuration whose zeros double precision leaves open is a row with a null structure
            # and the reason (as a chain's), not the end of the sweep
            analyses.append(analyze_mjmodel(m, name=Path(study.base.path).name, actuator=study.base.actuator,
                                            sensor=study.base.sensor, keep_undecided=True))
        t_mj += time.perf_counter() - t1
        omegas = np.array([a.modal.omegas for a in analyses])
        residues = np.array([a.modal.residues for a in analyses])
        scales = np.array([a.modal.residue_scales for a in analyses])
        errors = np.array([a.modal.residue_errors for a in analyses])
    for j in range(omegas.shape[1]):
        cols[f"omega_{j + 1}"] = omegas[:, j]
    for j in range(omegas.shape[1]):
        cols[f"alpha_{j + 1}"] = residues[:, j]
    # a slow row finds its spring tree in the chain's numbers, or is the configuration's own analysis
    chains = None if analyses is not None else {k: arr[k] for k in ("masses", "k12", "k23", "k13", "b", "c")}
    models = None if analyses is None else [a.modal for a in analyses]
    pcols = paper_columns(omegas, residues, residue_scales=scales, residue_errors=errors, chains=chains, models=models)
    cols.update(pcols)
    # the rows whose structure is null (undecided, or a cancellation double precision cannot decide): never
    # simulated and compared as if the analysis had an answer; the reason is the row's paper_reason
    st, why = pcols["structure"], pcols["paper_reason"]
    assert isinstance(st, pa.Array) and isinstance(why, pa.Array)
    undecided: list[str | None] | None = None  # None: every row typed (the common case, no per-row work)
    if st.null_count:
        undecided = [str(r) if u else None for u, r in zip(st.is_null().to_pylist(), why.to_pylist())]
    t_id = 0.0
    if study.depth == "validate" and study.damped:
        from physzeros.studies.validation_damped import damped_validate_columns  # the damped pipeline

        vcols, t_sim, t_id = damped_validate_columns(study, params, start, n, nthread, analyses, undecided=undecided)
        t_mj += t_sim
        cols.update(vcols)
    elif study.depth == "validate":
        from physzeros.studies.validation import validate_columns  # simulate and identify: only at this depth

        truths = None if analyses is None else [(a.modal, a.paper) for a in analyses]
        vcols, t_sim, t_id = validate_columns(study, params, omegas, residues, start, truths, nthread, undecided=undecided)
        t_mj += t_sim
        cols.update(vcols)
    if study.damped:
        if analyses is None:
            cols.update(damped_columns(omegas, residues, arr["rayleigh_a"], arr["rayleigh_b"], arr["zeta"],
                                       undecided=undecided))
        else:
            cols.update(_mjcf_damped_columns(analyses, undecided))
    table = pa.table(cols)
    return ChunkResult(index=index, table=table, seconds=time.perf_counter() - t0, mujoco_seconds=t_mj, identify_seconds=t_id)



# --------------------------------------------------------------------------- the paper's view, vectorised
def _structure_column(codes: np.ndarray, others: dict[int, str] | None) -> pa.DictionaryArray:
    """The ``structure`` column: the three-mass structures by code, a longer chain's by name.

    ``others`` maps a row (whose code is -1) to the name of a structure outside
    :data:`STRUCTURES` (three or more zero pairs); those names follow
    :data:`STRUCTURE_NAMES` in this chunk's dictionary. Without them the column
    is the fixed dictionary, as before.
    """
    if not others:
        return _dictionary(codes, STRUCTURE_NAMES)
    extra = sorted(set(others.values()))
    if len(STRUCTURE_NAMES) + len(extra) > np.iinfo(np.int8).max:
        raise StudyError(
            f"a chunk holds {len(extra)} different structures beyond a three-mass chain's, more than its "
            "int8 dictionary holds: use a smaller chunk_size"
        )
    names = STRUCTURE_NAMES + tuple(extra)
    at = {name: len(STRUCTURE_NAMES) + k for k, name in enumerate(extra)}
    full = np.array(codes, dtype=np.int8)
    for i, name in others.items():
        full[i] = at[name]
    return _dictionary(full, names)


def _dictionary(codes: np.ndarray, names: tuple[str, ...]) -> pa.DictionaryArray:
    """A dictionary-encoded string column with a fixed dictionary; code -1 is null."""
    codes = np.ascontiguousarray(codes, dtype=np.int8)
    n = codes.size
    mask = codes < 0
    if mask.any():
        valid = pa.py_buffer(np.packbits(~mask, bitorder="little"))
        idx = pa.Array.from_buffers(pa.int8(), n, [valid, pa.py_buffer(np.where(mask, 0, codes).astype(np.int8))])
    else:
        idx = pa.Array.from_buffers(pa.int8(), n, [None, pa.py_buffer(codes)])
    return pa.DictionaryArray.from_arrays(idx, pa.array(names, type=pa.string()))


def paper_columns(
    omegas: np.ndarray, residues: np.ndarray, *, residue_scales: np.ndarray | None = None,
    residue_errors: np.ndarray | None = None, chains: dict[str, np.ndarray] | None = None,
    models: Sequence[ModalModel] | None = None, batch: bool = True,
) -> dict[str, pa.Array | np.ndarray]:
    """The paper's view and the zero structure of many modal models, vectorised.

    Parameters
    ----------
    omegas : (n, n_modes) ndarray, rad/s, ascending per row (0 for a rigid-body mode)
    residues : (n, n_modes) ndarray
    residue_scales, residue_errors : (n, n_modes) ndarray or None
        Each residue's rounding scale and bound (:class:`~physzeros.algebra.modal.ModalModel`):
        the rows that go the slow way are judged with them (a light mass's soft
        modes keep their residues); None: the relative rules of a model without them.
    chains : dict or None
        The three-mass chains the modes are of (``masses`` (n, 3) kg, ``k12``, ``k23``,
        ``k13`` (n,) N/m, ``b``, ``c`` (n, 3)): a slow row is the chain's own
        :meth:`~physzeros.algebra.modal.ModalModel.from_matrices`, as ``analyze``'s
        (N(S)'s degree from the Markov parameters, the rigid-body residue's structure,
        the spring tree's zeros of a chain without a cross spring driven and sensed at
        single masses), and a fast row needs the matrices' relative degree 0
        (:func:`~physzeros.algebra.modal.first_markov_decided`).
    models : sequence of ModalModel or None
        Instead of ``chains``: each row's own model (an MJCF base's analyses), which a slow
        row uses as it is.
    batch : bool
        The slow rows' paper views computed together (:func:`~physzeros.algebra.paper.paper_views`);
        False: one by one (:func:`~physzeros.algebra.paper.paper_view`), the twin (same bits, tested).

    Returns
    -------
    dict of column name -> (n,) array
        The columns ``paper`` .. ``paper_reason`` listed in :mod:`physzeros.studies.sweep`.

    Notes
    -----
    Rows with three distinct modes, a rigid-body mode first and no residue
    below :data:`physzeros.algebra.modal.RESIDUE_RTOL` of the largest are the paper's
    system and are classified by the closed form, where its answer is decided with
    room to spare (with rounding bounds: :data:`GATE_MARGIN`); every other row goes
    through its ``ModalModel`` (the structure's roots, or those of the minimal N(S)),
    :meth:`~physzeros.algebra.modal.ModalModel.undecided` and
    :func:`~physzeros.algebra.paper.paper_view`, one by one. A row whose zeros
    double precision cannot type gets a null structure and the reason in
    ``paper_reason``, as ``analyze`` refuses the configuration.
    """
    omegas = np.asarray(omegas, dtype=float)
    residues = np.asarray(residues, dtype=float)
    n, nm = omegas.shape
    if nm == 3:
        w0, w_u, w_v = omegas[:, 0], omegas[:, 1], omegas[:, 2]
        aR, au, av = residues[:, 0], residues[:, 1], residues[:, 2]
        thr = RESIDUE_RTOL * np.maximum(np.maximum(np.abs(aR), np.abs(au)), np.abs(av))
        gap = OMEGA_RTOL * w_v
        fast = (w0 == 0.0) & (w_u - w0 > gap) & (w_v - w_u > gap) & (np.abs(aR) > thr) & (np.abs(au) > thr) & (np.abs(av) > thr)
        if residue_errors is not None:
            fast = _decided_rows(omegas, residues, np.asarray(residue_errors, dtype=float), fast)
        # N(S)'s degree as the matrices decide it (the slow way's, analyze's): a fast row needs r = 0
        if chains is not None and residue_errors is not None:
            fast &= first_markov_decided(chains["masses"], chains["b"], chains["c"], margin=GATE_MARGIN)
        elif models is not None:
            fast &= np.array([m.degree_undecided is None and m.relative_degree in (None, 0) for m in models], dtype=bool)
    else:
        fast = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(fast)
    if idx.size == n:  # the common case: every row is the paper's system, no scatter
        out = _closed_form_rows(omegas, residues)
    else:
        f = np.full
        out = {
            "paper": np.zeros(n, dtype=bool),
            "sign_flipped": np.zeros(n, dtype=bool),
            **{k: f(n, np.nan) for k in ("alpha_u", "alpha_v", "kappa", "eta")},
            "structure_code": np.zeros(n, dtype=np.int8),
            "case": f(n, -1, dtype=np.int8),
            "panel": f(n, -1, dtype=np.int8),
            **{f"alpha_v_{k}": f(n, np.nan) for k in ("break_away", "rejoin", "transition")},
            **{f"margin_{k}": f(n, np.nan) for k in ("break_away", "rejoin", "transition")},
            "margin": f(n, np.nan),
            "nearest": f(n, -1, dtype=np.int8),
            "alternating_signs": np.zeros(n, dtype=bool),
        }
        if idx.size:
            for k, v in _closed_form_rows(omegas[idx], residues[idx]).items():
                out[k][idx] = v
    reasons = None
    others: dict[int, str] = {}  # rows whose structure a three-mass chain cannot have: by name
    slow = np.flatnonzero(~fast)
    if slow.size:
        reasons = np.full(n, None, dtype=object)
        items = []
        for i in slow.tolist():
            if models is not None:
                model = models[i]
            else:
                sc = None if residue_scales is None else residue_scales[i]
                er = None if residue_errors is None else residue_errors[i]
                if chains is not None and er is not None:
                    try:
                        model = _with_chain(chains, i)
                    except ModelError as exc:  # analyze refuses the chain (a coupling below resolution)
                        out["structure_code"][i] = -1
                        reasons[i] = str(exc)
                        continue
                else:
                    model = ModalModel(omegas[i], residues[i], sc, er)
            items.append((i, model))
        if batch:
            _slow_rows(out, reasons, others, items)
        else:
            for i, model in items:
                _slow_row(out, reasons, others, i, model)
    out["structure"] = _structure_column(out["structure_code"], others)
    out["case"] = _dictionary(out["case"], _CASES)
    out["panel"] = _dictionary(out["panel"], _PANELS)
    out["nearest"] = _dictionary(out["nearest"], _NEAREST)
    out["paper_reason"] = pa.nulls(n, pa.string()) if reasons is None else pa.array(reasons, type=pa.string())
    return out


def _paper_numerator(omegas: np.ndarray, residues: np.ndarray) -> tuple[np.ndarray, ...]:
    r"""``(c2, c1, c0, s2, s1)``: N(S) = c2 S^2 + c1 S + c0 of three-mode rows, and the sums of
    |terms| of c2 and c1, :math:`N(S) = \alpha_R (S + \omega_u^2)(S + \omega_v^2)
    + \alpha_u S (S + \omega_v^2) + \alpha_v S (S + \omega_u^2)`."""
    aR, au, av = residues[:, 0], residues[:, 1], residues[:, 2]
    lu, lv = omegas[:, 1] ** 2, omegas[:, 2] ** 2
    c2, s2 = aR + au + av, np.abs(aR) + np.abs(au) + np.abs(av)
    c1 = aR * (lu + lv) + au * lv + av * lu
    s1 = np.abs(aR) * (lu + lv) + np.abs(au) * lv + np.abs(av) * lu
    c0 = aR * lu * lv
    return c2, c1, c0, s2, s1


def _decided_rows(omegas: np.ndarray, residues: np.ndarray, errors: np.ndarray, fast: np.ndarray) -> np.ndarray:
    """``fast`` less the rows whose structure the closed form would not decide with :data:`GATE_MARGIN` to spare.

    The tests of the slow way, each with the margin: no mode near cancelling by rounding
    (its residue within ROUNDING_MULTIPLE of its bound) or by coinciding with its zero
    (:data:`~physzeros.algebra.modal.PAIR_RTOL`, or on a spring tree
    :data:`~physzeros.algebra.modal.STRUCTURE_RTOL`); N(S)'s leading and constant coefficients
    clear of both degree tests (the rounding one of
    :func:`~physzeros.algebra.modal.numerator_coefficients` and the closed form's
    :data:`~physzeros.algebra.modal.DEGREE_RTOL`); every root typed by the undecided rule
    (:func:`~physzeros.algebra.modal.decided_batched`).
    """
    idx = np.flatnonzero(fast)
    if idx.size == 0:
        return fast
    om, al, er = omegas[idx], residues[idx], errors[idx]
    g = GATE_MARGIN
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ok = np.all(np.abs(al) > g * ROUNDING_MULTIPLE * er, axis=1)
        # a zero this near its pole: the slow way cancels it by rounding (PAIR_RTOL) or, on a spring
        # tree, by structure (STRUCTURE_RTOL, the larger)
        ok &= np.all(pair_deltas(om, al) > g * max(PAIR_RTOL, STRUCTURE_RTOL), axis=1)
        c2, c1, c0, s2, _ = _paper_numerator(om, al)
        eps3 = 3.0 * np.finfo(float).eps
        amax = np.max(np.abs(al), axis=1)
        ok &= np.abs(c2) > g * np.maximum(DEGREE_RTOL * s2, ROUNDING_MULTIPLE * (eps3 * s2 + np.sum(er, axis=1)))
        ok &= np.abs(al[:, 0]) > g * np.maximum(DEGREE_RTOL * amax, ROUNDING_MULTIPLE * (eps3 * np.abs(al[:, 0]) + er[:, 0]))
        S = _quadratic_roots(np.where(ok, c2, 1.0), np.where(ok, c1, 0.0), np.where(ok, c0, -1.0))
        # residues of one sign have real roots interlacing the poles: decided whatever the bounds
        # (decided_batched says so too), so only the others pay for them
        mixed = ok & ~(np.all(al > 0, axis=1) | np.all(al < 0, axis=1))
        real = np.all(S.imag == 0, axis=1)
        for rows, roots in ((mixed & real, S.real), (mixed & ~real, S)):  # real roots in real arithmetic (the same numbers)
            if rows.any():
                r = roots[rows]
                ok[rows] &= decided_batched(al[rows], r, root_rounding_bounds(om[rows], al[rows], er[rows], r), margin=g)
    out = fast.copy()
    out[idx[~ok]] = False
    return out


def _with_chain(chains: dict[str, np.ndarray], i: int) -> ModalModel:
    """Row ``i``'s model as ``analyze`` builds it: :meth:`~physzeros.algebra.modal.ModalModel.from_matrices`
    of its chain's matrices (N(S)'s degree from the Markov parameters, the rigid-body residue's structure,
    the spring tree's roots where the chain has no cross spring and single-mass weights, and the rounding
    bounds of its own solve), so a slow row's answer is analyze's.

    Raises
    ------
    ModelError
        Where analyze refuses the chain.
    """
    spec = ChainSpec(masses=tuple(chains["masses"][i]), k12=float(chains["k12"][i]), k23=float(chains["k23"][i]),
                     k13=float(chains["k13"][i]), b=tuple(chains["b"][i]), c=tuple(chains["c"][i]))
    return ModalModel.from_matrices(*chain_matrices(spec))


def _closed_form_rows(omegas: np.ndarray, residues: np.ndarray) -> dict[str, np.ndarray]:
    """The columns ``paper`` .. ``alternating_signs`` of rows that are all the paper's system."""
    aR, au, av = residues[:, 0], residues[:, 1], residues[:, 2]
    alpha_u, alpha_v = au / aR, av / aR
    kappa = alpha_u / alpha_v
    eta = omegas[:, 1] / omegas[:, 2]
    e2 = eta * eta
    brk, rej, trans = special_values_array(kappa, eta)
    with np.errstate(divide="ignore", invalid="ignore"):
        margins = [(alpha_v - v) / np.abs(v) for v in (brk, rej, trans)]
    # the overall margin counts only special values of alpha_v's own panel (sign), as
    # paper_view does: those alpha_v can reach without passing through 0
    top = alpha_v > 0
    absm = [np.where((v > 0) == top, np.abs(m), np.nan) for v, m in zip((brk, rej, trans), margins)]
    mmin = np.fmin(np.fmin(absm[0], absm[1]), absm[2])  # NaN only where none exists
    # the first of the smallest, as argmin over (NaN -> inf) would pick
    near = np.where(absm[0] == mmin, 0, np.where(absm[1] == mmin, 1, 2)).astype(np.int8)
    near[np.isnan(mmin)] = -1
    return {
        "paper": np.ones(aR.size, dtype=bool),
        "sign_flipped": aR < 0,
        "alpha_u": alpha_u,
        "alpha_v": alpha_v,
        "kappa": kappa,
        "eta": eta,
        "structure_code": classify_closed_form(kappa, eta, alpha_v),
        "case": np.where(kappa > 0, 0, np.where(kappa >= -e2, 1, np.where(kappa >= -1.0, 2, 3))).astype(np.int8),
        "panel": np.where(alpha_v > 0, 0, 1).astype(np.int8),
        "alpha_v_break_away": brk,
        "alpha_v_rejoin": rej,
        "alpha_v_transition": trans,
        "margin_break_away": margins[0],
        "margin_rejoin": margins[1],
        "margin_transition": margins[2],
        "margin": mmin,
        "nearest": near,
        "alternating_signs": (alpha_u < 0) & (alpha_v > 0),
    }


def _slow_rows(out: dict, reasons: np.ndarray, others: dict[int, str], items: list) -> None:
    """:func:`_slow_row` of each ``(i, model)``, their paper views computed together
    (:func:`~physzeros.algebra.paper.paper_views`; the same bits, tested against :func:`_slow_row`)."""
    viewed = []
    for i, model in items:
        try:
            _structure_of_row(out, others, i, model)
        except ModelError as exc:
            out["structure_code"][i] = -1
            reasons[i] = str(exc)
            continue
        viewed.append((i, model))
    for (i, _), v in zip(viewed, paper_views([m for _, m in viewed])):
        if isinstance(v, ModelError):
            out["structure_code"][i] = -1
            reasons[i] = str(v)
        elif isinstance(v, NotPaperSystemError):
            reasons[i] = str(v)
        elif isinstance(v, Exception):
            raise v  # what paper_view raises beyond these
        else:
            _paper_row(out, i, v)


def _structure_of_row(out: dict, others: dict[int, str], i: int, model: ModalModel) -> None:
    """Row ``i``'s structure code from its model's roots (ModelError: undecided, as :func:`_slow_row` says)."""
    S = model.S_roots()
    why = model.undecided(S)
    if why is not None:
        raise ModelError(why)
    st = structure_of_roots(S)
    if tuple(sorted(st)) in STRUCTURES:
        out["structure_code"][i] = structure_code(st)
    else:  # a longer chain's structure: no code, its name in the structure column
        out["structure_code"][i] = -1
        others[i] = structure_name(st)


def _slow_row(out: dict, reasons: np.ndarray, others: dict[int, str], i: int, model: ModalModel) -> None:
    """Fill row ``i`` from one ModalModel: the structure from the roots, the paper's view if any.

    A model whose cancellations double precision cannot decide (ModelError), or
    whose zeros it cannot type (:meth:`~physzeros.algebra.modal.ModalModel.undecided`),
    gets no structure (null) and the reason, never a guessed one. A structure no
    three-mass chain has (an MJCF base of four or more masses) gets code -1 and
    its name in ``others`` (row -> name), for :func:`_structure_column`.
    """
    try:
        _structure_of_row(out, others, i, model)
        v = paper_view(model)
    except ModelError as exc:
        out["structure_code"][i] = -1
        reasons[i] = str(exc)
        return
    except NotPaperSystemError as exc:
        reasons[i] = str(exc)
        return
    _paper_row(out, i, v)


def _paper_row(out: dict, i: int, v) -> None:
    """Fill row ``i``'s paper columns from its :class:`~physzeros.algebra.paper.PaperView`."""
    nan = float("nan")
    out["paper"][i] = True
    out["sign_flipped"][i] = v.sign_flipped
    out["alpha_u"][i] = v.alpha_u
    out["alpha_v"][i] = v.alpha_v
    out["kappa"][i] = v.kappa
    out["eta"][i] = v.eta
    # the structure stays the model's roots' (of its spring tree, where it has one), as analyze's
    # "structure": the paper's predicted one comes from the residues alone, which the tree outranks
    out["case"][i] = _CASES.index(v.case)
    out["panel"][i] = _PANELS.index(v.panel)
    for col, val in (("break_away", v.alpha_v_break_away), ("rejoin", v.alpha_v_rejoin), ("transition", v.alpha_v_transition)):
        out[f"alpha_v_{col}"][i] = nan if val is None else val
        out[f"margin_{col}"][i] = nan if val is None else (v.alpha_v - val) / abs(val)
    out["margin"][i] = nan if v.margin is None else v.margin
    out["nearest"][i] = -1 if v.nearest is None else _NEAREST.index(v.nearest)
    out["alternating_signs"][i] = v.alternating_signs


# --------------------------------------------------------------------------- damped rows
def rayleigh_of_zeta(omegas: np.ndarray, zeta) -> tuple[np.ndarray, np.ndarray]:
    r"""Rayleigh coefficients of "zeta": :math:`a = 0`, :math:`b = 2\zeta/\omega_1` (the one home of that choice).

    Parameters
    ----------
    omegas : (n, n_modes) ndarray, rad/s, ascending per row
    zeta : (n,) array_like
        Damping ratio wanted for the first flexible (smallest nonzero) mode.

    Returns
    -------
    a : (n,) ndarray, 1/s (zeros)
    b : (n,) ndarray, s (NaN where a row has no flexible mode)
    """
    omegas = np.asarray(omegas, dtype=float)
    w1 = np.min(np.where(omegas > 0, omegas, np.inf), axis=1)
    with np.errstate(divide="ignore"):
        b = np.where(np.isfinite(w1), 2.0 * np.asarray(zeta, dtype=float) / w1, np.nan)
    return np.zeros(omegas.shape[0]), b


def _paper_rows(omegas: np.ndarray, residues: np.ndarray) -> np.ndarray:
    """Rows where the batched numerator applies: three distinct modes, rigid first, no residue negligible,
    and a constant term of N(S) the origin test keeps (as paper_columns' fast rows, and more strictly)."""
    n, nm = omegas.shape
    if nm != 3:
        return np.zeros(n, dtype=bool)
    w0, w_u, w_v = omegas[:, 0], omegas[:, 1], omegas[:, 2]
    aR, au, av = residues[:, 0], residues[:, 1], residues[:, 2]
    amax = np.maximum(np.maximum(np.abs(aR), np.abs(au)), np.abs(av))
    thr = RESIDUE_RTOL * amax
    gap = OMEGA_RTOL * w_v
    ok = (w0 == 0.0) & (w_u - w0 > gap) & (w_v - w_u > gap) & (np.abs(aR) > thr) & (np.abs(au) > thr) & (np.abs(av) > thr)
    # numerator_coefficients sets a constant term within DEGREE_RTOL of its reach to 0 (an ORIGIN pair):
    # such rows go the slow way, which makes that choice
    return ok & (np.abs(aR) > DEGREE_RTOL * amax)


def _quadratic_roots(c2: np.ndarray, c1: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """Both roots of c2 S^2 + c1 S + c0 (c2 != 0), (m, 2) complex: real ones exactly real (imaginary part 0,
    as LAPACK's real solver gives them), the larger from the stable form and the other from the product."""
    disc = c1 * c1 - 4.0 * c2 * c0
    out = np.empty((c2.size, 2), dtype=complex)
    real = disc >= 0
    q = -0.5 * (c1 + np.where(c1 >= 0, 1.0, -1.0) * np.sqrt(np.where(real, disc, 0.0)))
    with np.errstate(divide="ignore", invalid="ignore"):
        out[:, 0] = np.where(real, q / c2, complex(0.0))
        out[:, 1] = np.where(real, np.where(q != 0, c0 / np.where(q != 0, q, 1.0), 0.0), complex(0.0))
    re = -c1 / (2.0 * c2)
    im = np.sqrt(np.where(real, 0.0, -disc)) / (2.0 * np.abs(c2))
    out[~real, 0] = re[~real] + 1j * im[~real]
    out[~real, 1] = re[~real] - 1j * im[~real]
    return out


def chain_rayleigh_zeros(omegas: np.ndarray, residues: np.ndarray, a, b) -> np.ndarray:
    r"""Zeros (rad/s) of many chains under :math:`C = aM + bK`, vectorised: the Rayleigh closed form.

    For the paper's three-mode rows :math:`N(S) = \alpha_R (S + \omega_u^2)(S + \omega_v^2)
    + \alpha_u S (S + \omega_v^2) + \alpha_v S (S + \omega_u^2)`, its leading terms dropped as
    :func:`~physzeros.algebra.modal.numerator_coefficients` drops them; its roots (the
    quadratic formula in its stable form) go to :func:`~physzeros.algebra.damping.rayleigh_zeros_batched`
    per degree. Every other row goes through
    :func:`~physzeros.algebra.damping.rayleigh_zeros` of its ``ModalModel``.

    Parameters
    ----------
    omegas, residues : (n, n_modes) ndarray
        The undamped modes (rad/s, ascending; residues 1/kg).
    a : (n,) array_like, 1/s
    b : (n,) array_like, s

    Returns
    -------
    (n, w) complex ndarray
        The zeros of each row, unsorted, NaN-padded (w = the most any row has).
    """
    omegas = np.asarray(omegas, dtype=float)
    residues = np.asarray(residues, dtype=float)
    n = omegas.shape[0]
    a = np.broadcast_to(np.asarray(a, dtype=float), (n,))
    b = np.broadcast_to(np.asarray(b, dtype=float), (n,))
    fast = _paper_rows(omegas, residues)
    parts: list[tuple[np.ndarray, np.ndarray]] = []
    idx = np.flatnonzero(fast)
    if idx.size:
        c2, c1, c0, s2, s1 = _paper_numerator(omegas[idx], residues[idx])
        deg2 = np.abs(c2) > DEGREE_RTOL * s2
        deg1 = ~deg2 & (np.abs(c1) > DEGREE_RTOL * s1)
        deg0 = ~deg2 & ~deg1
        for mask, S in (
            (deg2, lambda m: _quadratic_roots(c2[m], c1[m], c0[m])),
            (deg1, lambda m: (-c0[m] / c1[m]).astype(complex)[:, None]),
            (deg0, lambda m: np.zeros((int(m.sum()), 0), dtype=complex)),
        ):
            if mask.any():
                rows = idx[mask]
                parts.append((rows, rayleigh_zeros_batched(S(mask), a[rows], b[rows], n_modes=3)))
    for i in np.flatnonzero(~fast):
        z = rayleigh_zeros(ModalModel(omegas[i], residues[i]), float(a[i]), float(b[i]))
        parts.append((np.array([i]), z[None, :]))
    width = max((p.shape[1] for _, p in parts), default=0)
    out = np.full((n, width), complex(np.nan, np.nan))
    for rows, z in parts:
        out[rows, : z.shape[1]] = z
    return out


def zero_summary(zeros: np.ndarray) -> dict[str, np.ndarray]:
    """What a row says about its zeros: NMP count, the smallest ``|Re s|`` and its side.

    Parameters
    ----------
    zeros : (n, w) complex ndarray, rad/s, NaN-padded

    Returns
    -------
    dict
        ``nmp_count`` (n,) int16: zeros with ``Re s > AXIS_RTOL |s|`` (the CNMP/RNMP of
        :func:`~physzeros.algebra.damping.zero_type`); ``min_abs_re`` (n,) float, rad/s
        (NaN for a row without zeros); ``min_abs_re_side`` (n,) int8 index into
        :data:`SIDES` (-1 for a row without zeros; on a tie "axis", then "right").
    """
    z = np.asarray(zeros, dtype=complex)
    n = z.shape[0]
    finite = np.isfinite(z.real) & np.isfinite(z.imag)
    mag = np.abs(np.where(finite, z, 0))
    axis = finite & (np.abs(z.real) <= AXIS_RTOL * mag)
    right = finite & ~axis & (z.real > 0)
    absre = np.where(finite, np.abs(z.real), np.inf)
    if z.shape[1]:
        low = np.min(absre, axis=1)
        has = np.isfinite(low)
        near = absre == low[:, None]  # a tie (an undamped quartet's +-Re) reports the right side
        side = np.where((near & axis).any(axis=1), 2, np.where((near & right).any(axis=1), 1, 0)).astype(np.int8)
        side[~has] = -1
        mn = np.where(has, low, np.nan)
    else:
        side, mn = np.full(n, -1, dtype=np.int8), np.full(n, np.nan)
    return {"nmp_count": right.sum(axis=1).astype(np.int16), "min_abs_re": mn, "min_abs_re_side": side}


def damped_columns(omegas: np.ndarray, residues: np.ndarray, rayleigh_a, rayleigh_b, zeta, *,
                   undecided: Sequence[str | None] | None = None) -> dict[str, object]:
    """The damped columns of a chunk of chains (see :mod:`physzeros.studies.sweep`, "The columns").

    ``zeta`` (NaN where not given) sets a = 0, b = 2 zeta/omega_1 (:func:`rayleigh_of_zeta`);
    elsewhere a = ``rayleigh_a``, b = ``rayleigh_b``. A row in ``undecided`` (a reason, else
    None: its undamped structure is null) has no zero summary, as :func:`_mjcf_damped_columns`'
    rows: Rayleigh damping moves each undamped zero pair to the roots of
    s^2 + (a + b w^2) s + w^2, so zeros the undamped analysis cannot type are not typed damped.
    """
    omegas = np.asarray(omegas, dtype=float)
    n = omegas.shape[0]
    zeta = np.broadcast_to(np.asarray(zeta, dtype=float), (n,))
    za, zb = rayleigh_of_zeta(omegas, np.where(np.isnan(zeta), 0.0, zeta))
    given = ~np.isnan(zeta)
    a = np.where(given, za, np.broadcast_to(np.asarray(rayleigh_a, dtype=float), (n,)))
    b = np.where(given, zb, np.broadcast_to(np.asarray(rayleigh_b, dtype=float), (n,)))
    w1 = np.min(np.where(omegas > 0, omegas, np.inf), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta_1 = np.where(np.isfinite(w1), 0.5 * (a / w1 + b * w1), np.nan)
    kind = np.where((a > 0) | (b > 0), DAMPING_KINDS.index("rayleigh"), DAMPING_KINDS.index("none")).astype(np.int8)
    summ = zero_summary(chain_rayleigh_zeros(omegas, residues, a, b))
    if undecided is not None:
        _without_summary(summ, np.array([u is not None for u in undecided], dtype=bool))
    return _damped_columns(kind, a, b, zeta_1, summ)


def _without_summary(summ: dict[str, np.ndarray], rows: np.ndarray) -> None:
    """Clear the zero summary of ``rows`` (bool mask), whose zeros are not typed: ``nmp_count`` -1,
    ``min_abs_re`` NaN, ``min_abs_re_side`` null."""
    summ["nmp_count"][rows] = -1
    summ["min_abs_re"][rows] = np.nan
    summ["min_abs_re_side"][rows] = -1


def _damped_columns(kind, a, b, zeta_1, summ) -> dict[str, object]:
    """The damped columns of a chunk, chain or MJCF alike."""
    return {
        "damping": _dictionary(kind, DAMPING_KINDS),
        "damping_a": a,
        "damping_b": b,
        "zeta_1": zeta_1,
        "nmp_count": summ["nmp_count"],
        "min_abs_re": summ["min_abs_re"],
        "min_abs_re_side": _dictionary(summ["min_abs_re_side"], SIDES),
    }


def _mjcf_damped_columns(analyses, undecided: Sequence[str | None] | None = None) -> dict[str, object]:
    """The damped columns of MJCF rows, from each configuration's damped analysis (undamped when its damping is 0).

    A row in ``undecided`` (a reason, else None) has no zero summary: ``nmp_count`` -1,
    ``min_abs_re`` NaN, ``min_abs_re_side`` null (its zeros are not typed).
    """
    n = len(analyses)
    zs: list[list[complex]] = []
    kind = np.zeros(n, dtype=np.int8)
    a, b, zeta_1 = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    open_ = np.zeros(n, dtype=bool) if undecided is None else np.array([u is not None for u in undecided], dtype=bool)
    for i, an in enumerate(analyses):
        d = an.damped
        if open_[i] or an.undecided is not None:
            open_[i] = True
            zs.append([])
            if an.linearization.damped:  # damped, of a kind its damped analysis (not run) would say: null
                kind[i] = -1
            continue
        if d is None:
            zs.append([z.s for z in an.modal.zeros()])
            a[i] = b[i] = 0.0
            continue
        zs.append([z.s for z in d.zeros])
        kind[i] = DAMPING_KINDS.index(d.damping.kind)
        if d.damping.kind == "rayleigh":
            a[i], b[i] = d.damping.a, d.damping.b
        flex = [m for m in d.modal.to_dict()["modes"] if m["omega"] > 0 and m["zeta"] < 1.0]
        if flex:
            zeta_1[i] = min(flex, key=lambda m: m["omega"])["zeta"]
    width = max((len(z) for z in zs), default=0)
    arr = np.full((n, width), complex(np.nan, np.nan))
    for i, z in enumerate(zs):
        arr[i, : len(z)] = z
    summ = zero_summary(arr)
    _without_summary(summ, open_)
    return _damped_columns(kind, a, b, zeta_1, summ)
