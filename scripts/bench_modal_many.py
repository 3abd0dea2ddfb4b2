"""Benchmark the modal stage of a validation chunk: ModalModel.from_matrices in a loop against from_matrices_many.

Usage: python scripts/bench_modal_many.py [--chains N] [--repeat R]

On N of scripts/bench_validate.py's random 3-mass chains (its ``random_chains``, each at omega_max dt =
0.3), CPU time (``time.process_time``) per model of each stage, "loop" against "stacked", the two settings
interleaved round by round in this process (medians of R rounds after a warm-up round), with the load
average beside them:

- ``from_matrices``: ``[ModalModel.from_matrices(...) for ...]`` against ``ModalModel.from_matrices_many``;
- ``modal stage``: what :func:`physzeros.physics.analysis.analyze_many` does between the linearisation and
  the paper's views (the modal model, its minimal form and the undecided test per model), with the models
  built one by one (``_modal_of`` alone) against built together (``_modals_stacked`` first);
- ``analyze_many``: the whole chunk analysis, the stacked modal models switched off against on;
- ``validate_many(workers=1)``: the whole validation, the same switch.

Every stage's results are compared between the settings: the models field by field as bytes (and their
memos), the analyses' and validations' JSON; "equal: yes" or the script exits 1.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_validate import random_chains  # noqa: E402

import physzeros.physics.analysis as an  # noqa: E402
from physzeros.algebra.modal import ModalModel  # noqa: E402
from physzeros.validate import validate_many  # noqa: E402


def _state(m) -> dict:
    return {k: ("itself",) if v is m else (v.tobytes() if isinstance(v, np.ndarray) else repr(v))
            for k, v in sorted(m.__dict__.items())}


@contextlib.contextmanager
def stacked(on: bool):
    """analyze_many's modal models built together (the code as shipped) when ``on``, else one by one."""
    real = an._modals_stacked
    if not on:
        an._modals_stacked = lambda lins: [None] * len(lins)
    try:
        yield
    finally:
        an._modals_stacked = real


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chains", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args(argv)
    n = args.chains
    models = random_chains(n)
    for m in models:
        m.opt.timestep = 0.3 / float(an.analyze_mjmodel(m, name="probe").modal.omegas.max())
    names = [f"chain{i}" for i in range(n)]
    lins = [a.linearization for a in an.analyze_many(models, names=names)]
    M, K = (np.array([getattr(x, f) for x in lins]) for f in "MK")
    b, c = (np.array([np.ravel(getattr(x, f)) for x in lins]) for f in "bc")
    built = sum(m is not None for m in ModalModel._stacked(M, K, b, c))

    def loop_models():
        return [ModalModel.from_matrices(x.M, x.K, x.b, x.c) for x in lins]

    def many_models():
        return ModalModel.from_matrices_many(M, K, b, c)

    def stage(on):
        modals = an._modals_stacked(lins) if on else [None] * len(lins)
        return [an._modal_of(x, name="m", keep_undecided=False, modal=mo) for x, mo in zip(lins, modals)]

    def fix(outs):  # the modal stage's (modal, minimal) pairs as bytes
        return [(_state(a), _state(b)) for a, b in outs]

    stages = {
        "from_matrices": (loop_models, many_models, lambda ms: [_state(m) for m in ms]),
        "modal stage (analyze_many's)": (lambda: stage(False), lambda: stage(True), fix),
        "analyze_many": (lambda: an.analyze_many(models, names=names), None,
                         lambda rs: [json.dumps(r.to_dict(), sort_keys=True) for r in rs]),
        "validate_many(workers=1)": (lambda: validate_many(models, names=names, periods=2.0, workers=1), None,
                                     lambda rs: [json.dumps(r.to_dict(), sort_keys=True) for r in rs]),
    }
    times = {(s, k): [] for s in stages for k in ("loop", "stacked")}
    equal = True
    for rnd in range(args.repeat + 1):
        for s, (old, new, key) in stages.items():
            outs = {}
            for k in ("loop", "stacked"):
                fn = (old if k == "loop" else new) or old
                with stacked(k == "stacked"):
                    t0 = time.process_time()
                    got = fn()
                    dt = time.process_time() - t0
                outs[k] = key(got)
                if rnd:
                    times[(s, k)].append(dt / n * 1e6)
            equal = equal and outs["loop"] == outs["stacked"]
    print(f"{n} random 3-mass chains (bench_validate.random_chains), {built} built by the stack; CPU us per model, "
          f"medians of {args.repeat} interleaved rounds")
    print(f"{'stage':32s} {'loop':>9s} {'stacked':>9s} {'ratio':>6s}")
    for s in stages:
        lo, st = (float(np.median(times[(s, k)])) for k in ("loop", "stacked"))
        print(f"{s:32s} {lo:9.1f} {st:9.1f} {lo / st:6.2f}")
    print(f"equal: {'yes' if equal else 'NO'} (load {' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    return 0 if equal else 1


if __name__ == "__main__":
    sys.exit(main())
