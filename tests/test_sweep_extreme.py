"""Sweep rows at extreme ratios: the sweep's structure column is analyze's, or both say undecided (issue 13).

scripts/adversarial_sweep.py is the long pass (thousands of chains against exact structures); these
are its fast twins on a fresh random set and the helpers the sweep's gate is built from.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from _chain_studies import zip_chain_study

from physzeros.algebra.chain import ChainSpec, chain_matrices
from physzeros.algebra.chain_modes import chain_modes
from physzeros.algebra.modal import (
    ModalModel,
    S_root_errors,
    _pair_delta,
    _solver_errors,
    decided_batched,
    pair_deltas,
    root_rounding_bounds,
    undecided_roots,
)
from physzeros.algebra.paper import structure_name
from physzeros.errors import ModelError
from physzeros.studies.analytic import evaluate_chunk, paper_columns
from physzeros.studies.schema import load_study



def _extreme_chains(seed: int, n: int):
    """Three-mass chains spanning up to 1e12 (as scripts/adversarial_sweep.py draws them, from another random state)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        if rng.random() < 0.5:
            m, k = 10.0 ** rng.uniform(-6, 6, 3), 10.0 ** rng.uniform(-6, 6, 3)
        else:
            m, k = rng.uniform(0.5, 2.0, 3), rng.uniform(0.5, 2.0, 3)
            which = int(rng.integers(6))
            val = 10.0 ** rng.choice([-12.0, -10.0, 10.0, 12.0])
            (m if which < 3 else k)[which % 3] *= val
        if rng.random() < 0.5:
            k[2] = 0.0  # a tree: analyze takes its zeros from the structure
        b = np.zeros(3)
        b[int(rng.integers(3))] = 1.0
        if rng.random() < 0.3:
            b = np.round(rng.normal(size=3), 3)
        kind = rng.choice(["collocated", "point", "dense"])
        c = (b * 1.5 if kind == "collocated" else np.eye(3)[int(rng.integers(3))] if kind == "point"
             else np.round(rng.normal(size=3), 3))
        out.append((m, k, b, c))
    return out


def _sweep(tmp_path: Path, chains):
    """The structure and paper_reason columns of one zip study of ``chains``, through evaluate_chunk."""
    text = zip_chain_study(chains)
    f = tmp_path / "extreme.toml"
    f.write_text(text)
    table = evaluate_chunk(load_study(f), 0).table
    return table.column("structure").to_pylist(), table.column("paper_reason").to_pylist()


def _analyze(m, k, b, c):
    """analyze's answer for the chain: (structure name, None) or (None, its one-line refusal)."""
    M, K, bb, cc = chain_matrices(ChainSpec(masses=tuple(m), k12=float(k[0]), k23=float(k[1]), k13=float(k[2]),
                                            b=tuple(b), c=tuple(c)))
    try:
        model = ModalModel.from_matrices(M, K, bb, cc)
        why = model.undecided()
        return (None, why) if why is not None else (structure_name(model.structure()), None)
    except ModelError as exc:
        return None, str(exc)


def test_sweep_structure_is_analyzes_on_extreme_chains(tmp_path):
    # random state 20261215: not the one the gate was tuned on (scripts/adversarial_sweep.py uses 0)
    chains = _extreme_chains(20261215, 240)
    got, reasons = _sweep(tmp_path, chains)
    decided = undecided = 0
    for (m, k, b, c), s, why in zip(chains, got, reasons):
        a, refusal = _analyze(m, k, b, c)
        label = f"m={m.tolist()} k={k.tolist()} b={b.tolist()} c={c.tolist()}"
        if a is None:
            assert s is None, f"{label}: analyze refuses ({refusal}), the sweep says {s}"
            assert why, f"{label}: an undecided row must say why in paper_reason"
            undecided += 1
        else:
            assert s == a, f"{label}: sweep {s}, analyze {a}"
            decided += 1
    # the set has both kinds, so the assertions above could fail either way
    assert decided > 150 and undecided >= 1, (decided, undecided)


