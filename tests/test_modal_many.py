"""ModalModel.from_matrices_many (a stack of one size's models built together) against the loop of from_matrices, bit for bit.

Each model is compared whole: every field and every memo it carries after construction, then its minimal
form (fields and memos), S_roots() and undecided() -- or the refusal's type and words at the step that
refuses. The stacked path must clear the generic models (else these tests would only test the loop
against itself): each case counts how many it built.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from physzeros.algebra.chain import ChainSpec, chain_matrices
from physzeros.algebra.modal import ModalModel
from physzeros.errors import ModelError
from test_degree import C_NOT_ZERO, C_ZERO, RIGID_TREE
from test_modal_fast import WEAK, _laplacian

MODELS = Path(__file__).resolve().parent.parent / "models"


def _bits(v):
    if isinstance(v, np.ndarray):
        return ("array", v.dtype.str, v.shape, v.tobytes(), v.flags.writeable)
    if isinstance(v, float):
        return ("float", np.float64(v).tobytes())
    if isinstance(v, tuple):  # a memo of _reduce: (groups, arrays...)
        return tuple(_bits(x) for x in v)
    if isinstance(v, ModalModel):
        return ("model", _state(v))
    return (type(v).__name__, v)


def _state(m: ModalModel) -> dict:
    """Every attribute the model holds (its fields and its memos), as exact bytes."""
    return {k: ("itself",) if v is m else _bits(v) for k, v in sorted(m.__dict__.items())}


def _outcome(build):
    """What a model says, step by step as analyze asks (from_matrices, minimal, S_roots, undecided), as bytes."""
    try:
        m = build()
    except ModelError as exc:
        return [("refused", type(exc).__name__, str(exc))]
    out = [_state(m)]
    try:
        mn = m.minimal()
        out.append(("minimal is model", mn is m, _state(mn)))
        S = m.S_roots()
        out += [_bits(S), m.undecided(minimal=mn), _state(m)]  # the memos the answers left on the model
    except ModelError as exc:
        out.append(("refused", type(exc).__name__, str(exc)))
    return out


def _stack(cases):
    """(M, K, b, c) stacks of a list of one size's (M, K, b, c)."""
    return (np.array([np.asarray(x[0], dtype=float) for x in cases]), np.array([np.asarray(x[1], dtype=float) for x in cases]),
            np.array([np.asarray(x[2], dtype=float).ravel() for x in cases]),
            np.array([np.asarray(x[3], dtype=float).ravel() for x in cases]))


def _compare(cases) -> int:
    """The loop against the stacked path on a list of (M, K, b, c) of one size; the number the stack built."""
    M, K, b, c = _stack(cases)
    stacked = ModalModel._stacked(M, K, b, c)
    for i, case in enumerate(cases):
        want = _outcome(lambda: ModalModel.from_matrices(*case))
        got = _outcome(lambda: stacked[i] if stacked[i] is not None else ModalModel.from_matrices(M[i], K[i], b[i], c[i]))
        assert got == want, i
    # the public entry: the same models, or the loop's first refusal with its words
    try:
        want_all = [ModalModel.from_matrices(*case) for case in cases]
    except ModelError as exc:
        with pytest.raises(ModelError) as many:
            ModalModel.from_matrices_many(M, K, b, c)
        assert str(many.value) == str(exc)
    else:
        got_all = ModalModel.from_matrices_many(M, K, b, c)
        assert [_state(g) for g in got_all] == [_state(w) for w in want_all]
    return sum(s is not None for s in stacked)


def _chain(rng, n, *, t):
    """A random chain of n masses (as tests/test_modal_fast.py's): spreads, grounds, rounding, point or dense weights."""
    masses = 10.0 ** rng.uniform(-10, 6, n) if t % 5 == 0 else rng.uniform(0.5, 5.0, n)
    ks = 10.0 ** rng.uniform(-6, 12, n - 1) if t % 7 == 0 else rng.uniform(10.0, 500.0, n - 1)
    edges = [(i, i + 1, float(k)) for i, k in enumerate(ks)]
    if t % 4 == 1:  # a cross spring closes a loop: no tree
        edges.append((0, n - 1, float(rng.uniform(1.0, 100.0))))
    grounds = [(0, float(rng.uniform(1.0, 50.0)))] if t % 6 == 0 else []
    K = _laplacian(n, edges, grounds)
    if t % 9 == 0:
        K = K * (1.0 + 1e-15 * rng.standard_normal((n, n)))  # finite-difference-like rounding, not symmetric
    pick = t % 3
    b = np.eye(n)[0] if pick == 0 else rng.standard_normal(n)
    c = np.eye(n)[n - 1] if pick < 2 and t % 2 else rng.standard_normal(n)
    if t % 8 == 0:
        c = c.copy()
        c[0] = 2e-17  # a linearised sensor's rounding beside weights of 1
    if t % 10 == 0:
        b = np.array([1.0, -1.0] * n)[:n]  # sums to 0 or 1 over the free body: the rigid residue's structure
    return np.diag(masses), K, b, c


