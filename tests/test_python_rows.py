"""Issue 12's second Python pass outside the identifier and MuJoCo, each fast path against its twin.

- ``linearize_many`` stores each model's rows of its read-only stacks as they are
  (``Linearization._trusted``); the twin (``TRUSTED_ROWS = False``) copies each through
  the constructor. Every field must be the same bits, every array read-only, and a
  row that is not of a frozen stack must still be copied.
- ``analyze_many``'s loops record every model's warnings in one log
  (``analysis._each_recorded``); the twin gives each call a log of its own. The
  answers, the exceptions and each call's warnings (category, text, order) must be
  the same.
"""

from __future__ import annotations

import dataclasses
import pickle
import warnings

import numpy as np
import pytest

from physzeros.errors import LinearizationWarning, ModelError
from physzeros.physics import analysis as an
from physzeros.physics import linearize as lz
from physzeros.physics.mjcf import load_model_string
from test_linearize_scratch import _chains, _same, _xmls


def _fields(lin) -> dict:
    return {f.name: getattr(lin, f.name) for f in dataclasses.fields(lin)}


@pytest.fixture(scope="module")
def models():
    return [load_model_string(xml) for xml in _xmls() + _chains(30, 20261217)]


def test_trusted_rows_are_the_constructors_copies(models, monkeypatch):
    now = lz.linearize_many(models)
    monkeypatch.setattr(lz, "TRUSTED_ROWS", False)
    twin = lz.linearize_many(models)
    answered = 0
    for i, (a, b) in enumerate(zip(now, twin)):
        if isinstance(b, Exception):
            assert type(a) is type(b) and str(a) == str(b), f"model {i}: another refusal"
            continue
        answered += 1
        assert _same(_fields(a), _fields(b)), f"model {i} differs from the constructor's copy"
        for name in lz._ARRAYS:
            assert not getattr(a, name).flags.writeable, f"model {i}: {name} is writeable"
        assert pickle.dumps(a, protocol=5) == pickle.dumps(b, protocol=5)  # a worker sends it back alike
    assert answered >= 40  # the shipped models, samples and chains: the fast path is taken, not only refused


def test_a_row_that_is_not_of_a_frozen_stack_is_copied():
    rng = np.random.default_rng(5)
    stack = rng.normal(size=(4, 3, 3))
    rows = dict(M=stack[0], K=stack[1], b=stack[2, 0], c=stack[2, 1], qpos0=stack[2, 2], C=stack[3])
    kw = dict(actuator="a", sensor="s", linear=True, note=None)
    lin = lz.Linearization._trusted(**rows, **kw)  # a writeable stack: the constructor's copies
    assert all(getattr(lin, k).base is None and not getattr(lin, k).flags.writeable for k in rows)
    assert _same(_fields(lin), _fields(lz.Linearization(**rows, **kw)))
    stack[0, 0, 0] = 99.0  # the copy does not see it
    assert lin.M[0, 0] != 99.0
    stack.flags.writeable = False  # (rows sliced before keep their own writeable flag: still copied)
    assert lz.Linearization._trusted(**rows, **kw).M.base is None
    rows = dict(M=stack[0], K=stack[1], b=stack[2, 0], c=stack[2, 1], qpos0=stack[2, 2], C=stack[3])
    frozen = lz.Linearization._trusted(**rows, **kw)  # now stored as they are, the same values and defaults
    assert frozen.M.base is stack and _same(_fields(frozen), _fields(lz.Linearization(**rows, **kw)))
    assert frozen.dofs == () and frozen.stiffness_asymmetry == 0.0
    ints = dict(rows, qpos0=np.zeros(3, dtype=int))  # another dtype: the constructor converts it
    assert lz.Linearization._trusted(**ints, **kw).qpos0.dtype == np.float64


def _calls():
    """Calls that return, warn (twice, of two kinds), raise after a warning, and quiet a warning in a context of
    their own."""
    def fn(k):
        if k % 4 == 1:
            warnings.warn(f"call {k}", LinearizationWarning)
            warnings.warn(f"call {k} again", UserWarning)
        if k % 4 == 2:
            warnings.warn(f"call {k} before raising", LinearizationWarning)
            raise ModelError(f"call {k} refused")
        if k % 4 == 3:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LinearizationWarning)
                warnings.warn("quiet", LinearizationWarning)
            warnings.warn(f"call {k} after its context", LinearizationWarning)
        return k * k
    return fn, [(k,) for k in range(12)]


