"""The identifier's lean paths (issue 12) against their twins: bit for bit where the arithmetic is the same."""

from __future__ import annotations

import numpy as np
import pytest

from physzeros.algebra.integrators import canonical_integrator
from physzeros.cores import one_blas_thread
from physzeros.errors import InputError
from physzeros.identify import discrete, fit

INTEGRATORS = ("zoh", "RK4", "Euler", "implicitfast", "implicit")


def _inputs(rng, n):
    """A one-step pulse, a short burst (a head of 5) and white noise, each scaled to unit peak."""
    pulse = np.zeros(n)
    pulse[0] = 1.0
    burst = np.zeros(n)
    burst[:5] = rng.standard_normal(5)
    noise = rng.standard_normal(n)
    return [v / np.abs(v).max() for v in (pulse, burst, noise)]


def _same(a, b) -> bool:
    """Equal bytes (signs of zeros included) and equal memory order."""
    return (a.tobytes() == b.tobytes() and a.flags["C_CONTIGUOUS"] == b.flags["C_CONTIGUOUS"]
            and a.flags["F_CONTIGUOUS"] == b.flags["F_CONTIGUOUS"])


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_rigid_response_is_the_complex_step_path_bit_for_bit(integrator):
    # mode_responses([0]) runs the complex-step recursion and keeps its real part; every imaginary
    # part of its coefficients is exactly 0 there, so the real recursion gives the same bits
    kind = canonical_integrator(integrator)
    rng = np.random.default_rng(7)
    for dt in 10 ** rng.uniform(-6, 0, 40):
        b, a = discrete.mode_coefficients(np.array([0.0]), dt, integrator=integrator)
        b2, a2 = discrete._rigid_coefficients(float(dt), kind)
        assert b[0].tobytes() == b2.tobytes() and a[0].tobytes() == a2.tobytes()
        for u in _inputs(rng, int(rng.integers(16, 2000))):
            ref = discrete.mode_responses([0.0], u, dt, integrator=integrator)[0]
            assert discrete.rigid_response(u, dt, kind).tobytes() == ref.tobytes()


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_planned_responses_are_the_general_path_bit_for_bit(integrator):
    kind = canonical_integrator(integrator)
    rng = np.random.default_rng(3)
    dt = 0.01
    for u in _inputs(rng, 700):
        head = discrete.input_head(u)
        # flexible modes, one below the complex form's omega dt (the general way), and one sorted down
        for w in (np.array([2.0, 9.0]), np.array([30.0]), np.array([5.0, 1e-5, 40.0]), np.array([12.0, 3.0, 7.0])):
            for derivatives in (False, True):
                h, dh = discrete.responses_planned(w, u, dt, kind, head, derivatives)
                h0, dh0 = discrete._responses(w, u, dt, integrator, derivatives=derivatives)
                assert h.tobytes() == h0.tobytes()
                assert (dh is None and dh0 is None) or dh.tobytes() == dh0.tobytes()
    with pytest.raises(InputError, match="omega\\*dt"):  # beyond the map's oscillating range, as the public path
        discrete.responses_planned(np.array([400.0]), u, dt, kind, discrete.input_head(u), True)


@pytest.mark.parametrize("integrator", ["zoh", "RK4", "Euler"])
def test_record_columns_are_the_twin_columns_in_bits_and_memory_order(integrator):
    # the column norms sum along axis 0 in the array's memory order, so the order must match too
    rng = np.random.default_rng(5)
    for u in _inputs(rng, 500):
        y = rng.standard_normal(500)
        y[0] = 0.0
        rec = fit._scale(u, y, 0.01, integrator, None)
        for offset in (False, True):
            r2 = rec if not offset else fit._Record(**{**rec.__dict__, "offset": True})
            for w in (np.array([4.0]), np.array([3.0, 11.0]), np.array([2.0, 6.0, 17.0])):
                for rigid in (False, True):
                    P, dP = r2.columns(w, rigid)
                    P0, dP0 = fit._columns(w, rec.rigid_col if rigid else None, r2.us, r2.dt, integrator, offset)
                    assert _same(P, P0) and _same(dP, dP0)
                    # and the fit from them: every number of the twin's
                    f = r2.fit(w, rigid)
                    f0 = fit._varpro(r2.us, r2.ys, r2.dt, integrator, w, rec.rigid_col if rigid else None, offset=offset)
                    for a, b in ((f.omegas, f0.omegas), (f.alpha, f0.alpha), (f.J, f0.J)):
                        assert _same(a, b)
                    assert (f.rss, f.converged) == (f0.rss, f0.converged)


def test_column_norms_are_numpys_norm_bit_for_bit():
    rng = np.random.default_rng(1)
    for shape in ((88, 3), (700, 5), (2500, 7)):
        A = rng.standard_normal(shape) * np.logspace(0, -9, shape[1])
        for M in (A, np.asfortranarray(A)):  # both memory orders: the sums follow each
            M = M.copy(order="K")
            M[:, 1] = 0.0
            ref = np.linalg.norm(M, axis=0)
            ref[ref == 0] = 1.0
            assert fit._column_norms(M).tobytes() == ref.tobytes()


@pytest.mark.parametrize("integrator", ["zoh", "RK4"])
def test_small_subspace_on_few_columns_is_all_columns_to_rounding(integrator):
    # the data equation of a noise-free record holds column by column: the small start from every
    # s-th column gives the same poles as from all of them, to rounding, and the fit from either
    # start reaches the same minimum
    omegas, residues = np.array([0.0, 3.0, 7.5]), np.array([1.0, -0.6, 0.4])
    dt = 0.02 / omegas.max()
    n = int(np.ceil(2 * 2 * np.pi / omegas[1] / dt))
    u = np.random.default_rng(2).standard_normal(n)
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
    with one_blas_thread:
        rec = fit._scale(u, y, dt, integrator, None)
        few = fit._Starts(rec, 0, n_rows=fit._ROWS_SMALL, grow=False, window=fit._WINDOW_SMALL,
                          columns=fit._COLUMNS_SMALL)
        every = fit._Starts(rec, 0, n_rows=fit._ROWS_SMALL, grow=False, window=fit._WINDOW_SMALL)
        assert n - 60 > 2 * fit._COLUMNS_SMALL  # the record has more than twice the columns taken
        # the small start's 8-sample rows fix the angles to ~1e-8 either way; Gauss-Newton converges
        # from far coarser starts (~1e-3)
        np.testing.assert_allclose(few.flexible(6), omegas[1:], rtol=1e-7)
        np.testing.assert_allclose(every.flexible(6), omegas[1:], rtol=1e-7)
        a, b = fit._jump(rec, few, True, 10), fit._jump(rec, every, True, 10)
    assert a is not None and b is not None
    # both fits at the precision floor of the same functional: rounding of 2 periods apart (~1e-14)
    np.testing.assert_allclose(a.fits[0].omegas, b.fits[0].omegas, rtol=1e-12)
    np.testing.assert_allclose(a.fits[0].omegas, omegas[1:], rtol=1e-10)