def test_light_and_stiff_chains_keep_their_zeros(tmp_path):
    # issue 13 item 6, decided by the spring tree (exact structures from rationals, as
    # scripts/adversarial_sweep.py computes them, in the comments):
    # - k12 = 1, k23 = 1e12 N/m, collocated on mass 1: the MMP pair at +-0.5345j (masses 2 and 3
    #   welded by the stiff spring, on k12: sqrt(1/3.5)); the stiff clamped frequency lies within 1e-12
    #   of the stiff pole and cancels with it (exact: MMP+MMP, the second pair on that pole);
    # - a 1e-10 kg mass 1, collocated on it: the other two masses, clamped at it, have two ordinary
    #   frequencies: MMP+MMP (exact: MMP+MMP only);
    # - a 1e10 or 3e12 kg mass 2 between force on 1 and sensor on 3: the path covers the chain, so
    #   c adj(K + SM) b = k12 k23 has no root (exact: none); N(S) from the residues, whose sum cancels
    #   to rounding, gave MMP+RMP-RNMP and a CMP-CNMP quartet before the gate
    chains = [
        (np.array([1.0, 1.5, 2.0]), np.array([1.0, 1e12, 0.0]), np.eye(3)[0], np.eye(3)[0]),
        (np.array([1e-10, 1.0, 2.0]), np.array([1.0, 3.0, 0.0]), np.eye(3)[0], np.eye(3)[0]),
        (np.array([0.5, 1e10, 0.8]), np.array([1.6, 1.2, 0.0]), np.eye(3)[0], np.eye(3)[2]),
        (np.array([0.5, 3e12, 0.8]), np.array([1.6, 1.2, 0.0]), np.eye(3)[0], np.eye(3)[2]),
    ]
    got, reasons = _sweep(tmp_path, chains)
    assert got == ["MMP", "MMP+MMP", "none", "none"], (got, reasons)
    for (m, k, b, c), s in zip(chains, got):
        assert _analyze(m, k, b, c)[0] == s


def test_undecided_row_is_null_with_the_reason(tmp_path):
    # a row analyze refuses: the sweep row's structure is null, paper_reason names double precision
    chains = _extreme_chains(20261215, 240)
    refused = [ch for ch in chains if _analyze(*ch)[0] is None]
    assert refused, "the random set has an undecided chain"
    got, reasons = _sweep(tmp_path, refused[:3])
    assert got == [None] * len(got)
    assert all("double precision" in r for r in reasons), reasons


def test_gate_leaves_ordinary_rows_to_the_closed_form():
    # the paper's ordinary chains (masses 1..2000 kg, springs 100 N/m) all keep the fast path: their
    # columns equal those computed with the gate off (no rounding bounds), row for row
    rng = np.random.default_rng(3)
    n = 2000
    masses = np.column_stack([np.ones(n), 10.0 ** rng.uniform(0.3, 3.3, n), np.ones(n)])
    c = np.column_stack([rng.uniform(-0.5, 0.5, n), np.zeros(n), np.ones(n)])
    b = np.tile([1.0, 0.0, 0.0], (n, 1))
    om, al, sc, er = chain_modes(masses, 100.0, 100.0, 0.0, b, c, rounding=True)
    gated = paper_columns(om, al, residue_scales=sc, residue_errors=er)
    plain = paper_columns(om, al)
    assert gated["structure"].equals(plain["structure"])
    assert np.array_equal(gated["margin"], plain["margin"], equal_nan=True)
    assert gated["paper_reason"].null_count == n


def _random_models(rng, count):
    for _ in range(count):
        n = int(rng.integers(2, 6))
        om = np.sort(10.0 ** rng.uniform(-3, 3, n))
        om[0] = 0.0 if rng.random() < 0.5 else om[0]
        al = rng.normal(size=n) * 10.0 ** rng.uniform(-3, 3, n)
        er = np.abs(al) * 10.0 ** rng.uniform(-16, 0, n)  # bounds from negligible to the residue's size
        S = (rng.normal(size=n - 1) + 1j * rng.normal(size=n - 1) * (rng.random(n - 1) < 0.4)) * 10.0 ** rng.uniform(-3, 6, n - 1)
        yield om, al, er, S


def test_decided_batched_is_the_undecided_rule():
    # at margin 1 decided_batched says exactly what undecided_roots says, model by model (both
    # outcomes occur); the batched bounds are bit for bit the per-model ones
    rng = np.random.default_rng(11)
    seen = {True: 0, False: 0}
    for om, al, er, S in _random_models(rng, 600):
        bound = root_rounding_bounds(om[None], al[None], er[None], S[None])[0]
        assert np.array_equal(bound, 4.0 * (S_root_errors(om, al, er, S) + _solver_errors(om, al, S)))
        d = bool(decided_batched(al[None], S[None], bound[None])[0])
        assert d == (undecided_roots(om, al, er, S) is None)
        seen[d] += 1
    assert min(seen.values()) > 50, seen


def test_pair_deltas_are_pair_delta():
    # every flexible mode's distance of its zero from its pole, over all the other modes, as the
    # scalar _pair_delta computes it (same terms, summed in another order: 1e-12 relative)
    rng = np.random.default_rng(5)
    for om, al, _, _ in _random_models(rng, 200):
        got = pair_deltas(om, al)
        for i in range(om.size):
            want = _pair_delta(om, al, i, [j for j in range(om.size) if j != i], float(al[i])) if om[i] > 0 else math.inf
            assert got[i] == pytest.approx(want, rel=1e-12)


