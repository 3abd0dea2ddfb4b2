"""A chunk's roots of N(S) and their rounding tests in stacks, against each model's own, on adversarial draws.

``analyze_many`` fills a chunk's ``S_roots()`` memos in stacks (:func:`physzeros.algebra.modal.fill_S_roots_many`)
and tests their rounding at once (:func:`physzeros.algebra.modal.undecided_by_roots_many`). Here 2-4 mass
chains at extreme ratios (masses and springs log-uniform over 1e-6..1e6, or O(1) with one at 1e+-12; a
cross spring half the time; point or dense weights, a collocated sensor 30 % of the time) go both ways:
every model whose roots decide must get the same roots (bits), the same ``undecided()`` answer and the
same memos; a model the stack leaves must solve (or refuse) its own.

Usage: ``python3 scripts/check_roots_many.py [N] [SEED ...]`` (defaults 2000, seeds 0 1 2). Exit 1 on a
difference.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_modal_many import _bits, _built_with_minimal, _state  # noqa: E402

from physzeros.algebra.modal import _BY_ROOTS, fill_S_roots_many, undecided_by_roots_many  # noqa: E402
from physzeros.errors import ModelError  # noqa: E402


def draw(rng):
    """One chain's (M, K, b, c)."""
    n = int(rng.choice([2, 3, 4]))
    if rng.random() < 0.5:
        masses, ks = 10.0 ** rng.uniform(-6, 6, n), 10.0 ** rng.uniform(-6, 6, n - 1)
    else:
        masses, ks = rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n - 1)
        j = int(rng.integers(0, 2 * n - 1))
        scale = 10.0 ** rng.choice([-12.0, 12.0])
        if j < n:
            masses[j] *= scale
        else:
            ks[j - n] *= scale
    K = np.zeros((n, n))
    springs = [(i, i + 1, k) for i, k in enumerate(ks)]
    if n >= 3 and rng.random() < 0.5:
        springs.append((0, n - 1, 10.0 ** rng.uniform(-6, 6)))
    for i, j, k in springs:
        K[i, i] += k
        K[j, j] += k
        K[i, j] -= k
        K[j, i] -= k
    b = np.eye(n)[0] if rng.random() < 0.5 else rng.standard_normal(n)
    c = b.copy() if rng.random() < 0.3 else (np.eye(n)[n - 1] if rng.random() < 0.5 else rng.standard_normal(n))
    return np.diag(masses), K, b, c


def check(n: int, seed: int) -> int:
    rng = np.random.default_rng(seed)
    cases = [draw(rng) for _ in range(n)]

    pairs = [(a, b) for a, b in zip(_built_with_minimal(cases), _built_with_minimal(cases)) if a is not None]
    deferred = [(a, b) for a, b in pairs if a[0]._undecided_early(a[1]) is _BY_ROOTS]
    filled = fill_S_roots_many([a[0] for a, _ in deferred], [a[1] for a, _ in deferred])
    ready, bad = [], 0
    for a, b in deferred:
        try:
            a[0].S_roots()
            ready.append((a, b))
        except ModelError as exc:
            try:
                b[0].S_roots()
                bad += 1  # the stack's model refused, its twin did not
            except ModelError as twin:
                bad += str(exc) != str(twin)
    whys = undecided_by_roots_many([a[0] for a, _ in ready], [a[1] for a, _ in ready])
    undecided = 0
    for (a, b), why in zip(ready, whys):
        want = b[0].undecided(minimal=b[1])
        undecided += want is not None
        bad += why != want or _bits(a[0].S_roots()) != _bits(b[0].S_roots()) or _state(a[0]) != _state(b[0])
    print(f"seed {seed}: {len(cases)} draws, {len(pairs)} built, {len(deferred)} decided by their roots, "
          f"{len(filled)} solved in stacks, {undecided} undecided, {bad} different")
    return bad


def main(argv) -> int:
    n = int(argv[1]) if len(argv) > 1 else 2000
    seeds = [int(s) for s in argv[2:]] or [0, 1, 2]
    return 1 if sum(check(n, s) for s in seeds) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
