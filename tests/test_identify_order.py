"""The identifier's order search: no fixed cap, and the Hankel-rank shortcut against its slow twin."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from physzeros.cores import one_blas_thread
from physzeros.errors import InputError
from physzeros.identify import discrete, fit, identify

#: Three-mode chains (rigid body + two flexible) and a five-mode one, (omegas rad/s, residues, dt s).
RECORDS = {
    "spread": (np.array([0.0, 0.5, 1.0]), np.array([1.0, -0.5, 0.8]), 0.0125),
    "close": (np.array([0.0, 1.8, 2.0]), np.array([0.7, 0.4, -0.3]), 0.01),
    "grounded": (np.array([0.7, 1.3, 2.9]), np.array([0.5, 0.6, -0.2]), 0.01),
    "five": (np.array([0.0, 1.0, 2.0, 3.1, 4.4]), np.array([0.3, 0.5, -0.4, 0.2, 0.1]), 0.01),
}


def _input(kind: str, n: int, dt: float, w_max: float) -> np.ndarray:
    t = np.arange(n) * dt
    rng = np.random.default_rng(0)
    if kind == "pulse":
        u = np.zeros(n)
        u[0] = 1.0
        return u
    if kind == "random":
        return rng.standard_normal(n)
    if kind == "chirp":
        return np.sin(0.75 * w_max * t**2 / t[-1])
    return sum(np.sin(w * t + rng.uniform(0, 2 * np.pi)) for w in np.linspace(0.1, 2.0, 9) * w_max)


def _record(omegas, residues, dt, kind, periods, integrator):
    n = int(np.ceil(periods * 2 * np.pi / omegas[omegas > 0].min() / dt))
    u = _input(kind, n, dt, omegas.max())
    return u, residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)


def chain_modes(n: int, *, grounded: bool) -> tuple[np.ndarray, np.ndarray]:
    """Modes of a chain of n masses 1, 1.1, ... on unit springs (the first also to ground when
    ``grounded``), force on the first mass, displacement of the last: (omegas, residues)."""
    K = np.zeros((n, n))
    for i in range(n - 1):
        K[np.ix_([i, i + 1], [i, i + 1])] += np.array([[1.0, -1.0], [-1.0, 1.0]])
    if grounded:
        K[0, 0] += 1.0
    m = 1.0 + 0.1 * np.arange(n)
    lam, V = np.linalg.eigh(K / np.sqrt(np.outer(m, m)))
    phi = V / np.sqrt(m)[:, None]  # mass-normalised mode shapes
    omegas = np.sqrt(np.clip(lam, 0.0, None))
    if not grounded:
        omegas[0] = 0.0  # the rigid-body mode, exactly
    return omegas, phi[0] * phi[-1]


@pytest.mark.parametrize("grounded", [False, True])
def test_ten_mass_chains_are_identified_with_all_modes(grounded):
    # 10 modes: beyond the old cap of 6; the highest residue is 1.4e-3 of the largest
    omegas, residues = chain_modes(10, grounded=grounded)
    dt = 0.05 / omegas.max()
    u, y = _record(omegas, residues, dt, "pulse", 2.0, "RK4")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = identify(u, y, dt, integrator="RK4")
    assert res.model.n_modes == 10, res.model.omegas
    scale = np.where(omegas > 0, omegas, 1.0)
    # noise-free records of the exact map: the fit is at rounding (~1e-15 relative residual);
    # 1e-10 leaves room for the conditioning of 10 modes in 2 periods of the slowest
    assert np.max(np.abs(res.model.omegas - omegas) / scale) < 1e-10
    assert np.max(np.abs(res.model.residues - residues)) < 1e-10 * np.max(np.abs(residues))
    assert res.rigid_body is (not grounded)


def test_max_modes_still_caps_the_search():
    omegas, residues = chain_modes(10, grounded=False)
    dt = 0.05 / omegas.max()
    u, y = _record(omegas, residues, dt, "pulse", 2.0, "RK4")
    with pytest.warns(Warning):
        res = identify(u, y, dt, integrator="RK4", max_modes=4)
    assert res.model.n_modes <= 4
    with pytest.raises(InputError, match="max_modes"):
        identify(u, y, dt, max_modes=0)


def _slow(u, y, dt, integrator, **kw):
    with one_blas_thread:
        return fit._identify(u, y, dt, integrator, None, None, None, kw.get("max_modes"), jump=False)


@pytest.mark.parametrize("name", sorted(RECORDS))
@pytest.mark.parametrize("kind", ["pulse", "random", "chirp", "multisine"])
@pytest.mark.parametrize("integrator", ["zoh", "RK4", "implicit"])
def test_hankel_rank_shortcut_is_the_search_from_one_mode_bit_for_bit(name, kind, integrator):
    # the shortcut fits the order the Hankel singular values show from the same start the
    # search would use there, so where it stops (the precision floor) it returns the same
    # fit: every number equal, only the list of orders tried shorter
    # (from the full-size subspace: the small first one for persistent inputs has a twin test below)
    omegas, residues, dt = RECORDS[name]
    u, y = _record(omegas, residues, dt, kind, 2.0, integrator)
    with one_blas_thread:
        fast = fit._identify(u, y, dt, integrator, None, None, None, None, small=False)
    slow = _slow(u, y, dt, integrator)
    assert len(fast.order_trials) == 1 < len(slow.order_trials)
    for a, b in ((fast.model.omegas, slow.model.omegas), (fast.model.residues, slow.model.residues),
                 (fast.covariance, slow.covariance), (fast.omega_std, slow.omega_std)):
        np.testing.assert_array_equal(a, b)
    assert (fast.fit_residual, fast.noise_std, fast.degree_rtol, fast.message) == (
        slow.fit_residual, slow.noise_std, slow.degree_rtol, slow.message)


@pytest.mark.parametrize("integrator", ["zoh", "RK4"])
def test_small_first_subspace_is_the_full_one_to_rounding(integrator):
    # a persistent input's shortcut tries a subspace of 8 block rows over 8 samples per row first
    # (the LQ factor's work drops ~10x), a free response (pulse) one of 8 block rows at its exact
    # rank (no candidate to pick); each keeps its fit only at the precision floor: the same minimum
    # of the same functional, so the same model to rounding. Where it finds no rank or no fit at the
    # floor (a weak direction below the gap in the short window; the five-mode record, whose rank is
    # beyond 8 rows), the full one runs: the same bits
    taken = {"persistent": 0, "pulse": 0}
    for name in sorted(RECORDS):
        omegas, residues, dt = RECORDS[name]
        for kind in ("pulse", "random", "chirp", "multisine"):
            u, y = _record(omegas, residues, dt, kind, 2.0, integrator)
            with one_blas_thread:
                fast = fit._identify(u, y, dt, integrator, None, None, None, None)
                full = fit._identify(u, y, dt, integrator, None, None, None, None, small=False)
                rec = fit._scale(u, y, dt, integrator, None)
                if kind == "pulse":
                    jumped = fit._lean_free(rec, True, 100) is not None
                else:
                    small = fit._Starts(rec, 0, n_rows=fit._ROWS_SMALL, grow=False, window=fit._WINDOW_SMALL)
                    jumped = small.sub.path == "MOESP" and fit._small_jump(rec, True, 100) is not None
            assert fast.model.n_modes == full.model.n_modes == omegas.size
            assert fast.structure() == full.structure()
            if name == "five":
                assert not jumped  # rank 8: beyond the small subspaces' rows
            if not jumped:
                np.testing.assert_array_equal(fast.model.omegas, full.model.omegas)
                np.testing.assert_array_equal(fast.covariance, full.covariance)
                assert fast.message == full.message
                continue
            taken["pulse" if kind == "pulse" else "persistent"] += 1
            # both at the precision floor of a noise-free record (fit residual <= 1e-10): rounding
            # of 2 periods, ~1e-13; the truth to 1e-10 as the identifier's own tests ask
            np.testing.assert_allclose(fast.model.omegas, full.model.omegas, rtol=1e-12)
            np.testing.assert_allclose(fast.model.residues, full.model.residues, rtol=0,
                                       atol=1e-11 * np.abs(residues).max())
            np.testing.assert_allclose(fast.model.omegas, omegas, rtol=1e-10)
            # the standard errors: the same Jacobian to ~1e-13 of itself, and s^2 = rss / dof + the
            # rounding floor (10 sqrt(N) eps)^2, which dominates at the precision floor; the two rss
            # are rounding of their own, so the errors agree to the rss's share of s^2, here < 10 %
            np.testing.assert_allclose(fast.omega_std, full.omega_std, rtol=0.1)
            assert fast.fit_residual <= fit.PRECISION_FLOOR
    # 8 of the 9 persistent records of the three 3-mode chains (zoh and RK4), and all three pulses
    assert taken["persistent"] >= 7 and taken["pulse"] == 3, taken


def test_small_first_subspace_takes_a_persistent_record_the_full_one_is_too_short_for():
    # 60 samples of white noise through a 3-mode chain: the full subspace's input lags (a quarter of
    # the record) leave too few columns and it refuses; the small one's 8-sample rows fit, and its
    # fit is kept only at the precision floor, so the model it gives is the truth to rounding
    from physzeros.errors import IdentificationError

    omegas, residues, dt = np.array([0.0, 5.0, 9.0]), np.array([1.0, -0.5, 0.8]), 0.02
    u = np.random.default_rng(3).standard_normal(60)
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator="RK4")
    got = identify(u, y, dt, integrator="RK4")
    np.testing.assert_allclose(got.model.omegas, omegas, rtol=0, atol=1e-10 * omegas.max())
    np.testing.assert_allclose(got.model.residues, residues, rtol=0, atol=1e-10)
    with one_blas_thread, pytest.raises(IdentificationError, match="too short for a subspace start"):
        fit._identify(u, y, dt, "RK4", None, None, None, None, small=False)


def test_noisy_records_take_the_search_from_one_mode():
    # noise fills the Hankel spectrum: no gap, so no shortcut, and the same answer as the twin
    omegas, residues, dt = RECORDS["spread"]
    u, y0 = _record(omegas, residues, dt, "pulse", 3.0, "zoh")
    y = y0 + 1e-3 * np.std(y0) * np.random.default_rng(5).standard_normal(y0.size)
    fast = identify(u, y, dt)
    slow = _slow(u, y, dt, "zoh")
    assert [t.n_modes for t in fast.order_trials] == [t.n_modes for t in slow.order_trials]
    assert len(fast.order_trials) > 1
    np.testing.assert_array_equal(fast.model.omegas, slow.model.omegas)
    assert fast.model.n_modes == 3


@pytest.mark.parametrize("kind", ["random", "chirp", "multisine"])
def test_moesp_lq_projection_matches_its_gram_matrix_twin(kind, monkeypatch):
    # the LQ factor of [U^T H^T] against the explicit projection of H orthogonal to U's
    # row space (eigenvectors of U U^T): the same observability subspace, so the same
    # identified model to rounding. Where U is ill-conditioned (chirp) or rank-deficient
    # (multisine) the two remove different near-null directions of U, which changes the
    # sizes of the singular values but not the subspace of the poles
    import functools

    from physzeros.identify import subspace

    omegas, residues, dt = RECORDS["five"]
    u, y = _record(omegas, residues, dt, kind, 2.0, "RK4")
    fast = identify(u, y, dt, integrator="RK4")
    init = subspace.Subspace.__init__
    monkeypatch.setattr(subspace.Subspace, "__init__", functools.partialmethod(init, lq=False))
    slow = identify(u, y, dt, integrator="RK4")
    assert fast.model.n_modes == slow.model.n_modes == omegas.size
    # both at the precision floor of a noise-free record: equal to ~1e-13 (rounding of
    # 2 periods of 5 modes); the truth to 1e-10
    np.testing.assert_allclose(fast.model.omegas, slow.model.omegas, rtol=1e-12)
    np.testing.assert_allclose(fast.model.residues, slow.model.residues, rtol=0, atol=1e-11 * np.abs(residues).max())
    np.testing.assert_allclose(fast.model.omegas, omegas, rtol=1e-10)


def test_lean_start_resolves_close_modes_of_a_short_record():
    # 31 samples, 1.1 periods of the slowest mode, two modes 5 % apart (below the record's Rayleigh
    # resolution): the full-size subspace's rows are cut by the short record and its search stops at
    # two modes with a warning that the order may be higher; the lean start (8 block rows, here the
    # 6 the record allows) holds the rank, 4, and its fit reaches the precision floor, so it returns the
    # three modes, the truth to rounding (the record is noise-free: its standard errors ~1e-9)
    omegas, residues = np.array([0.0, 1.05079317, 1.10317732]), np.array([-0.34732339, -0.53430035, -0.24954477])
    dt, n = 0.21668477653694426, 31
    u = np.zeros(n)
    u[0] = 1.0
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator="Euler")
    with one_blas_thread, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lean = fit._identify(u, y, dt, "Euler", None, None, None, None)
        full = fit._identify(u, y, dt, "Euler", None, None, None, None, small=False)
    assert full.model.n_modes < 3  # the full-size start alone merges the two close modes
    assert lean.model.n_modes == 3 and lean.fit_residual <= fit.PRECISION_FLOOR
    # 1e-9: the conditioning of two modes 5 % apart over 1.1 periods (standard errors 6e-10 .. 1.4e-9)
    np.testing.assert_allclose(lean.model.omegas, omegas, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(lean.model.residues, residues, rtol=0, atol=1e-8)
    assert np.all(np.abs(lean.model.omegas[1:] - omegas[1:]) <= 5 * lean.omega_std[1:])
