"""N(S)'s degree from the physical matrices (Markov parameters), not from the residues' leading coefficient.

A leading coefficient of N(S) formed from the residues can be real yet below
their rounding test (a 2e-5 N/m cross spring beside 8e5 N/m): the coefficient
test then drops a zero pair and nothing flags it. The relative degree r, the
first k with h_k = c^T (M^-1 K)^k M^-1 b != 0, fixes deg N = n - 1 - r from the
matrices themselves; these tests hold it to exact rational arithmetic.
"""

from __future__ import annotations

from collections import deque
from fractions import Fraction

import numpy as np
import pytest

from _exact_reference import adjugate_numerator, exact_S_roots, match_zeros
from physzeros.algebra.chain import ChainSpec, chain_matrices
from physzeros.algebra.modal import ModalModel, structural_relative_degree

EPS = float(np.finfo(float).eps)


def _exact_markov(M, K, b, c, k):
    """h_k = c^T (M^-1 K)^k M^-1 b in exact rationals (M diagonal)."""
    n = len(b)
    v = [Fraction(float(b[i])) / Fraction(float(M[i][i])) for i in range(n)]
    for _ in range(k):
        Kv = [sum(Fraction(float(K[i][j])) * v[j] for j in range(n)) for i in range(n)]
        v = [Kv[i] / Fraction(float(M[i][i])) for i in range(n)]
    return sum(Fraction(float(c[i])) * v[i] for i in range(n))


def _distance(K, i, j):
    n = len(K)
    dist = {i: 0}
    queue = deque([i])
    while queue:
        a = queue.popleft()
        for b_ in range(n):
            if b_ != a and K[a][b_] != 0 and b_ not in dist:
                dist[b_] = dist[a] + 1
                queue.append(b_)
    return dist[j]


def test_loop_reproducer_keeps_its_mmp_pair():
    # issue 13: a 3-mass loop, force on mass 1, sensor on mass 3; the cofactor is
    # k12 k23 + k13 (k12 + k23) + S m2 k13, one MMP pair at S ~ -1.24e11, which the
    # coefficient test used to drop (no zeros, no undecided reason)
    spec = ChainSpec(masses=(2.2e-6, 3443.7, 60217.2), b=(1.0, 0.0, 0.0), c=(0.0, 0.0, 1.0),
                     k12=8.19e5, k23=11729.0, k13=2.25e-5)
    M, K, b, c = chain_matrices(spec)
    r, h, why = structural_relative_degree(M, K, b, c)
    assert (r, why) == (1, None)
    exact_h = _exact_markov(M.tolist(), K.tolist(), b, c, 1)
    assert h == pytest.approx(float(exact_h), rel=1e-13)  # a few roundings of one product
    model = ModalModel.from_matrices(M, K, b, c)
    S = model.S_roots()
    closed = -(8.19e5 * 11729.0 + 2.25e-5 * (8.19e5 + 11729.0)) / (3443.7 * 2.25e-5)
    assert S.size == 1 and S[0].imag == 0.0
    # the leading coefficient is -h_1 from the matrices (a few ulp), the constant term the rigid-body
    # mode's alone: 1.2e-16 measured (5.6e-6 from the residues' cancelling sum)
    assert abs(S[0].real - closed) <= 1e-12 * abs(closed)
    assert match_zeros(S, exact_S_roots(M.tolist(), K.tolist(), b, c), model.cancelled_omegas(),
                       rtol=1e-12, cancel_rtol=1e-6) is None
    assert [z.type for z in model.zeros()] == ["MMP", "MMP"]


@pytest.mark.parametrize("m, k, i, j", [
    # adversarial_sweep.py seed 0, rows 572 and 1200: the residues' leading coefficients were rounding
    # kept as real (an extra RMP-RNMP pair), and once the degree was right the sign of the one left was
    ((526359.4266945746, 0.0004236989487909576, 857870.6003211219),
     (71355.86620520451, 3.4330033737352004, 0.0005869661285674201), 2, 0),
    ((2288.225849204033, 308.19395539943747, 6.125906338786743e-06),
     (0.0008631782357155232, 167567.26614670805, 0.13079010340142547), 1, 0),
])
def test_loop_chains_with_point_weights_match_the_exact_zeros(m, k, i, j):
    b = tuple(float(i == x) for x in range(3))
    c = tuple(float(j == x) for x in range(3))
    M, K, bb, cc = chain_matrices(ChainSpec(masses=m, b=b, c=c, k12=k[0], k23=k[1], k13=k[2]))
    model = ModalModel.from_matrices(M, K, bb, cc)
    exact = exact_S_roots(M.tolist(), K.tolist(), bb, cc)
    assert model.relative_degree == 1 and exact.size == 1  # the k13 spring: distance 1
    # a root from h_1 and the rigid-body term: a few ulp of each; 1e-10 leaves room for the modes'
    assert match_zeros(model.S_roots(), exact, model.cancelled_omegas(), rtol=1e-10, cancel_rtol=1e-6) is None
    assert model.undecided() is None and [z.type for z in model.zeros()] == ["MMP", "MMP"]


