"""``physzeros verify --repair`` holds the folder's lock from its check through its recomputation (issue 13)."""

from __future__ import annotations

import os
import subprocess
import sys

from test_hardening import _HOLD, _flip_a_bit, env, one_error, run_cli, swept_twice

from physzeros.studies import sweep
from physzeros.studies.store import LOCK, FolderLock, chunk_path, verify_folder


def _folder_with_a_bad_chunk(tmp_path, capsys):
    study, out, ref = swept_twice(tmp_path, capsys)
    _flip_a_bit(chunk_path(out, 1))
    return study, out, ref


def test_a_sweep_started_during_the_repair_is_refused_naming_verify(tmp_path, capsys, monkeypatch):
    study, out, ref = _folder_with_a_bad_chunk(tmp_path, capsys)
    seen = {}
    real = sweep.run_study

    def second_sweep_then_repair(*args, **kwargs):
        # between verify's check and its recomputation: a real second process tries to sweep into the folder
        p = subprocess.run([sys.executable, "-m", "physzeros", "sweep", str(study), "-o", str(out), "--workers", "1",
                            "--quiet"], capture_output=True, text=True, env=env(), timeout=120)
        seen["code"], seen["err"] = p.returncode, p.stderr
        return real(*args, **kwargs)

    monkeypatch.setattr(sweep, "run_study", second_sweep_then_repair)
    status, text, _ = run_cli(capsys, "verify", out, "--repair", "--workers", "1")
    assert seen["code"] == 2, seen
    assert f"in use by another physzeros sweep (pid {os.getpid()} on " in one_error(seen["err"])
    assert status == 0 and "repaired: computed 1 chunks again" in text
    assert verify_folder(out).healthy and not (out / LOCK).exists()  # released at the end
    assert all(chunk_path(out, i).read_bytes() == chunk_path(ref, i).read_bytes() for i in range(5))


def test_repair_is_refused_while_another_process_holds_the_folder(tmp_path, capsys):
    _, out, _ = _folder_with_a_bad_chunk(tmp_path, capsys)
    before = chunk_path(out, 1).read_bytes()
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out), "30"], stdout=subprocess.PIPE, text=True, env=env())
    try:
        assert holder.stdout.readline().strip() == "held"
        status, _, err = run_cli(capsys, "verify", out, "--repair", "--workers", "1")
        assert status == 2 and f"in use by another physzeros sweep (pid {holder.pid} on " in one_error(err)
        assert chunk_path(out, 1).read_bytes() == before  # nothing recomputed under another's lock
    finally:
        holder.kill()
        holder.wait()


def test_a_lent_lock_is_taken_as_held_and_only_while_lent(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with FolderLock(out) as lock:
        with lock.lend():
            with FolderLock(out):  # the code verify calls: a no-op, the folder stays locked
                pass
            assert (out / LOCK).exists()
        try:
            FolderLock(out).acquire()
        except Exception as exc:  # not lent any more: a second lock in this process is refused again
            assert "in use by another physzeros sweep" in str(exc)
        else:
            raise AssertionError("a second lock was granted after lend() ended")
    assert not (out / LOCK).exists()
