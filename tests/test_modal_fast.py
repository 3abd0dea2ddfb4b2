"""ModalModel.from_matrices against its twin ``_from_matrices_twin`` (the public functions step by step), bit for bit.

The fast path builds K's spring network once, in Python floats (``_finite_network``), and makes one
model where the twin makes three; every field and every refusal must be the twin's exactly: the
sweep's slow rows and ``analyze`` share these bits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from physzeros.algebra.chain import ChainSpec, chain_matrices
from physzeros.algebra.modal import ModalModel, _finite_network, spring_network
from physzeros.errors import ModelError

MODELS = Path(__file__).resolve().parent.parent / "models"
FIELDS = ("omegas", "residues", "residue_scales", "residue_errors", "structural_roots", "structural_keep")


def _bits(v):
    return None if v is None else (np.asarray(v).dtype.str, np.asarray(v).shape, np.asarray(v).tobytes())


def _outcome(build, M, K, b, c):
    """Everything a model built from (M, K, b, c) says, as exact bytes, or its refusal's type and message."""
    try:
        m = build(M, K, b, c)
    except ModelError as exc:
        return ("refused", type(exc).__name__, str(exc))
    out = [_bits(getattr(m, f)) for f in FIELDS]
    out += [m.relative_degree, m.degree_undecided, m.rigid_residue_zero,
            None if m.leading_markov is None else np.float64(m.leading_markov).tobytes()]
    try:
        S = m.S_roots()
        out += [_bits(S), m.undecided(S)]
    except ModelError as exc:
        out += [("refused", str(exc))]
    return tuple(out)


def _same(M, K, b, c):
    new = _outcome(ModalModel.from_matrices, M, K, b, c)
    old = _outcome(ModalModel._from_matrices_twin, M, K, b, c)
    assert new == old
    return new


# tests/test_extreme_ratios.py's -1e-20 entry between two free pairs: one body or two cannot be told
WEAK = np.array([[1.0, -1.0, 0.0, 0.0], [-1.0, 1.0, -1e-20, 0.0], [0.0, -1e-20, 1.0, -1.0], [0.0, 0.0, -1.0, 1.0]])


def _laplacian(n, edges, grounds=()):
    K = np.zeros((n, n))
    for i, j, k in edges:
        K[i, i] += k
        K[j, j] += k
        K[i, j] -= k
        K[j, i] -= k
    for i, g in grounds:
        K[i, i] += g
    return K


def test_shipped_models_match_their_twin():
    from physzeros.physics.linearize import linearize
    from physzeros.physics.mjcf import load_model

    files = sorted(MODELS.glob("*.xml"))
    assert len(files) >= 10
    for f in files:
        lin = linearize(load_model(f))
        assert _same(lin.M, lin.K, lin.b, lin.c)[0] != "refused", f.name


def test_benchmark_chains_match_their_twin():
    # the sweep benchmark's validate study (scripts/bench_sweep.py): force on mass 1, dense sensor
    for m2 in np.linspace(4.0, 12.0, 5):
        for k12 in np.linspace(250.0, 400.0, 5):
            spec = ChainSpec(masses=(1.0, float(m2), 1.0), k12=float(k12), k23=324.0, k13=0.0,
                             b=(1.0, 0.0, 0.0), c=(0.0, -0.1, 1.0))
            _same(*chain_matrices(spec))


def test_random_chains_match_their_twin():
    rng = np.random.default_rng(12)
    kinds = {"refused": 0, "built": 0}
    for t in range(300):
        n = int(rng.integers(2, 6))
        masses = 10.0 ** rng.uniform(-10, 6, n) if t % 3 == 0 else rng.uniform(0.5, 5.0, n)
        ks = 10.0 ** rng.uniform(-6, 12, n - 1) if t % 4 == 0 else rng.uniform(10.0, 500.0, n - 1)
        edges = [(i, i + 1, float(k)) for i, k in enumerate(ks)]
        if t % 2:  # cross springs close loops
            edges.append((0, n - 1, float(rng.uniform(1.0, 100.0))))
        grounds = [(0, float(rng.uniform(1.0, 50.0)))] if t % 5 == 0 else []
        K = _laplacian(n, edges, grounds)
        if t % 7 == 0:
            K = K * (1.0 + 1e-15 * rng.standard_normal((n, n)))  # finite-difference-like rounding, not symmetric
        M = np.diag(masses)
        pick = t % 4
        b = np.eye(n)[0] if pick < 2 else rng.standard_normal(n)
        c = np.eye(n)[n - 1] if pick in (0, 2) else rng.standard_normal(n)
        if t % 6 == 0:
            c = c.copy()
            c[0] = 2e-17  # a linearised sensor's rounding beside weights of 1
        if t % 9 == 0:
            b = np.ones(n) * np.array([1.0, -1.0] * n)[:n]  # sums to 0 or 1 over the free body: the rigid residue's structure
        out = _same(M, K, b, c)
        kinds["refused" if out[0] == "refused" else "built"] += 1
    assert kinds["built"] > 200


