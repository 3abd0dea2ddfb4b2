"""validate_many's default pool: kept across calls, never serving code other than this process's.

Without ``pool=``, ``validate_many(workers=n)`` runs on a pool kept across
calls, forked again whenever what its workers were forked with changed
(``_code_state``: a rebound or patched function, class attribute or constant of
any physzeros module or of numpy, scipy and mujoco, a module imported since,
an array written into, the environment). The tests: a second call reuses the
workers and gives the serial results bit for bit; a patch is run by the next
call's workers (and its undoing too); the workers end when closed, when idle,
and a dead worker is replaced before a call.
"""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

import physzeros.validate.experiment as ex
from physzeros.algebra.modal import ModalModel
from physzeros.errors import ModelError
from physzeros.validate import validate_many
from test_pipeline_speed import _validations_equal
from test_validate import random_chain


@pytest.fixture()
def chains():
    ex.close_default_pools()
    models = [random_chain(np.random.default_rng(s)) for s in range(6)]
    yield models, [f"c{s}" for s in range(6)]
    ex.close_default_pools()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_the_default_pool_is_kept_and_gives_the_serial_results(chains):
    models, names = chains
    serial = validate_many(models, names=names, periods=2.0)
    first = validate_many(models, names=names, periods=2.0, workers=2)
    pids = ex._DEFAULT.pids
    second = validate_many(models[:4], names=names[:4], periods=2.0, workers=2)
    assert len(pids) == 1 and ex._DEFAULT.pids == pids  # not forked again (this process is the 2nd worker)
    assert os.getpid() not in pids
    assert _validations_equal(first, serial) and _validations_equal(second, serial[:4])
    validate_many(models, names=names, periods=2.0, workers=3)  # another worker count: a pool of its own
    assert len(ex._DEFAULT.pids) == 1 + 2 and set(pids) <= set(ex._DEFAULT.pids)
    ex.close_default_pools()
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert ex._DEFAULT.pids == () and not any(_alive(p) for p in pids)


def test_a_patched_module_is_what_the_next_call_runs(chains, monkeypatch):
    models, names = chains
    validate_many(models, names=names, periods=2.0, workers=2)
    pids = ex._DEFAULT.pids

    def refuses(mjmodels, *, names, keep_undecided=False):
        raise ModelError("patched after the fork")

    monkeypatch.setattr(ex, "analyze_many", refuses)
    with pytest.raises(ModelError, match="patched after the fork"):  # the workers run the patch
        validate_many(models, names=names, periods=2.0, workers=2)
    assert not set(ex._DEFAULT.pids) & set(pids)
    monkeypatch.undo()
    again = validate_many(models, names=names, periods=2.0, workers=2)  # and its undoing
    assert _validations_equal(again, validate_many(models, names=names, periods=2.0))


@pytest.mark.parametrize("patch", ["class attribute", "constant", "array written into", "environment",
                                   "module imported", "memo entry rebound", "LAPACK routine", "MuJoCo callback",
                                   "builtin bound", "keyword defaults", "list item"])
