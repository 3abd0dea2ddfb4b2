"""identify_damped on noisy zoh records prints nothing: a refinement step whose trial pole lies far
outside the unit circle used to overflow its column (RuntimeWarning) and pass inf/NaN to LAPACK
(DLASCL's message on the C stderr); such a trial now counts as explaining nothing."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linear_sum_assignment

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


# (steps, noise seed, noise / std(y)): before the fix this record printed an overflow RuntimeWarning
# and, twice, LAPACK's "On entry to DLASCL parameter number 4 had an illegal value" (a 2000-step
# record at 3e-3 with seed 2 printed the warnings alone; one record keeps the suite fast)
CASES = [(1500, 3, 1e-2)]


@pytest.mark.parametrize("steps, seed, level", CASES)
def test_noisy_zoh_identification_emits_nothing(capfd, steps, seed, level):
    u = np.zeros(steps)
    u[:20] = 1.0
    y = _zoh(u)
    noisy = y + level * np.std(y) * np.random.default_rng(seed).standard_normal(y.size)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ident = identify_damped(u, noisy, DT, integrator="zoh")
    out, err = capfd.readouterr()
    assert out == "" and err == "", (out, err)
    # and the fit still holds the model: every true pole has its own identified pole within 0.1
    # relative. A trial pole that overflows its column needs Re p dt N > 709, i.e. Re p > 470 rad/s
    # here, 30x the largest |p|: 0.1 tells a kept trial pole from the model's, while the 1e-2 noise
    # over 1.5 s leaves the lone real pole (-2, seen over 3 time constants) a few % off
    got = ident.model.poles
    assert got.size >= TRUE.poles.size
    cost = np.abs(TRUE.poles[:, None] - got[None, :]) / np.abs(TRUE.poles)[:, None]
    i, j = linear_sum_assignment(cost)
    assert float(cost[i, j].max()) <= 0.1
