"""physzeros.algebra.placement and ``physzeros placement``: the scan against docs/theory.md, sections 3-4,
the margin against a brute-force twin, the ranking, the JSON and the error paths."""

from __future__ import annotations

import ast
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import physzeros.algebra.placement as placement_module
from physzeros.algebra.chain import ChainSpec, chain_matrices, design_chain
from physzeros.physics.build import to_xml
from physzeros.cli import main
from physzeros.errors import InputError
from physzeros.physics.mjcf import load_model_string
from physzeros.algebra.paper import STRUCTURES, classify_by_roots, classify_closed_form
from physzeros.algebra.placement import (
    DEFAULT_LAMBDAS,
    FRAGILE_MARGIN,
    lambda_grid,
    rank_placements,
    scan_placements,
)
from physzeros.studies.placement import placement_study

#: Serial chains m1 -k12- m2 -k23- m3 (no cross spring): (masses, k12, k23).
CHAINS = {
    "uniform": ((1.0, 1.0, 1.0), 100.0, 100.0),
    "heavy_middle": ((1.0, 5.0, 1.0), 40.0, 40.0),
    "light_middle": ((2.0, 0.1, 3.0), 10.0, 70.0),
    "graded": ((1.0, 2.0, 1.5), 100.0, 60.0),
    "stiff_soft": ((0.5, 1.0, 4.0), 1000.0, 1.0),
}
NMP_KINDS = ("RMP-RNMP", "CMP-CNMP")


def chain_mk(name: str) -> tuple[np.ndarray, np.ndarray]:
    masses, k12, k23 = CHAINS[name]
    M, K, _, _ = chain_matrices(ChainSpec(masses=masses, k12=k12, k23=k23, b=(1, 0, 0), c=(0, 0, 1)))
    return M, K


@pytest.fixture(scope="module")
def graded_scan():
    return scan_placements(*chain_mk("graded"))


def assert_structure_only(structure, allowed, what: str) -> None:
    bad = [k for k in structure if k not in allowed]
    assert not bad, f"{what}: structure {structure} has {bad}, only {allowed} allowed"


def is_degree_drop(p) -> bool:
    return p.paper is not None and len(p.paper.predicted) < 2


# ----------------------------------------------------------- docs/theory.md, section 4
@pytest.mark.parametrize("chain", sorted(CHAINS))
def test_serial_chain_point_force_point_sensor_only_mmp(chain):
    """docs/theory.md, section 4: every point-force/point-sensor pair of a serial chain has MMP zeros or none."""
    placements = [p for p in scan_placements(*chain_mk(chain), lambdas=()) if p.sensor_kind == "point"]
    assert len(placements) == 9  # all 3 x 3 pairs, collocated included
    for p in placements:
        assert_structure_only(p.structure, ("MMP",), f"{chain}: {p.label}")
        assert not p.nmp and p.n_nmp_zeros == 0, p.label
        if p.paper is not None:  # the closed form agrees with the roots of N(S)
            assert tuple(p.paper.predicted) == p.structure, (p.label, p.paper.predicted, p.structure)


@pytest.mark.parametrize("chain", sorted(CHAINS))
def test_collocated_pairs_interlace_the_poles(chain):
    """docs/theory.md, section 3: c = b gives residues >= 0 and only MMP zeros, interlacing the poles."""
    colloc = [p for p in scan_placements(*chain_mk(chain), lambdas=()) if p.collocated]
    assert [p.label for p in sorted(colloc, key=lambda p: p.label)] == [
        f"force at mass {i}, sensor at mass {i}" for i in (1, 2, 3)
    ]
    for p in colloc:
        m = p.modal.minimal()
        assert np.all(m.residues > 0), (p.label, m.residues)
        zeros = p.modal.zeros()
        assert all(z.type == "MMP" for z in zeros), (p.label, zeros)
        w = sorted(z.s.imag for z in zeros if z.s.imag > 0)
        poles = list(m.omegas)
        # interlacing: omega_1 < z_1 < omega_2 < z_2 < ... ; one zero pair fewer than poles
        assert len(w) == len(poles) - 1, (p.label, w, poles)
        assert all(poles[i] < w[i] < poles[i + 1] for i in range(len(w))), (p.label, w, poles)
        assert p.robust and "collocated" in p.advice


