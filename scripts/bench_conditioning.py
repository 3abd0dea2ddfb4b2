#!/usr/bin/env python3
"""Accuracy of the zeros of long chains and of the modes at extreme stiffness and mass ratios.

Usage::

    python3 scripts/bench_conditioning.py            # n = 20, 50, 200 and ratios up to 1e15 (about a minute)

Prints, for each chain length, the largest relative error of the zeros from the
pencil (what ``ModalModel`` uses beyond ``POLY_MAX_MODES``) and from the roots
of N(S)'s coefficients (the old path), against

- the closed form of a collocated chain of equal masses (the zeros are the
  modes of the chain with mass 1 held, fixed-free: 2 sin((2j-1) pi / (2(2n-1)))),
- mpmath's roots of N(S) at 4n + 30 digits for a chain with a non-collocated
  sensor (residues of both signs), n = 20 and 50 (200 takes minutes in mpmath);

and for three masses (1, 1.5, 2) kg with k12 = 1 and k23 = ratio N/m, the
relative error of the soft mode against mpmath's eigenvalues at 60 digits.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from _exact_reference import mp_roots  # noqa: E402  (the mpmath reference the tests use)


def chain(masses, springs):
    n = len(masses)
    K = np.zeros((n, n))
    for i, k in enumerate(springs):
        K[i : i + 2, i : i + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return np.diag(np.asarray(masses, dtype=float)), K


def match(got, want):
    from scipy.optimize import linear_sum_assignment

    got, want = np.asarray(got, complex), np.asarray(want, complex)
    if got.shape != want.shape:
        return float("inf")
    C = np.abs(got[:, None] - want[None, :]) / np.abs(want[None, :])
    i, j = linear_sum_assignment(C)
    return float(C[i, j].max())


def main() -> int:
    from physzeros.algebra.modal import ModalModel, _roots, numerator_coefficients, pencil_S_roots

    print("collocated chain of n equal masses, zeros against the closed form (relative error)")
    for n in (20, 23, 50, 200):
        M, K = chain(np.ones(n), np.ones(n - 1))
        e = np.eye(n)[0]
        m = ModalModel.from_matrices(M, K, e, e).minimal()
        j = np.arange(1, n)
        exact = -((2.0 * np.sin((2 * j - 1) * np.pi / (2 * (2 * n - 1)))) ** 2)
        pen = pencil_S_roots(m.omegas, m.residues)
        poly = _roots(numerator_coefficients(m.omegas, m.residues))
        print(f"  n = {n:3d}: pencil {match(pen, exact):.2g} ({int(np.sum(pen.imag != 0))} complex), "
              f"coefficients {match(poly, exact):.2g} ({int(np.sum(poly.imag != 0))} complex)")
    print("non-collocated chain (c = e1 - 0.6 e2 + 0.2 e_n/2), zeros against mpmath")
    rng = np.random.default_rng(1)
    for n in (20, 50):
        M, K = chain(rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n - 1))
        e = np.eye(n)
        m = ModalModel.from_matrices(M, K, e[0], e[0] - 0.6 * e[1] + 0.2 * e[n // 2]).minimal()
        ref = mp_roots(m.omegas, m.residues, 30 + 4 * n)
        pen = pencil_S_roots(m.omegas, m.residues)
        poly = _roots(numerator_coefficients(m.omegas, m.residues))
        print(f"  n = {n:3d}: pencil {match(pen, ref):.2g}, coefficients {match(poly, ref):.2g}")
    print("masses (1, 1.5, 2) kg, k12 = 1 N/m, k23 = ratio: the soft mode against mpmath (60 digits)")
    import mpmath as mp
    import scipy.linalg

    for ratio in (1e6, 1e9, 1e12, 1e15):
        M, K = chain([1.0, 1.5, 2.0], [1.0, ratio])
        with mp.workdps(60):
            Mi = mp.diag([1 / mp.sqrt(mp.mpf(x)) for x in (1.0, 1.5, 2.0)])
            lam = sorted(mp.eigsy(Mi * mp.matrix(K.tolist()) * Mi)[0])
        ref = float(mp.sqrt(lam[1]))
        m = ModalModel.from_matrices(M, K, [1.0, 0, 0], [1.0, 0, 0])
        eig = float(np.sqrt(abs(scipy.linalg.eigh(K, M, eigvals_only=True)[1])))
        zs = [f"{z.s.imag:.10g}j" for z in m.zeros() if z.s.imag > 0]
        print(f"  ratio {ratio:.0e}: omega {m.omegas[1]:.16g} rad/s, error {abs(m.omegas[1] / ref - 1):.2g} "
              f"(plain eigh {abs(eig / ref - 1):.2g}); zeros {', '.join(zs)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
