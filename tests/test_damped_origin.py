"""A damped zero at the origin is ORIGIN in the analysis, by the one rule (damping.ORIGIN_RTOL) that
damped placement and the identified types use, and agrees with the undamped ORIGIN pair."""

from __future__ import annotations

import numpy as np
import pytest

from physzeros.algebra import damped_placement
from physzeros.algebra import damping as D
from physzeros.algebra.modal import ModalModel
from physzeros.physics.analysis import analyze

# ground -k1- m1 -k2- m2, force on m1, the sensor reads x2 - x1: statically m2 follows m1, so
# G(0) = 0, and m2 s^2 x2 = -k2 (x2 - x1) gives the double zero at the origin (an s^2 factor)
M = np.diag([1.0, 2.0])
K = np.array([[3.0, -1.0], [-1.0, 1.0]])
B = np.array([1.0, 0.0])
C_SENSOR = np.array([-1.0, 1.0])
TENDON = np.array([[1.0, -1.0], [-1.0, 1.0]])
# (damping matrix, the zeros it leaves besides the origin): a damper across spring 2 (c2 s adds to
# k2: still s^2 x2), stiffness-proportional (same), mass-proportional a M (m2 s^2 + a m2 s: one
# zero moves to -a), a joint damper d on m2 (m2 s^2 + d s: to -d/m2), a joint damper on m1 (m1 is
# not in the factor: the double zero stays)
CASES = {
    "tendon damper": (0.05 * TENDON, []),
    "stiffness-proportional": (0.1 * K, []),
    "mass-proportional": (0.1 * M, [-0.1]),
    "joint damper on m2": (np.diag([0.0, 0.1]), [-0.05]),
    "joint damper on m1": (np.diag([0.1, 0.0]), []),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_double_zero_at_the_origin_is_origin_not_a_split_nmp_pair(name):
    C, others = CASES[name]
    # the undamped model's own ORIGIN pair (N(S)'s constant term vanishes: modal.DEGREE_RTOL)
    assert [z.type for z in ModalModel.from_matrices(M, K, B, C_SENSOR).zeros()] == ["ORIGIN", "ORIGIN"]
    scale = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
    raw = D.transfer_zeros(M, C, K, B, C_SENSOR)
    at0 = raw[np.abs(raw) <= D.ORIGIN_RTOL * scale]
    # the pencil splits the pair by ~sqrt(eps) of the scale (that is the bug this pins): it is off 0,
    # yet 60x inside the origin's tolerance
    assert at0.size == 2 - len(others)
    an = D.damped_analysis(M, C, K, B, C_SENSOR)
    types = sorted(z.type for z in an.zeros)
    assert types.count("ORIGIN") == 2 - len(others) and an.nmp_count == 0, [(z.s, z.type) for z in an.zeros]
    for z in an.zeros:
        # every zero continues from the undamped origin pair; the ORIGIN ones sit at exactly 0
        assert z.undamped_type == "ORIGIN"
        if z.type == "ORIGIN":
            assert z.s == 0j
    rest = sorted(z.s.real for z in an.zeros if z.type != "ORIGIN")
    # simple real zeros from a 5x5 pencil of unit-scaled entries: rounding ~1e-15; 1e-12 leaves room
    np.testing.assert_allclose(rest, others, rtol=1e-12)
    assert all(z.type == "RMP" for z in an.zeros if z.type != "ORIGIN")
    # as the damping goes to 0 the damped types become the undamped ones: ORIGIN, ORIGIN
    faint = D.damped_analysis(M, 1e-9 * C, K, B, C_SENSOR)
    assert [z.type for z in faint.zeros] == ["ORIGIN", "ORIGIN"]
    # damped placement types through the same function: the same types on the same zeros
    assert damped_placement.ORIGIN_RTOL is D.ORIGIN_RTOL
    assert sorted(D.zero_type(z, scale=scale) for z in raw) == types


def test_rayleigh_closed_form_puts_the_pair_at_the_origin_exactly():
    # the undamped S* = 0 root through s^2 + (a - b S*) s - S* = 0: s = 0 and s = -a, exactly
    modal = ModalModel.from_matrices(M, K, B, C_SENSOR)
    for a, b in ((0.1, 0.0), (0.0, 0.1), (0.2, 0.01)):
        z = D.rayleigh_zeros(modal, a, b)
        assert np.count_nonzero(z == 0) == (2 if a == 0 else 1)


def test_a_zero_near_but_off_the_origin_keeps_its_type():
    # the rule is a tolerance of QZ's split, not a pull: a zero 1e-4 of the scale off 0 is typed by
    # its half plane (s^2 + (a - b S*) s - S* with S* = 0 has the root -a: RMP at -1e-4 scale)
    modal = ModalModel.from_matrices(M, K, B, C_SENSOR)
    scale = float(modal.omegas.max())
    z = D.rayleigh_zeros(modal, 1e-4 * scale, 0.0)
    types = sorted(D.zero_type(s, scale=scale) for s in z)
    assert types == ["ORIGIN", "RMP"]
    assert D.zero_type(complex(2e-6 * scale, 0.0), scale=scale) == "RNMP"
    assert D.zero_type(complex(0.5e-6 * scale, 0.0), scale=scale) == "ORIGIN"


MJCF = """<mujoco model="relative_sensor_origin">
  <option timestep="0.001" gravity="0 0 0" integrator="RK4" />
  <worldbody>
    <body name="m1"><inertial pos="0 0 0" mass="1" diaginertia="0.001 0.001 0.001" />
      <joint name="x1" type="slide" axis="1 0 0" stiffness="2" damping="{d1}" /></body>
    <body name="m2" pos="1 0 0"><inertial pos="0 0 0" mass="2" diaginertia="0.001 0.001 0.001" />
      <joint name="x2" type="slide" axis="1 0 0" /></body>
  </worldbody>
  <tendon>
    <fixed name="spring12" stiffness="1" springlength="0" damping="{d12}">
      <joint joint="x1" coef="-1" /><joint joint="x2" coef="1" /></fixed>
    <fixed name="drive_path" springlength="0"><joint joint="x1" coef="1" /></fixed>
  </tendon>
  <actuator><motor name="drive" tendon="drive_path" ctrllimited="false" forcelimited="false" /></actuator>
  <sensor><tendonpos tendon="spring12" name="relative" /></sensor>
</mujoco>
"""


@pytest.mark.parametrize("d1, d12", [(0.0, 0.05), (0.1, 0.0), (0.1, 0.05)])
def test_analyze_of_an_mjcf_relative_sensor_types_the_origin(tmp_path, d1, d12):
    path = tmp_path / "relative.xml"
    path.write_text(MJCF.format(d1=d1, d12=d12))
    an = analyze(path)
    assert an.modal.structure() == ("ORIGIN",)
    assert an.damped is not None
    d = an.damped.to_dict()
    assert d["nmp_count"] == 0
    assert [(z["re"], z["im"], z["type"]) for z in d["zeros"]] == [(0.0, 0.0, "ORIGIN")] * 2


def test_no_spurious_far_zeros_from_the_split_infinite_eigenvalues():
    # a random 4-mass chain with a damper on every spring (scripts/stress_damped_verdicts.py, seed 0):
    # c^T M^-1 b != 0, so G has relative degree 2 and exactly 2n - 2 = 6 zeros. QZ split the pencil's
    # infinite eigenvalues by ~1e-8, which INFINITE_RTOL = 1e-10 read as a CNMP pair at 6.4e8 rad/s
    # (3.6e7 times the largest frequency): a spurious NMP claim
    M = np.diag([1.00376449943, 0.889522906413, 0.622396058552, 1.40372722366])
    K = np.array([[27.6813472533, -27.6813472533, 0.0, 0.0], [-27.6813472533, 96.8445536864, -69.1632064331, 0.0],
                  [0.0, -69.1632064331, 149.5867150208, -80.4235085877], [0.0, 0.0, -80.4235085877, 80.4235085877]])
    C = np.array([[0.03722779496537228, -0.03722779496537228, 0.0, 0.0],
                  [-0.03722779496537228, 0.3133430151886784, -0.27611522022330615, 0.0],
                  [0.0, -0.27611522022330615, 0.31024108515207593, -0.03412586492876978],
                  [0.0, 0.0, -0.03412586492876978, 0.03412586492876978]])
    b, c = np.array([2.0, 2.0, 2.0, 1.0]), np.array([0.0, 0.0, 2.0, 1.0])
    assert abs(c @ np.linalg.solve(M, b)) > 1.0  # relative degree 2
    an = D.damped_analysis(M, C, K, b, c)
    assert len(an.zeros) == 6 and an.nmp_count == 0, [(z.s, z.type) for z in an.zeros]
    assert all(z.type == "CMP" for z in an.zeros)

    def G(s):
        return c @ np.linalg.solve(M * s * s + C * s + K, b)

    for z in an.zeros:
        # G vanishes at a zero: against G a relative 1e-3 away, ~ the zero's error / 1e-3 (1e-9 here)
        assert abs(G(z.s)) <= 1e-6 * abs(G(z.s * (1 + 1e-3)))
