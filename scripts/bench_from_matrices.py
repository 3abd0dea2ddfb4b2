"""Benchmark ``ModalModel.from_matrices`` against its twin ``_from_matrices_twin`` (issue 12): per call on the
sweep benchmark's chains, and CPU per configuration of the validate depth where every row takes it.

Usage: python scripts/bench_from_matrices.py [--side N] [--rounds R]

The validate study is scripts/bench_sweep.py's VALIDATE (force on mass 1, sensor c = [0, -0.1, 1]: every
row is a slow row, built as analyze builds it) on a side x side grid, one worker in this process
(``LocalExecutor(workers=1)``), CPU time from ``time.process_time``; the two paths alternate, and their
Parquet tables must be equal (the same bits). The load average is printed beside every figure.

Measured (2-core machine, load 0.9, side 16): per call 0.40 ms (twin) against 0.17 ms (2.35x; the twin already
shares the cheaper Markov-parameter and construction steps; the code before this pass, in its own process, 0.43-0.45
ms), and 2.46 against 2.24 CPU ms per configuration of the validate depth (best of 3, the tables equal).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from physzeros.algebra.chain import ChainSpec, chain_matrices
from physzeros.algebra.modal import ModalModel
from physzeros.studies.schema import load_study
from physzeros.studies.store import read_results
from physzeros.studies.sweep import LocalExecutor, run_study

FAST = ModalModel.__dict__["from_matrices"]
TWIN = ModalModel.__dict__["_from_matrices_twin"]


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def bench_sweep_validate() -> str:
    spec = importlib.util.spec_from_file_location("bench_sweep", Path(__file__).with_name("bench_sweep.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.VALIDATE


def per_call(side: int, rounds: int) -> None:
    mats = [chain_matrices(ChainSpec(masses=(1.0, float(m2), 1.0), k12=float(k12), k23=324.0, k13=0.0,
                                     b=(1.0, 0.0, 0.0), c=(0.0, -0.1, 1.0)))
            for m2 in np.linspace(4.0, 12.0, side) for k12 in np.linspace(250.0, 400.0, side)]
    times: dict[str, list[float]] = {"twin": [], "fast": []}
    for r in range(rounds):
        for name, f in (("twin", ModalModel._from_matrices_twin), ("fast", ModalModel.from_matrices))[:: 1 if r % 2 == 0 else -1]:
            t0 = time.perf_counter()
            for m in mats:
                f(*m)
            times[name].append((time.perf_counter() - t0) / len(mats) * 1e3)
    tw, fa = min(times["twin"]), min(times["fast"])
    print(f"from_matrices on {len(mats)} chains: twin {tw:.3f} ms, fast {fa:.3f} ms per call (best of {rounds}; "
          f"medians {statistics.median(times['twin']):.3f}, {statistics.median(times['fast']):.3f}): "
          f"{tw / fa:.2f} x ({load()})")


def validate_cpu(side: int, rounds: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "validate.toml"
        study.write_text(bench_sweep_validate().format(n1=side, n2=side))
        cpu: dict[str, list[float]] = {"twin": [], "fast": []}
        tables = {}
        run_study(load_study(study), Path(tmp) / "warm", executor=LocalExecutor(workers=1), overwrite=True)  # imports, caches
        for r in range(rounds):
            for name, method in (("twin", TWIN), ("fast", FAST))[:: 1 if r % 2 == 0 else -1]:  # alternating order
                ModalModel.from_matrices = method  # type: ignore[method-assign]
                try:
                    out = Path(tmp) / f"{name}{r}"
                    with LocalExecutor(workers=1) as ex:
                        t0 = time.process_time()
                        res = run_study(load_study(study), out, executor=ex, overwrite=True)
                        cpu[name].append((time.process_time() - t0) / res.n_configs * 1e3)
                    tables[name] = read_results(out)
                finally:
                    ModalModel.from_matrices = FAST  # type: ignore[method-assign]
            print(f"  round {r + 1}: twin {cpu['twin'][-1]:.3f}, fast {cpu['fast'][-1]:.3f} CPU ms/config ({load()})")
        same = tables["twin"].equals(tables["fast"])
        tw, fa = min(cpu["twin"]), min(cpu["fast"])
        print(f"validate depth, {side}x{side}, 1 worker in process: twin {tw:.3f}, fast {fa:.3f} CPU ms/config (best of "
              f"{rounds}; medians {statistics.median(cpu['twin']):.3f}, {statistics.median(cpu['fast']):.3f}); "
              f"tables equal: {same} ({load()})")
        if not same:
            raise SystemExit("the two paths' tables differ")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    print(load())
    per_call(args.side, max(args.rounds, 5))
    validate_cpu(args.side, args.rounds)


if __name__ == "__main__":
    main()