def test_point_weights_on_loops_give_the_graph_distance():
    # shortest paths' products share one sign, so h_d is never a cancellation: r = d(i, j)
    rng = np.random.default_rng(7)
    for trial in range(40):
        n = int(rng.integers(3, 6))
        serial = tuple(float(x) for x in 10.0 ** rng.uniform(-5, 6, n - 1))
        pairs = [(a, b_) for a in range(1, n + 1) for b_ in range(a + 2, n + 1)]
        pick = rng.permutation(len(pairs))[: int(rng.integers(1, len(pairs) + 1))]
        cross = tuple(sorted((*pairs[p], float(10.0 ** rng.uniform(-5, 6))) for p in pick))
        masses = tuple(float(x) for x in 10.0 ** rng.uniform(-6, 5, n))
        i, j = (int(x) for x in rng.integers(0, n, 2))
        b = tuple(float(i == k) for k in range(n))
        c = tuple(float(j == k) for k in range(n))
        M, K, bb, cc = chain_matrices(ChainSpec(masses=masses, b=b, c=c, serial=serial, cross=cross))
        r, h, why = structural_relative_degree(M, K, bb, cc)
        assert why is None and r == _distance(K.tolist(), i, j), (trial, r)
        # h_r is a sum of same-sign products: a few ulp per step of the walk
        assert h == pytest.approx(float(_exact_markov(M.tolist(), K.tolist(), bb, cc, r)), rel=1e-12)
        exact_degree = len(adjugate_numerator(M.tolist(), K.tolist(), bb, cc)) - 1
        assert n - 1 - r == exact_degree, (trial, r, exact_degree)


def test_dense_weights_on_trees_match_the_exact_degree():
    # dense weights can cancel h_k exactly (b, c orthogonal through M^-1): the degree then drops,
    # exactly as the rational cofactor's does; a decided r must always agree with it
    rng = np.random.default_rng(11)
    decided = 0
    for trial in range(40):
        n = int(rng.integers(3, 6))
        masses = tuple(float(x) for x in rng.integers(1, 5, n))
        serial = tuple(float(x) for x in 10.0 ** rng.uniform(-4, 4, n - 1))
        b = rng.integers(-2, 3, n).astype(float)
        c = rng.integers(-2, 3, n).astype(float)
        if trial % 2 == 0:  # c orthogonal to M^-1 b: h_0 = 0 exactly in floats (small integers)
            Minv_b = b / np.array(masses)
            if Minv_b[0] != 0.0:
                c[0] = 0.0
                c[0] = -float(c @ Minv_b) / Minv_b[0]
        if not (b.any() and c.any()):
            continue
        M, K, bb, cc = chain_matrices(ChainSpec(masses=masses, b=tuple(b), c=tuple(c), serial=serial))
        r, h, why = structural_relative_degree(M, K, bb, cc)
        exact = adjugate_numerator(M.tolist(), K.tolist(), bb, cc)
        if r is None:
            assert why is not None or all(x == 0 for x in exact)
            continue
        decided += 1
        assert n - 1 - r == len(exact) - 1, (trial, r, exact)
    assert decided >= 25  # most of these small-integer models are decided