# ------------------------------------------------------------------ the slow rows are analyze's models
def _exact_structures(m, k, b, c):
    """The exact structure(s) of a chain, decided in rationals (tests/_exact_reference.exact_structures, which
    scripts/adversarial_sweep.py uses: the minimal p / gcd(p, det(K + S M)), sympy's exact real-root
    isolation), as names."""
    from _exact_reference import exact_MK, exact_structures

    springs = [(0, 1, k[0]), (1, 2, k[1])] + ([(0, 2, k[2])] if k[2] else [])
    return {structure_name(s) for s in exact_structures(*exact_MK(m, springs), b, c)}


#: Loop chains with point weights and ratios to 1e12 whose sweep rows had no zeros while the exact
#: answer is one MMP pair (the slow rows had no Markov parameters): N(S)'s degree 1 comes from
#: h_0 = c M^-1 b = 0 structurally (no common mass), h_1 != 0.
LOOP_ROWS = [
    ([526359.4266945746, 0.0004236989487909576, 857870.6003211219], [71355.86620520451, 3.4330033737352004, 0.0005869661285674201], 2, 0),
    ([2.2116120620020266e-06, 3443.6555113249233, 60217.15538285133], [818965.5713297556, 11729.21503251349, 2.2479132674903144e-05], 0, 2),
    ([2288.225849204033, 308.19395539943747, 6.125906338786743e-06], [0.0008631782357155232, 167567.26614670805, 0.13079010340142547], 1, 0),
    ([0.02788065706512599, 41.90831107328105, 1.0009004958502142e-06], [7.110949810197449e-06, 1301.7352792632735, 2.7533798408245224e-05], 0, 1),
]


def test_slow_loop_rows_take_the_degree_from_the_matrices(tmp_path):
    chains = [(np.array(m), np.array(k), np.eye(3)[i], np.eye(3)[j]) for m, k, i, j in LOOP_ROWS]
    got, reasons = _sweep(tmp_path, chains)
    for (m, k, b, c), s, why in zip(chains, got, reasons):
        a, refusal = _analyze(m, k, b, c)
        assert s == a, (m, k, s, why, a, refusal)  # the row is analyze's answer, or both refuse
        if s is None:
            assert why == refusal  # the same one-line reason
        else:
            assert s in _exact_structures(m, k, b, c)  # and right: the exact structure (MMP)
    # before: "none" on all four; now two MMP (exact) and two refused, as analyze refuses them (their
    # residue-based rounding bounds reach the root's distance from 0)
    assert sorted(got, key=str) == ["MMP", "MMP", None, None], got


def test_loop_rows_with_point_weights_are_analyzes(tmp_path):
    # a fresh random set of loop chains with point weights (ratios to 1e12): every row is analyze's
    # answer, decided or refused; a decided row's structure is the exact one
    rng = np.random.default_rng(20261216)
    chains = []
    for m, k, _, _ in _extreme_chains(20261216, 120):
        k = k.copy()
        if k[2] == 0.0:
            k[2] = 10.0 ** rng.uniform(-6, 6)
        chains.append((m, k, np.eye(3)[int(rng.integers(3))], np.eye(3)[int(rng.integers(3))]))
    got, reasons = _sweep(tmp_path, chains)
    for (m, k, b, c), s, why in zip(chains, got, reasons):
        a, refusal = _analyze(m, k, b, c)
        assert s == a and (s is not None or why == refusal), (m, k, b, c, s, why, a, refusal)
    for (m, k, b, c), s in list(zip(chains, got))[:40]:  # the exact reference costs ~20 ms a chain
        if s is not None:
            assert s in _exact_structures(m, k, b, c), (m, k, b, c, s)


def test_fast_rows_need_the_matrices_relative_degree_zero():
    # first_markov_decided against structural_relative_degree, row by row: where the batched test says
    # h_0 is decided nonzero (with the gate's margin), the slow way finds r = 0; random diagonal masses
    # and weights, a quarter with h_0 cancelling to rounding (c orthogonal to M^-1 b but for an ulp)
    from physzeros.algebra.modal import first_markov_decided, structural_relative_degree

    rng = np.random.default_rng(8)
    n = 400
    m = 10.0 ** rng.uniform(-6, 6, (n, 3))
    b = np.round(rng.normal(size=(n, 3)), 3)
    c = np.round(rng.normal(size=(n, 3)), 3)
    for t in range(0, n, 4):  # c2 b2/m2 = -(c1 b1/m1 + c3 b3/m3): h_0 = 0 to rounding
        c[t, 1] = -(c[t, 0] * b[t, 0] / m[t, 0] + c[t, 2] * b[t, 2] / m[t, 2]) * m[t, 1] / b[t, 1]
    K = np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    fast = first_markov_decided(m, b, c, margin=16.0)
    exact = first_markov_decided(m, b, c, margin=1.0)
    seen = {True: 0, False: 0}
    for t in range(n):
        r, _, why = structural_relative_degree(np.diag(m[t]), K, b[t], c[t])
        if fast[t]:
            assert r == 0 and why is None
        if r != 0:
            assert not exact[t]  # what the slow way does not find at r = 0 is never passed
        seen[bool(fast[t])] += 1
    assert min(seen.values()) >= 50, seen  # both outcomes occur