def test_sensor_beyond_the_end_gives_an_rmp_rnmp_pair():
    """A lever sensor beyond mass 3 (lambda = 1.2 between masses 2 and 3) with the force on mass 2."""
    M, K = chain_mk("graded")
    lam = 1.2
    (p,) = [
        p
        for p in scan_placements(M, K, lambdas=[lam])
        if p.label == "force at mass 2, sensor at lambda=1.2 between masses 2 and 3"
    ]
    np.testing.assert_array_equal(p.c, [0.0, 1.0 - lam, lam])
    assert p.structure == ("MMP", "RMP-RNMP") and p.nmp and p.n_nmp_zeros == 1
    v = p.paper
    # the closed form agrees: case (a), bottom, past the transition (a < 0)
    assert (v.case, v.panel) == ("a", "bottom")
    assert tuple(v.predicted) == p.structure
    assert STRUCTURES[int(classify_closed_form(v.kappa, v.eta, v.alpha_v))] == p.structure
    assert v.a < 0 and v.alpha_v < v.alpha_v_transition == pytest.approx(-1.0 / (1.0 + v.kappa), rel=1e-15)
    # the zeros are the roots of the closed-form N(S) = a S^2 + b S + c; rtol: two
    # eigen-decompositions of a 3x3 pencil agree to ~1e-13 relative
    S = np.sort(np.roots([v.a, v.b, v.c]).real)
    rnmp = [z.s for z in p.modal.zeros() if z.type == "RNMP"]
    mmp = sorted(z.s.imag for z in p.modal.zeros() if z.type == "MMP")
    assert S[0] < 0 < S[1]
    np.testing.assert_allclose([rnmp[0].real, mmp[-1]], [math.sqrt(S[1]), math.sqrt(-S[0])], rtol=1e-9)
    assert "RMP-RNMP pair: past the transition" in p.advice
    # the same placement written as MJCF and read back through MuJoCo
    masses, k12, k23 = CHAINS["graded"]
    xml = to_xml(ChainSpec(masses=masses, k12=k12, k23=k23, b=tuple(p.b), c=tuple(p.c)))
    study = placement_study(load_model_string(xml), keep_actuator=True, keep_sensor=True, lambdas=())
    (own,) = [q for q in study.placements if q.label == "actuator 'drive', sensor 'pickup'"]
    assert own.structure == ("MMP", "RMP-RNMP")
    # rtol: finite-difference K of exact springs is exact, M is copied: rounding only
    assert own.paper.alpha_v == pytest.approx(v.alpha_v, rel=1e-9)


def test_sensor_inside_the_span_stays_minimum_phase():
    """The same force, the sensor between masses 2 and 3 (0 < lambda < 1): no NMP zeros."""
    M, K = chain_mk("graded")
    inside = [
        p
        for p in scan_placements(M, K, lambdas=np.linspace(0.05, 0.95, 19))
        if p.actuator == "force at mass 2" and p.sensor.endswith("between masses 2 and 3")
    ]
    assert len(inside) == 19 and not any(p.nmp for p in inside)


# --------------------------------------------------------------------- margin
def _nmp_by_roots(kappa, eta, alpha_v):
    codes = classify_by_roots(kappa, eta, np.asarray(alpha_v, float))
    return np.array([any(k in NMP_KINDS for k in STRUCTURES[c]) for c in np.atleast_1d(codes)])


def brute_force_margin(view) -> float:
    """The slow twin of Placement.margin: the status changes along the panel found on a
    fine log grid of alpha_v by the roots of N(S), refined by bisection."""
    sign = np.sign(view.alpha_v)
    mags = np.geomspace(abs(view.alpha_v) * 1e-4, abs(view.alpha_v) * 1e4, 2001)
    status = _nmp_by_roots(view.kappa, view.eta, sign * mags)
    best = math.inf
    for i in np.flatnonzero(status[1:] != status[:-1]):
        lo, hi = mags[i], mags[i + 1]
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if _nmp_by_roots(view.kappa, view.eta, sign * mid)[0] == status[i]:
                lo = mid
            else:
                hi = mid
        v = sign * 0.5 * (lo + hi)
        best = min(best, abs(view.alpha_v - v) / abs(v))
    return best


