"""Damped sweeps: the batched Rayleigh closed form against the pencil, zeta's definition, the rows
of a damped chain and MJCF study, and the one-line errors of damped study files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from physzeros.algebra.chain_modes import chain_modes
from physzeros.algebra.damping import damping_ratios, poles, transfer_zeros, zero_type
from physzeros.errors import StudyError
from physzeros.studies.analytic import chain_rayleigh_zeros, evaluate_chunk, rayleigh_of_zeta, zero_summary
from physzeros.studies.schema import parse_study, resolve_study

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


def _matrices(m, k12, k23, k13):
    M = np.diag(m)
    K = np.zeros((3, 3))
    for p, q, k in ((0, 1, k12), (1, 2, k23), (0, 2, k13)):
        K[p, p] += k
        K[q, q] += k
        K[p, q] -= k
        K[q, p] -= k
    return M, K


def _random_chains(n, seed):
    rng = np.random.default_rng(seed)
    m = rng.uniform(0.3, 5.0, (n, 3))
    k12, k23 = rng.uniform(5.0, 200.0, n), rng.uniform(5.0, 200.0, n)
    k13 = np.where(rng.random(n) < 0.3, rng.uniform(0.0, 50.0, n), 0.0)
    b = np.tile([1.0, 0.0, 0.0], (n, 1))
    c = rng.uniform(-1.0, 1.0, (n, 3))
    c[: n // 4] = b[: n // 4]  # collocated rows: all MMP
    # symmetric rows with a symmetric actuator and sensor: the antisymmetric mode is invisible (slow path)
    s = slice(n // 4, n // 4 + 5)
    m[s, 2] = m[s, 0]
    k23[s], k13[s] = k12[s], 0.0
    b[s], c[s] = [1.0, 0.0, 1.0], [1.0, 0.5, 1.0]
    a_ = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0.0, 1.0, n))
    b_ = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0.0, 0.02, n))
    return m, k12, k23, k13, b, c, a_, b_


def test_batched_rayleigh_equals_the_pencil_row_by_row():
    m, k12, k23, k13, b, c, a_, b_ = _random_chains(120, seed=3)
    w, r = chain_modes(m, k12, k23, k13, b, c)
    Z = chain_rayleigh_zeros(w, r, a_, b_)
    summary = zero_summary(Z)
    for i in range(len(a_)):
        M, K = _matrices(m[i], k12[i], k23[i], k13[i])
        zp = transfer_zeros(M, a_[i] * M + b_[i] * K, K, b[i], c[i])
        zc = Z[i][np.isfinite(Z[i].real)]
        assert zc.size == zp.size, (i, zp, zc)
        if zp.size:
            cost = np.abs(zp[:, None] - zc[None, :])
            ii, jj = linear_sum_assignment(cost)
            # two independent computations in double precision: QZ is backward stable to ~1e-15 of
            # the pencil's norm; 1e-10 of the largest zero leaves room for the conditioning of
            # close zero pairs and is the bar
            assert cost[ii, jj].max() <= 1e-10 * np.abs(zp).max(), i
        scale = float(w[i].max())
        nmp = sum(zero_type(z, scale=scale) in ("CNMP", "RNMP") for z in zp)
        assert summary["nmp_count"][i] == nmp, i


def test_zeta_gives_the_first_flexible_mode_that_damping_ratio():
    m, k12, k23, k13, b, c, _, _ = _random_chains(10, seed=5)
    w, _ = chain_modes(m, k12, k23, k13, b, c)
    zeta = np.linspace(0.01, 0.4, 10)
    a, bb = rayleigh_of_zeta(w, zeta)
    assert np.all(a == 0.0)
    for i in range(10):
        M, K = _matrices(m[i], k12[i], k23[i], k13[i])
        p = poles(M, bb[i] * K, K)
        flex = p[(p.imag > 0)]
        om, z = damping_ratios(flex)
        # the damped pole of mode 1 has |p| = omega_1 and ratio zeta exactly under b K (modal
        # decoupling): eigenvalue rounding only
        j = int(np.argmin(om))
        assert om[j] == pytest.approx(w[i][w[i] > 0].min(), rel=1e-12)
        assert z[j] == pytest.approx(zeta[i], rel=1e-10)


def test_summary_sides_and_counts_on_known_zeros():
    z = np.array([[-1 + 2j, -1 - 2j, 0.5, np.nan],
                  [3j, -3j, -2.0, np.nan],
                  [0.1 + 5j, 0.1 - 5j, -0.2, -7.0],
                  [np.nan, np.nan, np.nan, np.nan]])
    s = zero_summary(z)
    assert s["nmp_count"].tolist() == [1, 0, 2, 0]
    assert s["min_abs_re"][:3].tolist() == [0.5, 0.0, 0.1]
    assert np.isnan(s["min_abs_re"][3])
    assert s["min_abs_re_side"].tolist() == [1, 2, 1, -1]  # right, axis, right, none
    tie = zero_summary(np.array([[-1 + 2j, -1 - 2j, 1 + 2j, 1 - 2j]]))  # an undamped quartet
    assert tie["min_abs_re_side"].tolist() == [1]


CHAIN = """
depth = "analytic"
[base]
masses = [1.0, 2.0, 1.0]
k12 = 100.0
k23 = 100.0
b = [1.0, 0.0, 0.0]
c = [0.0, 0.0, 1.0]
{extra}
[vary]
{vary}
"""


def _study(text, base_dir=ROOT):
    return resolve_study(parse_study(text), base_dir=base_dir)


def test_chain_study_rows_carry_the_damped_results():
    st = _study(CHAIN.format(extra="", vary="zeta = { linspace = [0.0, 0.2, 5] }\nc1 = { values = [-0.5, 0.3, 0.8] }"))
    assert st.damped
    t = evaluate_chunk(st, 0).table.to_pydict()
    M, K = _matrices(np.array([1.0, 2.0, 1.0]), 100.0, 100.0, 0.0)
    for i in range(st.count):
        zeta, c1 = t["zeta"][i], t["c1"][i]
        assert t["zeta_1"][i] == pytest.approx(zeta, rel=1e-12, abs=1e-15)
        bb = t["damping_b"][i]
        assert t["damping_a"][i] == 0.0 and t["damping"][i] == ("rayleigh" if zeta > 0 else "none")
        zp = transfer_zeros(M, bb * K, K, np.array([1.0, 0, 0]), np.array([c1, 0, 1.0]))
        scale = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
        assert t["nmp_count"][i] == sum(zero_type(z, scale=scale) in ("CNMP", "RNMP") for z in zp)
        j = int(np.argmin(np.abs(zp.real)))
        # the pencil's |Re| agrees to its rounding (1e-10 of the largest zero, as above)
        assert t["min_abs_re"][i] == pytest.approx(abs(zp[j].real), abs=1e-10 * np.abs(zp).max())
    # stiffness-proportional damping moves a real RNMP zero away from the axis, never across: the
    # MMP+RMP-RNMP rows (c1 = -0.5) keep one NMP zero at every zeta ...
    rnmp = [n for zeta, c1, n in zip(t["zeta"], t["c1"], t["nmp_count"]) if c1 == -0.5]
    assert rnmp == [1] * 5
    # ... but a CMP-CNMP quartet's pair sums to b Re(S*) - a < 0: both zeros move left and the CNMP
    # pair of c1 = 0.8 crosses into the left half plane by zeta = 0.2 (the pencil agrees, above)
    quartet = [n for zeta, c1, n in zip(t["zeta"], t["c1"], t["nmp_count"]) if c1 == 0.8]
    assert quartet == [2, 2, 2, 2, 0]


def test_rayleigh_a_b_in_base_and_undamped_studies_unchanged():
    damped = _study(CHAIN.format(extra="rayleigh_a = 0.2\nrayleigh_b = 0.001", vary="c1 = { values = [0.5] }"))
    und = _study(CHAIN.format(extra="", vary="c1 = { values = [0.5] }"))
    assert damped.damped and not und.damped
    assert "damping" not in und.base.canonical() and damped.hash != und.hash
    td = evaluate_chunk(damped, 0).table
    tu = evaluate_chunk(und, 0).table
    assert "nmp_count" not in tu.column_names
    assert td.column_names[: tu.num_columns] == tu.column_names
    assert td["damping_a"][0].as_py() == 0.2 and td["damping_b"][0].as_py() == 0.001


def test_mjcf_damping_parameter_rows_equal_each_models_analysis():
    import mujoco

    from physzeros.physics.analysis import analyze_mjmodel
    from physzeros.physics.mjcf import load_model

    text = f"""
