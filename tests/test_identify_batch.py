"""The batched identifier (physzeros.identify.batch.identify_many) against its twin, a loop of identify.

The batch stacks the small matrices of the records' subspace starts into
single LAPACK calls (numpy's stacked linalg runs the same routine on each
matrix), so every field must be the same bits as the loop's. The records here
are made with the exact integrator maps (no MuJoCo) from seeded random chains,
not the benchmark's, and mix records that take the batched start with records
that must fall back to the single-record way (persistent inputs, noise, given
orders, other integrators, refused records).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from physzeros.algebra.modal import ModalModel
from physzeros.errors import IdentificationError, InputError
from physzeros.identify import batch, discrete, fit, identify, subspace
from physzeros.identify.batch import identify_many


def _chain_record(rng, *, integrator="RK4", kind="pulse", x=None, periods=2.0, noise=0.0, offset=0.0):
    """A rigid-body mode and two flexible ones with random residues, dt from omega_max dt = x."""
    w = np.sort(rng.uniform(2.0, 40.0, 2))
    omegas = np.concatenate([[0.0], w])
    residues = rng.normal(size=3)
    x = rng.uniform(0.05, 0.3) if x is None else x
    dt = x / w[-1]
    n = int(np.ceil(periods * 2 * np.pi / w[0] / dt))
    if kind == "pulse":
        u = np.zeros(n)
        u[: rng.integers(1, 4)] = rng.uniform(0.5, 2.0)
    else:
        u = rng.standard_normal(n)
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
    if noise:
        y = y + noise * np.std(y) * rng.standard_normal(n)
    return (u, y + offset, dt, integrator)


def _same(a, b) -> bool:
    """Every field equal, arrays bit for bit (NaN equal to NaN)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, Exception):
        return str(a) == str(b)
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, ModalModel):
        return _same(a.omegas, b.omegas) and _same(a.residues, b.residues)
    if dataclasses.is_dataclass(a):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return (a == b) or (np.isnan(a) and np.isnan(b))
    return a == b


def _loop(records, **opts):
    """The twin: identify one record at a time; a refusal stands in its record's place; the warnings per record."""
    out, caught = [], []
    for u, y, dt, integrator in records:
        with warnings.catch_warnings(record=True) as ws:
            warnings.simplefilter("always")
            try:
                out.append(identify(u, y, dt, integrator=integrator, **opts))
            except IdentificationError as exc:
                out.append(exc)
        caught.append([(w.category, str(w.message)) for w in ws])
    return out, caught


def _batched(records, **opts):
    caught: list = []
    out = identify_many(records, errors="return", caught=caught, **opts)
    return out, [[(w.category, str(w.message)) for w in ws] for ws in caught]


@pytest.fixture(scope="module")
def mixture():
    rng = np.random.default_rng(20261215)
    recs = [_chain_record(rng) for _ in range(40)]  # the common path: RK4 pulses of varied lengths
    recs += [_chain_record(rng, x=0.3) for _ in range(8)]  # the fewest-steps setting
    recs += [_chain_record(rng, integrator=k) for k in ("zoh", "Euler", "implicitfast")]  # other maps
    recs += [_chain_record(rng, kind="random") for _ in range(3)]  # persistent input: small subspace first
    recs += [_chain_record(rng, noise=1e-3) for _ in range(3)]  # noise: no rank gap, the search from one mode
    recs += [_chain_record(rng, offset=0.1)]  # a sensor offset: one more linear parameter
    u, y, dt, ig = _chain_record(rng)
    recs += [(u[:20], y[:20], dt, ig)]  # too short for its modes: refused
    recs += [(u, np.zeros_like(y), dt, ig)]  # nothing observable: refused before any stage
    order = rng.permutation(len(recs))
    return [recs[i] for i in order]


