"""Tests of physzeros.identify.discrete (the integrators' exact maps) and physzeros.identify."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
import scipy.linalg

from physzeros.identify import discrete
from physzeros.cores import one_blas_thread
from physzeros.errors import IdentificationError, IdentificationWarning, InputError
from physzeros.identify import Identification, identify
from physzeros.algebra.modal import ModalModel
from physzeros.identify.subspace import r_factor

INTEGRATORS = ("zoh", "RK4", "Euler", "implicitfast", "implicit")
#: Three-mode chains (rigid body + two flexible), (omegas rad/s, residues, dt s).
CHAINS = {
    "spread": (np.array([0.0, 0.5, 1.0]), np.array([1.0, -0.5, 0.8]), 0.0125),
    "close": (np.array([0.0, 1.8, 2.0]), np.array([0.7, 0.4, -0.3]), 0.01),
    "wide": (np.array([0.0, 0.9, 4.0]), np.array([0.5, -0.6, 0.9]), 0.005),
}


def _input(kind: str, n: int, dt: float, w_max: float, rng) -> np.ndarray:
    t = np.arange(n) * dt
    if kind == "pulse":
        u = np.zeros(n)
        u[0] = 1.0
        return u
    if kind == "step":
        return np.ones(n)
    if kind == "random":
        return rng.standard_normal(n)
    if kind == "chirp":
        return np.sin(0.75 * w_max * t**2 / t[-1])
    if kind == "multisine":
        return sum(np.sin(w * t + rng.uniform(0, 2 * np.pi)) for w in np.linspace(0.1, 2.0, 9) * w_max)
    raise AssertionError(kind)


def _record(omegas, residues, dt, *, integrator="zoh", kind="pulse", periods=2.0, rng=None):
    rng = np.random.default_rng(0) if rng is None else rng
    w_low = omegas[omegas > 0].min()
    n = int(np.ceil(periods * 2 * np.pi / w_low / dt))
    u = _input(kind, n, dt, omegas.max(), rng)
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator=integrator)
    return u, y


def assert_modes_match(res: Identification, omegas, residues, *, omega_rtol=1e-9, residue_atol_rel=1e-8):
    """Frequencies to omega_rtol relative, residues to residue_atol_rel of max|residue|."""
    m = res.model
    assert m.n_modes == len(omegas), f"found {m.n_modes} modes {m.omegas}, expected {len(omegas)} {omegas}"
    scale = np.where(np.asarray(omegas) > 0, omegas, 1.0)
    e_om = np.abs(m.omegas - omegas) / scale
    e_al = np.abs(m.residues - residues) / np.max(np.abs(residues))
    assert np.all(e_om <= omega_rtol), f"omega errors {e_om} > {omega_rtol}: {m.omegas} vs {omegas}"
    assert np.all(e_al <= residue_atol_rel), f"residue errors {e_al} > {residue_atol_rel}: {m.residues} vs {residues}"


def assert_zeros_match(got, want, *, rtol):
    """Zeros matched in sorted order (both are sorted by magnitude, then real, then imaginary part)."""
    assert len(got) == len(want), f"{len(got)} zeros {got} vs {len(want)} {want}"
    for a, b in zip(got, want):
        assert a.type == b.type, f"zero types differ: {a} vs {b}"
        assert abs(a.s - b.s) <= rtol * abs(b.s), f"zero {a.s} vs {b.s}: relative error {abs(a.s - b.s) / abs(b.s):.3g}"


# ---------------------------------------------------------------- discrete.py
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_recursion_matches_state_space_loop(integrator):
    rng = np.random.default_rng(1)
    u = rng.standard_normal(2000)
    omegas = np.array([0.0, 0.2, 1.0, 3.0])
    dt = 0.01
    fast = discrete.mode_responses(omegas, u, dt, integrator=integrator)
    slow = discrete.mode_responses_statespace(omegas, u, dt, integrator=integrator)
    # both accumulate ~eps per step over 2000 steps (a random walk, ~1e-14); the
    # rigid-body double integrator grows the error like N^1.5 eps (~2e-12 here)
    err = np.abs(fast - slow).max(axis=1) / np.abs(slow).max(axis=1)
    assert np.all(err[1:] < 1e-13), err
    assert err[0] < 2e-12, err


def test_zoh_map_is_the_matrix_exponential():
    w, dt = 0.7, 0.03
    A = np.array([[0.0, 1.0], [-w * w, 0.0]])
    aug = scipy.linalg.expm(np.block([[A, np.array([[0.0], [1.0]])], [np.zeros((1, 3))]]) * dt)
    Ad, Bd = discrete.mode_matrices([w], dt, integrator="zoh")
    # expm and the closed form agree to a few ulp of entries of size ~1
    np.testing.assert_allclose(Ad[0], aug[:2, :2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(Bd[0], aug[:2, 2], rtol=0, atol=1e-17)


def test_rk4_map_is_the_polynomial_of_dt_A():
    w, dt = 1.3, 0.2
    A = np.array([[0.0, 1.0], [-w * w, 0.0]])
    Z = dt * A
    R = np.eye(2) + Z + Z @ Z / 2 + Z @ Z @ Z / 6 + Z @ Z @ Z @ Z / 24
    Bd = dt * (np.eye(2) + Z / 2 + Z @ Z / 6 + Z @ Z @ Z / 24) @ np.array([0.0, 1.0])
    Ad_, Bd_ = discrete.mode_matrices([w], dt, integrator="RK4")
    np.testing.assert_allclose(Ad_[0], R, rtol=0, atol=1e-15)  # a few ulp
    np.testing.assert_allclose(Bd_[0], Bd, rtol=0, atol=1e-16)


@pytest.mark.parametrize("integrator", ("zoh", "RK4", "Euler"))
def test_eigenvalue_and_its_inverse(integrator):
    w = np.array([0.3, 1.0, 2.0])
    dt = 0.1
    Ad, _ = discrete.mode_matrices(w, dt, integrator=integrator)
    p = discrete.mode_eigenvalue(w, dt, integrator=integrator)
    for i in range(w.size):
        ev = np.linalg.eigvals(Ad[i])
        assert np.min(np.abs(ev - p[i])) < 1e-14, (ev, p[i])
    back = discrete.omegas_from_angles(np.angle(p), dt, integrator=integrator)
    np.testing.assert_allclose(back, w, rtol=1e-14)  # Newton to the last ulp


@pytest.mark.parametrize("integrator", ("zoh", "RK4", "Euler"))
def test_derivative_matches_central_difference(integrator):
    u = np.random.default_rng(2).standard_normal(800)
    w = np.array([0.0, 0.4, 1.5])
    dt = 0.02
    _, dh = discrete.mode_responses_and_derivatives(w, u, dt, integrator=integrator)
    e = 1e-5
    fd = (
        discrete.mode_responses(w + e, u, dt, integrator=integrator)
        - discrete.mode_responses(np.abs(w - e), u, dt, integrator=integrator)
    ) / (2 * e)
    # central difference: truncation ~e^2 h''' ~ 1e-10 relative, rounding ~eps/e ~ 1e-11
    rel = np.abs(dh[1:] - fd[1:]).max(axis=1) / np.abs(fd[1:]).max(axis=1)
    assert np.all(rel < 1e-7), rel
    assert np.all(dh[0] == 0.0)  # every map is even in omega


def test_discrete_rejects_bad_arguments():
    with pytest.raises(InputError, match="integrator"):
        discrete.mode_responses([1.0], np.ones(4), 0.1, integrator="leapfrog")
    with pytest.raises(InputError, match="dt"):
        discrete.mode_responses([1.0], np.ones(4), -0.1, integrator="zoh")
    with pytest.raises(InputError, match="omega"):
        discrete.mode_responses([100.0], np.ones(4), 0.1, integrator="Euler")


# ----------------------------------------------------------------- identify.py
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("chain", sorted(CHAINS))
def test_pulse_records_to_targets(integrator, chain):
    omegas, residues, dt = CHAINS[chain]
    u, y = _record(omegas, residues, dt, integrator=integrator)
    res = identify(u, y, dt, integrator=integrator)
    assert res.success and res.status == 1, res.message
    assert_modes_match(res, omegas, residues)
    assert_zeros_match(res.zeros(), ModalModel(omegas, residues).zeros(), rtol=1e-8)
    assert res.fit_residual < 1e-10
    assert res.rigid_body and res.n_modes_selected == 3


@pytest.mark.parametrize("kind", ("step", "random", "chirp", "multisine"))
@pytest.mark.parametrize("integrator", ("zoh", "RK4", "Euler"))
def test_other_inputs_to_targets(kind, integrator):
    omegas, residues, dt = CHAINS["spread"]
    u, y = _record(omegas, residues, dt, integrator=integrator, kind=kind)
    res = identify(u, y, dt, integrator=integrator)
    assert_modes_match(res, omegas, residues)


def test_zero_residue_mode_is_not_reported():
    omegas = np.array([0.0, 0.6, 1.0])
    residues = np.array([1.0, 0.0, 0.7])  # the 0.6 rad/s mode is invisible
    u, y = _record(omegas, residues, 0.01, integrator="RK4")
    res = identify(u, y, 0.01, integrator="RK4")
    assert_modes_match(res, omegas[[0, 2]], residues[[0, 2]])
    # forcing a third mode: it is found, judged insignificant and rejected
    forced = identify(u, y, 0.01, integrator="RK4", n_modes=3)
    assert forced.model.n_modes == 2
    assert len(forced.rejected) == 1 and "not supported" in forced.rejected[0].reason


def test_no_rigid_body_mode_is_rejected():
    omegas = np.array([0.5, 1.2])
    residues = np.array([0.6, -0.4])
    u, y = _record(omegas, residues, 0.01)
    res = identify(u, y, 0.01)
    assert_modes_match(res, omegas, residues)
    assert not res.rigid_body
    assert any(r.omega == 0.0 for r in res.rejected)


def test_degree_drop_is_preserved():
    omegas = np.array([0.0, 0.5, 1.0])
    residues = np.array([1.0, -3.0, 2.0])  # sum 0: N(S) has degree 1, not 2
    true = ModalModel(omegas, residues)
    assert true.numerator().size == 2
    u, y = _record(omegas, residues, 0.0125)
    res = identify(u, y, 0.0125)
    assert_modes_match(res, omegas, residues)
    total, std = res.model.residues.sum(), np.sqrt(res.covariance[3:, 3:].sum())
    assert abs(total) <= 5 * std, (total, std)  # the sum is zero within its uncertainty
    assert res.numerator().size == 2
    assert res.structure() == true.structure()
    assert res.degree_rtol < 1e-9  # tight: noise-free data


def test_noise_coverage_over_seeds():
    omegas, residues, dt = CHAINS["spread"]
    u, y0 = _record(omegas, residues, dt)
    z = []
    structure_ok = 0
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        y = y0 + rng.standard_normal(y0.size) * np.sqrt(np.mean(y0**2)) * 1e-3  # 60 dB SNR
        res = identify(u, y, dt)
        assert res.model.n_modes == 3, res.order_trials
        z.append(np.abs(res.model.omegas[1:] - omegas[1:]) / res.omega_std[1:])
        z.append(np.abs(res.model.residues - residues) / res.residue_std)
        structure_ok += res.structure() == ModalModel(omegas, residues).structure()
        assert 0.5e-3 < res.noise_std / np.sqrt(np.mean(y0**2)) < 2e-3
    z = np.concatenate(z)
    # Gaussian errors: P(|z| > 4) = 6e-5; allow a few for model nonlinearity
    assert np.mean(z < 4) >= 0.95, np.sort(z)[-5:]
    assert structure_ok == 12


def test_noise_floor_given():
    omegas, residues, dt = CHAINS["spread"]
    u, y0 = _record(omegas, residues, dt)
    sigma = np.sqrt(np.mean(y0**2)) * 1e-3
    y = y0 + np.random.default_rng(7).standard_normal(y0.size) * sigma
    res = identify(u, y, dt, noise_floor=sigma)
    assert res.model.n_modes == 3
    np.testing.assert_allclose(res.model.omegas[1:], omegas[1:], rtol=1e-2)


def test_result_is_frozen_and_read_only():
    omegas, residues, dt = CHAINS["spread"]
    u, y = _record(omegas, residues, dt)
    res = identify(u, y, dt)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.fit_residual = 0.0
    for arr in (res.omega_std, res.residue_std, res.covariance, res.model.omegas):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    # noise-free: the search goes straight to the Hankel rank's order and stops at the
    # precision floor there (the search from one mode up is its tested twin below)
    assert [t.n_modes for t in res.order_trials] == [3]
    assert res.order_trials[-1].fit_residual < 1e-10


# ------------------------------------------------------------------ failures
@pytest.fixture
def good():
    omegas, residues, dt = CHAINS["spread"]
    u, y = _record(omegas, residues, dt)
    return u, y, dt


def test_bad_arguments(good):
    u, y, dt = good
    with pytest.raises(InputError, match="one length"):
        identify(u, y[:-1], dt)
    with pytest.raises(InputError, match="dt"):
        identify(u, y, 0.0)
    with pytest.raises(InputError, match="integrator"):
        identify(u, y, dt, integrator="Verlet")
    with pytest.raises(InputError, match="n_modes"):
        identify(u, y, dt, n_modes=0)
    with pytest.raises(InputError, match="noise_floor"):
        identify(u, y, dt, noise_floor=-1.0)
    with pytest.raises(InputError, match="rigid_body"):
        identify(u, y, dt, rigid_body="yes")


def test_garbage_records(good):
    u, y, dt = good
    bad = y.copy()
    bad[10] = np.nan
    with pytest.raises(IdentificationError, match="non-finite"):
        identify(u, bad, dt)
    with pytest.raises(IdentificationError, match="input u is zero"):
        identify(np.zeros_like(u), y, dt)
    with pytest.raises(IdentificationError, match="output y is zero"):
        identify(u, np.zeros_like(y), dt)
    clipped = np.minimum(y, 0.8 * y.max())
    with pytest.raises(IdentificationError, match="clipped"):
        identify(u, clipped, dt)
    with pytest.raises(IdentificationError, match="too short"):
        identify(u[:10], y[:10], dt)


def test_too_short_for_the_lowest_mode():
    # a soft mode turning through 0.3 periods and no rigid-body mode: unresolvable
    omegas = np.array([0.3, 2.0])
    residues = np.array([1.0, 0.5])
    dt = 0.01
    n = int(0.3 * 2 * np.pi / 0.3 / dt)
    u = np.zeros(n)
    u[0] = 1.0
    y = residues @ discrete.mode_responses(omegas, u, dt, integrator="zoh")
    with pytest.raises(IdentificationError, match="half a period"):
        identify(u, y, dt, rigid_body=False)


def test_not_from_rest_warns(good):
    u, y, dt = good
    with pytest.warns(IdentificationWarning, match="rest"):
        identify(u, y + 0.01 * np.abs(y).max() * (np.arange(y.size) == 0), dt)


def test_mujoco_record():
    from physzeros.algebra import chain
    from physzeros.physics import build, simulate
    import mujoco

    residues = np.array([1.0, -0.4, 0.6])
    spec = chain.design_chain(eta=0.6, omega_v=2.0, residues=residues, integrator="RK4", timestep=0.01)
    model = mujoco.MjModel.from_xml_string(build.to_xml(spec))
    n = int(np.ceil(2 * 2 * np.pi / 1.2 / model.opt.timestep))
    u = np.zeros(n)
    u[0] = 1.0
    rec = simulate.simulate(model, u)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = identify(rec.u, rec.y, rec.dt, integrator=rec.integrator)
    # design_chain rounds its MJCF numbers: the written chain matches the request to ~1e-12
    assert_modes_match(res, np.array([0.0, 1.2, 2.0]), residues, omega_rtol=1e-9, residue_atol_rel=1e-8)


# ------------------------------------------------------- fast paths and their twins
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_lean_coefficients_are_mode_coefficients_bit_for_bit(integrator):
    # the same operations in the same order, without the 2x2 matrices; complex
    # arguments too (the complex-step derivative runs through them)
    w = np.array([0.0, 1e-3, 0.2, 1.0, 3.0]) + 1j * 1e-30 * np.array([1.0, 1.0, 1.0, 1.0, 3.0])
    b, _ = discrete.mode_coefficients(w, 0.01, integrator=integrator)
    b1, b2 = discrete._b_coefficients(w, 0.01, discrete.canonical_integrator(integrator))
    np.testing.assert_array_equal(b1, b[:, 1])
    np.testing.assert_array_equal(b2, b[:, 2])


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("head", [1, 3, 16])
def test_free_tail_matches_the_recursion(integrator, head):
    # a force that ends after `head` steps: powers of the pole after it (the fast
    # path) against the blocked recursion of all poles (its twin) and the state-space loop
    u = np.zeros(1500)
    u[:head] = np.random.default_rng(head).standard_normal(head)
    omegas = np.array([0.0, 0.2, 1.0, 3.0])
    dt = 0.01
    h, dh = discrete._responses(omegas, u, dt, integrator, derivatives=True)
    h0, dh0 = discrete._responses(omegas, u, dt, integrator, derivatives=True, closed_form=False)
    slow = discrete.mode_responses_statespace(omegas, u, dt, integrator=integrator)
    rel = lambda a, b: np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)  # noqa: E731
    # both make the same multiplications by p after the head: rounding level apart;
    # the derivative's j p^(j-1) g_m sums in another order (~1e-15 each, 1500 steps)
    assert np.all(rel(h, h0) < 1e-14), rel(h, h0)
    assert np.all(rel(dh[1:], dh0[1:]) < 1e-13), rel(dh[1:], dh0[1:])
    assert np.all(rel(h, slow)[1:] < 1e-13), rel(h, slow)
    np.testing.assert_array_equal(h[0], h0[0])  # the rigid-body mode runs the real recursion either way


def test_r_factor_is_numpys_qr():
    A = np.random.default_rng(3).standard_normal((480, 34))
    R = np.linalg.qr(A, mode="r")
    # one LAPACK routine (dgeqrf) either way; only the memory order of the input differs
    np.testing.assert_allclose(r_factor(A), R, rtol=0, atol=1e-13 * np.abs(R).max())
    # the blocked QR (dgeqrt): the same Householder reflections (the same signs) applied in another
    # order, so the same triangle to rounding
    for B in (A, A[:120, :76 - 42], np.random.default_rng(4).standard_normal((180, 76))):
        R = np.linalg.qr(B, mode="r")
        np.testing.assert_allclose(r_factor(B, blocked=True), R, rtol=0, atol=1e-13 * np.abs(R).max())


def test_one_blas_thread_nests_and_restores():
    from threadpoolctl import threadpool_info

    guard = one_blas_thread
    before = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    with guard:
        with guard:
            assert all(i["num_threads"] == 1 for i in threadpool_info() if i["user_api"] == "blas")
        assert all(i["num_threads"] == 1 for i in threadpool_info() if i["user_api"] == "blas")
    assert [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"] == before


def test_short_free_response_takes_fewer_rows():
    # omega_max dt = 0.3 and 2 periods of the slowest mode: 63 samples, too few for
    # the 16 Hankel rows sized for max_modes = 6 (they need 72); the start now takes
    # the rows the free response allows
    omegas, residues = np.array([0.0, 2.0, 3.0]), np.array([1.0, -0.5, 0.8])
    dt = 0.3 / omegas.max()
    u, y = _record(omegas, residues, dt, integrator="RK4")
    assert u.size < 4 * (16 + 2)
    res = identify(u, y, dt, integrator="RK4")
    assert_modes_match(res, omegas, residues)


def identify_module():
    import importlib

    return importlib.import_module("physzeros.identify")  # the package re-exports the function under this name


def test_constant_offset_warns_even_though_it_inflates_the_residual(good):
    # an encoder offset on every sample: the fit's residual grows with it, so the
    # check on y[0] must use the noise seen in the data, not the residual
    u, y, dt = good
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        identify(u, y + 0.04 * np.abs(y).max(), dt)
    messages = [str(w.message) for w in caught if issubclass(w.category, IdentificationWarning)]
    # the offset also keeps the residual dropping with the order: a second, expected warning
    assert any("not start from rest" in m for m in messages), messages


def test_to_dict_carries_the_model_and_its_standard_errors(good):
    u, y, dt = good
    ident = identify(u, y, dt)
    d = ident.to_dict()
    np.testing.assert_array_equal([m["omega"] for m in d["modes"]], ident.model.omegas)
    np.testing.assert_array_equal([m["residue_std"] for m in d["modes"]], ident.residue_std)
    assert d["structure"] == list(ident.structure()) and len(d["zeros"]) == len(ident.zeros())


def test_rk4_angle_inversion_stops_at_a_two_cycle_with_the_same_bits():
    # the angles of the subspace start of 3-mass records at omega dt <= 0.45: some alternate between two
    # neighbouring floats for ever, so the slow twin runs its 40 iterations; the fast one must return the
    # very float that the 40th iteration does
    th = np.random.default_rng(5).uniform(1e-3, 0.45, (400, 3))
    cycled = 0
    for row in th:
        fast = discrete._newton_rk4(row, discrete._X_MAX_RK4)
        slow = discrete._newton_rk4(row, discrete._X_MAX_RK4, cycles=False)
        np.testing.assert_array_equal(fast, slow)
        calls = []
        x = row.copy()
        for _ in range(discrete._NEWTON_RK4):  # count the rows the slow twin iterates to the end
            calls.append(x)
            x2 = x * x
            re, im = 1.0 - x2 / 2.0 + x2 * x2 / 24.0, x - x2 * x / 6.0
            d = (re * (1.0 - x2 / 2.0) - im * (-x + x2 * x / 6.0)) / (re * re + im * im)
            step = (discrete._angle_rk4(x) - row) / d
            xn = np.clip(x - step, 0.0, discrete._X_MAX_RK4)
            if np.array_equal(xn, x) or np.all(np.abs(step) <= 1e-16 * np.maximum(np.abs(xn), 1e-300)):
                break
            x = xn
        else:
            cycled += 1
    assert cycled >= 20, cycled  # the case the shortcut is for does occur in this sample


def test_direct_dgelsd_is_numpys_lstsq_bit_for_bit():
    from physzeros.identify.fit import _lstsq, _solve

    rng = np.random.default_rng(11)
    for m, n in ((16, 1), (88, 3), (88, 5), (301, 7), (2500, 6)):
        A = rng.standard_normal((m, n)) * np.logspace(0, -9, n)  # graded columns, as mode responses are
        b = rng.standard_normal(m)
        np.testing.assert_array_equal(_lstsq(A, b), np.linalg.lstsq(A, b, rcond=None)[0])
        A[:, -1] = A[:, 0]  # rank-deficient: the same cutoff drops the same singular value
        np.testing.assert_array_equal(_lstsq(A, b), np.linalg.lstsq(A, b, rcond=None)[0])
        a, r = _solve(A, b)
        a0, r0 = _solve(A, b, lstsq=lambda M, v: np.linalg.lstsq(M, v, rcond=None)[0])
        np.testing.assert_array_equal(a, a0)
        np.testing.assert_array_equal(r, r0)
    with pytest.raises(np.linalg.LinAlgError):
        _lstsq(np.full((8, 2), np.nan), np.ones(8))  # numpy refuses it too


def test_one_blas_thread_leaves_blas_alone_where_it_is_on_one_thread_and_limits_it_where_not():
    from threadpoolctl import threadpool_info, threadpool_limits

    def counts():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    guard = one_blas_thread
    with guard:
        pass  # the controller built
    with threadpool_limits(limits=1, user_api="blas"):
        with guard:
            assert guard._limiter is None and all(n == 1 for n in counts())
        assert all(n == 1 for n in counts())
    with threadpool_limits(limits=2, user_api="blas"):  # (a one-core machine may keep 1)
        inside = counts()
        with guard:
            assert (guard._limiter is not None) == any(n != 1 for n in inside)
            assert all(n == 1 for n in counts())
        assert counts() == inside
