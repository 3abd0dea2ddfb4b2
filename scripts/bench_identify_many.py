"""Benchmark identify_many on validate_many's short pulse records (issue 12, goal 1's identification share).

Records: N seeded random 3-mass chains built as ``scripts/bench_validate.py``'s
``random_chains`` (default 200), each at dt = 0.3 / its omega_max (the
fewest-steps setting), 2 periods of the slowest mode (about 88 steps); each
chain's design and MuJoCo simulation run once, as ``validate_many`` runs
them. Then ``physzeros.identify.identify_many`` identifies all the records in
one batch, as ``validate.experiment.identified_many`` calls it, timed in CPU
seconds of this process (``time.process_time``), best and median of
``--repeat`` rounds.

Baseline: the same call on a git revision of the package (``--baseline``,
default ``3862afa``, the tree before issue 12's fourth identification pass),
copied out of git under another package name and imported beside this tree,
interleaved with it round by round in this one process, so the load falls on
both alike. The accuracy columns compare each identified model with the
chain's analysis (MuJoCo's linearisation): the largest relative frequency
error and the largest residue error over the records, and the structures that
agree.

Run: ``python scripts/bench_identify_many.py [--n 200] [--repeat 9] [--baseline REV]``.

Issue 12's pass on identify_many's per-record Python (2-core machine, load 1.5-2.3, other
sessions' jobs on the cores). Where a record's time went before it, measured without a profiler
on the 200 records (CPU us per record, medians of the rounds): ``_validate`` 11, ``_scale`` 19,
the lean starts (``_first_starts``) 120 (the Hankel factors and their QR, record by record, 27;
the stacked SVD of their 18 x 18 triangles 40; the poles 24; the first columns 19), then
``fit._identify`` 175 (the lean fit about 65, its two ``dgelsd`` solves 14 of that; the pruning's
covariance 21-25; the uncertainty 23, ``ModalModel._trusted`` 7 of it). What changed, each the
same bits as before and as the loop of ``identify`` (tests/test_identify_batch.py):
``_free_responses_many`` writes each product of the free tails in its place, with its operands in
the one-record order, and the combination in one complex buffer (two complex temporaries of the
stack fewer; the heads by one ``repeat``): 19 -> 8.4 us a record; ``_poles_many`` forms the shift
equations' products and the rough poles' products of a (rows, rank) group in one ``matmul`` each
(its loop calls BLAS on each matrix with the single product's strides; the records' U stacked in C
order, as each record's own SVD gives it) and the poles' m-th roots in one power per m: the poles
and flexible starts 21 -> 17.5 us a record for the rough products and roots alone
(test_stacked_poles_are_each_subspaces_bit_for_bit
compares each with its own ``Subspace.poles``); ``_at_floor`` takes its root in Python floats.
identify_many, ``--baseline 13f8982 --repeat 21``: 0.381 -> 0.366 CPU ms per record (medians,
ratio 0.96, load 1.8-2.3; the same records pickled and the two trees interleaved 21 rounds, the order
swapped each round: 0.387 -> 0.371, 0.96); ``bench_validate.py --quick
--python --repeat 7``, three runs of each tree alternated: the "now" column's ``identified_many``
0.364-0.388 -> 0.335-0.362 ms per validation (medians 0.366 -> 0.349), the whole chunk 1.44-1.51 ->
1.39-1.44 (load 2.3-3.3). What is left is LAPACK on small matrices (the SVD, the two QRs, the two
``dgelsd``, the eigenproblems: about 75 us a record) and numpy calls on arrays of 3-10 values in
the fit, the pruning and the uncertainty, record by record (each record's lengths differ, so only
the small matrices stack).

Issue 12's staged pass (goal 1's identification share; ``--identified`` times
``validate.experiment.identified_many``, validate_many's own call, one record per validation). The
profile first: cProfile of 10 calls on these records gave ``_identify`` 1.07 s of 1.78 (``_lean_free``
0.43, its ``_varpro`` 0.32 with two ``dgelsd`` 0.11; ``_prune`` 0.30, its ``_covariance`` 0.25;
``_uncertainty`` 0.19, ``ModalModel._trusted`` 0.10 of it), ``_first_starts`` 0.51 (the stacked SVD
0.12). Timers (CPU) around the stages, the tree before (ad4cbaa) and this one copied side by side
and interleaved 15 rounds in one process (load 1.5, us per record, the timers' own cost in them):
``_first_starts`` 168 -> 153, ``_validate`` 18 -> 4 (+ 6 for the batch's extremes), ``_scale`` 27 ->
23, the record's fit (``_lean_free``) 134 -> 107, the covariance (with ``_prune``) 81 -> 30 + 8, the
uncertainty 49 -> 20, the rest of the checks and the result 18; in all 527 -> 402. What changed, each
the same bits as before and as the loop of ``identify`` (tests/test_identify_batch.py; a
side-by-side check of both trees on these records and 300 others, noisy, offset, persistent, other
integrators, given orders: every field and warning equal):
``identify_many`` with ``caught`` (validate_many's call) runs ``fit._identify``'s stages apart, each
over all records (``fit._searched``, ``fit._pruned``, ``fit._concluded``), each record's warnings
and exceptions kept for its turn; between them the chosen fits' covariances stack
(``_covariances_many``: each record's Jacobian and its QR as before, then every ``(p, p)`` triangle's
inverse in one ``dgesv`` stack, ``R^-1 R^-T`` in one syrk ``matmul``, the scaling elementwise) and the
pruned fits' uncertainties (``_uncertainties_many``, elementwise and per-record row sums); running
one stage over all records also runs the fit itself faster (the same code back to back: 134 -> 107
above, the same function). The records' min and max of u and y (and the counts at them) come from
one ``reduceat`` each over their concatenation (``_extremes``, exact in any order); ``tail_plan`` takes
the record's input head instead of scanning the force again; ``_lean_rank``, ``_column_norms``' zero
test and the finiteness tests in Python floats; ``_diagnose`` reads ``_scale``'s quiet-start test;
the RK4 angles' caps and division by dt on the concatenation, and the lean starts' flexible angles
(``_modes_from_poles``' tests and sort) of each rank's records in one stack; ``_covariance``'s rounding
floor of s^2 once per record length; the stages' hand-offs as named tuples. Result, ``--baseline
ad4cbaa --repeat 21`` (the order swapped each round, load 2.6-2.7 from other sessions, 2-core
machine): identify_many 0.321 -> 0.245 CPU ms per record (0.76; best rounds 0.309 -> 0.226), and with
``--identified`` validate_many's ``identified_many`` 0.322 -> 0.244 ms per validation (0.76); after
merging main, 0.338 -> 0.246 (0.73, load 3.4); earlier runs of the pass 0.78-0.79 at load 1.9-2.7;
every result the same bits. The whole chunk
(``_validate_chunk`` of the 200 chains, the two trees interleaved 15 rounds): 1.53 -> 1.44 and 1.38
-> 1.34 CPU ms per validation in two runs (load 2.6). ``bench_identify.py --speed-only --baseline
ad4cbaa`` (goal 2's records) gave each input the same time as before (pulse 0.63 against 0.64 ms).
What is left: the stacked 18 x 18 SVDs (about 40 us a record, LAPACK's own), each record's two
``dgelsd`` and two QRs (about 35 us), ``ModalModel._trusted`` (about 7), and numpy calls on arrays of
3-10 values in the fit and the starts.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import io  # noqa: E402
import re  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


def validation_records(n: int):
    """(records as identify_many takes them, the analyses' modal models) of n chains at the fewest-steps setting."""
    from bench_validate import random_chains

    from physzeros.physics.analysis import analyze_mjmodel
    from physzeros.validate.experiment import design, run_designs

    models = []
    for m in random_chains(n):
        m.opt.timestep = 0.3 / float(analyze_mjmodel(m, name="probe").modal.omegas.max())
        models.append(m)
    analyses = [analyze_mjmodel(m, name=f"chain{i}") for i, m in enumerate(models)]
    designs = [design(m, a, float(m.opt.timestep), periods=2.0) for m, a in zip(models, analyses)]
    runs = run_designs(models, designs, timestep=None, nthread=1, input_kind="pulse")
    recs = [(r[0].u, r[0].y, r[0].dt, r[0].integrator) for r in runs]
    validation_records.responses = [r[0] for r in runs]  # the Response objects, for --identified
    return recs, [a.modal for a in analyses], [a.linearization.n_dofs for a in analyses]


def baseline_package(rev: str, where: Path):
    """``physzeros.identify.batch`` of git revision ``rev``, imported as a copy named ``pz_baseline``
    (None, with the reason printed, when git cannot give it)."""
    try:
        blob = subprocess.run(["git", "archive", rev, "src/physzeros"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"no baseline: git archive {rev} failed ({exc})")
        return None
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        tar.extractall(where, filter="data")
    src = where / "src" / "physzeros"
    pkg = where / "pz_baseline"
    src.rename(pkg)
    pattern = re.compile(r"\bphyszeros\b")
    for f in pkg.rglob("*.py"):
        f.write_text(pattern.sub("pz_baseline", f.read_text()))
    sys.path.insert(0, str(where))
    return importlib.import_module("pz_baseline.identify.batch")


def identified_call(batch_module):
    """``validate.experiment.identified_many`` of the tree ``batch_module`` (``physzeros.identify.batch`` or the
    baseline copy's) belongs to, called as validate_many's chunk calls it on the records' Responses."""
    experiment = importlib.import_module(batch_module.__name__.rsplit(".", 2)[0] + ".validate.experiment")

    def call(recs, n_dofs):
        return experiment.identified_many(validation_records.responses, n_dofs=n_dofs,
                                          unresolved_allowed=[False] * len(recs))
    return call


def accuracy(truths, out) -> str:
    e_om, e_al, same = 0.0, 0.0, 0
    for t, g in zip(truths, out):
        if isinstance(g, Exception) or g.model.n_modes != t.n_modes:
            e_om = e_al = np.inf
            continue
        flex = t.omegas > 0
        e_om = max(e_om, float(np.max(np.abs(g.model.omegas[flex] - t.omegas[flex]) / t.omegas[flex])))
        e_al = max(e_al, float(np.max(np.abs(g.model.residues - t.residues)) / np.max(np.abs(t.residues))))
        same += g.structure() == t.structure()
    return f"omega max {e_om:.2e}, residue max {e_al:.2e}, structures {same}/{len(truths)}"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="number of chains")
    ap.add_argument("--repeat", type=int, default=9, help="timed rounds (each: baseline, then this tree)")
    ap.add_argument("--baseline", default="3862afa", help="git revision timed beside this tree ('' for none)")
    ap.add_argument("--identified", action="store_true",
                    help="time validate.experiment.identified_many (validate_many's call, on the Responses) instead")
    args = ap.parse_args(argv)
    import physzeros.identify.batch as this_batch
    from physzeros.identify.batch import identify_many
    from physzeros.validate.experiment import _search

    recs, truths, n_dofs = validation_records(args.n)
    opts = _search(None, n_dofs[0])  # identified_many's options for these chains
    steps = np.array([r[0].size for r in recs])
    print(f"{len(recs)} pulse records of 3-mass chains, dt = 0.3 / omega_max, 2 periods: {np.median(steps):.0f} median "
          f"steps ({steps.min()}..{steps.max()}); identify_many{'(' + str(opts) + ')' if opts else ''}, CPU time of "
          f"this process; load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        old = baseline_package(args.baseline, Path(tmp)) if args.baseline else None
        calls = {"this tree": identify_many}
        if old is not None:
            calls = {f"baseline {args.baseline}": old.identify_many, **calls}
        if args.identified:
            calls = {k: identified_call(this_batch if k == "this tree" else old) for k in calls}
        cpu: dict = {k: [] for k in calls}
        outs: dict = {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for rnd in range(args.repeat + 1):  # the first round warms up, not counted
                for name in (list(calls) if rnd % 2 else list(calls)[::-1]):  # the order swapped each round
                    fn = calls[name]
                    c0 = time.process_time()
                    if args.identified:
                        outs[name] = [i for i, _ in fn(recs, n_dofs)]
                    else:
                        outs[name] = fn(recs, errors="return", caught=[], **opts)
                    if rnd:
                        cpu[name].append(time.process_time() - c0)
    if args.identified:
        print("validate.experiment.identified_many (one record a validation: ms/rec = ms per validation)")
    print(f"{'code':>22s} {'best ms/rec':>11s} {'median':>7s}  accuracy against the analyses")
    for name in calls:
        t = np.array(cpu[name]) / len(recs) * 1e3
        print(f"{name:>22s} {t.min():11.3f} {np.median(t):7.3f}  {accuracy(truths, outs[name])}")
    if old is not None:
        names = list(calls)
        ratio = np.median(cpu[names[1]]) / np.median(cpu[names[0]])
        per_round = np.median(np.array(cpu[names[1]]) / np.array(cpu[names[0]]))
        same = all(_same(a, b) for a, b in zip(outs[names[0]], outs[names[1]]))
        print(f"this tree / baseline (medians): {ratio:.2f} (median of the rounds' ratios {per_round:.2f}); "
              f"results the same bits: {'yes' if same else 'NO'}; load average after {os.getloadavg()[0]:.2f}")


def _same(a, b) -> bool:
    """Two identifications (or refusals) equal field by field, arrays bit for bit (the trees' own classes)."""
    import dataclasses

    if type(a).__name__ != type(b).__name__:
        return False
    if isinstance(a, Exception):
        return str(a) == str(b)
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if dataclasses.is_dataclass(a):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return a == b or (a != a and b != b)
    return a == b


if __name__ == "__main__":
    main()
