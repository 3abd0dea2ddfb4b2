"""The damped verdict holds a failed comparison to the record, as the undamped one does: a correct
model the record cannot resolve is "unresolved" with its reason, a wrong one "disagree"."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from physzeros.algebra.chain import ChainSpec
from physzeros.physics.analysis import analyze_mjmodel
from physzeros.physics.build import to_spec
from physzeros.physics.simulate import simulate
from physzeros.validate import validate_mjmodel
from physzeros.validate.damped import analytic_record

SPEC = ChainSpec(masses=(1.0, 1.5, 2.0), b=(1.0, 0.0, 0.0), c=(0.0, 0.0, 1.0), k12=120.0, k23=80.0)


def _model(joint_damping=(0.0, 0.0, 0.0), tendon_damping=0.0, spec=SPEC):
    m = to_spec(spec).compile()
    m.dof_damping[:] = joint_damping
    m.tendon_damping[:] = [tendon_damping * k for k in m.tendon_stiffness]
    return m


@pytest.mark.parametrize("integrator, damping", [
    ("RK4", dict(joint_damping=(0.3, 0.0, 0.1), tendon_damping=0.01)),
    ("implicit", dict(joint_damping=(0.2, 0.3, 0.4))),  # mass-proportional: 0.2 * m_i
    ("implicitfast", dict(joint_damping=(0.2, 0.3, 0.4))),
])
def test_analytic_record_is_mujocos_record(integrator, damping):
    m = _model(**damping)
    an = analyze_mjmodel(m, name="chain")
    u = np.zeros(3000)
    u[:30] = 1.0
    r = simulate(m, u, integrator=integrator)
    y = analytic_record(an.linearization, r.u, r.dt, integrator)
    # two computations of one linear map (MuJoCo's steps and the polynomial/implicit map of the
    # linearisation): rounding of 3000 steps, ~1e-13 of the record; 1e-10 leaves room
    assert np.linalg.norm(y - r.y) <= 1e-10 * np.linalg.norm(r.y)


def test_a_slow_pole_the_record_cannot_resolve_is_unresolved_with_its_reason():
    # a free chain with a faint joint damper to ground: the rigid-body pair becomes poles at 0 and
    # -d/sum(m) ~ -4e-4 rad/s, a time constant of ~2500 s, over a record of a few seconds: it looks
    # like a rigid-body mode, so the identified model has alpha_R where the analysis has beta_R
    m = _model(joint_damping=(2e-3, 0.0, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v = validate_mjmodel(m, name="faint ground damper")
    assert v.verdict == "unresolved", v.reasons
    text = "; ".join(v.reasons)
    assert "longer than the" in text and "does not contradict the analysis" in text


def test_a_wrong_analysis_of_a_damped_model_is_disagree():
    # the analytic side is told spring23 is 2 % stiffer than the model simulated: the record contradicts it
    m = _model(tendon_damping=0.01)
    wrong = _model(tendon_damping=0.01, spec=ChainSpec(masses=SPEC.masses, b=SPEC.b, c=SPEC.c, k12=120.0,
                                                      k23=80.0 * 1.02))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v = validate_mjmodel(m, name="edited", analytic=analyze_mjmodel(wrong, name="edited"))
    assert v.verdict == "disagree", v.reasons
    assert any("contradicts the analysis" in r for r in v.reasons)


def test_an_mmp_zero_the_damping_does_not_see_agrees_when_identified_on_the_axis():
    # collocated at mass 1 with its own joint damper: the zeros are the resonances of masses 2-3
    # with mass 1 held, which the damper does not touch, so they stay exactly MMP; the noise-free
    # identification puts them within their 3 standard errors of the axis ("UNDECIDED" on its own),
    # which is what the analysis says: agree, not unresolved
    spec = ChainSpec(masses=(1.0, 1.5, 2.0), b=(1.0, 0.0, 0.0), c=(1.0, 0.0, 0.0), k12=120.0, k23=80.0)
    m = _model(joint_damping=(0.5, 0.0, 0.0), spec=spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v = validate_mjmodel(m, name="collocated, damper at the drive")
    assert "UNDECIDED" in v.identification.zero_types()
    assert v.analytic_structure == ("MMP",) * 4 == v.identified_structure
    assert v.verdict == "agree", v.reasons
