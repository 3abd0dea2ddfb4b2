"""The validation pipeline's reuse outside the identifier (issue 12): each fast path against its twin.

- ``ModalModel.minimal()`` is computed once per model (a memo on the frozen
  model, whose arrays are read-only); its twin ``ModalModel._minimal`` computes
  it afresh. They must agree bit for bit, raise the same refusals, and the memo
  must not travel in a pickle.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from physzeros.algebra.modal import ModalModel
from physzeros.errors import ModelError, PhyszerosError
from physzeros.physics.analysis import analyze_mjmodel
from physzeros.physics.mjcf import load_model

MODELS = Path(__file__).resolve().parents[1] / "models"


def _same(a: ModalModel, b: ModalModel) -> bool:
    """Every field equal, arrays of one dtype bit for bit (None where None)."""
    for f in ("omegas", "residues", "residue_scales", "residue_errors", "structural_roots", "structural_keep"):
        x, y = getattr(a, f), getattr(b, f)
        if (x is None) != (y is None) or (x is not None and (x.dtype != y.dtype or not np.array_equal(x, y))):
            return False
    return (a.relative_degree, a.leading_markov, a.degree_undecided) == (b.relative_degree, b.leading_markov,
                                                                         b.degree_undecided)


def _models() -> list[ModalModel]:
    rng = np.random.default_rng(1212)
    out = [ModalModel(rng.uniform(0, 30, n), rng.normal(size=n)) for n in (1, 2, 3, 4, 5) for _ in range(20)]
    out += [ModalModel(np.array([0.0, 10.0, 10.0]), np.array([1.0, 0.5, 0.5])),  # equal frequencies merge
            ModalModel(np.array([0.0, 10.0, 20.0]), np.array([1.0, 1e-14, 0.5]))]  # a negligible residue
    for p in sorted(MODELS.glob("*.xml")):  # models with rounding scales, bounds, structure and degree
        try:
            out.append(analyze_mjmodel(load_model(p), name=p.name).modal)
        except PhyszerosError:
            continue
    return out


def test_the_minimal_memo_equals_computing_it_afresh_and_is_computed_once():
    models = _models()
    assert len(models) > 110
    merged = 0
    for m in models:
        fresh = m._minimal()
        got = m.minimal()
        assert _same(got, fresh)
        assert m.minimal() is got  # the memo, not a second computation
        assert _same(got.minimal(), got._minimal())
        merged += got.n_modes < m.n_modes
        # other tolerances are not memoised: computed afresh each call, as before
        assert m.minimal(residue_rtol=1e-3) is not m.minimal(residue_rtol=1e-3)
        assert _same(m.minimal(residue_rtol=1e-3), m._minimal(1e-3))
    assert merged >= 2  # the reducing branch is exercised, not only the identity


def test_the_memo_stays_out_of_pickles_and_copies():
    m = ModalModel(np.array([0.0, 10.0, 20.0]), np.array([1.0, -0.4, 0.2]))
    m.minimal()
    assert "_minimal_memo" in m.__dict__
    back = pickle.loads(pickle.dumps(m))
    assert "_minimal_memo" not in back.__dict__
    assert _same(back, m) and _same(back.minimal(), m.minimal())


def test_an_undecided_cancellation_is_refused_every_time():
    # rounding of a residue (1e-8, as close modes make it) beyond 1e-10 of its scale and the residue within
    # it of zero (tests/test_extreme_ratios.py's case): minimal() refuses, and keeps refusing (nothing
    # memoised), with the twin's message
    m = ModalModel([0.0, 1.0, 1.1, 3.0], [1.0, 0.5, 1e-13, 0.3], [1.0, 1.0, 1.0, 1.0], [1e-16, 1e-8, 1e-8, 1e-16])
    with pytest.raises(ModelError, match="cannot decide whether the mode at 1.1 rad/s cancels") as fresh:
        m._minimal()
    for _ in range(2):
        with pytest.raises(ModelError) as memo:
            m.minimal()
        assert str(memo.value) == str(fresh.value)
    assert "_minimal_memo" not in m.__dict__