def test_shipped_models_stacked_are_the_loops():
    from physzeros.physics.linearize import linearize
    from physzeros.physics.mjcf import load_model

    by_size: dict = {}
    for f in sorted(MODELS.glob("*.xml")):
        lin = linearize(load_model(f))
        by_size.setdefault(lin.M.shape, []).append((lin.M, lin.K, lin.b, lin.c))
    assert sum(len(v) for v in by_size.values()) >= 10
    built = sum(_compare(cases) for cases in by_size.values())
    assert built >= 5, built  # the shipped chains are generic: the stack clears them


@pytest.mark.parametrize("n", [3, 4, 6])
def test_random_chains_stacked_are_the_loops(n):
    rng = np.random.default_rng(140 + n)
    cases = [_chain(rng, n, t=t) for t in range(90)]
    built = _compare(cases)
    assert built >= 40, built


def test_bench_chains_stacked_are_the_loops():
    # scripts/bench_validate.py's random 3-mass chains (dense weights, no ground): every one is stacked
    rng = np.random.default_rng(0)
    cases = []
    for _ in range(60):
        masses = tuple(rng.uniform(0.5, 5.0, 3).round(6))
        k12, k23 = rng.uniform(20.0, 400.0, 2).round(6)
        b, c = tuple(rng.normal(size=3).round(6)), tuple(rng.normal(size=3).round(6))
        cases.append(chain_matrices(ChainSpec(masses=masses, k12=float(k12), k23=float(k23), b=b, c=c)))
    assert _compare(cases) == len(cases)


#: Equal masses and springs, a sensor orthogonal to the mode (1, 0, -1): its residue is rounding, the tree is asked.
WEAK3 = (np.eye(3), _laplacian(3, [(0, 1, 100.0), (1, 2, 100.0)]), np.array([1.0, 2.0, 3.0]), np.array([1.0, 0.5, 1.0]))


def _issue13_cases():
    """Issue 13's rules and refusals, each between generic chains (refusals in the middle of a stack)."""
    (m, k) = RIGID_TREE
    rigid = [chain_matrices(ChainSpec(masses=tuple(m), k12=k[0], k23=k[1], b=(1.0, 0.0, 0.0), c=tuple(cc)))
             for cc in (C_NOT_ZERO, C_ZERO)]  # row 964: undecided; binary fractions: decided
    light = chain_matrices(ChainSpec(  # row 1537: the tree's residue keeps the light mass's stiff mode
        masses=(8.814559406325005e-11, 1.9193155142970366, 0.739714898651133),
        k12=0.5456101277501019, k23=1.5513805567482473, b=(0.0, 0.0, 1.0), c=(-2.017, 0.668, -0.03)))
    K3 = _laplacian(3, [(0, 1, 100.0), (1, 2, 50.0)])
    M3 = np.diag([1.0, 2.0, 3.0])
    b, c = np.array([1.0, 0.0, 0.0]), np.array([0.0, -0.1, 1.0])
    special = [
        *rigid, light,
        (np.eye(3), K3, np.array([1.0, 1.0, 0.0]), np.array([1.0, -1.0, 0.0])),  # h_0 = 0 within rounding: degree undecided
        (M3, -K3, b, c),  # negative springs: refused
        (np.diag([1.0, -2.0, 3.0]), K3, b, c),  # not positive definite: refused
        (np.diag([1.0, 2.0, np.nan]), K3, b, c),  # not finite: refused
        (np.diag([1.0, 2.0, np.inf]), K3, b, c),
        (M3, np.zeros((3, 3)), b, c),  # three free masses
        (np.diag([1.0, 1.0, 1.0]), _laplacian(3, [(0, 1, 1.0), (1, 2, 1e12)]), b, b),  # spread beyond eigh's: dgejsv
        (M3, K3, np.zeros(3), c),  # G identically zero
        (np.diag([1e-12, 1.0, 1.0]), K3, np.eye(3)[0], np.eye(3)[2]),
        (M3 + 0.1 * (np.ones((3, 3)) - np.eye(3)), K3, b, c),  # M not diagonal
        (M3, K3 + 1.0 * (np.ones((3, 3)) - np.eye(3)) * (np.arange(9).reshape(3, 3) == 1), b, c),  # not symmetric
        (M3, _laplacian(3, [(0, 1, 100.0), (1, 2, 50.0)], [(1, 7.0)]), b, c),  # a spring to ground
        (M3, K3 * 1e300, b * 1e300, c * 1e300),  # residues that overflow
        WEAK3,  # an unobservable mode: zero to rounding, so the tree's residues are asked (stacked)
    ]
    rng = np.random.default_rng(77)
    out = []
    for q, case in enumerate(special):
        out.append(_chain(rng, 3, t=(1, 2, 3, 4, 11, 13)[q % 6]))  # generic chains between them
        out.append(case)
    return out


