r"""Running a sweep study: configurations in chunks, on local processes or a Dask cluster, resumable.

A :class:`~physzeros.studies.schema.Study` is cut into chunks of ``chunk_size``
configurations. :func:`run_study` prepares the output folder, hands the
chunks not yet done to an executor and records the run; the pieces live in
modules of their own, and this module re-exports their public names:

- :mod:`physzeros.algebra.chain_modes`: the analytic core, frequencies and residues of
  a chunk of chains in closed form (:func:`chain_modes`), and its eigensolver
  twin (:func:`chain_modes_eigh`);
- :mod:`physzeros.studies.analytic`: the rows of one chunk, :func:`evaluate_chunk`
  (study, chunk index) -> :class:`ChunkResult`, a pure function of both, and
  the paper's view of them, :func:`paper_columns`;
- :mod:`physzeros.studies.validation`: the columns of depth "validate"
  (simulate, identify, compare);
- :mod:`physzeros.studies.executors`: :class:`LocalExecutor` (worker processes) and
  :class:`DaskExecutor`; their workers write the chunk files and send back a
  :class:`ChunkReceipt`;
- :mod:`physzeros.studies.store`: the folder, ``OUT/_manifest.json``,
  ``OUT/chunk-000012.parquet`` (atomic renames), resuming and
  :func:`read_results`.

The folder is a Parquet dataset: ``pandas.read_parquet("OUT/")`` reads every
chunk in order, one row per configuration. A run that is killed and started
again on the same folder skips the chunks that exist and whose SHA-256 equals
the one recorded when they were written; every chunk is a pure function of the
study and its index, so the resumed result is bit-identical to an
uninterrupted one. A different study on the same folder is refused, and so is
a second run while one holds the folder (:class:`~physzeros.studies.store.FolderLock`).
A study over the :class:`Budget` (configurations, chunks, estimated time or
disk) is refused before anything starts, with the :func:`estimate`.

The columns
-----------
``config`` (int64, 0-based index), one float64 column per varied parameter
(its name in the study), ``omega_1 .. omega_n`` (rad/s, ascending) and
``alpha_1 .. alpha_n`` (residues, 1/kg, not normalised), ``paper`` (bool: the
paper's system), ``sign_flipped``, ``alpha_u`` and ``alpha_v`` (normalised by
alpha_R), ``kappa``, ``eta``, ``structure`` ("CMP-CNMP", "MMP+RMP-RNMP",
"none", ...) and ``structure_code`` (int8 index into
:data:`physzeros.algebra.paper.STRUCTURES`; -1 where ``structure`` is null, undecided, or
names a structure no three-mass chain has, from an MJCF base of four or more masses), ``case`` ("a".."d"), ``panel``
("top"/"bottom"), ``alpha_v_break_away``, ``alpha_v_rejoin``,
``alpha_v_transition`` (NaN where none exists), ``margin_break_away``,
``margin_rejoin``, ``margin_transition`` (signed relative distances
:math:`(\alpha_v - v)/|v|`), ``margin`` and ``nearest`` (the smallest
:math:`|\cdot|` of those and its name), ``alternating_signs``,
``paper_reason`` (why not the paper's system, else null).
At depth "validate" also ``n_steps``, ``identified_modes``,
``identified_omega_1 ..``, ``identified_alpha_1 ..`` (NaN-padded),
``identified_structure``, ``identified_structure_code`` (-1 outside
STRUCTURES), ``fit_residual``, ``error_omega``, ``error_residue``,
``error_zeros``, ``structure_agrees``, ``near_boundary``, ``agree`` and
``reasons``.

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system" (Rath, Cui and Awtar, ASME Letters in Dynamic Systems and Control, 2021),
   docs/theory.md, sections 1, 3 and 4.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq

from physzeros.algebra.chain_modes import RIGID_RTOL, chain_modes, chain_modes_eigh
from physzeros.studies.analytic import STRUCTURE_NAMES, ChunkResult, evaluate_chunk, paper_columns
from physzeros.studies.store import (
    CSV,
    MANIFEST,
    ChunkReceipt,
    FolderLock,
    Journal,
    chunk_path,
    manifest,
    prepare_out,
    read_results,
    write_csv,
    write_json,
)
from physzeros.errors import InputError, StudyError
from physzeros.studies.executors import DaskExecutor, LocalExecutor
from physzeros.studies.schema import ChainBase, Study

__all__ = [
    "RIGID_RTOL",
    "STRUCTURE_NAMES",
    "MANIFEST",
    "ChunkResult",
    "ChunkReceipt",
    "SweepResult",
    "Budget",
    "DEFAULT_BUDGET",
    "RATES",
    "ROW_BYTES",
    "Estimate",
    "estimate",
    "check_budget",
    "LocalExecutor",
    "DaskExecutor",
    "chain_modes",
    "chain_modes_eigh",
    "paper_columns",
    "evaluate_chunk",
    "run_study",
    "read_results",
    "chunk_path",
]


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_study` did.

    Attributes
    ----------
    out : str
        The output folder (a Parquet dataset of chunk files).
    n_configs, n_chunks : int
        Of the study.
    chunks_run, chunks_skipped : int
        Computed now, and found complete from an earlier run.
    configs_run : int
        Configurations computed now.
    seconds : float, s
        Wall time of this run.
    compute_seconds, mujoco_seconds, identify_seconds : float, s
        Summed over the chunks computed now (on all workers).
    write_seconds : float, s
        Writing their Parquet files, summed likewise.
    csv : str or None
        The CSV file written, if asked for.
    """

    out: str
    n_configs: int
    n_chunks: int
    chunks_run: int
    chunks_skipped: int
    configs_run: int
    seconds: float
    compute_seconds: float
    mujoco_seconds: float
    identify_seconds: float
    write_seconds: float = 0.0
    csv: str | None = None

    @property
    def rate(self) -> float:
        """Configurations computed per second of wall time (configs/s)."""
        return self.configs_run / self.seconds if self.seconds > 0 else float("inf")

    @property
    def mujoco_share(self) -> float:
        """Fraction of the compute time spent inside MuJoCo."""
        return self.mujoco_seconds / self.compute_seconds if self.compute_seconds > 0 else 0.0

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["rate"] = self.rate
        d["mujoco_share"] = self.mujoco_share
        return d


