"""Hardening of sweeps and the CLI (issue 13): each test provokes the failure it guards against.

Concurrent writers are two real processes, a corrupted chunk is a flipped bit
in a real file, an edited include is an edit of the included file, a full
disk is a write that fails part-way, and a killed sweep is a SIGKILL of a
real process whose workers are then looked for.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from physzeros.cli import main
from physzeros.errors import InputError, StudyError
from physzeros.studies import store
from physzeros.studies.schema import MjcfSource, ParsedStudy, load_study, parse_study, resolve_study
from physzeros.studies.store import JOURNAL, LOCK, MANIFEST, FolderLock, chunk_path, verify_folder
from physzeros.studies.sweep import Budget, LocalExecutor, check_budget, estimate, read_results, run_study

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

BASE = textwrap.dedent(
    """\
    [base]
    masses = [1.0, 2.0, 3.0]
    k12 = 10.0
    k23 = 20.0
    b = [1.0, 0.0, 0.0]
    c = [0.0, 0.0, 1.0]
    """
)
GRID = 'name = "g"\nchunk_size = 10\n' + BASE + "[vary]\nm2 = { linspace = [1.0, 3.0, 6] }\nc1 = { linspace = [-0.5, 0.5, 7] }\n"


def env() -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])}


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    status = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return status, cap.out, cap.err


def one_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert "Traceback" not in err
    return lines[0]


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------------ parse / resolve
def test_parse_is_pure_and_resolve_reports_the_same_errors(tmp_path):
    # parse_study of an MJCF base whose file does not exist: nothing is read, MuJoCo is not imported
    code = textwrap.dedent(
        """
        import sys
        from physzeros.studies.schema import parse_study
        p = parse_study('[base]\\nmjcf = "nowhere/m.xml"\\n[vary]\\nmass2 = [1.0, 2.0]\\n', source="m.toml")
        print(type(p).__name__, p.count, p.base.mjcf, "mujoco" in sys.modules)
        """
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env(), timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["ParsedStudy", "2", "nowhere/m.xml", "False"]
    parsed = parse_study('[base]\nmjcf = "nowhere/m.xml"\n', source="m.toml")
    assert isinstance(parsed, ParsedStudy) and isinstance(parsed.base, MjcfSource)
    with pytest.raises(StudyError, match=r"^m.toml:2: base.mjcf: MJCF file .*m.xml' does not exist"):
        resolve_study(parsed, base_dir=tmp_path)
    # a chain's unknown parameter is a name-resolution error, with its line, as before
    with pytest.raises(StudyError, match=r"^s.toml:8: vary.m7: unknown parameter 'm7'"):
        resolve_study(parse_study(BASE + "[vary]\nm7 = [1.0]\n", source="s.toml"))
    with pytest.raises(InputError, match="ParsedStudy"):
        resolve_study("name = 1")  # type: ignore[arg-type]


def test_bom_deep_nesting_and_huge_numbers_are_one_line_errors(tmp_path, capsys):
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + GRID.encode())
    assert load_study(bom).n_configs == 42  # a byte-order mark is not TOML: it is dropped
    assert parse_study("\ufeff" + GRID).count == 42
    deep = write(tmp_path / "deep.toml", "x = " + "[" * 5000 + "]" * 5000 + "\n")
    status, _, err = run_cli(capsys, "sweep", deep, "-o", tmp_path / "o")
    assert status == 2 and "nested too deeply" in one_error(err)
    for text, where, what in [
        (BASE + "[vary]\nm2 = [1e308, 1.0]\n", "vary.m2", "1e+308 kg"),
        (BASE.replace("k12 = 10.0", "k12 = 1e200"), "base.k12", "1e+200"),
        (BASE + "[vary]\nm2 = [" + "9" * 400 + "]\n", "vary.m2", "an integer of 400 digits"),
    ]:
        f = write(tmp_path / "x.toml", text)
        status, _, err = run_cli(capsys, "sweep", f, "-o", tmp_path / "o")
        line = one_error(err)
        assert status == 2 and where in line and what in line, line
    assert not (tmp_path / "o").exists()  # refused before the folder is made


# ------------------------------------------------------------------ sizes and the budget
def test_sizes_are_exact_and_budgets_are_refused_up_front(tmp_path, capsys):
    four = BASE + "[vary]\n" + "".join(f"{k} = {{ linspace = [1.0, 2.0, 65536] }}\n" for k in ("m1", "m2", "m3", "k12"))
    with pytest.raises(StudyError, match=r"18,446,744,073,709,551,616 configurations.*2\*\*63"):
        parse_study(four)  # 65536**4 = 2**64: exact, not an int64 wrapped to 0
    grid = BASE + "[vary]\nm1 = { linspace = [1.0, 2.0, 1000000] }\nm2 = { linspace = [1.0, 2.0, 1000000] }\n"
    s = resolve_study(parse_study(grid))
    assert s.n_configs == 10**12 and s.shape == (10**6, 10**6)  # nothing of 1e6 values was allocated for it
    e = estimate(s, workers=2)
    assert e.configs == 10**12 and e.chunks == -(-10**12 // 65536)
    f = write(tmp_path / "big.toml", grid)
    status, _, err = run_cli(capsys, "sweep", f, "-o", tmp_path / "o")
    line = one_error(err)
    assert status == 2 and "over the budget" in line and "1,000,000,000,000 configurations" in line and "--force" in line
    assert not (tmp_path / "o").exists()
    small = resolve_study(parse_study(GRID))
    with pytest.raises(StudyError, match="over the budget of 10 configurations"):
        check_budget(small, budget=Budget(configs=10))
    with LocalExecutor(workers=1) as ex:  # budget=None: what --force does
        assert run_study(small, tmp_path / "f", executor=ex, budget=None).n_configs == 42


# ------------------------------------------------------------------ the lock
_HOLD = textwrap.dedent(
    """
    import sys, time
    from physzeros.studies.store import FolderLock
    with FolderLock(sys.argv[1]):
        print("held", flush=True)
        time.sleep(float(sys.argv[2]))
    """
)


def test_a_second_run_is_refused_while_another_process_holds_the_folder(tmp_path, capsys):
    out = tmp_path / "out"
    study = write(tmp_path / "s.toml", GRID)
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out), "30"], stdout=subprocess.PIPE, text=True, env=env())
    out.mkdir()
    try:
        assert holder.stdout.readline().strip() == "held"
        status, _, err = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
        line = one_error(err)
        assert status == 2 and f"in use by another physzeros sweep (pid {holder.pid} on " in line and "started 20" in line
        assert sorted(p.name for p in out.iterdir()) == [LOCK]  # nothing written under another's lock
    finally:
        holder.kill()
        holder.wait()
    # the holder was killed: its lock went with it, and the next run takes the folder over
    status, _, _ = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    assert status == 0 and not (out / LOCK).exists() and verify_folder(out).healthy
    before = (out / MANIFEST).read_bytes()
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out), "30"], stdout=subprocess.PIPE, text=True, env=env())
    try:
        assert holder.stdout.readline().strip() == "held"
        for argv in (("sweep", study, "-o", out, "--workers", "1", "--quiet"), ("verify", out)):
            status, _, err = run_cli(capsys, *argv)
            assert status == 2 and "in use by another physzeros sweep" in one_error(err)
        assert (out / MANIFEST).read_bytes() == before
    finally:
        holder.kill()
        holder.wait()


def test_a_stale_lock_file_of_a_dead_process_is_taken_over(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK).write_text(json.dumps({"pid": dead.pid, "host": "h", "started": "2026-01-01T00:00:00"}))
    lock = FolderLock(out).acquire()
    try:
        assert lock.took_over["pid"] == dead.pid
        assert json.loads((out / LOCK).read_text())["pid"] == os.getpid()
        with pytest.raises(StudyError, match=f"pid {os.getpid()} on"):  # a second lock, even in this process
            FolderLock(out).acquire()
    finally:
        lock.release()
    assert not (out / LOCK).exists()


def test_two_sweeps_of_different_studies_into_one_new_folder_never_mix(tmp_path):
    a = write(tmp_path / "a.toml", 'name = "a"\nchunk_size = 2000\n' + BASE + "[vary]\ncount = 60000\nseed = 1\nm2 = { uniform = [1.0, 2.0] }\n")
    b = write(tmp_path / "b.toml", 'name = "b"\nchunk_size = 2000\n' + BASE + "[vary]\ncount = 60000\nseed = 2\nm2 = { uniform = [3.0, 4.0] }\n")
    out = tmp_path / "out"
    procs = [subprocess.Popen([sys.executable, "-m", "physzeros", "sweep", str(s), "-o", str(out), "--workers", "1", "--quiet"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env()) for s in (a, b)]
    results = [p.communicate(timeout=120) + (p.returncode,) for p in procs]
    codes = sorted(r[2] for r in results)
    assert codes == [0, 2], results  # one ran; the other was refused (in use, or a different study's folder)
    loser = next(r for r in results if r[2] == 2)
    assert ("in use by another physzeros sweep" in loser[1]) or ("different study" in loser[1]), loser[1]
    winner = load_study(a if results[0][2] == 0 else b)
    man = json.loads((out / MANIFEST).read_text())
    assert man["study_hash"] == winner.hash and man["complete"] and verify_folder(out).healthy
    got = read_results(out, columns=["m2"])["m2"].to_numpy()
    np.testing.assert_array_equal(got, winner.configurations(0, 60000)["m2"])  # every row the winner's


# ------------------------------------------------------------------ checksums, resume, verify
def _flip_a_bit(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))


def swept_twice(tmp_path: Path, capsys) -> tuple[Path, Path, Path]:
    """``(study, out, ref)``: the GRID study swept into two folders, ``ref`` kept as the reference bytes."""
    study = write(tmp_path / "s.toml", GRID)
    out, ref = tmp_path / "out", tmp_path / "ref"
    for o in (out, ref):
        assert main(["sweep", str(study), "-o", str(o), "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    return study, out, ref


def test_a_corrupted_or_copied_chunk_is_found_and_recomputed(tmp_path, capsys):
    study, out, ref = swept_twice(tmp_path, capsys)
    man = json.loads((out / MANIFEST).read_text())
    assert len(man["chunk_sha256"]) == 5 and not (out / JOURNAL).exists()
    _flip_a_bit(chunk_path(out, 1))
    chunk_path(out, 2).write_bytes(chunk_path(out, 3).read_bytes())  # a chunk copied over another
    status, text, _ = run_cli(capsys, "verify", out)
    assert status == 1 and "3 of 5 chunks as written" in text
    assert "chunk 2: chunk-000002.parquet: it holds the configurations of chunk 3" in text
    check = verify_folder(out)
    assert check.bad == (1, 2) and check.duplicated == ((2, 3),) and not check.healthy
    status, text, _ = run_cli(capsys, "verify", out, "--json")
    assert status == 1 and json.loads(text)["before"]["bad"] == [1, 2]
    # the sweep's resume trusts only checksums: both are computed again, bit-identical
    status, text, _ = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    assert status == 0 and "ran 2 chunks" in text and "3 chunks were done earlier" in text
    assert verify_folder(out).healthy
    for i in range(5):
        assert chunk_path(out, i).read_bytes() == chunk_path(ref, i).read_bytes()
    # verify --repair does the same from the folder alone (the manifest names the study file)
    chunk_path(out, 4).unlink()
    _flip_a_bit(chunk_path(out, 0))
    status, text, _ = run_cli(capsys, "verify", out, "--repair", "--workers", "1")
    assert status == 0 and "1 of 5 chunks missing" in text and "repaired: computed 2 chunks again" in text
    assert text.rstrip().endswith("5 of 5 chunks as written")
    assert all(chunk_path(out, i).read_bytes() == chunk_path(ref, i).read_bytes() for i in range(5))


def test_a_folder_of_another_results_version_is_computed_again_never_mixed(tmp_path, capsys):
    # a folder an older physzeros wrote (its manifest has no results_version, or another one) holds that
    # release's answers: verify calls it stale, and a resume computes every chunk again rather than
    # adding this release's rows to the old ones
    study = write(tmp_path / "s.toml", GRID)
    out = tmp_path / "out"
    assert main(["sweep", str(study), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    man = json.loads((out / MANIFEST).read_text())
    assert man["results_version"] == store.RESULTS_VERSION and verify_folder(out).healthy
    written = {i: chunk_path(out, i).stat().st_mtime_ns for i in range(5)}
    del man["results_version"]  # as the previous release wrote it
    (out / MANIFEST).write_text(json.dumps(man))
    check = verify_folder(out)
    assert check.stale and not check.healthy and check.ok == 5
    status, text, _ = run_cli(capsys, "verify", out)
    assert status == 1 and "written under results version 1" in text and "compute every chunk again" in text
    status, text, _ = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    assert status == 0 and "ran 5 chunks" in text, text
    assert all(chunk_path(out, i).stat().st_mtime_ns != written[i] for i in range(5))  # every one rewritten
    assert verify_folder(out).healthy
    # verify --repair does the same from the folder alone
    man = json.loads((out / MANIFEST).read_text())
    man["results_version"] = store.RESULTS_VERSION - 1
    (out / MANIFEST).write_text(json.dumps(man))
    status, text, _ = run_cli(capsys, "verify", out, "--repair", "--workers", "1")
    assert status == 0 and "repaired: computed 5 chunks again" in text and text.rstrip().endswith("5 of 5 chunks as written")


def test_verify_refuses_what_is_not_a_sweep_folder(tmp_path, capsys):
    status, _, err = run_cli(capsys, "verify", tmp_path)
    assert status == 2 and "is not a sweep folder: it has no _manifest.json" in one_error(err)
    status, _, err = run_cli(capsys, "verify", tmp_path / "none")
    assert status == 2 and "is not a folder" in one_error(err)


def test_an_injected_write_failure_leaves_only_whole_files_and_resumes(tmp_path, capsys, monkeypatch):
    study = write(tmp_path / "s.toml", GRID)
    out, ref = tmp_path / "out", tmp_path / "ref"
    with LocalExecutor(workers=1) as ex:
        run_study(load_study(study), ref, executor=ex)
    real = pq.write_table
    calls = []

    def full_disk(table, where, **kw):  # the third chunk's file is cut short: a disk that fills up
        calls.append(where)
        if len(calls) == 3:
            with open(where, "wb") as f:
                f.write(b"PAR1 truncated")
            raise OSError(errno.ENOSPC, "No space left on device", str(where))
        return real(table, where, **kw)

    monkeypatch.setattr(store.pq, "write_table", full_disk)
    status, _, err = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    assert status == 2 and "No space left on device" in one_error(err)
    names = sorted(p.name for p in out.iterdir())
    assert names == ["_chunks.jsonl", "_manifest.json", "_study.toml", "chunk-000000.parquet", "chunk-000001.parquet"]
    assert not json.loads((out / MANIFEST).read_text())["complete"]
    check = verify_folder(out)
    assert check.ok == 2 and check.missing == (2, 3, 4) and not check.bad  # what exists is whole and recorded
    monkeypatch.setattr(store.pq, "write_table", real)
    status, text, _ = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    assert status == 0 and "2 chunks were done earlier" in text
    assert all(chunk_path(out, i).read_bytes() == chunk_path(ref, i).read_bytes() for i in range(5))


# ------------------------------------------------------------------ identity: includes, comments
_PART = """<mujoco>
  <worldbody>
    <body name="mass1">
      <inertial pos="0 0 0" mass="{m1}" diaginertia="0.001 0.001 0.001" />
      <joint name="x1" type="slide" axis="1 0 0" />
    </body>
  </worldbody>