def test_issue13_rules_and_refusals_in_the_middle_of_a_stack():
    cases = _issue13_cases()
    built = _compare(cases)
    assert built >= len(cases) // 2, built
    stacked = ModalModel._stacked(*_stack(cases))
    assert stacked[-1] is not None  # WEAK3: with_tree_residues on the stacked model
    assert abs(stacked[-1].residues[1]) <= 4.0 * stacked[-1].residue_errors[1]  # its mode 2 is weak indeed
    assert any(m is not None and m.structural_roots is not None for m in stacked)  # point weights: with_structure
    # the first refusal of the loop is the public entry's, with its words
    M, K, b, c = _stack(cases)
    with pytest.raises(ModelError, match="negative eigenvalue|springs must be|positive definite|NaN"):
        ModalModel.from_matrices_many(M, K, b, c)


def test_four_and_six_mass_rules_in_a_stack():
    # a coupling that decides the rigid bodies (refused), a weak spring (kept), two free groups, then generic chains
    rng = np.random.default_rng(9)
    four = [(np.eye(4), WEAK, np.eye(4)[0], np.eye(4)[0]),
            (np.eye(4), _laplacian(4, [(0, 1, 1.0), (1, 2, 8e-13), (2, 3, 1.0)]), np.eye(4)[0], np.ones(4)),
            (np.eye(4), _laplacian(4, [(0, 1, 1.0), (2, 3, 2.0)]), np.ones(4), np.array([1.0, 0.0, 0.0, 1.0]))]
    cases = [x for q, case in enumerate(four) for x in (_chain(rng, 4, t=2 + q), case)]
    assert _compare(cases) >= 3
    six = [(np.eye(6), _laplacian(6, [(i, i + 1, 1.0 + i) for i in range(5)]), np.eye(6)[0], np.eye(6)[5]),
           (np.diag(np.linspace(1.0, 2.0, 6)), _laplacian(6, [(i, i + 1, 10.0) for i in range(5)]),
            np.ones(6) * 0.1, np.array([0.1, 0.2, -0.3, 0.0, 0.0, 0.0]))]  # 0.1 + 0.2 - 0.3 != 0 in binary
    cases = [x for q, case in enumerate(six) for x in (_chain(rng, 6, t=2 + q), case)]
    assert _compare(cases) >= 2


def test_sizes_the_stack_does_not_take_go_to_the_loop():
    # one mass, and weights of another size: the one-model path answers (its model or its refusal)
    one = [(np.eye(1) * 2.0, np.eye(1) * 3.0, np.ones(1), np.ones(1))] * 2
    M, K, b, c = (np.array([case[q] for case in one]) for q in range(4))
    assert ModalModel._stacked(M, K, b, c) == [None, None]
    assert [_state(m) for m in ModalModel.from_matrices_many(M, K, b, c)] == [_state(ModalModel.from_matrices(*x)) for x in one]
    bad = np.ones((2, 2))
    assert ModalModel._stacked(np.array([np.eye(3)] * 2), np.array([np.eye(3)] * 2), bad, bad) == [None, None]
    with pytest.raises(ModelError, match="matrices must be"):
        ModalModel.from_matrices_many(np.array([np.eye(3)] * 2), np.array([np.eye(3)] * 2), bad, bad)
    assert ModalModel.from_matrices_many(np.zeros((0, 3, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3))) == []


@pytest.mark.parametrize("n", [9, 12])
def test_longer_chains_stacked_are_the_loops(n):
    # beyond 8 modes the loop's bounds and couplings take numpy's paths (not Python floats): near-uniform
    # chains, whose flexible frequencies stay within eigh's spread, so that the stack builds them
    rng = np.random.default_rng(n)
    cases = []
    for t in range(12):
        M = np.diag(rng.uniform(1.0, 1.5, n))
        K = _laplacian(n, [(i, i + 1, float(k)) for i, k in enumerate(rng.uniform(100.0, 150.0, n - 1))])
        b = np.eye(n)[0] if t % 3 == 0 else rng.standard_normal(n)
        c = np.eye(n)[n - 1] if t % 2 == 0 else rng.standard_normal(n)
        cases.append((M, K, b, c))
    assert _compare(cases) >= 8


