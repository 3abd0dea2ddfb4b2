"""The damped pipeline's fast paths against their slow twins: the identifier's analytic Jacobian and
covariance against central differences, its exact-Jacobian fits against the difference-Jacobian
fits, and the adaptive zero continuation of the damped analysis against the fixed-grid tracking."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import physzeros.algebra.damping as D
import physzeros.identify.damped as I
from physzeros.algebra.chain import chain_matrices, design_chain

MODELS = Path(__file__).resolve().parents[1] / "models"
DAMPED = sorted(p.name for p in MODELS.glob("damped_*.xml"))

#: two pairs, a real pole and both rigid-body terms: every kind of column the identifier builds
TRUE = D.DampedModalModel(np.array([-0.3 + 8j, -0.3 - 8j, -0.05 + 15j, -0.05 - 15j, -2.0]),
                          np.array([0.01 - 0.02j, 0.01 + 0.02j, -0.004 + 0.03j, -0.004 - 0.03j, 0.5]), 0.4, 0.1)


def _record(integrator: str, *, noise: float, dt: float = 1e-2, n: int = 1500, seed: int = 0):
    u = np.zeros(n)
    u[:5] = 1.0
    Phi, coef = I._columns_for(TRUE, u, dt, integrator)  # the identifier's own (exact) map of the model
    y = Phi @ coef
    return u, y + noise * np.std(y) * np.random.default_rng(seed).standard_normal(n), dt


@pytest.mark.parametrize("integrator", ["RK4", "zoh"])
def test_map_derivative_is_the_derivative_of_the_map(integrator):
    # poles with |p dt| on both sides of zoh's series branch (0.1); complex-analytic maps, so a
    # central difference along the real axis is the derivative; step 1e-4 |p|: truncation
    # ~(1e-4 |p| dt)^2 ~ 1e-11, rounding ~eps |beta| / (1e-4 |p|) ~ 1e-10 of beta' (beta' ~ dt^2/2)
    dt = 1e-2
    for p in (-0.3 + 8j, -2.0 + 0j, -5.0 + 30j, 0.2 + 2j):
        h = 1e-4 * abs(p)
        (mp, bp), (mm, bm) = I._map(np.array([p + h]), dt, integrator), I._map(np.array([p - h]), dt, integrator)
        dmu, dbe = I._map_derivative(p, dt, integrator)
        assert abs(dmu - (mp[0] - mm[0]) / (2 * h)) <= 1e-9 * abs(dmu), p
        assert abs(dbe - (bp[0] - bm[0]) / (2 * h)) <= 1e-9 * abs(dbe), p


@pytest.mark.parametrize("integrator", ["RK4", "zoh"])
def test_variable_projection_jacobian_equals_central_differences(integrator):
    u, y, dt = _record(integrator, noise=1e-3)
    prob = I._Problem(u, y / np.std(y), dt, integrator, 2, 1, (True, True), exact=True)
    x = np.array([-0.31, -0.06, 8.01, 15.02, -1.9])  # off the minimum: the residual term counts too
    J = prob.jac(x)
    h = 1e-4  # rounding of the residual differences ~eps ||y||/h ~ 1e-12; truncation h^2 ~ 1e-8
    Jd = np.column_stack([(prob.residual(x + h * e) - prob.residual(x - h * e)) / (2 * h) for e in np.eye(x.size)])
    err = np.max(np.abs(J - Jd), axis=0) / np.max(np.abs(Jd), axis=0)
    assert np.all(err <= 1e-5), err


@pytest.mark.parametrize("integrator", ["RK4", "zoh"])
def test_analytic_covariance_equals_the_difference_covariance(integrator):
    u, y, dt = _record(integrator, noise=1e-4)
    prob = I._Problem(u, y / np.std(y), dt, integrator, 2, 1, (True, True), exact=True)
    x, _ = I._fit(prob, np.array([-0.3, -0.05, 8.0, 15.0, -2.0]))
    t1, c1 = I._covariance(prob, x)
    t2, c2 = I._covariance_differences(prob, x)
    np.testing.assert_array_equal(t1, t2)
    # the differences' Jacobian is off by their rounding (~1e-9 relative, step 1e-7 of each
    # parameter), which (J^T J)^-1 amplifies by its condition: standard errors agree to 1e-5
    s1, s2 = np.sqrt(np.diag(c1)), np.sqrt(np.diag(c2))
    assert np.max(np.abs(s1 / s2 - 1)) <= 1e-5, s1 / s2 - 1


def _shipped_records():
    from physzeros.validate import validate

    out = []
    for file in DAMPED:
        r = validate(MODELS / file).response
        out.append((file, r.u, r.y, r.dt, r.integrator))
    u, y, dt = _record("zoh", noise=0.0, dt=1e-3, n=2000)
    return out + [("zoh, non-proportional", u, y, dt, "zoh")]


def test_exact_jacobian_fits_equal_the_difference_fits_on_noise_free_records():
    """The fast path (analytic Jacobian, taken where the Hankel matrix shows a noise-free record)
    against its slow twin (the Jacobian by differences, as before): the same fit to rounding."""
    for name, u, y, dt, integ in _shipped_records():
        us, ys = u / np.max(np.abs(u)), y / np.sqrt(np.mean(y * y))
        sub = I.Subspace(us, ys, n_rows=24)
        q = I._gap_rank(sub)
        assert q is not None, name  # noise-free: a gap, so the identifier takes the exact path
        fast = I._rank_fit(sub, q, us, ys, dt, integ, exact=True)
        slow = I._rank_fit(sub, q, us, ys, dt, integ, exact=False)
        assert fast[1].analytic and not slow[1].analytic
        # both at the floor (relative residual ~1e-14); the poles agree to rounding of the
        # refinement (1e-13 of the largest pole: a few hundred eps, the fits' own floor)
        assert fast[0] <= I.FLOOR and slow[0] <= I.FLOOR, name
        pf, rf = fast[1].split(fast[2])
        ps, rs = slow[1].split(slow[2])
        scale = np.max(np.abs(np.concatenate([ps, rs])))
        assert np.max(np.abs(np.concatenate([pf - ps, rf - rs]))) <= 1e-13 * scale, name


def test_a_noisy_record_keeps_the_difference_jacobian():
    # no Hankel gap: the fits keep the Jacobian by differences, so noisy results are those of before
    u, y, dt = _record("zoh", noise=1e-4, seed=2)
    ys = y / np.sqrt(np.mean(y * y))
    assert I._gap_rank(I.Subspace(u, ys, n_rows=24)) is None
    calls = []
    jac = I._Problem.jac

    def spy(self, x):
        calls.append(1)
        return jac(self, x)

    I._Problem.jac = spy
    try:
        ident = I.identify_damped(u, y, dt, integrator="zoh")
    finally:
        I._Problem.jac = jac
    assert calls == [] and ident.model.poles.size == 5


def _systems():
    """Shipped damped models, the paper's cases with Rayleigh damping, single dampers on random chains."""
    from physzeros.physics.linearize import linearize
    from physzeros.physics.mjcf import load_model

    out = []
    for file in DAMPED:
        lin = linearize(load_model(MODELS / file))
        out.append((file, lin.M, lin.C, lin.K, lin.b, lin.c))
    rng = np.random.default_rng(3)
    for res in ((1.0, 0.5, 0.5), (1.0, -1.0, -1.0), (1.0, -0.3, 0.8), (1.0, 0.2, -0.9)):
        M, K, b, c = chain_matrices(design_chain(eta=0.5, omega_v=20.0, residues=res))
        for C in (0.5 * M, 0.002 * K, 0.3 * M + 0.001 * K):
            out.append((f"rayleigh {res}", M, C, K, b, c))
        e = np.zeros(3)
        i = int(rng.integers(0, 2))
        e[i], e[i + 1] = 1.0, -1.0
        out.append((f"damper {res}", M, rng.uniform(0.05, 3.0) * np.outer(e, e), K, b, c))
    # the case that needs the pair convention: an MMP pair meets on the real axis and splits
    M = np.diag([1.0, 0.1978022, 1.0])
    K = np.array([[36.0, -36.0, 0.0], [-36.0, 72.0, -36.0], [0.0, -36.0, 36.0]])
    C = 2.53188597 * np.array([[1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    out.append(("pair meets on the axis", M, C, K, np.array([1.0, 0.0, 0.0]), np.array([0.3, 1.9978022, -0.1])))
    for seed in range(12):
        r = np.random.default_rng(seed)
        n = int(r.integers(3, 6))
        m, k = r.uniform(0.5, 3.0, n), r.uniform(50.0, 400.0, n - 1)
        K = np.zeros((n, n))
        for i in range(n - 1):
            K[i : i + 2, i : i + 2] += k[i] * np.array([[1.0, -1.0], [-1.0, 1.0]])
        if seed % 2:
            K[0, 0] += r.uniform(10.0, 100.0)
        b = np.zeros(n)
        b[int(r.integers(0, n))] = 1.0
        e = np.zeros(n)
        i = int(r.integers(0, n - 1))
        e[i], e[i + 1] = 1.0, -1.0
        C = r.uniform(0.01, 5.0) * np.outer(e, e) if seed % 3 else np.diag(r.uniform(0.0, 2.0, n))
        out.append((f"random {seed}", np.diag(m), C, K, b, r.uniform(-1.0, 1.0, n)))
    return out


def test_adaptive_continuation_equals_the_grid_tracking():
    """damped_zeros' adaptive continuation (fast path) against track_zeros on the 12-step grid
    (its slow twin): the same zeros, bit for bit (both are the pencil at t = 1), each continuing
    from the same undamped zero."""
    steps = []
    cont = D._continue_zeros

    def spy(*args, **kw):
        calls = []
        tz = D.transfer_zeros

        def count(*a, **k):
            calls.append(1)
            return tz(*a, **k)

        D.transfer_zeros = count
        try:
            return cont(*args, **kw)
        finally:
            D.transfer_zeros = tz
            steps.append(len(calls))

    D._continue_zeros = spy
    try:
        for name, M, C, K, b, c in _systems():
            fast = D.damped_zeros(M, C, K, b, c)
            slow = D.damped_zeros(M, C, K, b, c, steps=12)
            assert fast == slow, name
    finally:
        D._continue_zeros = cont
    # and it is the fast path: the shipped models take 3 pencils (t = 1e-6, 1e-3, 1), not 12
    assert steps[: len(DAMPED)] == [3] * len(DAMPED), steps


def test_a_pair_meeting_on_the_real_axis_has_one_convention():
    name, M, C, K, b, c = _systems()[-13]
    assert name == "pair meets on the axis"
    zs = [z for z in D.damped_zeros(M, C, K, b, c) if z.s.imag == 0.0]
    assert len(zs) == 2 and all(z.undamped_type == "MMP" for z in zs)
    # the real zero nearer the origin continues the upper zero of the undamped pair
    near, far = sorted(zs, key=lambda z: abs(z.s))
    assert near.undamped_s.imag > 0 and far.undamped_s == near.undamped_s.conjugate()


@pytest.mark.parametrize("integrator", ["RK4", "zoh"])
def test_newton_propagation_equals_the_moved_models(integrator):
    """Standard errors of the poles and of the zeros' real parts: read from theta and one Newton
    step per covariance column (fast path) against the moved models' own poles and pencil zeros
    (slow twin), on a record with noise 1e-11 of the signal (below the Hankel gap, so the fast
    path's record, and above rounding, so the errors mean something)."""
    u, y, dt = _record(integrator, noise=1e-11)
    us, ys = u / np.max(np.abs(u)), y / np.sqrt(np.mean(y * y))
    sub = I.Subspace(us, ys, n_rows=24)
    q = I._gap_rank(sub)
    assert q is not None
    rel, prob, x = I._rank_fit(sub, q, us, ys, dt, integrator, exact=True)
    prob, x, known = I._prune(prob, x, 3.0)
    args = (prob, x, float(np.max(np.abs(u))), float(np.sqrt(np.mean(y * y))), integrator, dt)
    calls = []
    newton = I._propagate_newton

    def spy(*a):
        out = newton(*a)
        calls.append(out is not None)
        return out

    I._propagate_newton = spy
    try:
        fast = I._result(*args, known=known)
        prob.analytic = False  # the slow twin: every moved model through DampedModalModel and its pencil
        slow = I._result(*args, known=known)
    finally:
        I._propagate_newton = newton
    assert calls == [True]
    assert fast.zeros.size == slow.zeros.size == 6 and np.array_equal(fast.model.poles, slow.model.poles)
    # poles: the same differences up to the rounding of theta + step (eps |p| against steps of
    # ~1e-12 |p|: 1e-4); zeros: the pencil's rounding of each moved zero (~1e-15 |z| against steps
    # of ~1e-12 |z|) and Newton's second-order term (1e-12): 1e-2
    np.testing.assert_allclose(fast.pole_std, slow.pole_std, rtol=1e-4)
    np.testing.assert_allclose(fast.zero_re_std, slow.zero_re_std, rtol=1e-2)