def test_each_kind_of_change_forks_the_workers_again(chains, monkeypatch, patch):
    import physzeros.physics.linearize as lz

    models, names = chains
    import physzeros.identify.fit as fit

    monkeypatch.setattr(lz, "_PROBE", np.zeros(3), raising=False)
    monkeypatch.setattr(lz, "__all__", list(lz.__all__))  # (a copy, for the "list item" patch to write into)
    monkeypatch.setitem(fit._EYES, 10_000, np.eye(2))  # a memo's entry, there when the workers fork
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    pids = ex._DEFAULT.pids
    # what a warning issued from the module leaves in it is not code
    monkeypatch.setitem(vars(lz), "__warningregistry__", {"version": 0, ("a warning", UserWarning, 1): True})
    # nor is a memo's new entry (a value its module computes from the key: a worker computes the same)
    monkeypatch.setitem(fit._EYES, 10_001, np.eye(2))
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    assert ex._DEFAULT.pids == pids  # nothing changed: kept
    if patch == "class attribute":
        real = ModalModel.minimal
        monkeypatch.setattr(ModalModel, "minimal", lambda self, **kw: real(self, **kw))  # a wrapper: other code
    elif patch == "constant":
        monkeypatch.setattr(lz, "LINEARITY_RTOL", 2e-9)
    elif patch == "array written into":
        lz._PROBE[1] = 1.0
    elif patch == "environment":
        monkeypatch.setenv("PHYSZEROS_PROBE", "1")
    elif patch == "builtin bound":  # every module's __builtins__ is one dict, whose entries the state holds once
        import builtins

        monkeypatch.setattr(builtins, "_physzeros_probe", 1, raising=False)
    elif patch == "keyword defaults":  # a function's defaults, the function itself bound as it was
        monkeypatch.setattr(lz.linearize_many, "__kwdefaults__", dict(lz.linearize_many.__kwdefaults__))
    elif patch == "list item":  # an item of a module's list (the copy bound below), the list bound as it was
        lz.__all__[0] = "".join(lz.__all__[0])  # an equal string, another object
    elif patch == "memo entry rebound":  # an entry the workers were forked with, another object now
        monkeypatch.setitem(fit._EYES, 10_000, np.eye(2))
    elif patch == "LAPACK routine":  # looked up in scipy.linalg.lapack at each call (the identifier's, the modal's)
        import scipy.linalg.lapack as lapack

        real_gelsd = lapack.dgelsd
        monkeypatch.setattr(lapack, "dgelsd", lambda *a, **k: real_gelsd(*a, **k))
    elif patch == "MuJoCo callback":  # a global of MuJoCo's C library, not of a module: read into the state
        import mujoco

        mujoco.set_mjcb_passive(lambda m, d: None)
        try:  # the workers see it as this process does (MuJoCo's batch refuses a Python callback, in both)
            with pytest.raises(ValueError, match="C callbacks") as serial:
                validate_many(models[:2], names=names[:2], periods=2.0)
            with pytest.raises(ValueError, match="C callbacks") as pooled:
                validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
            assert str(pooled.value) == str(serial.value) and not set(ex._DEFAULT.pids) & set(pids)
        finally:
            mujoco.set_mjcb_passive(None)
        return
    else:
        import sys
        import types

        monkeypatch.setitem(sys.modules, "physzeros._probe", types.ModuleType("physzeros._probe"))
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    assert ex._DEFAULT.pids and not set(ex._DEFAULT.pids) & set(pids)


def test_a_glance_tells_an_unchanged_state_without_the_walk_and_agrees_with_it(chains, monkeypatch):
    """The lease reads the glance (``_Glance``: the places the state's walk read, compared in C) and walks
    only when it sees a change: a call with nothing changed walks not at all, and whenever the glance says
    nothing changed, a walk finds the same state."""
    import physzeros.physics.linearize as lz

    models, names = chains
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)  # (the fork's imports: glanced anew)
    values, objects, _, glance = ex._DEFAULT._held[2]
    assert glance.unchanged() and ex._same_state((values, objects), ex._code_state())
    pids = ex._DEFAULT.pids
    for _ in range(3):
        validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    # a walk in the lease would have held a new glance (the same code: glanced anew; another: forked again)
    assert ex._DEFAULT._held[2][3] is glance and ex._DEFAULT.pids == pids
    # each change the walk sees, the glance sees too (the parametrised kinds above fork again through it)
    monkeypatch.setattr(lz, "LINEARITY_RTOL", lz.LINEARITY_RTOL * 2)
    assert not glance.unchanged() and not ex._same_state((values, objects), ex._code_state())


@pytest.mark.parametrize("change", ["an equal dict key, another object", "a large dict shrunk to the walk's size",
                                    "a large list shrunk to the walk's size", "a module bound where None was"])