# --------------------------------------------------------------------------- the budget
#: Configurations per second of one worker, by (depth, base kind): end-to-end rates on the 2-core
#: machine, rounded down (an estimate, not a promise). Chains: scripts/bench_sweep.py (1.7e6/s
#: analytic, 141/s validate); an MJCF base linearises each configuration through MuJoCo (73/s for
#: models/collocated.xml at a load average of 5, so about 150/s on an idle core). A damped study at
#: depth validate runs the damped pipeline (studies/validation_damped.py): 2-3 configurations/s.
RATES = {("analytic", "chain"): 1.5e6, ("analytic", "mjcf"): 150.0, ("validate", "chain"): 120.0,
         ("validate", "mjcf"): 80.0, ("validate damped", "chain"): 2.0, ("validate damped", "mjcf"): 2.0}
#: Bytes of Parquet per configuration, by depth (measured on chunks of random chains, rounded up).
ROW_BYTES = {"analytic": 260, "validate": 480, "validate damped": 900}


@dataclass(frozen=True)
class Budget:
    """The most a sweep may take without ``force``.

    Attributes
    ----------
    configs : int
        Configurations.
    chunks : int
        Chunk files (each is a file, a task and a line in the manifest).
    seconds : float, s
        Estimated wall time (:func:`estimate`).
    bytes : int
        Estimated size of the results on disk.
    """

    configs: int = 10**10
    chunks: int = 10**6
    seconds: float = 24 * 3600.0
    bytes: int = 100 * 2**30


#: What ``physzeros sweep`` runs without ``--force``.
DEFAULT_BUDGET = Budget()


@dataclass(frozen=True)
class Estimate:
    """What a study will take (:func:`estimate`).

    Attributes
    ----------
    configs, chunks : int
        Exact.
    seconds : float, s
        Wall time at :data:`RATES` per worker.
    bytes : int
        Parquet on disk at :data:`ROW_BYTES` per configuration.
    workers : int
    """

    configs: int
    chunks: int
    seconds: float
    bytes: int
    workers: int

    def describe(self) -> str:
        return (f"{self.configs:,} configurations in {self.chunks:,} chunks, about {_duration(self.seconds)} on "
                f"{self.workers} worker{'s' if self.workers != 1 else ''} and {_size(self.bytes)} on disk")


def _duration(s: float) -> str:
    for unit, n in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if s >= 2 * n:
            return f"{s / n:.3g} {unit}"
    return f"{s:.2g} s"


def _size(b: float) -> str:
    for unit, n in (("PB", 2**50), ("TB", 2**40), ("GB", 2**30), ("MB", 2**20), ("kB", 2**10)):
        if b >= n:
            return f"{b / n:.3g} {unit}"
    return f"{int(b)} B"


def estimate(study: Study, *, workers: int = 1) -> Estimate:
    """How long and how much disk ``study`` will take on ``workers`` workers (see :data:`RATES`)."""
    kind = "chain" if isinstance(study.base, ChainBase) else "mjcf"
    depth = "validate damped" if study.depth == "validate" and study.damped else study.depth
    w = max(1, int(workers))
    return Estimate(configs=study.n_configs, chunks=study.n_chunks, seconds=study.n_configs / (RATES[(depth, kind)] * w),
                    bytes=study.n_configs * ROW_BYTES[depth], workers=w)


