"""BLAS on one thread around numerical work on small matrices.

The identifier's and a sweep chunk's matrices are a few hundred by a few tens:
there OpenBLAS's threads cost more than they give, and far more when the other
cores are busy (a QR of 480 x 34: 0.17 ms on one thread, 1.2 ms on two, 24 ms
on two with the other core loaded; measured on a 2-core machine).
"""

from __future__ import annotations

import threading

__all__ = ["OneBlasThread", "one_blas_thread"]


class OneBlasThread:
    """A context in which BLAS runs on one thread (threadpoolctl), re-entrant and thread-safe.

    The first of overlapping entries (any thread) limits BLAS, the last one
    out restores it; the controller is built once, on first use (~1 ms), and
    each entry then costs a few microseconds. Other Python threads using BLAS
    meanwhile also get one thread.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._depth = 0
        self._limiter = None
        self._controller = None

    def __enter__(self):
        with self._lock:
            if self._depth == 0:
                if self._controller is None:
                    from threadpoolctl import ThreadpoolController

                    self._controller = ThreadpoolController()
                self._limiter = self._controller.limit(limits=1, user_api="blas")
            self._depth += 1
        return self

    def __exit__(self, *exc):
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self._limiter.restore_original_limits()
                self._limiter = None
        return False


#: The process's guard: ``with one_blas_thread: ...``.
one_blas_thread = OneBlasThread()