def _persistent_record(integrator, seed=4, kind="random"):
    omegas, residues = np.array([0.0, 2.0, 6.5]), np.array([1.0, 0.5, -0.7])
    dt = 0.03 / omegas.max()
    n = int(np.ceil(2 * 2 * np.pi / omegas[1] / dt))
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    u = rng.standard_normal(n) if kind == "random" else np.sin(0.75 * omegas.max() * t**2 / t[-1])
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
    return omegas, u, y, dt


def _pulse_record(omegas, residues, x: float, integrator: str):
    """(u, y, dt): a one-step pulse's exact response over 2 periods of the slowest flexible mode, at
    dt = x / omega_max (``discrete.mode_responses``, no simulator rounding)."""
    dt = x / omegas.max()
    n = int(np.ceil(2 * 2 * np.pi / omegas[1] / dt))
    u = np.zeros(n)
    u[0] = 1.0
    return u, residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator), dt


def _drawn_modes(rng):
    """(omegas, residues, dt, t) of a random 3-mode model (a rigid-body mode and two flexible ones in
    0.5 .. 5 rad/s), dt = 0.01 .. 0.05 / omega_max, t over 2 periods of the slowest flexible mode."""
    w = np.sort(rng.uniform(0.5, 5.0, 2))
    residues = np.array([1.0, *(rng.uniform(0.2, 1.0, 2) * rng.choice([-1.0, 1.0], 2))])
    dt = rng.uniform(0.01, 0.05) / w[-1]
    n = int(np.ceil(2 * 2 * np.pi / w[0] / dt))
    return np.array([0.0, *w]), residues, dt, np.arange(n) * dt



def _persistent_u(kind: str, w, t, rng):
    """A persistent input of ``kind`` ("random", "chirp" or "multisine") over the times ``t`` for the
    flexible frequencies ``w`` (the chirp sweeps to 1.5 w[-1], the multisine's 9 tones reach 2 w[-1])."""
    if kind == "random":
        return rng.standard_normal(t.size)
    if kind == "chirp":
        return np.sin(0.75 * w[-1] * t**2 / t[-1])
    return sum(np.sin(v * t + rng.uniform(0, 2 * np.pi)) for v in np.linspace(0.1, 2.0, 9) * w[-1])


def _counting(rec):
    """(a copy of ``rec`` that counts its evaluations of the mode responses, the list it appends to)."""
    calls: list = []

    class Counting(fit._Record):
        def columns(self, w, rigid, **kw):
            calls.append(1)
            return super().columns(w, rigid, **kw)

    return Counting(**rec.__dict__), calls


@pytest.mark.parametrize("integrator", ["zoh", "RK4", "Euler"])
@pytest.mark.parametrize("kind", ["random", "chirp"])
def test_lean_stop_is_the_full_refinement_to_rounding_in_fewer_evaluations(integrator, kind):
    # from the same coarse start, Gauss-Newton with lean_stop skips the step rounding cannot resolve
    # (and the halvings of a rejected one at that level): the same minimum to rounding, fewer
    # evaluations of the mode responses
    omegas, u, y, dt = _persistent_record(integrator, kind=kind)
    rec = fit._scale(u, y, dt, integrator, None)
    crec, calls = _counting(rec)
    got = {}
    for lean in (False, True):
        calls.clear()
        w0 = omegas[1:] * (1 + np.array([3e-8, -5e-8]))  # the small start's precision (~1e-8)
        got[lean] = (crec.fit(w0, True, lean_stop=lean), len(calls))
    (slow, n_slow), (fast, n_fast) = got[False], got[True]
    assert fast.converged and slow.converged
    assert n_fast < n_slow, (n_fast, n_slow)
    # both at the precision floor of a noise-free record: rounding of 2 periods (~1e-14) apart
    assert np.sqrt(fast.rss) / rec.ynorm <= fit.PRECISION_FLOOR
    np.testing.assert_allclose(fast.omegas, slow.omegas, rtol=1e-12)
    np.testing.assert_allclose(fast.alpha, slow.alpha, rtol=0, atol=1e-11 * np.abs(slow.alpha).max())
    np.testing.assert_allclose(fast.omegas, omegas[1:], rtol=1e-10)


@pytest.mark.parametrize("integrator", ["zoh", "RK4", "Euler"])
@pytest.mark.parametrize("kind", ["pulse", "random"])
@pytest.mark.parametrize("off", [4e-14, 3e-10, 3e-9])
def test_take_small_is_the_evaluated_step_to_rounding(integrator, kind, off):
    # from a start near the minimum (the lean free-response start is at ~1e-15 .. 2e-12 of the
    # frequencies, a persistent input's small start mostly at 1e-12 .. 1e-8) the Gauss-Newton step is
    # below _STEP_TAKE (1e-8) of them: take_small moves the frequencies and the residues by it without
    # evaluating the mode responses there; the twin (lean_stop=False) evaluates it, re-solves the
    # residues and goes on until its own stop. The step's second-order term is ~(omega T)^2 off^2, at
    # most ~1e-14 here: the same frequencies and residues to rounding, the predicted residual the
    # evaluated one to rounding too, and one evaluation of the mode responses instead of two or more
    if kind == "pulse":
        omegas, residues = np.array([0.0, 1.3, 3.1]), np.array([1.0, -0.6, 0.45])
        u, y, dt = _pulse_record(omegas, residues, 0.03, integrator)
    else:
        omegas, u, y, dt = _persistent_record(integrator, kind=kind)
    y = y * (1 + 1e-15 * np.random.default_rng(1).standard_normal(y.size))  # rounding of a simulator
    rec = fit._scale(u, y, dt, integrator, None)
    crec, calls = _counting(rec)
    w0 = omegas[1:] * (1 + off * np.array([1.0, -0.75]))
    got = {}
    for take in (False, True):
        calls.clear()
        got[take] = (crec.fit(w0, True, lean_stop=take, take_small=take), len(calls))
    (slow, n_slow), (fast, n_fast) = got[False], got[True]
    assert fast.converged and slow.converged
    assert n_fast == 1 < n_slow, (n_fast, n_slow)  # the start's evaluation only: the step was taken unevaluated
    assert not np.array_equal(fast.omegas, w0)  # taken, not dropped
    # the twin's own stop leaves ~1e-14 of the frequencies (its last evaluated step)
    np.testing.assert_allclose(fast.omegas, slow.omegas, rtol=3e-14)
    np.testing.assert_allclose(fast.alpha, slow.alpha, rtol=0, atol=1e-12 * np.abs(slow.alpha).max())
    # the residual as predicted against the residual evaluated at the taken frequencies
    Phi = rec.columns(fast.omegas, True, derivatives=False)[0]
    r = rec.ys - Phi @ fit._solve(Phi, rec.ys)[0]
    assert np.sqrt(fast.rss) / rec.ynorm <= fit.PRECISION_FLOOR
    np.testing.assert_allclose(np.sqrt(fast.rss), np.sqrt(r @ r), rtol=0.1, atol=1e-13 * rec.ynorm)
    # the Jacobian of the start: the step moves each column by ~(omega T) off of its size (the derivative
    # columns ~t h change fastest; omega T ~ 25 here), plus the twin's own steps at rounding (~1e-13 of
    # the frequencies, times omega T)
    size = np.abs(slow.J).max(axis=0)
    assert np.all(np.abs(fast.J - slow.J) <= (100 * off + 1e-11) * size)


