"""physzeros.physics.linearize reuses one MjData per thread for models of one layout: the twin test.

The fast path (``_scratch_data``: ``mj_resetData`` on the data of the last
model of the same sizes) must give the linearisation of a fresh ``MjData``
bit for bit, on every kind of model the suite has (the shipped models, the
hand-written verdict and MJCF samples, seeded random chains not used for any
tuning), in any order, after a refusal that left the data mid-way, and from
several threads at once; and every refusal must stay the same refusal.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import _verdict_models as vm
from _mjcf_samples import HINGE_XML, PENDULUM_XML, SPATIAL_XML, base_xml
from physzeros.algebra.chain import ChainSpec
from physzeros.errors import PhyszerosError
from physzeros.physics import linearize as lz
from physzeros.physics.build import to_xml
from physzeros.physics.mjcf import load_model, load_model_string

MODELS = Path(__file__).resolve().parents[1] / "models"


def _chains(n: int, seed: int) -> list[str]:
    """Seeded 3-mass chains, of another seed and wider ranges than the benchmark's."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        spec = ChainSpec(masses=tuple(rng.uniform(0.2, 9.0, 3).round(6)), k12=float(rng.uniform(5.0, 900.0)),
                         k23=float(rng.uniform(5.0, 900.0)), b=tuple(rng.normal(size=3).round(6)),
                         c=tuple(rng.normal(size=3).round(6)), integrator="RK4")
        out.append(to_xml(spec))
    return out


def _xmls() -> list[str]:
    files = [p.read_text() for p in sorted(MODELS.glob("*.xml"))]
    return files + list(vm.MODELS.values()) + [HINGE_XML, PENDULUM_XML, SPATIAL_XML, base_xml()] + _chains(12, 20261215)


def _outcome(model, *, reuse: bool):
    """The linearisation's fields, or the refusal's type and message."""
    try:
        lin = lz._linearize(model, None, None, reuse_data=reuse)
    except PhyszerosError as exc:
        return (type(exc), str(exc))
    return {f.name: getattr(lin, f.name) for f in dataclasses.fields(lin)}


def _same(a, b) -> bool:
    """Bit for bit: arrays by np.array_equal (and dtype, shape), everything else by ==."""
    if isinstance(a, tuple) and a and isinstance(a[0], type):
        return a == b
    if not isinstance(b, dict) or a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, np.ndarray):
            if not (isinstance(y, np.ndarray) and x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y)):
                return False
        elif x != y:
            return False
    return True


@pytest.fixture(scope="module")
def models():
    ms = []
    for xml in _xmls():
        try:
            ms.append(load_model_string(xml))
        except PhyszerosError:  # a sample the loader itself refuses: not a linearisation case
            continue
    return ms


def test_scratch_data_is_bit_identical_to_a_fresh_one(models):
    fresh = [_outcome(m, reuse=False) for m in models]
    assert sum(isinstance(f, dict) for f in fresh) >= 40  # most of them linearise: the comparison has content
    # in order (layouts change often: misses), each twice in a row (hits), and in reverse (other neighbours)
    for order in (range(len(models)), [i for i in range(len(models)) for _ in (0, 1)], reversed(range(len(models)))):
        for i in order:
            assert _same(_outcome(models[i], reuse=True), fresh[i]), f"model {i} differs on reused data"


def test_refusal_midway_leaves_the_next_linearisation_unchanged():
    # gravity along the slides: refused after the stiffness differences moved the data, same layout as the chain
    chain = _chains(1, 7)[0]
    assert 'gravity="0 0 0"' in chain
    refused = load_model_string(chain.replace('gravity="0 0 0"', 'gravity="-9.81 0 0"'))
    good = load_model_string(chain)
    assert lz._layout(refused) == lz._layout(good)  # so the refused model's data is the one reused
    want = _outcome(good, reuse=False)
    got_refusal = _outcome(refused, reuse=True)
    assert got_refusal == _outcome(refused, reuse=False) and got_refusal[0].__name__ == "UnsupportedModelError"
    assert _same(_outcome(good, reuse=True), want)


def test_threads_each_get_their_own_data(models):
    ok = [m for m in models if isinstance(_outcome(m, reuse=False), dict)]
    fresh = [_outcome(m, reuse=False) for m in ok]
    with cf.ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda m: _outcome(m, reuse=True), ok * 4))
    assert all(_same(g, fresh[i % len(ok)]) for i, g in enumerate(got))


def test_shipped_model_layout_key_tells_structures_apart():
    a, b = (load_model(p) for p in sorted(MODELS.glob("*.xml"))[:2])
    chains = [load_model_string(x) for x in _chains(2, 3)]
    assert lz._layout(chains[0]) == lz._layout(chains[1])  # one generator, other numbers: one layout
    assert len({lz._layout(a), lz._layout(b), lz._layout(chains[0])}) >= 2
