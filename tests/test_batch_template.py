"""new_batch: a mujoco batch whose field-shape template is a data kept per thread and layout.

``mujoco.batch.Batch`` makes an ``MjData`` of its model at its first bind or
record only to read field shapes and dtypes; :func:`physzeros.physics.mjcf.new_batch`
gives it one made once per thread for the layout. The twin is the plain batch
(``template=False``): the same shapes, dtypes and records, bit for bit.
"""

from __future__ import annotations

import threading
from pathlib import Path

import mujoco
import numpy as np

from physzeros.physics.mjcf import layout, load_model, new_batch
from test_validate import random_chain

MODELS = Path(__file__).resolve().parents[1] / "models"
#: Fields the package's batches bind or record (linearize_many's outputs, the simulation's record, the state).
FIELDS = ("qpos", "qvel", "ctrl", "sensordata", "qfrc_passive", "qfrc_bias", "ncon", "M", "actuator_moment",
          "moment_rowadr", "moment_rownnz", "moment_colind", "ten_J", "xaxis")


def _run(models, template: bool):
    b = new_batch(models[0], len(models), 1, template=template)
    b.set_models(models)
    shapes = {f: (b.bind(f).shape, b.bind(f).dtype) for f in FIELDS}
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    control = np.zeros((len(models), 40, models[0].nu))
    control[:, 0] = 1.0  # a pulse on every actuator
    out = b.rollout(40, control, record=("sensordata", "qpos"))
    b.forward()
    return b, shapes, out, {f: b.bind(f).copy() for f in FIELDS}


def test_the_template_gives_the_plain_batch_shapes_and_records():
    # chains of one layout (3 masses), and a shipped model of another: every bound field's shape and dtype,
    # each record and each forward output equal the plain batch's, bit for bit
    chains = [random_chain(np.random.default_rng(s)) for s in range(3)]
    shipped = [load_model(sorted(MODELS.glob("*.xml"))[0])] * 2
    for models in (chains, shipped, chains):
        plain, shapes_p, out_p, fwd_p = _run(models, template=False)
        kept, shapes_k, out_k, fwd_k = _run(models, template=True)
        assert shapes_k == shapes_p
        assert all(np.array_equal(out_k[k], out_p[k]) for k in out_p) and out_k.keys() == out_p.keys()
        assert all(np.array_equal(fwd_k[f], fwd_p[f]) for f in FIELDS)
        assert plain._data is not kept._data  # the plain batch made its own


def test_the_template_is_kept_per_layout_and_per_thread():
    a = random_chain(np.random.default_rng(0))
    other = load_model(sorted(MODELS.glob("*.xml"))[0])
    assert layout(a) != layout(other)
    first = new_batch(a, 2, 1)._data
    assert new_batch(random_chain(np.random.default_rng(1)), 3, 1)._data is first  # same layout: the same data
    assert new_batch(other, 1, 1)._data is not first  # another layout: a data of its own
    seen: list = []
    t = threading.Thread(target=lambda: seen.append(new_batch(a, 2, 1)._data))
    t.start()
    t.join()
    assert seen and seen[0] is not first and seen[0].qpos.shape == first.qpos.shape  # another thread: its own
