"""The comparison's lean paths (issue 12) against their twins, bit for bit.

``compare_many`` compares each record with ``_compare_lean`` (Python floats, the
pairings decided by each zero's nearest partner, the zeros' values without Zero
objects); ``compare`` keeps ``_compare``, the code it replaces. Every field of
every Comparison must be equal (floats bit for bit, the same reasons and the
same refusals), on noise-free and noisy records of the shipped models, the
verdict tests' hand-written models and random chains, with error bars from
noise-free to ones that flip types and degrees.
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from physzeros.algebra.modal import ModalModel, classify_roots
from physzeros.errors import PhyszerosError

ROOT = Path(__file__).resolve().parents[1]


def _bits(x) -> bytes:
    x = np.asarray(x)
    return x.dtype.str.encode() + str(x.shape).encode() + x.tobytes()


def _comparison_bits(c):
    """Every field of a Comparison with its floats' bits (a -0.0 differs from 0.0, nan equals nan), or what it raised."""
    if isinstance(c, Exception):
        return (type(c).__name__, str(c))
    return tuple(_bits(v) if isinstance(v, float) else
                 (tuple(_bits(getattr(v, f.name)) for f in dataclasses.fields(v)) if dataclasses.is_dataclass(v) else v)
                 for v in (getattr(c, f.name) for f in dataclasses.fields(c)))


def _twin(truth, ident, paper, tol, minimal):
    from physzeros.validate.comparison import compare

    try:
        return _comparison_bits(compare(truth, ident, paper=paper, tolerances=tol, minimal=minimal))
    except PhyszerosError as exc:
        return (type(exc).__name__, str(exc))


@pytest.fixture(scope="module")
def records():
    """(analysis, identification) of every shipped model, the verdict models, 24 random chains, and noisy records."""
    from physzeros.physics.mjcf import load_model, load_model_string
    from physzeros.validate.experiment import validate_many, validate_mjmodel

    sys.path.insert(0, str(ROOT / "tests"))
    import _verdict_models as vm
    from test_validate import random_chain

    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mj = [(p.name, load_model(p)) for p in sorted((ROOT / "models").glob("*.xml"))]
        mj += [(name, load_model_string(xml)) for name, xml in vm.MODELS.items()]
        quick = {p.name for p in (ROOT / "models").glob("*.xml")} | {"origin", "tiny", "string", "free7", "weak"}
        for name, m in mj:
            if name.startswith("damped"):  # their own comparison (physzeros.validate.damped)
                continue
            for noise in (None, 60.0) if name in quick else (None,):  # noisy records: the quick ones (seconds)
                try:
                    v = validate_mjmodel(m, name=name, noise_snr_db=noise)
                except PhyszerosError:
                    continue
                if v.analysis.damped is None:
                    out.append((v.analysis, v.identification))
        chains = [random_chain(np.random.default_rng(100 + s)) for s in range(24)]
        for v in validate_many(chains, names=[f"chain{s}" for s in range(24)], periods=2.0):
            out.append((v.analysis, v.identification))
    return out


def _scaled(ident, scale, unbounded: bool):
    i = dataclasses.replace(ident, omega_std=ident.omega_std * scale, residue_std=ident.residue_std * scale)
    if unbounded and i.residue_std.size:
        sa = i.residue_std.copy()
        sa[-1] = np.inf
        i = dataclasses.replace(i, residue_std=sa)
    return i


def test_compare_many_lean_equals_compare_bit_for_bit(records):
    from physzeros.validate.comparison import Tolerances, compare_many

    assert len(records) > 70
    truths = [a.modal for a, _ in records]
    papers = [a.paper for a, _ in records]
    minimals = [a.minimal for a, _ in records]
    kinds = set()
    for scale in (1.0, 1e3, 1e6, 1e9, 1e11, 1e12):
        for unbounded in ((False, True) if scale in (1.0, 1e11) else (False,)):
            idents = [_scaled(i, scale, unbounded) for _, i in records]
            # the last two are handed to the twin whole (limits of 0 / 0, nan): once per kind of error bar
            guards = (Tolerances(omega=0.0, residue=0.0, zeros=0.0), Tolerances(sigmas=0.0)) if scale in (1.0, 1e11) else ()
            for tol in (Tolerances(), Tolerances(sigmas=1.0)) + guards:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # the twin's own, of inf * 0 (sigmas = 0)
                    many = compare_many(truths, idents, papers=papers, tolerances=tol, minimals=minimals)
                    twins = [_twin(t, i, p, tol, m) for t, i, p, m in zip(truths, idents, papers, minimals)]
                for c, want in zip(many, twins):
                    assert _comparison_bits(c) == want
                    if not isinstance(c, Exception):
                        kinds |= {("agree", c.agree), ("near", c.near_boundary), ("undecided", bool(c.undecided))}
                    else:
                        kinds.add(("raised", True))
    # every outcome is reached: agreements and failures, near a boundary or not, undecided zeros, refusals
    assert {("agree", True), ("agree", False), ("near", True), ("near", False), ("undecided", True),
            ("raised", True)} <= kinds, kinds