def test_identify_many_is_the_loop_bit_for_bit(mixture):
    ref, ref_w = _loop(mixture, max_modes=6)
    got, got_w = _batched(mixture, max_modes=6)
    bad = [i for i, (a, b) in enumerate(zip(ref, got)) if not _same(a, b)]
    assert not bad, f"records {bad} differ from the loop"
    assert got_w == ref_w  # the same warnings, record by record
    assert sum(isinstance(r, IdentificationError) for r in got) == 2
    assert any(ws for ws in got_w)  # the noisy and offset records warn: the comparison is not vacuous


def test_identify_many_takes_the_batched_start_where_it_can(mixture):
    # the twin test above means something only if most records ran the stacked start: count them
    recs = []
    for u, y, dt, ig in mixture:
        u, y = np.asarray(u, float), np.asarray(y, float)
        if u.size < 30 or not np.any(y):
            continue
        recs.append(fit._scale(u, y, dt, ig, None))
    firsts = batch._first_starts(recs, None, None, 6)
    persistent = [subspace.tail_plan(r.us, n_rows=16)[0] == "MOESP" for r in recs]
    assert all(f is None for f, p in zip(firsts, persistent) if p)  # persistent inputs fall back
    filled = sum(1 for f in firsts if f is not None and f.flex)
    assert filled >= 48, filled  # the 48 clean RK4 pulses at least (noisy ones may or may not)
    # the flexible starts from the stacked poles and angles: what the record's own subspace gives
    for rec, f in zip(recs, firsts):
        for q, w in (f.flex.items() if f is not None else ()):
            alone = subspace.Subspace.from_svd(f.sub.N, f.sub.path, f.sub.m, f.sub.r, f.sub.U, f.sub.sv, ls=f.sub.ls)
            want = fit._flexible_start(rec, alone, q)
            assert w.tobytes() == want.tobytes() and w.dtype == want.dtype
    # and the columns at their starts, from the stacked modal forms: what the fit would compute, bit for bit
    prefilled = 0
    for rec, f in zip(recs, firsts):
        for (rigid, key), (Phi, dPhi) in (f.first.items() if f is not None else ()):
            w = np.frombuffer(key)
            P0, dP0 = rec.columns(w, rigid)
            assert Phi.tobytes() == P0.tobytes() and dPhi.tobytes() == dP0.tobytes()
            assert Phi.flags["F_CONTIGUOUS"] == P0.flags["F_CONTIGUOUS"]
            prefilled += 1
    assert prefilled >= 48, prefilled
    # the stacked poles: what the record's own subspace gives at that rank, angles and magnitudes
    for f in firsts:
        if f is None:
            continue
        for q, (theta, mag) in f.sub._poles.items():
            alone = subspace.Subspace.from_svd(f.sub.N, f.sub.path, f.sub.m, f.sub.r, f.sub.U, f.sub.sv, ls=f.sub.ls)
            t1, m1 = alone.poles(q)
            assert t1.tobytes() == theta.tobytes() and m1.tobytes() == mag.tobytes()


def test_identify_many_options_and_errors(mixture):
    clean = [r for r in mixture if r[1].size > 30 and np.any(r[1]) and r[3] == "RK4"][:6]
    for opts in (dict(n_modes=3), dict(rigid_body=False), dict(noise_floor=1e-12), dict()):
        ref, _ = _loop(clean, **opts)
        got, _ = _batched(clean, **opts)
        assert all(_same(a, b) for a, b in zip(ref, got)), opts
    # errors="raise": the first refused record raises, as the loop does
    short = clean[0][0][:20], clean[0][1][:20], clean[0][2], "RK4"
    with pytest.raises(IdentificationError, match="too short"):
        identify_many([clean[1], short, clean[2]])
    # the first refusal in record order, whichever stage refuses: a refusal in the fit (record 1)
    # before one of the checks on the data (record 2, all zero), and the other way round
    zero = clean[0][0], np.zeros_like(clean[0][1]), clean[0][2], "RK4"
    with pytest.raises(IdentificationError, match="too short"):
        identify_many([clean[1], short, zero])
    with pytest.raises(IdentificationError, match="zero throughout"):
        identify_many([clean[1], zero, short])
    with pytest.raises(InputError, match="tuple"):
        identify_many([clean[0][:3]])
    with pytest.raises(InputError, match="errors"):
        identify_many(clean, errors="ignore")
    assert identify_many([]) == []


