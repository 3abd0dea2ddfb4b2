"""The validation pipeline's reuse outside the identifier (issue 12): each fast path against its twin.

- ``ModalModel.minimal()`` is computed once per model (a memo on the frozen
  model, whose arrays are read-only); its twin ``ModalModel._minimal`` computes
  it afresh. They must agree bit for bit, raise the same refusals, and the memo
  must not travel in a pickle.
"""

from __future__ import annotations

import dataclasses
import gc
import pickle
from pathlib import Path

import numpy as np
import pytest

from physzeros.algebra import modal
from physzeros.algebra.modal import ModalModel
from physzeros.errors import ModelError, PhyszerosError
from physzeros.physics.analysis import analyze_mjmodel
from physzeros.physics.mjcf import load_model

MODELS = Path(__file__).resolve().parents[1] / "models"


def _same(a: ModalModel, b: ModalModel) -> bool:
    """Every field equal, arrays of one dtype bit for bit (None where None)."""
    for f in ("omegas", "residues", "residue_scales", "residue_errors", "structural_roots", "structural_keep"):
        x, y = getattr(a, f), getattr(b, f)
        if (x is None) != (y is None) or (x is not None and (x.dtype != y.dtype or not np.array_equal(x, y))):
            return False
    return (a.relative_degree, a.leading_markov, a.degree_undecided) == (b.relative_degree, b.leading_markov,
                                                                         b.degree_undecided)


def _models() -> list[ModalModel]:
    rng = np.random.default_rng(1212)
    out = [ModalModel(rng.uniform(0, 30, n), rng.normal(size=n)) for n in (1, 2, 3, 4, 5) for _ in range(20)]
    out += [ModalModel(np.array([0.0, 10.0, 10.0]), np.array([1.0, 0.5, 0.5])),  # equal frequencies merge
            ModalModel(np.array([0.0, 10.0, 20.0]), np.array([1.0, 1e-14, 0.5]))]  # a negligible residue
    for p in sorted(MODELS.glob("*.xml")):  # models with rounding scales, bounds, structure and degree
        try:
            out.append(analyze_mjmodel(load_model(p), name=p.name).modal)
        except PhyszerosError:
            continue
    return out


def test_the_minimal_memo_equals_computing_it_afresh_and_is_computed_once():
    models = _models()
    assert len(models) > 110
    merged = 0
    reused = 0
    for m in models:
        fresh = m._minimal(reuse=False)  # the twin: always a new model
        assert _same(m._minimal(), fresh)
        got = m.minimal()
        assert _same(got, fresh)
        reused += got is m
        assert m.minimal() is got  # the memo, not a second computation
        assert _same(got.minimal(), got._minimal(reuse=False))
        merged += got.n_modes < m.n_modes
        # other tolerances are not memoised: computed afresh each call, as before, and the memo keeps the default's
        assert _same(m.minimal(residue_rtol=1e-3), m._minimal(1e-3, reuse=False))
        # (a model that is its own minimal form does not hold itself: a cycle only the cyclic collector frees)
        assert m.__dict__["_minimal_memo"] is (modal._ITSELF if got is m else got)
        assert not any(x is m for x in gc.get_referents(m.__dict__))
    assert merged >= 2 and reused >= 50  # both branches: reduced to a new model, and already minimal


def test_the_memo_stays_out_of_pickles_and_copies():
    m = ModalModel(np.array([0.0, 10.0, 20.0]), np.array([1.0, -0.4, 0.2]))
    m.minimal()
    assert "_minimal_memo" in m.__dict__
    back = pickle.loads(pickle.dumps(m))
    assert "_minimal_memo" not in back.__dict__
    assert _same(back, m) and _same(back.minimal(), m.minimal())


def test_an_undecided_cancellation_is_refused_every_time():
    # rounding of a residue (1e-8, as close modes make it) beyond 1e-10 of its scale and the residue within
    # it of zero (tests/test_extreme_ratios.py's case): minimal() refuses, and keeps refusing (nothing
    # memoised), with the twin's message
    m = ModalModel([0.0, 1.0, 1.1, 3.0], [1.0, 0.5, 1e-13, 0.3], [1.0, 1.0, 1.0, 1.0], [1e-16, 1e-8, 1e-8, 1e-16])
    with pytest.raises(ModelError, match="cannot decide whether the mode at 1.1 rad/s cancels") as fresh:
        m._minimal()
    for _ in range(2):
        with pytest.raises(ModelError) as memo:
            m.minimal()
        assert str(memo.value) == str(fresh.value)
    assert "_minimal_memo" not in m.__dict__