#: A distributed drive (a lever actuator) kept with scanned sensors: gives CNMP
#: quartets and case (c)/(d) top placements past re-join, where the nearest
#: special value (re-join) is not where the status changes.
LEVER_DRIVE = (1.0, -0.5, 0.2)


@pytest.mark.parametrize("chain, b", [("graded", None), ("light_middle", LEVER_DRIVE), ("stiff_soft", LEVER_DRIVE)])
def test_margin_agrees_with_brute_force_twin(chain, b):
    checked = not_nearest = 0
    for p in scan_placements(*chain_mk(chain), b=b):
        if p.paper is None or is_degree_drop(p) or p.collocated:
            continue
        want = brute_force_margin(p.paper)
        # rtol: bisection to ~1e-17 of the boundary; classify_by_roots and the
        # closed-form special values agree to rounding away from a boundary
        assert p.margin == pytest.approx(want, rel=1e-7), (p.label, p.margin, want)
        checked += 1
        not_nearest += p.margin_to != p.paper.nearest and p.margin > 1.0001 * p.paper.margin
    assert checked > 20
    if b is not None:  # the twin has teeth: some nearest special values are no boundary
        assert not_nearest > 0


def test_robust_means_no_status_change_in_the_panel(graded_scan):
    for p in graded_scan:
        if p.robust and p.paper is not None:
            assert (p.paper.case, p.paper.panel) in (("a", "top"), ("d", "bottom")) or is_degree_drop(p), p.label
        if p.paper is not None and (p.paper.case, p.paper.panel) in (("a", "top"), ("d", "bottom")):
            assert p.robust and not p.nmp, p.label


# -------------------------------------------------------------------- advice
def test_advice_for_non_alternating_residues_says_so(graded_scan):
    non_alt = [p for p in graded_scan if p.paper is not None and not p.paper.alternating_signs and not p.collocated]
    assert len(non_alt) > 30
    for p in non_alt:
        assert "residues do not alternate" in p.advice, (p.label, p.advice)
        assert "CMP-CNMP" not in p.structure  # docs/theory.md, section 3: sufficient for no CNMP zeros
    for p in graded_scan:
        if p.paper is not None and p.paper.alternating_signs:
            assert "do not alternate" not in p.advice, (p.label, p.advice)


def test_advice_fragile_and_margin(graded_scan):
    finite = [p for p in graded_scan if not p.nmp and p.margin is not None and not p.robust and not is_degree_drop(p)]
    assert any(p.margin < FRAGILE_MARGIN for p in finite) and any(p.margin >= FRAGILE_MARGIN for p in finite)
    for p in finite:
        assert ("fragile" in p.advice) == (p.margin < FRAGILE_MARGIN), (p.label, p.margin, p.advice)
        assert p.margin_to in p.advice


def test_advice_for_a_cnmp_quartet(tmp_path):
    # case (b), top: kappa = -0.1, eta = 0.5, alpha_v = 3 between break-away 1.126 and re-join 22.21
    spec = design_chain(eta=0.5, omega_v=10.0, residues=(1.0, -0.3, 3.0))
    study = placement_study(load_model_string(to_xml(spec)), keep_actuator=True, keep_sensor=True)
    (own,) = [p for p in study.placements if p.label == "actuator 'drive', sensor 'pickup'"]
    assert own.structure == ("CMP-CNMP",) and own.n_nmp_zeros == 2
    v = own.paper
    assert (v.case, v.panel) == ("b", "top") and v.alternating_signs
    assert own.advice.startswith("CNMP quartet: alpha_v = 3 lies between break-away 1.126 and re-join 22.21")
    # in case (b) the quartet returns to the imaginary axis past re-join: the nearer way out
    assert own.margin_to == "re-join"
    assert own.margin == pytest.approx(abs(3.0 - v.alpha_v_rejoin) / v.alpha_v_rejoin, rel=1e-9)
    assert study.placements[-1].nmp  # NMP ranks last


# ------------------------------------------------------------------- ranking
def _mp_key(p):
    return math.inf if p.margin is None else -p.margin


