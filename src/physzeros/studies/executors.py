"""Where the chunks of a sweep are computed: worker processes of this machine, or a Dask cluster.

An executor evaluates chunks (:func:`physzeros.studies.analytic.evaluate_chunk`, a pure
function of the study and the chunk's index) and has two ways to hand them
over:

- :meth:`~LocalExecutor.run_chunks` (what :func:`physzeros.studies.sweep.run_study`
  uses): the worker that computed a chunk also writes its file
  (:func:`physzeros.studies.store.write_chunk`, atomic) and sends back only a
  :class:`~physzeros.studies.store.ChunkReceipt` of a few hundred bytes. The rows
  never cross a process boundary and the writes run in parallel;
- :meth:`~LocalExecutor.map_chunks`: the rows come back as
  :class:`~physzeros.studies.analytic.ChunkResult` tables.

Both keep a window of ``2 * workers`` chunks in flight, so a study of a
million chunks never queues a million tasks, and yield as chunks complete
(not in index order). Inside a worker the BLAS libraries run on one thread
where a chunk calls them (not the closed-form chain path), and warnings are
silenced (a row's columns say what went wrong).

Measured on the benchmark's analytic study (``scripts/bench_sweep.py``, 2
cores), three things made a Dask LocalCluster as fast as the local pool:
workers that write their own chunks (the rows, ~11 MB a chunk, no longer go
through the scheduler and the client), glibc's dynamic mmap threshold kept on
in the workers (see :class:`DaskExecutor`), and the imports done before the
first chunk.
"""

from __future__ import annotations

import contextlib
import os
import re
import warnings
from collections.abc import Iterable, Iterator
from typing import Any

from physzeros.studies.analytic import ChunkResult, evaluate_chunk
from physzeros.studies.store import ChunkReceipt, close_inherited_locks, write_chunk
from physzeros.errors import InputError
from physzeros.cores import mp_context, one_blas_thread, watch_parent
from physzeros.studies.schema import ChainBase, Study

__all__ = ["LocalExecutor", "DaskExecutor"]


# --------------------------------------------------------------------------- tasks
def _uses_blas(study: Study) -> bool:
    """Whether a chunk of ``study`` calls BLAS: not the closed-form chain path (elementwise numpy only)."""
    return study.depth != "analytic" or not isinstance(study.base, ChainBase)


def _evaluate(study: Study, index: int, nthread: int = 1) -> ChunkResult:
    # Parallelism is across chunks: BLAS threads inside one only contend (physzeros.cores).
    # An analytic chunk of chains calls no BLAS at all: limit only where it matters
    with warnings.catch_warnings(), one_blas_thread if _uses_blas(study) else contextlib.nullcontext():
        warnings.simplefilter("ignore")
        return evaluate_chunk(study, index, nthread=nthread)


def _preload(depth: str = "analytic") -> None:
    """Import what a chunk of ``depth`` needs, before the first one: each worker otherwise pays it inside.

    pyarrow imports pandas (0.25 s) the first time it converts anything to an
    array; done in the parent before the pool forks, the workers inherit it.
    At depth "validate" also MuJoCo and the identifier, so that neither a
    forked worker nor a Dask worker (a fresh process) pays them inside its first
    chunk, where they would count as that chunk's compute time. (The
    identifier's recursions need no ``scipy.signal``, whose import took 0.7-2.5 s
    on the 2-core machine.)
    """
    import pyarrow as pa
    import pyarrow.parquet  # noqa: F401

    import physzeros.studies.analytic  # noqa: F401
    import physzeros.studies.store  # noqa: F401

    pa.array(["warm"], type=pa.string())
    if depth == "validate":
        import physzeros.studies.validation  # noqa: F401
    one_blas_thread.prepare()  # the BLAS controller, built once here rather than in each worker's first chunk


def _worker_init() -> None:
    """A local pool worker: no copy of the folder lock, and exit when the parent dies."""
    close_inherited_locks()
    watch_parent()