def test_the_glance_sees_each_change_the_walk_sees(monkeypatch, change):
    """Changes the walk (``_code_state`` + ``_same_state``) sees in places the glance once did not watch: a
    dict's key (the walk holds the keys themselves), a dict or list it left for its size (opened once it
    shrinks to ``_OPEN_ITEMS``), a watched name ``sys.modules`` binds to None (skipped; walked once a module)."""
    import sys
    import types

    import physzeros.physics.linearize as lz

    if change == "an equal dict key, another object":
        monkeypatch.setattr(lz, "_PROBE", {"".join(["ab", "c"]): 1}, raising=False)
    elif change == "a large dict shrunk to the walk's size":
        monkeypatch.setattr(lz, "_PROBE", dict.fromkeys(range(ex._OPEN_ITEMS + 1)), raising=False)
    elif change == "a large list shrunk to the walk's size":
        monkeypatch.setattr(lz, "_PROBE", [0] * (ex._OPEN_ITEMS + 1), raising=False)
    else:
        monkeypatch.setitem(sys.modules, "physzeros._probe", None)
    glance = ex._Glance()
    held = ex._code_state(glance)
    assert glance.unchanged() and ex._same_state(held, ex._code_state())  # nothing changed yet
    if change == "an equal dict key, another object":
        del lz._PROBE["abc"]
        lz._PROBE["".join(["a", "bc"])] = 1  # equal to the key it replaces, the same value: the dict compares equal
    elif change.startswith("a large"):
        lz._PROBE.pop(ex._OPEN_ITEMS)
    else:
        sys.modules["physzeros._probe"] = types.ModuleType("physzeros._probe")
    assert not ex._same_state(held, ex._code_state())  # what the walk says
    assert not glance.unchanged()  # and so must the glance (True here: the lease would serve the old workers)

def test_the_glance_holds_what_the_walk_read_not_what_came_after(monkeypatch):
    """A name another thread rebinds while the walk runs, after the walk read its module: the walk's state holds
    the old binding, so the glance's "then" must too (read again at the walk's end, it held the new one, and
    said "unchanged" of a state the walk does not hold). The rebinding is made from the glance's own hook,
    right after the walk read the module: where another thread's would land."""
    import physzeros.physics.linearize as lz

    old = lz.LINEARITY_RTOL

    class Racy(ex._Glance):
        def mapping(self, m, *args, **kwargs):
            super().mapping(m, *args, **kwargs)
            if m is vars(lz) and lz.LINEARITY_RTOL == old:
                monkeypatch.setattr(lz, "LINEARITY_RTOL", old * 2)  # (another thread, meanwhile)

    glance = Racy()
    held = ex._code_state(glance)
    assert lz.LINEARITY_RTOL == old * 2 and not ex._same_state(held, ex._code_state())
    assert not glance.unchanged()


def test_validating_other_models_here_keeps_the_state(chains, monkeypatch):
    """A call validates a chunk in this process: what that leaves in the modules (caches of values computed from
    their keys: _MEMOS) must not read as other code, or every call with records of new lengths or shapes forked
    the workers again (the covariance's rounding floor per record length, ``fit._FLOOR2``, did)."""
    import physzeros.identify.fit as fit

    models, names = chains
    monkeypatch.setattr(fit, "_FLOOR2", {})  # (empty: the lengths of this test's records alone, whatever ran before)
    validate_many(models[:3], names=names[:3], periods=2.0)
    held, lengths = ex._code_state(), set(fit._FLOOR2)
    validate_many(models[3:], names=names[3:], periods=2.0)
    assert set(fit._FLOOR2) - lengths  # (records of lengths the first call had not made)
    assert ex._same_state(held, ex._code_state())