def test_ranking_minimum_phase_first_then_margin(graded_scan):
    assert [p.rank for p in graded_scan] == list(range(1, len(graded_scan) + 1))
    # placements double precision cannot type (a double root at a break-away, lambda = 0.6 here)
    # rank after all the others, with their reason
    decided = [p.undecided is None for p in graded_scan]
    n_dec = sum(decided)
    assert all(decided[:n_dec]) and not any(decided[n_dec:])
    assert all(p.structure == ("UNDECIDED",) and "cannot decide" in p.advice for p in graded_scan[n_dec:])
    graded_scan = graded_scan[:n_dec]
    nmp = [p.nmp for p in graded_scan]
    first_nmp = nmp.index(True)
    assert not any(nmp[:first_nmp]) and all(nmp[first_nmp:])
    mp = graded_scan[:first_nmp]
    # margins non-increasing (compared at 9 digits), margin None last
    keys = [_mp_key(p) for p in mp]
    assert all(round(a, 6) <= round(b, 6) or a == b for a, b in zip(keys, keys[1:])), keys
    assert graded_scan[0].robust
    assert [p.n_nmp_zeros for p in graded_scan[first_nmp:]] == sorted(p.n_nmp_zeros for p in graded_scan[first_nmp:])


def test_ranking_is_deterministic(graded_scan):
    again = scan_placements(*chain_mk("graded"))
    assert [p.label for p in again] == [p.label for p in graded_scan]
    rng = np.random.default_rng(7)
    shuffled = [graded_scan[i] for i in rng.permutation(len(graded_scan))]
    assert [p.label for p in rank_placements(shuffled)] == [p.label for p in graded_scan]
    assert len({p.label for p in graded_scan}) == len(graded_scan)  # labels are unique: ties end there


def test_mirror_chain_ties_fall_back_to_collocation_then_label():
    """A symmetric chain's mirror-image placements have equal margins up to rounding: a tie puts
    the collocated placement first, then orders by label."""
    ranked = scan_placements(*chain_mk("uniform"))
    for a, b in zip(ranked, ranked[1:]):
        if a.nmp == b.nmp and a.margin is not None and b.margin is not None and f"{a.margin:.9g}" == f"{b.margin:.9g}":
            if is_degree_drop(a) == is_degree_drop(b) and (a.nmp is False or a.n_nmp_zeros == b.n_nmp_zeros):
                assert (not a.collocated, a.label) < (not b.collocated, b.label), (a.label, b.label)


# ------------------------------------------------------------------- the scan
def test_scan_counts_and_labels(graded_scan):
    n, n_lam = 3, len([x for x in DEFAULT_LAMBDAS if x not in (0.0, 1.0)])
    assert n_lam == 19
    assert len(graded_scan) == n * (n + 3 + (n - 1) * n_lam)
    labels = {p.label for p in graded_scan}
    assert "force at mass 1, sensor at mass 3" in labels
    assert "force at mass 1, sensor at lambda=0.3 between masses 2 and 3" in labels
    assert "force at mass 3, relative sensor mass 2 - mass 1" in labels
    assert "force at mass 1, sensor at lambda=1 between masses 2 and 3" not in labels  # = the point sensor


def test_keep_actuator_and_keep_sensor():
    masses, k12, k23 = CHAINS["graded"]
    xml = to_xml(ChainSpec(masses=masses, k12=k12, k23=k23, b=(0.5, 0.5, 0), c=(0, 0, 1)))
    model = load_model_string(xml)
    kept_b = placement_study(model, keep_actuator=True, lambdas=[0.5])
    assert {p.actuator_kind for p in kept_b.placements} == {"model"}
    assert all(np.array_equal(p.b, kept_b.linearization.b) for p in kept_b.placements)
    assert len(kept_b.placements) == 3 + 3 + 2
    kept_c = placement_study(model, keep_sensor=True)
    assert sorted(p.label for p in kept_c.placements) == [f"force at mass {i}, sensor 'pickup'" for i in (1, 2, 3)]
    both = placement_study(model, keep_actuator=True, keep_sensor=True, lambdas=[0.5])
    assert len(both.placements) == 8 + 3 + 1


def test_placements_are_frozen_and_read_only(graded_scan):
    p = graded_scan[0]
    with pytest.raises(ValueError):
        p.b[0] = 2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.rank = 5