def _evaluate_and_write(study: Study, index: int, out: str) -> ChunkReceipt:
    return write_chunk(out, study, _evaluate(study, index))


def _windowed(submit, indices: Iterable[int], window: int, wait, first_completed) -> Iterator:
    """Results of ``submit(i)`` futures as they complete, at most ``window`` in flight."""
    pending = set()
    it = iter(indices)
    for i in it:
        pending.add(submit(i))
        if len(pending) >= window:
            break
    while pending:
        done, pending = wait(pending, return_when=first_completed)
        for fut in done:
            yield fut.result()
            nxt = next(it, None)
            if nxt is not None:
                pending.add(submit(nxt))


# --------------------------------------------------------------------------- local
class LocalExecutor:
    """Chunks on worker processes of this machine.

    Parameters
    ----------
    workers : int
        Worker processes; 0 (default) uses every CPU; 1 runs in the calling
        process (no pool).
    """

    def __init__(self, *, workers: int = 0):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise InputError(f"workers = {workers!r} is out of range: it must be an integer >= 0 (0: all CPUs)")
        self.workers = workers or (os.cpu_count() or 1)
        self._pool: Any = None  # a concurrent.futures.ProcessPoolExecutor once the first chunks need it

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def _map(self, fn, study: Study, indices: list[int], *args) -> Iterator:
        if self.workers == 1 or len(indices) <= 1:
            for i in indices:
                yield fn(study, i, *args)
            return
        import concurrent.futures as cf

        if self._pool is None:
            _preload(study.depth)
            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=mp_context(), initializer=_worker_init)
        yield from _windowed(lambda i: self._pool.submit(fn, study, i, *args), indices, 2 * self.workers, cf.wait,
                             cf.FIRST_COMPLETED)

    def map_chunks(self, study: Study, indices: Iterable[int]) -> Iterator[ChunkResult]:
        """Evaluate the chunks ``indices``; yields their rows as they complete."""
        return self._map(_evaluate, study, list(indices), 1)

    def run_chunks(self, study: Study, indices: Iterable[int], out: str | os.PathLike) -> Iterator[ChunkReceipt]:
        """Evaluate the chunks ``indices`` and write their files into the folder ``out`` (on the workers).

        Yields a receipt per chunk as it lands.
        """
        return self._map(_evaluate_and_write, study, list(indices), os.fspath(out))


# --------------------------------------------------------------------------- dask
#: Dask settings of the ``"local"`` cluster, whose workers share this machine's cores with nothing
#: to show a dashboard. The nanny's default MALLOC_TRIM_THRESHOLD_ switches glibc's dynamic mmap
#: threshold off: every temporary array of a chunk is then a fresh mmap whose pages fault in, and a
#: chunk computed 2.2x slower in a worker (measured). The other four are diagnostics' timers: the
#: event loop's blocked-tick check (every 20 ms by default), the workers' statistical profiler
#: (a stack sample every 10 ms), the system monitor (500 ms) and the memory monitor (100 ms). An
#: idle cluster of 2 spent 9-12 % of one core on them, 1.4 % with these values (2-core machine,
#: ``psutil`` CPU of every process over 8 s, three runs): CPU the chunks then lacked. The memory
#: monitor still ends a worker that outgrows its limit, within a second.
LOCAL_CLUSTER_CONFIG = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.admin.tick.interval": "1000ms",
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


_ADDRESS = re.compile(r"^(?:(?P<scheme>[a-z][a-z0-9+.-]*)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]+)/?$")


def _check_address(address) -> None:
    """Refuse, before any connection attempt, an address a scheduler cannot have."""
    hint = "give a scheduler address such as tcp://10.0.0.5:8786, or 'local' for a LocalCluster on this machine"
    if not isinstance(address, str):
        raise InputError(f"--dask {address!r} is not an address: {hint}")
    m = _ADDRESS.match(address.strip())
    if m is None:
        raise InputError(f"--dask {address!r} is not an address (SCHEME://HOST:PORT): {hint}")
    if m.group("scheme") not in (None, "tcp", "tls", "ucx", "ws", "wss"):
        raise InputError(f"--dask {address!r}: unknown protocol {m.group('scheme')!r}: use tcp://, tls://, ucx://, ws:// or wss://")
    port = int(m.group("port"))
    if not 1 <= port <= 65535:
        raise InputError(f"--dask {address!r}: port {port} is out of range: a port is 1 to 65535 (a scheduler's default is 8786)")