def test_identify_many_issues_warnings_as_the_loop():
    # without caught=, the warnings go out as the loop's do: under the "default" filter a repeated
    # warning (two equal records with an offset) is shown once
    rec = _chain_record(np.random.default_rng(3), offset=0.2)
    for run in (lambda: [identify(*rec[:3], integrator=rec[3]) for _ in range(2)], lambda: identify_many([rec, rec])):
        with warnings.catch_warnings(record=True) as ws:
            warnings.simplefilter("default")
            run()
        assert len(ws) == 1 and "not 0" in str(ws[0].message), [str(w.message) for w in ws]


def test_newton_many_is_the_single_newton(monkeypatch):
    # random angle sets of varied sizes, some records' iterates ending in 2-cycles (about a third of
    # single angles do): each record must stop where it would alone, whatever the others do
    rng = np.random.default_rng(7)
    x_hi = discrete._X_MAX_RK4
    cap = discrete._angle_rk4(np.array([x_hi]))[0]
    ths = [np.minimum(rng.uniform(1e-4, 1.5, rng.integers(1, 5)), cap) for _ in range(300)]
    ths += [np.minimum(np.array([t]), cap) for t in rng.uniform(1e-6, 2.0, 100)]
    ref = [discrete._newton_rk4(t, x_hi) for t in ths]
    assert all(np.array_equal(a, b) for a, b in zip(batch._newton_rk4_many(ths, x_hi), ref))
    # the sets exercise the 2-cycles: with one more iteration allowed, a record in a 2-cycle ends on
    # the other float of its cycle; the batch follows that parity too
    monkeypatch.setattr(discrete, "_NEWTON_RK4", discrete._NEWTON_RK4 + 1)
    odd = [discrete._newton_rk4(t, x_hi) for t in ths]
    n_cycles = sum(not np.array_equal(a, b) for a, b in zip(ref, odd))
    assert n_cycles >= 20, n_cycles
    assert all(np.array_equal(a, b) for a, b in zip(batch._newton_rk4_many(ths, x_hi), odd))


# ------------------------------------------------------- where the batch is used (MuJoCo records)
def test_validate_many_batch_is_the_loop():
    # validate_many identifies each chunk's records in one batch; batch=False identifies them one by one
    from physzeros.algebra.chain import ChainSpec
    from physzeros.physics.analysis import analyze_mjmodel
    from physzeros.physics.build import to_xml
    from physzeros.physics.mjcf import load_model_string
    from physzeros.validate import validate_many

    rng = np.random.default_rng(99)
    models = []
    for _ in range(10):
        spec = ChainSpec(masses=tuple(rng.uniform(0.3, 6.0, 3).round(5)), k12=round(float(rng.uniform(10, 500)), 4),
                         k23=round(float(rng.uniform(10, 500)), 4), b=tuple(rng.normal(size=3).round(5)),
                         c=tuple(rng.normal(size=3).round(5)), integrator="RK4")
        m = load_model_string(to_xml(spec))
        m.opt.timestep = rng.uniform(0.1, 0.3) / float(analyze_mjmodel(m, name="probe").modal.omegas.max())
        models.append(m)
    names = [f"c{i}" for i in range(len(models))]
    fast = validate_many(models, names=names)
    slow = validate_many(models, names=names, batch=False)
    assert len({v.steps for v in fast}) > 3  # records of many lengths in one batch
    for a, b in zip(fast, slow):
        assert _same(a.identification, b.identification)
        assert a.verdict == b.verdict and a.errors == b.errors and a.reasons == b.reasons
    assert all(v.agree for v in fast), [v.reasons for v in fast if not v.agree]