def test_the_lean_path_decides_the_noise_free_chains_itself(records, monkeypatch):
    """On noise-free chains the lean pairings decide (the twin is not what gives the bits there)."""
    import physzeros.validate.comparison as cmp

    handed: list = []
    for name in ("_zero_errors", "_mode_errors"):
        real = getattr(cmp, name)

        def counting(*a, _real=real, _name=name, **k):
            handed.append(_name)
            return _real(*a, **k)

        monkeypatch.setattr(cmp, name, counting)
    chains = [(a, i) for a, i in records if a.model_name.startswith("chain")]
    cmp.compare_many([a.modal for a, _ in chains], [i for _, i in chains], papers=[a.paper for a, _ in chains],
                     minimals=[a.minimal for a, _ in chains])
    assert len(chains) == 24 and len(handed) <= 2, handed


def test_nearest_match_is_the_assignment_wherever_it_decides():
    from physzeros.validate.comparison import _nearest_match

    rng = np.random.default_rng(5)
    decided = undecided = 0
    for _ in range(3000):
        n = int(rng.integers(1, 6))
        d = rng.normal(size=n) + 1j * rng.normal(size=n) * (rng.uniform() < 0.7)
        kind = rng.uniform()
        if kind < 0.5:  # a small move of d, shuffled: the nearest pairing decides
            a = rng.permutation(d + 10.0 ** rng.uniform(-14, -1) * rng.normal(size=n))
        elif kind < 0.75:  # another set: near ties and crossings
            a = rng.normal(size=n) + 1j * rng.normal(size=n)
        else:  # exact ties: repeated values on either side (a zero pair at the origin)
            d[: n // 2 + 1] = d[0]
            a = d + 1e-9 * rng.normal(size=n)
        perm = _nearest_match(a.tolist(), d.tolist())
        if perm is None:
            undecided += 1
            continue
        decided += 1
        ia, ib = linear_sum_assignment(np.abs(a[:, None] - d[None, :]))
        assert ia.tolist() == list(range(n)) and ib.tolist() == perm
    assert _nearest_match([0.0, np.inf], [0.0, 1.0]) is None  # not finite: the assignment decides (or refuses)
    assert decided > 1500 and undecided > 300, (decided, undecided)


def test_zero_values_equal_classify_roots():
    from physzeros.validate.comparison import _zero_values

    rng = np.random.default_rng(9)
    for _ in range(500):
        S = []
        for _ in range(int(rng.integers(0, 4))):
            k = rng.uniform()
            if k < 0.2:
                S.append(0j)
            elif k < 0.6:
                S.append(complex(rng.normal() * 10.0 ** rng.uniform(-8, 8), 0.0))
            else:
                x = complex(rng.normal(), abs(rng.normal())) * 10.0 ** rng.uniform(-8, 8)
                S += [x, x.conjugate()]
        roots = np.array(S, dtype=complex)
        want = [z.s for z in classify_roots(roots)]
        got = _zero_values(roots)
        assert _bits(np.array(got, dtype=complex)) == _bits(np.array(want, dtype=complex))


def test_s_roots_memo_equals_computing_them_afresh():
    from test_pipeline_speed import _models

    for m in _models():
        try:
            fresh = m._S_roots() if m.structural_roots is None else m.structural_roots
        except PhyszerosError as exc:
            with pytest.raises(type(exc)):
                m.S_roots()
            continue
        first = m.S_roots()
        assert _bits(first) == _bits(fresh)
        first[...] = 7.0  # a caller's copy: the memo is untouched
        assert _bits(m.S_roots()) == _bits(fresh)
        assert _bits(m.S_roots(degree_rtol=1e-6)) == _bits(m._S_roots(1e-6))  # other tolerances: not memoised
    m = ModalModel(np.array([0.0, 10.0, 20.0]), np.array([1.0, -0.4, 0.2]))
    m.S_roots()
    import pickle

    assert "_S_roots_memo" in m.__dict__ and "_S_roots_memo" not in pickle.loads(pickle.dumps(m)).__dict__


def test_y_fit_is_computed_on_first_read_with_the_identified_responses_bits(records):
    """``Validation.y_fit`` is ``identification.response(response.u)`` (bit for bit), computed when read (an
    agreement's validation does not pay for it, nor pickles it), or kept from the verdict that needed it."""
    import pickle

    from physzeros.validate.comparison import Tolerances
    from physzeros.validate.experiment import validate_many

    from test_validate import random_chain

    chains = [random_chain(np.random.default_rng(300 + s)) for s in range(4)]
    for tol in (Tolerances(), Tolerances(omega=1e-16, residue=1e-16, zeros=1e-16)):  # agree, then not
        for v in validate_many(chains, names=[f"k{s}" for s in range(4)], periods=2.0, tolerances=tol):
            assert ("y_fit" in v.__dict__) == (v.verdict != "agree"), v.verdict  # kept where the verdict read it
            back = pickle.loads(pickle.dumps(v))
            assert _bits(back.y_fit) == _bits(v.y_fit) == _bits(v.identification.response(v.response.u))
            assert "y_fit" in v.__dict__


def test_paper_view_with_its_special_values_once_equals_special_values_and_predicted_structure():
    """paper_view computes the special values of alpha_v once for its view and its predicted structure: the
    twin is the two public functions, each computing them (every field, bit for bit, on random paper systems)."""
    from physzeros.algebra.paper import _view, paper_view, paper_views, predicted_structure, special_values

    rng = np.random.default_rng(21)
    models = []
    for _ in range(3000):
        w = np.sort(rng.uniform(0.5, 30.0, 2))
        al = rng.normal(size=3)
        if rng.uniform() < 0.2:  # on and near the special values: kappa = -eta^2, -1, alpha_v at break-away
            eta = w[0] / w[1]
            al[1] = -eta * eta * al[2] if rng.uniform() < 0.5 else -al[2]
        models.append(ModalModel(np.concatenate([[0.0], w]), al))
    views = paper_views(models)
    for m, batched in zip(models, views):
        v = paper_view(m)
        aR, au, av = (float(x) for x in m.residues)
        k, e = (au / aR) / (av / aR), float(m.omegas[1]) / float(m.omegas[2])
        twin = _view(aR, au / aR, av / aR, float(m.omegas[1]), float(m.omegas[2]), k, e, *special_values(k, e),
                     predicted_structure(k, e, av / aR))
        assert repr(v) == repr(twin) == repr(batched)


def test_nearest_match_leaves_distances_that_are_not_finite_to_the_assignment():
    from physzeros.validate.comparison import _nearest_match

    nan = float("nan")
    for a, d in (([0.0, np.inf], [0.0, 1.0]), ([1.0, nan], [1.0, 5.0]), ([nan, 1.0], [1.0, 5.0]),
                 ([complex(1.0, nan), 2j], [1j, 2j]), ([1e308, -1e308], [-1e308, 1e308])):
        assert _nearest_match(a, d) is None


def test_trusted_construction_equals_the_checked_one():
    """ModalModel._trusted (from_matrices' and minimal()'s constructor) against ModalModel(...): every field
    the same bits, or the same refusal; inputs it does not take (unsorted, negative, not finite, not float64
    arrays, structural fields) go through the checked constructor itself."""
    from test_pipeline_speed import _same

    rng = np.random.default_rng(31)
    cases = []
    for _ in range(400):
        n = int(rng.integers(1, 6))
        om = np.sort(rng.uniform(0, 30, n))
        if rng.uniform() < 0.3:
            om[0] = 0.0
        al = rng.normal(size=n)
        sc = np.abs(rng.normal(size=n)) if rng.uniform() < 0.7 else None
        er = 1e-16 * np.abs(rng.normal(size=n)) if sc is not None else None
        extra = {}
        if rng.uniform() < 0.5:
            extra = {"relative_degree": int(rng.integers(0, n + 1)), "leading_markov": float(rng.normal()),
                     "degree_undecided": None, "rigid_residue_zero": bool(rng.uniform() < 0.5)}
        cases.append((om, al, sc, er, extra))
    bad = np.array([3.0, 1.0, 2.0])
    cases += [(bad, np.ones(3), None, None, {}),  # unsorted: sorted by the checked constructor
              (np.array([-1.0, 1.0]), np.ones(2), None, None, {}),  # negative
              (np.array([0.0, np.nan]), np.ones(2), None, None, {}), (np.array([0.0, 1.0]), np.array([1.0, np.inf]),
                                                                      None, None, {}),
              (np.array([0, 1]), np.ones(2), None, None, {}),  # integers: converted
              (np.array([0.0, 1.0]), np.ones(2), np.array([1.0, -1.0]), None, {}),  # a negative scale
              (np.array([0.0, 1.0]), np.ones(2), None, None, {"leading_markov": np.inf}),
              (np.array([0.0, 1.0]), np.ones(2), None, None, {"relative_degree": 5}),
              (np.array([0.0, 1.0]), np.ones(2), None, None, {"structural_roots": np.array([-4.0 + 0j])}),
              (np.array([1.0, 1.0]), np.array([2.0, -1.0]), None, None, {}),  # equal frequencies: identity order
              (np.array([-0.0, 0.0]), np.array([1.0, -0.0]), None, None, {})]
    for om, al, sc, er, extra in cases:
        try:
            want = ModalModel(om, al, sc, er, **extra)
        except PhyszerosError as exc:
            with pytest.raises(type(exc), match=None) as got:
                ModalModel._trusted(om, al, sc, er, **extra)
            assert str(got.value) == str(exc)
            continue
        got = ModalModel._trusted(om, al, sc, er, **extra)
        assert _same(got, want) and got.rigid_residue_zero == want.rigid_residue_zero
        for f in ("omegas", "residues", "residue_scales", "residue_errors"):
            x, y = getattr(got, f), getattr(want, f)
            assert x is None or (_bits(x) == _bits(y) and not x.flags.writeable and x is not om)


def test_compare_many_with_identified_models_that_are_not_their_own_minimal_form(records):
    """Identified models whose minimal form drops a mode (a negligible residue) or merges two (frequencies
    within OMEGA_RTOL of the largest) interleaved with minimal ones: the batch's row test leaves their own
    N(S) to them (their minimal form is not asked first), and every record still gets its own roots (the
    twin's)."""
    from physzeros.validate.comparison import Tolerances, compare_many

    mixed = []
    for k, (a, i) in enumerate(records):
        if k % 3 and i.model.n_modes:
            m = i.model
            top = float(m.omegas.max())
            w = 2.0 * top + 1.0 if k % 3 == 1 else top * (1.0 + 1e-13)  # a negligible residue, or a merge
            extra = ModalModel(np.append(m.omegas, w), np.append(m.residues, 1e-14 * float(np.abs(m.residues).max())
                                                                 if k % 3 == 1 else 0.5 * float(m.residues[-1])))
            i = dataclasses.replace(i, model=extra, omega_std=np.append(i.omega_std, 0.0),
                                    residue_std=np.append(i.residue_std, 0.0))
            assert ModalModel(extra.omegas, extra.residues).minimal().n_modes < extra.n_modes  # its memo unset
        mixed.append((a, i))
    tol = Tolerances()
    truths, idents = [a.modal for a, _ in mixed], [i for _, i in mixed]
    papers, minimals = [a.paper for a, _ in mixed], [a.minimal for a, _ in mixed]
    many = compare_many(truths, idents, papers=papers, tolerances=tol, minimals=minimals)
    for t, i, p, m, c in zip(truths, idents, papers, minimals, many):
        assert _comparison_bits(c) == _twin(t, i, p, tol, m)


def _error_bar_cases(seed: int, decades: float, rtol, count: int = 300) -> list:
    """``count`` random modal models of 2-4 modes (one rigid) with error bars ``(m, sigma_omega,
    sigma_residue, degree_rtol)``: the bars 10**uniform(decades, 0) of the values (times 0.1-1 each), from
    noise-free to ones that flip zero types; ``rtol(rng)`` draws each case's degree tolerance."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(count):
        n = int(rng.integers(2, 5))
        om = np.concatenate([[0.0], np.sort(rng.uniform(1, 30, n - 1))])
        m = ModalModel(om, rng.normal(size=n))
        k = 10.0 ** rng.uniform(decades, 0)
        sw = np.concatenate([[0.0], k * om[1:] * rng.uniform(0.1, 1, n - 1)])
        sa = k * np.abs(m.residues) * rng.uniform(0.1, 1, n)
        cases.append((m, sw, sa, rtol(rng)))
    return cases


def test_zero_stds_batched_equal_the_twin_wherever_they_decide():
    """_zero_stds (a chunk's zeros' standard errors at once) against _zero_std with models built for every
    move (_model_roots), on random models with error bars from noise-free to ones that flip types."""
    from physzeros.validate.comparison import (_batched_roots, _model_roots, _std_moves, _zero_std, _zero_stds,
                                               _zero_values)

    cases = _error_bar_cases(78, -12, lambda rng: 1e-9)
    rows, spans = [], []
    for m, sw, sa, rtol in cases:
        mv, _ = _std_moves(m, sw, sa)
        spans.append((len(rows), len(mv)))
        rows += [(o, a, rtol) for o, a in mv] + [(m.omegas, m.residues, rtol)]
    solved = _batched_roots(rows)
    got = _zero_stds([solved[at + k] for at, k in spans], [solved[at:at + k] for at, k in spans])
    decided = 0
    for (m, sw, sa, rtol), z in zip(cases, got):
        if z is None:
            continue
        decided += 1
        want = _zero_std(m, sw, sa, rtol, roots=_model_roots)
        assert _bits(np.array(z)) == _bits(want)
        assert len(z) == len(_zero_values(m.S_roots(degree_rtol=rtol)))
    assert decided > 200, decided


def test_the_batch_gives_the_noise_free_chains_zero_errors_itself(records, monkeypatch):
    import physzeros.validate.comparison as cmp

    calls: list = []
    real = cmp._zero_std_lean
    monkeypatch.setattr(cmp, "_zero_std_lean", lambda *a, **k: calls.append(1) or real(*a, **k))
    chains = [(a, i) for a, i in records if a.model_name.startswith("chain")]
    cmp.compare_many([a.modal for a, _ in chains], [i for _, i in chains], papers=[a.paper for a, _ in chains],
                     minimals=[a.minimal for a, _ in chains])
    assert len(calls) <= 2, len(calls)


def _moves_and_roots_solved(cases):
    """Each case's structure moves (sigma 6) and its own model as rows of one ``_batched_roots`` call: (the
    solved roots, each case's (first row, number of moves)); its own roots at ``first + moves``."""
    from physzeros.validate.comparison import _batched_roots, _structure_moves

    rows, spans = [], []
    for m, sw, sa, rtol in cases:
        mv = _structure_moves(m, sw, sa, 6.0)
        spans.append((len(rows), len(mv)))
        rows += [(o, a, rtol) for o, a in mv] + [(m.omegas, m.residues, rtol)]
    return _batched_roots(rows), spans


def test_structures_moved_batched_equal_the_per_move_check():
    """_structures_moved (a chunk's structure checks at once, from the batch's roots) against
    _structure_uncertain with a model per move (_model_roots), on models whose error bars flip types or not."""
    from physzeros.algebra.modal import structure_of_roots
    from physzeros.validate.comparison import _model_roots, _structure_uncertain, _structures_moved

    cases = _error_bar_cases(79, -9, lambda rng: 1e-9 if rng.uniform() < 0.5 else 1e-6)
    solved, spans = _moves_and_roots_solved(cases)
    got = _structures_moved([solved[at + k] for at, k in spans], [solved[at:at + k] for at, k in spans])
    seen = set()
    for (m, sw, sa, rtol), flip in zip(cases, got):
        if flip is None:
            continue
        want = _structure_uncertain(m, sw, sa, rtol, 6.0, roots=_model_roots,
                                    ref=structure_of_roots(m.S_roots(degree_rtol=rtol)))
        assert flip == want
        seen.add(flip)
    assert seen == {True, False} and sum(f is not None for f in got) > 150  # 4 modes: cubic N(S), left


def test_pair_delta_in_python_floats_equals_numpys():
    from physzeros.algebra.modal import _pair_delta, _pair_delta_of

    rng = np.random.default_rng(41)
    for _ in range(5000):
        n = int(rng.integers(2, 12))
        om = np.sort(rng.uniform(0, 30, n) * 10.0 ** rng.uniform(-150, 150)) if rng.uniform() < 0.1 else \
            np.sort(rng.uniform(0, 30, n))
        if rng.uniform() < 0.3:
            om[0] = 0.0
        if rng.uniform() < 0.2:
            om[-1] = om[-2]  # equal frequencies: a term skipped
        al = rng.normal(size=n) * 10.0 ** rng.uniform(-20, 20, n)
        i = int(rng.integers(n))
        others = [j for j in range(n) if j != i and rng.uniform() < 0.8]
        a_i = float(al[i]) * rng.uniform(0.5, 2.0)
        with np.errstate(all="ignore"):
            want = _pair_delta(om, al, i, others, a_i)
        assert _bits(np.float64(_pair_delta_of(om.tolist(), al.tolist(), i, others, a_i))) == _bits(np.float64(want))


def test_rounding_bounds_of_one_model_in_python_floats_equal_the_arrays():
    """root_rounding_bounds of one model sums its two perturbations in Python floats (_rounding_bounds_of); the
    twin is the array path (_carried), which rows of many models still take: the same bits, zero and
    coincident roots included."""
    from physzeros.algebra.modal import (ROUNDING_MULTIPLE, _carried, _modes_perturbation, _roots_array,
                                         _solver_perturbation, root_rounding_bounds, S_roots_of)

    def twin(om, al, er, S):
        lam = np.asarray(om, dtype=float) ** 2
        S = _roots_array(S)
        with np.errstate(all="ignore"):
            modes, solver = _carried(lam, al, S, [_modes_perturbation(lam, er), _solver_perturbation(lam, al)])
        return ROUNDING_MULTIPLE * (modes + solver)

    rng = np.random.default_rng(43)
    rows = []
    kinds: set = set()
    for _ in range(2000):
        n = int(rng.integers(1, 9))
        om = np.sort(rng.uniform(0, 30, n)) * 10.0 ** rng.uniform(-3, 3)
        if rng.uniform() < 0.3:
            om[0] = 0.0
        al = rng.normal(size=n) * 10.0 ** rng.uniform(-6, 6, n)
        er = 1e-16 * np.abs(al) * rng.uniform(0.1, 10, n)
        try:
            S = S_roots_of(om, al, residue_errors=er)
        except PhyszerosError:
            continue
        S = S.copy()
        k = rng.uniform()
        if k < 0.1 and S.size:
            S[0] = 0.0  # a root at the origin
        elif k < 0.2 and S.size:
            S[0] = -(om[-1] * om[-1])  # a root on a pole (lambda = omega * omega, as the arrays square): distance 0
        elif k < 0.25:
            S = np.append(S, 1e300 + 0j)  # distances that overflow
        got = root_rounding_bounds(om, al, er, S)
        assert _bits(got) == _bits(twin(om, al, er, S))
        kinds |= {"inf" if x == np.inf else "zero" if x == 0 else "finite" for x in got.tolist()}
        if np.all(S.imag == 0):  # real roots given as floats: judged in real arithmetic, both ways
            assert _bits(root_rounding_bounds(om, al, er, S.real.copy())) == _bits(twin(om, al, er, S.real.copy()))
        if n == 3 and S.size == 2:
            rows.append((om, al, er, S))
    assert kinds == {"inf", "zero", "finite"}
    om, al, er, S = (np.array([r[k] for r in rows]) for k in range(4))  # rows of many: the array path itself
    assert len(om) > 50 and _bits(root_rounding_bounds(om, al, er, S)) == _bits(twin(om, al, er, S))


def test_compare_many_of_a_truth_without_a_flexible_mode_equals_compare(records):
    # the lean path's scales are Python floats, whose division by zero raises where numpy's gives inf: a truth
    # with only its rigid-body mode (omega_max = 0) must give compare's inf error, not a ZeroDivisionError
    from physzeros.validate.comparison import Tolerances, compare_many

    _, ident = records[0]
    one = dataclasses.replace(ident, model=ModalModel([1e-3], [1.0]), omega_std=np.array([1e-6]),
                              residue_std=np.array([1e-6]))
    truth = ModalModel([0.0], [1.0])
    tol = Tolerances()
    with np.errstate(divide="ignore", invalid="ignore"):  # numpy gives inf (x / 0) and nan here: the answer
        got = compare_many([truth], [one], papers=[None], tolerances=tol)
        assert _comparison_bits(got[0]) == _twin(truth, one, None, tol, None)
    assert got[0].errors.omega == np.inf
