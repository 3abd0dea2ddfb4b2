"""simulate_models prepares its models in scratch models kept per thread: the twin test against copying each.

The fast path writes each caller's model into a scratch model of its layout
(``mujoco.batch.Batch.get_model``) instead of ``copy.copy``, and keeps the
scratch models for the next call. It must give the copies' records bit for
bit (every field of the response), on chains of one generator with other
numbers and other timesteps, with the integrator and timestep overridden, call
after call with other layouts and more models than before, from several
threads; leave the caller's models unchanged; and refuse what the copies'
path refuses, with the same words.
"""

from __future__ import annotations

import concurrent.futures as cf
import copy

import mujoco
import numpy as np
import pytest

import _verdict_models as vm
from physzeros.errors import PhyszerosError
from physzeros.physics import simulate as sm
from physzeros.physics.mjcf import load_model_string, model_bytes
from test_linearize_scratch import _chains


def _fields(r):
    return (r.t, r.u, r.y, r.dt, r.integrator, r.input_kind, r.actuator, r.sensor, r.model)


def _same(a, b) -> bool:
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(_fields(a), _fields(b)))


def _group(n: int, seed: int):
    ms = [load_model_string(x) for x in _chains(n, seed)]
    rng = np.random.default_rng(seed)
    for m in ms:
        m.opt.timestep = float(rng.uniform(5e-4, 3e-3))  # each its own step, as validate_many's chains
    return ms


def _outcome(models, u, **kw):
    try:
        return sm.simulate_models(models, u, **kw)
    except PhyszerosError as exc:
        return (type(exc), str(exc))


def _refusal(x) -> bool:
    return isinstance(x, tuple) and isinstance(x[0], type)


def _check(models, u, **kw):
    want = _outcome(models, u, reuse=False, **kw)
    got = _outcome(models, u, reuse=True, **kw)
    if _refusal(want):
        assert got == want
        return want
    assert len(got) == len(want) and all(_same(g, w) for g, w in zip(got, want))
    return want


def test_scratch_models_give_the_copies_records_call_after_call():
    rng = np.random.default_rng(3)
    chains = _group(9, 41)
    two = [load_model_string(vm.MODELS[name]) for name in ("close", "close")]
    calls = [(chains[:4], {}), (chains, {}), (chains[2:5], {"integrator": "Euler"}), (two, {}),
             (chains, {"timestep": 1e-3}), (chains[:3], {"integrator": "implicitfast", "timestep": 2e-3}),
             (two, {"integrator": "RK4"})]
    for models, kw in calls:  # other layouts, more and fewer models than the scratch holds
        u = rng.standard_normal((len(models), int(rng.integers(20, 120))))
        before = [model_bytes(m) for m in models]
        want = _check(models, u, **kw)
        assert not _refusal(want) and len(want) == len(models)
        assert [model_bytes(m) for m in models] == before  # never modified


def test_a_scratch_model_is_the_copy_byte_for_byte():
    models = _group(5, 7) + [load_model_string(vm.MODELS["string"])]
    for group in (models[:5], models[5:]):
        b, scratch = sm._copier(group, 1)
        for i, m in enumerate(group):
            assert model_bytes(b.get_model(i, scratch[i])) == model_bytes(m)
        b.set_models(None)


def test_threads_each_get_their_own_scratch_models():
    groups = [_group(6, s) for s in (1, 2, 3)]
    us = [np.random.default_rng(s).standard_normal((6, 80)) for s in (1, 2, 3)]
    want = [sm.simulate_models(g, u, reuse=False, nthread=1) for g, u in zip(groups, us)]
    with cf.ThreadPoolExecutor(3) as pool:
        got = list(pool.map(lambda i: sm.simulate_models(groups[i % 3], us[i % 3], nthread=1), range(12)))
    for i, g in enumerate(got):
        assert all(_same(a, b) for a, b in zip(g, want[i % 3]))


def test_refusals_are_the_copies_refusals():
    ms = _group(3, 5)
    u = np.random.default_rng(0).standard_normal((3, 40))
    other = load_model_string(vm.MODELS["string"])
    # (each refusal as the copies' path words it: the scratch path must not raise first, or another)
    cases = [([ms[0], "not a model", ms[2]], u, {}), ([ms[0], other, ms[2]], u, {}), (ms, u[:2], {}),
             (ms, u, {"nthread": -1}), (ms, u, {"integrator": "nope"}), (ms, u, {"timestep": -1.0}),
             (ms, np.full((3, 40), np.nan), {})]
    for models, uu, kw in cases:
        want = _check(models, uu, **kw)
        assert _refusal(want) and issubclass(want[0], PhyszerosError)


def test_models_with_assets_or_of_several_layouts_are_copied():
    ms = _group(2, 9)
    MESH = ('<mujoco><asset><mesh name="m" vertex="0 0 0 1 0 0 0 1 0 0 0 1"/></asset><worldbody><body>'
            '<joint type="slide" name="j"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
            '<geom type="mesh" mesh="m" contype="0" conaffinity="0"/></body></worldbody>'
            '<actuator><motor joint="j"/></actuator><sensor><jointpos joint="j"/></sensor></mujoco>')
    mesh = load_model_string(MESH)
    assert sm._copier([mesh, copy.copy(mesh)], 1) is None
    assert sm._copier([ms[0], load_model_string(vm.MODELS["string"])], 1) is None
    assert sm._copier(ms, 1) is not None
    u = np.random.default_rng(1).standard_normal((2, 30))
    _check([mesh, copy.copy(mesh)], u)


@pytest.mark.parametrize("nthread", [1, 2])
def test_simulate_grouped_through_scratch_models_equals_simulate(nthread):
    ms = _group(8, 13)
    rng = np.random.default_rng(nthread)
    inputs = [rng.standard_normal(int(n)) for n in rng.integers(30, 60, len(ms))]
    from physzeros.validate.experiment import simulate_grouped

    for r, m, u in zip(simulate_grouped(ms, inputs, nthread=nthread), ms, inputs):
        assert _same(r, sm.simulate(m, u))
    assert mujoco.MjModel is type(ms[0])