def test_sweep_validate_depth_batch_is_the_loop(monkeypatch):
    # the validate depth of a sweep's chunk: every column the same with the records identified one by one
    import functools

    from physzeros.studies import validation
    from physzeros.studies.analytic import evaluate_chunk
    from physzeros.studies.schema import parse_study, resolve_study

    text = ('depth = "validate"\n[base]\nmasses = [1.0, 1.0, 1.0]\nk12 = 100.0\nk23 = 100.0\nk13 = 0.0\n'
            'b = [1.0, 0.0, 0.0]\nc = [0.0, 0.0, 1.0]\ntimestep = 0.005\n[vary]\nm2 = [0.5, 1.5, 4.0]\n'
            'k12 = [60.0, 140.0]\nc2 = [0.0, 0.4]\n')
    s = resolve_study(parse_study(text, source="<string>"), base_dir=".")
    fast = evaluate_chunk(s, 0).table.to_pandas()
    monkeypatch.setattr(validation, "validate_columns", functools.partial(validation.validate_columns, batch=False))
    slow = evaluate_chunk(s, 0).table.to_pandas()
    assert fast.n_steps.min() < fast.n_steps.max()
    assert list(fast.columns) == list(slow.columns)
    for c in fast.columns:
        a, b = fast[c].to_numpy(), slow[c].to_numpy()
        if a.dtype.kind == "f":
            assert np.array_equal(a.view(np.uint8), b.view(np.uint8)), c
        else:
            assert fast[c].equals(slow[c]), c  # None and NaN equal to themselves
    assert fast.agree.all(), fast.reasons.tolist()


@pytest.mark.parametrize("kind", ["rk4", "zoh", "euler"])
def test_stacked_modal_forms_are_each_records_bit_for_bit(kind):
    # identify_many computes the lean starts' modal forms (pole, residue and their derivatives) of all
    # records of one integrator in one call, with one time step per mode: every operation is
    # elementwise, so each record's numbers must be those it gets alone (SIMD loops included)
    rng = np.random.default_rng(31)
    for _ in range(60):
        sizes = rng.integers(1, 5, rng.integers(1, 40))
        dts = rng.uniform(1e-4, 0.05, sizes.size)
        ws = [rng.uniform(0.05, 1.5, s) / dt for s, dt in zip(sizes, dts)]
        big = discrete._modal_form(np.concatenate(ws), np.repeat(dts, sizes), kind, kind)
        at = 0
        for w, dt in zip(ws, dts):
            one = discrete._modal_form(w, float(dt), kind, kind)
            assert all(a.tobytes() == b[at : at + w.size].tobytes() for a, b in zip(one, big))
            at += w.size


def test_stacked_branches_are_each_records_bit_for_bit():
    # identify_many picks the poles' branches (angles and their rounding) for all records of one rank in
    # one elementwise call with one stride m per row: each row's angles must be those the record gets
    # alone with its integer m (the m-th roots of |mu| are taken record by record: numpy's power with a
    # broadcast exponent differs in the last bit on some of these)
    from physzeros.identify import subspace

    rng = np.random.default_rng(32)
    for _ in range(200):
        k, q = int(rng.integers(1, 30)), int(rng.integers(1, 7))
        mu = rng.uniform(0.9, 1.0, (k, q)) * np.exp(1j * rng.uniform(-np.pi, np.pi, (k, q)))
        rough = mu ** rng.uniform(0.05, 0.5, (k, 1))
        ms = rng.integers(1, 40, k)
        theta = subspace._branches(mu, rough, ms.astype(float)[:, None])
        for i in range(k):
            assert subspace._branches(mu[i], rough[i], int(ms[i])).tobytes() == theta[i].tobytes()