def test_a_markov_parameter_within_rounding_is_undecided():
    # h_0 = 1 - (1 + 2^-52) = -2^-52 beside terms of 1: it may be rounding of a true zero
    M, K = np.eye(3), np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    b, c = np.array([1.0, 1.0, 0.0]), np.array([1.0, -1.0 - 2.0**-52, 0.0])
    r, h, why = structural_relative_degree(M, K, b, c)
    assert r is None and why is not None and why.startswith("double precision cannot decide N(S)'s degree")
    assert ModalModel.from_matrices(M, K, b, c).undecided() == why
    # without the ulp, h_0 is 0.0 in floats but its terms are 1: a true 1e-17 could round to it, so
    # that is undecided as well (only a structural zero, the product of absolute values 0, is zero)
    r2, _, why2 = structural_relative_degree(M, K, b, np.array([1.0, -1.0, 0.0]))
    assert r2 is None and why2 is not None
    # the sensor on mass 3 alone: h_0 = 0 structurally, h_1 = 0 structurally, h_2 = c K^2 b = 1 (exact)
    r3, h3, why3 = structural_relative_degree(M, K, b, np.array([0.0, 0.0, 1.0]))
    assert (r3, why3) == (1, None) and h3 == -1.0  # h_1 = c K b = K_31 + K_32 = -1, exact in floats


# ------------------------------------------------------------------ a rigid-body residue within rounding
#: A tree (masses 2.6e4, 7e-3, 89 kg; springs 1.2e-3, 23.8 N/m) forced on mass 1 with a sensor whose
#: weights sum to 0 in decimal but not in binary: sum(c) = -1.1e-16 exactly (math.fsum), so the
#: exact rigid-body residue is about -4e-21 and N(S) has a root 9.2e-22 from S = 0 (exact: MMP+MMP).
#: The eigen-solve's residue, -2.5e-21, is below its rounding bound (6e-17) and was dropped: "MMP".
RIGID_TREE = ([25756.75383660409, 0.0069944062452364335, 89.19982770632436], [0.0012041965544128833, 23.797647760792476])
C_NOT_ZERO = [-1.622, 0.63, 0.992]
C_ZERO = [-1.5, 0.5, 1.0]  # binary fractions: the sum is exactly 0, so is the rigid-body residue


def _rigid_tree(c):
    (m, k), b = RIGID_TREE, np.array([1.0, 0.0, 0.0])
    M, K, bb, cc = chain_matrices(ChainSpec(masses=tuple(m), k12=k[0], k23=k[1], b=tuple(b), c=tuple(c)))
    return M, K, bb, cc


def test_rigid_residue_zero_is_decided_by_exact_sums():
    from physzeros.algebra.modal import rigid_residue_zero

    M, K, b, _ = _rigid_tree(C_ZERO)
    assert rigid_residue_zero(M, K, b, np.array(C_ZERO)) is True
    assert rigid_residue_zero(M, K, b, np.array(C_NOT_ZERO)) is False  # fsum = -1.1e-16, not 0
    assert rigid_residue_zero(M, K, b, np.array([1.0, -1.0, 2e-17])) is True  # an entry within eps: rounding
    assert rigid_residue_zero(M, K, b, np.array([1.0, -1.0, 1e-15])) is False  # above eps: a weight
    assert rigid_residue_zero(M, K, b, np.array([0.0, 0.0, 1.0])) is False  # point weights see the rigid mode
    grounded = K + np.diag([1.0, 0.0, 0.0])
    assert rigid_residue_zero(M, grounded, b, np.array(C_NOT_ZERO)) is None  # no rigid-body mode
    assert rigid_residue_zero(M, -K, b, np.array(C_NOT_ZERO)) is None  # not a spring network


def test_rigid_residue_within_rounding_with_weights_not_orthogonal_is_undecided():
    M, K, b, c = _rigid_tree(C_NOT_ZERO)
    model = ModalModel.from_matrices(M, K, b, c)
    assert model.rigid_residue_zero is False
    # the premise: the rigid-body mode is dropped as zero to rounding, so the answer would lose a pair
    assert model.has_rigid_body_mode and not model.minimal().has_rigid_body_mode
    (m, k) = RIGID_TREE
    Mx, Kx = _exact_chain(m, k)
    exact = exact_S_roots(Mx, Kx, b, c)
    assert exact.size == 2 and 0 < -exact.real.max() < 1e-20  # the exact root 9.2e-22 from 0 (mpmath, 50 digits)
    why = model.undecided()
    assert why is not None and why.startswith("double precision cannot decide whether the rigid-body mode cancels")
    assert "\n" not in why
    # the same chain with weights that sum to exactly 0: decided, and the exact answer (one MMP pair;
    # the rigid-body mode cancels exactly)
    M, K, b, c0 = _rigid_tree(C_ZERO)
    ok = ModalModel.from_matrices(M, K, b, c0)
    assert ok.rigid_residue_zero is True and ok.undecided() is None
    msg = match_zeros(ok.S_roots(), exact_S_roots(Mx, Kx, b, c0), [0.0], rtol=1e-9, cancel_rtol=1e-9)
    assert msg is None, msg  # 1e-9: the clamped sub-networks' roots, well conditioned at these ratios