def test_scan_is_pure_numpy():
    """scan_placements must not need MuJoCo: no module-level import of it or of linearize."""
    tree = ast.parse(Path(placement_module.__file__).read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    names = [a.name for n in top for a in n.names] + [n.module or "" for n in top if isinstance(n, ast.ImportFrom)]
    assert not [x for x in names if "mujoco" in x or "linearize" in x or "simulate" in x], names


# -------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "args, match",
    [
        ((1.0, 0.0, 5), "empty"),
        ((0.0, math.inf, 5), "finite"),
        ((math.nan, 1.0, 5), "finite"),
        ((0.0, 1.0, 0), ">= 1"),
        ((0.0, 1.0, 2.5), "integer"),
    ],
)
def test_lambda_grid_errors(args, match):
    with pytest.raises(InputError, match=match):
        lambda_grid(*args)


def test_lambda_grid_values():
    np.testing.assert_array_equal(lambda_grid(-0.5, 1.5, 21)[[5, 15]], [0.0, 1.0])  # exact, so they are skipped
    np.testing.assert_array_equal(lambda_grid(2.0, 2.0, 4), [2.0])
    assert not lambda_grid(0, 1, 3).flags.writeable


def test_scan_errors():
    M, K = chain_mk("graded")
    with pytest.raises(InputError, match="square"):
        scan_placements(M[:2], K)
    with pytest.raises(InputError, match="shape"):
        scan_placements(M, K, b=[1.0, 0.0])
    with pytest.raises(InputError, match="not all zero"):
        scan_placements(M, K, c=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="finite"):
        scan_placements(M, K, lambdas=[0.5, math.nan])


# ----------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def chain_file(tmp_path_factory):
    masses, k12, k23 = CHAINS["graded"]
    path = tmp_path_factory.mktemp("placement") / "graded.xml"
    path.write_text(to_xml(ChainSpec(masses=masses, k12=k12, k23=k23, b=(1, 0, 0), c=(0, 0, 1))))
    return path