# --------------------------------------------------------------------------- the comparison's moves, batched
def _bits(x: np.ndarray) -> bytes:
    """The exact bits (a -0.0 differs from 0.0), with the dtype and shape."""
    x = np.asarray(x)
    return x.dtype.str.encode() + str(x.shape).encode() + x.tobytes()


def _move_cases(seed: int):
    """(omegas, residues) rows of one size: generic, degree drops, zeros at the origin, complex roots,
    unsorted, not minimal (equal frequencies, a negligible residue), not finite, negative frequencies."""
    rng = np.random.default_rng(seed)
    out = {}
    for n in (1, 2, 3, 4, 5):
        rows = [(np.sort(rng.uniform(0, 30, n)) if k % 3 else rng.uniform(0, 30, n), rng.normal(size=n))
                for k in range(60)]
        out[n] = rows
    base = np.array([0.0, 10.0, 20.0])
    out[3] += [
        (base, np.array([1.0, -3.0, 2.0])),  # the leading coefficient cancels: a drop of degree
        (base, np.array([1.0, -3.0, 2.0 + 1e-12])),  # within the degree tolerance of it
        (np.array([1.0, 10.0, 20.0]), np.array([0.0 + 1e-3, 1.0, 1.0])),
        (base, np.array([1.0, -0.5, 0.3])),  # complex pair (alternating signs)
        (np.array([0.0, 10.0, 10.0]), np.array([1.0, 0.5, 0.5])),  # equal frequencies: another path
        (base, np.array([1.0, 1e-14, 0.5])),  # a negligible residue: another path
        (np.array([0.0, 10.0, np.inf]), np.array([1.0, 0.5, 0.5])),  # not finite: refused as before
        (np.array([-1.0, 10.0, 20.0]), np.array([1.0, 0.5, 0.5])),  # a negative frequency: refused
        (np.array([0.0, 1e-160, 1e160]), np.array([1e200, 1e200, 1.0])),  # coefficients overflow: refused
    ]
    # a zero constant term to rounding: alpha_R = 0 up to 1e-12 of the rest (an ORIGIN pair)
    out[3] += [(np.array([1e-7, 10.0, 20.0]), np.array([1.0, -1.0, 2.0]))]
    return out


def _outcome(fn):
    try:
        return ("ok", _bits(fn()))
    except Exception as exc:  # the refusal must be the same, with the same message
        return (type(exc).__name__, str(exc))


@pytest.mark.parametrize("rtol", [1e-9, 1e-6, None])
def test_batched_roots_of_moved_models_equal_each_row_bit_for_bit(rtol):
    from physzeros.algebra.modal import S_roots_of, S_roots_rows
    from physzeros.validate.comparison import _batched_roots, _model_roots, _roots_of

    batched = 0
    for seed in (0, 1):
        for n, rows in _move_cases(seed).items():
            solved = _batched_roots([(om, al, rtol) for om, al in rows])
            for (om, al), S in zip(rows, solved):
                want = _outcome(lambda: _model_roots(om, al, rtol))
                assert _outcome(lambda: _roots_of(om, al, rtol)) == want
                if S is not None:  # else the caller solves it with _roots_of, as above
                    assert ("ok", _bits(S)) == want, (om, al)
            # the batch itself, on the rows that are minimal and sorted
            ok = [(om, al) for om, al in rows if np.all(np.isfinite(om)) and np.all(np.diff(om) > 0) and om[0] >= 0
                  and np.all(np.abs(al) > 1e-10 * np.max(np.abs(al)))]
            if not ok:
                continue
            got = S_roots_rows(np.array([r[0] for r in ok]), np.array([r[1] for r in ok]), degree_rtol=rtol)
            for (om, al), S in zip(ok, got):
                if S is None:  # another path: more modes than the coefficients' path takes, degree 3, overflow
                    continue
                batched += 1
                assert _bits(S) == _outcome(lambda: S_roots_of(om, al, degree_rtol=rtol))[1]
    assert batched > 250  # most rows went the batched way