def check_budget(study: Study, *, workers: int = 1, budget: Budget = DEFAULT_BUDGET) -> Estimate:
    """The :func:`estimate` of ``study``, or a refusal when it is over ``budget``.

    Raises
    ------
    StudyError
        One line with the estimate, what it exceeds, and ``--force``.
    """
    e = estimate(study, workers=workers)
    over = []
    if e.configs > budget.configs:
        over.append(f"{budget.configs:,} configurations")
    if e.chunks > budget.chunks:
        over.append(f"{budget.chunks:,} chunks")
    if e.seconds > budget.seconds:
        over.append(_duration(budget.seconds))
    if e.bytes > budget.bytes:
        over.append(f"{_size(budget.bytes)} on disk")
    if over:
        raise StudyError(
            f"study {study.name!r} is over the budget of {', '.join(over)}: it has {e.describe()}; "
            "vary fewer values (or raise chunk_size), or give --force to run it anyway"
        )
    return e


def run_study(
    study: Study,
    out: str | os.PathLike,
    *,
    executor: LocalExecutor | DaskExecutor | None = None,
    overwrite: bool = False,
    csv: bool = False,
    progress: Callable[[int, int], None] | None = None,
    budget: Budget | None = DEFAULT_BUDGET,
) -> SweepResult:
    """Run ``study`` into the folder ``out``, resuming what an earlier run of it left.

    Parameters
    ----------
    study : Study
    out : path-like
        Output folder, created if missing.
    executor : LocalExecutor or DaskExecutor, optional
        Where chunks are computed; default ``LocalExecutor()`` (all CPUs),
        closed at the end (one given by the caller is left open).
    overwrite : bool
        Remove a sweep's files from ``out`` first (a different study's
        results are otherwise refused).
    csv : bool
        Also write ``out/_results.csv`` with every row, in order.
    progress : callable(done, total), optional
        Called with configurations done so far (skipped chunks included) and
        the total, once at the start and after every chunk.
    budget : Budget or None
        Refuse, before anything is written, a study whose :func:`estimate`
        exceeds it (default :data:`DEFAULT_BUDGET`); None runs any study.

    Returns
    -------
    SweepResult

    Raises
    ------
    StudyError
        ``out`` holds a different study, is not a sweep folder, another run
        holds it (:class:`~physzeros.studies.store.FolderLock`), or the study
        is over ``budget``.
    """
    if not isinstance(study, Study):
        raise InputError(f"study must be a physzeros.studies.schema.Study (load_study), got {type(study).__name__}")
    t0 = time.perf_counter()
    own = executor is None
    ex = LocalExecutor() if executor is None else executor
    if budget is not None:
        check_budget(study, workers=ex.workers, budget=budget)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StudyError(f"output {os.fspath(out)!r} exists and is not a folder: give a folder with -o")
    out.mkdir(parents=True, exist_ok=True)
    with FolderLock(out):
        done = prepare_out(study, out, overwrite=overwrite)
        todo = [i for i in range(study.n_chunks) if i not in done]
        n_done = sum(study.chunk_bounds(i)[1] - study.chunk_bounds(i)[0] for i in done)
        if progress is not None:
            progress(n_done, study.n_configs)
        compute = mj = ident = write = 0.0
        configs = 0
        columns = None
        journal = Journal(out, done)
        try:
            for rec in ex.run_chunks(study, todo, out):
                journal.add(rec)
                compute += rec.seconds
                mj += rec.mujoco_seconds
                ident += rec.identify_seconds
                write += rec.write_seconds
                configs += rec.rows
                n_done += rec.rows
                columns = columns or list(rec.columns)
                if progress is not None:
                    progress(n_done, study.n_configs)
        finally:
            journal.close()
            if own:
                ex.close()
        if columns is None and study.n_chunks:
            columns = pq.read_schema(chunk_path(out, 0)).names
        checksums = [journal.sums[i] for i in range(study.n_chunks)]
        write_json(out / MANIFEST, manifest(study, columns, True, checksums))
        journal.close(remove=True)
        csv_path = None
        if csv:
            csv_path = os.fspath(out / CSV)
            write_csv(out, study.n_chunks, Path(csv_path))
    return SweepResult(
        out=os.fspath(out),
        n_configs=study.n_configs,
        n_chunks=study.n_chunks,
        chunks_run=len(todo),
        chunks_skipped=len(done),
        configs_run=configs,
        seconds=time.perf_counter() - t0,
        compute_seconds=compute,
        mujoco_seconds=mj,
        identify_seconds=ident,
        write_seconds=write,
        csv=csv_path,
    )