def test_take_small_evaluates_a_step_whose_second_order_term_a_long_record_makes_large(monkeypatch):
    # a pulse record of ~290 cycles of its fastest mode (omega_max T ~ 1,800): a step of 5e-9 of the frequencies,
    # inside _STEP_TAKE, would leave ~(omega_max T step)^2 / 2 ~ 4e-11 of the record unevaluated, over
    # _SECOND_ORDER_MAX (2e-11): it is evaluated, as the twin evaluates it; with the guard lifted the same
    # step is taken unevaluated (one evaluation: the start's)
    omegas, residues = np.array([0.0, 1.3, 3.1]), np.array([1.0, -0.6, 0.45])
    dt = 0.03 / omegas.max()
    n = 60_000
    u = np.zeros(n)
    u[0] = 1.0
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator="RK4")
    y = y * (1 + 1e-15 * np.random.default_rng(1).standard_normal(y.size))  # rounding of a simulator
    rec = fit._scale(u, y, dt, "RK4", None)
    assert (omegas.max() * n * dt * 5e-9) ** 2 / 2 > fit._SECOND_ORDER_MAX
    crec, calls = _counting(rec)
    w0 = omegas[1:] * (1 + 5e-9 * np.array([1.0, -0.75]))
    guarded = crec.fit(w0, True, lean_stop=True, take_small=True)
    n_guarded = len(calls)
    calls.clear()
    monkeypatch.setattr(fit, "_SECOND_ORDER_MAX", np.inf)
    lifted = crec.fit(w0, True, lean_stop=True, take_small=True)
    assert len(calls) == 1 < n_guarded, (len(calls), n_guarded)
    assert guarded.converged and np.sqrt(guarded.rss) / rec.ynorm <= fit.PRECISION_FLOOR
    np.testing.assert_allclose(guarded.omegas, omegas[1:], rtol=1e-12)  # the evaluated minimum, to rounding
    np.testing.assert_allclose(lifted.omegas, guarded.omegas, rtol=1e-10)  # what it would cost: ~omega T step^2


def test_take_small_leaves_a_larger_step_to_the_evaluated_iteration():
    # a start 1e-7 off: its step is beyond _STEP_TAKE, so it is evaluated as the twin evaluates it
    # (the line search), and only the next, at rounding, is taken unevaluated
    omegas, u, y, dt = _persistent_record("RK4", kind="random")
    rec = fit._scale(u, y, dt, "RK4", None)
    w0 = omegas[1:] * (1 + 1e-7 * np.array([1.0, -0.75]))
    fast, slow = rec.fit(w0, True, lean_stop=True, take_small=True), rec.fit(w0, True)
    np.testing.assert_allclose(fast.omegas, slow.omegas, rtol=3e-14)
    np.testing.assert_allclose(fast.omegas, omegas[1:], rtol=1e-12)


@pytest.mark.parametrize("integrator", ["zoh", "RK4"])
def test_pick_keeps_the_columns_of_its_choice_bit_for_bit(integrator):
    # a pulse record whose rank-6 poles give one candidate more than the order: the columns the pick
    # keeps are those the fit would compute at its choice, and the fit from them is the same fit
    omegas, residues = np.array([0.0, 1.7, 4.1]), np.array([1.0, -0.4, 0.6])
    u, y, dt = _pulse_record(omegas, residues, 0.02, integrator)
    rec = fit._scale(u, y, dt, integrator, None)
    cand = np.array([omegas[1], 3.0, omegas[2]])  # one spurious candidate between the modes
    for rigid in (True, False):
        keep: dict = {}
        chosen = fit._pick(cand, 2, rec, rigid, keep)
        assert chosen.tobytes() == fit._pick(cand, 2, rec, rigid).tobytes()
        Phi, dPhi = keep[(rigid, chosen.tobytes())]
        P0, dP0 = rec.columns(chosen, rigid)
        assert _same(Phi, P0) and _same(dPhi, dP0)
        a, b = rec.fit(chosen, rigid, first=(Phi, dPhi)), rec.fit(chosen, rigid)
        assert _same(a.omegas, b.omegas) and _same(a.J, b.J) and a.rss == b.rss


def test_noise_hint_median_is_numpys():
    rng = np.random.default_rng(0)
    for t in range(600):
        n = int(rng.integers(5, 400))
        y = rng.standard_normal(n)
        if t % 3 == 0:
            y[rng.integers(0, n, n // 2)] = 0.0  # ties at zero
        elif t % 3 == 1:
            y = np.round(y, 1)  # many ties
        d4 = np.diff(y, 4)
        assert fit._noise_hint(y) == float(1.4826 * np.median(np.abs(d4 - np.median(d4))) / np.sqrt(70.0))
        assert fit._median(y) == np.median(y)


@pytest.mark.parametrize("integrator", ["zoh", "RK4"])
def test_small_start_takes_the_rank_a_late_chirp_leaves_below_the_first_gap(integrator):
    # a chirp up to 0.75 omega_max reaches the two close modes late: in 8-sample rows their last
    # singular values sit at 1e-11 .. 1e-9 of the largest, above rounding (1e-14): the rank at the
    # 1e-9 gap is 4, whose fit misses the floor; the small start's 1e-12 gap gives 6 and the fit at
    # the floor, the same model as the full subspace's to rounding
    omegas, residues, dt, n = np.array([0.0, 2.97324776, 3.34001998]), np.array([1.0, 0.79043928, 0.37539108]), 0.00485365970655, 871
    t = np.arange(n) * dt
    u = np.sin(0.75 * omegas.max() * t**2 / t[-1])
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
    with one_blas_thread:
        rec = fit._scale(u, y, dt, integrator, None)
        st = fit._Starts(rec, 0, n_rows=fit._ROWS_SMALL, grow=False, window=fit._WINDOW_SMALL,
                         columns=fit._COLUMNS_SMALL)
        sv = st.sub.sv
        q9, q12 = (int(np.count_nonzero(sv > g * sv[0])) for g in (fit._RANK_GAP, fit._RANK_GAP_SMALL))
        assert q9 < q12 == 6
        assert fit._jump_at(rec, st, True, 100, q9, True) is None
        got = fit._small_jump(rec, True, 100)
        full = fit._identify(u, y, dt, integrator, None, None, None, None, small=False)
    assert got is not None and got.fits[0].n_modes == 3
    # at the precision floor of a noise-free record: rounding of 2 periods (~1e-13) from the full start's fit
    np.testing.assert_allclose(got.fits[0].omegas, full.model.omegas[1:], rtol=1e-12)
    np.testing.assert_allclose(got.fits[0].omegas, omegas[1:], rtol=1e-10)


def test_linalg_gufunc_calls_are_numpys_bit_for_bit():
    from physzeros.identify import subspace

    rng = np.random.default_rng(9)
    for shape in ((8, 12), (9, 12), (18, 18), (34, 34), (5, 3)):
        A = rng.standard_normal(shape)
        for got, ref in zip(subspace._svd(A), np.linalg.svd(A)):
            assert _same(got, ref)
        assert _same(subspace._svd(A.T)[1], np.linalg.svd(A.T)[1])  # a transposed (Fortran) view
    for n in (3, 6, 8):
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, n))
        assert _same(subspace._solve(A, B), np.linalg.solve(A, B))
        w, V = np.linalg.eig(A)  # complex eigenvectors: the complex solve
        assert _same(subspace._solve(V, B @ V), np.linalg.solve(V, B @ V))
        S = A + A.T  # real eigenvalues: numpy returns real arrays, and so must the twin
        for M in (A, S, A.T):
            for got, ref in zip(subspace._eig(M), np.linalg.eig(M)):
                assert got.dtype == ref.dtype and _same(np.ascontiguousarray(got), np.ascontiguousarray(ref))
    with pytest.raises(np.linalg.LinAlgError):
        subspace._solve(np.zeros((3, 3)), np.eye(3))  # singular, as numpy refuses it
    with pytest.raises(np.linalg.LinAlgError):
        subspace._eig(np.full((3, 3), np.nan))
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.eig(np.full((3, 3), np.nan))


