"""Validate seeded random correct damped models and count the verdicts (issue 11, "done when").

Usage: python scripts/stress_damped_verdicts.py [--seed S] [--count N] [--json FILE]

Families (each model correct by construction, so "disagree" is always wrong), each at a damping
ratio of its first flexible mode drawn log-uniformly from 1e-4 to 0.3:
(paper)    the paper's four cases x two panels (docs/theory.md; Rath, Cui and Awtar 2021), as
           designed chains, with Rayleigh damping: mass-proportional (a = 2 zeta w1),
           stiffness-proportional (b = 2 zeta / w1) or both (half the ratio each);
(rayleigh) random weighted chains of 2-5 masses (masses over a decade, springs over two,
           actuator and sensor weights in {-1, 0, 1, 2}, optional cross spring) with random
           Rayleigh damping of the same three kinds; RK4, or implicit/implicitfast for the
           mass-proportional ones (MuJoCo's implicit map is exact there);
(single)   the same random chains with one damper: a joint damper on one mass or a tendon damper
           across one spring (non-proportional);
(tendons)  the same random chains with a damper on every spring, each its own coefficient.
Every model goes through ``validate_mjmodel`` (what ``physzeros validate`` runs). Prints every
verdict other than "agree" with its reasons, then the counts per family and the reasons' kinds.
"""

from __future__ import annotations

import argparse
import collections
import json
import time
import warnings

import mujoco
import numpy as np

from physzeros.algebra.chain import ChainSpec, design_chain
from physzeros.physics.build import to_spec
from physzeros.validate import validate_mjmodel

# the paper's cases x panels as (kappa, alpha_v) for residues (1, kappa alpha_v, alpha_v) (as tests/test_damping.py)
PAPER = [(-0.1 if case == "b" else {"a": 1.0, "c": -0.5, "d": -2.0}.get(case, -0.1), av, f"{case}-{panel}")
         for case in "abcd" for av, panel in ((0.5, "top"), (-1.0, "bottom"))]


def _first_flexible(m: mujoco.MjModel) -> float:
    """omega_1 (rad/s) of the undamped model: the smallest nonzero sqrt of eig(K, M)."""
    from physzeros.physics.linearize import linearize

    lin = linearize(m)
    lam = np.linalg.eigvals(np.linalg.solve(lin.M, lin.K)).real
    lam = np.sort(lam[lam > 1e-9 * lam.max()])
    return float(np.sqrt(lam[0]))


def _compile(spec: ChainSpec) -> mujoco.MjModel:
    return to_spec(spec).compile()


def _rayleigh(m: mujoco.MjModel, a: float, b: float) -> None:
    for j in range(m.njnt):
        body = int(m.jnt_bodyid[j])
        m.dof_damping[m.jnt_dofadr[j]] = a * m.body_mass[body]
    for t in range(m.ntendon):
        m.tendon_damping[t] = b * m.tendon_stiffness[t]


def _springs(m: mujoco.MjModel) -> list[int]:
    return [t for t in range(m.ntendon) if m.tendon_stiffness[t] > 0]


def random_chain(rng: np.random.Generator) -> ChainSpec:
    n = int(rng.integers(2, 6))
    masses = tuple(float(x) for x in 10 ** rng.uniform(-0.5, 0.5, n))
    k = 100.0 * 10 ** rng.uniform(-1, 1)
    b = rng.choice([-1.0, 0.0, 1.0, 2.0], n)
    c = rng.choice([-1.0, 0.0, 1.0, 2.0], n)
    b[rng.integers(n)] = 1.0
    c[rng.integers(n)] = 1.0
    k12 = float(k * 10 ** rng.uniform(-0.5, 0.5))
    k23 = float(k * 10 ** rng.uniform(-0.5, 0.5)) if n == 3 else 0.0
    kw = dict(masses=masses, b=tuple(float(x) for x in b), c=tuple(float(x) for x in c), name="random_damped")
    if n == 3:
        k13 = float(k * 10 ** rng.uniform(-1, 0)) if rng.random() < 0.3 else 0.0
        return ChainSpec(k12=k12, k23=k23, k13=k13, **kw)
    return ChainSpec(serial=tuple(float(k * 10 ** rng.uniform(-0.5, 0.5)) for _ in range(n - 1)), **kw)