# ------------------------------------------------------------------ an MJCF base with an undecided configuration
def test_mjcf_sweep_writes_an_undecided_configuration_as_a_null_row(tmp_path):
    # the loop reproducer as an MJCF file (force on mass 1, sensor on mass 3, cross spring k13):
    # at k13 = 2.25e-5 N/m analyze refuses it (the residue-based rounding bound of its one zero pair
    # reaches the pair's distance from 0), at 1 and 1000 N/m it is one MMP pair (exact: the rational
    # reference, as scripts/adversarial_sweep.py decides it)
    import subprocess
    import sys

    import pandas as pd

    from physzeros.physics.build import to_xml

    spec = ChainSpec(masses=(2.2116120620020266e-06, 3443.6555113249233, 60217.15538285133), k12=818965.5713297556,
                     k23=11729.21503251349, k13=1.0, b=(1.0, 0.0, 0.0), c=(0.0, 0.0, 1.0))
    (tmp_path / "loop.xml").write_text(to_xml(spec))
    study = tmp_path / "loop.toml"
    study.write_text('name = "loop"\ndepth = "analytic"\n[base]\nmjcf = "loop.xml"\n'
                     "[vary]\nspring13 = { values = [2.2479132674903144e-05, 1.0, 1000.0] }\n")
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "physzeros", "sweep", str(study), "-o", str(out), "--workers", "1",
                          "--quiet"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    df = pd.read_parquet(out).sort_values("config")
    st, why = df["structure"].tolist(), df["paper_reason"].tolist()
    assert pd.isna(st[0]) and why[0].startswith("double precision cannot decide the zero pair"), (st, why)
    assert st[1:] == ["MMP", "MMP"] and all(pd.isna(w) for w in why[1:]), (st, why)
    assert df["structure_code"].tolist() == [-1, 1, 1]  # STRUCTURES.index(("MMP",)): typed rows keep their codes
    assert np.all(np.isfinite(df[["omega_1", "omega_2", "omega_3"]].to_numpy()))  # the modes are kept
    for k13, s in zip((1.0, 1000.0), st[1:]):
        assert s in _exact_structures(spec.masses, (spec.k12, spec.k23, k13), spec.b, spec.c)


@pytest.mark.parametrize("damped", [False, True])
def test_mjcf_validate_depth_leaves_an_undecided_configuration_unresolved(tmp_path, damped):
    # the same loop at depth "validate": the undecided configuration is not simulated, its reasons
    # say why (the analysis's own reason), and a damped study's verdict is "unresolved", never "disagree"
    from physzeros.physics.build import to_xml

    spec = ChainSpec(masses=(2.2116120620020266e-06, 3443.6555113249233, 60217.15538285133), k12=818965.5713297556,
                     k23=11729.21503251349, k13=1.0, b=(1.0, 0.0, 0.0), c=(0.0, 0.0, 1.0))
    xml = to_xml(spec)
    if damped:
        xml = xml.replace('<joint name="x3" type="slide" axis="1 0 0" />',
                          '<joint name="x3" type="slide" axis="1 0 0" damping="10" />')
        assert 'damping="10"' in xml
    (tmp_path / "loop.xml").write_text(xml)
    study = tmp_path / "loop.toml"
    study.write_text('name = "loop"\ndepth = "validate"\n[base]\nmjcf = "loop.xml"\n'
                     "[vary]\nspring13 = { values = [2.2479132674903144e-05, 1000.0] }\n")
    s = load_study(study)
    assert s.damped == damped
    t = evaluate_chunk(s, 0).table
    st, why, reasons = (t.column(k).to_pylist() for k in ("structure", "paper_reason", "reasons"))
    assert st[0] is None and why[0].startswith("double precision cannot decide")
    assert reasons[0].startswith("not simulated: the analysis is undecided: double precision cannot decide"), reasons[0]
    assert t.column("agree").to_pylist()[0] is False and t.column("n_steps").to_pylist()[0] == 0
    # not agree, and not a disagreement either: the verdict column says which, undamped and damped alike
    assert t.column("verdict").to_pylist()[0] == "unresolved"
    if damped:
        assert t.column("nmp_count").to_pylist()[0] == -1  # no zero summary for untyped zeros
    assert st[1] == "MMP"