def test_stacked_free_responses_are_each_records_bit_for_bit():
    # identify_many's first columns: the free tails of many records' modes in stacks of similar lengths
    # (padded; the head's recursion elementwise, the tail a running product along each row), each
    # record's (h, dh) the bits and memory order of discrete.responses_of_modal_form alone; a record
    # whose force does not end (head 0 or N) is left to it (None)
    rng = np.random.default_rng(33)
    stacked = 0
    for _ in range(40):
        forms, recs, want = [], [], []
        for _ in range(int(rng.integers(1, 30))):
            n = int(rng.integers(1, 5))
            N = int(rng.integers(5, 300))
            x = rng.uniform(0.05, 1.5, n)
            p = np.exp(1j * x) * rng.uniform(0.99, 1.0, n)
            form = (p, 1j * p, rng.normal(size=n) + 1j * rng.normal(size=n), rng.normal(size=n) + 1j * rng.normal(size=n))
            u = np.zeros(N)
            head = int(rng.choice([0, 1, 2, 3, 16, 17, N]))
            u[: min(head, N)] = rng.uniform(-2.0, 2.0, min(head, N))
            if head and head <= N and u[head - 1] == 0.0:
                u[head - 1] = 1.0
            rec = fit._scale(u, rng.normal(size=N), 0.01, "RK4", None) if head else None
            recs.append(rec if rec is not None else type("R", (), {"us": u, "head": 0})())
            forms.append(form)
            want.append(discrete.responses_of_modal_form(form, recs[-1].us, recs[-1].head, True))
        got = batch._free_responses_many(forms, recs)
        for g, w, rec in zip(got, want, recs):
            assert (g is not None) == (0 < rec.head <= discrete._HEAD_MAX and rec.head < rec.us.size)
            for a, b in zip(g or (), w):
                assert a.tobytes() == b.tobytes() and a.flags["C_CONTIGUOUS"] == b.flags["C_CONTIGUOUS"]
            stacked += g is not None
    assert stacked >= 300, stacked


def test_stacked_poles_are_each_subspaces_bit_for_bit():
    # identify_many's lean poles: the shift equations' products of all records of one (rows, rank) in one
    # matmul each (BLAS per matrix with the single product's strides), solved and eigen-decomposed in
    # stacks; each record's (angles, |pole|) must be the bits of its own Subspace.poles(q), for real and
    # complex eigenvalues alike, on the subspaces the batch builds (C-ordered U from the stacked SVD)
    rng = np.random.default_rng(16)
    recs = [fit._scale(*_chain_record(rng, x=float(rng.uniform(0.05, 0.6)))[:3], "RK4", None) for _ in range(60)]
    groups: dict = {}
    for rec in recs:
        path, m, r, R = subspace._factor(rec.us, rec.ys, n_rows=fit._rows(rec, fit._ROWS_LEAN), offset=rec.offset,
                                         lq=True, window=24)
        groups.setdefault(R.shape, []).append((rec, path, m, r, R))
    checked = 0
    for group in groups.values():
        Us, ss, _ = np.linalg.svd(np.stack([R.T for *_, R in group]))
        for q in (2, 4, 6):  # the flexible pairs' rank, and ranks with more (or fewer) poles than modes
            if q >= group[0][3]:
                continue
            subs = [subspace.Subspace.from_svd(rec.N, path, m, r, U, s, ls=True)
                    for (rec, path, m, r, _), U, s in zip(group, Us, ss)]
            got = batch._poles_many(subs, q)
            for (rec, path, m, r, R), g in zip(group, got):
                U, s, _ = np.linalg.svd(R.T)  # the record alone: its own SVD, its own poles
                want = subspace.Subspace.from_svd(rec.N, path, m, r, U, s, ls=True).poles(q)
                assert g is not None
                assert all(a.tobytes() == b.tobytes() for a, b in zip(g, want))
                checked += 1
    assert checked >= 100, checked


def _searched_states(records, **opts):
    """``fit._searched`` of each record that passes the checks on the data (the batch's first stage, alone)."""
    states = {}
    for i, (u, y, dt, ig) in enumerate(records):
        try:
            u, y, dt, nf = fit._validate(u, y, dt, ig, None, None, None, 6)
            states[i] = fit._searched(u, y, dt, ig, None, None, nf, 6)
        except IdentificationError:
            continue
    return states