def test_free_response_hankel_rows_are_the_stacked_slices():
    # the strided copy of the free response's Hankel rows against stacking the slices: the same
    # factor, bit for bit (the polynomial removal's products follow the memory order)
    from physzeros.identify import subspace

    rng = np.random.default_rng(4)
    for n in (120, 489, 1301):
        u = np.zeros(n)
        u[0] = 1.0
        y = np.cumsum(rng.standard_normal(n))
        y[0] = 0.0
        for n_rows in (8, 16):
            path, m, r, R = subspace._factor(u, y, n_rows=n_rows, offset=False, lq=True, window=24)
            k0 = 1
            z = y[k0:]
            ncol = (n - k0) - (r * m + 1)
            H = np.vstack([np.stack([z[i * m : i * m + ncol] for i in range(r + 1)]),
                           np.stack([z[i * m + 1 : i * m + 1 + ncol] for i in range(r + 1)])])
            P = subspace._polynomial_basis(ncol)
            assert path == "free response"
            assert R.tobytes() == subspace.r_factor((H - (H @ P) @ P.T).T).tobytes()


def test_covariance_r_factor_is_numpys_qr_bit_for_bit():
    # the covariance's R from numpy's gufunc and numpy.triu's mask, without numpy.linalg.qr's wrapper:
    # the same bits for C- and Fortran-ordered, tall and square arrays (the fit's J is Fortran-ordered)
    rng = np.random.default_rng(12)
    for shape in ((88, 5), (489, 5), (2694, 7), (6, 6), (40, 3)):
        A = rng.standard_normal(shape)
        for a in (A, np.asfortranarray(A)):
            ref = np.linalg.qr(a, mode="r")
            got = fit._r_of(a.copy(order="K"))
            assert _same(got, ref) and got.dtype == ref.dtype
    assert _same(fit._eye(5), np.eye(5)) and not fit._eye(5).flags.writeable


@pytest.mark.parametrize("descending", [False, True])
def test_fit_returns_the_sorted_jacobian_of_its_frequencies(descending):
    # the fit sorts its frequencies (and the residues and Jacobian columns with them) only when they
    # are out of order; either way J is the columns at the returned frequencies times the returned
    # residues, bit for bit and in the same memory order, as the sort of an ordered fit gave
    omegas, residues = np.array([0.0, 1.7, 4.1]), np.array([1.0, -0.4, 0.6])
    u, y, dt = _pulse_record(omegas, residues, 0.02, "RK4")
    n = u.size
    y = y * (1 + 1e-6 * np.random.default_rng(2).standard_normal(n))  # off the floor: steps evaluated
    rec = fit._scale(u, y, dt, "RK4", None)
    w0 = omegas[1:] * (1 + np.array([2e-4, -3e-4]))
    got = rec.fit(w0[::-1] if descending else w0, True)
    assert np.all(np.diff(got.omegas) > 0)
    Phi, dPhi = rec.columns(got.omegas, True)
    J = np.column_stack([dPhi * got.alpha[1:3], Phi])
    assert _same(got.J, J)


