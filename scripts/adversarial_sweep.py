"""Adversarial pass over sweep rows at extreme ratios (issue 13, items 5-6): the sweep's structure
column against the exact zeros and against ``analyze``'s answer for the same configuration.

Three-mass chains (masses and springs k12, k23 and, half the time, a cross spring k13 spanning up
to 1e12 of each other: log-uniform in [1e-6, 1e6], or O(1) with one parameter at 1e-12 or 1e12;
actuator a point or dense weights, sensor collocated, a point or dense) go through the sweep's own
chunk code: a chain study with ``combine = "zip"`` whose values are the draws, its one chunk
computed by :func:`physzeros.studies.analytic.evaluate_chunk`. Two- and four-mass chains, which a
chain base cannot hold, go through what an MJCF base's chunk does: each configuration's
``ModalModel.from_matrices`` handed to :func:`physzeros.studies.analytic.paper_columns`.

The reference is exact: the minimal numerator ``p / gcd(p, det(K + S M))`` of
``p(S) = c adj(K + S M) b`` in rationals (tests/_exact_reference.py's adjugate, sympy's gcd and
exact real-root isolation), so each structure (ORIGIN, MMP, RMP-RNMP, CMP-CNMP per root) is
decided without rounding. Each row is counted

- ok: its structure is the exact one (less, optionally, zero pairs within CANCEL_RTOL (tests/_exact_reference.py) of a pole,
  which double precision cannot tell from a cancellation);
- undecided: a null structure with the reason in ``paper_reason`` (sweep), or a one-line
  refusal (analyze: ModelError, the undecided rule included);
- wrong: a structure that is not the exact one (a confident wrong answer);
- crashed: the chunk code raised (not counted as wrong, listed).

Usage: ``python3 scripts/adversarial_sweep.py [N3] [N24] [SEED]`` (defaults 2000, 200, 0). Exit 1
when the sweep has a wrong row.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _chain_studies import zip_chain_study  # noqa: E402
from _exact_reference import exact_MK, exact_structures  # noqa: E402


def draw_values(rng, n_masses: int, n_springs: int):
    """Masses and springs spanning up to 1e12 of each other (adversarial_extreme.py's two modes)."""
    if rng.random() < 0.5:
        m = 10.0 ** rng.uniform(-6, 6, n_masses)
        k = 10.0 ** rng.uniform(-6, 6, n_springs)
    else:
        m = rng.uniform(0.5, 2.0, n_masses)
        k = rng.uniform(0.5, 2.0, n_springs)
        which = rng.integers(n_masses + n_springs)
        val = 10.0 ** rng.choice([-12.0, -10.0, 10.0, 12.0])
        if which < n_masses:
            m[which] *= val
        else:
            k[which - n_masses] *= val
    return m, k


def draw_weights(rng, n: int):
    b = np.zeros(n)
    if rng.random() < 0.7:
        b[int(rng.integers(n))] = 1.0
    else:
        b = np.round(rng.normal(size=n), 3)
        if not np.any(b):
            b[0] = 1.0
    kind = rng.choice(["collocated", "point", "dense"])
    if kind == "collocated":
        c = b * float(np.round(rng.uniform(0.5, 3.0), 3))
    elif kind == "point":
        c = np.zeros(n)
        c[int(rng.integers(n))] = 1.0
    else:
        c = np.round(rng.normal(size=n), 3)
        if not np.any(c):
            c[-1] = 1.0
    return b, c


def draw_chain3(rng):
    m, k = draw_values(rng, 3, 3)
    if rng.random() < 0.5:
        k[2] = 0.0  # no cross spring: a tree
    b, c = draw_weights(rng, 3)
    return m, k, b, c


def draw_serial(rng, n: int):
    m, k = draw_values(rng, n, n - 1)
    b, c = draw_weights(rng, n)
    return m, k, b, c


def analyze_structure(M, K, b, c):
    """``analyze``'s answer for the matrices: a structure, or None and the refusal."""
    from physzeros.algebra.modal import ModalModel
    from physzeros.errors import ModelError

    try:
        model = ModalModel.from_matrices(M, K, b, c)
        why = model.undecided()
        if why is not None:
            return None, why
        return model.structure(), None
    except ModelError as exc:
        return None, str(exc)


def sweep_rows3(draws):
    """The sweep's structure column and reasons for three-mass draws: one zip study, one chunk."""
    from physzeros.studies.analytic import evaluate_chunk
    from physzeros.studies.schema import load_study

    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "study.toml"
        f.write_text(zip_chain_study(draws, name="adversarial-sweep"))
        study = load_study(f)
        table = evaluate_chunk(study, 0).table
    return table.column("structure").to_pylist(), table.column("paper_reason").to_pylist()


def sweep_rows_models(models):
    """The structure column of configurations analysed one by one (an MJCF base's chunk)."""
    import inspect

    from physzeros.studies.analytic import paper_columns

    om = np.array([m.omegas for m in models])
    al = np.array([m.residues for m in models])
    sc = np.array([m.residue_scales for m in models])
    er = np.array([m.residue_errors for m in models])
    kw = {"models": models} if "models" in inspect.signature(paper_columns).parameters else {}
    out = paper_columns(om, al, residue_scales=sc, residue_errors=er, **kw)
    return out["structure"].to_pylist(), out["paper_reason"].to_pylist()


def tally_row(t, got, exact, label, wrong):
    from physzeros.algebra.paper import structure_name

    names = sorted(structure_name(e) for e in exact)
    if got is None:
        t["undecided"] += 1
    elif got in names:
        t["ok"] += 1
    else:
        t["wrong"] += 1
        wrong.append(f"{label}: got {got}, exact {' or '.join(names)}")


def main(argv) -> int:
    from physzeros.algebra.chain import ChainSpec, chain_matrices
    from physzeros.algebra.modal import ModalModel
    from physzeros.algebra.paper import structure_name
    from physzeros.errors import ModelError

    n3 = int(argv[1]) if len(argv) > 1 else 2000
    n24 = int(argv[2]) if len(argv) > 2 else 200
    rng = np.random.default_rng(int(argv[3]) if len(argv) > 3 else 0)
    keys = ("ok", "undecided", "wrong", "crashed")
    sweep = {k: 0 for k in keys}
    ana = {k: 0 for k in keys}
    wrong_sweep: list[str] = []
    wrong_ana: list[str] = []
    disagree = 0
    differ: list[str] = []

    draws = [draw_chain3(rng) for _ in range(n3)]
    rows, reasons = sweep_rows3(draws)
    for t, ((m, k, b, c), got) in enumerate(zip(draws, rows)):
        springs = [(0, 1, k[0]), (1, 2, k[1])] + ([(0, 2, k[2])] if k[2] else [])
        Mx, Kx = exact_MK(m, springs)
        exact = exact_structures(Mx, Kx, b, c)
        spec = ChainSpec(masses=tuple(m), k12=float(k[0]), k23=float(k[1]), k13=float(k[2]), b=tuple(b), c=tuple(c))
        M, K, bb, cc = chain_matrices(spec)
        a, _ = analyze_structure(M, K, bb, cc)
        label = f"chain3 {t} m={m.tolist()} k={k.tolist()} b={b.tolist()} c={c.tolist()}"
        tally_row(sweep, got, exact, label, wrong_sweep)
        tally_row(ana, None if a is None else structure_name(a), exact, label, wrong_ana)
        if got is not None and a is not None and got != structure_name(a):
            disagree += 1
            differ.append(f"{label}: sweep {got}, analyze {structure_name(a)}")
    for n in (2, 4):
        draws = [draw_serial(rng, n) for _ in range(n24)]
        models, idx = [], []
        for t, (m, k, b, c) in enumerate(draws):
            springs = [(i, i + 1, k[i]) for i in range(n - 1)]
            Mx, Kx = exact_MK(m, springs)
            M, K = np.array(Mx, dtype=float), np.array(Kx, dtype=float)
            exact = exact_structures(Mx, Kx, b, c)
            a, _ = analyze_structure(M, K, b, c)
            label = f"chain{n} {t} m={m.tolist()} k={k.tolist()} b={b.tolist()} c={c.tolist()}"
            tally_row(ana, None if a is None else structure_name(a), exact, label, wrong_ana)
            try:
                models.append(ModalModel.from_matrices(M, K, b, c))
                idx.append((t, exact, label, a))
            except ModelError:
                sweep["undecided"] += 1  # the chunk's analysis refuses it, as analyze does
        for (t, exact, label, a), mdl in zip(idx, models):
            try:
                got, _ = sweep_rows_models([mdl])
            except Exception as exc:  # noqa: BLE001 - counted and listed, never a wrong answer
                sweep["crashed"] += 1
                wrong_sweep.append(f"CRASH {label}: {type(exc).__name__}: {str(exc)[:100]}")
                continue
            tally_row(sweep, got[0], exact, label, wrong_sweep)
            if got[0] is not None and a is not None and got[0] != structure_name(a):
                disagree += 1
                differ.append(f"{label}: sweep {got[0]}, analyze {structure_name(a)}")
    print(f"{n3} three-mass chains (evaluate_chunk), {n24} two- and {n24} four-mass (paper_columns of the models):")
    print(f"  sweep:   {sweep}")
    print(f"  analyze: {ana}")
    print(f"  rows where both decide and differ: {disagree}")
    for w in wrong_sweep[:30]:
        print("  SWEEP WRONG:", w)
    for w in differ[:10]:
        print("  DIFFER:", w)
    for w in wrong_ana[:10]:
        print("  ANALYZE WRONG:", w)
    return 1 if sweep["wrong"] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
