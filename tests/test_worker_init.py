"""A ValidationPool worker's start (``experiment._worker_init``): what it inherited is frozen out of the
cyclic collector's reach, its youngest generation's threshold raised, what it makes itself is still
collected, and it still ends with its parent."""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np

import physzeros.validate.experiment as ex
from physzeros.validate import ValidationPool, validate_many
from test_pipeline_speed import _validations_equal
from test_validate import random_chain


def _frozen_and_collected() -> tuple[int, int, int, int]:
    """In a worker: objects frozen, what a full collection finds of a cycle made here, its pid and its
    youngest generation's threshold."""

    class Node:
        pass

    a, b = Node(), Node()
    a.other, b.other = b, a  # a cycle: only the collector frees it
    del a, b
    return gc.get_freeze_count(), gc.collect(), os.getpid(), gc.get_threshold()[0]


def test_a_worker_freezes_what_it_inherited_and_collects_its_own_cycles(monkeypatch):
    models = [random_chain(np.random.default_rng(s)) for s in range(4)]
    names = [f"c{s}" for s in range(4)]
    serial = validate_many(models, names=names, periods=2.0)
    counts, thresholds = {}, {}
    for on in (True, False):  # as shipped, then both twins
        monkeypatch.setattr(ex, "_FREEZE_INHERITED", on)
        monkeypatch.setattr(ex, "_WORKER_GEN0", 5000 if on else None)
        with ValidationPool(workers=2) as pool:
            frozen, collected, pid, gen0 = pool._executor().submit(_frozen_and_collected).result()
            assert pid in pool.pids
            assert _validations_equal(validate_many(models, names=names, periods=2.0, pool=pool), serial)
        counts[on], thresholds[on] = frozen, gen0
        assert collected >= 2  # the worker's own cycle (two Nodes and their dicts) was found and freed
    # frozen: at least the objects this process tracked when it forked the worker (modules, numpy, MuJoCo:
    # tens of thousands); the twin freezes none
    assert counts[True] > 10_000 and counts[False] == 0
    assert thresholds == {True: 5000, False: gc.get_threshold()[0]}  # the twin keeps this process's


def test_a_frozen_worker_still_ends_with_its_parent():
    # the parent, a child process of this test, forks a pool's worker and is killed: its worker must exit
    script = textwrap.dedent("""
        import sys, time
        from physzeros.validate.experiment import ValidationPool
        pool = ValidationPool(workers=2)
        pool._executor().submit(int).result()
        print(pool.pids[0], flush=True)
        time.sleep(60)
    """)
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    try:
        worker = int(parent.stdout.readline())
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(10)
        deadline = time.monotonic() + 10  # watch_parent looks every PARENT_CHECK_PERIOD s (well under 10)
        while time.monotonic() < deadline:
            try:
                os.kill(worker, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            os.kill(worker, signal.SIGKILL)
            raise AssertionError("the worker outlived its parent")
    finally:
        if parent.poll() is None:
            parent.kill()