def test_idle_workers_end_and_a_dead_worker_is_replaced(chains, monkeypatch):
    models, names = chains
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    pids = ex._DEFAULT.pids
    os.kill(pids[0], signal.SIGKILL)
    deadline = time.monotonic() + 10
    while _alive(pids[0]) and time.monotonic() < deadline:
        time.sleep(0.02)
    serial = validate_many(models, names=names, periods=2.0)
    assert _validations_equal(validate_many(models, names=names, periods=2.0, workers=2), serial)
    assert not set(ex._DEFAULT.pids) & set(pids)
    monkeypatch.setattr(ex, "DEFAULT_POOL_IDLE", 0.2)
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    idle = ex._DEFAULT.pids
    deadline = time.monotonic() + 10
    while (ex._DEFAULT.pids or any(_alive(p) for p in idle)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ex._DEFAULT.pids == () and not any(_alive(p) for p in idle)


def test_one_watcher_thread_ends_idle_workers_and_calls_start_no_thread(chains, monkeypatch):
    """A call's end moves the idle deadline of one watcher thread (a thread started at each call's end cost
    its start on the call's critical path); the watcher ends the workers at the deadline, and itself."""
    import threading

    models, names = chains
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    watcher = ex._DEFAULT._watcher
    assert watcher is not None and watcher.is_alive()
    started = []
    real_start = threading.Thread.start
    monkeypatch.setattr(threading.Thread, "start", lambda self: started.append(self) or real_start(self))
    for _ in range(3):
        validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    assert started == [] and ex._DEFAULT._watcher is watcher
    monkeypatch.undo()
    pids = ex._DEFAULT.pids
    monkeypatch.setattr(ex, "DEFAULT_POOL_IDLE", 0.2)  # (the code changed: forked again; the sooner deadline wakes it)
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    idle = ex._DEFAULT.pids
    assert idle and not set(idle) & set(pids)
    deadline = time.monotonic() + 10
    while (ex._DEFAULT.pids or watcher.is_alive() or any(_alive(p) for p in idle)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ex._DEFAULT.pids == () and not watcher.is_alive() and not any(_alive(p) for p in idle + pids)


@pytest.mark.parametrize("idle", [0.0, 0.05])
def test_the_watcher_sleeps_while_a_call_runs(monkeypatch, idle):
    """While a call runs the watcher has no deadline: it sleeps until the call's end arms one. It once woke every
    DEFAULT_POOL_IDLE s meanwhile, which at 0 (end the workers at each call's end) was a busy loop for the whole
    call. A pool of its own, never submitted to: no worker forks."""
    import threading

    pools = ex._DefaultPools()
    waits = []

    class Counted(threading.Event):
        def wait(self, timeout=None):
            waits.append(timeout)
            return super().wait(timeout)

    pools._wake = Counted()
    monkeypatch.setattr(ex, "DEFAULT_POOL_IDLE", 0.05)
    try:
        with pools.lease(2):
            pass  # the watcher starts, to wake at the deadline 0.05 s on
        watcher = pools._watcher
        with pools.lease(2):  # the next call at once, running past that deadline
            monkeypatch.setattr(ex, "DEFAULT_POOL_IDLE", idle)
            time.sleep(0.4)
            during = len(waits)
        # a few waits (the start's, the deadline's); the busy loop made 10^5, a wake-up per idle time 8
        assert during <= 3, during
        deadline = time.monotonic() + 10  # the call's end arms the deadline: the watcher ends the pool, and itself
        while (pools.pids or watcher.is_alive() or pools._held) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not pools._held and not watcher.is_alive()
    finally:
        pools.close()


def test_a_call_running_on_a_retired_pool_finishes(chains, monkeypatch):
    # another thread's call forks the pool again (a patch in between): the call already on the old workers
    # finishes there, with the serial results, and the old workers end after it
    import concurrent.futures as cf

    import physzeros.physics.linearize as lz

    models, names = chains
    many = models * 6
    serial = validate_many(many, names=names * 6, periods=2.0)
    validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
    old = ex._DEFAULT.pids
    with cf.ThreadPoolExecutor(1) as t:
        running = t.submit(validate_many, many, names=names * 6, periods=2.0, workers=2)
        time.sleep(0.05)
        monkeypatch.setattr(lz, "LINEARITY_RTOL", lz.LINEARITY_RTOL * 1.0)  # another float object: other code
        other = validate_many(models, names=names, periods=2.0, workers=2)
        assert _validations_equal(running.result(), serial)
    assert _validations_equal(other, serial[:6])
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in old) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not any(_alive(p) for p in old) and not set(ex._DEFAULT.pids) & set(old)


def test_a_failed_call_leaves_no_chunk_running(chains, monkeypatch):
    # a chunk's error (or an interrupt) ends the call at once: the workers' chunks still running or queued are
    # ended with their workers (a later call would otherwise wait behind them), and the next call forks new ones.
    # workers=3: this process's chunk (c4, c5) and two forked workers', the first of which refuses
    models, names = chains
    real = ex.analyze_many
    here = os.getpid()

    def first_refuses(mjmodels, *, names, keep_undecided=False):
        if names[0] == "c0":
            raise ModelError("the first chunk refuses")
        if os.getpid() != here:
            time.sleep(30)  # the other worker's chunk: far longer than the test waits
        return real(mjmodels, names=names, keep_undecided=keep_undecided)

    monkeypatch.setattr(ex, "analyze_many", first_refuses)
    t0 = time.monotonic()
    with pytest.raises(ModelError, match="the first chunk refuses"):
        validate_many(models, names=names, periods=2.0, workers=3)
    pids = [p for p in ex._DEFAULT.pids]
    assert time.monotonic() - t0 < 20 and pids == []  # not waited for the sleeping chunk; the pool is dropped
    monkeypatch.undo()
    t0 = time.monotonic()
    again = validate_many(models, names=names, periods=2.0, workers=3)
    assert time.monotonic() - t0 < 20
    assert _validations_equal(again, validate_many(models, names=names, periods=2.0))


def test_an_interrupt_in_this_process_s_chunk_ends_the_workers_chunks(chains, monkeypatch):
    # Ctrl-C while this process validates its own chunk (the last): the workers' chunks, still running,
    # are ended with their workers, at once; the next call forks new ones and gives the serial results
    models, names = chains
    real = ex.analyze_many
    here = os.getpid()

    during: list = []

    def interrupted_here(mjmodels, *, names, keep_undecided=False):
        if os.getpid() == here:
            during.extend(ex._DEFAULT.pids)  # the call's workers, running their chunks now
            raise KeyboardInterrupt
        time.sleep(30)  # a worker's chunk: far longer than the test waits
        return real(mjmodels, names=names, keep_undecided=keep_undecided)

    monkeypatch.setattr(ex, "analyze_many", interrupted_here)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        validate_many(models, names=names, periods=2.0, workers=3)
    assert time.monotonic() - t0 < 20 and ex._DEFAULT.pids == () and len(during) == 2
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in during) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not any(_alive(p) for p in during)
    monkeypatch.undo()
    assert _validations_equal(validate_many(models, names=names, periods=2.0, workers=3),
                              validate_many(models, names=names, periods=2.0))