class DaskExecutor:
    """Chunks on a Dask cluster.

    Parameters
    ----------
    address : str
        A scheduler address for ``dask.distributed.Client``, or ``"local"``
        to start a ``LocalCluster`` of 2 single-threaded worker processes on
        127.0.0.1 (no dashboard), closed again by :meth:`close`.
    workers_write : bool, optional
        Whether the workers write the chunk files themselves in
        :meth:`run_chunks` (they then need the output folder at the same
        path, and only a receipt travels back), or send the rows to this
        process, which writes them. Default: True for ``"local"`` (same
        machine), False for a remote scheduler.

    Notes
    -----
    The study is scattered to every worker once per :meth:`run_chunks` or
    :meth:`map_chunks` call (an MJCF base travels inside it), and each task
    names it by key; the workers need physzeros installed.
    """

    def __init__(self, address: str, *, workers_write: bool | None = None):
        if address != "local":
            _check_address(address)
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise InputError(
                "--dask needs the distributed engine, an optional extra: install it with "
                "python3 -m pip install 'physzeros[dask]'"
            ) from None
        self._cluster = None
        try:
            if address == "local":
                import dask

                with dask.config.set(LOCAL_CLUSTER_CONFIG):
                    self._cluster = LocalCluster(
                        n_workers=2,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        worker_dashboard_address=None,
                        host="127.0.0.1",
                    )
                self.client = Client(self._cluster)
            else:
                self.client = Client(address, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            if self._cluster is not None:
                self._cluster.close()
            raise InputError(f"cannot reach the Dask scheduler {address!r}: {' '.join(str(exc).split())}") from None
        self.address = address
        self.client.run(_preload)
        self._preloaded = {"analytic"}
        self.workers_write = address == "local" if workers_write is None else bool(workers_write)
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Close the client (and the LocalCluster this executor started)."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def _map(self, fn, study: Study, indices: Iterable[int], *args) -> Iterator:
        from dask.distributed import as_completed

        it = iter(indices)
        first = next(it, None)
        if first is None:
            return
        if study.depth not in self._preloaded:
            self.client.run(_preload, study.depth)
            self._preloaded.add(study.depth)
        [remote] = self.client.scatter([study], broadcast=True, hash=False)
        tag = f"physzeros-{fn.__name__.strip('_')}-{study.hash[:12]}"

        def submit(i):
            return self.client.submit(fn, remote, i, *args, pure=False, key=f"{tag}-{i}")

        window = [submit(first)]
        for i in it:
            window.append(submit(i))
            if len(window) >= 2 * self.workers:
                break
        pending = as_completed(window)
        try:
            for fut in pending:
                result = fut.result()
                fut.release()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(submit(nxt))
                yield result
        finally:
            remote.release()

    def map_chunks(self, study: Study, indices: Iterable[int]) -> Iterator[ChunkResult]:
        """Evaluate the chunks ``indices`` on the cluster; yields their rows as they complete."""
        return self._map(_evaluate, study, indices, 1)

    def run_chunks(self, study: Study, indices: Iterable[int], out: str | os.PathLike) -> Iterator[ChunkReceipt]:
        """Evaluate the chunks ``indices`` and write their files into the folder ``out``.

        On the workers when :attr:`workers_write`, else in this process as the
        rows arrive. Yields a receipt per chunk as it lands.
        """
        if self.workers_write:
            return self._map(_evaluate_and_write, study, indices, os.fspath(out))
        return (write_chunk(out, study, res) for res in self.map_chunks(study, indices))