def test_one_log_records_each_calls_warnings_as_a_log_each():
    fn, argses = _calls()
    got, twin = an._each_recorded(fn, argses), an._each_recorded_apart(fn, argses)
    assert len(got) == len(twin) == 12
    for (g, wg), (t, wt) in zip(got, twin):
        if isinstance(t, Exception):
            assert type(g) is type(t) and str(g) == str(t)
        else:
            assert g == t
        assert [(w.category, str(w.message)) for w in wg] == [(w.category, str(w.message)) for w in wt]
    assert sum(len(w) for _, w in got) == 3 * 2 + 3 + 3  # the warnings are there: the test could fail


def test_analyze_many_warns_as_its_twin(models, monkeypatch):
    def one(m):
        try:
            an.analyze_mjmodel(m, name="m")
        except Exception:  # noqa: BLE001 - a model analyze refuses (several actuators, ...): left out
            return False
        return True
    ok = [m for m in models if one(m)]
    assert len(ok) >= 40

    def run():
        with warnings.catch_warnings(record=True) as ws:
            warnings.simplefilter("always")
            out = an.analyze_many(ok, names=[f"m{i}" for i in range(len(ok))], keep_undecided=True)
        return [a.to_dict() for a in out], [(w.category, str(w.message)) for w in ws]
    now = run()  # (these warn nothing: the warnings' bookkeeping is test_one_log_records_each_calls_warnings_as_a_log_each's)
    monkeypatch.setattr(an, "_each_recorded", an._each_recorded_apart)
    assert run() == now


def test_structures_moved_in_one_list_equals_by_degree():
    """_structures_moved (every root array of the chunk in one list) against its twin grouped record by record,
    on random models whose error bars flip types or not, with records left (own roots or a move not solved)."""
    from physzeros.validate.comparison import _structures_moved, _structures_moved_by_degree
    from test_compare_lean import _error_bar_cases, _moves_and_roots_solved

    cases = _error_bar_cases(83, -9, lambda rng: 1e-9 if rng.uniform() < 0.5 else 1e-6)
    solved, spans = _moves_and_roots_solved(cases)
    roots = [solved[at + k] for at, k in spans]
    moves = [solved[at:at + k] for at, k in spans]
    rng = np.random.default_rng(3)
    for r in rng.choice(len(cases), 20, replace=False).tolist():  # left: no own roots, or a move not solved
        if r % 2:
            roots[r] = None
        elif moves[r]:
            moves[r] = moves[r][:-1] + [None]
    roots[0], moves[0] = np.zeros(0, dtype=complex), []  # a root-free N(S), no move
    got, twin = _structures_moved(roots, moves), _structures_moved_by_degree(roots, moves)
    assert got == twin
    assert {True, False, None} <= set(got) and got[0] is False
    assert len({len(R) for R in roots if R is not None}) >= 2  # several degrees in one chunk


def _records(seed: int, count: int = 400) -> list:
    """Identification-like records (model, omega_std, residue_std, degree_rtol) of 1-4 modes: error bars from
    noise-free to ones that flip zero types, some zero, infinite or nan; rigid modes; models with a field beyond
    omegas and residues (not plain); standard errors of another shape (left to the twin)."""
    from types import SimpleNamespace

    from physzeros.algebra.modal import ModalModel

    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        n = int(rng.integers(1, 5))
        om = np.sort(rng.uniform(1, 30, n))
        if rng.uniform() < 0.4:
            om[0] = 0.0
        al = rng.normal(size=n)
        extra = {"residue_errors": np.abs(al) * 1e-12} if rng.uniform() < 0.15 else {}
        m = ModalModel(om, al, **extra)
        scale = 10.0 ** rng.uniform(-12, 0)
        sw = scale * om * rng.uniform(0.1, 1, n)
        sa = scale * np.abs(al) * rng.uniform(0.1, 1, n)
        for sd in (sw, sa):
            u = rng.uniform(size=n)
            sd[u < 0.1] = 0.0
            sd[(u > 0.95)] = np.inf
            sd[(u > 0.9) & (u <= 0.95)] = np.nan
        if k % 97 == 5:
            sw = sw[:-1]  # another shape: the twin's
        out.append(SimpleNamespace(model=m, omega_std=sw, residue_std=sa,
                                   degree_rtol=[None, 1e-9, 1e-6][k % 3]))
    return out


