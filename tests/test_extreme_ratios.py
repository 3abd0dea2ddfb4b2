"""Chains with mass and stiffness ratios up to 1e12: zeros against an exact reference (issue 13).

The reference (tests/_exact_reference.py) is the adjugate numerator
c adj(K + S M) b in exact rationals, its roots by mpmath at 50 digits: it
shares no step with the package (no eigen-solve, no modes, no residues).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _exact_reference import chain_MK, exact_S_roots, match_zeros
from physzeros.algebra.modal import ModalModel, S_root_errors
from physzeros.errors import ModelError

#: Zeros agree with the exact roots to RTOL relative plus ATOL_ULPS ulp of the
#: largest omega^2. Why: the residues are accurate to a few ulp of their own
#: rounding scale, which for a 1e-12 kg mass beside 1 kg ones is 1e6 times a
#: soft mode's share of it (measured worst 4e-10 relative at ratios to 1e12);
#: a root near S = 0 inherits the modes' absolute error, a few ulp of max omega^2.
RTOL = 1e-7
ATOL_ULPS = 256
#: An exact root the package leaves out must sit this close to a pole it calls
#: cancelled: a cancelled mode is zero to rounding (its zero on its pole to
#: ~1e-16) or its zero is within PAIR_RTOL = 1e-13 of its pole.
CANCEL_RTOL = 1e-9


def _model(masses, springs, b, c):
    Mx, Kx = chain_MK(masses, springs)
    M, K = np.array(Mx, dtype=float), np.array(Kx, dtype=float)
    return ModalModel.from_matrices(M, K, b, c), (Mx, Kx)


def _gone(model) -> list[float]:
    """Frequencies of the modes the minimal form does not have: cancelled, and merged into an equal one."""
    left = list(model.omegas)
    for w in model.minimal().omegas:
        left.pop(int(np.argmin([abs(x - w) for x in left])))
    return left


def _assert_matches_exact(model, exact_MK, b, c):
    Mx, Kx = exact_MK
    exact = exact_S_roots(Mx, Kx, b, c)
    S = model.S_roots()
    mm = model.minimal()
    # each root to its own first-order rounding bound (S_root_errors, times 8 for the bound's own
    # first-order neglect), plus RTOL and a few ulp of the largest omega^2
    bound = 8.0 * S_root_errors(mm.omegas, mm.residues, mm.residue_errors, S)
    atol = ATOL_ULPS * np.finfo(float).eps * float(np.max(model.omegas)) ** 2
    msg = match_zeros(S, exact, _gone(model), rtol=RTOL, atol=atol + bound, cancel_rtol=CANCEL_RTOL)
    assert msg is None, msg


def _assert_collocated_structure(model):
    """Only MMP zeros, one pair strictly between each two poles of the minimal form."""
    zeros = model.zeros()
    assert all(z.type == "MMP" for z in zeros), [z.type for z in zeros]
    w = np.sort([z.s.imag for z in zeros if z.s.imag > 0])
    p = model.minimal().omegas
    assert len(w) == len(p) - 1
    assert np.all(p[:-1] < w) and np.all(w < p[1:]), (w, p)


# ------------------------------------------------------------------ the case
@pytest.mark.parametrize("light", [1e-10, 1e-12])
@pytest.mark.parametrize("where", [0, 1, 2])
def test_collocated_on_a_light_mass_keeps_its_zeros(light, where):
    # before: the stiff local mode's residue (1/light) made the soft modes' residues (~0.4) look like
    # rounding of the largest, and the chain had "no zeros"
    masses = [1.0, 1.5, 2.0]
    masses[where] = light
    b = np.eye(3)[where]
    model, exact = _model(masses, [1.0, 2.0], b, b)
    # the zeros of a collocated point pair are the modes of the chain with that mass held
    keep = [i for i in range(3) if i != where]
    M, K = np.diag(masses), np.array(chain_MK(masses, [1.0, 2.0])[1], dtype=float)
    held = np.sort(np.linalg.eigvals(np.linalg.solve(M[np.ix_(keep, keep)], K[np.ix_(keep, keep)])).real)
    if where == 1:
        # the light middle mass: the soft mode leaves it still (its residue is zero to rounding),
        # so that mode cancels and one zero pair is left, at the held chain's other mode
        assert model.minimal().n_modes == 2
        # sqrt(k_series / m_ends) = 1, less O(light) from the light mass's own motion
        np.testing.assert_allclose(model.cancelled_omegas(), [1.0], rtol=100 * light)
    else:
        assert model.minimal().n_modes == 3
        w = np.sort([z.s.imag for z in model.zeros() if z.s.imag > 0])
        np.testing.assert_allclose(w**2, held, rtol=1e-8)  # eigenvalues of a 2x2 held chain: well conditioned
    _assert_collocated_structure(model)
    _assert_matches_exact(model, exact, b, b)


def test_collocated_on_a_light_mass_through_mjcf(tmp_path):
    from physzeros.algebra.chain import ChainSpec
    from physzeros.physics.analysis import analyze
    from physzeros.physics.build import to_xml

    spec = ChainSpec(masses=(1e-10, 1.5, 2.0), k12=1.0, k23=2.0, b=(1.0, 0.0, 0.0), c=(1.0, 0.0, 0.0))
    path = tmp_path / "light.xml"
    path.write_text(to_xml(spec))
    a = analyze(path)
    _assert_collocated_structure(a.modal)
    # held mass 1: masses (1.5, 2) on k12 to ground and k23: 3 S^2 - 9 S + 2 = 0
    w2 = np.sort([z.s.imag**2 for z in a.modal.zeros() if z.s.imag > 0])
    np.testing.assert_allclose(w2, [(9 - np.sqrt(57)) / 6, (9 + np.sqrt(57)) / 6], rtol=1e-9)  # MuJoCo's K: FD, 1e-10
    assert a.to_dict()["cancelled_omegas"] == []


# ------------------------------------------------------------------ ratios on every parameter
_RATIOS = [1e-12, 1e-6, 1e6, 1e12]


@pytest.mark.parametrize("ratio", _RATIOS)
@pytest.mark.parametrize("param", ["m1", "m2", "m3", "k12", "k23"])
@pytest.mark.parametrize("sensor", ["collocated", "neighbour", "mixed"])
def test_extreme_ratio_against_the_exact_zeros(ratio, param, sensor):
    masses, springs = [1.0, 1.5, 2.0], [1.0, 2.0]
    if param[0] == "m":
        masses[int(param[1]) - 1] *= ratio
    else:
        springs[int(param[2]) - 2] *= ratio
    b = np.array([1.0, 0.0, 0.0])
    c = {"collocated": 2.0 * b, "neighbour": np.array([0.0, 1.0, 0.0]), "mixed": np.array([1.0, -0.6, 0.2])}[sensor]
    model, exact = _model(masses, springs, b, c)
    _assert_matches_exact(model, exact, b, c)
    if sensor == "collocated":
        _assert_collocated_structure(model)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(2, 5),
    st.integers(0, 10**6),
    st.sampled_from(["log-uniform", "one-extreme"]),
)
def test_collocated_chains_of_any_ratio_have_interlacing_mmp_zeros_or_refuse(n, seed, draw):
    rng = np.random.default_rng(seed)
    if draw == "log-uniform":  # every parameter within 1e6 of 1: ratios up to 1e12 between them
        masses, springs = 10.0 ** rng.uniform(-6, 6, n), 10.0 ** rng.uniform(-6, 6, n - 1)
    else:  # O(1), one parameter at 1e-12 or 1e12 of the rest
        masses, springs = rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n - 1)
        v = np.concatenate([masses, springs])
        v[rng.integers(v.size)] *= rng.choice([1e-12, 1e12])
        masses, springs = v[:n], v[n:]
    b = np.eye(n)[int(rng.integers(n))]
    try:
        model, exact = _model(masses, springs, b, 1.5 * b)
        _assert_collocated_structure(model)
    except ModelError as exc:  # a clear refusal is allowed; "no zeros" or an NMP zero never is
        assert "double precision" in str(exc)
        return
    _assert_matches_exact(model, exact, b, 1.5 * b)


# ------------------------------------------------------------------ the rules themselves
def test_models_without_scales_keep_the_relative_rule():
    # the numbers typed in by hand (an identified model has no mode shapes): the fallback
    # cancels below 1e-10 of the largest residue, as documented
    m = ModalModel([0.0, 1.5275252316519468, 1e5], [0.2857142857142857, 0.38095238095238093, 1e10])
    assert m.residue_scales is None
    assert m.minimal().n_modes == 1
    # with the scales its mode shapes give, the soft modes stay
    masses = [1e-10, 1.5, 2.0]
    b = np.eye(3)[0]
    model, _ = _model(masses, [1.0, 2.0], b, b)
    assert model.minimal().n_modes == 3
    # the soft modes' residues against their own scales: 1e-6 of them, 1e5 times above the
    # cancellation line (rounding); against the largest residue they were 4e-11
    ratio = model.residues / model.residue_scales
    assert np.all(ratio[:2] > 1e-6) and np.all(ratio[:2] < 1e-5)
    assert np.all(model.residues[:2] / model.residues.max() < 1e-10)


def test_a_symmetric_cancellation_is_still_a_cancellation():
    # equal end masses, equal springs, driven and sensed in the middle: the antisymmetric mode
    # (omega = 1 rad/s) leaves mass 2 still, its residue is zero to rounding and cancels
    b = np.eye(3)[1]
    model, exact = _model([1.0, 1e-8, 1.0], [1.0, 1.0], b, b)
    # omega = sqrt(k / m1) = 1 exactly; the Jacobi SVD path at a mass ratio of 1e8 gives it to 1.3e-12
    np.testing.assert_allclose(model.cancelled_omegas(), [1.0], rtol=1e-10)
    _assert_matches_exact(model, exact, b, b)


def test_close_modes_that_leave_the_decision_open_are_refused():
    # rounding of a residue (given here: 1e-8) beyond 1e-10 of its scale, as close modes make it, and
    # the residue within it of zero; a residue of 4e-8 would put its zero 1e-8 from its pole, kept:
    # the answer depends on rounding, so a ModelError
    om, al = [0.0, 1.0, 1.1, 3.0], [1.0, 0.5, 1e-13, 0.3]
    scales, errors = [1.0, 1.0, 1.0, 1.0], [1e-16, 1e-8, 1e-8, 1e-16]
    with pytest.raises(ModelError, match="cannot decide whether the mode at 1.1 rad/s cancels"):
        ModalModel(om, al, scales, errors).minimal()
    # the same mode with a clear residue is kept
    assert ModalModel(om, [1.0, 0.5, 0.2, 0.3], scales, errors).minimal().n_modes == 4


def test_a_weak_spring_both_rows_need_is_a_spring():
    # 8e-13 N/m between two pairs of 1 N/m: one soft mode, not a second rigid body
    masses, springs = [1.0, 1.0, 1.0, 1.0], [1.0, 8e-13, 1.0]
    b = np.eye(4)[0]
    model, exact = _model(masses, springs, b, b)
    assert int(np.sum(model.omegas == 0.0)) == 1
    np.testing.assert_allclose(model.omegas[1] ** 2, 8e-13, rtol=1e-9)  # k (1/2 + 1/2) / 1 kg pairs: 2k/2 = k
    _assert_collocated_structure(model)
    _assert_matches_exact(model, exact, b, b)


def test_a_coupling_below_resolution_that_decides_the_rigid_bodies_is_refused():
    # a -1e-20 entry between two free pairs whose rows it does not explain: one body or two cannot
    # be told in double precision
    K = np.array([[1.0, -1.0, 0.0, 0.0], [-1.0, 1.0, -1e-20, 0.0], [0.0, -1e-20, 1.0, -1.0], [0.0, 0.0, -1.0, 1.0]])
    with pytest.raises(ModelError, match="cannot be decided"):
        ModalModel.from_matrices(np.eye(4), K, np.eye(4)[0], np.eye(4)[0])


def test_a_soft_mode_far_below_the_stiff_one_does_not_merge_with_the_rigid_body():
    # omega 1e-5 rad/s beside 1e6 rad/s: within 1e-10 of the largest, but not equal to 0
    masses, springs = [1.0, 1.0, 1e-12], [1e-10, 1.0]
    b = np.eye(3)[0]
    model, exact = _model(masses, springs, b, b)
    mm = model.minimal()
    assert mm.omegas[0] == 0.0
    np.testing.assert_allclose(mm.omegas[1], np.sqrt(2e-10), rtol=1e-9)  # k (1/m1 + 1/(m2 + m3)), m3 ~ 0
    _assert_collocated_structure(model)
    _assert_matches_exact(model, exact, b, b)


# ------------------------------------------------------------------ sweeps carry the same scales
def test_sweep_rows_of_a_light_mass_chain_keep_their_zeros():
    from physzeros.algebra.chain import ChainSpec, chain_matrices
    from physzeros.algebra.chain_modes import chain_modes
    from physzeros.studies.analytic import paper_columns

    rows = [((1e-10, 1.5, 2.0), (1, 0, 0), (1, 0, 0)), ((1.0, 1e-12, 2.0), (1, 0, 0), (0, 1, 0)),
            ((1.0, 2.0, 3.0), (1, 0, 0), (0, 0, 1)), ((1.0, 1.5, 1e12), (0, 1, 0), (0, 1, 0))]
    masses = np.array([r[0] for r in rows])
    b, c = np.array([r[1] for r in rows], float), np.array([r[2] for r in rows], float)
    om, al, sc, er = chain_modes(masses, 1.0, 2.0, 0.0, b, c, rounding=True)
    cols = paper_columns(om, al, residue_scales=sc, residue_errors=er)
    for i, (m, bi, ci) in enumerate(rows):
        model = ModalModel.from_matrices(*chain_matrices(ChainSpec(masses=m, k12=1.0, k23=2.0, b=bi, c=ci)))
        # the closed form's scales are the eigen path's (the same rule, 1/sqrt(m) for the rows of Phi);
        # both solvers' mode shapes agree to rounding of the largest, so 1e-6 of each scale
        np.testing.assert_allclose(sc[i], model.residue_scales, rtol=1e-6)
        want = "+".join(model.structure()) or "none"
        assert cols["structure"][i].as_py() == want, (i, cols["structure"][i], want)
    assert cols["structure"][0].as_py() == "MMP+MMP"  # was "none": no zeros


# ------------------------------------------------------------------ point-to-point on spring trees
from physzeros.algebra.modal import UNDECIDED, spring_tree, tree_S_roots  # noqa: E402


def _chain(masses, springs):
    Mx, Kx = chain_MK(masses, springs)
    return np.array(Mx, dtype=float), np.array(Kx, dtype=float), (Mx, Kx)


def _assert_tree_exact(model, exact_MK, b, c, rtol):
    """The structural roots against the exact ones, to ``rtol`` relative each (no absolute slack)."""
    assert model.structural_roots is not None
    Mx, Kx = exact_MK
    msg = match_zeros(model.S_roots(), exact_S_roots(Mx, Kx, b, c), _gone(model), rtol=rtol, atol=0.0,
                      cancel_rtol=CANCEL_RTOL)
    assert msg is None, msg


def test_tree_numerator_is_the_product_of_the_clamped_sub_networks():
    # the math check: c adj(K + S M) b of a tree is (springs on the path) x det of the sub-networks
    # off it, clamped. Serial m1 -k12- m2 -k23- m3: force 1, sensor 2 leaves m3 on k23 (S = -k23/m3);
    # force 1, sensor 3 leaves nothing (no zeros); collocated on 2 leaves m1 on k12 and m3 on k23
    m, k = [1.0, 1.5, 2.0], [3.0, 5.0]
    M, K, exact = _chain(m, k)
    tree = spring_tree(M, K)
    np.testing.assert_allclose(tree_S_roots(tree, 0, 1).real, [-k[1] / m[2]], rtol=4e-16)
    assert tree_S_roots(tree, 0, 2).size == 0
    np.testing.assert_allclose(np.sort(tree_S_roots(tree, 1, 1).real), np.sort([-k[0] / m[0], -k[1] / m[2]]), rtol=4e-16)
    # a star (hub 0, leaves 1-3, a spring to ground on leaf 3): leaf 1 to leaf 2 leaves leaf 3 clamped
    # to the hub and grounded, S = -(k03 + g3) / m3; the same against the exact adjugate
    ms, ks, g3 = [2.0, 1.0, 3.0, 0.5], [7.0, 11.0, 13.0], 0.25
    Ks = np.zeros((4, 4))
    for leaf, kk in zip((1, 2, 3), ks):
        Ks[np.ix_([0, leaf], [0, leaf])] += kk * np.array([[1.0, -1.0], [-1.0, 1.0]])
    Ks[3, 3] += g3
    star = spring_tree(np.diag(ms), Ks)
    np.testing.assert_allclose(tree_S_roots(star, 1, 2).real, [-(ks[2] + g3) / ms[3]], rtol=4e-16)
    for i, j in [(1, 2), (0, 0), (1, 1), (0, 3), (3, 3)]:
        b, c = np.eye(4)[i], np.eye(4)[j]
        exact_roots = np.sort(exact_S_roots(np.diag(ms).tolist(), Ks.tolist(), b, c).real)
        np.testing.assert_allclose(np.sort(tree_S_roots(star, i, j).real), exact_roots, rtol=1e-14)
    # a loop (the paper's cross spring k13) or a coupled mass matrix is not a tree
    K_loop = K + 0.5 * np.array([[1.0, 0.0, -1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 1.0]])
    assert spring_tree(M, K_loop) is None
    assert spring_tree(M + 0.1 * (np.ones((3, 3)) - np.eye(3)), K) is None


#: Point-to-point chains that gave wrong zeros before (adversarial_extreme.py seeds 0 and 1): a zero
#: missing, spurious, or far from the exact one, as N(S)'s leading coefficients cancel.
_P2P = [
    ([0.7869001483820701, 1.6499910235703514, 1.2190635446441824, 1.3236199086151508, 0.9401123853504252],
     [1184867755547.2058, 0.5685689044186975, 1.7142794706048803, 1.861248385064201], 1, 3),
    ([1.0352566294417016, 1.3525569357252647, 1.2552542086001213, 1.4399938570064368],
     [0.6154200668419284, 1.6546853395496215, 6851034922.447306], 0, 3),
    ([1.0158658788550545, 1.637826540827168e-12, 1.2403649891864987, 1.735847546891105, 1.02776417539619],
     [1.1074339333236458, 0.9095621888997205, 1.5405400005545749, 1.8916182934135701], 0, 2),
    ([1.6394457519668428e-06, 9.112597052982531, 0.00019648223133532],
     [508622.70250938163, 1.9486181376843157e-05], 2, 1),
    ([867.8946185051253, 45.99587795594492, 1.1527121685689983, 1.572150211578303e-06, 391838.4305534462],
     [1.4508097953396704e-06, 2.134982055537719, 0.15126292503377042, 0.001389092434932937], 1, 4),
    ([1.1077546202740118, 1.0559855359203483, 6.990414320888147e-13, 1.8029800752697875],
     [1.0041608957228854, 1.4700366516695254, 1.2757482183517632], 3, 1),
]


@pytest.mark.parametrize("masses, springs, i, j", _P2P)
def test_point_to_point_through_an_extreme_ratio_is_exact(masses, springs, i, j):
    M, K, exact = _chain(masses, springs)
    n = len(masses)
    b, c = np.eye(n)[i], np.eye(n)[j]
    model = ModalModel.from_matrices(M, K, b, c)
    # the clamped sub-networks' frequencies from the Jacobi SVD: a few ulp each (1e-13 leaves room
    # for the ratio of their sizes to the stiffest spring's)
    _assert_tree_exact(model, exact, b, c, rtol=1e-13)
    assert all(z.type == "MMP" for z in model.zeros())
    assert model.undecided() is None


@pytest.mark.parametrize("seed", range(6))
def test_tree_roots_are_the_twin_of_the_pencil_on_well_conditioned_chains(seed):
    # O(1) masses and springs: the pencil of modes and residues is accurate, and the structure's
    # roots agree with it to 1e-12 (both a few ulp of the largest root over the gaps)
    rng = np.random.default_rng(seed)
    n = 2 + seed
    M, K, _ = _chain(rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n - 1))
    tree = spring_tree(M, K)
    from physzeros.algebra.modal import modes_of

    omegas, phi = modes_of(M, K)
    for i in range(n):
        for j in range(n):
            b, c = np.eye(n)[i], np.eye(n)[j]
            plain = ModalModel.from_modes(omegas, phi, b, c)
            assert plain.cancelled_omegas().size == 0  # random masses: nothing cancels
            pencil = np.sort(plain.S_roots().real)
            assert np.all(plain.S_roots().imag == 0)
            tree_roots = np.sort(tree_S_roots(tree, i, j).real)
            np.testing.assert_allclose(tree_roots, pencil, rtol=1e-12)
            # and with_structure keeps the pencil's bits where they agree
            np.testing.assert_array_equal(np.sort(plain.with_structure(tree, b, c).S_roots().real), pencil)


def test_equal_sub_chains_give_double_mmp_roots_not_a_quartet():
    # 23 equal masses, force at mass 6, sensor at mass 18: the sub-chains off the path (masses 1-5
    # clamped at 6, 19-23 clamped at 18) are the same, so every zero is a double MMP root; from the
    # residues they split to +-1e-8j, a CMP-CNMP quartet. Clamped-free chain of N unit masses and
    # springs: S = -4 sin^2((2k - 1) pi / (2 (2N + 1))), k = 1..N
    n = 23
    M, K, _ = _chain(np.ones(n), np.ones(n - 1))
    b, c = np.eye(n)[5], np.eye(n)[17]
    model = ModalModel.from_matrices(M, K, b, c)
    N = 5
    closed = -4.0 * np.sin((2 * np.arange(1, N + 1) - 1) * np.pi / (2 * (2 * N + 1))) ** 2
    np.testing.assert_allclose(np.sort(model.S_roots().real), np.sort(np.repeat(closed, 2)), rtol=1e-13)
    assert model.structure() == ("MMP",) * (2 * N)
    from physzeros.algebra.modal import modes_of

    plain = ModalModel.from_modes(*modes_of(M, K), b, c)  # without the structure: what it fixes
    assert np.any(plain.S_roots().imag != 0)


def test_a_dense_sensor_behind_a_tiny_gear_matches_the_exact_zeros():
    # adversarial_extreme.py seed 1, MJCF 86: gear 1e-12 made every residue ~1e-13 against omega^2
    # up to 4e10, and QZ's backward error (relative to the pencil's norm) erased them: three real
    # pairs instead of one real pair and a quartet. Scaling the residues before QZ fixes it.
    m = [0.6174559362442518, 1.0066223786814699, 1.7765664154515566, 0.7602787031873566, 1.599672278659339]
    k = [15882989717.571764, 1.4593359710790155, 1.0025679799602347, 1.4820248549173631]
    arm = np.array([0.0, 0.0, 6.303719958098722, 0.0, 3.003102556483413e-05])
    Mx, Kx = chain_MK(m, k, armature=arm)
    b = 1e-12 * np.eye(5)[1]
    c = np.array([-0.25464, -0.164093, 0.379566, -0.435794, -0.778691])
    model = ModalModel.from_matrices(np.array(Mx, dtype=float), np.array(Kx, dtype=float), b, c)
    assert model.structural_roots is None and model.undecided() is None
    _assert_matches_exact(model, (Mx, Kx), b, c)
    assert model.structure() == ("CMP-CNMP", "MMP", "MMP")


def test_undecided_zeros_are_refused_by_analyze_and_recorded_by_placement(tmp_path):
    import json

    from physzeros.algebra.chain import ChainSpec
    from physzeros.algebra.placement import scan_placements
    from physzeros.physics.analysis import analyze
    from physzeros.physics.build import to_xml

    # 23 equal masses, force at mass 1, sensor q10 - q1: a double root at S = -3 that the residues
    # split into -3 +- 1e-8j; no structure decides a relative sensor, and the bound is 4e-5
    n = 23
    M, K, _ = _chain(np.ones(n), np.ones(n - 1))
    b, c = np.eye(n)[0], np.eye(n)[9] - np.eye(n)[0]
    reason = ModalModel.from_matrices(M, K, b, c).undecided()
    assert reason is not None and "cannot decide" in reason
    spec = ChainSpec(masses=(1.0,) * n, serial=(1.0,) * (n - 1), b=tuple(b), c=tuple(c), name="long")
    path = tmp_path / "long.xml"
    path.write_text(to_xml(spec))
    with pytest.raises(ModelError, match="cannot decide") as exc:
        analyze(path)
    assert "\n" not in str(exc.value)
    ps = scan_placements(M, K, lambdas=(), b=b)
    und = [p for p in ps if p.undecided is not None]
    assert und and all(p.rank > max(q.rank for q in ps if q.undecided is None) for p in und)
    d = json.loads(json.dumps(und[0].to_dict()))
    assert d["undecided"] == und[0].undecided and d["structure"] == [UNDECIDED]
    assert d["zeros"] and all(z["type"] == UNDECIDED for z in d["zeros"])
    # the point sensors are decided by the structure: only MMP zeros, none undecided
    assert all(p.undecided is None and set(p.structure) <= {"MMP"} for p in ps if p.sensor_kind == "point")


def test_a_root_whose_sign_the_solver_cannot_fix_is_undecided():
    # adversarial_extreme.py seed 2, chain 220: a dense sensor, omega^2 up to 1.3e8 and an exact root
    # at +1.3e-10 (an RMP-RNMP pair) that the pencil put at -1.9e-10 (MMP). QZ's backward error on
    # the largest omega^2 moves it by more than its size, so its type is not claimed
    m = [6413.507374954966, 0.0005702447014741472, 0.2720017570180181, 0.02071284673931688, 5.285944867223563]
    k = [0.011752143669997966, 71292.8402982753, 2.7699810718259073e-06, 18.75991076105821]
    b = np.eye(5)[3]
    c = np.array([-0.647120084781545, 1.0133109415592887, 1.2585958483650677, -0.8033388955370352, -0.4437011796356593])
    model, (Mx, Kx) = _model(m, k, b, c)
    exact = exact_S_roots(Mx, Kx, b, c)
    assert np.any((exact.real > 0) & (exact.real < 1e-9))  # the small positive root is real
    reason = model.undecided()
    assert reason is not None and "distance from 0" in reason


# ------------------------------------------------------------------ residues from the tree's products
def _mp_residues(masses, springs, b, c, dps=60):
    """Every mode's residue (c^T phi)(b^T phi) from mpmath's symmetric eigen-solve at ``dps`` digits of
    M^-1/2 K M^-1/2 (K the serial springs' Laplacian, exact in the floats' values): its rounding is
    1e-60 of the largest entries, far below any residue these tests compare."""
    import mpmath as mp

    with mp.workdps(dps):
        n = len(masses)
        K = mp.zeros(n, n)
        for i, k in enumerate(springs):
            k = mp.mpf(float(k))
            K[i, i] += k
            K[i + 1, i + 1] += k
            K[i, i + 1] -= k
            K[i + 1, i] -= k
        s = [1 / mp.sqrt(mp.mpf(float(m))) for m in masses]
        A = mp.matrix(n, n)
        for i in range(n):
            for j in range(n):
                A[i, j] = s[i] * K[i, j] * s[j]
        lam, V = mp.eigsy(A)
        out = []
        for l in range(n):
            x = mp.fsum(mp.mpf(float(c[i])) * s[i] * V[i, l] for i in range(n))
            y = mp.fsum(mp.mpf(float(b[i])) * s[i] * V[i, l] for i in range(n))
            out.append((lam[l], x * y))
        out.sort(key=lambda t: t[0])
        return np.array([float(a) for _, a in out])


def test_tree_residues_are_within_their_bound_of_the_exact_ones():
    # random serial chains of 3 to 5 masses, ratios to 1e12, dense or point weights: each residue from
    # the tree's products (tree_residues) lies within its own stated bound of the 60-digit residue
    # (the bound's constants are measured on another random state: TREE_SVD_ULPS); the set includes
    # modes the eigen-solve leaves within its rounding of zero, for which the bound is what decides
    from physzeros.algebra.modal import ROUNDING_MULTIPLE, modes_of, spring_tree, tree_residues

    rng = np.random.default_rng(20261217)
    checked = weak = 0
    for _ in range(60):
        n = int(rng.integers(3, 6))
        masses, springs = 10.0 ** rng.uniform(-6, 6, n), 10.0 ** rng.uniform(-6, 6, n - 1)
        b = np.round(rng.normal(size=n), 3) if rng.random() < 0.5 else np.eye(n)[int(rng.integers(n))]
        c = np.round(rng.normal(size=n), 3)
        model, (Mx, Kx) = _model(masses, springs, b, c)
        M, K = np.array(Mx, dtype=float), np.array(Kx, dtype=float)
        eig = ModalModel.from_modes(*modes_of(M, K), b, c)
        ra, re = tree_residues(spring_tree(M, K), eig.omegas, b, c)
        exact = _mp_residues(masses, springs, b, c)
        for l in range(n):
            if not np.isfinite(ra[l]):
                continue
            checked += 1
            assert abs(ra[l] - exact[l]) <= re[l], (masses, springs, b, c, l, ra[l], re[l], exact[l])
            weak += abs(eig.residues[l]) <= ROUNDING_MULTIPLE * eig.residue_errors[l]
    assert checked > 150 and weak >= 3, (checked, weak)


def test_a_light_masss_stiff_mode_keeps_its_zero_beside_its_pole():
    # masses 8.8e-11, 1.92, 0.74 kg on springs 0.546 and 1.55 N/m, force on mass 3, sensor weights
    # (-2.017, 0.668, -0.03): the stiff local mode of mass 1 is observable to 1e-15 of its rounding scale,
    # so the eigen-solve's residue is below its bound and it used to cancel ("MMP"); exact: MMP+MMP, the
    # second pair 9e-9 of omega_3^2 from that pole (beyond any cancellation tolerance: PAIR_RTOL 1e-13)
    masses, springs = [8.814559406325005e-11, 1.9193155142970366, 0.739714898651133], [0.5456101277501019, 1.5513805567482473]
    b, c = np.array([0.0, 0.0, 1.0]), np.array([-2.017, 0.668, -0.03])
    model, exact = _model(masses, springs, b, c)
    assert model.undecided() is None and model.structure() == ("MMP", "MMP")
    _assert_matches_exact(model, exact, b, c)
    S = np.sort(model.S_roots().real)
    lam3 = float(model.omegas[-1]) ** 2
    assert 1e-9 < abs(S[0] + lam3) / lam3 < 1e-7  # the pair is beside the pole, not on it