def test_this_process_validates_the_last_chunk_and_each_warning_comes_once(chains, monkeypatch):
    # workers=2: one forked worker takes the first half, this process the second; each chunk's warnings are
    # issued here once each, in the models' order, as workers=1 issues them
    import warnings

    models, names = chains
    real = ex.analyze_many

    def tells(mjmodels, *, names, keep_undecided=False):
        warnings.warn(f"{names[0]}..{names[-1]} in {os.getpid()}", UserWarning)
        return real(mjmodels, names=names, keep_undecided=keep_undecided)

    monkeypatch.setattr(ex, "analyze_many", tells)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pooled = validate_many(models, names=names, periods=2.0, workers=2)
    worker, = ex._DEFAULT.pids
    told = [str(w.message) for w in caught if " in " in str(w.message)]
    assert told == [f"c0..c2 in {worker}", f"c3..c5 in {os.getpid()}"]
    monkeypatch.undo()
    assert _validations_equal(pooled, validate_many(models, names=names, periods=2.0))


def test_a_call_from_another_thread_meanwhile_sends_all_its_chunks_to_the_workers(chains, monkeypatch):
    # while one thread's call validates its chunk here, another thread's call (warnings.catch_warnings is
    # process-wide) sends every chunk to the workers; both give the serial results
    import concurrent.futures as cf
    import threading

    models, names = chains
    real = ex.analyze_many
    inside, release = threading.Event(), threading.Event()
    here = os.getpid()
    where: list = []

    def held_here(mjmodels, *, names, keep_undecided=False):
        where.append((names[0], os.getpid() == here))
        if os.getpid() == here and names[0] == "c3":
            inside.set()
            release.wait(20)
        return real(mjmodels, names=names, keep_undecided=keep_undecided)

    serial = validate_many(models, names=names, periods=2.0)
    monkeypatch.setattr(ex, "analyze_many", held_here)
    with cf.ThreadPoolExecutor(1) as t:
        first = t.submit(validate_many, models, names=names, periods=2.0, workers=2)
        assert inside.wait(20)
        where.clear()
        second = validate_many(models[:2], names=names[:2], periods=2.0, workers=2)
        assert where == []  # none of it ran here (the worker's analyze_many reports nothing back to this list)
        release.set()
        assert _validations_equal(first.result(), serial)
    assert _validations_equal(second, serial[:2])