depth = "analytic"
[base]
mjcf = "{MODELS / 'damped_mmp_turned_nmp.xml'}"
[vary]
x3.damping = {{ values = [0.0, 1.0, 2.5] }}
"""
    st = _study(text)
    p = st.parameters[0]
    assert p.target == "dof_damping" and p.unit == "N s/m"
    t = evaluate_chunk(st, 0).table.to_pydict()
    model = load_model(MODELS / "damped_mmp_turned_nmp.xml")
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "x3")
    for i, d in enumerate((0.0, 1.0, 2.5)):
        model.dof_damping[model.jnt_dofadr[jid]] = d
        an = analyze_mjmodel(model, name="m")
        if d == 0.0:
            assert an.damped is None and t["damping"][i] == "none" and t["min_abs_re_side"][i] == "axis"
            assert t["nmp_count"][i] == 0
            continue
        assert t["damping"][i] == an.damped.damping.kind == "non-proportional"
        assert t["nmp_count"][i] == an.damped.nmp_count == 2  # the shipped model's MMP pair turned NMP
        zs = [z.s for z in an.damped.zeros]
        assert t["min_abs_re"][i] == min(abs(z.real) for z in zs)
        assert t["min_abs_re_side"][i] == "right"


@pytest.mark.parametrize(
    "extra, vary, depth, needle",
    [
        ("rayleigh_b = -0.1", "c1 = { values = [0.5] }", "analytic", "damping must be >= 0"),
        ("", "rayleigh_a = { linspace = [-1.0, 1.0, 3] }", "analytic", "the damping goes negative"),
        ("zeta = 0.1", "rayleigh_b = { values = [0.01] }", "analytic", "cannot be combined"),
        ("zeta = 0.0", "rayleigh_b = { values = [0.01] }", "analytic", "cannot be combined"),
        ("zeta = 0.1\nrayleigh_a = 0.1", "c1 = { values = [0.5] }", "analytic", "not both"),
    ],
)
def test_bad_damped_chain_studies_get_one_line_errors(extra, vary, depth, needle):
    text = CHAIN.format(extra=extra, vary=vary).replace('depth = "analytic"', f'depth = "{depth}"')
    with pytest.raises(StudyError, match=needle) as e:
        _study(text)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "key, needle",
    [
        ("nosuch.damping", "varies the damping of a named joint or tendon"),
        ('"body:mass3.damping"', "unknown qualifier 'body'"),
        ('"tendon:x3.damping"', "unknown parameter"),
    ],
)
def test_bad_mjcf_damping_names(key, needle):
    text = f"""
[base]
mjcf = "{MODELS / 'damped_mmp_turned_nmp.xml'}"
[vary]
{key} = {{ values = [1.0] }}
"""
    with pytest.raises(StudyError, match=needle) as e:
        _study(text)
    assert "\n" not in str(e.value)