def test_zero_std_and_structure_check_batched_equal_their_per_move_twins():
    from physzeros.validate.comparison import _model_roots, _roots_of, _structure_uncertain, _zero_std

    rng = np.random.default_rng(77)
    checked = uncertain = inf = 0
    for _ in range(150):
        n = int(rng.integers(2, 5))
        om = np.concatenate([[0.0], np.sort(rng.uniform(1, 30, n - 1))])
        m = ModalModel(om, rng.normal(size=n))
        for k in (1e-9, 1e-3, 1e-1, 1.0):  # error bars from noise-free to ones that flip a type or the degree
            sw = np.concatenate([[0.0], k * om[1:] * rng.uniform(0.1, 1, n - 1)])
            sa = k * np.abs(m.residues) * rng.uniform(0.1, 1, n)
            if rng.uniform() < 0.1:
                sa[int(rng.integers(n))] = np.inf  # an unbounded parameter
            for rtol in (1e-9, 1e-6):
                want = _outcome(lambda: _zero_std(m, sw, sa, rtol, roots=_model_roots))
                assert _outcome(lambda: _zero_std(m, sw, sa, rtol)) == want
                assert _outcome(lambda: _zero_std(m, sw, sa, rtol, roots=_roots_of)) == want
                u = _outcome(lambda: _structure_uncertain(m, sw, sa, rtol, 6.0, roots=_model_roots))
                assert _outcome(lambda: _structure_uncertain(m, sw, sa, rtol, 6.0)) == u
                checked += 1
                uncertain += u == ("ok", _bits(np.True_))
                inf += want[0] == "ok" and not np.all(np.isfinite(_zero_std(m, sw, sa, rtol, roots=_model_roots)))
    # both answers of each check are exercised: a structure that flips and one that holds, bounded and
    # unbounded standard errors
    assert checked == 1200 and 50 < uncertain < 1150 and 50 < inf < 1150, (uncertain, inf)


def _outcome_of(fn):
    """A comparison, or (type, message) of what it raised: errors compare by what they say."""
    try:
        c = fn()
    except PhyszerosError as exc:
        return (type(exc).__name__, str(exc))
    return (type(c).__name__, str(c)) if isinstance(c, Exception) else c


def test_compare_many_equals_compare_one_by_one():
    from physzeros.validate.comparison import Tolerances, compare, compare_many
    from physzeros.validate.experiment import validate_many

    from test_validate import random_chain

    models = [random_chain(np.random.default_rng(s)) for s in range(12)]
    vs = validate_many(models, names=[f"c{s}" for s in range(12)], periods=2.0, batch=False)
    truths = [v.analysis.modal for v in vs]
    idents = [v.identification for v in vs]
    papers = [v.analysis.paper for v in vs]
    # noise-free error bars, then ones wide enough to flip types and degrees, then an unbounded one
    for scale in (1.0, 1e11, 1e12):
        scaled = [dataclasses.replace(i, omega_std=i.omega_std * scale, residue_std=i.residue_std * scale)
                  for i in idents]
        if scale == 1e12:
            scaled[3] = dataclasses.replace(scaled[3], residue_std=np.full(scaled[3].residue_std.shape, np.inf))
        for tol in (Tolerances(), Tolerances(sigmas=1.0)):
            many = compare_many(truths, scaled, papers=papers, tolerances=tol)
            one = [_outcome_of(lambda: compare(t, i, paper=p, tolerances=tol)) for t, i, p in zip(truths, scaled, papers)]
            assert [_outcome_of(lambda: c) for c in many] == one
    # the unbounded standard error is refused, by both, at that record only (the structure's moves reach inf)
    assert isinstance(many[3], PhyszerosError) and not any(isinstance(c, Exception) for k, c in enumerate(many) if k != 3)
    wide = compare_many(truths, [dataclasses.replace(i, omega_std=i.omega_std * 1e11, residue_std=i.residue_std * 1e11)
                                 for i in idents], papers=papers)
    # the moves decide something: some structures within the bars of a change, some not; zero limits widened
    assert 0 < sum(c.near_boundary for c in wide) < len(wide)
    assert any(c.thresholds.zeros > Tolerances().zeros for c in wide)


