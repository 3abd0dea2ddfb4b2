"""physics.transfer: models sent to a worker as MJB bytes and rebuilt into scratch models, exactly.

Exactness is byte equality of ``mj_saveModel``'s bytes (what unpickling an ``MjModel`` restores), checked
against each original here, independently of the check :func:`~physzeros.physics.transfer.unpack` makes.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import physzeros.physics.transfer as tr
import physzeros.validate.experiment as ex
from physzeros.physics.build import ChainSpec, to_xml
from physzeros.physics.mjcf import layout, load_model_string
from test_pipeline_speed import _validations_equal
from test_validate import random_chain


def _chain(rng, *, n: int = 3, integrator: str = "RK4"):
    """A chain of ``n`` random masses and stiffnesses and a random timestep (s)."""
    k12, k23 = rng.uniform(20.0, 400.0, 2).round(6)
    spec = ChainSpec(masses=tuple(rng.uniform(0.5, 5.0, n).round(6)), k12=float(k12), k23=float(k23) if n == 3 else 0.0,
                     b=tuple(rng.normal(size=n).round(6)), c=tuple(rng.normal(size=n).round(6)), integrator=integrator)
    m = load_model_string(to_xml(spec))
    m.opt.timestep = float(rng.uniform(1e-4, 1e-2))
    return m


def _same_bytes(a, b) -> bool:
    return len(a) == len(b) and all(np.array_equal(tr.mjb(x), tr.mjb(y)) for x, y in zip(a, b))


def _sent(models):
    """The models as a worker gets them: packed, pickled, unpickled, unpacked."""
    return tr.unpack(pickle.loads(pickle.dumps(tr.pack(models), protocol=5)))


@pytest.mark.parametrize("integrator", ["RK4", "Euler", "implicit", "implicitfast"])
def test_rebuilt_models_have_the_original_bytes(integrator):
    rng = np.random.default_rng(7)
    models = [_chain(rng, integrator=integrator) for _ in range(12)]
    out, rebuilt = _sent(models)
    # masses, stiffnesses, weights, timesteps and the constants derived from them differ: all expandable
    assert rebuilt.all()
    assert _same_bytes(out, models)
    # the twin (each loaded from its bytes) has the same bytes
    plain, none = tr.unpack(tr.pack(models), rebuild=False)
    assert not none.any() and _same_bytes(plain, models)


def test_integrators_and_layouts_mixed_in_one_call_keep_their_order():
    rng = np.random.default_rng(3)
    models = [_chain(rng, n=2 + (i % 2), integrator=("RK4", "Euler", "implicit")[i % 3]) for i in range(18)]
    packed = tr.pack(models)
    # one group per chain length: the integrator is an MjOption field, not a size
    assert [list(idx) for idx, _ in packed.groups] == [list(range(0, 18, 2)), list(range(1, 18, 2))]
    out, rebuilt = tr.unpack(packed)
    assert rebuilt.all() and _same_bytes(out, models)


def test_scratch_models_of_a_layout_are_rewritten_by_the_next_call():
    rng = np.random.default_rng(11)
    first = [_chain(rng) for _ in range(5)]
    second = [_chain(rng) for _ in range(8)]
    out1, _ = tr.unpack(tr.pack(first))
    assert _same_bytes(out1, first)
    out2, rebuilt = tr.unpack(tr.pack(second))
    assert rebuilt.all() and _same_bytes(out2, second)
    assert out2[0] is out1[0]  # the same scratch model (documented: the first call's models are overwritten)


def test_a_difference_no_field_covers_is_loaded_plainly():
    rng = np.random.default_rng(5)
    models = [_chain(rng) for _ in range(6)]
    models[2].vis.global_.fovy = 33.0  # MjVisual: not a field the batch can expand
    models[4].stat.meanmass = 7.25  # MjStatistic: written after get_model, so still rebuilt
    out, rebuilt = _sent(models)
    assert list(rebuilt) == [True, True, False, True, True, True]
    assert _same_bytes(out, models)


def test_a_wrong_field_map_is_caught_by_the_byte_check(monkeypatch):
    rng = np.random.default_rng(9)
    models = [_chain(rng) for _ in range(6)]
    tr.unpack(tr.pack(models))  # the layout's map, as computed
    key = layout(tr.load(tr.mjb(models[0])))[1:]  # (kept by the sizes: a loaded model's signature is its own)
    assert key == layout(models[0])[1:]
    fields, owner = tr._HELD.maps[key]
    k = next(i for i, f in enumerate(fields) if f[0] == "body_mass")
    name, off, size, dtype, shape = fields[k]
    wrong = list(fields)
    wrong[k] = (name, off + 8, size, dtype, shape)  # the masses read one double late
    monkeypatch.setattr(tr._HELD, "maps", {key: (wrong, owner)})
    out, rebuilt = tr.unpack(tr.pack(models))
    assert not rebuilt[1:].any()  # every model whose masses differ from the template's: loaded plainly
    assert _same_bytes(out, models)


def test_models_with_assets_and_lone_layouts_are_sent_as_they_are():
    mesh = load_model_string(
        "<mujoco><asset><mesh name='t' vertex='0 0 0 1 0 0 0 1 0 0 0 1'/></asset>"
        "<worldbody><body><joint type='slide'/><geom type='mesh' mesh='t'/></body></worldbody></mujoco>")
    rng = np.random.default_rng(2)
    lone = _chain(rng, n=2)
    models = [mesh, _chain(rng), lone, _chain(rng)]
    packed = tr.pack(models)
    assert [i for i, _ in packed.plain] == [0, 2] and packed.plain[0][1] is mesh
    out, rebuilt = tr.unpack(packed)
    assert list(rebuilt) == [False, True, False, True] and out[0] is mesh and out[2] is lone
    assert _same_bytes(out, models)


def test_a_packed_chunk_validates_as_the_models_themselves():
    models = [random_chain(np.random.default_rng(s)) for s in range(6)]
    names = [f"c{s}" for s in range(6)]
    job = dict(input_kind=ex.DEFAULT_INPUT, periods=2.0, timestep=None, tolerances=ex.Tolerances(), batch=True,
               nthread=1)
    packed, _ = pickle.loads(ex._validate_chunk_packed(tr.pack(models), names, **job))
    plain, _ = pickle.loads(ex._validate_chunk_pickled(models, names, **job))
    assert _validations_equal(packed, plain)


def _maps_here() -> list:
    """The field maps this process holds (run in a worker)."""
    return sorted(getattr(tr._HELD, "maps", {}) or {})


def test_workers_forked_after_a_pack_have_its_field_map():
    from physzeros.validate import ValidationPool

    models = [_chain(np.random.default_rng(s)) for s in range(3)]
    tr.pack(models)  # the caller maps the layout once
    with ValidationPool(workers=2) as pool:
        there = pool._executor().submit(_maps_here).result()
    assert layout(models[0])[1:] in there


def _nested(parents, masses):
    """Three sliding masses, each body's parent given (0: the world): equal sizes for ``(0, 1, 0)`` and
    ``(0, 0, 2)`` (one body nested in another), different structures and compilation signatures."""
    def body(i):
        kids = "".join(body(j) for j in (1, 2, 3) if parents[j - 1] == i)
        return (f"<body name='mass{i}' pos='{i - 1} 0 0'><inertial pos='0 0 0' mass='{masses[i - 1]}' "
                f"diaginertia='0.001 0.001 0.001'/><joint name='x{i}' type='slide' axis='1 0 0'/>{kids}</body>")
    return load_model_string(
        "<mujoco><option timestep='0.001' gravity='0 0 0' integrator='RK4'/><worldbody>"
        + "".join(body(j) for j in (1, 2, 3) if parents[j - 1] == 0) + "</worldbody><tendon>"
        "<fixed name='s12' stiffness='100' springlength='0'><joint joint='x1' coef='-1'/><joint joint='x2' coef='1'/></fixed>"
        "<fixed name='s23' stiffness='100' springlength='0'><joint joint='x2' coef='-1'/><joint joint='x3' coef='1'/></fixed>"
        "<fixed name='d' springlength='0'><joint joint='x1' coef='1'/></fixed>"
        "<fixed name='p' springlength='0'><joint joint='x1' coef='2'/><joint joint='x2' coef='-0.3333'/>"
        "<joint joint='x3' coef='1'/></fixed></tendon><actuator><motor name='drive' tendon='d'/></actuator>"
        "<sensor><tendonpos tendon='p' name='pickup'/></sensor></mujoco>")


def test_two_layouts_of_equal_sizes_in_one_chunk_keep_their_own_models():
    a = [_nested((0, 1, 0), (1.0, 0.5 + i, 1.0)) for i in range(2)]
    b = [_nested((0, 0, 2), (2.0, 1.0, 0.5 + i)) for i in range(2)]
    models = a + b
    assert layout(a[0]) != layout(b[0]) and layout(a[0])[1:] == layout(b[0])[1:]  # the sizes alone are equal
    packed = tr.pack(models)
    assert len(packed.groups) == 2
    out, rebuilt = _sent(models)
    # the first group's scratch models must not be the second's (a loaded model's signature is 0, so the two
    # layouts loaded share one key): each model keeps its own bytes, its own parents and masses
    assert rebuilt[:2].all()
    assert _same_bytes(out, models)
    assert all(o is not p for o in out[:2] for p in out[2:])
    job = dict(input_kind=ex.DEFAULT_INPUT, periods=2.0, timestep=None, tolerances=ex.Tolerances(), batch=True,
               nthread=1)
    names = [f"n{i}" for i in range(4)]
    got, _ = pickle.loads(ex._validate_chunk_packed(tr.pack(models), names, **job))
    want, _ = pickle.loads(ex._validate_chunk_pickled(models, names, **job))
    assert _validations_equal(got, want)


def test_a_held_scratch_of_other_statistics_or_visuals_still_rebuilds():
    def chain(masses=(1.0, 2.0, 3.0), k12=100.0, fovy=45.0):
        m = load_model_string(to_xml(ChainSpec(masses=masses, k12=k12, k23=150.0, b=(1.0, 0.0, 0.0),
                                               c=(0.0, 0.0, 1.0))))
        m.vis.global_.fovy = fovy
        return m

    # the first call's masses differ (so do its MjStatistic fields), the second's models share theirs (and
    # their statistics), other than the first's: get_model writes no statistic, so the held scratch models
    # must have them written all the same
    tr.unpack(tr.pack([chain(masses=(1.0, 2.0 + i, 3.0)) for i in range(3)]))
    second = [chain(masses=(1.5, 1.5, 1.5), k12=100.0 + i) for i in range(3)]
    out, rebuilt = tr.unpack(tr.pack(second))
    assert rebuilt.all() and _same_bytes(out, second)
    # the same again after a call whose statistics differed model by model: the template's are the held
    # template's, the held models' are not
    tr.unpack(tr.pack([chain(masses=(1.5, 1.5 + i, 1.5)) for i in range(3)]))
    out, rebuilt = tr.unpack(tr.pack(second))
    assert rebuilt.all() and _same_bytes(out, second)
    # an MjVisual no field covers, other than the held scratch models' template's: fresh scratch models
    third = [chain(k12=100.0 + i, fovy=30.0) for i in range(3)]
    out, rebuilt = tr.unpack(tr.pack(third))
    assert rebuilt.all() and _same_bytes(out, third)


@pytest.mark.parametrize("bad", [lambda: 0, "not a model"], ids=["unpicklable", "str"])
def test_an_entry_that_is_not_a_model_is_refused_as_with_one_worker(bad):
    # a worker's chunk holding an entry that cannot be pickled raised PicklingError with workers=2, where
    # workers=1 names the entry: the list is refused here, in the same words, whatever workers is
    models = [random_chain(np.random.default_rng(s)) for s in range(3)]
    models.insert(1, bad)
    names = [f"c{i}" for i in range(4)]
    with pytest.raises(ex.ModelError) as one:
        ex.validate_many(models, names=names, workers=1)
    assert type(bad).__name__ in str(one.value)
    with pytest.raises(ex.ModelError) as two:
        ex.validate_many(models, names=names, workers=2)
    assert str(two.value) == str(one.value)
