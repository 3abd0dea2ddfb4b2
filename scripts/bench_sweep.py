"""Benchmark physzeros sweeps: analytic configurations per second (the closed-form modes against
their eigh twin, the core with the paper's view, end to end from the study file to Parquet), Dask
LocalCluster against the local executor, the validate depth with the share of its time inside
MuJoCo, and what the integrity checks cost (chunk checksums, resume, verify).

Usage: python scripts/bench_sweep.py [--configs N] [--validate-configs N] [--workers W] [--no-dask] [--rounds R]
       [--validate-only]

Everything runs on this machine; the load average printed first says whether other processes
compete for its cores (rates scale with the cores actually free).

Profile of the validate depth (issue 12; cProfile of 256 chains on 1 worker, 2-core machine at
load 2-4): before, identify 42 %, compare 19 %, the per-configuration model copies, MjData and
mj_setConst 18 % (two ``copy.copy`` of the MjModel, 0.23 ms each, and 0.66 ms in
``validate_columns`` itself), MuJoCo's rollout 5 %. The configurations' masses and
stiffnesses now go into one MuJoCo batch of the base model as per-simulation fields
(``simulate_many``; same bits as the copies, tested), compare solves each side's N(S) once
(it solved the identified model's four times), and identify is ~20 % cheaper on these records
(see bench_identify.py's notes). CPU time per configuration on 2 local workers, all processes:
5.4-5.9 ms before, 3.2-3.8 ms after (load 4.5-5.9, same run order); identify + compare are now
~75 % of a worker's time.

Batched identification (section 4b, against ``validate_columns(batch=False)`` in the same run):
each chunk's records go to ``identify_many``, which stacks their subspace SVDs, pole problems and
RK4 angle inversions (same bits). CPU per configuration on 2 local workers: 3.93 -> 3.42 ms (load
4.3) and 3.22 -> 2.61 ms (load 7). cProfile of 8 chunks of 32 after it: identification 47 % (the
per-record fit, pruning and checks 26 points, the stacked start 9, the record's scaling 9),
compare 22 %, the chains' analytic models 10 %, MuJoCo's rollout 8 %.

Issue 12's reuse pass outside the identifier (section 4b's "before" against "now"; cProfile of 8
chunks of 32 in one process, load 2-3). The benchmark's chains are driven at mass 1 and sensed at
masses 2 and 3, so N(S) drops a degree on every row (alpha_v sits on its transition value): every
row goes the slow way in paper_columns, and ``ModalModel.minimal()`` ran 11 times per configuration
(a new model each time), paper_view twice (0.1-0.18 ms each, mostly numpy calls on 0-d arrays),
and each comparison solved 5-7 perturbed N(S) one by one. Now: the minimal form is computed once
per model (a model already minimal is its own), the chunk's paper views take their special values
and closed-form structures as arrays (``paper_views``), and the comparisons' moves of the whole chunk
are solved in one batch (``compare_many``), all the same bits (tested, and section 4b's tables are
equal). Profile after: identification 50 %, comparison 18 %, paper columns 12 %, MuJoCo 12 %
(rollout 8 %), the truths' models and views 3 %. In-process CPU per configuration, the twins
against the new path interleaved (5 rounds, load 2.3-2.5): 2.54 -> 2.04 ms (best), 2.63 -> 2.11
(median). Each worker's first chunk also built threadpoolctl's BLAS controller (20 ms); the
parent builds it before forking.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from physzeros.studies.analytic import chain_arrays, paper_columns
from physzeros.studies.schema import load_study
from physzeros.studies.store import file_sha256, verify_folder
from physzeros.studies.sweep import (
    ROW_BYTES,
    DaskExecutor,
    LocalExecutor,
    chain_modes,
    chain_modes_eigh,
    read_results,
    run_study,
)

ANALYTIC = """\
name = "bench-analytic"
depth = "analytic"
chunk_size = 65536
[base]
masses = [1.0, 50.0, 1.0]
k12 = 100.0
k23 = 100.0
b = [1.0, 0.0, 0.0]
c = [0.0, 0.0, 1.0]
[vary]
m2 = {{ logspace = [2.0, 2000.0, {n1}] }}
c1 = {{ linspace = [-0.5, 0.5, {n2}] }}
"""

VALIDATE = """\
name = "bench-validate"
depth = "validate"
chunk_size = {chunk}
[base]
masses = [1.0, 8.0, 1.0]
k12 = 324.0
k23 = 324.0
b = [1.0, 0.0, 0.0]
c = [0.0, -0.1, 1.0]
timestep = 0.015   # omega_max dt ~ 0.3, the fewest steps meeting the targets (bench_validate.py): the identifier inverts RK4's map exactly
[vary]
m2 = {{ linspace = [4.0, 12.0, {n1}] }}
k12 = {{ linspace = [250.0, 400.0, {n2}] }}
"""


def load() -> str:
    """The 1-minute load average, printed beside every figure (other processes share the cores)."""
    return f"load {os.getloadavg()[0]:.2f}"


def tree_cpu() -> dict[int, float]:
    """CPU seconds (user + system) of this process and each live descendant, by pid."""
    from bench_validate import process_cpu

    return process_cpu(me_too=True)


def cpu_since(before: dict[int, float]) -> float:
    """CPU seconds every process of this tree spent since ``before`` (:func:`tree_cpu`; a new process counts whole)."""
    return sum(t - before.get(pid, 0.0) for pid, t in tree_cpu().items())


def best(fn, repeat=3):
    out = None
    t_best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t0)
    return t_best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=2_000_000, help="analytic configurations (end to end)")
    ap.add_argument("--validate-configs", type=int, default=512)
    ap.add_argument("--validate-chunk", type=int, default=32,
                    help="chunk size of the validate study (32: enough chunks for 2 workers on 512 configurations; "
                         "a study's default is 64)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved local/dask rounds of the validate study")
    ap.add_argument("--validate-only", action="store_true", help="only the validate depth (sections 4 and 5)")
    args = ap.parse_args()
    print(f"cpus: {os.cpu_count()}, load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    if not args.validate_only:
        n1 = 1000
        n2 = max(1, args.configs // n1)
        study_file = tmp / "analytic.toml"
        study_file.write_text(ANALYTIC.format(n1=n1, n2=n2))
        study = load_study(study_file)

        # 1. the vectorised core, one process, no I/O
        start, stop = 0, min(study.n_configs, 1_000_000)
        params = study.configurations(start, stop)
        arr = chain_arrays(study, params, stop - start)

        args_modes = (arr["masses"], arr["k12"], arr["k23"], arr["k13"], arr["b"], arr["c"])
        n = stop - start
        t_fast, _ = best(lambda: chain_modes(*args_modes))
        t_eigh, _ = best(lambda: chain_modes_eigh(*args_modes))
        t_core, _ = best(lambda: paper_columns(*chain_modes(*args_modes)))
        t_core_eigh, _ = best(lambda: paper_columns(*chain_modes_eigh(*args_modes)))
        print(f"modes alone (1 process, {n} configs): closed form {n / t_fast:,.0f} configs/s, "
              f"eigh twin {n / t_eigh:,.0f} configs/s ({t_eigh / t_fast:.1f}x) ({load()})")
        print(f"analytic core = modes + paper_columns (1 process): {n / t_core:,.0f} configs/s "
              f"(with the eigh twin {n / t_core_eigh:,.0f} configs/s, {t_core_eigh / t_core:.2f}x) ({load()})")

        # 2. end to end: the study file to Parquet files
        rates = {}
        for w in sorted({1, args.workers}):
            def e2e():
                s = load_study(study_file)
                with LocalExecutor(workers=w) as ex:
                    return run_study(s, tmp / f"local{w}", executor=ex, overwrite=True)

            t, r = best(e2e, repeat=2)
            rates[w] = r.n_configs / t
            print(f"analytic end to end, local executor, {w} worker(s), {r.n_configs} configs in {r.n_chunks} chunks: "
                  f"{rates[w]:,.0f} configs/s ({t:.2f} s) ({load()})")

        # 2b. what the integrity checks cost: the SHA-256 of each chunk as written, a resume of the
        #     finished folder (every chunk hashed again and compared), verify_folder, bytes per row
        folder = tmp / f"local{args.workers}"
        files = sorted(folder.glob("chunk-*.parquet"))
        t_hash = sum(best(lambda f=f: file_sha256(f), repeat=3)[0] for f in files)
        t_resume, r = best(lambda: run_study(load_study(study_file), folder, executor=LocalExecutor(workers=1)), repeat=2)
        t_verify, check = best(lambda: verify_folder(folder), repeat=2)
        size = sum(f.stat().st_size for f in files)
        n_all = study.n_configs
        print(f"integrity: SHA-256 of the {len(files)} chunk files {t_hash:.3f} s = {1e9 * t_hash / n_all:.0f} ns/config "
              f"({100 * t_hash * rates[args.workers] / n_all:.0f} % of the end-to-end time on {args.workers} workers, paid "
              f"inside the workers); resume of the finished folder {t_resume:.3f} s (ran {r.chunks_run} chunks); "
              f"verify_folder {t_verify:.3f} s (healthy: {check.healthy}); {size / n_all:.0f} bytes/config on disk "
              f"(the budget assumes {ROW_BYTES['analytic']}) ({load()})")

        # 3. dask LocalCluster (2 workers) against the local executor on the same study, interleaved
        #    (other processes on a shared machine move both; the best of each is the comparable pair)
        if not args.no_dask:
            def local_run():
                with LocalExecutor(workers=args.workers) as lx:
                    return run_study(load_study(study_file), tmp / "local-ref", executor=lx, overwrite=True)

            t0 = time.perf_counter()
            with DaskExecutor("local") as ex:
                t_start = time.perf_counter() - t0

                def on_dask():
                    return run_study(load_study(study_file), tmp / "dask", executor=ex, overwrite=True)

                t_cold, r = best(on_dask, repeat=1)
                t_dask = t_local = math.inf
                for _ in range(3):
                    t_local = min(t_local, best(local_run, repeat=1)[0])
                    t_dask = min(t_dask, best(on_dask, repeat=1)[0])
            print(f"analytic end to end, dask LocalCluster (2 workers; started in {t_start:.1f} s, not counted; "
                  f"first run {r.n_configs / t_cold:,.0f} configs/s): {r.n_configs / t_dask:,.0f} configs/s = "
                  f"{t_local / t_dask:.2f} x local with {args.workers} workers ({r.n_configs / t_local:,.0f} configs/s), "
                  f"best of 3 interleaved ({load()})")

    # 4. validate: simulate (MuJoCo, a chunk at once), identify, compare
    v_file = tmp / "validate.toml"
    m = max(1, int(round(math.sqrt(args.validate_configs))))
    v_file.write_text(VALIDATE.format(n1=m, n2=max(1, args.validate_configs // m), chunk=args.validate_chunk))

    def validate_local(w: int, folder: Path, cpu: list | None = None):
        before = tree_cpu()
        with LocalExecutor(workers=w) as ex:
            t0 = time.perf_counter()
            r = run_study(load_study(v_file), folder, executor=ex, overwrite=True)
            t = time.perf_counter() - t0
            if cpu is not None:
                cpu.append(cpu_since(before))  # before the pool's workers exit
            return t, r

    for w in sorted({1, args.workers}):
        t, r = validate_local(w, tmp / f"validate{w}")
        rows = read_results(tmp / f"validate{w}")
        worst = {k: float(np.nanmax(rows.column(f"error_{k}").to_numpy())) for k in ("omega", "residue", "zeros")}
        print(f"validate, local executor, {w} worker(s), {r.n_configs} configs: {r.n_configs / t:,.1f} configs/s; "
              f"inside MuJoCo {100 * r.mujoco_share:.0f} % of compute, identify+compare "
              f"{100 * r.identify_seconds / r.compute_seconds:.0f} %; agree {int(rows.column('agree').to_numpy().sum())}/"
              f"{r.n_configs}, worst errors omega {worst['omega']:.1e}, residue {worst['residue']:.1e}, "
              f"zeros {worst['zeros']:.1e} ({load()})")

    # 4b. issue 12, goal 3, interleaved on the local executor (the forked workers inherit each switch):
    #     "one by one" = validate_columns(batch=False), every record identified and compared on its own (the twin);
    #     "before" = batched identification, the rest as before issue 12's reuse pass (bench_validate's
    #     before_reuse_pass: no minimal-form memo, compare and paper views one by one); "now" = as shipped.
    #     CPU time of all processes is the load-robust measure on a shared machine.
    import functools

    from bench_validate import before_reuse_pass

    from physzeros.studies import validation as _validation

    plain = _validation.validate_columns
    settings = ("one by one", "before", "now")
    twin_rows: dict[str, list] = {k: [] for k in settings}
    for k in range(args.rounds):
        for setting in settings:
            _validation.validate_columns = functools.partial(plain, batch=setting != "one by one")
            try:
                with before_reuse_pass(setting == "before"):
                    cpu_b: list[float] = []
                    t, r = validate_local(args.workers, tmp / f"validate-{setting.replace(' ', '-')}", cpu_b)
            finally:
                _validation.validate_columns = plain
            twin_rows[setting].append((r.n_configs / t, 1e3 * cpu_b[0] / r.n_configs))
            print(f"  round {k + 1}, {setting}: {r.n_configs / t:,.1f} configs/s on {args.workers} workers, "
                  f"CPU of all processes {1e3 * cpu_b[0] / r.n_configs:.2f} ms/config ({load()})")
    same = all(read_results(tmp / "validate-now").equals(read_results(tmp / f"validate-{x.replace(' ', '-')}"))
               for x in settings[:2])
    best_rate = {x: max(v for v, _ in twin_rows[x]) for x in settings}
    best_cpu = {x: min(c for _, c in twin_rows[x]) for x in settings}
    med_cpu = {x: float(np.median([c for _, c in twin_rows[x]])) for x in settings}
    print(f"validate depth (issue 12 goal 3: >= 800 configs/s on 2 workers), best of {args.rounds}: "
          + ", ".join(f"{x} {best_rate[x]:,.1f}" for x in settings) + " configs/s; CPU ms/config best "
          + ", ".join(f"{x} {best_cpu[x]:.2f}" for x in settings) + " (median "
          + ", ".join(f"{med_cpu[x]:.2f}" for x in settings) + f"); now / before {best_cpu['now'] / best_cpu['before']:.2f} "
          f"(best), {med_cpu['now'] / med_cpu['before']:.2f} (median); {2e3 / best_cpu['now']:,.0f} configs/s if both "
          f"cores were ours; results identical: {same} ({load()})")

    # 5. validate on a dask LocalCluster (2 workers) against the local executor (2 workers), interleaved:
    #    the target is within 10 % of each other; each round's pair ran under the same load.
    #    Each round starts its own cluster after the local run, so no idle cluster shares the cores with the
    #    local pool (with one alive beside it, the local runs of one benchmark measured 1.5-2x slower than
    #    Dask's; the cause was not isolated), and times its second, warm run (the first pays the workers'
    #    imports: fresh processes, where forked local workers inherit them)
    if not args.no_dask:
        def validate_dask(ex, cpu: list | None = None):
            before = tree_cpu()
            t1 = time.perf_counter()
            r = run_study(load_study(v_file), tmp / "validate-dask", executor=ex, overwrite=True)
            t = time.perf_counter() - t1
            if cpu is not None:
                cpu.append(cpu_since(before))
            return t, r

        pairs = []
        cpu_l: list[float] = []
        cpu_d: list[float] = []
        for k in range(args.rounds):
            t_l, _ = validate_local(args.workers, tmp / "validate-local", cpu_l)
            t0 = time.perf_counter()
            with DaskExecutor("local") as ex:
                t_start = time.perf_counter() - t0
                t_cold, _ = validate_dask(ex)
                t_d, r = validate_dask(ex, cpu_d)
            pairs.append((t_l, t_d))
            print(f"  round {k + 1}: local {r.n_configs / t_l:,.1f} configs/s, dask {r.n_configs / t_d:,.1f} "
                  f"configs/s (cluster started in {t_start:.1f} s and its first run {r.n_configs / t_cold:,.1f} "
                  f"configs/s, neither counted), dask / local time {t_d / t_l:.3f}; CPU of every process "
                  f"{1e3 * cpu_l[-1] / r.n_configs:.1f} vs {1e3 * cpu_d[-1] / r.n_configs:.1f} ms/config ({load()})")
        same = read_results(tmp / "validate-dask").equals(read_results(tmp / "validate-local"))
        t_l, t_d = min(p[0] for p in pairs), min(p[1] for p in pairs)
        ratios = sorted(d / loc for loc, d in pairs)
        print(f"validate, dask LocalCluster (2 workers) against local with {args.workers} workers, best of "
              f"{args.rounds} interleaved: dask {r.n_configs / t_d:,.1f} configs/s, local {r.n_configs / t_l:,.1f} "
              f"configs/s, dask / local time {t_d / t_l:.3f} (per round {', '.join(f'{x:.3f}' for x in ratios)}; "
              f"target within 10 %); CPU time of all processes (load-robust): dask / local "
              f"{min(cpu_d) / min(cpu_l):.3f} (best {1e3 * min(cpu_d) / r.n_configs:.1f} vs "
              f"{1e3 * min(cpu_l) / r.n_configs:.1f} ms/config); results identical: {same} ({load()})")
    import shutil

    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
