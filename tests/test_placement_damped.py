"""Placement under damping: the damped zeros of every placement (the Rayleigh closed form against the
pencil, both against G(z) = 0), the flag for placements that damping turns NMP, the ranking, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from physzeros.algebra.damped_placement import ORIGIN_RTOL, rank_damped
from physzeros.algebra.damping import transfer_zeros
from physzeros.errors import InputError
from physzeros.cli import main

MODELS = Path(__file__).resolve().parents[1] / "models"


def _study(name, **kw):
    from physzeros.physics.mjcf import load_model
    from physzeros.studies.placement import placement_study

    return placement_study(load_model(MODELS / name), keep_actuator=True, keep_sensor=True,
                           lambdas=(-0.5, 0.5, 1.5), name=name, **kw)


def _G(M, C, K, b, c, s):
    return c @ np.linalg.solve(M * s * s + C * s + K, b.astype(complex))


def test_rayleigh_model_closed_form_equals_the_pencil_and_never_turns_nmp():
    st = _study("damped_stiffness_proportional_real_pair.xml")
    lin = st.linearization
    assert st.damped is not None and st.damped[0].damping.kind == "rayleigh"
    assert len(st.damped) == len(st.placements)
    for d in st.damped:
        zp = transfer_zeros(lin.M, lin.C, lin.K, d.placement.b, d.placement.c)
        assert zp.size == d.zeros.size, d.placement.label
        if zp.size:
            cost = np.abs(zp[:, None] - d.zeros[None, :])
            i, j = linear_sum_assignment(cost)
            top = np.abs(zp).max()
            # two independent computations (closed form, QZ); 1e-10 of the largest zero is the issue's
            # bar for simple zeros; QZ splits an m-fold zero (the n - deg N - 1 zeros at -1/b) by about
            # eps^(1/m) of the pencil's norm, so a double one gets 100 sqrt(eps) ~ 1.5e-6
            mult = (np.abs(d.zeros[:, None] - d.zeros[None, :]) <= 1e-12 * top).sum(axis=1)
            tol = np.maximum(1e-10, 100 * np.finfo(float).eps ** (1.0 / mult)) * top
            assert np.all(cost[i, j] <= tol[j]), d.placement.label
        # an undamped minimum-phase placement has only MMP pairs (S* < 0): under C = aM + bK with
        # a, b >= 0 each pair's sum b S* - a < 0 and product -S* > 0: both zeros move left
        assert not d.turned_nmp, d.placement.label


def test_single_damper_flags_the_models_own_pair_and_its_zeros_are_zeros_of_G():
    st = _study("damped_mmp_turned_nmp.xml")
    lin = st.linearization
    assert st.damped is not None and st.damped[0].damping.kind == "non-proportional"
    own = next(d for d in st.damped if d.placement.actuator_kind == "model" and d.placement.sensor_kind == "model")
    assert not own.placement.nmp and own.placement.structure == ("MMP", "MMP")
    assert own.turned_nmp and own.n_nmp_zeros == 2
    assert [z.undamped_type for z in own.turned_from] == ["MMP", "MMP"]
    scale = float(max(own.placement.modal.omegas))
    for d in st.damped:
        b, c = d.placement.b, d.placement.c
        for z in d.zeros:
            if abs(z) <= ORIGIN_RTOL * scale:
                continue
            # the transfer function vanishes at a zero: |G(z)| against |G| a relative 1e-3 away is
            # ~ the zero's relative error / 1e-3 (~1e-9 for a simple zero to 1e-12); 1e-5 leaves room
            near = abs(_G(lin.M, lin.C, lin.K, b, c, z * (1 + 1e-3)))
            assert abs(_G(lin.M, lin.C, lin.K, b, c, z)) <= 1e-5 * near, (d.placement.label, z)
    # the flag is exactly "undamped minimum phase, damped NMP"
    assert all(d.turned_nmp == (not d.placement.nmp and d.nmp) for d in st.damped)
    assert any(d.turned_nmp for d in st.damped)


def test_ranking_puts_damped_minimum_phase_first_and_lightly_nmp_next():
    st = _study("damped_mmp_turned_nmp.xml")
    ds = st.damped
    assert [d.rank for d in ds] == list(range(1, len(ds) + 1))
    flags = [d.nmp for d in ds]
    assert flags == sorted(flags)  # all minimum phase first
    mp = [d for d in ds if not d.nmp]
    key = [(d.turned_mp, d.placement.rank) for d in mp]
    assert key == sorted(key)
    nmp = [(d.n_nmp_zeros, d.max_nmp_re) for d in ds if d.nmp]
    assert nmp == sorted(nmp)


def test_undamped_model_has_no_damped_ranking_and_bad_damping_is_refused():
    st = _study("case_a_top_two_mmp.xml")
    assert st.damped is None
    lin = st.linearization
    n = lin.M.shape[0]
    with pytest.raises(InputError, match="positive semi-definite"):
        rank_damped(lin.M, -np.eye(n), lin.K, st.placements)
    with pytest.raises(InputError, match="must be a finite"):
        rank_damped(lin.M, np.eye(n + 1), lin.K, st.placements)


def _cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_cli_placement_on_a_damped_model(capsys):
    path = str(MODELS / "damped_mmp_turned_nmp.xml")
    code, out, err = _cli(capsys, "placement", path, "--keep-actuator", "--keep-sensor", "--lambda-steps", "3", "--json")
    assert code == 0, err
    rows = json.loads(out)
    assert [row["damped"]["rank"] for row in rows] == list(range(1, len(rows) + 1))
    own = next(row for row in rows if row["label"] == "actuator 'drive', sensor 'pickup'")
    assert own["damped"]["turned_nmp"] and own["nmp"] is False and own["damped"]["n_nmp_zeros"] == 2
    code, out, _ = _cli(capsys, "placement", path, "--keep-actuator", "--keep-sensor", "--lambda-steps", "3")
    assert code == 0 and "FLAG: MP->NMP" in out and "non-proportional" in out
    code, out, _ = _cli(capsys, "placement", str(MODELS / "case_a_top_two_mmp.xml"), "--top", "2", "--json")
    assert code == 0 and all("damped" not in row for row in json.loads(out))


def test_an_undecided_placement_is_never_flagged_turned_nmp():
    # The graded chain's lever at lambda = 0.6 has an exact double root at S = -100: double
    # precision cannot type it, so the scan calls it undecided. One damper from mass 1 to mass 3
    # splits that double pair into a CMP and a CNMP pair (a double root moves as the square root
    # of the perturbation, one pair to each side), which the damped pencil decides. "Turned NMP"
    # would claim the undamped types say minimum phase; undecided types say nothing, so no flag.
    from physzeros.algebra.chain import ChainSpec, chain_matrices
    from physzeros.algebra.damped_placement import evaluate_damped
    from physzeros.algebra.placement import scan_placements

    M, K, _, _ = chain_matrices(ChainSpec(masses=(1.0, 2.0, 1.5), k12=100.0, k23=60.0, b=(1, 0, 0), c=(0, 0, 1)))
    undecided = [p for p in scan_placements(M, K) if p.undecided is not None]
    assert undecided, "the graded chain's double root is no longer undecided: pick another example"
    C = 0.1 * np.array([[1.0, 0.0, -1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 1.0]])  # N s/m
    for p in undecided:
        d = evaluate_damped(M, C, K, p)
        assert d.n_nmp_zeros == 2 and not d.turned_nmp, (p.label, d.types)
