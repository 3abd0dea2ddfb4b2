"""The batched linearisation (``linearize_many``, ``analyze_many``) against its twin, one model at a time.

``linearize_many`` reads the checks' fields of a layout's models stacked and
runs every model's central differences in one ``mujoco.batch`` forward pass;
whatever its stacked tests do not clear goes to ``_linearize`` itself. The
twin test: on every kind of model the suite has (the shipped models, the
hand-written verdict and MJCF samples, every refusal of test_linearize, seeded
random chains), mixed in one call, and on one layout's models edited so that
each differs from its neighbours in a way that matters, each answer must be
``_linearize``'s bit for bit, and each refusal the same refusal.
"""

from __future__ import annotations

import dataclasses
import json

import mujoco
import numpy as np
import pytest

from physzeros.errors import PhyszerosError
from physzeros.physics import linearize as lz
from physzeros.physics.analysis import analyze_many, analyze_mjmodel
from physzeros.physics.mjcf import load_model_string
from test_linearize import ERRORS
from test_linearize_scratch import _chains, _outcome, _same, _xmls


def _answer(x):
    """A linearize_many entry as _outcome gives the twin's."""
    if isinstance(x, PhyszerosError):
        return (type(x), str(x))
    return {f.name: getattr(x, f.name) for f in dataclasses.fields(x)}


@pytest.fixture(scope="module")
def corpus():
    ms = []
    for xml in _xmls() + [xml for xml, _, _ in ERRORS.values()] + _chains(40, 20261216):
        try:
            ms.append(load_model_string(xml))
        except PhyszerosError:  # a sample the loader itself refuses: not a linearisation case
            continue
    return ms


@pytest.mark.parametrize("floats", [lz.BATCH_FLOATS, 200])  # 200: blocks of one or a few models
def test_every_model_mixed_in_one_call_gets_the_one_model_answer(corpus, monkeypatch, floats):
    monkeypatch.setattr(lz, "BATCH_FLOATS", floats)
    twin = [_outcome(m, reuse=False) for m in corpus]
    assert sum(isinstance(t, dict) for t in twin) >= 90 and sum(isinstance(t, tuple) for t in twin) >= 25
    for order in (list(range(len(corpus))), list(reversed(range(len(corpus))))):
        got = lz.linearize_many([corpus[i] for i in order])
        for i, g in zip(order, got):
            assert _same(_answer(g), twin[i]), f"model {i} differs from its one-model linearisation"


def test_the_batch_itself_answers_every_model_it_can(corpus):
    # the shortcut is taken (not only the fallback): every model the twin linearises is answered by the
    # batch, which falls back only for refusals (so that they stay the one-model path's words)
    for m in corpus:
        batched = lz._linearize_batched([m], None, None)[0]
        twin = _outcome(m, reuse=False)
        if batched is not None:
            assert isinstance(twin, dict) and _same(_answer(batched), twin)
        else:
            assert isinstance(twin, tuple), "a model the twin linearises was left to the one-model path"


def _edited(model, edit):
    m = model.__copy__()
    edit(m)
    return m


