"""Tests of physzeros.studies.sweep (execution, resume, executors), physzeros.figures.maps and the CLI.

The vectorised analytic path is checked against its slow, obvious twin: a
loop over configurations through ChainSpec -> chain_matrices ->
ModalModel.from_matrices (scipy's generalised eigh, not numpy's batched one on
the mass-normalised matrix) -> ModalModel.structure (roots of N(S), not the
closed form) and paper_view. Executors and resume are checked bit for bit.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from physzeros.physics.analysis import analyze_mjmodel
from physzeros.algebra.chain import ChainSpec, chain_matrices
from physzeros.physics.build import to_spec
from physzeros.cli import main
from physzeros.errors import StudyError
from physzeros.figures.maps import plot_structure_map
from physzeros.figures.save import save_figure
from physzeros.algebra.modal import ModalModel
from physzeros.algebra.paper import paper_view, structure_code
from physzeros.studies.schema import Study, load_study, parse_study, resolve_study
from physzeros.studies.executors import LOCAL_CLUSTER_CONFIG
from physzeros.studies.sweep import (
    MANIFEST,
    DaskExecutor,
    LocalExecutor,
    chain_modes,
    chain_modes_eigh,
    evaluate_chunk,
    paper_columns,
    read_results,
    run_study,
)


def study_of(text: str, source: str = "<string>", base_dir=".") -> Study:
    """Parse and resolve a study given as text (what load_study does for a file)."""
    return resolve_study(parse_study(text, source=source), base_dir=base_dir)

ROOT = Path(__file__).resolve().parents[1]

BASE = """\
[base]
masses = [1.0, 1.0, 1.0]
k12 = 10.0
k23 = 10.0
k13 = 0.0
b = [1.0, 0.0, 0.0]
c = [0.0, 0.0, 1.0]
"""

RANDOM = BASE + textwrap.dedent(
    """\
    [vary]
    count = 600
    seed = 11
    m1 = { loguniform = [0.1, 10.0] }
    m2 = { loguniform = [0.1, 10.0] }
    m3 = { loguniform = [0.1, 10.0] }
    k12 = { loguniform = [1.0, 100.0] }
    k23 = { loguniform = [1.0, 100.0] }
    k13 = { uniform = [0.0, 50.0] }
    b2 = { uniform = [-1.0, 1.0] }
    c1 = { uniform = [-1.0, 1.0] }
    c2 = { uniform = [-1.0, 1.0] }
    """
)

# a grid that hits the non-paper rows exactly: c1 = 0 is a point force at one
# end sensed at the other (a = b = 0: no zeros), c = (-1, 0, 1) on a symmetric
# chain sees no rigid-body mode (alpha_R = 0), c = (1, 0, 1) cancels the
# antisymmetric mode
GRID = BASE + textwrap.dedent(
    """\
    [vary]
    c1 = { linspace = [-1.0, 1.0, 9] }
    c2 = { values = [0.0, 0.3, -2.0] }
    """
)


def assert_tables_identical(a: pa.Table, b: pa.Table) -> None:
    """Same columns, types and bits (NaN payloads and -0.0 included), row for row."""
    assert a.schema.names == b.schema.names
    assert a.schema.types == b.schema.types, (a.schema, b.schema)
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        x, y = a[name], b[name]
        if pa.types.is_floating(x.type) or pa.types.is_integer(x.type) or pa.types.is_boolean(x.type):
            xa, ya = x.to_numpy(zero_copy_only=False), y.to_numpy(zero_copy_only=False)
            same = xa.view(np.uint8) == ya.view(np.uint8) if xa.dtype.kind == "f" else xa == ya
            bad = np.flatnonzero(~np.asarray(same).reshape(xa.size, -1).all(axis=1))
            assert bad.size == 0, f"column {name}: {bad.size} rows differ, first {bad[0]}: {xa[bad[0]]!r} vs {ya[bad[0]]!r}"
        else:
            assert x.to_pylist() == y.to_pylist(), f"column {name} differs"


def chain_of(p: dict, i: int) -> ChainSpec:
    g = lambda k, d: float(p[k][i]) if k in p else d  # noqa: E731
    return ChainSpec(
        masses=(g("m1", 1.0), g("m2", 1.0), g("m3", 1.0)),
        k12=g("k12", 10.0),
        k23=g("k23", 10.0),
        k13=g("k13", 0.0),
        b=(g("b1", 1.0), g("b2", 0.0), g("b3", 0.0)),
        c=(g("c1", 0.0), g("c2", 0.0), g("c3", 1.0)),
    )


# ------------------------------------------------------------------ the analytic core vs a loop
@pytest.mark.parametrize("text", [RANDOM, GRID], ids=["random", "grid-with-degenerate-rows"])
def test_vectorised_rows_equal_a_loop_through_modal_and_paper_view(text):
    s = study_of(text)
    t = evaluate_chunk(s, 0).table.to_pandas()
    p = s.configurations(0, s.n_configs)
    assert len(t) == s.n_configs
    rows = t.to_dict("records")
    for i in range(s.n_configs):
        spec = chain_of(p, i)
        model = ModalModel.from_matrices(*chain_matrices(spec))
        row = pd.Series(rows[i])
        om = row[["omega_1", "omega_2", "omega_3"]].to_numpy(float)
        al = row[["alpha_1", "alpha_2", "alpha_3"]].to_numpy(float)
        # two symmetric eigensolvers on the same numbers: modes agree to a few ulp of the largest
        np.testing.assert_allclose(om, model.omegas, rtol=0, atol=1e-12 * model.omegas.max())
        np.testing.assert_allclose(al, model.residues, rtol=0, atol=1e-12 * np.abs(model.residues).max())
        # the structure from the roots of N(S); the closed form is what the row holds
        assert row.structure_code == structure_code(model.structure()), (i, row.structure, model.structure())
        try:
            v = paper_view(model)
        except Exception as exc:  # noqa: BLE001 - NotPaperSystemError: the row must say why
            assert not row.paper and row.paper_reason == str(exc)
            assert np.isnan(row.kappa) and pd.isna(row.case)
            continue
        assert row.paper and pd.isna(row.paper_reason)
        # normalised quantities divide by alpha_R (and alpha_v): a residue error of
        # 1e-14 * max|alpha| grows by max|alpha|/|alpha_R|, up to ~1e-11 on these draws
        for col, ref in (("kappa", v.kappa), ("eta", v.eta), ("alpha_v", v.alpha_v), ("alpha_u", v.alpha_u)):
            np.testing.assert_allclose(row[col], ref, rtol=1e-9, err_msg=col)
        # margins are relative distances (alpha_v - v)/|v|: on a boundary (the grid has rows
        # exactly on one) they are rounding-level numbers, compared absolutely
        for col, ref, atol in (("alpha_v_break_away", v.alpha_v_break_away, 0.0), ("alpha_v_rejoin", v.alpha_v_rejoin, 0.0),
                               ("margin", v.margin, 1e-9)):
            if ref is None:
                assert np.isnan(row[col]), col
            else:
                np.testing.assert_allclose(row[col], ref, rtol=1e-9, atol=atol, err_msg=col)
        # -1/(1 + kappa) has condition 1/|1 + kappa|: at kappa = -1 exactly (the grid has such
        # rows) each solver lands within rounding of it and the value is +-1e15 or none; its
        # reciprocal -(1 + kappa) is what both know to kappa's accuracy
        recip = lambda x: 0.0 if x is None or np.isnan(x) else -1.0 / x  # noqa: E731
        np.testing.assert_allclose(recip(row.alpha_v_transition), recip(v.alpha_v_transition), rtol=0,
                                   atol=1e-9 * max(1.0, abs(v.kappa)), err_msg="1/alpha_v_transition")
        assert (row.case, row.panel) == (v.case, v.panel)
        row_nearest = None if pd.isna(row.nearest) else row.nearest
        assert (row_nearest is None) == (v.nearest is None)  # no special value in alpha_v's panel
        if row_nearest != v.nearest:  # a tie (|margin| equal to rounding, as on a grid row) picks either
            col = {"break-away": "margin_break_away", "re-join": "margin_rejoin", "transition": "margin_transition"}
            np.testing.assert_allclose(abs(row[col[row.nearest]]), abs(row[col[v.nearest]]), rtol=0, atol=1e-9,
                                       err_msg=f"nearest {row.nearest} vs {v.nearest}")
        assert bool(row.alternating_signs) == v.alternating_signs and bool(row.sign_flipped) == v.sign_flipped
        assert row.structure == ("+".join(v.predicted) or "none")


def test_grid_covers_the_degenerate_rows():
    t = evaluate_chunk(study_of(GRID), 0).table.to_pandas()
    reasons = set(t.paper_reason.dropna())
    assert any("rigid-body residue" in r for r in reasons)
    assert any("minimal form has 2 modes" in r for r in reasons)
    assert "none" in set(t.structure)


def test_chain_through_mujoco_agrees():
    """A few configurations through the MJCF and MuJoCo's linearisation (finite differences of
    exactly linear springs are exact; to_spec rounds numbers to 12 digits: 1e-9 relative)."""
    s = study_of(RANDOM)
    t = evaluate_chunk(s, 0).table.to_pandas()
    p = s.configurations(0, 5)
    for i in range(5):
        a = analyze_mjmodel(to_spec(chain_of(p, i)).compile(), name="c")
        np.testing.assert_allclose(t.loc[i, ["omega_1", "omega_2", "omega_3"]].to_numpy(float), a.modal.omegas,
                                   rtol=1e-9, atol=1e-9 * a.modal.omegas.max())
        np.testing.assert_allclose(t.loc[i, ["alpha_1", "alpha_2", "alpha_3"]].to_numpy(float), a.modal.residues,
                                   rtol=0, atol=1e-9 * np.abs(a.modal.residues).max())


@pytest.mark.parametrize("modes", [chain_modes, chain_modes_eigh], ids=["closed-form", "eigh"])
def test_rigid_body_eigenvalue_is_exactly_zero(modes):
    om, _ = modes(np.array([[1.0, 1e3, 1e-3]]), [1e6], [1.0], [0.0], [[1.0, 0, 0]], [[0, 0, 1.0]])
    assert om[0, 0] == 0.0 and om[0, 1] > 0


# ------------------------------------------------------------------ the closed form vs its twins
def _draws(n, rng, *, masses, k12, k23, k13, b=None):
    """(n, 3) masses, springs, weights: b and c uniform in [-1, 1] unless b is given."""
    b = rng.uniform(-1, 1, (n, 3)) if b is None else b
    return dict(masses=masses, k12=k12, k23=k23, k13=k13, b=b, c=rng.uniform(-1, 1, (n, 3)))


def _family(name: str, n: int = 400):
    rng = np.random.default_rng(sum(map(ord, name)))  # a seed per family, stable across runs
    lu = lambda lo, hi, size=n: np.exp(rng.uniform(np.log(lo), np.log(hi), size))  # noqa: E731
    ones = np.ones(n)
    if name == "cross spring":
        return _draws(n, rng, masses=lu(0.1, 10, (n, 3)), k12=lu(1, 100), k23=lu(1, 100), k13=rng.uniform(0, 50, n))
    if name == "serial":
        return _draws(n, rng, masses=lu(0.1, 10, (n, 3)), k12=lu(1, 100), k23=lu(1, 100), k13=0 * ones)
    if name == "heavy middle, eta -> 1":  # eta^2 = 1/(1 + 2m/mu): gap 2e-5 of omega_v^2 at mu = 1e5
        m = np.column_stack([ones, lu(1e2, 1e5), ones * (1 + rng.uniform(-1e-3, 1e-3, n))])
        return _draws(n, rng, masses=m, k12=10 * ones, k23=10 * (1 + rng.uniform(-1e-3, 1e-3, n)), k13=0 * ones)
    if name == "triangle, nearly double":  # equal masses, k13 = k (1 + delta): gap ~ delta
        return _draws(n, rng, masses=np.ones((n, 3)), k12=ones, k23=ones, k13=1 + lu(1e-7, 1e-2))
    if name == "symmetric, symmetric drive":  # the antisymmetric mode is not driven: its residue is 0
        m, mu, k = lu(0.1, 10), lu(0.1, 10), lu(1, 100)
        b1, b2 = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        return _draws(n, rng, masses=np.column_stack([m, mu, m]), k12=k, k23=k, k13=rng.uniform(0, 50, n),
                      b=np.column_stack([b1, b2, b1]))
    raise KeyError(name)


FAMILIES = ["cross spring", "serial", "heavy middle, eta -> 1", "triangle, nearly double", "symmetric, symmetric drive"]


def assert_modes_match(om, al, om_ref, al_ref, *, what: str) -> None:
    """Frequencies to 1e-12 of the largest; residues to 1e-14 of the largest times the conditioning
    of the reference's mode shapes, omega_v^2 / (smallest gap between the eigenvalues 0, lam_u,
    lam_v): an eigensolver's mode shapes are that sensitive (Golub & Van Loan, 8.1.2), and the
    residues of two nearly coincident modes with them. 1e-14 to 1e-10 relative on these draws."""
    lam = om_ref**2
    gap = np.minimum(lam[:, 1] - lam[:, 0], lam[:, 2] - lam[:, 1])
    cond = np.maximum(1.0, lam[:, 2] / np.maximum(gap, 1e-300))
    d_om = np.abs(om - om_ref).max(axis=1) / om_ref[:, 2]
    d_al = np.abs(al - al_ref).max(axis=1) / np.abs(al_ref).max(axis=1)
    bad = np.flatnonzero((d_om > 1e-12) | (d_al > 1e-14 * cond))
    assert bad.size == 0, (f"{what}: {bad.size} rows differ, first {bad[0]}: omegas {om[bad[0]]} vs {om_ref[bad[0]]}, "
                           f"residues {al[bad[0]]} vs {al_ref[bad[0]]} (allowed {1e-14 * cond[bad[0]]:.1e} relative)")


@pytest.mark.parametrize("family", FAMILIES)
def test_closed_form_modes_equal_the_eigh_twin_and_a_loop(family):
    d = _family(family)
    om, al = chain_modes(**d)
    om_e, al_e = chain_modes_eigh(**d)
    assert np.all(np.diff(om, axis=1) >= 0) and np.all(om[:, 0] == 0.0)
    assert_modes_match(om, al, om_e, al_e, what="closed form vs batched eigh")
    # a per-configuration loop through ChainSpec, chain_matrices and scipy's generalised eigh
    for i in range(40):
        spec = ChainSpec(masses=tuple(d["masses"][i]), k12=float(d["k12"][i]), k23=float(d["k23"][i]),
                         k13=float(d["k13"][i]), b=tuple(d["b"][i]), c=tuple(d["c"][i]))
        model = ModalModel.from_matrices(*chain_matrices(spec))
        assert_modes_match(om[i: i + 1], al[i: i + 1], model.omegas[None], model.residues[None], what=f"row {i} vs a loop")


def _exact_modes(d: dict, i: int, mp) -> tuple[np.ndarray, np.ndarray]:
    """Row ``i`` of ``d`` in 40-digit arithmetic (mpmath's Jacobi eigensolver)."""
    m = [mp.mpf(float(x)) for x in d["masses"][i]]
    K = mp.zeros(3)
    for (a, b), key in (((0, 1), "k12"), ((1, 2), "k23"), ((0, 2), "k13")):
        k = mp.mpf(float(d[key][i]))
        K[a, a] += k
        K[b, b] += k
        K[a, b] -= k
        K[b, a] -= k
    h = mp.diag([1 / mp.sqrt(x) for x in m])
    lam, V = mp.eigsy(h * K * h)
    order = sorted(range(3), key=lambda j: lam[j])
    phi = h * V
    res = [mp.fsum(d["c"][i][r] * phi[r, j] for r in range(3)) * mp.fsum(d["b"][i][r] * phi[r, j] for r in range(3))
           for j in order]
    return np.array([float(mp.sqrt(max(lam[j], 0))) for j in order]), np.array([float(x) for x in res])


@pytest.mark.parametrize("family", ["cross spring", "heavy middle, eta -> 1", "triangle, nearly double"])
def test_closed_form_against_exact_arithmetic(family):
    """The closed form is backward stable, like a symmetric eigensolver: residues to 1e-15 of the
    largest times the conditioning (assert_modes_match). Where the near coincidence comes from k13
    alone (the triangle: k13 enters one entry of the projected 2x2) it keeps every digit, where
    eigh loses them as 1/gap (2e-9 at a gap of 1e-7)."""
    import mpmath as mp  # a test dependency (pyproject [test])
    mp.mp.dps = 40
    d = _family(family, n=20)
    om, al = chain_modes(**d)
    for i in range(20):
        om_x, al_x = _exact_modes(d, i, mp)
        lam = om_x**2
        cond = lam[2] / min(lam[1], lam[2] - lam[1])
        err = np.abs(al[i] - al_x).max() / np.abs(al_x).max()
        allowed = 1e-15 * (1.0 if family.startswith("triangle") else max(1.0, cond))
        assert err <= allowed, f"{family} row {i}: residues {al[i]} vs {al_x}: {err:.1e} > {allowed:.1e}"
        np.testing.assert_allclose(om[i, 1:], om_x[1:], rtol=1e-15 * 4)


def test_exactly_double_flexible_mode():
    # the triangle m = 1, k12 = k23 = k13 = 1: lam_u = lam_v = 3; the two residues are not
    # unique, their sum is (what ModalModel.minimal keeps of one mode)
    args = dict(masses=[[1.0, 1.0, 1.0]], k12=[1.0], k23=[1.0], k13=[1.0], b=[[1.0, 0.2, 0.0]], c=[[0.0, 0.3, 1.0]])
    om, al = chain_modes(**args)
    om_e, al_e = chain_modes_eigh(**args)
    np.testing.assert_allclose(om, om_e, rtol=0, atol=1e-15 * 3)
    np.testing.assert_allclose(al[0, 1] + al[0, 2], al_e[0, 1] + al_e[0, 2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(al[0, 0], al_e[0, 0], rtol=1e-15)


def test_symmetric_drive_gives_a_rounding_level_residue_that_modal_drops():
    d = _family("symmetric, symmetric drive", n=200)
    om, al = chain_modes(**d)
    # the chain m -k- mu -k- m with k13: the antisymmetric mode (1, 0, -1) has lam = (k + 2 k13)/m,
    # the symmetric flexible one lam = k (1/m + 2/mu); k13 raises only the first, so either is lower
    m, mu, k, k13 = d["masses"][:, 0], d["masses"][:, 1], d["k12"], d["k13"]
    lam_anti = (k + 2 * k13) / m
    lam_sym = k * (1 / m + 2 / mu)
    anti = np.where(lam_anti < lam_sym, 1, 2)
    a_anti = al[np.arange(200), anti]
    assert np.all(np.abs(a_anti) <= 1e-15 * np.abs(al).max(axis=1)), np.abs(a_anti).max()
    np.testing.assert_allclose(om[np.arange(200), anti], np.sqrt(lam_anti), rtol=1e-14)
    cols = paper_columns(om, al)
    assert not cols["paper"].any()
    assert all("minimal form has 2 modes" in r for r in cols["paper_reason"].to_pylist())


# ------------------------------------------------------------------ files, executors, resume
def test_run_writes_chunks_manifest_and_reads_back(tmp_path):
    s = study_of(RANDOM.replace("count = 600", "count = 2500") + "", source="r.toml")
    s = type(s)(**{**s.__dict__, "chunk_size": 1000})
    calls = []
    with LocalExecutor(workers=1) as ex:
        r = run_study(s, tmp_path / "out", executor=ex, csv=True, progress=lambda d, n: calls.append((d, n)))
    assert (r.n_chunks, r.chunks_run, r.chunks_skipped, r.configs_run) == (3, 3, 0, 2500)
    assert calls[0] == (0, 2500) and calls[-1] == (2500, 2500) and [c[0] for c in calls] == sorted(c[0] for c in calls)
    files = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert files == ["_manifest.json", "_results.csv", "chunk-000000.parquet", "chunk-000001.parquet", "chunk-000002.parquet"]
    man = json.loads((tmp_path / "out" / MANIFEST).read_text())
    assert man["study_hash"] == s.hash and man["chunk_size"] == 1000 and man["n_chunks"] == 3 and man["complete"]
    df = pd.read_parquet(tmp_path / "out")  # the folder is the dataset, in configuration order
    assert list(df.config) == list(range(2500))
    assert_tables_identical(pa.Table.from_pandas(df, preserve_index=False), pa.Table.from_pandas(read_results(tmp_path / "out").to_pandas(), preserve_index=False))
    csv = pd.read_csv(tmp_path / "out" / "_results.csv")
    assert list(csv.columns) == list(df.columns) and len(csv) == 2500
    np.testing.assert_array_equal(csv.kappa.to_numpy(), df.kappa.to_numpy())  # CSV keeps every digit
    assert list(csv.structure) == list(df.structure.astype(str))


def test_results_do_not_depend_on_chunk_size_or_workers(tmp_path):
    s = study_of(RANDOM)
    ref = evaluate_chunk(s, 0).table
    small = type(s)(**{**s.__dict__, "chunk_size": 700})
    with LocalExecutor(workers=2) as ex:
        run_study(small, tmp_path / "o", executor=ex)
    assert_tables_identical(read_results(tmp_path / "o"), ref)


def _dask_config(keys):
    import dask

    return [dask.config.get(k) for k in keys]


def test_dask_local_cluster_equals_local_executor(tmp_path):
    s = study_of(RANDOM.replace("count = 600", "count = 6000"))
    s = type(s)(**{**s.__dict__, "chunk_size": 1000})
    with LocalExecutor(workers=1) as ex:
        run_study(s, tmp_path / "local", executor=ex)
    with DaskExecutor("local") as ex:  # a real LocalCluster of 2 processes on 127.0.0.1
        assert ex.workers == 2 and ex.workers_write  # same machine: the workers write, receipts come back
        # the quiet timers reach the worker processes (spawned: they read the config they are given)
        seen = ex.client.run(_dask_config, sorted(LOCAL_CLUSTER_CONFIG))
        assert len(seen) == 2 and all(v == [LOCAL_CLUSTER_CONFIG[k] for k in sorted(LOCAL_CLUSTER_CONFIG)]
                                      for v in seen.values()), seen
        r = run_study(s, tmp_path / "dask", executor=ex)
        ex.workers_write = False  # as for a remote cluster: the rows come back, this process writes
        r2 = run_study(s, tmp_path / "dask-rows", executor=ex)
    assert r.chunks_run == r2.chunks_run == 6 and r.write_seconds > 0
    assert_tables_identical(read_results(tmp_path / "dask"), read_results(tmp_path / "local"))
    assert_tables_identical(read_results(tmp_path / "dask-rows"), read_results(tmp_path / "local"))


def test_workers_preload_by_depth():
    # A fresh process: an analytic sweep's preload must stay free of MuJoCo (its workers never simulate);
    # a validate sweep's must import what the first chunk would otherwise import inside its timing,
    # and nothing a chunk never uses (the identifier's recursions need no scipy.signal)
    code = textwrap.dedent(
        """\
        import sys
        from physzeros.studies.executors import _preload
        _preload()
        assert "mujoco" not in sys.modules and "scipy.signal" not in sys.modules, "analytic preload"
        _preload("validate")
        assert {"mujoco", "physzeros.studies.validation"} <= set(sys.modules), "validate preload"
        assert "scipy.signal" not in sys.modules, "validate preload loads scipy.signal"
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ})
    assert done.returncode == 0, done.stderr


KILL_STUDY = "chunk_size = 2000\n" + BASE + textwrap.dedent(
    """\
    [vary]
    count = 200000
    seed = 5
    m2 = { loguniform = [0.1, 10.0] }
    c1 = { uniform = [-1.0, 1.0] }
    c2 = { uniform = [-1.0, 1.0] }
    """
)


def _sweep_cmd(study: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "physzeros", "sweep", str(study), "-o", str(out), "--workers", "1"]


def test_resume_after_sigkill_is_bit_identical(tmp_path):
    study = tmp_path / "kill.toml"
    study.write_text(KILL_STUDY)
    s = load_study(study)
    assert s.chunk_size == 2000 and s.n_chunks == 100
    out = tmp_path / "out"
    proc = subprocess.Popen(_sweep_cmd(study, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while len(list(out.glob("chunk-*.parquet"))) < 3:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no chunk files after 60 s"
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(out.glob("chunk-*.parquet")))
    assert 3 <= done_before < 100, f"{done_before} chunks: the run was not killed mid-way"
    assert not json.loads((out / MANIFEST).read_text())["complete"]
    # the same command again resumes
    res = subprocess.run(_sweep_cmd(study, out), capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "chunks were done earlier" in res.stdout
    skipped = int(res.stdout.split("; ")[1].split()[0])
    assert skipped >= done_before - 1  # a chunk being renamed at the kill may or may not have landed
    assert not list(out.glob(".*tmp*"))
    # every configuration exactly once, bit-identical to an uninterrupted run
    with LocalExecutor(workers=1) as ex:
        run_study(s, tmp_path / "ref", executor=ex)
    got = read_results(out)
    assert np.array_equal(got["config"].to_numpy(), np.arange(200000))
    assert_tables_identical(got, read_results(tmp_path / "ref"))


def test_changed_study_is_refused(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(GRID)
    out = tmp_path / "out"
    assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    # a comment changes nothing: the same study, nothing to redo
    study.write_text("# tuned\n" + GRID)
    assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    assert "1 chunks were done earlier" in capsys.readouterr().out
    study.write_text(GRID.replace("k12 = 10.0", "k12 = 11.0"))
    assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds results of a different study" in err[0] and "use another -o or --overwrite" in err[0]
    with pytest.raises(StudyError, match="different study"):
        run_study(load_study(study), out, executor=LocalExecutor(workers=1))
    assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet", "--overwrite"]) == 0
    assert json.loads((out / MANIFEST).read_text())["study_hash"] == load_study(study).hash


def test_cli_plain_progress_and_json(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(GRID)
    assert main(["sweep", str(study), "-o", str(tmp_path / "o"), "--workers", "1", "--json"]) == 0
    cap = capsys.readouterr()
    summary = json.loads(cap.out)
    assert summary["n_configs"] == 27 and sum(summary["structures"].values()) == 27
    assert "physzeros sweep: s: 27/27 configurations (100.0 %)" in cap.err  # stderr is not a TTY here


# ------------------------------------------------------------------ depth "validate"
def test_validate_depth_agrees(tmp_path):
    # a timestep of 5 ms (omega_max dt ~ 0.1): the identifier inverts RK4's map exactly, so a
    # coarse step costs no accuracy and keeps the records short (docs/theory.md, section 6)
    base = BASE.replace("k12 = 10.0", "k12 = 100.0").replace("k23 = 10.0", "k23 = 100.0")
    text = 'depth = "validate"\n' + base + "timestep = 0.005\n" + textwrap.dedent(
        """\
        [vary]
        m2 = [0.5, 4.0]
        c2 = [-0.4, 0.3]
        """
    )
    s = study_of(text)
    assert s.depth == "validate" and s.n_configs == 4
    with LocalExecutor(workers=1) as ex:
        r = run_study(s, tmp_path / "v", executor=ex)
    assert r.mujoco_seconds > 0
    t = read_results(tmp_path / "v").to_pandas()
    assert t.agree.all(), t.reasons.tolist()
    assert (t.verdict == "agree").all() and (t.reasons == "").all()
    assert (t.identified_structure == t.structure.astype(str)).all()
    assert (t.error_omega < 1e-6).all() and (t.error_residue < 1e-5).all()
    # the analytic columns are those of the analytic depth
    a = study_of(text.replace('depth = "validate"', 'depth = "analytic"'))
    ref = evaluate_chunk(a, 0).table
    assert_tables_identical(read_results(tmp_path / "v").select(ref.column_names), ref)


def test_validate_depth_verdict_disagrees_only_where_the_record_contradicts(monkeypatch):
    # the truths' third frequency moved by 2 % behind the simulation: the record contradicts them
    # (disagree, with the analytic model's miss in the reasons), while a configuration that is not
    # simulated stays unresolved (not agree is not a disagreement)
    import physzeros.studies.validation as sv
    from physzeros.algebra.modal import ModalModel
    from physzeros.algebra.paper import paper_view

    plain = sv._chain_truths

    def moved(omegas, residues, n, *, batch=True):
        out = []
        for m, _ in plain(omegas, residues, n, batch=batch):
            wrong = ModalModel(m.omegas * np.array([1.0, 1.0, 1.02]), m.residues)
            out.append((wrong, paper_view(wrong)))  # its own paper view: the analysis consistent in itself
        return out

    base = BASE.replace("k12 = 10.0", "k12 = 100.0").replace("k23 = 10.0", "k23 = 100.0")
    text = 'depth = "validate"\n' + base + "timestep = 0.005\n[vary]\nm2 = [0.5, 4.0]\n"
    monkeypatch.setattr(sv, "_chain_truths", moved)
    t = evaluate_chunk(study_of(text), 0).table.to_pandas()
    assert (~t.agree).all() and (t.verdict == "disagree").all(), t.reasons.tolist()
    assert all("the simulation contradicts the analysis" in r for r in t.reasons), t.reasons.tolist()
    # a timestep beyond RK4's limit: nothing is simulated, nothing is called wrong
    monkeypatch.setattr(sv, "_chain_truths", plain)
    t = evaluate_chunk(study_of(text.replace("timestep = 0.005", "timestep = 0.5")), 0).table.to_pandas()
    assert (~t.agree).all() and (t.verdict == "unresolved").all() and (t.n_steps == 0).all()
    assert all("not simulated" in r for r in t.reasons), t.reasons.tolist()


def test_validate_depth_mjcf_base(tmp_path):
    src = ROOT / "models" / "close_modes_cnmp_quartet.xml"
    s = study_of(f'depth = "validate"\n[base]\nmjcf = "{src}"\n[vary]\nmass2 = [7.0, 9.0]\nspring12 = [324.0]\n')
    t = evaluate_chunk(s, 0).table.to_pandas()
    assert t.agree.all(), t.reasons.tolist()
    assert "CMP-CNMP" in set(t.structure) and (t.identified_structure == t.structure.astype(str)).all()


@pytest.mark.parametrize("base", ("chain", "mjcf"))
def test_validate_depth_one_model_batch_is_its_twin(base, monkeypatch):
    # the configurations' masses and springs as per-simulation fields of one MuJoCo batch against a model
    # copy per configuration with its own mj_setConst: every column the same bits (lengths vary, so
    # several groups run)
    import functools

    from physzeros.studies import validation

    if base == "chain":
        text = 'depth = "validate"\n' + BASE.replace("k12 = 10.0", "k12 = 100.0").replace("k23 = 10.0", "k23 = 100.0")
        text += "timestep = 0.005\n[vary]\nm2 = [0.5, 1.5, 4.0]\nk12 = [60.0, 140.0]\n"
    else:
        src = ROOT / "models" / "close_modes_cnmp_quartet.xml"
        text = f'depth = "validate"\n[base]\nmjcf = "{src}"\n[vary]\nmass2 = [7.0, 9.0]\nspring12 = [300.0, 324.0]\n'
    s = study_of(text)
    fast = evaluate_chunk(s, 0).table
    monkeypatch.setattr(validation, "validate_columns", functools.partial(validation.validate_columns, one_model=False))
    slow = evaluate_chunk(s, 0).table
    assert fast.column("n_steps").to_numpy().min() < fast.column("n_steps").to_numpy().max()
    assert_tables_identical(fast, slow)


# ------------------------------------------------------------------ maps
CLOSE = BASE.replace("masses = [1.0, 1.0, 1.0]", "masses = [1.0, 50.0, 1.0]") + textwrap.dedent(
    """\
    [vary]
    m2 = { logspace = [2.0, 2000.0, 30] }
    c1 = { linspace = [-0.3, 0.3, 41] }
    """
)


def test_map_grid_is_deterministic_and_draws_boundaries(tmp_path):
    s = study_of(CLOSE)
    with LocalExecutor(workers=1) as ex:
        run_study(s, tmp_path / "o", executor=ex)
    t = read_results(tmp_path / "o")
    fig, info = plot_structure_map(t, x="c1", y="m2")
    save_figure(fig, tmp_path / "a.png")
    assert info["kind"] == "grid" and info["boundary_mode"] == "contour"
    assert "CMP-CNMP" in info["counts"] and "re-join" in info["boundaries"]
    save_figure(plot_structure_map(t, x="c1", y="m2")[0], tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    save_figure(plot_structure_map(t, x="c1", y="m2")[0], tmp_path / "a.svg")
    save_figure(plot_structure_map(t, x="c1", y="m2")[0], tmp_path / "b.svg")
    assert (tmp_path / "a.svg").read_bytes() == (tmp_path / "b.svg").read_bytes()


def test_map_in_the_paper_plane_draws_the_closed_forms(tmp_path):
    # symmetric chain: eta is fixed by the masses, the sensor weights move kappa and alpha_v
    s = study_of(BASE.replace("masses = [1.0, 1.0, 1.0]", "masses = [1.0, 20.0, 1.0]") + textwrap.dedent(
        """\
        [vary]
        c1 = { linspace = [-0.5, 0.5, 25] }
        c2 = { linspace = [-0.5, 0.5, 25] }
        """
    ))
    t = evaluate_chunk(s, 0).table
    fig, info = plot_structure_map(t, x="kappa", y="alpha_v", xlim=(-4.0, 0.0), ylim=(0.0, 30.0))
    save_figure(fig, tmp_path / "p.png")
    assert info["kind"] == "scatter" and info["boundary_mode"] == "closed-form"
    assert set(info["boundaries"]) == {"break-away", "re-join", "transition"}


def test_map_cli_and_errors(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(GRID.replace('c2 = { values = [0.0, 0.3, -2.0] }', 'c2 = { values = [0.0, 0.3, -2.0] }\nk13 = [0.0, 1.0]'))
    out = tmp_path / "o"
    assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    assert main(["map", str(out), "--x", "c1", "--y", "c2", "-o", str(tmp_path / "m.png")]) == 2
    assert "k13 also vary" in capsys.readouterr().err
    assert main(["map", str(out), "--x", "c1", "--y", "c2", "--where", "k13=1", "-o", str(tmp_path / "m.png")]) == 0
    assert (tmp_path / "m.png").stat().st_size > 1000
    assert main(["map", str(out), "--x", "c1", "--y", "nope", "-o", str(tmp_path / "m.png")]) == 2
    assert "no column 'nope'" in capsys.readouterr().err
    assert main(["map", str(out), "--x", "c1", "--y", "c2", "--where", "k13=1", "-o", str(tmp_path / "m.gif")]) == 2