# --------------------------------------------------------------------------- paper views, batched
def test_paper_views_equal_paper_view_one_by_one():
    from physzeros.algebra.chain_modes import chain_modes
    from physzeros.algebra.paper import paper_view, paper_views

    from test_sweep_extreme import _extreme_chains

    chains = _extreme_chains(1215, 300)
    m = np.array([c[0] for c in chains])
    k = np.array([c[1] for c in chains])
    b = np.array([c[2] for c in chains])
    c = np.array([c[3] for c in chains])
    om, al, sc, er = chain_modes(m, k[:, 0], k[:, 1], k[:, 2], b, c, rounding=True)
    rng = np.random.default_rng(3)
    models = [ModalModel(om[i], al[i], sc[i], er[i]) for i in range(len(chains))]
    models += [ModalModel(om[i], al[i]) for i in range(len(chains))]  # without rounding bounds, as the truths
    models += [ModalModel(np.array([0.0, w, 1.0]), rng.normal(size=3)) for w in rng.uniform(0.05, 0.95, 200)]
    kinds = {}
    for minimals in (None, "given"):
        mins = None if minimals is None else [_outcome_of(lambda: mm.minimal()) for mm in models]
        mins = None if mins is None else [x if isinstance(x, ModalModel) else None for x in mins]
        got = paper_views(models, minimals=mins)
        for j, (model, v) in enumerate(zip(models, got)):
            want = _outcome_of(lambda: paper_view(model, minimal=None if mins is None else mins[j]))
            assert _outcome_of(lambda: v) == want, j
            kinds[want[0] if isinstance(want, tuple) else "view"] = 1 + kinds.get(
                want[0] if isinstance(want, tuple) else "view", 0)
    # both outcomes are exercised: views, and refusals (not the paper's system)
    assert kinds.get("view", 0) > 400 and kinds.get("NotPaperSystemError", 0) > 50, kinds


def test_paper_columns_slow_rows_batched_equal_one_by_one():
    from physzeros.algebra.chain_modes import chain_modes
    from physzeros.studies.analytic import paper_columns

    from test_sweep_extreme import _extreme_chains

    chains = _extreme_chains(77, 400)
    m, k = np.array([c[0] for c in chains]), np.array([c[1] for c in chains])
    b, c = np.array([c[2] for c in chains]), np.array([c[3] for c in chains])
    om, al, sc, er = chain_modes(m, k[:, 0], k[:, 1], k[:, 2], b, c, rounding=True)
    chain = {"masses": m, "k12": k[:, 0], "k23": k[:, 1], "k13": k[:, 2], "b": b, "c": c}
    fast = paper_columns(om, al, residue_scales=sc, residue_errors=er, chains=chain)
    slow = paper_columns(om, al, residue_scales=sc, residue_errors=er, chains=chain, batch=False)
    assert fast.keys() == slow.keys()
    for key in fast:
        a, s = fast[key], slow[key]
        if isinstance(a, np.ndarray):
            assert a.dtype == s.dtype and a.tobytes() == s.tobytes(), key
        else:
            assert a.equals(s), key  # the pyarrow columns (structure, reasons, dictionaries)
    reasons = fast["paper_reason"].to_pylist()
    assert sum(r is not None for r in reasons) > 20 and np.asarray(fast["paper"]).sum() > 100  # both kinds of row


# --------------------------------------------------------------------------- a pool kept across validate_many calls
def _validations_equal(a, b) -> bool:
    return all(x.errors == y.errors and x.verdict == y.verdict and x.reasons == y.reasons
               and np.array_equal(x.identified.omegas, y.identified.omegas)
               and np.array_equal(x.identified.residues, y.identified.residues)
               and np.array_equal(x.response.y, y.response.y) for x, y in zip(a, b)) and len(a) == len(b)


def test_a_kept_pool_gives_the_serial_results_with_the_same_workers():
    from physzeros.errors import InputError
    from physzeros.validate import ValidationPool, validate_many

    from test_validate import random_chain

    models = [random_chain(np.random.default_rng(s)) for s in range(8)]
    names = [f"c{s}" for s in range(8)]
    serial = validate_many(models, names=names, periods=2.0)
    with ValidationPool(workers=2) as pool:
        first = validate_many(models[:5], names=names[:5], periods=2.0, pool=pool)
        pids = pool.pids
        second = validate_many(models, names=names, periods=2.0, pool=pool)
        assert pool.pids == pids and len(pids) == 1  # not forked again (this process is the 2nd worker)
    assert pool.pids == ()  # the block's end closed it
    assert _validations_equal(first, serial[:5]) and _validations_equal(second, serial)
    # a worker killed between calls breaks that pool: the next call forks new workers and gives the same results
    import os
    import signal
    import time

    with ValidationPool(workers=2) as pool:
        validate_many(models[:2], names=names[:2], periods=2.0, pool=pool)
        before = pool.pids
        os.kill(before[0], signal.SIGKILL)
        deadline = time.monotonic() + 10
        while not getattr(pool._pool, "_broken", False) and time.monotonic() < deadline:
            time.sleep(0.02)
        again = validate_many(models, names=names, periods=2.0, pool=pool)
        assert pool.pids and not set(pool.pids) & set(before)
    assert _validations_equal(again, serial)
    with pytest.raises(InputError, match="not a ValidationPool"):
        validate_many(models, names=names, pool=2)
    with pytest.raises(InputError, match="workers = -1"):
        ValidationPool(workers=-1)