def test_cli_json_has_the_fields(chain_file, capsys):
    assert main(["placement", str(chain_file), "--json", "--top", "200"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert isinstance(data, list) and len(data) == 132
    fields = {
        "rank", "label", "actuator", "sensor", "actuator_kind", "sensor_kind", "lambda", "b", "c", "collocated",
        "modes", "zeros", "structure", "cancelled_omegas", "nmp", "n_nmp_zeros", "paper", "paper_reason",
        "margin", "margin_to", "margin_alpha_v", "robust", "advice",
    }  # fmt: skip
    for d in data:
        assert fields <= set(d), fields - set(d)
        assert len(d["b"]) == len(d["c"]) == 3
    with_paper = [d for d in data if d["paper"] is not None]
    for key in ("case", "panel", "kappa", "eta", "alpha_v", "alternating_signs", "margin", "nearest"):
        assert key in with_paper[0]["paper"]
    robust = [d for d in data if d["robust"]]
    assert robust and all(d["margin"] is None for d in robust)  # infinity is null in strict JSON
    assert [d["rank"] for d in data] == list(range(1, 133))


def test_cli_table(chain_file, capsys):
    assert main(["placement", str(chain_file), "--top", "5", "--lambda-steps", "5"]) == 0
    out = capsys.readouterr().out
    assert "the best 5 of" in out and "rank" in out and "margin" in out
    # the table shows each row's advice on the line below it (no "advice" column since main's report)
    assert len([line for line in out.splitlines() if line.strip()[:1].isdigit()]) == 5


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--lambda-min", "2", "--lambda-max", "1"], "empty"),
        (["--lambda-steps", "0"], "lambda-steps"),
        (["--lambda-min", "nan"], "finite"),
        (["--lambda-max", "inf"], "finite"),
        (["--top", "0"], "--top"),
        (["--actuator", "nope"], "no actuator named 'nope'"),
    ],
)
def test_cli_errors_exit_2(chain_file, capsys, extra, match):
    assert main(["placement", str(chain_file), *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("kind", ["missing", "folder", "not_xml"])
def test_cli_bad_model_exit_2(tmp_path, capsys, kind):
    path = {"missing": tmp_path / "none.xml", "folder": tmp_path, "not_xml": tmp_path / "bad.xml"}[kind]
    if kind == "not_xml":
        path.write_text("not a model")
    assert main(["placement", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("physzeros placement: error:") and len(err.strip().splitlines()) == 1, err


# ------------------------------------------------------------- chains of any length
def _serial_chain(n, seed):
    rng = np.random.default_rng(seed)
    m = rng.uniform(0.5, 3.0, n)
    k = rng.uniform(10.0, 200.0, n - 1)
    K = np.zeros((n, n))
    for i, ki in enumerate(k):
        K[i : i + 2, i : i + 2] += ki * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return np.diag(m), K


@pytest.mark.parametrize("n", range(2, 11))
def test_scan_on_n_mass_chains(n):
    M, K = _serial_chain(n, n)
    lambdas = (-0.5, 0.5, 1.5) if n <= 4 else ()  # levers cost n - 1 sensors each: a few on short chains
    ps = scan_placements(M, K, lambdas=lambdas)
    n_levers = (n - 1) * len(lambdas)
    assert len(ps) == n * (n + n * (n - 1) // 2 + n_levers)
    assert [p.rank for p in ps] == list(range(1, len(ps) + 1))
    from physzeros.algebra.modal import ModalModel

    for p in ps:
        if p.collocated:
            # docs/theory.md section 3: collocated -> only MMP zeros, interlacing the poles, robust
            assert not p.nmp and p.robust and set(p.structure) <= {"MMP"}
            poles = p.modal.minimal().omegas
            w = np.sort([z.s.imag for z in p.modal.zeros() if z.s.imag > 0])
            assert np.all(poles[:-1] < w) and np.all(w < poles[1:])
        if p.actuator_kind == "point" and p.sensor_kind == "point":
            assert not p.nmp  # a point force and a point sensor on a serial chain: MMP zeros or none
    # each placement's model is ModalModel.from_matrices of its b and c, bit for bit (solved once here)
    for p in ps[:: max(1, len(ps) // 15)]:
        twin = ModalModel.from_matrices(M, K, p.b, p.c)
        np.testing.assert_array_equal(p.modal.omegas, twin.omegas)
        np.testing.assert_array_equal(p.modal.residues, twin.residues)
    if n == 3:
        assert any(p.paper is not None for p in ps)  # the paper's view where it applies


def test_long_collocated_chain_ranks_with_the_minimum_phase_ones():
    # issue 13: 23 equal masses, force at mass 1: the collocated sensor had a CNMP quartet from
    # rounding and was ranked among the NMP placements against its own advice
    n = 23
    M = np.eye(n)
    K = np.zeros((n, n))
    for i in range(n - 1):
        K[i : i + 2, i : i + 2] += np.array([[1.0, -1.0], [-1.0, 1.0]])
    ps = scan_placements(M, K, lambdas=(), b=np.eye(n)[0])
    (col,) = [p for p in ps if p.collocated]
    assert not col.nmp and col.structure == ("MMP",) * (n - 1) and col.robust
    first_nmp = min((p.rank for p in ps if p.nmp), default=len(ps) + 1)
    assert col.rank < first_nmp


def test_cli_placement_on_a_generated_six_mass_chain(tmp_path, capsys):
    path = tmp_path / "six.xml"
    assert main(["generate", "--masses", "1,2,1,2,1,2", "--springs", "10,20,30,20,10", "--cross", "1-6:5",
                 "-o", str(path)]) == 0
    capsys.readouterr()
    assert main(["placement", str(path), "--lambda-steps", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    placements = data["placements"] if isinstance(data, dict) else data
    n = 6
    # lambda-steps 1 gives lambda = -0.5 only: one lever per adjacent pair
    assert len(placements) == n * (n + n * (n - 1) // 2 + (n - 1))
    col = [p for p in placements if p["collocated"]]
    assert len(col) == n and all(set(p["structure"]) <= {"MMP"} and not p["nmp"] for p in col)


def test_a_free_ten_mass_chain_scans_with_origin_pairs():
    # relative sensors across springs a force does not load give N(S) = 0 at S = 0: the
    # advice must name that pair instead of failing (a KeyError 'ORIGIN' before)
    n = 10
    M = np.eye(n)
    K = np.zeros((n, n))
    for i in range(n - 1):
        K[i : i + 2, i : i + 2] += np.array([[1.0, -1.0], [-1.0, 1.0]])
    ranked = scan_placements(M, K, lambdas=[0.5])
    origin = [p for p in ranked if "ORIGIN" in p.structure]
    assert origin, "expected placements with a zero pair at the origin"
    assert all("ORIGIN pair" in p.advice or "ORIGIN" in p.advice for p in origin), origin[0].advice