def _same_roots(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("sigmas", [6.0, 3, 1e300])
def test_moves_stacked_equal_the_listed_moves(sigmas):
    from physzeros.validate.comparison import _moves_solved, _moves_solved_listed

    records = _records(int(sigmas) % 1000 + 7)
    got, twin = _moves_solved(records, sigmas), _moves_solved_listed(records, sigmas)
    assert got[3] == twin[3] and True in got[3] and False in got[3]  # some standard errors not finite
    for part in range(2):
        for r, (a, b) in enumerate(zip(got[part], twin[part])):
            assert len(a) == len(b) and all(_same_roots(x, y) for x, y in zip(a, b)), (part, r)
    assert all(_same_roots(a, b) for a, b in zip(got[2], twin[2]))
    solved = sum(x is not None for moves in got[0] + got[1] for x in moves)
    assert solved > 1000 and sum(x is None for x in got[2]) > 30  # solved moves; models left (not plain, ...)


def test_constraint_free_many_equals_each_models_test(models):
    """_constraint_free_many (the fields read stacked) against _constraint_free of each model, on every sample
    model and on copies of each edited so that one condition changes: a joint or tendon limit, friction loss, the
    contact flag, the geoms' contact bits; mixed sizes in one call go model by model."""
    import copy

    import mujoco

    from physzeros.physics import simulate as sm

    flips = 0
    for m in models:
        edits = [copy.copy(m) for _ in range(7)]
        if m.njnt:
            edits[0].jnt_limited[0] = 1
        if m.ntendon:
            edits[1].tendon_limited[0] = 1
            edits[2].tendon_frictionloss[0] = 0.5
        edits[3].dof_frictionloss[0] = np.nan  # not zero: any() counts it
        edits[4].opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        if m.ngeom:
            edits[5].geom_contype[:] = 0
            edits[6].geom_contype[:], edits[6].geom_conaffinity[:] = 1, 1
        group = [m] + edits
        want = [sm._constraint_free(x) for x in group]
        assert sm._constraint_free_many(group) == want
        flips += len(set(want)) > 1
    assert flips >= 20  # the edits change the answer: the test could fail
    mixed = models[:12]  # several layouts: each model's own test
    assert sm._constraint_free_many(mixed) == [sm._constraint_free(x) for x in mixed]


def test_design_many_asks_the_shared_structure_once_as_each_would(monkeypatch):
    """design_many asks once whether a layout's models share their structure (SHARED_ONCE) and hands the answer to
    linear_by_construction_many and _geometries: the same designs as each asking; and each of those two, given
    the answer, returns what it returns asking itself (a group that shares, and one whose structure differs)."""
    import physzeros.validate.experiment as ex
    from physzeros.physics import simulate as sm
    from test_design_many import EDITS, _analysed, _edited, _same_design, _same_geometry, _sensor

    base = [load_model_string(x) for x in _chains(6, 97)]
    edited = [_edited(base[i % 6], e) for i, e in enumerate(EDITS.values())]
    group = base + edited
    other = _edited(base[0], lambda m: m.body_parentid.__setitem__(3, 1))  # another tree, the same sizes
    for g, shares in ((group, True), (group + [other], False)):
        assert sm._shared(g, sm._GEOMETRY_STRUCTURE) is shares
        sensors = [_sensor(m) for m in g]
        for a, b in zip(sm._geometries(g, sensors, shared=shares), sm._geometries(g, sensors)):
            assert _same_geometry(a, b)
        assert sm.linear_by_construction_many(g, shared=shares).tolist() == sm.linear_by_construction_many(g).tolist()
    pairs = _analysed(group)
    args = ([m for m, _ in pairs], [a for _, a in pairs], [float(m.opt.timestep) for m, _ in pairs])
    now = ex.design_many(*args, input_kind="pulse", periods=2.0)
    monkeypatch.setattr(ex, "SHARED_ONCE", False)
    twin = ex.design_many(*args, input_kind="pulse", periods=2.0)
    assert len(now) >= 10 and all(_same_design(a, b) for a, b in zip(now, twin))


def test_spans_at_once_are_each_inputs_own_extremes():
    """_spans (one reduceat over all inputs) against each row's own min() and max(), as floats with their sign:
    rows of one length and ragged ones, of one sample, and rows whose extreme is a zero of either sign."""
    from physzeros.physics import simulate as sm

    rng = np.random.default_rng(11)

    def twin(rows):
        return [(float(r.min()), float(r.max())) for r in rows]

    def key(spans):  # the bits, so that -0.0 and 0.0 differ
        return [(np.float64(a).tobytes(), np.float64(b).tobytes()) for a, b in spans]

    ragged = [rng.normal(size=int(rng.integers(1, 90))) for _ in range(300)]
    for r in ragged[::7]:
        r[r < 0] = -0.0  # the minimum a zero, of both signs in one row
        r[0] = 0.0
    for r in ragged[3::11]:
        r[:] = np.abs(r)
        r[rng.integers(r.size)] = -0.0  # the minimum a zero
    signs = {np.signbit(a) for r, (a, _) in zip(ragged, twin(ragged)) if a == 0.0}
    assert signs == {True, False}  # both zeros are minima somewhere: the case the fallback covers
    for rows in (ragged, rng.normal(size=(40, 81)), [np.array([2.5])], [np.array([-0.0, 0.0]), np.array([0.0, -0.0])]):
        assert key(sm._spans(rows)) == key(twin(list(rows)))
    assert sm._spans([]) == []


def test_pairs_of_root_in_python_floats_are_numpys_square_roots():
    """_pairs_of_root takes real roots' square roots with math.sqrt: the bits of numpy's (the code it replaces),
    on roots across the range, zeros of both signs, the smallest subnormals, infinities and nan."""
    from physzeros.algebra.modal import _pairs_of_root

    def numpy_pairs(S):
        x = S.real
        if x <= 0.0:
            w = np.sqrt(-x)
            return [complex(0.0, -w), complex(0.0, w)]
        r = np.sqrt(x)
        return [complex(-r, 0.0), complex(r, 0.0)]

    def bits(zs):
        return [np.array([z.real, z.imag]).tobytes() for z in zs]

    rng = np.random.default_rng(13)
    xs = rng.normal(size=3000) * 10.0 ** rng.uniform(-300, 300, 3000)
    xs = np.concatenate([xs, [-0.0, 5e-324, -5e-324, np.inf, -np.inf, np.nan, 2.0, -2.0, 1e-320]])
    for x in xs.tolist():
        S = complex(x, 0.0)
        if S == 0.0:
            continue
        assert bits([z.s for z in _pairs_of_root(S)]) == bits(numpy_pairs(S)), x


def test_modal_rows_as_they_are_equal_the_copies_and_pickle_alike(models, monkeypatch):
    """from_matrices_many stores each model's rows of its read-only stacks as they are (ROWS_AS_IS): every field
    the bits of the twin's copies, read-only, and each model pickles to the same bytes."""
    from physzeros.algebra import modal as md

    lins = [x for x in lz.linearize_many(models) if not isinstance(x, Exception) and x.n_dofs == 3]
    args = ([x.M for x in lins], [x.K for x in lins], [x.b for x in lins], [x.c for x in lins])
    now = md.ModalModel.from_matrices_many(*args)
    monkeypatch.setattr(md, "ROWS_AS_IS", False)
    twin = md.ModalModel.from_matrices_many(*args)
    stored = 0
    for a, b in zip(now, twin):
        if isinstance(b, Exception):
            assert type(a) is type(b) and str(a) == str(b)
            continue
        for f in dataclasses.fields(b):
            x, y = getattr(a, f.name), getattr(b, f.name)
            if isinstance(y, np.ndarray):
                assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True) and not x.flags.writeable
                stored += x.base is not None and y.base is None
            else:
                assert x == y or (x != x and y != y)
        assert pickle.dumps(a, protocol=5) == pickle.dumps(b, protocol=5)
    assert stored >= 100  # rows stored as they are, not copied: the fast path is taken


