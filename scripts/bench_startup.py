"""Benchmark the start-up of ``physzeros validate``: what the CLI costs beyond its imports' floor and its work.

Usage: python scripts/bench_startup.py [--repeat R] [--importtime] [--from-source]

Three timings, interleaved R times (median and best of each are printed, with the
1-minute load average beside every figure; other processes on a shared machine
move all three alike, so the ratio of one round is the figure to read):

base   ``python -c "import mujoco, numpy, scipy.linalg"``: the interpreter's start
       plus the imports no validation can avoid (a fresh process each time);
work   the validations themselves: ``validate(path)`` over the shipped ``models/``
       with the CLI's defaults, timed inside this process after a warm-up pass (so
       no import and no first-call cost is in it);
cli    ``python -m physzeros validate`` (no argument: the shipped models), wall
       time of a fresh process, interpreter start included, output discarded.

Both fresh-process timings run with every module's bytecode cached, as an
installed package's is (pip compiles it at install), in a temporary
``PYTHONPYCACHEPREFIX`` warmed by a first run of each; ``--from-source`` times
them as on a machine that sets ``PYTHONDONTWRITEBYTECODE`` (this project's
does), where every physzeros module is compiled at each start while the
floor's libraries still load the bytecode of their install.

The issue's target: ``cli <= 1.5 * (base + work)``. The console script
``physzeros`` runs the same code; under pyenv its shim (a shell script) adds its
own start, which is not physzeros's, so it is not the command timed here.

With ``--importtime`` the script also runs ``python -X importtime -m physzeros
validate`` once and prints the modules the CLI imports beyond ``base``'s, largest
cumulative first (cost in ms under the load average printed beside it).

With ``--lfilter`` it times, per call on a 2,500-sample record, the
identifier's ``lfilter`` (physzeros.identify.recursion: scipy's compiled filter
loaded without ``scipy.signal``) against ``scipy.signal.lfilter`` on the same
filters, interleaved in this process (best of 50 rounds of 20 calls each), for
the kinds discrete.py and damped.py run, and checks that the bits are the same.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
BASE = "import mujoco, numpy, scipy.linalg"


#: Where the timed processes keep their bytecode (see :func:`env`); made at the first call.
_PYCACHE: list[str] = []
#: ``--from-source``: time the processes without any bytecode of physzeros (as on a machine that sets
#: ``PYTHONDONTWRITEBYTECODE``), for comparison.
_FROM_SOURCE = False


def env() -> dict[str, str]:
    """The timed processes' environment: this tree's ``src`` first, and bytecode cached for every module.

    Both the floor and the CLI read and write their compiled bytecode in one
    temporary ``PYTHONPYCACHEPREFIX`` (warmed by a first run of each), and
    ``PYTHONDONTWRITEBYTECODE`` is dropped. A machine that sets it (this
    project's does) would otherwise compile every physzeros module from
    source at each start, while the floor's libraries load the bytecode pip
    compiled at their install: an installed physzeros has its bytecode too.
    """
    import tempfile

    if not _PYCACHE:
        import atexit
        import shutil

        _PYCACHE.append(tempfile.mkdtemp(prefix="physzeros-bench-pycache-"))
        atexit.register(shutil.rmtree, _PYCACHE[0], True)
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT / "src") + (os.pathsep + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    if _FROM_SOURCE:  # --from-source: every physzeros module compiled at each start (the floor's libraries not)
        e["PYTHONDONTWRITEBYTECODE"] = "1"
        e.pop("PYTHONPYCACHEPREFIX", None)
        return e
    e.pop("PYTHONDONTWRITEBYTECODE", None)
    e["PYTHONPYCACHEPREFIX"] = _PYCACHE[0]
    return e


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def wall(cmd: list[str]) -> float:
    """Seconds a fresh process takes, start to exit; it must succeed."""
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()[-300:]}")
    return t


def validations():
    """A function timing one pass of the CLI's validations over models/ in this process."""
    from physzeros.cli.validate import shipped_models
    from physzeros.validate import validate
    from physzeros.validate.experiment import MAX_STEPS

    paths = sorted(Path(shipped_models()).glob("*.xml"))

    def once() -> float:
        t0 = time.perf_counter()
        for p in paths:
            validate(p, max_steps=MAX_STEPS)
        return time.perf_counter() - t0

    once()  # warm-up: lazy imports and first calls are start-up, not work
    return once, len(paths)


def imports_beyond_base() -> list[tuple[str, float, float]]:
    """(module, self ms, cumulative ms) of every top-level import of the CLI that ``base`` does not load."""
    def tree(cmd):
        err = subprocess.run(cmd, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True).stderr
        rows = []
        for line in err.splitlines():
            if not line.startswith("import time:") or "self [us]" in line:
                continue
            self_us, cum_us, name = line.split(":", 1)[1].split("|")
            rows.append((name.rstrip(), int(self_us) / 1e3, int(cum_us) / 1e3))
        return rows

    base = {n.strip() for n, _, _ in tree([sys.executable, "-X", "importtime", "-c", BASE])}
    cli = tree([sys.executable, "-X", "importtime", "-m", "physzeros", "validate"])
    depth = [(len(n) - len(n.lstrip())) // 2 for n, _, _ in cli]
    out = []
    for i, (name, s, c) in enumerate(cli):
        name = name.strip()
        if name in base or name.startswith("physzeros"):
            continue
        # importtime prints a module after the ones it imports: its parent is the next shallower line
        parent = next((cli[j][0].strip() for j in range(i + 1, len(cli)) if depth[j] < depth[i]), None)
        if parent is None or parent.startswith("physzeros") or parent in base:
            out.append((name + (f" (from {parent})" if parent else ""), s, c))
    return out


def lfilter_speed(rounds: int = 50, calls: int = 20) -> None:
    """Microseconds per call: the identifier's lfilter against scipy.signal.lfilter, same filters, interleaved."""
    import numpy as np
    from scipy.signal import lfilter as scipy_lfilter

    from physzeros.identify.recursion import compiled_filter_in_use, lfilter

    u = np.random.default_rng(0).standard_normal(2500)
    eps = 1e-30
    cases = [
        ("rigid-body mode, complex step (order 2)", [0.0, 5e-5 + eps * 1j, 5e-5], [1.0, -2.0 + eps * 1j, 1.0], u),
        ("one complex pole, real input (order 1)", [0.0, 1.0], [1.0, -np.exp(0.3j)], u),
        ("one complex pole, complex input", [0.0, 0.3j], [1.0, -0.999 * np.exp(0.2j)], u.astype(complex)),
        ("one real pole (order 1)", [0.0, 0.01], [1.0, -0.999], u),
        ("implicit damped pair (order 2, real)", [0.0, 1e-4, -0.9e-4], [1.0, -1.998, 0.999], u),
    ]
    best = {name: [np.inf, np.inf] for name, *_ in cases}
    same = all(np.array_equal(lfilter(b, a, x), scipy_lfilter(b, a, x)) for _, b, a, x in cases)
    for _ in range(rounds):
        for name, b, a, x in cases:
            for k, fn in enumerate((lfilter, scipy_lfilter)):
                t0 = time.perf_counter()
                for _ in range(calls):
                    fn(b, a, x)
                best[name][k] = min(best[name][k], (time.perf_counter() - t0) / calls)
    print(f"\nlfilter per call, 2,500 samples, best of {rounds} x {calls} ({load()}); compiled filter "
          f"without scipy.signal: {compiled_filter_in_use()}; same bits as scipy.signal.lfilter: {same}")
    print(f"  {'':42s} {'ours us':>8s} {'scipy us':>9s} {'ratio':>6s}")
    for name, (o, t) in best.items():
        print(f"  {name:42s} {1e6 * o:8.1f} {1e6 * t:9.1f} {o / t:6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds (default 5)")
    ap.add_argument("--importtime", action="store_true", help="also list the CLI's imports beyond the floor")
    ap.add_argument("--lfilter", action="store_true",
                    help="also time the identifier's recursions against scipy.signal.lfilter per call")
    ap.add_argument("--from-source", action="store_true",
                    help="run the timed processes with PYTHONDONTWRITEBYTECODE=1: physzeros compiled at every start")
    args = ap.parse_args()
    global _FROM_SOURCE
    _FROM_SOURCE = args.from_source
    print("bytecode: " + ("none for physzeros (PYTHONDONTWRITEBYTECODE=1, --from-source)" if _FROM_SOURCE
                          else "cached for every module, as an installed package's (a temporary PYTHONPYCACHEPREFIX)"))
    print(f"cpus: {os.cpu_count()}, load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    once, n_models = validations()
    base_cmd = [sys.executable, "-c", BASE]
    cli_cmd = [sys.executable, "-m", "physzeros", "validate"]
    wall(base_cmd)  # warm the page cache and both commands' bytecode (env: one cache for both)
    wall(cli_cmd)
    rounds = []
    for i in range(args.repeat):
        b, w, c = wall(base_cmd), once(), wall(cli_cmd)
        rounds.append((b, w, c))
        print(f"round {i + 1}: base {b:.3f} s, work {w:.3f} s ({n_models} models), cli {c:.3f} s; "
              f"cli / (base + work) = {c / (b + w):.2f} ({load()})")
    b, w, c = (statistics.median(x) for x in zip(*rounds))
    print(f"median: base {b:.3f} s + work {w:.3f} s = {b + w:.3f} s; cli {c:.3f} s; "
          f"ratio {c / (b + w):.2f} (target <= 1.5); the CLI's own start-up {c - b - w:+.3f} s ({load()})")
    ratios = sorted(r[2] / (r[0] + r[1]) for r in rounds)
    print(f"per-round ratios: {', '.join(f'{x:.2f}' for x in ratios)}")
    if args.importtime:
        print(f"\nimports of the CLI that the floor does not load (cumulative ms, {load()}; under -X importtime):")
        roots = sorted(imports_beyond_base(), key=lambda r: -r[2])[:25]
        for name, s, cum in roots:
            print(f"  {cum:8.1f} ms  (self {s:6.1f})  {name}")
        # what each of the largest costs a fresh process beyond the floor, without -X importtime's own overhead
        mods = [n.split(" ")[0] for n, _, cum in roots if cum >= 10.0][:4]
        extra: dict[str, list[float]] = {m: [] for m in mods}
        floor: list[float] = []
        for _ in range(3):
            floor.append(wall(base_cmd))
            for m in mods:
                extra[m].append(wall([sys.executable, "-c", f"{BASE}; import {m}"]))
        f0 = statistics.median(floor)
        print(f"\nmarginal cost in a fresh process (median of 3, floor {f0:.3f} s, {load()}):")
        for m in mods:
            cost = statistics.median(extra[m]) - f0
            print(f"  {m}: {1e3 * cost:+.0f} ms; the CLI without it: ratio about {(c - cost) / (b + w):.2f}")
    if args.lfilter:
        lfilter_speed()


if __name__ == "__main__":
    main()