</mujoco>
"""


def _included_model(tmp_path: Path) -> Path:
    main_xml = (ROOT / "models" / "collocated.xml").read_text()
    start = main_xml.index('    <body name="mass1">')
    stop = main_xml.index('    <body name="mass2"')
    main_xml = main_xml[:start] + main_xml[stop:]
    main_xml = main_xml.replace("<worldbody>", '<include file="part.xml" />\n  <worldbody>')
    (tmp_path / "part.xml").write_text(_PART.format(m1="1"))
    return write(tmp_path / "main.xml", main_xml)


def test_an_edited_include_is_refused_and_a_comment_edit_refreshes_the_copy(tmp_path, capsys):
    _included_model(tmp_path)
    text = 'name = "inc"\n[base]\nmjcf = "main.xml"\n[vary]\nmass2 = [1.0, 2.0, 3.0]\n'
    study = write(tmp_path / "s.toml", text)
    out = tmp_path / "out"
    assert load_study(study).base.load().body_mass[1] == 1.0  # the included body is in the model
    status, _, _ = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    assert status == 0
    # a comment in the study and in the model: the same results, nothing to redo, the copy is fresh
    study.write_text("# tuned\n" + text)
    (tmp_path / "part.xml").write_text("<!-- a note -->\n" + _PART.format(m1="1"))
    status, text_out, _ = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    assert status == 0 and "1 chunks were done earlier" in text_out
    assert (out / "_study.toml").read_text() == study.read_text()
    # the included part changes a mass: the study is another one
    (tmp_path / "part.xml").write_text(_PART.format(m1="1.25"))
    status, _, err = run_cli(capsys, "sweep", study, "-o", out, "--workers", "1", "--quiet")
    line = one_error(err)
    assert status == 2 and "holds results of a different study" in line and "a file it includes" in line


# ------------------------------------------------------------------ killed sweeps leave no workers
def _children(pid: int) -> list[int]:
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if int(fields[1]) == pid:
                kids.append(int(d.name))
    return kids


def _running(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] not in "ZX"  # a zombie has exited (only its parent has not reaped it)


def assert_workers_exited(workers: list[int], what: str) -> None:
    """Wait for ``workers`` to notice their parent is gone; kill and fail on any still running."""
    deadline = time.monotonic() + 10  # a worker checks its parent every 0.5 s
    while any(_running(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    orphans = [w for w in workers if _running(w)]
    for w in orphans:
        os.kill(w, signal.SIGKILL)
    assert not orphans, f"{what} {orphans} outlived their killed parent"


def test_sigkill_of_a_sweep_leaves_no_orphaned_workers_and_resumes(tmp_path):
    study = write(tmp_path / "k.toml", 'name = "k"\nchunk_size = 2000\n' + BASE
                  + "[vary]\ncount = 400000\nseed = 3\nm2 = { uniform = [1.0, 2.0] }\nc1 = { uniform = [-1.0, 1.0] }\n")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "physzeros", "sweep", str(study), "-o", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env())
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while len(list(out.glob("chunk-*.parquet"))) < 2 or len(workers) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the sweep did not start its workers"
        workers = _children(proc.pid)
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert_workers_exited(workers, "workers")
    res = subprocess.run(cmd, capture_output=True, text=True, env=env(), timeout=120)
    assert res.returncode == 0, res.stderr  # the killed run's lock died with it
    assert verify_folder(out).healthy
    assert np.array_equal(read_results(out, columns=["config"])["config"].to_numpy(), np.arange(400000))


# ------------------------------------------------------------------ one line, no side effects
def test_warnings_print_as_one_line_without_source_paths(tmp_path, capsys, monkeypatch):
    import warnings

    import physzeros.cli.verify as verify_cli

    real = verify_cli.run

    def warn_then_run(args):
        warnings.warn("overflow encountered\n  in multiply", RuntimeWarning)
        warnings.warn("overflow encountered\n  in multiply", RuntimeWarning)  # said once
        return real(args)

    monkeypatch.setattr(verify_cli, "run", warn_then_run)
    status, _, err = run_cli(capsys, "verify", tmp_path)
    assert status == 2
    lines = err.strip().splitlines()
    assert lines[0] == "physzeros verify: warning: overflow encountered in multiply (RuntimeWarning)"
    assert len(lines) == 2 and lines[1].startswith("physzeros verify: error: ") and ".py" not in err


def test_memory_recursion_and_internal_errors_are_one_line(tmp_path, capsys, monkeypatch):
    import physzeros.cli.verify as verify_cli

    for exc, status_want, words in [(MemoryError(), 2, "out of memory"), (RecursionError(), 2, "nested too deeply"),
                                    (ZeroDivisionError("division by zero"), 3, "internal error: ZeroDivisionError")]:
        def boom(args, exc=exc):
            raise exc

        monkeypatch.setattr(verify_cli, "run", boom)
        status, _, err = run_cli(capsys, "verify", tmp_path)
        assert status == status_want and words in one_error(err)


def test_mujoco_warnings_are_captured_and_write_no_log_file(tmp_path):
    code = textwrap.dedent(
        """
        import warnings, mujoco
        from physzeros.physics.mjcf import MujocoWarning, load_model
        m = load_model(%r)
        d = mujoco.MjData(m)
        d.qvel[:] = 1e300
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            mujoco.mj_step(m, d)
        print([type(x.message).__name__ for x in w], [str(x.message)[:25] for x in w])
        """ % str(ROOT / "models" / "collocated.xml")
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env(), cwd=tmp_path, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "['MujocoWarning'] ['Nan, Inf or huge value in']"  # and no "WARNING:" line
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_spaces_then_garbage_is_not_called_empty(tmp_path, capsys):
    f = tmp_path / "m.xml"
    f.write_bytes(b" " * 5000 + b"\x00garbage<<")
    status, _, err = run_cli(capsys, "analyze", f)
    line = one_error(err)
    assert status == 2 and "is not valid MJCF" in line and "empty" not in line
    f.write_bytes(b" \n\t" * 3000)
    status, _, err = run_cli(capsys, "analyze", f)
    assert status == 2 and "is empty" in one_error(err)


@pytest.mark.parametrize("address, words", [
    ("not an address", "is not an address (SCHEME://HOST:PORT)"),
    ("tcp://127.0.0.1:99999", "port 99999 is out of range"),
    ("http://127.0.0.1:8786", "unknown protocol 'http'"),
])
def test_bad_dask_addresses_are_refused_at_once(tmp_path, capsys, address, words):
    study = write(tmp_path / "s.toml", GRID)
    t0 = time.perf_counter()
    status, _, err = run_cli(capsys, "sweep", study, "-o", tmp_path / "o", "--dask", address)
    assert status == 2 and words in one_error(err)
    assert time.perf_counter() - t0 < 5.0  # no 20 s connection attempt


@pytest.mark.parametrize("old, new, words", [
    ('mass="1.5"', 'mass="1e308"', "body 'mass2' has mass 1e+308 kg"),
    ('stiffness="120"', 'stiffness="inf"', "tendon 'spring12' has stiffness inf N/m"),
    ('<motor name="drive"', '<motor name="drive" gear="-1e200"', "actuator 'drive' has gear -1e+200"),
])
def test_overflowing_model_numbers_are_refused_when_loaded(tmp_path, capsys, old, new, words):
    # the linearisation multiplies two model numbers: beyond sqrt(max double) ~ 1.34e154 the
    # result is an infinity, so such a model is refused where it is loaded, naming the element
    text = (ROOT / "models" / "collocated.xml").read_text()
    assert old in text
    f = write(tmp_path / "m.xml", text.replace(old, new))
    status, _, err = run_cli(capsys, "analyze", f)
    line = err.strip().splitlines()[-1]
    assert status == 2 and words in line and "rescale the units" in line and "Traceback" not in err
    ok = write(tmp_path / "ok.xml", text.replace('mass="1.5"', 'mass="1e150"'))  # large, still finite when squared
    assert run_cli(capsys, "analyze", ok, "--json")[0] == 0


# ------------------------------------------------------------------ placement scans are bounded
@pytest.mark.parametrize("n", [3, 5])
@pytest.mark.parametrize("keep", [(False, False), (True, False), (False, True), (True, True)])
def test_placement_count_is_the_number_scanned(n, keep):
    from physzeros.algebra.placement import lambda_grid, scan_placements
    from physzeros.studies.placement import placement_count

    lambdas = lambda_grid(-0.5, 1.5, 5)  # 0 and 1 are in it: those levers are the point sensors
    rng = np.random.default_rng(n)
    M = np.diag(rng.uniform(1.0, 2.0, n))
    K = np.zeros((n, n))
    for i in range(n - 1):
        K[i:i + 2, i:i + 2] += rng.uniform(50.0, 150.0) * np.array([[1.0, -1.0], [-1.0, 1.0]])
    b = np.eye(n)[0] if keep[0] else None
    c = np.eye(n)[-1] if keep[1] else None
    got = len(scan_placements(M, K, lambdas=lambdas, b=b, c=c))
    assert placement_count(n, lambdas, keep_actuator=keep[0], keep_sensor=keep[1]) == got


def test_a_placement_scan_over_the_budget_is_refused_at_once(tmp_path, capsys):
    n = 50
    bodies = "".join(f'<body name="m{i}" pos="{i} 0 0"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>'
                     f'<joint name="x{i}" type="slide" axis="1 0 0"/></body>' for i in range(n))
    springs = "".join(f'<fixed name="k{i}" stiffness="100" springlength="0"><joint joint="x{i}" coef="-1"/>'
                      f'<joint joint="x{i + 1}" coef="1"/></fixed>' for i in range(n - 1))
    f = write(tmp_path / "c50.xml", f'<mujoco><option gravity="0 0 0"/><worldbody>{bodies}</worldbody><tendon>{springs}'
              '<fixed name="d" springlength="0"><joint joint="x0" coef="1"/></fixed></tendon>'
              '<actuator><motor name="drive" tendon="d"/></actuator><sensor><tendonpos tendon="d" name="s"/></sensor></mujoco>')
    t0 = time.perf_counter()
    status, _, err = run_cli(capsys, "placement", f)
    line = one_error(err)
    # 50 forces x (50 points + 1225 pairs + 49 x 19 levers) = 110,300 placements
    assert status == 2 and "has 110,300 placements" in line and "--keep-actuator" in line
    assert time.perf_counter() - t0 < 10.0  # refused before the scan (which would take minutes)