@pytest.mark.parametrize("integrator", ["zoh", "RK4"])
def test_lean_start_least_squares_poles_are_the_total_least_squares_ones_to_rounding(integrator):
    # the lean free-response start solves its shift-invariance equations by least squares (normal
    # equations of the observability rows, condition ~1e2 squared) instead of TLS: on a noise-free
    # record at its exact rank both are exact but for rounding, so the poles agree to ~1e-13 of
    # their angles (the start the Gauss-Newton step then refines)
    from physzeros.identify import subspace

    rng = np.random.default_rng(21)
    for _ in range(12):
        w = np.sort(rng.uniform(0.5, 5.0, 2))
        omegas, residues = np.array([0.0, *w]), np.array([1.0, *rng.uniform(0.2, 1.0, 2) * rng.choice([-1, 1], 2)])
        dt = rng.uniform(0.01, 0.3) / w[-1]
        n = int(np.ceil(2 * 2 * np.pi / w[0] / dt))
        u = np.zeros(n)
        u[0] = 1.0
        y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
        rec = fit._scale(u, y, dt, integrator, None)
        lean = fit._Starts(rec, 0, n_rows=fit._ROWS_LEAN, grow=False, ls=True)
        q = fit._lean_rank(lean.sub)
        assert q == 4
        twin = subspace.Subspace.from_svd(rec.N, lean.sub.path, lean.sub.m, lean.sub.r, lean.sub.U, lean.sub.sv)
        (th_ls, mag_ls), (th_tls, mag_tls) = lean.sub.poles(q), twin.poles(q)
        order_ls, order_tls = np.argsort(th_ls), np.argsort(th_tls)
        np.testing.assert_allclose(th_ls[order_ls], th_tls[order_tls], rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(mag_ls[order_ls], mag_tls[order_tls], rtol=0, atol=1e-11)
    # a singular normal matrix (a zero column) takes the TLS instead
    A = np.column_stack([np.ones(6), np.zeros(6)])
    B = np.column_stack([2 * np.ones(6), np.zeros(6)])
    assert _same(subspace.ls_shift(A, B), subspace.tls(A, B))


def test_persistent_hankel_rows_are_the_stacked_slices():
    # the strided copies of a persistent input's Hankel and input-lag rows against stacking the
    # slices as the factor did: the same factor, bit for bit (every column or every s-th, with and
    # without the offset's row of ones; the LQ's matrix written from the views straight into LAPACK's
    # order, by dgeqrf and by the blocked dgeqrt)
    from physzeros.identify import subspace

    rng = np.random.default_rng(8)
    for n, columns, offset in ((300, None, False), (871, 120, False), (1301, 120, True), (2000, 200, False)):
        u = rng.standard_normal(n)
        y = np.cumsum(rng.standard_normal(n))
        for n_rows, window, blocked in ((8, 8, False), (8, 8, True), (16, 24, False)):
            path, m, r, R = subspace._factor(u, y, n_rows=n_rows, offset=offset, lq=True, window=window, columns=columns,
                                             blocked=blocked)
            assert path == "MOESP"
            W = min(n // 4, window * r)
            span = r * m + 2
            ncol = n - span
            s = max(1, ncol // columns) if columns else 1
            He = np.stack([y[i * m : i * m + ncol : s] for i in range(r + 1)])
            Ho = np.stack([y[i * m + 1 : i * m + 1 + ncol : s] for i in range(r + 1)])
            H = np.vstack([He, Ho])
            U = np.stack([u[lag : lag + ncol : s] for lag in range(span)])
            if offset:
                U = np.vstack([U, np.ones(H.shape[1])])
            assert m == max(1, (W - 2) // r)
            if H.shape[1] >= U.shape[0] + H.shape[0]:  # the LQ factor
                ref = subspace.r_factor(np.hstack([U.T, H.T]), blocked=blocked)[U.shape[0]:, U.shape[0]:]
            else:  # too few columns for it: the explicit projection
                ref = subspace.r_factor(subspace._project_out(H, U).T)
            assert R.tobytes() == ref.tobytes()


def test_recursion_calls_the_compiled_filter_as_lfilter_would(monkeypatch):
    # the persistent input's mode responses call scipy's compiled filter directly (lfilter's own call,
    # without its wrapper's conversions); with it untrusted they go through lfilter: the same bits
    from physzeros.identify import recursion

    rng = np.random.default_rng(40)
    u = rng.standard_normal(700)
    p = np.exp(1j * rng.uniform(0.01, 0.3, 3)) * (1 - 1e-9)
    fast = discrete._recursion(p, u, True)
    monkeypatch.setattr(recursion, "_compiled", lambda: None)
    slow = discrete._recursion(p, u, True)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(fast, slow))


@pytest.mark.parametrize("integrator", ["zoh", "RK4"])
def test_small_persistent_start_lean_poles_modal_form_and_qr_reach_the_twin_fit_to_rounding(integrator):
    # the small persistent-input start solves its shift equations by least squares (normal equations
    # of orthonormal observability rows, condition ~1e2 squared) instead of TLS, and its fit computes
    # the modal form mode by mode in scalar arithmetic (rounding-level, ~1e-15) and its solves from one
    # Householder QR per evaluation (backward stable as the SVD-based ones): on a noise-free record
    # at its rank both poles are exact but for rounding, so the starts agree far inside the start's own
    # precision in 8-sample rows (~1e-6 on a late chirp), and the fits from them, both at the precision
    # floor of the same functional, to rounding of two periods (~1e-13); each change alone as well;
    # the wider unevaluated step (``_STEP_TAKE_SMALL``, 1e-7 of the frequencies against 1e-8) leaves
    # second-order terms of ~omega T times its square (<= 6e-13) in the frequencies; the input-lag
    # factor by the blocked QR (dgeqrt: the same reflections in another order, rounding only)
    rng = np.random.default_rng(33)
    for i in range(9):
        omegas, residues, dt, t = _drawn_modes(rng)
        w = omegas[1:]
        u = _persistent_u(("random", "chirp", "multisine")[i % 3], w, t, rng)
        y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
        with one_blas_thread:
            rec = fit._scale(u, y, dt, integrator, None)
            twin = fit._small_jump(rec, True, 100, ls=False, by_mode=False, qr=False, take=fit._STEP_TAKE,
                                   blocked=False, chord=False)
            lean = [fit._small_jump(rec, True, 100), fit._small_jump(rec, True, 100, ls=False),
                    fit._small_jump(rec, True, 100, by_mode=False), fit._small_jump(rec, True, 100, qr=False),
                    fit._small_jump(rec, True, 100, take=fit._STEP_TAKE),
                    fit._small_jump(rec, True, 100, blocked=False)]
        assert twin is not None and all(x is not None for x in lean)
        b = twin.fits[0]
        # with the twin's bound (1e-8): the lean poles, modal form and QR together
        _same_fit_to_rounding(lean[4].fits[0], b, rec, residues, omegas)
        # with the wider bound (1e-7), each change alone and all together: the fits differ by its
        # unevaluated step's second-order term too, which along two close modes' flat direction (eta
        # 0.988 here: both fits ~3e-10 from the true residues) moves the residues by up to a quarter
        # of the twin fit's own error (on the other records by at most 1e-12 of the largest); with the
        # blocked QR's rounding in the start as well, up to 0.4 of it there (1.3e-10 of 3.3e-10)
        for a in (x.fits[0] for x in lean[:4] + lean[5:]):
            _same_fit_to_rounding(a, b, rec, residues, omegas, flat=0.5)


def _same_fit_to_rounding(a, b, rec, residues, omegas, flat=0.1, off=1e-10):
    """Two fits of one noise-free record at the precision floor: the same minimum to rounding (and
    within ``off`` of the true frequencies)."""
    assert a.n_modes == b.n_modes == 3
    # the frequencies: 1e-12, or where two modes come close (the flat direction below) half of the
    # twin fit's own error against the true ones (eta 0.988: both ~3e-12 off, 1.2e-12 apart)
    own = float(np.max(np.abs(b.omegas - omegas[1:]) / omegas[1:]))
    np.testing.assert_allclose(a.omegas, b.omegas, rtol=max(1e-12, 0.5 * own))
    # the residues: 1e-12 of the largest, or, where two modes come close (eta ~0.99 makes the
    # minimum flat along their difference: both fits sit ~4e-10 from the truth), a tenth of the
    # twin fit's own error against the true residues (scaled units)
    truth = residues * rec.uscale / rec.yscale
    scatter = np.abs(b.alpha[:3] - truth).max()
    np.testing.assert_allclose(a.alpha, b.alpha, rtol=0, atol=max(1e-12 * np.abs(b.alpha).max(), flat * scatter))
    np.testing.assert_allclose(a.omegas, omegas[1:], rtol=off)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_modal_form_by_mode_is_the_array_form_to_rounding(integrator):
    # the same formulas on scalars instead of arrays: numpy's scalar complex arithmetic and its array
    # loops may round a product or quotient differently, by an ulp or two of each quantity (the
    # complex-step derivatives' ratios amplify nothing: ~1e-15 relative at most)
    rng = np.random.default_rng(8)
    kind = canonical_integrator(integrator)
    for _ in range(200):
        dt = 10 ** rng.uniform(-4, -1)
        w = rng.uniform(1e-5, 2.0, 3) / dt
        want = discrete._modal_form(w, dt, kind, kind)
        got = discrete.modal_form_by_mode(w, dt, kind)
        for g, x in zip(got, want):
            assert g.dtype == complex and g.shape == x.shape
            np.testing.assert_allclose(g, x, rtol=4e-15, atol=0)
    h, dh = discrete.responses_planned(w, np.random.default_rng(1).standard_normal(300), dt, kind, 300, True,
                                       by_mode=True)
    h0, dh0 = discrete.responses_planned(w, np.random.default_rng(1).standard_normal(300), dt, kind, 300, True)
    np.testing.assert_allclose(h, h0, rtol=0, atol=1e-13 * np.abs(h0).max())
    np.testing.assert_allclose(dh, dh0, rtol=0, atol=1e-13 * np.abs(dh0).max())


def test_qr_solve_and_step_are_the_svd_solves_to_rounding():
    # one Householder QR of [Phi, dPhi] against the SVD-based least squares (dgelsd) of Phi and of
    # J = [dPhi a, Phi]: both backward stable on full-rank columns (random ones: condition ~1-10, the
    # derivative columns ~50x the others, as a record's T times its responses), so they agree to
    # rounding; nearly dependent columns, or a zero residue (a zero column of J), fall back
    rng = np.random.default_rng(5)
    for _ in range(20):
        N, n, k = int(rng.integers(40, 400)), 3, 2
        Phi = rng.standard_normal((N, n))
        dPhi = rng.standard_normal((N, k)) * 50.0
        y = Phi @ rng.standard_normal(n) + 1e-6 * rng.standard_normal(N)
        fac = fit._qr_solve(Phi, dPhi, y)
        assert fac is not None
        a0, r0 = fit._solve(Phi, y)
        np.testing.assert_allclose(fac[0], a0, rtol=1e-12)
        np.testing.assert_allclose(fac[1], r0, rtol=0, atol=1e-14 * np.abs(y).max())
        J = np.column_stack([dPhi * a0[1 : 1 + k], Phi])
        sc = fit._column_norms(J)
        want = fit._lstsq(J / sc, r0) / sc
        got = fit._qr_step(fac, fac[0], 1, k)
        # the step solves for a residual at ~1e-6 of y: each solution carries the rounding of the O(1)
        # parameters' solve (~1e-15 of |a|), and they agree to that with a margin of 100
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-13 * np.abs(a0).max())
    # a column that is another's multiple: no factor; a zero residue: no step (the SVD-based solves decide)
    assert fit._qr_solve(Phi, np.column_stack([Phi[:, 0] * 2.0, dPhi[:, 1]]), y) is None
    a_zero = fac[0].copy()
    a_zero[1] = 0.0
    assert fit._qr_step(fac, a_zero, 1, k) is None


@pytest.mark.parametrize("kind", ["random", "chirp"])
def test_covariance_from_the_fits_qr_is_the_jacobians_own_to_rounding(kind):
    # the covariance of a fit made with the QR solves comes from that QR's triangle (scaled by the
    # residues, permuted); the twin is the QR of the scaled Jacobian itself: one matrix (J^T J)^-1
    # from two backward-stable factorisations, equal to ~eps x cond(J)^2 (the scaled J's condition is
    # ~1-2 on these records: 7e-16 measured), so 1e-12 of its diagonal's scale with a margin
    omegas, u, y, dt = _persistent_record("RK4", kind=kind)
    with one_blas_thread:
        rec = fit._scale(u, y, dt, "RK4", None)
        got = fit._small_jump(rec, True, 100)
        assert got is not None and got.fits[0].fac is not None
        f = got.fits[0]
        cov, s2 = fit._covariance(f, rec.N)
        f.fac = None
        twin, s2_twin = fit._covariance(f, rec.N)
    assert s2 == s2_twin
    scale = np.sqrt(np.outer(np.diag(twin), np.diag(twin)))
    np.testing.assert_allclose(cov / scale, twin / scale, rtol=0, atol=1e-12)


def test_small_persistent_start_takes_steps_up_to_its_wider_bound_unevaluated(monkeypatch):
    # the small persistent-input start takes a Gauss-Newton step of up to _STEP_TAKE_SMALL (1e-7) of
    # the frequencies without evaluating it, where the twin (take=_STEP_TAKE, 1e-8) evaluates it: on
    # chirps, whose start in 8-sample rows is ~1e-7 .. 1e-6 off, the wider bound saves evaluations of
    # the mode responses (counted here) and never costs one; each fit still reaches the precision floor
    # and the frequencies agree with the twin's to 1e-12 (the second-order term, <= 6e-13, plus the
    # rounding of two periods)
    assert fit._STEP_TAKE < fit._STEP_TAKE_SMALL <= 1e-7
    calls = [0]
    orig = discrete.responses_of_modal_form

    def counted(*a, **k):
        calls[0] += 1
        return orig(*a, **k)

    monkeypatch.setattr(discrete, "responses_of_modal_form", counted)
    rng = np.random.default_rng(12)
    saved = 0
    for _ in range(12):
        omegas, residues, dt, t = _drawn_modes(rng)
        u = _persistent_u("chirp", omegas[1:], t, rng)
        y = residues @ discrete.mode_responses(omegas, u, dt, integrator="RK4")
        with one_blas_thread:
            rec = fit._scale(u, y, dt, "RK4", None)
            c0 = calls[0]
            wide = fit._small_jump(rec, True, 100)
            c1 = calls[0]
            twin = fit._small_jump(rec, True, 100, take=fit._STEP_TAKE)
            c2 = calls[0]
        assert wide is not None and twin is not None
        assert c1 - c0 <= c2 - c1
        saved += (c2 - c1) - (c1 - c0)
        np.testing.assert_allclose(wide.fits[0].omegas, twin.fits[0].omegas, rtol=1e-12)
        assert np.sqrt(wide.fits[0].rss) / rec.ynorm <= fit.PRECISION_FLOOR
    assert saved > 0


def test_rk4_angle_inversion_on_python_floats_is_the_array_path_bit_for_bit(monkeypatch):
    # the few angles of one record iterate on Python floats (IEEE double, as numpy's float64 loops);
    # the array path is the twin: the same iterates, stopping tests and 2-cycles, so the same bits
    rng = np.random.default_rng(11)
    cap = float(discrete._rk4_angle_cap())
    rows = [rng.uniform(0.0, cap, n) for n in (1, 2, 3, 4) for _ in range(300)]
    rows += [10 ** rng.uniform(-7, np.log10(cap), n) for n in (1, 2, 3, 4) for _ in range(300)]
    rows += [np.array([0.0, cap]), np.array([cap]), np.array([0.0])]
    got = [discrete._newton_rk4(th, discrete._X_MAX_RK4) for th in rows]
    monkeypatch.setattr(discrete, "_NEWTON_SCALAR", 0)  # every size through the arrays
    for th, g in zip(rows, got):
        assert g.dtype == float and _same(g, discrete._newton_rk4(th, discrete._X_MAX_RK4))


def test_noise_hint_is_computed_only_where_read_with_the_same_value_and_offset():
    # a record from rest that the lean start fits never reads the hint; one whose y[0] is beyond the
    # thresholds that do not depend on the noise decides its offset with it, as when it was computed at once
    rng = np.random.default_rng(2)
    _, u, y, dt = _persistent_record("RK4")
    integrator = "RK4"
    rec = fit._scale(u, y, dt, integrator, None)
    assert rec.hint is None and not rec.offset
    fit._identify(u, y, dt, integrator, None, None, None, None, rec=rec)
    assert rec.hint is None
    assert rec.sigma_hint == fit._noise_hint(rec.ys) and rec.hint == rec.sigma_hint
    for y0 in (1e-7, 1e-3, 1.0):  # below, near and far beyond the noise-free thresholds
        yo = y + y0 * np.abs(y).max() * (1 + 0.1 * rng.standard_normal())
        yo[0] = y0 * np.abs(y).max()
        ro = fit._scale(u, yo, dt, integrator, None)
        hint = fit._noise_hint(yo / ro.yscale)
        assert ro.offset == (not fit._from_rest(yo, hint * ro.yscale, None))
        assert ro.sigma_hint == hint
    known = fit._scale(u, y, dt, integrator, 1e-3)
    assert known.hint == known.sigma_hint == 1e-3 / known.yscale


def test_fit_jacobian_made_on_first_read_is_the_stacked_one():
    _, u, y, dt = _persistent_record("RK4")
    rec = fit._scale(u, y, dt, "RK4", None)
    search = fit._small_jump(rec, True, 10)
    f = search.fits[0]
    assert isinstance(f.J_, tuple) and f.n_cols == 2 * f.omegas.size + 1
    dPhi, af, Phi = f.J_
    J = f.J
    assert _same(J, np.column_stack([dPhi * af, Phi])) and f.J is J and f.n_cols == J.shape[1]


def test_input_head_and_tail_plan_without_a_scan_are_the_scans():
    # a force that changes at its last step skips the scan for its last change; the scan is the twin
    from physzeros.identify import subspace

    rng = np.random.default_rng(8)
    cases = [rng.standard_normal(n) for n in (2, 17, 300)]
    cases += [np.r_[rng.standard_normal(40), np.zeros(60)], np.r_[rng.standard_normal(40), np.full(60, 0.5)],
              np.r_[np.zeros(10), 1.0], np.r_[1.0, np.zeros(99)], np.r_[0.5, 0.5], np.zeros(5), np.array([2.0])]
    for u in cases:
        nz = np.flatnonzero(u)
        assert discrete.input_head(u) == (int(nz[-1]) + 1 if nz.size else 0)
        for n_rows in (4, 8, 16):
            path, k0, r = subspace.tail_plan(u, n_rows=n_rows)
            ch = np.flatnonzero(u != u[-1])
            assert k0 == (int(ch[-1]) + 1 if ch.size else 0)


def test_triangle_without_numpys_wrapper_is_numpy_triu_bit_for_bit():
    from physzeros.identify.subspace import _triu

    rng = np.random.default_rng(9)
    for shape in ((5, 5), (3, 3), (18, 18), (7, 4)):
        a = rng.standard_normal((shape[0] + 2, shape[1]))
        for view in (a[: shape[0]], np.asfortranarray(a)[: shape[0]]):
            assert _same(_triu(view), np.triu(view))


def test_no_weak_residue_in_python_floats_is_the_array_test():
    # _prune's shortcut for a fit to keep must decide as its array test (_residue_z and the comparisons)
    rng = np.random.default_rng(12)
    for _ in range(3000):
        k, rigid = int(rng.integers(0, 4)), bool(rng.integers(0, 2))
        n = k + int(rigid)
        alpha = rng.standard_normal(n + 1) * 10 ** rng.uniform(-14, 1, n + 1)
        var = np.abs(rng.standard_normal(2 * n + 1)) * 10 ** rng.uniform(-30, 0, 2 * n + 1)
        if rng.random() < 0.2 and n:
            var[k + int(rng.integers(0, n))] = rng.choice([0.0, -1e-30, np.nan])
        if rng.random() < 0.1 and n:
            alpha[int(rng.integers(0, n))] = 0.0
        f = fit._Fit(np.sort(rng.uniform(1, 5, k)), rigid, alpha, 1.0, np.zeros((4, 2 * n + 1)), True)
        cov = np.diag(var)
        with np.errstate(invalid="ignore", over="ignore"):  # a residue over _TINY: inf, as in _prune
            _, _, z = fit._residue_z(f, cov)
        a = np.abs(alpha[:n])
        with np.errstate(invalid="ignore"):
            weak = (z < fit._Z_RESIDUE) | (a <= 1e-12 * (a.max() if n else 0.0))
        if fit._none_weak(f, cov):
            assert n and not weak.any()
        elif n and np.isfinite(alpha[:n]).all() and np.isfinite(var[k : k + n]).all():
            assert weak.any()


def test_complex_form_test_on_python_floats_is_the_array_test():
    rng = np.random.default_rng(13)
    for kind in ("zoh", "rk4", "euler"):
        for _ in range(2000):
            n = int(rng.integers(0, 5))
            dt = float(10 ** rng.uniform(-4, 0))
            w = np.abs(rng.standard_normal(n)) * 10 ** rng.uniform(-7, 1.5, n) / dt
            if n and rng.random() < 0.2:
                w[int(rng.integers(0, n))] = rng.choice([0.0, discrete._X_COMPLEX / dt, discrete._X_LIMIT[kind] / dt])
            x = w * dt
            want = not ((np.abs(x) > discrete._X_LIMIT[kind]).any() or not (x > discrete._X_COMPLEX).all())
            assert discrete.complex_form(w, dt, kind) == want


def test_validation_from_each_arrays_extremes_refuses_as_the_elementwise_checks():
    # finite where max and min are (a NaN propagates, an infinity is one of them), zero throughout
    # where both are 0 (-0.0 included): the same refusals, in the same order, as the checks element by element
    from physzeros.errors import IdentificationError

    rng = np.random.default_rng(14)
    u, y = rng.standard_normal(100), rng.standard_normal(100)
    cases = [
        (np.r_[u[:-1], np.nan], y, "u has non-finite"), (u, np.r_[y[:-1], np.inf], "y has non-finite"),
        (np.r_[u[:-1], -np.inf], np.r_[np.nan, y[1:]], "u has non-finite"), (u, np.r_[-np.inf, y[1:]], "y has non-finite"),
        (np.r_[np.nan, u[:5]], y[:6], "u has non-finite"), (u[:10], y[:10], "too short"), (u[:0], y[:0], "too short"),
        (np.zeros(100), y, "input u is zero"), (-np.zeros(100), np.zeros(100), "input u is zero"),
        (u, -np.zeros(100), "output y is zero"), (u, np.r_[np.zeros(50), np.full(50, 2.0)], "clipped"),
    ]
    for uu, yy, words in cases:
        with pytest.raises(IdentificationError, match=words):
            fit._validate(uu, yy, 0.01, "RK4", None, None, None, None)
    assert fit._validate(u, y, 0.01, "RK4", None, None, None, None)[0] is not None


def test_pole_angles_and_modes_on_python_floats_are_the_array_forms():
    from physzeros.identify import subspace

    rng = np.random.default_rng(15)
    for _ in range(2000):
        n = int(rng.integers(0, 17))
        th = rng.uniform(-np.pi, np.pi, n) * 10 ** rng.uniform(-6, 0, n)
        if n and rng.random() < 0.3:
            th[int(rng.integers(0, n))] = rng.choice([0.0, -0.0, np.pi, 1.0 / 500])
        N = int(rng.integers(16, 5000))
        near0 = np.abs(th) * N < fit._RIGID_TURN
        rigid, flex = fit._modes_from_poles(th, N)
        assert rigid == bool(near0.any()) and _same(flex, np.sort(th[(~near0) & (th > 0) & (th < np.pi)]))
        mu = rng.standard_normal(n) + (1j * rng.standard_normal(n) if rng.random() < 0.7 else 0.0)
        rough = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        m = int(rng.integers(1, 12))
        want = (np.angle(mu) + 2 * np.pi * np.round((np.angle(rough) * m - np.angle(mu)) / (2 * np.pi))) / m
        assert _same(subspace._branches(mu, rough, m), want)


def test_step_size_on_python_floats_is_numpys():
    # _varpro's relative step and largest frequency on Python floats: numpy's values, NaN included
    rng = np.random.default_rng(16)
    for _ in range(3000):
        k = int(rng.integers(1, 5))
        w = np.abs(rng.standard_normal(k)) * 10 ** rng.uniform(-305, 3, k)
        dw = rng.standard_normal(k) * 10 ** rng.uniform(-16, 0, k)
        if rng.random() < 0.1:
            (w if rng.random() < 0.5 else dw)[int(rng.integers(0, k))] = rng.choice([np.nan, 0.0, 1e-300])
        want = float(np.max(np.abs(dw) / np.maximum(w, 1e-300)))
        wl = w.tolist()
        got = fit._nanmax([abs(d) / (x if (x >= 1e-300 or x != x) else 1e-300) for d, x in zip(dw.tolist(), wl)])
        assert (got == want) or (np.isnan(got) and np.isnan(want))
        assert fit._nanmax(wl) == float(w.max()) or (np.isnan(fit._nanmax(wl)) and np.isnan(w.max()))


@pytest.mark.parametrize("integrator", ["RK4", "zoh"])
def test_chord_step_is_the_evaluated_step_to_rounding_in_fewer_evaluations(integrator):
    # the small persistent-input start evaluates a step of up to _STEP_CHORD (4e-6) of the frequencies
    # without derivatives and takes the next step from the first evaluation's QR factor (a chord
    # step), where the twin (chord=False) evaluates the step with its derivatives and a new QR: on
    # chirps and multisines, whose start in 8-sample rows is ~1e-7 .. 1e-6 off, fewer evaluations with
    # derivatives (counted), never more, and the same minimum to rounding: the chord's Jacobian is off
    # by ~omega T rel_step (<= ~2e-4) of itself, its step (~omega T rel_step^2 <= 1e-9) by that fraction,
    # which _chord bounds by _STEP_ROUNDING (1e-13) of the frequencies
    rng = np.random.default_rng(16)
    saved = chords = 0
    for i in range(12):
        omegas, residues, dt, t = _drawn_modes(rng)
        w = omegas[1:]
        u = _persistent_u(("chirp", "multisine")[i % 2], w, t, rng)
        y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
        with one_blas_thread:
            rec = fit._scale(u, y, dt, integrator, None)
            got = {}
            for chord in (True, False):
                crec, calls = _counting_derivatives(rec)
                search = fit._small_jump(crec, True, 100, chord=chord)
                assert search is not None
                got[chord] = (search.fits[0], calls.count(True), calls.count(False))
        (a, full_a, half_a), (b, full_b, half_b) = got[True], got[False]
        assert half_b == 0 and full_a <= full_b
        saved += full_b - full_a
        chords += half_a
        assert np.sqrt(a.rss) / rec.ynorm <= fit.PRECISION_FLOOR
        # against the truth: a chirp over two periods of modes 2 % apart (eta ~0.98, drawn here) leaves
        # both fits ~1.2e-10 off the true frequencies (its record's own conditioning, the twin's too)
        _same_fit_to_rounding(a, b, rec, residues, omegas, off=5e-10)
    assert saved > 0 and chords > 0


def _counting_derivatives(rec):
    """(a copy of ``rec`` whose evaluations of the mode responses append whether they made derivatives, the list)."""
    calls: list = []

    class Counting(fit._Record):
        def columns(self, w, rigid, **kw):
            calls.append(kw.get("derivatives", True))
            return super().columns(w, rigid, **kw)

    return Counting(**rec.__dict__), calls


def test_a_refused_chord_step_leaves_the_evaluated_path_bit_for_bit(monkeypatch):
    # where _chord refuses (no descent, its next step too large or its error beyond rounding), the
    # step is evaluated in full as without chord: the twin's fit bit for bit (the chord's evaluation
    # without derivatives is only wasted work)
    refused: list = []
    orig = fit._chord

    def refuse(*a, **k):
        refused.append(orig(*a, **k))
        return None

    rng = np.random.default_rng(16)
    for _ in range(6):
        omegas, residues, dt, t = _drawn_modes(rng)
        u = np.sin(0.75 * omegas[-1] * t**2 / t[-1])
        y = residues @ discrete.mode_responses(omegas, u, dt, integrator="RK4")
        with one_blas_thread:
            rec = fit._scale(u, y, dt, "RK4", None)
            twin = fit._small_jump(rec, True, 100, chord=False).fits[0]
            with monkeypatch.context() as m:
                m.setattr(fit, "_chord", refuse)
                got = fit._small_jump(rec, True, 100).fits[0]
        assert np.array_equal(got.omegas, twin.omegas) and np.array_equal(got.alpha, twin.alpha)
        assert got.rss == twin.rss
    assert refused  # the chord was tried (these chirps' starts are ~1e-7 .. 1e-6 off)


def test_chord_refuses_a_step_whose_next_step_it_cannot_take():
    # a first step far beyond the chord's reach (a start 1e-4 off: the next step ~omega T 1e-8, and
    # the chord's error ~omega T rel_step of it) is refused; at the minimum (a start at rounding) the
    # chord's next step is at rounding and taken
    omegas, u, y, dt = _persistent_record("RK4", kind="chirp")
    with one_blas_thread:
        rec = fit._scale(u, y, dt, "RK4", None)
        for off, want in ((1e-4, False), (2e-7, True)):
            w = omegas[1:] * (1 + off * np.array([1.0, -0.7]))
            Phi, dPhi = rec.columns(w, True, by_mode=True)
            fac = fit._qr_solve(Phi, dPhi, rec.ys)
            step = fit._qr_step(fac, fac[0], 1, 2)
            rel = float(np.max(np.abs(step[:2]) / w))
            got = fit._chord(lambda v: rec.columns(v, True, derivatives=False, by_mode=True)[0], rec.ys, w, fac[0],
                             step, fac, dPhi, 1, 2, float(fac[1] @ fac[1]), rel, float(w.max() * rec.T),
                             fit._STEP_TAKE_SMALL)
            assert (got is not None) == want, (off, rel)
            if want:
                np.testing.assert_allclose(got[0], omegas[1:], rtol=1e-11)
