"""How physzeros uses the cores: BLAS on one thread, and worker processes.

Parallelism in physzeros is across records or chunks (worker processes), never
inside one. The identifier's and a sweep chunk's matrices are a few hundred by a few tens:
there OpenBLAS's threads cost more than they give, and far more when the other
cores are busy (a QR of 480 x 34: 0.17 ms on one thread, 1.2 ms on two, 24 ms
on two with the other core loaded; measured on a 2-core machine).
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["OneBlasThread", "one_blas_thread", "mp_context", "watch_parent", "PARENT_CHECK_PERIOD"]

#: Seconds between a worker's checks that its parent is alive (:func:`watch_parent`).
PARENT_CHECK_PERIOD = 0.5


class OneBlasThread:
    """A context in which BLAS runs on one thread (threadpoolctl), re-entrant and thread-safe.

    The first of overlapping entries (any thread) limits BLAS, the last one
    out restores it; the controller is built once, on first use (~1 ms), and
    each entry then costs a few microseconds (~9 us with two BLAS libraries to
    set and restore; ~1 us where every one of them is on one thread already, as
    under ``OPENBLAS_NUM_THREADS=1``: there is nothing to limit or restore).
    Other Python threads using BLAS meanwhile also get one thread.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._depth = 0
        self._limiter = None
        self._controller = None
        self._blas: list = []

    def prepare(self) -> "OneBlasThread":
        """Build the controller now (~20 ms the first time): in a parent before it forks its
        workers, which inherit it instead of each building its own inside its first task."""
        with self:
            pass
        return self

    def __enter__(self):
        with self._lock:
            if self._depth == 0:
                if self._controller is None:
                    from threadpoolctl import ThreadpoolController

                    self._controller = ThreadpoolController()
                    self._blas = [c for c in self._controller.lib_controllers if c.user_api == "blas"]
                # (each library's thread count read now: another caller may have changed it meanwhile)
                if all(c.num_threads == 1 for c in self._blas):
                    self._limiter = None
                else:
                    self._limiter = self._controller.limit(limits=1, user_api="blas")
            self._depth += 1
        return self

    def __exit__(self, *exc):
        with self._lock:
            self._depth -= 1
            if self._depth == 0 and self._limiter is not None:
                self._limiter.restore_original_limits()
                self._limiter = None
        return False


#: The process's guard: ``with one_blas_thread: ...``.
one_blas_thread = OneBlasThread()


def mp_context():
    """The multiprocessing context for worker pools: fork where the platform has it
    (workers start in milliseconds and need no importable ``__main__``), else spawn."""
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def watch_parent(period: float = PARENT_CHECK_PERIOD) -> threading.Thread:
    """In a worker process: exit as soon as the parent process dies.

    A pool's workers otherwise block forever on a queue whose other end died
    with a killed parent (``kill -9`` of a sweep left two orphans each time). A
    daemon thread compares ``os.getppid()`` with the parent at start every
    ``period`` seconds and ends the process (``os._exit``) when it changed.
    Portable, and unlike Linux's ``PR_SET_PDEATHSIG`` it does not fire when
    merely the thread that started the worker ends. Call it from the pool's
    initializer.
    """
    parent = os.getppid()

    def watch():
        while True:
            time.sleep(period)
            if os.getppid() != parent:
                os._exit(1)

    t = threading.Thread(target=watch, name="physzeros-parent-watch", daemon=True)
    t.start()
    return t