@pytest.mark.parametrize("first", ["workers=1", "workers=2"])
def test_a_workers_1_call_and_a_pooled_call_from_threads_never_validate_here_together(chains, monkeypatch, first):
    # warnings.catch_warnings is process-wide: two threads validating here at once restore each other's state
    # when their blocks end out of order, and every later warning of the process goes to a finished call's
    # list. A workers=1 call validates here too: a pooled call meanwhile sends all its chunks to the workers,
    # and a workers=1 call waits for a pooled call's own chunk. Each call's warnings then come once each, and
    # a warning after both calls reaches the caller.
    import threading
    import warnings

    models, names = chains
    real = ex.analyze_many
    ev = {k: threading.Event() for k in ("T1 in", "T1 go", "T2 in", "T2 go")}
    here = os.getpid()

    def held(mjmodels, *, names, keep_undecided=False):
        who = threading.current_thread().name
        if os.getpid() == here and who in ("T1", "T2"):
            ev[f"{who} in"].set()
            ev[f"{who} go"].wait(20)
        warnings.warn(f"analysed {names[0]}..{names[-1]}", UserWarning)
        return real(mjmodels, names=names, keep_undecided=keep_undecided)

    serial = validate_many(models, names=names, periods=2.0)
    monkeypatch.setattr(ex, "analyze_many", held)
    got: dict = {}
    t1 = threading.Thread(name="T1", target=lambda: got.__setitem__(1, validate_many(
        models[:2], names=names[:2], periods=2.0, workers=1)))
    t2 = threading.Thread(name="T2", target=lambda: got.__setitem__(2, validate_many(
        models, names=names, periods=2.0, workers=2)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if first == "workers=1":
            t1.start()
            assert ev["T1 in"].wait(20)
            t2.start()
            while not ev["T2 in"].is_set() and t2.is_alive():  # (the fault: its chunk here, beside T1's)
                time.sleep(0.01)
            ev["T1 go"].set()
            t1.join(30)
            ev["T2 go"].set()
            t2.join(30)
        else:
            t2.start()
            assert ev["T2 in"].wait(20)
            t1.start()
            ev["T1 in"].wait(0.5)  # (the fault: T1 validating here within this time, beside T2's chunk)
            ev["T2 go"].set()
            t2.join(30)
            ev["T1 go"].set()
            t1.join(30)
        warnings.warn("after both calls", UserWarning)
    told = sorted(str(w.message) for w in caught)
    assert told == sorted(["analysed c0..c1", "analysed c0..c2", "analysed c3..c5", "after both calls"])
    monkeypatch.undo()
    assert _validations_equal(got[1], serial[:2]) and _validations_equal(got[2], serial)


def test_a_forked_child_starts_with_the_here_lock_free():
    # a workers=1 call waits for _HERE: a child forked while another thread of the parent held it (that thread
    # does not exist in the child) would wait for ever
    import multiprocessing as mp
    import threading

    held, done = threading.Event(), threading.Event()

    def hold():
        with ex._HERE:
            held.set()
            done.wait(20)

    t = threading.Thread(target=hold)
    t.start()
    assert held.wait(20)
    try:
        ctx = mp.get_context("fork")
        q = ctx.SimpleQueue()
        p = ctx.Process(target=lambda: q.put(ex._HERE.acquire(timeout=5)))
        p.start()
        free = q.get()
        p.join(20)
    finally:
        done.set()
        t.join(20)
    assert free is True


def test_a_batch_left_in_garbage_here_is_freed_before_the_workers_fork(chains, monkeypatch):
    # a diverging batch of threads (nthread=2) whose error was kept in a frame is cyclic garbage: freed in a
    # forked worker, its thread pool joins threads that exist only here, and the worker aborts ("thread::join
    # failed", BrokenProcessPool) or waits for ever; the pool frees this process's garbage before it forks
    import gc
    import threading

    from physzeros.physics import simulate as sm
    from physzeros.physics.mjcf import MujocoWarning, load_model_string
    from test_linearize_scratch import _chains

    models, names = chains
    real = ex.analyze_many
    here = os.getpid()

    def collects(mjmodels, *, names, keep_undecided=False):
        if os.getpid() != here:
            gc.collect()  # a worker's collector, at once (it would run at some allocation anyway)
        return real(mjmodels, names=names, keep_undecided=keep_undecided)

    ms = [load_model_string(x) for x in _chains(2, 7)]
    ms[0].opt.timestep = 0.4  # RK4 far beyond its stable range: diverges
    u = np.random.default_rng(0).standard_normal(40)

    def refused():
        try:
            sm.simulate_models(ms, [u, u], nthread=2)
        except ModelError as exc:
            kept = exc  # a cycle: kept -> its traceback -> this frame -> kept
            assert kept is not None
        return None

    serial = validate_many(models[:2], names=names[:2], periods=2.0)
    monkeypatch.setattr(ex, "analyze_many", collects)
    pool = ex.ValidationPool(workers=2)
    done: list = []
    gc.disable()  # (so that no collection here frees the garbage before the fork by chance)
    try:
        with pytest.warns(MujocoWarning):
            refused()
        t = threading.Thread(target=lambda: done.append(validate_many(models[:2], names=names[:2], periods=2.0,
                                                                      pool=pool)), daemon=True)
        t.start()
        t.join(60)
    finally:
        gc.enable()
        if t.is_alive():
            pool._abandon()  # (a worker hung: end it, so that the call ends)
            t.join(20)
        pool.close()
    assert done and _validations_equal(done[0], serial)


def test_chunks_cover_the_models_once_and_this_process_takes_its_weighted_share():
    # contiguous, in order, none empty, for every size; from 10 models a chunk up this process's (the last)
    # is _CALLER_WEIGHT times a worker's, to the nearest model
    for n in range(1, 120):
        for count in range(1, min(n, 5) + 1):
            for here in (False, True):
                cs = ex._chunks(n, count, here=here)
                assert [c.start for c in cs] == [0] + [c.stop for c in cs[:-1]] and cs[-1].stop == n
                assert all(c.stop > c.start for c in cs), (n, count, here)
                sizes = [c.stop - c.start for c in cs]
                if here and n >= 10 * count:
                    share = n * ex._CALLER_WEIGHT / (count - 1 + ex._CALLER_WEIGHT)
                    assert abs(sizes[-1] - share) <= 1.0, (n, count, sizes)
                else:
                    assert max(sizes) - min(sizes) <= 1, (n, count, here, sizes)
    assert [c.stop - c.start for c in ex._chunks(200, 2, here=True)] == [98, 102]  # 200 x 1.04 / 2.04 = 102.0
