"""``physzeros verify OUT [--repair]``: check a sweep folder's chunk files against their checksums.

Every chunk file's SHA-256 is recorded when it is written; ``verify`` reads
each one again and reports the chunks that are missing, that differ from what
was written (a flipped bit, a chunk copied over another: duplicated there,
missing here), that were never recorded (written as a run was killed) and
files that are not chunks of the study. Exit status 0 when the folder is
whole, 1 when it is not, 2 when it is not a sweep folder. ``--repair``
computes again exactly the chunks that fail, from the study file (the one
the manifest names, or ``--study``), and checks again, holding the folder's
lock from the first check to the last, so that no sweep can write between
them (a sweep started meanwhile is refused, naming this process).
"""

from __future__ import annotations

import contextlib
import errno
import sys

from physzeros.cli._common import print_json


def register(sub) -> None:
    p = sub.add_parser(
        "verify",
        help="check a sweep folder's chunk files against their recorded checksums (--repair recomputes what fails)",
        description="Read every chunk file of a folder written by physzeros sweep and compare its SHA-256 with "
        "the one recorded when it was written: report missing, changed, duplicated and unrecorded chunks. "
        "Exit 0: whole; 1: not; 2: not a sweep folder.",
    )
    p.add_argument("folder", help="a folder written by physzeros sweep")
    p.add_argument("--repair", action="store_true", help="compute again the chunks that fail (needs the study file)")
    p.add_argument("--study", metavar="FILE", help="the study file for --repair (default: the one the manifest names)")
    p.add_argument("--workers", type=int, default=0, metavar="N", help="worker processes for --repair (default: all CPUs)")
    p.add_argument("--json", action="store_true", help="print the findings as JSON on stdout")
    p.set_defaults(func=run)


def _report(check, *, stream) -> None:
    state = "complete" if check.complete else "not complete"
    print(f"{check.out}: study {check.study_source} ({check.study_hash[:12]}), {check.n_chunks} chunks, run {state}",
          file=stream)
    print(f"{check.ok} of {check.n_chunks} chunks as written" + ("" if check.healthy else f"; problems ({len(check.problems)}):"),
          file=stream)
    for line in check.problems:
        print(f"  {line}", file=stream)


@contextlib.contextmanager
def _held(out, lock_type):
    """The folder's lock (yielded) while checking; None on a folder this user cannot write (nothing can change it then)."""
    lock = lock_type(out)
    try:
        lock.acquire()
    except PermissionError:
        lock = None
    except OSError as exc:
        if exc.errno != errno.EROFS:
            raise
        lock = None
    try:
        yield lock
    finally:
        if lock is not None:
            lock.release()


def run(args) -> int:
    from pathlib import Path

    from physzeros.errors import InputError, StudyError
    from physzeros.studies.store import FolderLock, verify_folder

    out = Path(args.folder)
    if args.workers < 0:
        raise InputError(f"--workers {args.workers} is out of range: give 0 (all CPUs) or more")
    if args.study is not None and not args.repair:
        raise InputError("--study is the study file of --repair: add --repair, or leave --study out")
    if out.is_dir() and not (out / "_manifest.json").is_file():
        raise StudyError(f"{args.folder!r} is not a sweep folder: it has no _manifest.json")
    if not out.is_dir():
        raise StudyError(f"{args.folder!r} is not a folder: give a folder written by physzeros sweep")
    after = None
    # one lock from the check through the recomputation to the second check: a running sweep's folder
    # is not judged half-way, and no sweep can start between the check and the repair
    with _held(out, FolderLock) as lock:
        before = verify_folder(out)
        if args.repair and not before.healthy:
            from physzeros.studies.schema import load_study
            from physzeros.studies.sweep import LocalExecutor, run_study

            source = args.study or before.study_source
            if not Path(source).is_file():
                raise StudyError(f"--repair needs the study file: {source!r} does not exist; give it with --study FILE")
            study = load_study(source)
            lent = lock.lend() if lock is not None else contextlib.nullcontext()
            with lent, LocalExecutor(workers=args.workers) as ex:
                run_study(study, out, executor=ex, budget=None)  # its FolderLock is the one held here
            after = verify_folder(out)
    final = after or before
    if args.json:
        d: dict[str, object] = {"before": before.to_dict()}
        if after is not None:
            d["after"] = after.to_dict()
        d["healthy"] = final.healthy
        print_json(d)
    else:
        _report(before, stream=sys.stdout)
        if after is not None:
            again = before.n_chunks if before.stale else len(before.missing) + len(before.bad) + len(before.unrecorded)
            print(f"repaired: computed {again} chunks again", file=sys.stdout)
            _report(after, stream=sys.stdout)
    return 0 if final.healthy else 1