#: Edits of a compiled 3-mass chain that keep its layout (the batch groups it with the others) and change
#: what it must answer: a refusal, another equilibrium, damping, a non-linear spring, other matrices.
EDITS = {
    "negative mass": lambda m: m.body_mass.__setitem__(2, -1.0),
    "nan inertia": lambda m: m.body_inertia.__setitem__((1, 0), np.nan),
    "joint limit": lambda m: m.jnt_limited.__setitem__(1, 1),
    "negative damping": lambda m: m.dof_damping.__setitem__(0, -0.5),
    "joint damping": lambda m: m.dof_damping.__setitem__(0, 0.25),
    "tendon damping": lambda m: m.tendon_damping.__setitem__(0, 0.125),
    "tendon frictionloss": lambda m: m.tendon_frictionloss.__setitem__(1, 0.1),
    "zero gain": lambda m: m.actuator_gainprm.__setitem__((0, 0), 0.0),
    "other gain": lambda m: m.actuator_gainprm.__setitem__((0, 0), 3.0),
    "servo bias": lambda m: (m.actuator_biastype.__setitem__(0, int(mujoco.mjtBias.mjBIAS_AFFINE)),
                             m.actuator_biasprm.__setitem__((0, 1), -5.0)),
    "sensor noise": lambda m: m.sensor_noise.__setitem__(0, 0.01),
    "gravity along the slides": lambda m: setattr(m.opt, "gravity", np.array([-9.81, 0.0, 0.0])),
    "gravity across the slides": lambda m: setattr(m.opt, "gravity", np.array([0.0, 0.0, -9.81])),
    "pre-loaded spring": lambda m: m.tendon_lengthspring.__setitem__(0, [0.1, 0.1]),
    "dead-band spring": lambda m: m.tendon_lengthspring.__setitem__(0, [-0.1, 0.1]),
    "cubic spring": lambda m: m.tendon_stiffnesspoly.__setitem__((1, 1), 5e4),  # not linear: Richardson's K
    "moved qpos0": lambda m: m.qpos0.__setitem__(1, 0.3),  # the springs then pull: not an equilibrium
    "heavier mass": lambda m: m.body_mass.__setitem__(3, 2.0 * m.body_mass[3]),  # (M follows after mj_setConst)
    "other sensor weight": lambda m: m.wrap_prm.__setitem__(-1, 2.0 * m.wrap_prm[-1]),
    "stiffer spring": lambda m: m.tendon_stiffness.__setitem__(1, 2.0 * m.tendon_stiffness[1]),
    "viscous medium": lambda m: setattr(m.opt, "viscosity", 0.01),
    "actuation off": lambda m: setattr(m.opt, "disableflags",
                                       m.opt.disableflags | int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)),
    "sensor weight zero": lambda m: m.wrap_prm.__setitem__(slice(None), 0.0),
}


