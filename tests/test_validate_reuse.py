"""The analytic model's minimal form is computed once per validation: the twin tests.

``Analysis.minimal`` (computed in ``analyze_mjmodel``, lazily for an Analysis
built by hand) feeds ``paper_view(minimal=...)``, ``design`` and
``compare(minimal=...)``; each must give what recomputing ``modal.minimal()``
gives (their ``minimal=None`` path, the old one), bit for bit, and the same
refusals with the same messages.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import _verdict_models as vm
from physzeros.algebra.chain import ChainSpec
from physzeros.algebra.paper import paper_view
from physzeros.errors import NotPaperSystemError, PhyszerosError
from physzeros.physics.analysis import Analysis, analyze_mjmodel
from physzeros.physics.build import to_xml
from physzeros.physics.mjcf import load_model, load_model_string
from physzeros.validate.comparison import compare
from physzeros.validate.experiment import design, validate_mjmodel

MODELS = Path(__file__).resolve().parents[1] / "models"


def _chain_models(n: int, seed: int):
    rng = np.random.default_rng(seed)
    return [load_model_string(to_xml(ChainSpec(
        masses=tuple(rng.uniform(0.3, 7.0, 3).round(6)), k12=float(rng.uniform(10.0, 700.0)),
        k23=float(rng.uniform(10.0, 700.0)), b=tuple(rng.normal(size=3).round(6)), c=tuple(rng.normal(size=3).round(6)),
        integrator="RK4"))) for _ in range(n)]


def _analyses():
    out = [analyze_mjmodel(load_model(p), name=p.name) for p in sorted(MODELS.glob("*.xml"))]
    for name, xml in vm.MODELS.items():
        try:
            out.append(analyze_mjmodel(load_model_string(xml), name=name))
        except PhyszerosError:  # refused by the linearisation: no analysis to reuse
            continue
    return out + [analyze_mjmodel(m, name=f"chain{i}") for i, m in enumerate(_chain_models(8, 424242))]


def _same_modal(a, b) -> bool:
    return all(
        (x is None and y is None) or (x is not None and y is not None and x.dtype == y.dtype and np.array_equal(x, y))
        for x, y in ((a.omegas, b.omegas), (a.residues, b.residues), (a.residue_scales, b.residue_scales),
                     (a.residue_errors, b.residue_errors)))


@pytest.fixture(scope="module")
def analyses():
    return _analyses()


def test_minimal_and_paper_view_match_recomputing(analyses):
    assert len(analyses) >= 30
    papers = 0
    for a in analyses:
        assert _same_modal(a.minimal, a.modal.minimal())
        try:
            old = paper_view(a.modal)
        except NotPaperSystemError as exc:
            with pytest.raises(NotPaperSystemError) as new:
                paper_view(a.modal, minimal=a.minimal)
            assert str(new.value) == str(exc) == a.paper_reason
            continue
        papers += 1
        assert paper_view(a.modal, minimal=a.minimal) == old == a.paper
    assert papers >= 10  # both branches are exercised


def test_an_analysis_built_by_hand_computes_its_minimal_form_lazily(analyses):
    a = analyses[0]
    fields = {f.name: getattr(a, f.name) for f in dataclasses.fields(Analysis)}
    b = Analysis(**fields)
    assert "minimal" not in b.__dict__
    assert _same_modal(b.minimal, a.modal.minimal())
    assert b.minimal is b.minimal  # computed once
    # a replaced modal model is never paired with the old minimal form
    c = dataclasses.replace(a, modal=analyses[-1].modal)
    assert _same_modal(c.minimal, analyses[-1].modal.minimal())


def test_design_and_compare_match_recomputing(analyses):
    ms = _chain_models(6, 777)
    for m in ms:
        a = analyze_mjmodel(m, name="c")
        v = validate_mjmodel(m, name="c", analytic=a)
        old = compare(a.modal, v.identification, paper=a.paper)
        new = compare(a.modal, v.identification, paper=a.paper, minimal=a.minimal)
        assert new == old
        assert (v.errors, v.structure_agrees, v.near_boundary) == (old.errors, old.structure_agrees, old.near_boundary)
        dt = float(m.opt.timestep)
        d_new = design(m, a, dt, periods=2.0)
        bare = Analysis(**{f.name: getattr(a, f.name) for f in dataclasses.fields(Analysis)})  # recomputes
        d_old = design(m, bare, dt, periods=2.0)
        assert np.array_equal(d_new.u, d_old.u) and dataclasses.replace(d_new, u=None) == dataclasses.replace(d_old, u=None)


@pytest.mark.parametrize("workers", [1, 2])
def test_validate_many_of_chains_of_several_lengths_equals_the_loop(workers):
    """Models of several sizes in one call (3-6 masses, interleaved): each layout's models are linearised and
    simulated together, and every validation equals validate_mjmodel's bit for bit, on 1 and 2 processes."""
    from physzeros.validate import validate_many
    from test_pipeline_speed import _validations_equal

    rng = np.random.default_rng(17)
    models = []
    for n in (3, 4, 3, 5, 6, 4, 3, 5):
        models.append(load_model_string(to_xml(ChainSpec(
            masses=tuple(rng.uniform(0.5, 5, n).round(4)), serial=tuple(rng.uniform(20, 400, n - 1).round(4)),
            b=tuple(rng.normal(size=n).round(4)), c=tuple(rng.normal(size=n).round(4)), integrator="RK4"))))
    names = [f"m{i}" for i in range(len(models))]
    loop = [validate_mjmodel(m, name=n, periods=2.0) for m, n in zip(models, names)]
    got = validate_many(models, names=names, periods=2.0, workers=workers)
    assert sorted({m.nv for m in models}) == [3, 4, 5, 6]
    assert _validations_equal(got, loop) and sum(v.agree for v in got) == len(models)
