"""The files of a sweep folder: chunk files, the manifest, resuming, reading back.

A folder written by :func:`physzeros.studies.sweep.run_study` holds

- ``OUT/_manifest.json``: the study's canonical hash, chunk size, number of
  chunks and configurations, the columns, whether the run completed and, once
  it has, the SHA-256 of every chunk file (``chunk_sha256``, by index);
- ``OUT/_chunks.jsonl``: while a run goes on, one line per chunk written
  (index, rows, SHA-256), appended as each lands;
- ``OUT/_lock.json``: while a run goes on, who holds the folder (pid, host,
  start time); an exclusive ``flock`` on it keeps a second run out
  (:class:`FolderLock`), and dies with its holder, so a killed run's lock is
  taken over by the next;
- ``OUT/_study.toml``: a copy of the study text (refreshed when only comments
  or formatting changed);
- ``OUT/chunk-000012.parquet``: the rows of chunk 12, written to a hidden
  temporary name and renamed with ``os.replace`` (:func:`write_chunk`), so a
  file that exists is complete, whichever process wrote it;
- ``OUT/_results.csv`` on request: every row, in configuration order.

Resuming trusts no chunk file on its name: one counts as done only when its
SHA-256 equals the one recorded when it was written; any other (a flipped bit,
a chunk copied over another, one written but not yet recorded when the run was
killed) is removed and computed again. :func:`verify_folder` checks a folder
the same way without changing it (``physzeros verify OUT``).

It is a Parquet dataset: ``pandas.read_parquet("OUT/")`` (or
``pyarrow.parquet.read_table``, ``polars.read_parquet("OUT/*.parquet")``)
reads every chunk in order, one row per configuration (files starting with
``_`` or ``.`` are skipped by those readers); :func:`read_results` does too,
and says which chunks are missing. :func:`prepare_out` finds the chunks an
earlier run of the same study left (and refuses a different study's folder).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from physzeros.studies.analytic import ChunkResult
from physzeros.errors import InputError, StudyError
from physzeros.studies.schema import Study

__all__ = [
    "MANIFEST",
    "RESULTS_VERSION",
    "CSV",
    "LOCK",
    "JOURNAL",
    "FolderLock",
    "FolderCheck",
    "ChunkReceipt",
    "file_sha256",
    "verify_folder",
    "read_manifest",
    "recorded_checksums",
    "chunk_path",
    "dictionary_columns",
    "write_chunk",
    "write_json",
    "manifest",
    "prepare_out",
    "write_csv",
    "read_results",
]

#: Name of the manifest file in an output folder.
MANIFEST = "_manifest.json"
_STUDY_COPY = "_study.toml"
#: Name of the CSV file of every row, on request.
CSV = "_results.csv"
#: Name of the lock file of a folder a run holds.
LOCK = "_lock.json"
#: Name of the journal of chunks written by a run not yet complete.
JOURNAL = "_chunks.jsonl"
#: What a row means, as this physzeros computes it: raised when a release changes the answer some rows
#: get (a new rule makes rows undecided, or corrects them). A folder written under another (one with
#: none: 1) is resumed by computing every chunk again, never by mixing two versions' rows, and
#: ``physzeros verify`` reports it stale. 2: the sweep's slow rows are analyze's own (relative degree,
#: rigid-body rule, tree residues), an undecided damped row has no zero summary, and the undamped
#: validate depth has a ``verdict`` column.
RESULTS_VERSION = 2
_COMPRESSION = "snappy"


def chunk_path(out: str | os.PathLike, index: int) -> Path:
    """``OUT/chunk-000012.parquet`` for chunk 12."""
    return Path(out) / f"chunk-{index:06d}.parquet"


def _write_atomic(path: Path, write, *, digest: bool = False) -> str | None:
    """``write(tmp)`` to a hidden name beside ``path``, then rename: a file that exists is complete.

    With ``digest`` the SHA-256 of what was written (read back before the
    rename), else None.
    """
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")
    try:
        write(tmp)
        h = file_sha256(tmp) if digest else None
        os.replace(tmp, path)
        return h
    finally:
        if tmp.exists():
            tmp.unlink()


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
    return h.hexdigest()


def write_json(path: Path, obj: dict) -> None:
    """``obj`` as indented, key-sorted JSON, written atomically."""
    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(obj, f, indent=2, sort_keys=True)
            f.write("\n")

    _write_atomic(path, w)


@dataclass(frozen=True)
class ChunkReceipt:
    """What writing one chunk file did: the small answer a worker sends back instead of the rows.

    Attributes
    ----------
    index : int
        Chunk index.
    rows : int
        Configurations in the chunk.
    columns : tuple of str
        The file's column names, in order.
    seconds : float, s
        Wall time computing the rows (:func:`physzeros.studies.analytic.evaluate_chunk`).
    mujoco_seconds, identify_seconds : float, s
        Of which inside MuJoCo, and identifying and comparing.
    write_seconds : float, s
        Wall time writing the Parquet file.
    sha256 : str
        SHA-256 (hex) of the file written (what resuming and verifying check).
    """

    index: int
    rows: int
    columns: tuple[str, ...]
    seconds: float
    mujoco_seconds: float
    identify_seconds: float
    write_seconds: float
    sha256: str = ""


def dictionary_columns(study: Study) -> list[str]:
    """Columns worth dictionary-encoding in Parquet: the grid parameters and the string columns.

    Trying dictionary encoding on every float column and falling back costs
    twice the write; the grid parameters have few distinct values.
    """
    return [p.name for p in study.parameters if not p.is_random] + ["paper_reason", "reasons", "identified_structure"]


def write_chunk(out: str | os.PathLike, study: Study, result: ChunkResult) -> ChunkReceipt:
    """Write ``result`` to :func:`chunk_path` atomically; a receipt of what was written.

    Parameters
    ----------
    out : path-like
        The output folder (it exists).
    study : Study
        The study the rows belong to (which columns to dictionary-encode).
    result : ChunkResult

    Returns
    -------
    ChunkReceipt
    """
    t0 = time.perf_counter()
    t = result.table
    wanted = dictionary_columns(study)
    dict_cols = [c for c in t.column_names if c in wanted or pa.types.is_dictionary(t.schema.field(c).type)]
    sha = _write_atomic(
        chunk_path(out, result.index),
        lambda tmp: pq.write_table(t, tmp, compression=_COMPRESSION, use_dictionary=dict_cols),
        digest=True,
    )
    return ChunkReceipt(index=result.index, rows=t.num_rows, columns=tuple(t.column_names), seconds=result.seconds,
                        mujoco_seconds=result.mujoco_seconds, identify_seconds=result.identify_seconds,
                        write_seconds=time.perf_counter() - t0, sha256=sha or "")


# --------------------------------------------------------------------------- the lock
_HELD: set[int] = set()  # file descriptors of the locks this process holds (a forked worker closes its copies)
_LENT: dict[str, "FolderLock"] = {}  # locks this process holds and lends to code it calls (FolderLock.lend)


def close_inherited_locks() -> None:
    """In a forked worker: close the copies of the parent's lock descriptors.

    A ``flock`` lasts while any descriptor of its open file is open; a worker
    that kept its copy would hold the folder after its parent died.
    """
    for fd in list(_HELD):
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD.clear()
    _LENT.clear()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


class FolderLock:
    """An exclusive lock on a sweep folder: one run at a time writes it.

    ``OUT/_lock.json`` names the holder (pid, host, start time); on POSIX an
    exclusive ``flock`` on that file is the lock itself, which the kernel
    drops when the holder dies, so the lock of a killed run is taken over by
    the next one without any guess about liveness. Elsewhere the file is
    created exclusively, and a file naming a dead process of this host is
    taken over.

    Use as ``with FolderLock(out): ...``. A second lock on the same folder is
    refused, in this process too, except while the holder lends it
    (:meth:`lend`): then the code it calls (a sweep run by ``verify --repair``)
    acquires it as a no-op, and the folder stays locked from the holder's
    check through that work.

    Raises
    ------
    StudyError
        On entry, when another run holds the folder; the message names it.
    """

    def __init__(self, out: str | os.PathLike):
        self.out = Path(out)
        self.path = self.out / LOCK
        self._fd: int | None = None
        self._borrowed = False
        self.took_over: dict | None = None

    def _key(self) -> str:
        return os.path.realpath(self.path)

    @contextlib.contextmanager
    def lend(self):
        """While in this block, a :class:`FolderLock` of the same folder in this process is this one (held)."""
        if self._fd is None:
            raise RuntimeError("lend() needs the lock held")
        key = self._key()
        _LENT[key] = self
        try:
            yield self
        finally:
            _LENT.pop(key, None)

    def _info(self) -> bytes:
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "argv": sys.argv[:8]}
        return (json.dumps(info) + "\n").encode()

    @staticmethod
    def _holder_text(raw: bytes) -> str:
        try:
            h = json.loads(raw.decode("utf-8"))
            return f"pid {h.get('pid')} on {h.get('host')}, started {h.get('started')}"
        except (ValueError, AttributeError):
            return "a holder that left no readable name"

    def _refuse(self, raw: bytes, extra: str = "") -> StudyError:
        return StudyError(
            f"{os.fspath(self.out)} is in use by another physzeros sweep ({self._holder_text(raw)}){extra}: "
            "wait for it to finish, or write to another -o"
        )

    def acquire(self) -> FolderLock:
        if self._key() in _LENT:  # held by this process and lent to us: nothing to take
            self._borrowed = True
            return self
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self._acquire_exclusive()
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EACCES):
                    os.close(fd)
                    raise StudyError(f"cannot lock {os.fspath(self.out)}: {exc.strerror} (the file system offers no "
                                     "locks): write the results to a local folder") from None
                raw = os.pread(fd, 4096, 0)
                os.close(fd)
                try:
                    pid = int(json.loads(raw.decode("utf-8")).get("pid"))
                    host = json.loads(raw.decode("utf-8")).get("host")
                except (ValueError, TypeError, AttributeError):
                    pid, host = None, None
                dead = pid is not None and host == socket.gethostname() and not _pid_alive(pid)
                raise self._refuse(raw, "; that process has ended but its worker processes still hold the folder, "
                                   "they exit within seconds" if dead else "") from None
            try:  # the file may have been removed (released) between open and flock: lock the one at the path
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        old = os.pread(fd, 4096, 0)
        try:
            self.took_over = json.loads(old.decode("utf-8", "replace")) if old.strip() else None
        except ValueError:
            self.took_over = {"unreadable": old[:200].decode("utf-8", "replace")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, self._info(), 0)
        self._fd = fd
        _HELD.add(fd)
        return self

    def _acquire_exclusive(self) -> FolderLock:  # pragma: no cover - not POSIX
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                raw = self.path.read_bytes()
                try:
                    h = json.loads(raw.decode("utf-8"))
                    stale = h.get("host") == socket.gethostname() and not _pid_alive(int(h.get("pid")))
                except (ValueError, TypeError, AttributeError):
                    stale = False
                if not stale:
                    raise self._refuse(raw) from None
                self.path.unlink(missing_ok=True)
                continue
            os.write(fd, self._info())
            self._fd = fd
            return self
        raise self._refuse(b"")

    def release(self) -> None:
        if self._borrowed:
            self._borrowed = False
            return
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)  # before the unlock: a waiting opener then retries on a fresh file
        finally:
            _HELD.discard(self._fd)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


# --------------------------------------------------------------------------- resuming
def _ours(out: Path) -> list[Path]:
    """Files a sweep writes in ``out`` (what --overwrite removes)."""
    names = [MANIFEST, _STUDY_COPY, CSV, JOURNAL]
    files = [out / n for n in names if (out / n).exists()]
    files += sorted(out.glob("chunk-*.parquet")) + sorted(out.glob(".chunk-*.tmp-*")) + sorted(out.glob(f".{MANIFEST}.tmp-*"))
    return files


def manifest(study: Study, columns: list[str] | None, complete: bool, checksums: list[str] | None = None) -> dict:
    """The content of ``OUT/_manifest.json`` for ``study`` (``columns`` None until a chunk is written;
    ``checksums``, the SHA-256 of every chunk file by index, once complete)."""
    return {
        "format": "physzeros-sweep",
        "results_version": RESULTS_VERSION,
        "study_hash": study.hash,
        "study_name": study.name,
        "study_source": study.source,
        "study_path": os.path.abspath(study.source) if os.path.isfile(study.source) else None,
        "depth": study.depth,
        "chunk_size": study.chunk_size,
        "n_chunks": study.n_chunks,
        "n_configs": study.n_configs,
        "parameters": [p.name for p in study.parameters],
        "columns": columns,
        "complete": complete,
        "chunk_sha256": checksums,
        "read_with": "pandas.read_parquet(folder) reads every chunk-*.parquet in configuration order",
        "verify_with": "physzeros verify FOLDER",
    }


def _results_version(man: dict) -> object:
    """The results version a manifest was written under (1: before manifests said)."""
    return man.get("results_version", 1)


def recorded_checksums(out: Path, man: dict | None = None) -> dict[int, str]:
    """SHA-256 of each chunk as recorded when it was written: the manifest's list, then the journal's lines."""
    rec: dict[int, str] = {}
    if man is None:
        try:
            man = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            man = {}
    sums = man.get("chunk_sha256") if isinstance(man, dict) else None
    if isinstance(sums, list):
        rec.update({i: h for i, h in enumerate(sums) if isinstance(h, str)})
    try:
        lines = (out / JOURNAL).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        lines = []
    for line in lines:
        try:
            e = json.loads(line)
            rec[int(e["chunk"])] = str(e["sha256"])
        except (ValueError, KeyError, TypeError):
            continue  # a line cut by a kill: that chunk is simply not recorded
    return rec


class Journal:
    """Appends one line per chunk written to ``OUT/_chunks.jsonl`` (the lock holder only)."""

    def __init__(self, out: Path, entries: dict[int, str]):
        self.path = out / JOURNAL
        self.sums = dict(entries)
        text = "".join(json.dumps({"chunk": i, "sha256": h}) + "\n" for i, h in sorted(entries.items()))
        _write_atomic(self.path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
        self._f = open(self.path, "a", encoding="utf-8")

    def add(self, receipt: ChunkReceipt) -> None:
        self.sums[receipt.index] = receipt.sha256
        self._f.write(json.dumps({"chunk": receipt.index, "rows": receipt.rows, "sha256": receipt.sha256}) + "\n")
        self._f.flush()

    def close(self, *, remove: bool = False) -> None:
        self._f.close()
        if remove:
            self.path.unlink(missing_ok=True)


def prepare_out(study: Study, out: Path, *, overwrite: bool) -> dict[int, str]:
    """Check the output folder (``out`` exists and the caller holds its :class:`FolderLock`);
    the chunks already done, with their SHA-256.

    Removes temporary files a killed run left, and every chunk file that is
    not a chunk of ``study`` whose SHA-256 equals the one recorded when it
    was written; writes the manifest (``complete`` false unless every chunk is
    done) and the study copy when it is new, changed (comments only: the hash
    is equal) or ``overwrite``.

    Raises
    ------
    StudyError
        ``out`` holds a different study, or holds chunk files without a manifest.
    """
    man_path = out / MANIFEST
    man: dict = {}
    if overwrite:
        for p in _ours(out):
            p.unlink()
    elif man_path.exists():
        try:
            man = json.loads(man_path.read_text(encoding="utf-8"))
            if not isinstance(man, dict):
                raise ValueError
        except (OSError, ValueError):
            raise StudyError(f"{os.fspath(man_path)} is unreadable: use another -o or --overwrite") from None
        if man.get("study_hash") != study.hash:
            raise StudyError(
                f"{os.fspath(out)} holds results of a different study ({man.get('study_source')!r}, hash "
                f"{str(man.get('study_hash'))[:12]}; this study's is {study.hash[:12]}): the study, or a file it "
                "includes, changed since; use another -o or --overwrite"
            )
    elif any(out.glob("chunk-*.parquet")):
        raise StudyError(
            f"{os.fspath(out)} holds chunk files but no {MANIFEST}: it is not a physzeros sweep folder; "
            "use another -o or --overwrite"
        )
    for p in list(out.glob(".*.tmp-*")):  # left by a killed run
        p.unlink(missing_ok=True)
    # a folder of another results version: its chunks are another release's answers, computed again
    recorded = recorded_checksums(out, man) if man and _results_version(man) == RESULTS_VERSION else {}
    done: dict[int, str] = {}
    for p in out.glob("chunk-*.parquet"):
        try:
            i = int(p.stem.split("-")[1])
            study.chunk_bounds(i)
            if recorded.get(i) is not None and file_sha256(p) == recorded[i]:
                done[i] = recorded[i]
                continue
        except (ValueError, InputError, OSError):
            pass
        p.unlink()  # not a chunk of this study as it was written: computed again
    complete = len(done) == study.n_chunks
    columns = man.get("columns") if complete else None
    checksums = [done[i] for i in range(study.n_chunks)] if complete else None
    write_json(man_path, manifest(study, columns, complete, checksums))
    if os.path.isfile(study.source):
        text = Path(study.source).read_bytes()
        copy = out / _STUDY_COPY
        if not copy.is_file() or copy.read_bytes() != text:
            _write_atomic(copy, lambda tmp: tmp.write_bytes(text))
    return done


# --------------------------------------------------------------------------- verifying
@dataclass(frozen=True)
class FolderCheck:
    """What :func:`verify_folder` found in a sweep folder.

    Attributes
    ----------
    out : str
        The folder.
    study_hash, study_source : str
        From its manifest.
    n_chunks : int
        Chunks the study has.
    complete : bool
        The manifest says the run completed.
    ok : int
        Chunk files whose SHA-256 equals the recorded one.
    missing : tuple of int
        Chunks with no file.
    bad : tuple of int
        Files whose bytes differ from what was written (or that cannot be read).
    duplicated : tuple of (int, int)
        ``(chunk, other)``: the file of ``chunk`` holds the configurations of
        chunk ``other`` (a chunk copied over another); also listed in ``bad``.
    unrecorded : tuple of int
        Files with no recorded SHA-256 (written as a run was killed): not
        trusted, computed again on resume.
    extra : tuple of str
        Chunk files beyond the study's chunks.
    stale : bool
        Written under another :data:`RESULTS_VERSION` (an older physzeros): every chunk
        is computed again on resume or ``--repair``.
    problems : tuple of str
        One line per problem, for people.
    """

    out: str
    study_hash: str
    study_source: str
    n_chunks: int
    complete: bool
    ok: int
    missing: tuple[int, ...] = ()
    bad: tuple[int, ...] = ()
    duplicated: tuple[tuple[int, int], ...] = ()
    unrecorded: tuple[int, ...] = ()
    extra: tuple[str, ...] = ()
    stale: bool = False
    problems: tuple[str, ...] = field(default=())

    @property
    def healthy(self) -> bool:
        """Every chunk present and as written, by this results version, and nothing else."""
        return not (self.missing or self.bad or self.unrecorded or self.extra or self.stale)

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["duplicated"] = [list(x) for x in self.duplicated]
        d["healthy"] = self.healthy
        return d


def read_manifest(out: Path) -> dict:
    """The manifest of a sweep folder.

    Raises
    ------
    StudyError
        No folder, no manifest, or an unreadable one.
    """
    man_path = out / MANIFEST
    if not out.is_dir():
        raise StudyError(f"{os.fspath(out)!r} is not a folder: give a folder written by physzeros sweep")
    if not man_path.is_file():
        raise StudyError(f"{os.fspath(out)!r} is not a sweep folder: it has no {MANIFEST}")
    try:
        man = json.loads(man_path.read_text(encoding="utf-8"))
        if not isinstance(man, dict) or not isinstance(man.get("n_chunks"), int) or not isinstance(man.get("chunk_size"), int):
            raise ValueError
    except (OSError, ValueError, UnicodeDecodeError):
        raise StudyError(f"{os.fspath(man_path)} is unreadable or not a physzeros manifest") from None
    return man


def verify_folder(out: str | os.PathLike) -> FolderCheck:
    """Check every chunk file of a sweep folder against the SHA-256 recorded when it was written.

    Reads, changes nothing. A chunk file that fails is read (if it can be) to
    say whose configurations it holds.

    Raises
    ------
    StudyError
        Not a sweep folder (see :func:`read_manifest`).
    """
    out = Path(out)
    man = read_manifest(out)
    n, size = man["n_chunks"], man["chunk_size"]
    recorded = recorded_checksums(out, man)
    files: dict[int, Path] = {}
    extra = []
    for p in sorted(out.glob("chunk-*.parquet")):
        try:
            i = int(p.stem.split("-")[1])
        except (IndexError, ValueError):
            extra.append(p.name)
            continue
        if 0 <= i < n and p.name == chunk_path(out, i).name:
            files[i] = p
        else:
            extra.append(p.name)
    ok = 0
    missing: list[int] = []
    bad: list[int] = []
    unrecorded: list[int] = []
    dup: list[tuple[int, int]] = []
    problems: list[str] = []
    for i in range(n):
        found = files.get(i)
        if found is None:
            missing.append(i)
            continue
        p = found
        want = recorded.get(i)
        if want is None:
            unrecorded.append(i)
            problems.append(f"chunk {i}: {p.name} has no recorded checksum (written as a run was killed?)")
            continue
        try:
            got = file_sha256(p)
        except OSError as exc:
            got = f"unreadable ({exc.strerror or exc})"
        if got == want:
            ok += 1
            continue
        bad.append(i)
        detail = "its bytes differ from what was written"
        try:
            cfg = pq.read_table(p, columns=["config"])["config"].to_pylist()
            if cfg and isinstance(cfg[0], int) and cfg[0] // size != i:
                dup.append((i, cfg[0] // size))
                detail = f"it holds the configurations of chunk {cfg[0] // size} (a copy: duplicated there, missing here)"
        except (OSError, pa.ArrowException, KeyError):
            detail += " and it cannot be read as Parquet"
        problems.append(f"chunk {i}: {p.name}: {detail}")
    if missing:
        first = ", ".join(map(str, missing[:5])) + (", ..." if len(missing) > 5 else "")
        problems.insert(0, f"{len(missing)} of {n} chunks missing ({first})" + ("" if man.get("complete") else
                        ": the run did not finish; run the same sweep command again to resume"))
    problems += [f"{name}: not a chunk of this study" for name in extra]
    stale = _results_version(man) != RESULTS_VERSION
    if stale:
        problems.append(f"written under results version {_results_version(man)!r}; this physzeros computes version "
                        f"{RESULTS_VERSION}, whose answers differ on some rows: run the same sweep command again (or "
                        "verify --repair) to compute every chunk again")
    return FolderCheck(out=os.fspath(out), study_hash=str(man.get("study_hash")),
                       study_source=str(man.get("study_path") or man.get("study_source")),
                       n_chunks=n, complete=bool(man.get("complete")), ok=ok, missing=tuple(missing), bad=tuple(bad),
                       duplicated=tuple(dup), unrecorded=tuple(unrecorded), extra=tuple(extra), stale=stale,
                       problems=tuple(problems))


def _plain(table: pa.Table) -> pa.Table:
    """Dictionary columns decoded to strings (for CSV)."""
    cols = []
    for col in table.columns:
        cols.append(col.cast(pa.string()) if pa.types.is_dictionary(col.type) else col)
    return pa.table(cols, names=table.column_names)


def write_csv(out: Path, n_chunks: int, path: Path) -> None:
    """Every row of the chunk files of ``out``, in order, to the CSV file ``path`` (atomically)."""
    import pyarrow.csv as pcsv

    def w(tmp):
        writer = None
        try:
            for i in range(n_chunks):
                t = _plain(pq.read_table(chunk_path(out, i)))
                if writer is None:
                    writer = pcsv.CSVWriter(os.fspath(tmp), t.schema)
                writer.write_table(t)
        finally:
            if writer is not None:
                writer.close()

    _write_atomic(path, w)


def read_results(out: str | os.PathLike, *, columns: list[str] | None = None) -> pa.Table:
    """Every row of a complete sweep folder, in configuration order.

    Parameters
    ----------
    out : path-like
        A folder :func:`run_study` wrote.
    columns : list of str, optional
        Only these columns.

    Returns
    -------
    pyarrow.Table
        ``.to_pandas()`` for a DataFrame.

    Raises
    ------
    StudyError
        Not a sweep folder, or a chunk is missing (the run did not finish).
    """
    out = Path(out)
    man_path = out / MANIFEST
    if not man_path.is_file():
        raise StudyError(f"{os.fspath(out)!r} is not a sweep folder: it has no {MANIFEST}")
    man = json.loads(man_path.read_text(encoding="utf-8"))
    missing = [i for i in range(man["n_chunks"]) if not chunk_path(out, i).is_file()]
    if missing:
        raise StudyError(
            f"{os.fspath(out)} misses {len(missing)} of {man['n_chunks']} chunks (first: {missing[0]}): "
            "the run did not finish; run the same sweep command again to resume"
        )
    tables = [pq.read_table(chunk_path(out, i), columns=columns) for i in range(man["n_chunks"])]
    return pa.concat_tables(tables) if tables else pa.table({})