def model(family: str, i: int, rng: np.random.Generator):
    """(label, compiled model, integrator, damping ratio target) of model ``i`` of ``family``."""
    zeta = float(10 ** rng.uniform(-4, np.log10(0.3)))
    integ = "RK4"
    if family == "paper":
        kappa, av, label = PAPER[i % len(PAPER)]
        spec = design_chain(eta=float(rng.uniform(0.3, 0.8)), omega_v=float(10 ** rng.uniform(0.5, 1.5)),
                            residues=(1.0, kappa * av, av))
    else:
        spec, label = random_chain(rng), ""
    m = _compile(spec)
    label = label if family == "paper" else f"n={m.nv}"
    w1 = _first_flexible(m)
    if family in ("paper", "rayleigh"):
        kind = ("mass", "stiffness", "both")[int(rng.integers(3))]
        a = {"mass": 2 * zeta * w1, "stiffness": 0.0, "both": zeta * w1}[kind]
        b = {"mass": 0.0, "stiffness": 2 * zeta / w1, "both": zeta / w1}[kind]
        _rayleigh(m, a, b)
        if family == "rayleigh" and kind == "mass" and rng.random() < 0.3:
            integ = str(rng.choice(["implicit", "implicitfast"]))
        label += f" {kind}-proportional"
    elif family == "single":
        # a damper of about the target ratio on the mode it touches: d ~ 2 zeta sqrt(k m) ~ 2 zeta w1 m
        mbar = float(np.mean(m.body_mass[1:]))
        d = 2 * zeta * w1 * mbar
        if rng.random() < 0.5:
            j = int(rng.integers(m.njnt))
            m.dof_damping[m.jnt_dofadr[j]] = d
            label += f" joint damper on dof {j}"
        else:
            t = int(rng.choice(_springs(m)))
            m.tendon_damping[t] = d
            label += f" tendon damper on {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TENDON, t)}"
    else:  # tendons
        mbar = float(np.mean(m.body_mass[1:]))
        for t in _springs(m):
            m.tendon_damping[t] = 2 * zeta * w1 * mbar * 10 ** rng.uniform(-1, 1)
        label += " a damper on every spring"
    return f"{family} {label} zeta~{zeta:.2g} {integ}", m, integ, zeta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--count", type=int, default=80, help="models per family (4 families)")
    ap.add_argument("--json", default=None, help="write every verdict and reason to this file")
    args = ap.parse_args(argv)
    counts: dict = collections.defaultdict(collections.Counter)
    kinds: collections.Counter = collections.Counter()
    rows = []
    t0 = time.perf_counter()
    for fam_i, family in enumerate(("paper", "rayleigh", "single", "tendons")):
        rng = np.random.default_rng([args.seed, fam_i])
        for i in range(args.count):
            label, m, integ, zeta = model(family, i, rng)
            t1 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    v = validate_mjmodel(m, name=label, integrator=integ)
                    verdict, reasons = v.verdict, list(v.reasons)
                    if verdict == "unresolved" and not reasons:
                        reasons = [f"half plane undecided: {len(getattr(v, 'undecided', ()))} zero(s) within "
                                   "3 standard errors of the imaginary axis"]
                except Exception as exc:  # a refusal is counted as such, with its message
                    verdict, reasons = f"error {type(exc).__name__}", [" ".join(str(exc).split())]
            sec = time.perf_counter() - t1
            counts[family][verdict] += 1
            for r in reasons:
                kinds[(verdict, r.split(" ")[0] if r else "")] += 1
            rows.append({"family": family, "model": label, "zeta": zeta, "verdict": verdict, "reasons": reasons,
                         "seconds": sec})
            if verdict != "agree":
                print(f"{verdict:>10}  {label}: {'; '.join(reasons)}", flush=True)
            if sec > 5.0:
                print(f"{'slow':>10}  {label}: {sec:.1f} s", flush=True)
    print(f"\n{sum(sum(c.values()) for c in counts.values())} models in {time.perf_counter() - t0:.0f} s")
    print(f"{'family':<10} {'agree':>6} {'unresolved':>11} {'disagree':>9} {'other':>6}")
    for family, c in counts.items():
        other = sum(v for k, v in c.items() if k not in ("agree", "unresolved", "disagree"))
        print(f"{family:<10} {c['agree']:>6} {c['unresolved']:>11} {c['disagree']:>9} {other:>6}")
    if kinds:
        print("reasons (verdict, first word): " + ", ".join(f"{k}: {n}" for k, n in kinds.most_common()))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