def test_paper_coefficients_of_floats_are_the_ones_times_product():
    """paper_coefficients of Python floats gives c as the numpy scalar ``product * np.ones_like(a)`` gave (the
    code it replaces), of the same bits; arrays as before."""
    from physzeros.algebra.paper import paper_coefficients

    rng = np.random.default_rng(17)
    for kappa, eta, av, ov in (rng.normal(size=4) * 10.0 ** rng.uniform(-60, 60, 4) for _ in range(2000)):
        kappa, eta, av, ov = float(kappa), float(eta), float(av), float(ov)
        a, b, c = paper_coefficients(kappa, eta, av, ov)
        want = eta**2 * ov**4 * np.ones_like(a)
        assert type(c) is type(want) and np.float64(c).tobytes() == np.float64(want).tobytes()
    k = rng.normal(size=5)
    a, b, c = paper_coefficients(k, k, k, 2.0)
    assert c.shape == (5,) and np.array_equal(c, k**2 * 2.0**4 * np.ones(5))


@pytest.mark.parametrize("tol", [(1e-6, 1e-5, 6.0), (1e-12, 1e-12, 1.0), (1e-2, 1e-1, 3.0)])
def test_mode_errors_at_once_equal_each_records(tol):
    """_mode_errors_many (a chunk's modes' errors stacked) against _mode_errors_lean record by record: errors,
    limits and reasons the same floats and words; on 1-4 modes, rigid modes, identified frequencies near two true
    ones (a tie the margin leaves), models of another size, standard errors zero, large or not finite."""
    from types import SimpleNamespace

    from physzeros.algebra.modal import ModalModel
    from physzeros.validate.comparison import Tolerances, _mode_errors_lean, _mode_errors_many

    t = Tolerances(omega=tol[0], residue=tol[1], sigmas=tol[2])
    rng = np.random.default_rng(int(tol[2] * 7))
    trues, ids = [], []
    for k in range(600):
        n = int(rng.integers(1, 5))
        om = np.sort(rng.uniform(1, 30, n))
        if rng.uniform() < 0.3:
            om[0] = 0.0
        al = rng.normal(size=n)
        true = ModalModel(om, al)
        size = 10.0 ** rng.uniform(-12, -1)
        gw = om * (1 + size * rng.normal(size=n))
        if n > 1 and k % 13 == 0:
            gw[1] = 0.5 * (om[0] + om[1])  # halfway: no nearest partner decided
        ga = al * (1 + size * rng.normal(size=n))
        m = n + 1 if k % 29 == 0 else n
        got = ModalModel(np.sort(np.abs(gw)) if m == n else np.sort(np.append(np.abs(gw), 40.0)),
                         ga if m == n else np.append(ga, 0.3))
        sw = size * rng.uniform(0.1, 3, m) * np.concatenate([got.omegas[:n], got.omegas[n:]])
        sa = size * rng.uniform(0.1, 3, m) * np.abs(got.residues)
        if k % 17 == 0:
            sw[0] = np.inf if k % 2 else np.nan
        if k % 11 == 0:
            sa[-1] = 0.0
        trues.append(true)
        ids.append(SimpleNamespace(model=got, omega_std=sw, residue_std=sa, degree_rtol=None))
    trues[5] = None  # no minimal form given: left
    got = _mode_errors_many(trues, ids, t)
    decided = 0
    for true, ident, g in zip(trues, ids, got):
        if g is None:
            continue
        decided += 1
        reasons: list = []
        want = _mode_errors_lean(true, ident, t, reasons)
        assert g[:4] == want and all(type(x) is float for x in g[:4]) and g[4] == reasons
    assert decided > 450 and any(g is not None and g[4] for g in got) and any(g is not None and not g[4] for g in got)
    assert got[5] is None and sum(g is None for g in got) > 30
