"""A worker's validations on their way back (``experiment._dumps``, then the caller's ``pickle.loads``).

The lean pickle (each frozen array as ``np.frombuffer`` of its bytes) must give the caller what
plain ``pickle.dumps`` gives, and both what the worker had: the same types, every field's value
bit for bit (NaN included), every array's dtype, shape, strides and the flags a reader can see
(read-only, contiguity, alignment). Checked field by field on validations of every kind the shipped
models give (damped, rigid body, a close-mode record...) and a chunk of random chains, and on arrays
of every layout the reducer must hand back to numpy's own pickle.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import struct
from pathlib import Path

import numpy as np
import pytest

import physzeros.validate.experiment as ex
from physzeros.validate import validate
from test_pipeline_speed import _validations_equal
from test_validate import random_chain

MODELS = Path(__file__).resolve().parents[1] / "models"
#: Shipped models covering the damped pipeline, a rigid-body mode, close modes, a cancelled mode, a zero-free endpoint.
KINDS = ("damped_collocated_spring_damper.xml", "damped_mmp_turned_nmp.xml", "reaction_alphaR0.xml",
         "close_modes_cnmp_quartet.xml", "symmetric_mode_cancelled.xml", "endpoint_no_zeros.xml")
#: The flags a reader of a result can tell apart (OWNDATA is not among them: any unpickled array is a view of bytes).
FLAGS = ("writeable", "c_contiguous", "f_contiguous", "aligned")


def _state(obj) -> dict:
    """What pickling keeps of an object: its ``__getstate__`` (ModalModel drops its memos), else its ``__dict__``."""
    own = type(obj).__getstate__ is not object.__getstate__
    return obj.__getstate__() if own else vars(obj)


def _assert_same(a, b, path="result") -> None:
    """``b`` equals ``a`` field by field, bit for bit; arrays also in dtype, shape, strides and FLAGS."""
    assert type(a) is type(b), f"{path}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, np.ndarray):
        assert (a.dtype, a.shape, _strides(a)) == (b.dtype, b.shape, _strides(b)), path
        assert all(a.flags[f.upper()] == b.flags[f.upper()] for f in FLAGS if f != "aligned") and b.flags.aligned, path
        assert a.tobytes() == b.tobytes(), path
    elif isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), f"{path}: {a!r} != {b!r}"
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            _assert_same(a[k], b[k], f"{path}[{k!r}]")
    elif dataclasses.is_dataclass(a) or hasattr(a, "__dict__"):
        sa, sb = _state(a), _state(b)
        assert list(sa) == list(sb), f"{path}: {list(sa)} != {list(sb)}"
        for k in sa:
            _assert_same(sa[k], sb[k], f"{path}.{k}")
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def _strides(a: np.ndarray) -> tuple:
    """The strides that address data (none for an empty array; none along an axis of length 1)."""
    return () if a.size == 0 else tuple(s for s, n in zip(a.strides, a.shape) if n > 1)


@pytest.fixture(scope="module")
def results():
    shipped = [validate(MODELS / name) for name in KINDS]
    _ = shipped[2].y_fit  # a cached property read before pickling travels with it
    models = [random_chain(np.random.default_rng(s)) for s in range(8)]
    chunk = ex._validate_chunk(models, [f"c{s}" for s in range(8)], input_kind="pulse", periods=2.0, timestep=None,
                               nthread=1, tolerances=ex.Tolerances())
    return shipped, chunk


def test_the_lean_pickle_gives_back_what_the_worker_had_and_what_plain_pickle_gives(results, monkeypatch):
    lean = pickle.loads(ex._dumps(results))
    monkeypatch.setattr(ex, "_LEAN_RESULTS", False)
    plain = pickle.loads(ex._dumps(results))
    assert ex._dumps(results) == pickle.dumps(results, protocol=5)  # the twin is plain pickle
    _assert_same(results, lean)
    _assert_same(plain, lean)
    shipped, (chunk, caught) = lean
    assert "y_fit" in vars(shipped[2])  # (_assert_same compared which validations hold it: the same ones)
    assert {type(v).__name__ for v in shipped} >= {"Validation", "DampedValidation"}
    # every array of a validation is frozen: the lean path reduced them all, none came back writeable
    arrays = [x for v in chunk for x in _arrays(v)]
    assert len(arrays) >= 15 * len(chunk) and not any(x.flags.writeable for x in arrays)
    assert _validations_equal(chunk, results[1][0])
    # a memo dropped from the pickle is recomputed on first use to the same bits
    for before, after in zip(results[1][0], chunk):
        m0, m1 = before.analysis.modal, after.analysis.modal
        assert "_S_roots_memo" not in vars(m1)
        np.testing.assert_array_equal(m1.S_roots(), m0.S_roots())
        _assert_same(m0.minimal(), m1.minimal())


def _arrays(obj, seen=None):
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return []
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return [obj]
    if isinstance(obj, (tuple, list)):
        return [x for o in obj for x in _arrays(o, seen)]
    if hasattr(obj, "__dict__"):
        return [x for o in _state(obj).values() for x in _arrays(o, seen)]
    return []


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@pytest.mark.parametrize("make", [
    lambda: _frozen(np.arange(5.0)),
    lambda: _frozen(np.arange(12.0).reshape(3, 4)),
    lambda: _frozen(np.arange(24, dtype=np.int32).reshape(2, 3, 4)),
    lambda: _frozen(np.array([1 + 2j, math.nan], dtype=">c16")),  # not native byte order
    lambda: _frozen(np.array([True, False])),
    lambda: _frozen(np.array([math.nan, -0.0, math.inf])),
    lambda: _frozen(np.ones((3, 1, 2))),
    lambda: np.arange(6.0),  # writeable: numpy's own pickle (it comes back writeable)
    lambda: _frozen(np.asfortranarray(np.arange(6.0).reshape(2, 3))),  # F order: numpy's own
    lambda: _frozen(np.arange(10.0)[::2]),  # strided view: numpy's own
    lambda: _frozen(np.array(3.0)),  # 0-d: numpy's own
    lambda: _frozen(np.zeros((0, 3))),  # empty: numpy's own
    lambda: _frozen(np.array([(1, 2.0)], dtype=[("a", "i4"), ("b", "f8")])),  # structured: numpy's own
    lambda: _frozen(np.array([1, "a", None], dtype=object)),  # objects: numpy's own
])
def test_every_array_layout_comes_back_as_plain_pickle_brings_it(make, monkeypatch):
    a = make()
    lean = pickle.loads(ex._dumps(a))
    monkeypatch.setattr(ex, "_LEAN_RESULTS", False)
    plain = pickle.loads(ex._dumps(a))
    if a.dtype.hasobject:
        assert lean.tolist() == a.tolist() and lean.dtype == a.dtype
        return
    # the values, dtype and shape of the original; a layout pickling changes (a strided view comes back
    # contiguous), changed as numpy's own pickle changes it: the same strides and flags
    assert (lean.dtype, lean.shape, lean.tobytes()) == (a.dtype, a.shape, a.tobytes())
    _assert_same(plain, lean)
    assert lean.strides == plain.strides and lean.flags.owndata == plain.flags.owndata


def test_a_subclass_keeps_its_own_pickle():
    m = np.ma.masked_array(np.arange(3.0), mask=[False, True, False])
    back = pickle.loads(ex._dumps(m))
    assert type(back) is np.ma.MaskedArray and back.mask.tolist() == [False, True, False]
