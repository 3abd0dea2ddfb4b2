"""Zeros of long chains: the pencil of modes and residues against closed forms, clamped chains and mpmath.

Issue 13 item 5: the roots of N(S)'s coefficients are ill-conditioned for long
chains (a collocated chain of 23 equal masses got a CMP-CNMP quartet).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from physzeros.algebra.modal import (
    POLY_MAX_MODES,
    ModalModel,
    _roots,
    numerator_coefficients,
    pencil_S_roots,
)
from physzeros.errors import ModelError

from _exact_reference import mp_roots


def chain(masses, springs):
    """M, K of a free serial chain."""
    n = len(masses)
    K = np.zeros((n, n))
    for i, k in enumerate(springs):
        K[i, i] += k
        K[i + 1, i + 1] += k
        K[i, i + 1] -= k
        K[i + 1, i] -= k
    return np.diag(np.asarray(masses, dtype=float)), K


def match(got, want):
    """Largest relative distance between two multisets of complex numbers, matched by assignment."""
    from scipy.optimize import linear_sum_assignment

    got, want = np.asarray(got, complex), np.asarray(want, complex)
    assert got.shape == want.shape, (got.shape, want.shape)
    C = np.abs(got[:, None] - want[None, :]) / np.maximum(np.abs(want[None, :]), 1e-300)
    i, j = linear_sum_assignment(C)
    return float(C[i, j].max()) if got.size else 0.0


@pytest.mark.parametrize("n", [20, 23, 50, 200])
def test_collocated_equal_chain_matches_the_clamped_chain_in_closed_form(n):
    # force and sensor at mass 1 of n equal masses (1 kg) and springs (1 N/m): the zeros are the
    # modes of the chain with mass 1 held, n - 1 masses fixed-free: omega_j = 2 sin((2j-1) pi / (2(2n-1)))
    M, K = chain(np.ones(n), np.ones(n - 1))
    e = np.eye(n)[0]
    m = ModalModel.from_matrices(M, K, e, e)
    assert m.structure() == ("MMP",) * (n - 1)  # 23 masses gave a CMP-CNMP quartet, 50 gave 17
    zeros = np.sort([z.s.imag for z in m.zeros() if z.s.imag > 0])
    j = np.arange(1, n)
    exact = 2.0 * np.sin((2 * j - 1) * np.pi / (2 * (2 * n - 1)))
    # measured 1.1e-15 (n = 20), 1.6e-15 (50), 4.2e-15 (200) after the bisection of the secular
    # equation (the compressed matrix's eigenvalues alone: 3.6e-12 at 200, eps * max(lambda) on the
    # lowest zero ~ (pi / 2n)^2); 1e-12 leaves room for other BLAS builds
    np.testing.assert_allclose(zeros, exact, rtol=1e-12)
    # the coefficients' roots, the old path, are far off already at 20 masses (4e-5 measured)
    if n == 20:
        mm = m.minimal()
        S = _roots(numerator_coefficients(mm.omegas, mm.residues))
        assert match(S, -(exact**2)) > 1e-7


@settings(max_examples=15, deadline=None)
@given(
    st.integers(2, 200),
    st.integers(0, 10**6),
    st.floats(0.0, 1.0),
)
def test_collocated_chains_have_only_mmp_zeros_interlacing_the_poles(n, seed, where):
    rng = np.random.default_rng(seed)
    masses = rng.uniform(0.1, 10.0, n)
    springs = rng.uniform(0.1, 10.0, n - 1)
    M, K = chain(masses, springs)
    k = min(int(where * n), n - 1)
    e = np.eye(n)[k]
    m = ModalModel.from_matrices(M, K, e, 2.5 * e)  # c a positive multiple of b: collocated
    mm = m.minimal()
    zeros = m.zeros()
    assert all(z.type == "MMP" for z in zeros)
    assert len(zeros) == 2 * (mm.n_modes - 1)
    w = np.sort([z.s.imag for z in zeros if z.s.imag > 0])
    poles = mm.omegas
    # strict interlacing: omega_i < w_i < omega_{i+1} (Cauchy, for the compressed symmetric matrix)
    assert np.all(poles[:-1] < w) and np.all(w < poles[1:])
    # the twin: the zeros of a collocated point pair are the modes of the chain with mass k held
    # (the Rosenbrock pencil of M, K, b, c with b = e_k); each solve is backward stable, and the
    # zeros of this random chain are no worse conditioned than its modes: 1e-8 relative
    keep = np.arange(n) != k
    held = scipy.linalg.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    held = np.sqrt(held[held > 0])
    if mm.n_modes == n:  # no mode cancelled (a node at mass k would remove it from both)
        np.testing.assert_allclose(w, np.sort(held), rtol=1e-8)


def test_signed_residues_of_a_20_mass_chain_match_mpmath():
    # a non-collocated sensor (c = e1 - 0.6 e2 + 0.2 e11): residues of both signs, the QZ path
    rng = np.random.default_rng(1)
    n = 20
    M, K = chain(rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n - 1))
    e = np.eye(n)
    m = ModalModel.from_matrices(M, K, e[0], e[0] - 0.6 * e[1] + 0.2 * e[n // 2]).minimal()
    assert np.any(m.residues < 0) and np.any(m.residues > 0)
    ref = mp_roots(m.omegas, m.residues, 110, maxsteps=500)
    got = m.S_roots()
    # the same modal data in 110 digits: measured 1.2e-14 for the pencil, 1.8e-8 for the
    # coefficients' roots in double; 1e-11 leaves room for other BLAS builds
    assert match(got, ref) < 1e-11
    assert match(_roots(numerator_coefficients(m.omegas, m.residues)), ref) > 1e-10


@settings(max_examples=150, deadline=None)
@given(st.integers(2, 7), st.integers(0, 10**6), st.sampled_from(["plain", "drop", "origin", "one sign"]))
def test_pencil_is_the_twin_of_the_coefficients_for_small_models(n, seed, kind):
    # where the coefficients are accurate (a few well-spread modes), both paths give one answer
    rng = np.random.default_rng(seed)
    omegas = np.sort(rng.uniform(0.5, 10.0, n))
    if np.min(np.diff(omegas)) < 0.3:
        omegas = np.arange(1, n + 1) * 1.5  # keep the modes apart: well-conditioned roots
    residues = rng.uniform(0.2, 2.0, n) * rng.choice([-1.0, 1.0], n)
    if kind == "drop":
        residues[-1] = -np.sum(residues[:-1])  # sum alpha = 0: degree n - 2
        if abs(residues[-1]) < 0.1:
            residues[-1] = 1.0
    elif kind == "origin":
        lam = omegas**2
        residues[-1] = -lam[-1] * np.sum(residues[:-1] / lam[:-1])  # sum alpha_i / lam_i = 0: N(0) = 0
        if abs(residues[-1]) < 0.1:
            residues[-1] = 1.0
    elif kind == "one sign":
        residues = np.abs(residues)
    poly = _roots(numerator_coefficients(omegas, residues))
    pen = pencil_S_roots(omegas, residues)
    assert poly.size == pen.size
    assert np.sum(poly == 0) == np.sum(pen == 0)  # the same origin decision
    # near-double roots lose half the digits in either solver: compare at 1e-6 relative plus an
    # absolute floor at rounding of the largest lambda for roots near 0
    scale = float(np.max(omegas**2))
    from scipy.optimize import linear_sum_assignment

    C = np.abs(poly[:, None] - pen[None, :])
    i, j = linear_sum_assignment(C)
    assert np.all(C[i, j] <= 1e-6 * np.abs(poly[i]) + 1e-10 * scale)


def test_small_models_keep_the_coefficients_path_bit_for_bit():
    # up to POLY_MAX_MODES the shipped three-mode results must not move by one bit
    rng = np.random.default_rng(7)
    for n in range(1, POLY_MAX_MODES + 1):
        om, al = np.sort(rng.uniform(0.5, 10, n)), rng.normal(size=n)
        m = ModalModel(om, al)
        np.testing.assert_array_equal(m.S_roots(), _roots(numerator_coefficients(om, al)))


def test_degree_drop_and_origin_on_a_long_chain():
    n = 30
    M, K = chain(np.linspace(1.0, 2.0, n), np.linspace(3.0, 1.0, n - 1))
    e = np.eye(n)
    # a point force and a point sensor at different masses: residues sum to zero (degree drop)
    # and, on a serial chain, only MMP zeros (docs/theory.md section 4); the
    # degree is n - 1 - (distance between the masses), the zeros those of the held sub-chains
    m = ModalModel.from_matrices(M, K, e[3], e[5])
    assert m.structure() == ("MMP",) * (n - 1 - 2)
    # issue 9's origin model on the long chain: a force between masses 2 and 3, sensed as q2 - q1
    m = ModalModel.from_matrices(M, K, e[2] - e[1], e[1] - e[0])
    assert m.minimal().n_modes > POLY_MAX_MODES  # the pencil path
    assert m.structure().count("ORIGIN") == 1
    assert sum(z.s == 0 for z in m.zeros()) == 2


def test_overflowing_zeros_are_an_error_not_typed():
    # residues near the top of double precision: the pencil's eigenvalues overflow
    om = np.arange(1.0, 7.0)
    al = np.array([1e308, -1e308, 1e308, -1e308, 1e308, -1.7e308])
    with pytest.raises(ModelError, match="not finite"):
        ModalModel(om, al).zeros()


# ------------------------------------------------------------------ rigid-body modes by structure
def _mp_modes(masses, K, dps=60):
    """Eigenvalues of M^-1/2 K M^-1/2 in mpmath: the reference for extreme ratios."""
    import mpmath as mp

    with mp.workdps(dps):
        Mi = mp.diag([1 / mp.sqrt(mp.mpf(float(m))) for m in masses])
        Kmp = mp.matrix([[mp.mpf(float(x)) for x in row] for row in K])
        return np.array(sorted(float(x) for x in mp.eigsy(Mi * Kmp * Mi)[0]))


@pytest.mark.parametrize("ratio", [1e6, 1e9, 1e12, 1e15])
@pytest.mark.parametrize("stiff", ["k23", "k12"])
def test_stiffness_ratios_keep_the_soft_mode(ratio, stiff):
    from physzeros.algebra.chain import ChainSpec, chain_matrices
    from physzeros.algebra.chain_modes import chain_modes

    k12, k23 = (1.0, ratio) if stiff == "k23" else (ratio, 1.0)
    masses = (1.0, 1.5, 2.0)
    spec = ChainSpec(masses=masses, k12=k12, k23=k23, b=(1.0, 0.0, 0.0), c=(1.0, 0.0, 0.0))
    M, K, b, c = chain_matrices(spec)
    m = ModalModel.from_matrices(M, K, b, c)
    lam = _mp_modes(masses, K)
    assert m.omegas[0] == 0.0 and m.omegas[1] > 0.0  # one rigid-body mode, by structure
    # 60-digit reference: the Jacobi SVD of the edge matrix is accurate to a few ulp whatever the
    # spread (measured 1e-16); 1e-13 leaves room. eigh alone was 3e-5 off at 1e12, and a threshold
    # called the mode rigid
    np.testing.assert_allclose(m.omegas[1:] ** 2, lam[1:], rtol=1e-13)
    # the closed form of the sweeps too (it had the same threshold)
    om, _ = chain_modes([masses], k12, k23, 0.0, [b], [c])
    np.testing.assert_allclose(om[0, 1:] ** 2, lam[1:], rtol=1e-13)
    if stiff == "k23" and ratio == 1e12:
        # issue 13's numbers: a mode at 1.134 rad/s and an MMP pair at +-0.5345j (the stiff mode's
        # residue, 3e-25, cancels); the exact limits are sqrt(9/7) and sqrt(2/7) for a rigid k23
        assert m.omegas[1] == pytest.approx(np.sqrt(9 / 7), rel=1e-12)
        assert m.structure() == ("MMP",)
        (z,) = [z.s.imag for z in m.zeros() if z.s.imag > 0]
        # the zero is the mode of masses 2 and 3 with mass 1 held (60-digit reference)
        held = _mp_modes(masses[1:], K[1:, 1:])
        assert z == pytest.approx(np.sqrt(held[0]), rel=1e-12)
        assert z == pytest.approx(0.5345, abs=5e-5)


def test_tiny_masses_keep_their_modes():
    masses = np.array([1e-10, 1.5, 2.0])
    M, K = chain(masses, [1.0, 1.0])
    e = np.eye(3)
    m = ModalModel.from_matrices(M, K, e[1], e[1])
    lam = _mp_modes(masses, K)
    assert m.omegas[0] == 0.0
    np.testing.assert_allclose(m.omegas[1:] ** 2, lam[1:], rtol=1e-13)  # as above


def test_the_accurate_path_is_the_twin_of_eigh(monkeypatch):
    # where eigh is accurate (moderate spreads), the Jacobi-SVD path gives the same modes
    import physzeros.algebra.modal as modal

    rng = np.random.default_rng(3)
    for n in (2, 3, 5, 12):
        masses = rng.uniform(0.5, 3.0, n)
        M, K = chain(masses, rng.uniform(1.0, 50.0, n - 1))
        K[0, 0] += 0.0 if n % 2 else 7.0  # a spring to ground on even n: no rigid-body mode
        b, c = rng.normal(size=n), rng.normal(size=n)
        fast = ModalModel.from_matrices(M, K, b, c)
        monkeypatch.setattr(modal, "EIGH_MAX_SPREAD", 1.0)  # force the SVD path
        slow = ModalModel.from_matrices(M, K, b, c)
        monkeypatch.undo()
        assert (fast.omegas == 0).sum() == (slow.omegas == 0).sum() == (1 if n % 2 else 0)
        # both backward stable on a spread below 1e3: 1e-12 relative on omega, residues to
        # rounding of the largest
        np.testing.assert_allclose(slow.omegas, fast.omegas, rtol=1e-12)
        np.testing.assert_allclose(slow.residues, fast.residues, rtol=1e-9, atol=1e-12 * np.max(np.abs(fast.residues)))


def test_rigid_modes_counted_by_connectivity():
    from physzeros.algebra.modal import spring_network

    # two separate free chains: two rigid-body modes; a spring to ground on one: one
    M = np.eye(4)
    K = np.zeros((4, 4))
    K[:2, :2] = [[3.0, -3.0], [-3.0, 3.0]]
    K[2:, 2:] = [[1e12, -1e12], [-1e12, 1e12]]
    m = ModalModel.from_matrices(M, K, [1.0, 0, 1.0, 0], [1.0, 0, 0, 1.0])
    assert (m.omegas == 0).sum() == 2
    # a soft spring to ground, 1e-18 of the stiffest spring: still a mode, not rigid (what counts is
    # its size next to its own DoF's diagonal, 3e-7 here, against NETWORK_RTOL = 1e-12)
    K[0, 0] += 1e-6
    m = ModalModel.from_matrices(M, K, [1.0, 0, 1.0, 0], [1.0, 0, 0, 1.0])
    assert (m.omegas == 0).sum() == 1
    lam = _mp_modes(np.ones(4), K)
    np.testing.assert_allclose(m.omegas[1:] ** 2, lam[1:], rtol=1e-12)
    # a K with a positive off-diagonal is not a spring network: the threshold decides
    assert spring_network(np.array([[1.0, 0.5], [0.5, 1.0]])) is None


def test_non_finite_matrices_are_an_error():
    for bad in (np.inf, np.nan):
        with pytest.raises(ModelError, match="NaN or infinite"):
            ModalModel.from_matrices(np.eye(2), np.array([[bad, -1.0], [-1.0, 1.0]]), [1, 0], [1, 0])
    with pytest.raises(ModelError, match="overflow"):
        ModalModel.from_matrices(np.eye(2), np.array([[1e308, -1e308], [-1e308, 1e308]]), [1, 0], [1, 0])
    with pytest.raises(ModelError, match="overflow"):
        ModalModel.from_matrices(np.eye(2), np.array([[1.0, -1.0], [-1.0, 1.0]]), [1e200, 0], [1e200, 0])


def test_loops_of_springs_keep_the_soft_modes():
    # 4 masses, 5 springs (loops: more springs than DoFs), a spread of 1e13 between springs
    import mpmath as mp

    masses = (1.0, 2.0, 3.0, 4.0)
    springs = [(0, 1, 1.0), (1, 2, 1e10), (2, 3, 3.0), (0, 3, 2.0), (0, 2, 1e-3)]
    K = np.zeros((4, 4))
    with mp.workdps(60):
        Km = mp.zeros(4, 4)
        for i, j, k in springs:
            K[i, i] += k
            K[j, j] += k
            K[i, j] -= k
            K[j, i] -= k
            km = mp.mpf(k)
            Km[i, i] += km
            Km[j, j] += km
            Km[i, j] -= km
            Km[j, i] -= km
        Mi = mp.diag([1 / mp.sqrt(mp.mpf(m)) for m in masses])
        lam = np.array(sorted(float(x) for x in mp.eigsy(Mi * Km * Mi)[0]))
    m = ModalModel.from_matrices(np.diag(masses), K, np.eye(4)[0], np.eye(4)[1])
    assert (m.omegas == 0).sum() == 1
    # the reference from the springs themselves (K's float diagonal carries 1e-6 N/m of rounding);
    # row-pivoted Jacobi SVD: measured 5e-12 on the softest (eigh: about 1e-6)
    np.testing.assert_allclose(m.omegas[1:] ** 2, lam[1:], rtol=1e-10)


def test_collocated_zeros_stay_mmp_at_extreme_ratios():
    # found by fuzzing: c = b on a 27-mass chain with springs from 2e-4 to 8e11 N/m; the compressed
    # matrix's eigenvalues alone gave an RMP-RNMP pair on this collocated pair (a root rounded to
    # the wrong side of its interval); the bisection keeps each root inside its interval
    masses = [
        0.7275922409683081, 1.3136905558231633, 0.9853597245659427, 0.6791691111762078, 0.9197154362978979,
        0.6829878032829755, 0.5732693491052586, 0.9659595590947068, 1.5418608470162083, 1.254720971825925,
        1.6359364350292567, 1.369810029287035, 0.9074371583676483, 1.1361647905700485, 1.9122981358870306,
        1.6853315836054625, 1.7374604865165324, 1.281509358398914, 1.4113578545342758, 1.3228538059463362,
        1.1796924803431172, 0.5769625490613919, 1.459659360520216, 1.7766344091872757, 1.1742137620511806,
        0.6563908873399307, 1.6520760883070895
    ]
    springs = [
        8.594361679507891, 9.798747910182176, 26685714.137417443, 7.092994303238524, 8688129.480643889,
        9.785987305166426, 4.68787507494432, 4.243582414435392, 6.413198770515073, 834689178767.008,
        579791.3799581816, 3720.1520368714623, 1.5409524587571957, 9.870651341119668, 7.016734545635825,
        0.016839136998676757, 5.068858425897199, 1.1467319286861868e-06, 5.448272094462119,
        540029211619.99493, 5609853.358583657, 4.533604737651862e-06, 7.298224884512227, 519286.9274281365,
        0.00020763064432567806, 3.2434529660337654
    ]
    b = np.array([
        -2.8628193585215564, 0.0, 0.0, 1.5138896213177766, 0.0, 0.7970845290493281, 0.0, 0.0,
        0.6569422433961492, 0.0, 0.8717740557204448, 0.0, -0.003492895215219288, 0.1689526521181315, 0.0,
        0.784039082374962, 0.6813490658768226, 0.0, 1.0340676755959737, 0.0, 0.0, 0.0, -0.23892456691695452,
        0.0, 0.0, -0.12812938930070827, 0.0
    ])
    M, K = chain(masses, springs)
    m = ModalModel.from_matrices(M, K, b, b)
    mm = m.minimal()
    assert mm.n_modes > POLY_MAX_MODES and all(z.type == "MMP" for z in m.zeros())
    w = np.sort([z.s.imag for z in m.zeros() if z.s.imag > 0])
    assert np.all(mm.omegas[:-1] < w) and np.all(w < mm.omegas[1:])