def test_stacked_covariances_are_each_fits_bit_for_bit(mixture):
    # identify_many's covariances of the chosen fits: each fit's Jacobian, scaling and QR triangle record by
    # record, then R^-1 of all triangles of one parameter count in one stacked solve and R^-1 R^-T in one
    # matmul: each must be the bits fit._covariance gives that fit alone (cov and s2)
    states = _searched_states(mixture)
    got = batch._covariances_many(states)
    assert len(got) >= 48, len(got)  # the clean pulses at least (a fit with its own QR factor is left out)
    for i, (cov, s2) in got.items():
        c1, s1 = fit._covariance(states[i].chosen, states[i].rec.N)
        assert cov.tobytes() == c1.tobytes() and cov.shape == c1.shape and cov.flags["C_CONTIGUOUS"] == c1.flags["C_CONTIGUOUS"]
        assert s2 == s1
    # a singular triangle (a Jacobian with a zero column) leaves its whole stack to the records' own way,
    # which takes the pseudo-inverse; the others' stacks are unaffected
    some = dict(list(states.items())[:6])
    j0 = next(iter(some))
    f = some[j0].chosen
    J = np.array(f.J, order="F")
    J[:, 0] = 0.0
    some[j0] = some[j0]._replace(chosen=dataclasses.replace(f, J_=J, fac=None))
    assert not batch._covariances_many(some).keys() & {j for j in some if some[j].chosen.n_cols == f.n_cols}
    assert np.isfinite(fit._covariance(some[j0].chosen, some[j0].rec.N)[0]).all()


def test_stacked_uncertainties_are_each_fits_bit_for_bit(mixture):
    # identify_many's uncertainties of the pruned fits, the fits of one shape in stacks (elementwise, and
    # sums over each record's own rows): every field the bits fit._uncertainty gives alone, the model too
    states = _searched_states(mixture)
    covs = batch._covariances_many(states)
    pruned = {}
    for i, st in states.items():
        try:
            pruned[i] = fit._pruned(st, covs.get(i))
        except IdentificationError:
            continue
    got = batch._uncertainties_many(pruned, states)
    assert len(got) >= 48, len(got)
    assert any(pruned[i].fit.offset for i in pruned) and not any(pruned[i].fit.offset for i in got)  # offsets alone
    for i, unc in got.items():
        want = fit._uncertainty(states[i].rec, pruned[i].fit, pruned[i].cov_s2)
        assert _same(unc, want), i
        assert unc.model.omegas.tobytes() == want.model.omegas.tobytes()
        assert unc.covariance.tobytes() == want.covariance.tobytes()


def test_identify_many_with_caught_raises_as_the_loop(mixture, monkeypatch):
    # with caught= the records' stages run apart (every search, then every pruning, then the rest): what a
    # record raises must still come at its turn, the first in record order, whichever stage raised it
    clean = [r for r in mixture if r[1].size > 30 and np.any(r[1]) and r[3] == "RK4"][:6]
    short = clean[0][0][:20], clean[0][1][:20], clean[0][2], "RK4"
    zero = clean[0][0], np.zeros_like(clean[0][1]), clean[0][2], "RK4"
    with pytest.raises(IdentificationError, match="too short"):
        identify_many([clean[1], short, zero], caught=[])
    with pytest.raises(IdentificationError, match="zero throughout"):
        identify_many([clean[1], zero, short], caught=[])
    # an error other than a refusal propagates at its record's turn, even with errors="return", and a refusal
    # before it is raised first with errors="raise"
    bad_n = clean[2][1].size
    searched = fit._searched

    def failing(u, y, *args, **kwargs):
        if y.size == bad_n:
            raise ArithmeticError("a stage failed")
        return searched(u, y, *args, **kwargs)

    monkeypatch.setattr(fit, "_searched", failing)
    assert len({r[1].size for r in clean}) == len(clean)  # (the failing record is the one of that length)
    with pytest.raises(ArithmeticError):
        identify_many([clean[1], clean[2], short], caught=[], errors="return")
    with pytest.raises(IdentificationError, match="too short"):
        identify_many([clean[1], short, clean[2]], caught=[])
    caught: list = []
    out = identify_many([clean[1], short, clean[3]], caught=caught, errors="return")
    assert isinstance(out[1], IdentificationError) and not isinstance(out[2], Exception) and len(caught) == 3


