"""identify_damped on noisy zoh records prints nothing: a refinement step whose trial pole lies far
outside the unit circle used to overflow its column (RuntimeWarning) and pass inf/NaN to LAPACK
(DLASCL's message on the C stderr); such a trial now counts as explaining nothing."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg

from physzeros.algebra.damping import DampedModalModel
from physzeros.identify.damped import identify_damped

TRUE = DampedModalModel(np.array([-0.3 + 8j, -0.3 - 8j, -0.05 + 15j, -0.05 - 15j, -2.0]),
                        np.array([0.01 - 0.02j, 0.01 + 0.02j, -0.004 + 0.03j, -0.004 - 0.03j, 0.5]), 0.4, 0.1)
DT = 1e-3


def _zoh(u: np.ndarray) -> np.ndarray:
    """The exact sampled response of TRUE (matrix exponential of its block realisation)."""
    A, B, C = TRUE.realization()
    n = A.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = A * DT, B * DT
    E = scipy.linalg.expm(big)
    x, y = np.zeros(n), np.empty(u.size)
    for k in range(u.size):
        y[k] = C @ x
        x = E[:n, :n] @ x + E[:n, n] * u[k]
    return y


# (steps, noise seed): before the fix, noise at 1e-2 of the signal and subspace ranks up to 6, the
# first record printed 386 overflow RuntimeWarnings, the second one and, twice, LAPACK's "On entry
# to DLASCL parameter number 4 had an illegal value" (so did 3e-3 noise at the default ranks, slower)
CASES = [(1000, 4), (1500, 2)]


@pytest.mark.parametrize("steps, seed", CASES)
def test_noisy_zoh_identification_emits_nothing(capfd, steps, seed):
    u = np.zeros(steps)
    u[:20] = 1.0
    y = _zoh(u)
    noisy = y + 1e-2 * np.std(y) * np.random.default_rng(seed).standard_normal(y.size)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ident = identify_damped(u, noisy, DT, integrator="zoh", max_rank=6)
    out, err = capfd.readouterr()
    assert out == "" and err == "", (out, err)
    # and no overflowing trial pole was kept: that needs Re p dt N > 709 (Re p > 470 rad/s here,
    # 30x the largest |p|); every identified pole is 10x inside that, and the fit says something
    got = ident.model.poles
    assert got.size and float(np.max(np.abs(got.real))) * DT * steps < 70.9, got
    assert ident.fit_residual < 0.5