def test_one_layout_whose_models_differ_where_it_matters():
    base = [load_model_string(x) for x in _chains(6, 11)]
    ms = []
    for i, edit in enumerate(EDITS.values()):
        ms += [base[i % len(base)], _edited(base[(i + 1) % len(base)], edit)]
    assert len({lz._layout(m) for m in ms}) == 1  # one group: each answer comes out of the same batch
    twin = [_outcome(m, reuse=False) for m in ms]
    refused = [name for name, t in zip(EDITS, twin[1::2]) if isinstance(t, tuple)]
    assert {"negative mass", "joint limit", "zero gain", "gravity along the slides", "pre-loaded spring",
            "moved qpos0", "actuation off"} <= set(refused)
    got = lz.linearize_many(ms)
    for i, (g, t) in enumerate(zip(got, twin)):
        what = "unedited" if i % 2 == 0 else list(EDITS)[i // 2]
        assert _same(_answer(g), t), f"model {i} ({what}) differs from its one-model linearisation"
    # the edits that keep a linear model change its matrices, so a neighbour's answer would have shown
    cubic = twin[2 * list(EDITS).index("cubic spring") + 1]
    assert isinstance(cubic, dict) and "the passive forces are not linear in q" in cubic["note"]
    for name in ("joint damping", "tendon damping", "other gain", "other sensor weight", "stiffer spring"):
        j = 2 * list(EDITS).index(name) + 1
        unedited = _outcome(base[(j // 2 + 1) % len(base)], reuse=False)
        assert isinstance(twin[j], dict) and not _same(twin[j], unedited), name


def test_one_layout_whose_pairs_differ():
    # the same layout, other places: the pickup on another tendon, the drive on another (their b and c rows have
    # other patterns): each model's b and c are read on its own pattern, not the first model's
    base = [load_model_string(x) for x in _chains(6, 12)]
    pickup = _edited(base[1], lambda m: m.sensor_objid.__setitem__(0, 1))  # tendonpos of spring23
    drive = _edited(base[2], lambda m: m.actuator_trnid.__setitem__((0, 0), 0))  # the motor on spring12
    ms = base[:1] + [pickup, drive] + base[3:]
    assert len({lz._layout(m) for m in ms}) == 1
    twin = [_outcome(m, reuse=False) for m in ms]
    assert all(isinstance(t, dict) for t in twin)
    assert not _same(twin[1], _outcome(base[1], reuse=False)) and not _same(twin[2], _outcome(base[2], reuse=False))
    for order in (list(range(len(ms))), [3, 1, 0, 4, 2, 5]):
        for i, g in zip(order, lz.linearize_many([ms[i] for i in order])):
            assert _same(_answer(g), twin[i]), f"model {i} differs from its one-model linearisation"


def test_layout_key_read_at_once_equals_the_key_by_field(corpus):
    fast = [lz._layout(m) for m in corpus]
    slow = [lz._layout_by_field(m) for m in corpus]
    for i in range(len(corpus)):
        for j in range(len(corpus)):
            assert (fast[i] == fast[j]) == (slow[i] == slow[j])


def test_the_dense_inertia_is_mj_fullm(corpus):
    for m in corpus:
        if not m.nv:
            continue
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        want = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, want)
        assert np.array_equal(lz._dense_inertia(m, d.M), want)


def test_analyze_many_equals_analyze_mjmodel_one_by_one(corpus):
    ok = []
    for m in corpus:
        try:
            want = analyze_mjmodel(m, name="m")
        except PhyszerosError:
            continue
        ok.append((m, want))
    assert len(ok) >= 80
    got = analyze_many([m for m, _ in ok], names=["m"] * len(ok))
    for (m, want), a in zip(ok, got):
        assert json.dumps(a.to_dict(), sort_keys=True) == json.dumps(want.to_dict(), sort_keys=True)
        assert _same(_answer(a.linearization), _answer(want.linearization))
        assert np.array_equal(a.minimal.omegas, want.minimal.omegas)
        assert np.array_equal(a.minimal.residues, want.minimal.residues)


def test_analyze_many_raises_the_first_refusal_as_the_loop_does(corpus):
    refused = [m for m in corpus if isinstance(_outcome(m, reuse=False), tuple)]
    good = [load_model_string(x) for x in _chains(3, 5)]
    ms = good[:2] + refused[:2] + good[2:]
    with pytest.raises(PhyszerosError) as loop:
        [analyze_mjmodel(m, name="m") for m in ms]
    with pytest.raises(PhyszerosError) as many:
        analyze_many(ms, names=["m"] * len(ms))
    assert (type(many.value), str(many.value)) == (type(loop.value), str(loop.value))


def test_a_pair_one_model_lacks_is_its_refusal_alone():
    # one layout (the names are of equal length), the actuator asked for by name: the model without it gets the
    # one-model path's refusal, its neighbours their own linearisations from the batch
    xmls = _chains(4, 13)
    xmls[2] = xmls[2].replace('name="drive"', 'name="drivz"')
    ms = [load_model_string(x) for x in xmls]
    assert len({lz._layout(m) for m in ms}) == 1
    twin = []
    for m in ms:
        try:
            twin.append(_answer(lz._linearize(m, "drive", None)))
        except PhyszerosError as exc:
            twin.append((type(exc), str(exc)))
    assert isinstance(twin[2], tuple) and twin[2][0].__name__ == "SelectionError"
    got = lz.linearize_many(ms, actuator="drive")
    assert all(_same(_answer(g), t) for g, t in zip(got, twin))
    assert sum(x is not None for x in lz._linearize_batched(ms, "drive", None)) == 3


def _undecided_chain():
    """issue 13's row-964 tree as a chain model: its zeros are undecided in double precision."""
    from physzeros.algebra.chain import ChainSpec
    from physzeros.physics.build import to_xml
    from test_degree import C_NOT_ZERO, RIGID_TREE

    (m, k) = RIGID_TREE
    return load_model_string(to_xml(ChainSpec(masses=tuple(m), k12=k[0], k23=k[1], b=(1.0, 0.0, 0.0),
                                              c=tuple(C_NOT_ZERO), integrator="RK4")))


def test_analyze_many_keeps_an_undecided_model_as_the_loop_does():
    ms = [load_model_string(x) for x in _chains(3, 21)]
    ms.insert(1, _undecided_chain())
    with pytest.raises(PhyszerosError) as loop:
        analyze_mjmodel(ms[1], name="m")
    assert "cannot decide" in str(loop.value)
    with pytest.raises(PhyszerosError) as many:
        analyze_many(ms, names=["m"] * len(ms))
    assert (type(many.value), str(many.value)) == (type(loop.value), str(loop.value))
    want = [analyze_mjmodel(m, name="m", keep_undecided=True) for m in ms]
    got = analyze_many(ms, names=["m"] * len(ms), keep_undecided=True)
    assert want[1].undecided and got[1].undecided == want[1].undecided and got[1].paper is None
    for a, b in zip(got, want):
        assert json.dumps(a.to_dict(), sort_keys=True) == json.dumps(b.to_dict(), sort_keys=True)


@pytest.mark.parametrize("views_warn", [False, True])
@pytest.mark.parametrize("roots_warn", [False, True])
def test_analyze_many_issues_each_models_warnings_in_the_loops_order(monkeypatch, views_warn, roots_warn):
    import warnings

    import physzeros.algebra.modal as md
    import physzeros.physics.analysis as an
    from physzeros.algebra.modal import ModalModel

    ms = [load_model_string(x) for x in _chains(4, 22)]
    # asked once per model by both paths (from_matrices is not: a chunk's are stacked; nor undecided itself,
    # whose roots' test analyze_many runs for the chunk at once)
    real = ModalModel._undecided_early
    calls = []

    def noisy(self, *a, **kw):  # each model's analysis warns once, numbered in the order the loop reaches it
        calls.append(None)
        warnings.warn(f"model {len(calls)}", UserWarning)
        return real(self, *a, **kw)

    def warned(models, *, minimals=None, _real=an.paper_views):  # a batch of views that warned
        warnings.warn("the batch warned", UserWarning)
        return _real(models, minimals=minimals)

    def roots_warned(*a, _real=md.decided_batched, **kw):  # the chunk's roots' tests warned: each model's again
        warnings.warn("the roots' batch warned", UserWarning)
        return _real(*a, **kw)

    monkeypatch.setattr(ModalModel, "_undecided_early", noisy)
    if views_warn:
        monkeypatch.setattr(an, "paper_views", warned)
    if roots_warn:
        monkeypatch.setattr(md, "decided_batched", roots_warned)
    with warnings.catch_warnings(record=True) as loop:
        warnings.simplefilter("always")
        want = [analyze_mjmodel(m, name="m") for m in ms]
    calls.clear()
    with warnings.catch_warnings(record=True) as many:
        warnings.simplefilter("always")
        got = analyze_many(ms, names=["m"] * len(ms))
    assert [str(w.message) for w in many] == [str(w.message) for w in loop] == [f"model {i}" for i in (1, 2, 3, 4)]
    for a, b in zip(got, want):
        assert json.dumps(a.to_dict(), sort_keys=True) == json.dumps(b.to_dict(), sort_keys=True)


def test_analyze_many_keeps_a_model_whose_minimal_form_is_refused_as_the_loop_does(monkeypatch):
    # minimal() refusing (a cancellation double precision cannot decide, as close modes make it) comes
    # before the roots: with keep_undecided the model is kept with that reason, by both paths alike
    from physzeros.algebra.modal import ModalModel
    from physzeros.errors import ModelError

    ms = [load_model_string(x) for x in _chains(4, 23)]
    top = float(analyze_mjmodel(ms[2], name="m").modal.omegas[-1])
    real = ModalModel.minimal

    def refusing(self, *a, **kw):
        if self.n_modes and float(self.omegas[-1]) == top:
            raise ModelError("double precision cannot decide whether the mode at 1 rad/s cancels (a test)")
        return real(self, *a, **kw)

    monkeypatch.setattr(ModalModel, "minimal", refusing)
    want = [analyze_mjmodel(m, name="m", keep_undecided=True) for m in ms]
    got = analyze_many(ms, names=["m"] * len(ms), keep_undecided=True)
    with pytest.raises(ModelError, match="a test"):
        analyze_many(ms, names=["m"] * len(ms))
    monkeypatch.undo()  # the JSON reads the zeros again (the refused model's too)
    assert "(a test)" in want[2].undecided and want[2].paper is None
    assert got[2].undecided == want[2].undecided and got[2].paper is None
    for a, b in zip(got, want):
        assert json.dumps(a.to_dict(), sort_keys=True) == json.dumps(b.to_dict(), sort_keys=True)