def test_stacked_extremes_are_each_records(mixture):
    # identify_many takes every record's min and max of u and y from one reduceat over the records'
    # concatenation (exact in any order): the values (NaN and infinities, the signs of zeros, the types)
    # of u.min() and the others, and the refusals they decide are the loop's
    recs = [r for r in mixture if r[0].size > 16]
    u, y, dt, ig = recs[0]
    odd = []
    for bad in ("nan_u", "inf_y", "clip", "neg_zero"):
        uu, yy = u.copy(), y.copy()
        if bad == "nan_u":
            uu[5] = np.nan
        elif bad == "inf_y":
            yy[7] = -np.inf
        elif bad == "clip":
            yy[10:14] = yy.max() * 1.5
        else:
            uu[uu == 0] = -0.0
        odd.append((uu, yy, dt, ig))
    recs = recs + odd + [(list(u), y, dt, ig), (u[:0], y[:0], dt, ig)]
    ext = batch._extremes(recs)
    assert ext[-1] is None and ext[-2] is None  # a list, an empty record: fit._validate decides alone
    for r, e in zip(recs[:-2], ext):
        want = (r[0].min(), r[0].max(), r[1].min(), r[1].max())
        assert len(e) == 6
        assert all(type(a) is type(b) and (a == b or (np.isnan(a) and np.isnan(b))) and np.signbit(a) == np.signbit(b)
                   for a, b in zip(e, want))
        if np.isfinite(r[1]).all():  # the samples at the maximum and the minimum (the clipped record: 4 at its top)
            assert e[4:] == (np.count_nonzero(r[1] == want[3]), np.count_nonzero(r[1] == want[2]))
    assert ext[len(recs) - 4][4] == 4
    for opts in (dict(), dict(caught=[])):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # (the offset record warns; the loop's twin records its warnings)
            got = identify_many(recs[:-1], errors="return", **opts)
        ref, _ = _loop(recs[:-1])
        assert all(_same(a, b) for a, b in zip(got, ref))
        assert sum(isinstance(g, IdentificationError) for g in got[-5:]) == 3  # NaN, infinity, clipped


def test_a_stacked_stage_that_warns_is_left_to_the_records(mixture, monkeypatch):
    # a warning inside a stacked stage (between the records' turns) belongs to no record: the stage's results
    # are dropped and each record computes its own, so the results and each record's warnings stay the loop's
    def warning(real):
        def stage(*args):
            warnings.warn("a stacked stage warned", RuntimeWarning)
            return real(*args)
        return stage

    ref, ref_w = _loop(mixture, max_modes=6)
    for name, single in (("_covariances_many", "_covariance"), ("_uncertainties_many", "_uncertainty")):
        for warns in (False, True):
            calls = []
            with monkeypatch.context() as m:
                real = getattr(fit, single)
                m.setattr(fit, single, lambda *a, _real=real: calls.append(1) or _real(*a))
                if warns:
                    m.setattr(batch, name, warning(getattr(batch, name)))
                got, got_w = _batched(mixture, max_modes=6)
            assert all(_same(a, b) for a, b in zip(ref, got)), name
            assert got_w == ref_w, name
            # the records' own computations: a few without the warning (fits the stacks leave out), all with it
            assert (len(calls) >= 48) == warns, (name, warns, len(calls))