def test_undecided_many_is_each_models_undecided():
    # undecided_many clears at once the models decided_batched decides with CLEAR_MARGIN (bounds 1 + 1e-9
    # larger than undecided_roots'), and asks undecided_roots itself for the others: the same answers, on
    # generic chains, extreme spreads (which rounding leaves undecided) and issue 13's rules
    from physzeros.algebra import modal as md

    rng = np.random.default_rng(1216)
    models = []
    for n in (2, 3, 4, 6):
        for t in range(150):
            try:
                models.append(ModalModel.from_matrices(*_chain(rng, n, t=t)))
            except ModelError:
                continue
    for case in _issue13_cases():
        try:
            models.append(ModalModel.from_matrices(*case))
        except ModelError:
            continue
    pairs = []
    for m in models:
        try:
            pairs.append((m, m.minimal()))
        except ModelError:
            continue
    want = [m.undecided(minimal=mn) for m, mn in pairs]
    asked = []
    real = md.undecided_roots
    try:  # count which models the stack leaves to undecided_roots
        md.undecided_roots = lambda om, *a: asked.append(om) or real(om, *a)
        got = md.undecided_many([m for m, _ in pairs], [mn for _, mn in pairs])
    finally:
        md.undecided_roots = real
    assert got == want
    assert md.undecided_many([m for m, _ in pairs], [None] * len(pairs)) == want  # each minimal form its own
    by_roots = [w for (m, mn), w in zip(pairs, want) if m._undecided_early(mn) is md._BY_ROOTS]
    assert len(by_roots) >= 300 and sum(w is None for w in by_roots) >= 250  # cleared at once
    assert sum(w is not None for w in by_roots) >= 5, sum(w is not None for w in by_roots)  # and refused by roots
    assert len(asked) < len(by_roots) // 2  # most go without undecided_roots


def _built_with_minimal(cases):
    """Each (M, K, b, c) case as (its modal model, that model's minimal form), built afresh; None where
    either refuses (ModelError)."""
    out = []
    for case in cases:
        try:
            m = ModalModel.from_matrices(*case)
            out.append((m, m.minimal()))
        except ModelError:
            out.append(None)
    return out


def test_S_roots_filled_for_a_chunk_are_each_models():
    # fill_S_roots_many solves a chunk's N(S) in stacks (S_roots_rows with the rounding tests and the
    # matrices' degree and leading coefficient): each memo must be the bits S_roots() computes alone,
    # every refusal the model's own at its first call; on generic chains, extreme spreads (degree drops,
    # origin roots) and issue 13's rules
    from physzeros.algebra.modal import fill_S_roots_many

    rng = np.random.default_rng(1217)
    cases = [_chain(rng, n, t=t) for n in (2, 3, 4, 5) for t in range(150)] + _issue13_cases()

    filled, alone = ([p for p in _built_with_minimal(cases) if p is not None] for _ in range(2))
    got = fill_S_roots_many([m for m, _ in filled], [mn for _, mn in filled])
    assert len(got) >= 300, len(got)
    assert all("_S_roots_memo" in m.__dict__ for m in got)
    degrees = set()

    def answers(m, mn):
        try:
            return [_bits(m.S_roots()), m.undecided(minimal=mn), _state(m)]  # and the memos they leave
        except ModelError as exc:
            return [("refused", str(exc)), _state(m)]

    stacked = {id(m) for m in got}
    for (a, ma), (b, mb) in zip(filled, alone):
        assert answers(a, ma) == answers(b, mb)
        if id(a) in stacked:
            degrees.add((ma._matrix_degree(None, None) is not None, a.S_roots().size))
    # quadratic and linear N(S) of the matrices' degree, and rows whose rounding tests decide it (origin roots)
    assert {(True, 2), (True, 1)} <= degrees and any(not known for known, _ in degrees), degrees


def test_undecided_asks_the_minimal_form_only_where_it_always_did(monkeypatch):
    # undecided() (and undecided_many) answer a model without rounding bounds, or with a structure or an
    # undecided degree, before its minimal form; with bounds the minimal form comes first, and its refusal
    # is theirs
    from physzeros.algebra.modal import undecided_many

    def refused(self, **kw):
        raise ModelError("the minimal form was asked")

    plain = ModalModel([1.0, 2.0], [1.0, -0.5])
    bounded = ModalModel([0.0, 1.0, 1.1, 3.0], [1.0, 0.5, 0.2, 0.3], [1.0] * 4, [1e-16, 1e-8, 1e-8, 1e-16])
    monkeypatch.setattr(ModalModel, "minimal", refused)
    assert plain.undecided() is None and undecided_many([plain], [None]) == [None]
    with pytest.raises(ModelError, match="was asked"):
        bounded.undecided()
    with pytest.raises(ModelError, match="was asked"):
        undecided_many([bounded], [None])
