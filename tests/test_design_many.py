"""The experiment's design read for many models at once (``design_many``) against ``design`` one by one.

``design_many`` asks ``linear_by_construction_many`` and ``_geometries`` once
per layout, on stacked fields, instead of ``linear_by_construction`` and
``geometry`` per model. The twin tests: on every kind of model the suite has,
grouped by layout as the batch groups them, and on one layout's chains edited
so that each differs where it matters (rotated frames, limits, springs,
contacts), every answer must be the one-model answer bit for bit; and the
designs (input, amplitude, rule, limits) and the first refusal must be the loop's.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from physzeros.errors import PhyszerosError
from physzeros.physics import simulate as sm
from physzeros.physics.analysis import analyze_mjmodel
from physzeros.physics.mjcf import layout, load_model_string, select
from physzeros.validate.experiment import _modes_many, _modes_of, design, design_many
from test_linearize import ERRORS
from test_linearize_scratch import _chains, _xmls


@pytest.fixture(scope="module")
def corpus():
    ms = []
    for xml in _xmls() + [xml for xml, _, _ in ERRORS.values()] + _chains(30, 777):
        try:
            ms.append(load_model_string(xml))
        except PhyszerosError:
            continue
    return ms


def _by_layout(models):
    groups: dict = {}
    for m in models:
        groups.setdefault(layout(m), []).append(m)
    return list(groups.values())


def _sensor(m):
    try:
        sel = select(m)
        sm._sensor_adr(m, sel)
    except PhyszerosError:
        return None
    return sel.sensor_id


def _same_geometry(a, b) -> bool:
    return (np.array_equal(a.length_scales, b.length_scales) and a.length_scales.dtype == b.length_scales.dtype
            and a.coordinate_scale == b.coordinate_scale and a.rest == b.rest)


def _edited(model, edit):
    m = model.__copy__()
    edit(m)
    return m


#: Edits of a compiled chain that keep its layout and change what the geometry or linearity answers.
EDITS = {
    "rotated body": lambda m: m.body_quat.__setitem__(2, [0.0, 0.0, 0.0, 1.0]),
    "moved body": lambda m: m.body_pos.__setitem__(3, [4.0, 0.5, 0.0]),
    "bodies close together": lambda m: m.body_pos.__setitem__(2, [0.25, 0.0, 0.0]),
    "offset qpos0": lambda m: m.qpos0.__setitem__(0, 7.0),
    "joint limit": lambda m: m.jnt_limited.__setitem__(1, 1),
    "polynomial spring": lambda m: m.tendon_stiffnesspoly.__setitem__((0, 0), 5.0),
    "dead band": lambda m: m.tendon_lengthspring.__setitem__(1, [-0.1, 0.1]),
    "plastic joint spring": lambda m: m.jnt_springyield.__setitem__(0, 1.0),
    "frictionloss": lambda m: m.dof_frictionloss.__setitem__(2, 0.1),
    "contacts off": lambda m: setattr(m.opt, "disableflags",
                                      m.opt.disableflags | int(mujoco.mjtDisableBit.mjDSBL_CONTACT)),
}


@pytest.mark.parametrize("floats", [sm.GEOMETRY_FLOATS, 100])  # 100: blocks of one model
def test_geometries_of_a_layout_equal_each_models_geometry(corpus, monkeypatch, floats):
    monkeypatch.setattr(sm, "GEOMETRY_FLOATS", floats)
    base = [load_model_string(x) for x in _chains(4, 99)]
    edited = [_edited(base[i % 4], e) for i, e in enumerate(EDITS.values())]
    groups = _by_layout(corpus) + [base + edited]
    assert any(len(g) >= 10 for g in groups) and len({layout(m) for m in base + edited}) == 1
    n = 0
    for g in groups:
        sensors = [_sensor(m) for m in g]
        for m, s, got in zip(g, sensors, sm._geometries(g, sensors)):
            assert _same_geometry(got, sm._geometry(m, s))
            n += 1
    assert n >= 100
    # the edits that move a body change the answer (a neighbour's would have shown); a rotated body (which
    # moves no child here) takes the one-model path
    for name in ("moved body", "bodies close together", "offset qpos0"):
        i = list(EDITS).index(name)
        assert not _same_geometry(sm._geometry(edited[i], 0), sm._geometry(base[i % 4], 0)), name


def test_linear_by_construction_of_a_layout_equals_each_models(corpus):
    base = [load_model_string(x) for x in _chains(4, 98)]
    edited = [_edited(base[i % 4], e) for i, e in enumerate(EDITS.values())]
    want_edited = [sm.linear_by_construction(m) for m in edited]
    assert not all(want_edited) and any(want_edited)  # some edits break it, some keep it
    for g in _by_layout(corpus) + [base + edited]:
        got = sm.linear_by_construction_many(g)
        assert got.dtype == bool and got.tolist() == [sm.linear_by_construction(m) for m in g]


def _analysed(models):
    out = []
    for m in models:
        try:
            out.append((m, analyze_mjmodel(m, name="m")))
        except PhyszerosError:
            continue
    return out


def _design_outcome(fn):
    try:
        return fn()
    except PhyszerosError as exc:
        return (type(exc), str(exc))


def _same_design(a, b) -> bool:
    if isinstance(a, tuple) or isinstance(b, tuple):
        return a == b
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) if f.name == "u"
               else getattr(a, f.name) == getattr(b, f.name) for f in dataclasses.fields(a))


def test_design_many_equals_design_one_by_one(corpus):
    pairs = _analysed(corpus)
    ms, an = [m for m, _ in pairs], [a for _, a in pairs]
    for periods in (2.0, 3.0):
        for kind in ("pulse", "random"):
            want = [_design_outcome(lambda m=m, a=a: design(m, a, float(m.opt.timestep), input_kind=kind,
                                                                periods=periods)) for m, a in pairs]
            ok = [i for i, w in enumerate(want) if not isinstance(w, tuple)]
            assert len(ok) >= 60
            got = design_many([ms[i] for i in ok], [an[i] for i in ok], [float(ms[i].opt.timestep) for i in ok],
                              input_kind=kind, periods=periods)
            for i, g in zip(ok, got):
                assert _same_design(g, want[i]), f"model {i}: {kind}, {periods} periods"


def test_design_many_raises_the_first_refusal_as_the_loop_does():
    ms = [load_model_string(x) for x in _chains(4, 31)]
    pairs = _analysed(ms)
    dts = [float(m.opt.timestep) for m in ms]
    dts[2] = 10.0  # omega dt beyond RK4's stable range: refused before simulating
    with pytest.raises(PhyszerosError) as loop:
        [design(m, a, dt, periods=2.0) for (m, a), dt in zip(pairs, dts)]
    with pytest.raises(PhyszerosError) as many:
        design_many(ms, [a for _, a in pairs], dts, periods=2.0)
    assert (type(many.value), str(many.value)) == (type(loop.value), str(loop.value))


def test_modes_of_a_stack_equal_each_models_modes(corpus):
    # numpy's LAPACK and BLAS gufuncs (cholesky, inv, eigh, matmul) take each matrix of a stack as alone: the
    # design's mass-normalised modes of many models at once are each model's, bit for bit
    lins = [a.linearization for _, a in _analysed(corpus)]
    rng = np.random.default_rng(20261215)
    for n in (1, 2, 3, 5, 8):
        for _ in range(40):
            stack = []
            for _ in range(int(rng.integers(2, 12))):
                A, B = rng.normal(size=(n, n)), rng.normal(size=(n, n))
                M = A @ A.T + n * np.eye(n) if rng.random() < 0.5 else np.diag(rng.uniform(0.1, 10.0, n))
                K = (B @ B.T) * 10.0 ** rng.uniform(-2, 4)
                if rng.random() < 0.3:
                    K[0, :] = K[:, 0] = 0.0  # a rigid-body mode
                stack.append(dataclasses.replace(lins[0], M=0.5 * (M + M.T), K=0.5 * (K + K.T),
                                                 b=rng.normal(size=n), c=rng.normal(size=n), qpos0=np.zeros(n),
                                                 C=np.zeros((n, n)), dofs=()))
            lins.extend(stack)
    by_size: dict = {}
    for lin in lins:
        by_size.setdefault(lin.n_dofs, []).append(lin)
    assert sum(len(v) for v in by_size.values()) >= 1000
    for group in by_size.values():
        for lin, got in zip(group, _modes_many(group)):
            assert all(np.array_equal(a, b) for a, b in zip(got, _modes_of(lin)))


def test_lean_design_equals_design_bit_for_bit(corpus):
    # _design_lean is _design in Python floats (numpy sums fewer than 8 terms left to right, as a Python
    # loop from 0 does): every field must be the twin's bits, for every input kind and at timesteps that
    # reach the lift to the rounding floor, the actuator's force range and a stability refusal (None there)
    from physzeros.validate.experiment import _design, _design_lean

    base = [load_model_string(x) for x in _chains(6, 97)]
    far = lambda m: m.body_pos.__setitem__(1, [3e6, 0.0, 0.0])  # coordinates of 3e6 m: the lift's floor  # noqa: E731
    ranged = lambda m: (m.actuator_forcelimited.__setitem__(0, 1),  # noqa: E731
                        m.actuator_forcerange.__setitem__(0, [-1e-7, 1e-7]))
    clamped = lambda m: (m.actuator_ctrllimited.__setitem__(0, 1),  # noqa: E731
                         m.actuator_ctrlrange.__setitem__(0, [-2e-7, 3e-7]))
    pairs = _analysed(corpus) + _analysed([_edited(m, e) for m in base for e in (far, ranged, clamped)])
    assert len(pairs) >= 60
    answered = refused = 0
    branches: set = set()
    for m, a in pairs:
        lin = a.linearization
        try:
            sel = select(m, actuator=a.actuator, sensor=a.sensor)
            geo = sm._geometries([m], [sel.sensor_id])[0]
            modes = _modes_of(lin)
        except (PhyszerosError, np.linalg.LinAlgError):
            continue
        top = float(np.max(a.modal.omegas, initial=0.0)) or 1.0
        for x in (0.05, 0.3, 2.7, 30.0):  # omega_max dt; 30 is beyond every integrator's stable range
            dt = x / top
            for kind in ("pulse", "step", "random", "chirp", "multisine"):
                shape = (bool(sm.linear_by_construction(m)), geo, modes)
                lean = _design_outcome(lambda: _design_lean(m, a, dt, input_kind=kind, periods=2.0, shape=shape))
                twin = _design_outcome(lambda: _design(m, a, dt, input_kind=kind, periods=2.0, shape=shape))
                if lean is None:  # the twin answers: a refusal, a capped record, what the lean path leaves
                    refused += 1
                    continue
                answered += 1
                assert _same_design(lean, twin), (kind, x)
                branches.add(lean.rule.split(":")[0] if lean.rule.startswith("1 N") else lean.rule.split(" N: ")[1][:12])
    assert answered >= 600 and refused >= 60
    # within the band, outside it, a lift, near qpos0 only, the force range
    assert {"1 N", "1 N would mo", "lifts the we", "predicted pe", "the actuator"} <= branches, branches