def test_a_killed_parent_leaves_no_pool_workers(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from test_hardening import _running, assert_workers_exited

    script = tmp_path / "hold.py"
    script.write_text(
        "import sys, time\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "import numpy as np\n"
        "from test_validate import random_chain\n"
        "from physzeros.validate import ValidationPool, validate_many\n"
        "pool = ValidationPool(workers=3)\n"
        "models = [random_chain(np.random.default_rng(s)) for s in range(2)]\n"
        "validate_many(models, names=['a', 'b'], periods=2.0, pool=pool)\n"
        "print(' '.join(str(p) for p in pool.pids), flush=True)\n"
        "time.sleep(60)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).parents[1] / "src"),
                                                        os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    line = proc.stdout.readline()
    assert line.strip(), proc.communicate()
    workers = [int(p) for p in line.split()]
    assert len(workers) == 2 and all(_running(w) for w in workers)  # alive between calls, held by the pool
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert_workers_exited(workers, "pool workers")


def test_the_reduction_memo_equals_computing_it_afresh():
    for m in _models():
        try:
            fresh = m._reduced(1e-10, 1e-10)
        except ModelError:
            continue
        got = m._reduce(1e-10, 1e-10)
        assert m._reduce(1e-10, 1e-10) is got
        assert got[0] == fresh[0]
        for a, b in zip(got[1:], fresh[1:]):
            assert (a is None and b is None) or (a.dtype == b.dtype and np.array_equal(a, b))
        assert np.array_equal(m.cancelled_omegas(), np.sort(m.omegas[[i for k, g in enumerate(fresh[0])
                                                                      if k not in set(fresh[5].tolist()) for i in g]]))
    back = pickle.loads(pickle.dumps(m))
    assert "_reduce_memo" not in back.__dict__ and "_reduce_memo" in m.__dict__


def test_special_values_and_closed_form_of_one_row_equal_a_column_of_rows():
    """paper_view takes one row's special values and structure, paper_views a column's: the same bits.

    A numpy scalar's ``x ** 2`` is libm's pow, an array's is x * x; they differ by an ulp on
    about 1 row in 500 (the bench's chain m2 = 5.52, k12 = 250 gave re-join 3.001409695663662
    against ...6616), so the formulas take products. On these 20,000 random rows the old form's
    re-join alone differed on 17.
    """
    from physzeros.algebra.paper import classify_closed_form, special_values, special_values_array

    rng = np.random.default_rng(12)
    n = 20_000
    kappa = -(10.0 ** rng.uniform(-3, 3, n)) * np.where(rng.random(n) < 0.8, 1.0, -1.0)
    eta = rng.uniform(0.01, 0.99, n)
    alpha_v = rng.normal(size=n) * 10.0 ** rng.uniform(-2, 2, n)
    col = special_values_array(kappa, eta)
    codes = classify_closed_form(kappa, eta, alpha_v)
    for i in range(n):
        one = special_values(float(kappa[i]), float(eta[i]))
        want = tuple(None if np.isnan(v[i]) else float(v[i]) for v in col)
        assert one == want, (i, one, want)
        assert int(classify_closed_form(float(kappa[i]), float(eta[i]), float(alpha_v[i]))) == int(codes[i]), i


def test_validate_many_of_models_of_different_layouts_is_the_loop():
    # one MuJoCo batch runs models of one data layout: a list mixing layouts (the shipped models interleaved with
    # random chains) is simulated in one batch per layout and length group, with the loop's bits and verdicts
    import warnings

    from physzeros.validate import validate_many, validate_mjmodel
    from test_validate import random_chain

    root = Path(__file__).resolve().parents[1] / "models"
    paths = ["collocated.xml", "case_b_top_cnmp_quartet.xml", "damped_collocated_spring_damper.xml",
             "reaction_alphaR0.xml"]
    models, names = [], []
    for k, p in enumerate(paths):
        models += [load_model(root / p), random_chain(np.random.default_rng(40 + k))]
        names += [p, f"chain{k}"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loop = [validate_mjmodel(m, name=n) for m, n in zip(models, names)]
        got = validate_many(models, names=names)
    assert [v.verdict for v in got] == [v.verdict for v in loop]
    undamped = [i for i, v in enumerate(loop) if v.analysis.damped is None]
    assert _validations_equal([got[i] for i in undamped], [loop[i] for i in undamped])
    assert all(np.array_equal(a.response.y, b.response.y) for a, b in zip(got, loop))
