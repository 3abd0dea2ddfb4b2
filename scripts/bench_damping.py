#!/usr/bin/env python3
"""Damped analysis throughput for sweeps: the vectorised Rayleigh closed form against the pencil twin.

For m random three-mode chains (a rigid-body mode and two flexible ones, random
residues) and random Rayleigh coefficients (a, b): N(S) coefficients in one
array expression, its roots by stacked companion matrices
(``roots_batched``), and the zeros by ``rayleigh_zeros_batched``; the same
zeros by the Rosenbrock pencil of the modal model's matrices for a sample,
and the largest relative difference.

With ``--validate``: the time of ``physzeros.validate.validate`` on each
shipped damped model against the undamped shipped models, in this one process
(median of ``--repeat`` runs each, interleaved across the models, after one warm-up run), the ratio of each
damped time to the undamped median, and the load average beside them (issue
11 asks for a damped validation within 2x an undamped one). Measured at load 6.8: 1.22-1.68x
(before the analytic-Jacobian fits, Newton standard errors and adaptive zero continuation:
2.35-3.45x in the run just before); see README, "Damped models", for the profile.

Usage: python3 scripts/bench_damping.py [--configs 200000]
       python3 scripts/bench_damping.py --validate [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from physzeros.algebra.damping import rayleigh_zeros_batched, transfer_zeros
from physzeros.algebra.modal import roots_batched


def _numerators(w2: np.ndarray, al: np.ndarray) -> np.ndarray:
    """N(S) = sum_i alpha_i prod_{j != i} (S + w_j^2) for three modes, rows of (m, 3) coefficients."""
    out = np.zeros((w2.shape[0], 3))
    for i in range(3):
        j, k = [x for x in range(3) if x != i]
        out[:, 0] += al[:, i]
        out[:, 1] += al[:, i] * (w2[:, j] + w2[:, k])
        out[:, 2] += al[:, i] * w2[:, j] * w2[:, k]
    return out


MODELS = Path(__file__).resolve().parents[1] / "models"


def _median_times(paths, f, repeat: int) -> dict:
    """Median seconds of ``f(path)`` per path; the runs are interleaved (round robin), so that a
    burst of load from other jobs falls on damped and undamped models alike."""
    for p in paths:
        f(p)  # warm-up: imports, MuJoCo's compile caches
    ts: dict = {p.name: [] for p in paths}
    for _ in range(repeat):
        for p in paths:
            t0 = time.perf_counter()
            f(p)
            ts[p.name].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in ts.items()}


def bench_validate(repeat: int) -> int:
    """Damped against undamped validation times, one process, median of ``repeat``."""
    from physzeros.validate import validate

    damped = sorted(MODELS.glob("damped_*.xml"))
    undamped = sorted(p for p in MODELS.glob("*.xml") if not p.name.startswith("damped_"))
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    t = _median_times(undamped + damped, validate, repeat)
    tu = [t[p.name] for p in undamped]
    base = statistics.median(tu)
    print(f"undamped: {len(tu)} models, median {base * 1e3:.1f} ms (range {min(tu) * 1e3:.1f}-"
          f"{max(tu) * 1e3:.1f} ms), each the median of {repeat} interleaved runs")
    for p in damped:
        v = validate(p)
        print(f"{p.name:50s} {t[p.name] * 1e3:7.1f} ms  {t[p.name] / base:5.2f}x undamped  ({v.verdict})")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", type=int, default=200_000)
    p.add_argument("--check", type=int, default=200, help="configurations checked against the pencil")
    p.add_argument("--validate", action="store_true", help="time damped against undamped validations instead")
    p.add_argument("--repeat", type=int, default=5, help="runs per model with --validate (the median is kept)")
    args = p.parse_args()
    if args.validate:
        return bench_validate(args.repeat)
    rng = np.random.default_rng(0)
    m = args.configs
    w = np.column_stack([np.zeros(m), rng.uniform(5, 10, m), rng.uniform(12, 25, m)])
    al = np.column_stack([np.ones(m), rng.uniform(-2, 2, m), rng.uniform(-2, 2, m)])
    a = rng.uniform(0, 1, m)
    b = rng.uniform(0, 0.005, m)
    t0 = time.perf_counter()
    S = roots_batched(_numerators(w * w, al))
    Z = rayleigh_zeros_batched(S, a, b, n_modes=3)
    dt = time.perf_counter() - t0
    print(f"closed form: {m} configurations in {dt:.3f} s = {m / dt:.3g} configurations/s")
    worst = 0.0
    t0 = time.perf_counter()
    for k in range(args.check):
        # a modal model as matrices: M = I, K = diag(w^2), b = sqrt|alpha|, c = sign(alpha) sqrt|alpha|
        K = np.diag(w[k] ** 2)
        M = np.eye(3)
        bb = np.sqrt(np.abs(al[k]))
        cc = np.sign(al[k]) * bb
        zp = transfer_zeros(M, a[k] * M + b[k] * K, K, bb, cc)
        zc = Z[k][np.isfinite(Z[k])]
        cost = np.abs(zp[:, None] - zc[None, :])
        i, j = linear_sum_assignment(cost)
        assert zp.size == zc.size
        worst = max(worst, float(np.max(cost[i, j])) / float(np.max(np.abs(zc))))
    dtp = time.perf_counter() - t0
    print(f"pencil twin: {args.check} configurations in {dtp:.3f} s = {args.check / dtp:.3g} configurations/s")
    print(f"largest relative difference closed form vs pencil: {worst:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