def test_other_matrices_and_refusals_match_their_twin():
    rng = np.random.default_rng(3)
    n = 3
    A = rng.standard_normal((n, n))
    M_full = A @ A.T + n * np.eye(n)  # not diagonal: no tree, the inverse in the Markov parameters
    K_chain = _laplacian(n, [(0, 1, 100.0), (1, 2, 50.0)])
    B = rng.standard_normal((n, n))
    K_dense = B @ B.T  # positive off-diagonals: not a spring network
    b, c = np.array([1.0, 0.0, 0.0]), np.array([0.0, -0.1, 1.0])
    cases = [
        (M_full, K_chain, b, c),
        (np.eye(n), K_dense, b, c),
        (M_full, K_dense, b, c),
        (np.eye(4), WEAK, np.eye(4)[0], np.eye(4)[0]),  # a coupling that decides the rigid bodies: refused
        (np.eye(4), _laplacian(4, [(0, 1, 1.0), (1, 2, 8e-13), (2, 3, 1.0)]), np.eye(4)[0], np.ones(4)),  # a weak spring
        (np.diag([1.0, 2.0, 3.0]), -K_chain, b, c),  # negative springs
        (np.diag([1.0, -2.0, 3.0]), K_chain, b, c),  # not positive definite
        (np.diag([1.0, 2.0, np.nan]), K_chain, b, c),  # not finite
        (np.eye(2), K_chain, b, c),  # shapes
        (np.diag([1.0, 2.0, 3.0]), np.zeros((n, n)), b, c),  # three free masses
        (np.diag([1.0, 1.0, 1.0]), _laplacian(n, [(0, 1, 1.0), (1, 2, 1e12)]), b, b),  # spread beyond eigh's
        (np.diag([1e-12, 1.0, 1.0]), K_chain, np.eye(n)[0], np.eye(n)[2]),
        (np.diag([1.0, 2.0, 3.0]), K_chain, np.zeros(n), c),  # G identically zero
    ]
    refused = [_same(*case)[0] == "refused" for case in cases]
    assert refused[3] and refused[5] and refused[6] and refused[7] and refused[8]
    assert not (refused[0] or refused[1] or refused[2] or refused[4] or refused[10])


def test_finite_network_is_spring_network():
    rng = np.random.default_rng(5)
    for t in range(400):
        n = int(rng.integers(1, 6))
        edges = [(i, j, float(10.0 ** rng.uniform(-13, 13))) for i in range(n) for j in range(i + 1, n) if rng.random() < 0.6]
        grounds = [(i, float(10.0 ** rng.uniform(-13, 3))) for i in range(n) if rng.random() < 0.3]
        K = _laplacian(n, edges, grounds)
        if t % 3 == 0:
            K = K + 1e-13 * rng.standard_normal((n, n)) * np.sqrt(np.abs(np.outer(np.diag(K), np.diag(K))))
        if t % 11 == 0 and n > 1:
            K[0, 1] = abs(K[0, 1]) + 1.0  # a positive off-diagonal
        if t % 13 == 0:
            K[0, 0] = -1.0
        assert _finite_network(K) == spring_network(K)


def test_rounding_of_few_is_rounding_of_residues():
    from physzeros.algebra.modal import _rounding_of_few, _rounding_of_residues

    rng = np.random.default_rng(8)
    cases = [
        (np.array([0.0, 0.0, 3.0]), np.array([1.0, 0.0, 2.0])),  # two rigid-body modes: gap 1
        (np.array([2.0, 2.0, 5.0]), np.array([1.0, 0.0, 2.0])),  # equal frequencies: gap 0, scale 0 and not
        (np.array([0.0, 1e-160, 1.0]), np.array([1.0, 1.0, 1.0])),  # a square that underflows
        (np.array([1.0, 1.0 + 1e-15, 2.0]), np.array([1e308, 1.0, 0.0])),  # a bound that overflows
    ]
    for _ in range(300):
        n = int(rng.integers(2, 9))
        om = np.sort(10.0 ** rng.uniform(-8, 8, n))
        if rng.random() < 0.3:
            om[0] = 0.0
        if rng.random() < 0.2:
            om[-1] = om[-2]
        cases.append((om, 10.0 ** rng.uniform(-20, 20, n) * (rng.random(n) > 0.1)))
    for om, sc in cases:
        want = _rounding_of_residues(om, sc)
        assert _rounding_of_few(om, sc).tobytes() == want.tobytes()
    assert _rounding_of_few(np.array([1e200, 2e200]), np.ones(2)) is None  # squares overflow: numpy's way
    assert _rounding_of_few(np.ones((2, 3)), np.ones((2, 3))) is None  # many models: numpy's way


def test_rounding_couplings_in_python_floats_are_numpys():
    from physzeros.algebra.modal import _without_rounding_couplings

    rng = np.random.default_rng(21)
    eps = np.finfo(float).eps
    for t in range(300):
        n = int(rng.integers(1, 9))
        K = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-12, 12, (n, n))
        if n > 1:
            d = np.sqrt(abs(K[0, 0] * K[1, 1]))
            K[0, 1] = -eps * d * rng.choice([1.0, 0.5, 2.0])  # on, below and above the threshold
            K[1, 0] = -0.0
        if t % 10 == 0:
            K[0, 0] = [np.inf, np.nan, 1e300, 0.0, -1e-300, -np.inf, 1.0, 2.0, 3.0, 4.0][(t // 10) % 10]
        with np.errstate(all="ignore"):
            fast = _without_rounding_couplings(K, small=True)
            want = _without_rounding_couplings(K, small=False)
        assert fast.tobytes() == want.tobytes()


def test_row_norms_are_linalg_norms():
    # _residues_of_modes takes np.linalg.norm(phi, axis=1)'s own steps without its checks
    rng = np.random.default_rng(2)
    for n in range(1, 12):
        for phi in (rng.standard_normal((n, n)), np.asfortranarray(rng.standard_normal((n, n))) * 1e-150):
            assert np.sqrt(np.add.reduce(phi * phi, axis=1)).tobytes() == np.linalg.norm(phi, axis=1).tobytes()
