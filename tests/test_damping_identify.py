"""Damped records: RK4 and zoh maps inverted exactly, the verdict on the shipped damped models,
undecided half planes reported as such, and the integrators refused with their reason."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from physzeros.algebra.damping import DampedModalModel
from physzeros.errors import InputError
from physzeros.identify.damped import identify_damped
from scipy.optimize import linear_sum_assignment


def assert_zeros_match(got, want, *, rtol, what=""):
    """Equal with multiplicity (assignment on distance), relative to the largest magnitude."""
    got, want = np.asarray(got, complex), np.asarray(want, complex)
    assert got.size == want.size, f"{what}: {got} vs {want}"
    cost = np.abs(got[:, None] - want[None, :])
    i, j = linear_sum_assignment(cost)
    err = float(np.max(cost[i, j], initial=0.0)) / max(float(np.max(np.abs(want), initial=0.0)), 1.0)
    assert err <= rtol, f"{what}: differ by {err:.3g} relative: {got} vs {want}"

MODELS = Path(__file__).resolve().parents[1] / "models"
DAMPED = sorted(p.name for p in MODELS.glob("damped_*.xml"))


def _zoh_record(model: DampedModalModel, u: np.ndarray, dt: float) -> np.ndarray:
    """The exact sampled response (matrix exponential of the block realisation): an independent twin."""
    A, B, C = model.realization()
    n = A.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = A * dt, B * dt
    E = scipy.linalg.expm(big)
    Ad, Bd = E[:n, :n], E[:n, n]
    x = np.zeros(n)
    y = np.empty(u.size)
    for k in range(u.size):
        y[k] = C @ x
        x = Ad @ x + Bd * u[k]
    return y


def test_zoh_record_of_a_nonproportional_model_is_inverted_exactly():
    true = DampedModalModel(np.array([-0.3 + 8j, -0.3 - 8j, -0.05 + 15j, -0.05 - 15j, -2.0]),
                            np.array([0.01 - 0.02j, 0.01 + 0.02j, -0.004 + 0.03j, -0.004 - 0.03j, 0.5]), 0.4, 0.1)
    dt = 1e-3
    u = np.zeros(2000)
    u[:20] = 1.0
    ident = identify_damped(u, _zoh_record(true, u, dt), dt, integrator="zoh")
    got = ident.model
    assert got.poles.size == 5 and got.alpha_R != 0 and got.beta_R != 0
    # exact data of the exact map: poles and zeros to the fit's floor (~1e-12 here)
    assert_zeros_match(got.poles, true.poles, rtol=1e-9, what="poles")
    assert_zeros_match(ident.zeros, true.zeros(), rtol=1e-8, what="zeros")


def test_euler_records_are_refused_with_the_reason():
    for integrator in ("Euler",):
        with pytest.raises(InputError, match="inverted exactly only for RK4, zoh"):
            identify_damped(np.ones(100), np.ones(100), 1e-3, integrator=integrator)


def test_a_zero_within_its_uncertainty_of_the_axis_is_undecided():
    # a lightly damped zero pair at -0.0011 +- 5.96j (Re/|s| ~ 2e-4)
    true = DampedModalModel(np.array([-0.002 + 8j, -0.002 - 8j]), np.array([-0.05j, 0.05j]), 1.0, 0.0)
    dt = 1e-3
    u = np.zeros(1500)
    u[:20] = 1.0
    y = _zoh_record(true, u, dt)
    quiet = identify_damped(u, y + 1e-5 * np.std(y) * np.random.default_rng(0).standard_normal(y.size), dt,
                            integrator="zoh", max_rank=4)
    # little noise: the half plane is decided, and right
    assert quiet.zero_types() == ("CMP", "CMP")
    noisy = identify_damped(u, y + 3e-3 * np.std(y) * np.random.default_rng(0).standard_normal(y.size), dt,
                            integrator="zoh", max_rank=4)
    # noise 3e-3 of the signal: Re s is within its 3 standard errors of 0, so undecided, not a flip;
    # the zeros are still where they belong to within those errors
    assert noisy.zero_types() == ("UNDECIDED", "UNDECIDED")
    assert_zeros_match(noisy.zeros, true.zeros(), rtol=1e-3, what="noisy zeros")
    assert np.all(np.abs(noisy.zeros.real - true.zeros().real[0]) <= 3 * noisy.zero_re_std)


@pytest.mark.parametrize("file", DAMPED)
def test_validate_agrees_on_the_shipped_damped_models(file):
    from physzeros.validate import validate

    v = validate(MODELS / file)
    assert getattr(v, "damped", False)
    assert v.agree, v.summary()
    # RK4 records invert exactly: zeros at the floor, far inside the 1e-8 the issue asks
    assert v.errors.zeros <= 1e-10 and v.errors.omega <= 1e-10
    assert v.analytic_structure == v.identified_structure
    assert v.verdict == "agree" and v.to_dict()["verdict"] == "agree"


def test_identify_cli_damped(capsys, tmp_path):
    import json

    from physzeros.cli import main

    rec = tmp_path / "r.npz"
    assert main(["simulate", str(MODELS / "damped_mmp_turned_nmp.xml"), "-o", str(rec)]) == 0
    capsys.readouterr()
    assert main(["identify", str(rec), "--damped", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # the MMP pair turned NMP is identified in the right half plane, decided (std ~1e-13)
    assert sorted(z["type"] for z in d["zeros"]) == ["CMP", "CMP", "CNMP", "CNMP"]
    assert main(["identify", str(rec), "--damped", "--integrator", "Euler"]) == 2
    assert "inverted exactly only for RK4" in capsys.readouterr().err


@pytest.mark.parametrize("integrator", ["implicit", "implicitfast"])
def test_implicit_records_of_mass_proportional_damping_invert_exactly(integrator):
    from physzeros.validate import validate

    # joint damping a m_i: MuJoCo's implicit matrix M + h diag(C) = (1 + h a) M is modal
    v = validate(MODELS / "damped_mass_proportional_real_pair.xml", integrator=integrator)
    assert v.agree, v.summary()
    assert v.errors.zeros <= 1e-10
    # tendon (stiffness-proportional) damping enters that matrix by its diagonal only: biased, refused
    with pytest.raises(InputError, match="biased unless the damping is diagonal and mass-proportional"):
        validate(MODELS / "damped_stiffness_proportional_real_pair.xml", integrator=integrator)


def test_validate_many_dispatches_damped_models_like_validate():
    from physzeros.physics.mjcf import load_model
    from physzeros.validate import validate_many

    names = ["damped_mass_proportional_real_pair.xml", "damped_stiffness_proportional_real_pair.xml"]  # one layout
    vs = validate_many([load_model(MODELS / n) for n in names], names=names)
    assert all(getattr(v, "damped", False) and v.agree for v in vs)


def _same_identification(a, b) -> bool:
    m, n = a.model, b.model
    return (np.array_equal(m.poles, n.poles) and np.array_equal(m.residues, n.residues)
            and m.alpha_R == n.alpha_R and m.beta_R == n.beta_R and np.array_equal(a.zeros, b.zeros)
            and np.array_equal(a.pole_std, b.pole_std) and np.array_equal(a.zero_re_std, b.zero_re_std)
            and a.fit_residual == b.fit_residual)


def test_rank_shortcut_is_the_search_bit_for_bit(monkeypatch):
    """The Hankel-rank shortcut (fast path) against the search from rank 1 up (its slow twin):
    the same fit, to the last bit, on the shipped models' RK4 records, a zoh record of
    non-proportional damping, and a noisy record (no gap: the shortcut declines, the search runs)."""
    import physzeros.identify.damped as D
    from physzeros.validate import validate

    records = []
    for file in DAMPED:
        r = validate(MODELS / file).response
        records.append((r.u, r.y, r.dt, r.integrator))
    true = DampedModalModel(np.array([-0.3 + 8j, -0.3 - 8j, -0.05 + 15j, -0.05 - 15j, -2.0]),
                            np.array([0.01 - 0.02j, 0.01 + 0.02j, -0.004 + 0.03j, -0.004 - 0.03j, 0.5]), 0.4, 0.1)
    u = np.zeros(2000)
    u[:20] = 1.0
    y = _zoh_record(true, u, 1e-3)
    records.append((u, y, 1e-3, "zoh"))
    noisy = y + 1e-4 * np.std(y) * np.random.default_rng(1).standard_normal(y.size)
    records.append((u, noisy, 1e-3, "zoh"))
    taken: list[bool] = []
    jump = D._jump

    def spy(*args, **kw):
        out = jump(*args, **kw)
        taken.append(out is not None)
        return out

    monkeypatch.setattr(D, "_jump", spy)
    for u_, y_, dt, integ in records:
        fast = D._identify_damped(u_, y_, dt, integrator=integ)
        slow = D._identify_damped(u_, y_, dt, integrator=integ, jump=False)
        # bit-identical, not merely close: the shortcut runs the search's own fit at the search's last rank
        assert _same_identification(fast, slow), integ
    # the shortcut was exercised on every noise-free record (a gap) and declined on the noisy one (none)
    assert taken == [True] * (len(records) - 1) + [False]



def test_covariance_factor_survives_a_semidefinite_covariance():
    # a lightly noisy record's nearly dependent parameters leave the covariance semi-definite to
    # rounding; Cholesky then raised LinAlgError out of identify_damped (a traceback): the factor
    # falls back to the symmetric square root, which still reproduces the covariance
    from physzeros.identify.damped import _factor

    v = np.array([1.0, -2.0, 3.0])
    cov = np.outer(v, v) - 1e-18 * np.eye(3)  # rank one, one eigenvalue slightly negative
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(cov + 1e-300 * np.eye(3))
    L = _factor(cov)
    # L L^T equals cov to the eigensolver's rounding: a few eps times ||cov|| = 14 (about 1e-14)
    np.testing.assert_allclose(L @ L.T, cov, rtol=0, atol=1e-13)
    full = np.array([[4.0, 1.0], [1.0, 3.0]])
    np.testing.assert_array_equal(_factor(full), np.linalg.cholesky(full + 1e-300 * np.eye(2)))