def _rigid_study(f, base_extra: str = ""):
    """A zip study of the rigid tree sensed with C_NOT_ZERO (row 0) and C_ZERO (row 1), written to ``f``."""
    (m, k) = RIGID_TREE
    f.write_text(f'depth = "analytic"\n[base]\nmasses = {list(m)}\nk12 = {k[0]!r}\nk23 = {k[1]!r}\n'
                 f'b = [1.0, 0.0, 0.0]\nc = [1.0, 0.0, 0.0]\n{base_extra}[vary]\ncombine = "zip"\n'
                 f"c1 = {{ values = [{C_NOT_ZERO[0]}, {C_ZERO[0]}] }}\nc2 = {{ values = [{C_NOT_ZERO[1]}, {C_ZERO[1]}] }}\n"
                 f"c3 = {{ values = [{C_NOT_ZERO[2]}, {C_ZERO[2]}] }}\n")
    return f


def _exact_chain(m, k):
    from _exact_reference import chain_MK

    return chain_MK(m, [k[0], k[1]])  # serial springs


def test_rigid_rule_holds_in_analyze_the_sweep_and_placement(tmp_path):
    from physzeros.algebra.placement import UNDECIDED, scan_placements
    from physzeros.errors import ModelError
    from physzeros.physics.analysis import analyze
    from physzeros.physics.build import to_xml
    from physzeros.studies.analytic import evaluate_chunk
    from physzeros.studies.schema import load_study

    (m, k) = RIGID_TREE
    spec = ChainSpec(masses=tuple(m), k12=k[0], k23=k[1], b=(1.0, 0.0, 0.0), c=tuple(C_NOT_ZERO))
    (tmp_path / "rigid.xml").write_text(to_xml(spec))
    with pytest.raises(ModelError, match="rigid-body mode cancels") as err:
        analyze(tmp_path / "rigid.xml")
    assert "\n" not in str(err.value)
    # a chain study: the row is null with the reason (and the exact-sum twin next to it is typed)
    t = evaluate_chunk(load_study(_rigid_study(tmp_path / "rigid.toml")), 0).table
    st, why = t.column("structure").to_pylist(), t.column("paper_reason").to_pylist()
    assert st[0] is None and "rigid-body mode cancels" in why[0]
    assert st[1] == "MMP"
    # placement: the model's own actuator and sensor pair is UNDECIDED, with the reason
    M, K, b, c = _rigid_tree(C_NOT_ZERO)
    got = [p for p in scan_placements(M, K, b=b, c=c) if p.actuator_kind == "model" and p.sensor_kind == "model"]
    assert len(got) == 1 and got[0].structure == (UNDECIDED,) and "rigid-body mode cancels" in got[0].undecided


def test_a_damped_chain_row_whose_undamped_zeros_are_undecided_has_no_zero_summary(tmp_path):
    # Rayleigh damping moves each undamped zero pair (S = -w^2) to the roots of s^2 + (a + b w^2) s + w^2,
    # so a row whose undamped zeros double precision cannot type has no damped NMP count either
    # (-1, as an undecided MJCF row), while its exact-sum twin keeps one (an MMP pair damped: 0 NMP)
    from physzeros.studies.analytic import evaluate_chunk
    from physzeros.studies.schema import load_study

    t = evaluate_chunk(load_study(_rigid_study(tmp_path / "rigid_damped.toml", "zeta = 0.01\n")), 0).table
    assert t.column("structure").to_pylist() == [None, "MMP"]
    nmp, low, side = (t.column(x).to_pylist() for x in ("nmp_count", "min_abs_re", "min_abs_re_side"))
    assert nmp[0] == -1 and np.isnan(low[0]) and side[0] is None
    assert nmp[1] == 0 and low[1] > 0 and side[1] == "left"
    assert t.column("damping").to_pylist() == ["rayleigh", "rayleigh"]
