"""Randomised comparison of the identifier's lean paths with their twins (issue 12, fourth pass).

1. Pulse records (one to three samples of force, then free response) of random chains: a
   rigid-body mode and two flexible ones, or three flexible (grounded), 30 % with two modes
   0.1-5 % apart, 20 % with one residue 1e-4 of the others; zoh, RK4, Euler and implicit maps;
   omega_max dt in 0.01 .. 0.3; 1-4 periods of the slowest mode; relative noise 0, 1e-15 or
   1e-12 (``--noisy``: 1e-11 .. 1e-8). Each is identified with the lean free-response start
   (``small=True``, the default) and with the full-size start alone (``small=False``).
2. Persistent inputs (white noise, a chirp, a multisine) of random chains: the small start's
   unevaluated Gauss-Newton steps (``_STEP_TAKE_SMALL``, sixth pass; ``_STEP_TAKE`` before) against
   the same path with steps evaluated down to rounding (both bounds ``_STEP_ROUNDING``).
3. The same kind of persistent-input records (issue 12, fifth, seventh and eighth passes): the small
   start as it is (least-squares poles, the modal form mode by mode, one QR per evaluation and the
   covariance from it, the input-lag factor by a blocked QR, the chord step) against its twin
   (``fit._small_jump(..., ls=False, by_mode=False, qr=False, blocked=False, chord=False)``: TLS
   poles, the array modal form, the SVD-based solves, dgeqrf, every step evaluated in full).
4. The same kind of records again (issue 12, eighth pass): the chord step alone (a step of up to
   ``_STEP_CHORD`` evaluated without derivatives, the next from the first QR) against
   ``fit._small_jump(..., chord=False)``.

Prints the records whose structures differ (with the truth), and the largest difference of the
rest in units of the larger standard error. Run: ``python scripts/check_identify_lean.py [--n 600]
[--noisy] [--seed 7] [--persistent-only]``.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from physzeros.cores import one_blas_thread
from physzeros.errors import IdentificationError
from physzeros.identify import discrete, fit


def _identify(u, y, dt, integrator, **kw):
    try:
        with one_blas_thread:
            return fit._identify(u, y, dt, integrator, None, None, None, None, **kw)
    except IdentificationError as exc:
        return exc


def _in_std(a, b) -> tuple[float, float]:
    so = np.maximum(np.maximum(a.omega_std, b.omega_std), 1e-300)
    sa = np.maximum(np.maximum(a.residue_std, b.residue_std), 1e-300)
    flex = b.model.omegas > 0
    return (float(np.max(np.abs(a.model.omegas - b.model.omegas)[flex] / so[flex], initial=0.0)),
            float(np.max(np.abs(a.model.residues - b.model.residues) / sa)))


def _compare(pairs) -> None:
    worst = [0.0, 0.0]
    differ = refused = one_sided = 0
    for what, truth, a, b in pairs:
        if isinstance(a, Exception) or isinstance(b, Exception):
            refused += 1
            one_sided += type(a) is not type(b)
            continue
        if a.model.n_modes != b.model.n_modes or a.structure() != b.structure():
            differ += 1
            print(f"  structures differ: {what}; truth {np.round(truth, 6)}; lean {np.round(a.model.omegas, 6)} "
                  f"({a.fit_residual:.1e}), twin {np.round(b.model.omegas, 6)} ({b.fit_residual:.1e}: {b.order_rule})")
            continue
        worst = [max(w, x) for w, x in zip(worst, _in_std(a, b))]
    print(f"  {len(pairs)} records: {differ} structures differ, {refused} refused ({one_sided} by one path only); "
          f"the rest within {worst[0]:.2g} (omega) and {worst[1]:.2g} (residue) standard errors")


def pulses(n: int, rng, noisy: bool) -> None:
    pairs = []
    for _ in range(n):
        integrator = str(rng.choice(["RK4", "zoh", "Euler", "implicit"]))
        grounded = rng.random() < 0.25
        w = np.sort(rng.uniform(0.5, 5.0, 3 if grounded else 2))
        if rng.random() < 0.3:
            w[-1] = w[-2] * (1 + rng.uniform(1e-3, 0.05))
        om = w if grounded else np.concatenate([[0.0], w])
        res = rng.uniform(0.05, 1.0, om.size) * rng.choice([-1, 1], om.size)
        if rng.random() < 0.2:
            res[rng.integers(0, om.size)] *= 1e-4
        dt = rng.uniform(0.01, 0.3) / w[-1]
        N = int(np.ceil(rng.uniform(1.0, 4.0) * 2 * np.pi / w[0] / dt))
        u = np.zeros(N)
        u[: rng.integers(1, 4)] = rng.uniform(0.5, 2)
        y = res @ discrete.mode_responses(om, u, dt, integrator=integrator)
        level = rng.choice([1e-11, 1e-10, 3e-10, 1e-9, 1e-8]) if noisy else rng.choice([0.0, 1e-15, 1e-12])
        y = y * (1 + level * rng.standard_normal(N))
        pairs.append((f"{integrator}, {N} samples, noise {level:g}", om, _identify(u, y, dt, integrator),
                      _identify(u, y, dt, integrator, small=False)))
    print(f"1. pulses ({'noise 1e-11 .. 1e-8' if noisy else 'noise-free or at rounding'}), lean start against "
          "the full-size one:")
    _compare(pairs)


def _persistent_record(rng):
    """(description, omegas, u, y, dt, integrator) of a random persistent-input record."""
    integrator = str(rng.choice(["RK4", "zoh", "Euler"]))
    w = np.sort(rng.uniform(0.5, 5.0, 2))
    if rng.random() < 0.3:
        w[-1] = w[-2] * (1 + rng.uniform(1e-2, 0.1))
    om = np.concatenate([[0.0], w])
    res = rng.uniform(0.05, 1.0, 3) * rng.choice([-1, 1], 3)
    dt = rng.uniform(0.01, 0.2) / w[-1]
    N = int(np.ceil(rng.uniform(1.5, 4.0) * 2 * np.pi / w[0] / dt))
    t = np.arange(N) * dt
    kind = str(rng.choice(["random", "chirp", "multisine"]))
    if kind == "random":
        u = rng.standard_normal(N)
    elif kind == "chirp":
        u = np.sin(0.75 * w[-1] * t**2 / t[-1])
    else:
        u = sum(np.sin(x * t + rng.uniform(0, 2 * np.pi)) for x in np.linspace(0.1, 2.0, 9) * w[-1])
    y = res @ discrete.mode_responses(om, u, dt, integrator=integrator) * (1 + 1e-15 * rng.standard_normal(N))
    return f"{kind}, {integrator}, {N} samples", om, u, y, dt, integrator


def persistent_lean(n: int, rng, twin: dict | None = None, label: str | None = None) -> None:
    """Comparison 3 (``twin``: the keywords of ``fit._small_jump``'s twin; ``label``: the printed line)."""
    import functools

    if twin is None:
        twin = dict(ls=False, by_mode=False, qr=False, blocked=False, chord=False)
    pairs = []
    lean = fit._small_jump
    try:
        for _ in range(n):
            name, om, u, y, dt, integrator = _persistent_record(rng)
            fit._small_jump = lean
            a = _identify(u, y, dt, integrator)
            fit._small_jump = functools.partial(lean, **twin)
            b = _identify(u, y, dt, integrator)
            pairs.append((name, om, a, b))
    finally:
        fit._small_jump = lean
    print(label or ("3. persistent inputs, the small start's least-squares poles, scalar modal form, QR solves, blocked "
                    "input-lag factor and chord step against their twins:"))
    _compare(pairs)


def persistent(n: int, rng) -> None:
    pairs = []
    take, take_small = fit._STEP_TAKE, fit._STEP_TAKE_SMALL
    try:
        for _ in range(n):
            desc, om, u, y, dt, integrator = _persistent_record(rng)
            fit._STEP_TAKE, fit._STEP_TAKE_SMALL = take, take_small
            a = _identify(u, y, dt, integrator)
            fit._STEP_TAKE = fit._STEP_TAKE_SMALL = fit._STEP_ROUNDING
            b = _identify(u, y, dt, integrator)
            pairs.append((desc, om, a, b))
    finally:
        fit._STEP_TAKE, fit._STEP_TAKE_SMALL = take, take_small
    print(f"2. persistent inputs, steps below {take_small:g} unevaluated against steps evaluated down to rounding:")
    _compare(pairs)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=600, help="pulse records (half as many persistent ones)")
    ap.add_argument("--noisy", action="store_true", help="pulse records with noise 1e-11 .. 1e-8")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--persistent-only", action="store_true", help="only the persistent-input comparisons (2, 3)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(args.seed)
    if not args.persistent_only:
        pulses(args.n, rng, args.noisy)
    persistent(args.n // 2, rng)
    persistent_lean(args.n // 2, rng)
    persistent_lean(args.n // 2, rng, dict(chord=False),
                    "4. persistent inputs, the small start's chord step alone against every step evaluated in full:")


if __name__ == "__main__":
    main()
