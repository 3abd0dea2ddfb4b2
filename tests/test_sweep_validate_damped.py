"""Damped sweeps at depth "validate": rows agree with the analytic depth (zeros, NMP counts, types),
chunks resume bit for bit, and correct damped models never get "disagree"."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pyarrow.parquet as pq
from scipy.optimize import linear_sum_assignment

from physzeros.algebra.chain import ChainSpec
from physzeros.algebra.chain_modes import chain_modes
from physzeros.physics.build import to_spec
from physzeros.studies.analytic import chain_rayleigh_zeros, evaluate_chunk
from physzeros.studies.executors import LocalExecutor
from physzeros.studies.schema import parse_study, resolve_study
from physzeros.studies.store import read_results, verify_folder
from physzeros.studies.sweep import estimate, run_study
from physzeros.studies.validation_damped import VERDICTS

CHAIN = """
depth = "{depth}"
chunk_size = 3
[base]
masses = [1.0, 2.0, 1.0]
k12 = 100.0
k23 = 100.0
b = [1.0, 0.0, 0.0]
c = [0.0, 0.0, 1.0]
[vary]
zeta = {{ values = [0.0, 0.02, 0.2] }}
c1 = {{ values = [-0.5, 0.8] }}
"""


def _study(text, base_dir="."):
    return resolve_study(parse_study(text), base_dir=Path(base_dir))


def _zeros(row: dict, i: int, prefix: str, count: int) -> np.ndarray:
    return np.array([complex(row[f"{prefix}_re_{j + 1}"][i], row[f"{prefix}_im_{j + 1}"][i]) for j in range(count)])


def test_damped_validate_rows_agree_with_the_analytic_depth_and_resume(tmp_path):
    st = _study(CHAIN.format(depth="validate"))
    ref = _study(CHAIN.format(depth="analytic"))
    assert st.damped and st.n_chunks == 2
    assert estimate(st).seconds > estimate(ref).seconds  # the damped pipeline's own rate
    out = tmp_path / "out"
    with LocalExecutor(workers=1) as ex:
        r = run_study(st, out, executor=ex)
    assert (r.chunks_run, r.chunks_skipped) == (2, 0)
    t = read_results(out).to_pydict()
    a = evaluate_chunk(ref, 0).table.to_pydict()
    a1 = evaluate_chunk(ref, 1).table.to_pydict()
    a = {k: a[k] + a1[k] for k in a}
    assert t["verdict"] == ["agree"] * 6, t["reasons"]
    masses = np.array([1.0, 2.0, 1.0])
    for i in range(6):
        # the analytic depth's own zeros: the Rayleigh closed form of the row's chain
        c = np.array([[t["c1"][i], 0.0, 1.0]])
        om, al = chain_modes(masses[None], np.array([100.0]), np.array([100.0]), np.array([0.0]),
                             np.array([[1.0, 0.0, 0.0]]), c)
        want = chain_rayleigh_zeros(om, al, np.array([0.0]), np.array([a["damping_b"][i]]))[0]
        want = want[np.isfinite(want)]
        got = _zeros(t, i, "identified_zero", t["identified_zeros"][i])
        assert got.size == want.size, (i, got, want)
        cost = np.abs(got[:, None] - want[None, :])
        ii, jj = linear_sum_assignment(cost)
        # RK4 records are inverted exactly: identified zeros sit ~1e-12 from the closed form; the
        # verdict's own bar is 1e-8 relative
        assert float(cost[ii, jj].max()) <= 1e-8 * float(np.abs(want).max()), (i, got, want)
        # types: the identified NMP count is the analytic depth's, and so is everything else in the row
        assert t["identified_nmp_count"][i] == a["nmp_count"][i] == t["nmp_count"][i]
        assert t["structure_agrees"][i] and t["agree"][i] and t["error_zeros"][i] <= 1e-8
        for k in ("omega_1", "omega_3", "alpha_2", "kappa", "structure", "zeta_1", "min_abs_re", "min_abs_re_side"):
            assert t[k][i] == a[k][i] or (t[k][i] != t[k][i] and a[k][i] != a[k][i]), k
    # a poles' column: the flexible poles identified (2 pairs, the rigid pair is alpha_R)
    assert set(t["identified_poles"]) == {4}
    # resume: a lost chunk is recomputed to the same bytes, the other is skipped (its checksum holds)
    one = out / "chunk-000001.parquet"
    before = one.read_bytes()
    one.unlink()
    with LocalExecutor(workers=1) as ex:
        r2 = run_study(st, out, executor=ex)
    assert (r2.chunks_run, r2.chunks_skipped) == (1, 1)
    assert one.read_bytes() == before and verify_folder(out).healthy
    assert pq.read_schema(one).field("verdict").type.value_type == "string"
    assert set(VERDICTS) == {"agree", "disagree", "unresolved"}


def _single_damper_mjcf(path: Path, rng: np.random.Generator) -> Path:
    spec = ChainSpec(masses=tuple(rng.uniform(0.5, 3.0, 3)), b=(1.0, 0.0, 0.0), c=(0.0, 0.0, 1.0),
                     k12=float(rng.uniform(20, 300)), k23=float(rng.uniform(20, 300)), k13=0.0)
    s = to_spec(spec)
    path.write_text(s.to_xml())
    return path


def test_fresh_random_damped_models_are_never_called_wrong(tmp_path):
    # a fresh random set (not the models the thresholds were set on): Rayleigh chains with random
    # masses, springs, weights and both coefficients, and one damper across a random spring
    rayleigh = _study("""
depth = "validate"
[base]
masses = [1.0, 1.0, 1.0]
k12 = 100.0
k23 = 100.0
b = [1.0, 0.0, 0.0]
c = [0.0, 0.0, 1.0]
[vary]
count = 4
seed = 20261215
m2 = { loguniform = [0.3, 3.0] }
k23 = { loguniform = [30.0, 300.0] }
c1 = { uniform = [-1.0, 1.0] }
rayleigh_a = { uniform = [0.0, 0.5] }
rayleigh_b = { loguniform = [1e-4, 3e-3] }
""")
    xml = _single_damper_mjcf(tmp_path / "chain.xml", np.random.default_rng(20261215))
    damper = _study(f"""
depth = "validate"
[base]
mjcf = "{xml}"
[vary]
count = 3
seed = 11
"spring12.damping" = {{ loguniform = [0.01, 3.0] }}
""")
    assert rayleigh.damped and damper.damped
    rows = []
    for st, kind in ((rayleigh, "rayleigh"), (damper, "non-proportional")):
        t = evaluate_chunk(st, 0).table.to_pydict()
        assert set(t["damping"]) == {kind}
        rows += list(zip(t["verdict"], t["reasons"]))
    verdicts = [v for v, _ in rows]
    # a correct model is never "disagree"; "unresolved" only with its reason; and the set is decided
    assert "disagree" not in verdicts, rows
    assert all(r for v, r in rows if v == "unresolved"), rows
    assert verdicts.count("agree") >= len(rows) - 1, rows
