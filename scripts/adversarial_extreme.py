"""Adversarial pass over chains with extreme mass, stiffness, gear and armature ratios (issue 13).

Draws random free chains of 2-5 masses whose masses and springs span up to
1e12 of each other (log-uniform in [1e-6, 1e6], or O(1) with one parameter at
1e-12 or 1e12), driven and sensed collocated or not, through the chain API
(``ModalModel.from_matrices`` of :func:`physzeros.algebra.chain.chain_matrices`)
and through MJCF and MuJoCo (``physzeros.physics.analysis.analyze``, with
random gear and armature extremes). Every answer is checked against the exact
roots of ``c adj(K + S M) b`` (rationals, then mpmath at 50 digits;
tests/_exact_reference.py):

- a clean refusal (ModelError) is counted, never a failure;
- otherwise every reported zero must match an exact root, and every exact root
  left over must sit on a pole the model calls cancelled;
- every reported zero must have its exact counterpart's type (ORIGIN, MMP,
  RMP-RNMP or CMP-CNMP: a root within a few ulp of 0 is not an exact 0);
- a collocated chain must have only MMP zeros, strictly interlacing its poles.

Usage: ``python3 scripts/adversarial_extreme.py [N_CHAINS] [N_MJCF] [SEED]``
(defaults 300, 100, 0). Prints the worst errors and every confident wrong
answer; exit 1 if there is one.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _exact_reference import chain_MK, exact_S_roots, match_zeros  # noqa: E402

#: Zeros must agree with the exact ones to RTOL relative plus ATOL_ULPS ulp of
#: the largest omega^2 (the modes are accurate to a few ulp of it, and a root
#: of N(S) near 0 inherits that absolute error).
RTOL = 1e-7
ATOL_ULPS = 256
#: A leftover exact root must sit this close to a cancelled pole.
CANCEL_RTOL = 1e-9


def draw(rng):
    n = int(rng.integers(2, 6))
    if rng.random() < 0.5:
        m = 10.0 ** rng.uniform(-6, 6, n)
        k = 10.0 ** rng.uniform(-6, 6, n - 1)
    else:
        m = rng.uniform(0.5, 2.0, n)
        k = rng.uniform(0.5, 2.0, n - 1)
        which = rng.integers(2 * n - 1)
        val = 10.0 ** rng.choice([-12.0, -10.0, 10.0, 12.0])
        if which < n:
            m[which] *= val
        else:
            k[which - n] *= val
    j = int(rng.integers(n))
    b = np.zeros(n)
    b[j] = 1.0
    kind = rng.choice(["collocated", "point", "mixed"])
    if kind == "collocated":
        c = b * float(rng.uniform(0.5, 3.0))
    elif kind == "point":
        c = np.zeros(n)
        c[int(rng.integers(n))] = 1.0
    else:
        c = rng.normal(size=n)
    return m, k, b, c, kind == "collocated" or (kind == "point" and np.array_equal(c, b))


def check(model, M, K, b, c, collocated, label):
    from physzeros.errors import ModelError

    label = ("[collocated] " if collocated else "[non-collocated] ") + label
    try:
        S = model.S_roots()
        gone = model.cancelled_omegas()
        mm = model.minimal()
        zeros = model.zeros()
        undecided = model.undecided() if hasattr(model, "undecided") else None
        if undecided is not None:  # what analyze refuses and placement records as undecided
            raise ModelError(undecided)
    except ModelError as exc:
        return "refused", str(exc), 0.0
    exact = exact_S_roots(M, K, b, c)
    try:
        from physzeros.algebra.modal import S_root_errors
    except ImportError:  # a version without rounding bounds (to compare before and after)
        S_root_errors = None
    # each root to its own first-order rounding bound (times 8), plus RTOL and a few ulp of max omega^2
    if S_root_errors is not None and getattr(mm, "residue_errors", None) is not None:
        bound = 8.0 * S_root_errors(mm.omegas, mm.residues, mm.residue_errors, S)
    else:
        bound = 0.0
    atol = ATOL_ULPS * np.finfo(float).eps * float(np.max(model.omegas)) ** 2 + bound
    left = list(model.omegas)  # cancelled, and merged into an equal frequency
    for w in mm.omegas:
        left.pop(int(np.argmin([abs(x - w) for x in left])))
    msg = match_zeros(S, exact, left, rtol=RTOL, atol=atol, cancel_rtol=CANCEL_RTOL)
    if msg:
        return "wrong", f"{label}: {msg}", 0.0
    err = match_err(S, exact)
    bad = type_mismatch(S, exact)
    if bad:
        return "wrong", f"{label}: {bad}", err
    if collocated:
        if not all(z.type == "MMP" for z in zeros):
            return "wrong", f"{label}: collocated but types {[z.type for z in zeros]}", err
        w = np.sort([z.s.imag for z in zeros if z.s.imag > 0])
        p = mm.omegas
        if len(w) != max(len(p) - 1, 0) or not (np.all(p[:-1] < w) and np.all(w < p[1:])):
            return "wrong", f"{label}: collocated zeros {w} do not interlace poles {p}", err
    return "ok", "", err


def _kind(S: complex) -> str:
    """The type a root of N(S) gives its zeros: ORIGIN, MMP (S < 0), RMP-RNMP (S > 0) or CMP-CNMP."""
    if S == 0:
        return "ORIGIN"
    if abs(S.imag) <= 1e-20 * abs(S):  # the exact roots are at 50 digits: real ones have |imag| ~ 1e-45
        return "MMP" if S.real < 0 else "RMP-RNMP"
    return "CMP-CNMP"


def type_mismatch(S, exact):
    """A reported root whose type differs from its exact counterpart's (paired nearest first), or None.

    The location test allows a few ulp of max omega^2 near S = 0, so a root at 1e-11 matches an
    exact 0 in place; in type it is RMP-RNMP against ORIGIN, a confidently wrong type.
    """
    got = [complex(x) for x in np.asarray(S, dtype=complex)]
    ex = [complex(x) for x in np.asarray(exact, dtype=complex)]
    pairs = sorted((abs(g - e), a, b) for a, g in enumerate(got) for b, e in enumerate(ex))
    used_a, used_b = set(), set()
    for _, a, b in pairs:
        if a in used_a or b in used_b:
            continue
        used_a.add(a)
        used_b.add(b)
        if _kind(got[a]) != _kind(ex[b]):
            return f"root {got[a]} is typed {_kind(got[a])}, its exact counterpart {ex[b]} is {_kind(ex[b])}"
    return None


def match_err(S, exact):
    ex = list(np.asarray(exact, dtype=complex))
    worst = 0.0
    for s in np.asarray(S, dtype=complex):
        d = [abs(s - e) / max(abs(e), 1e-300) for e in ex]
        k = int(np.argmin(d))
        worst = max(worst, d[k])
        ex.pop(k)
    return worst


def mjcf_variant(spec, rng):
    """The chain's MJCF with random armature on each joint and a gear on the motor; the reference's M and b."""
    from physzeros.physics.build import to_xml

    xml = to_xml(spec)
    n = spec.n_masses
    arm = np.where(rng.random(n) < 0.5, 0.0, 10.0 ** rng.uniform(-12, 6, n))
    gear = float(10.0 ** rng.choice([-12.0, -6.0, 0.0, 6.0, 12.0]))
    for i in range(n):
        if arm[i]:
            xml = xml.replace(f'<joint name="x{i + 1}" type="slide"', f'<joint name="x{i + 1}" armature="{float(arm[i])!r}" type="slide"')
    xml = re.sub(r'<motor name="drive"', f'<motor name="drive" gear="{gear!r}"', xml)
    return xml, arm, gear


def main(argv) -> int:
    from physzeros.algebra.chain import ChainSpec, chain_matrices
    from physzeros.algebra.modal import ModalModel
    from physzeros.errors import InputError, ModelError, PhyszerosError
    from physzeros.physics.analysis import analyze

    n_chain = int(argv[1]) if len(argv) > 1 else 300
    n_mjcf = int(argv[2]) if len(argv) > 2 else 100
    rng = np.random.default_rng(int(argv[3]) if len(argv) > 3 else 0)
    tally = {"ok": 0, "refused": 0, "wrong": 0}
    worst = 0.0
    wrong = []
    refusals = []
    for t in range(n_chain):
        m, k, b, c, coll = draw(rng)
        Mx, Kx = chain_MK(m, k)
        M, K = np.array(Mx, dtype=float), np.array(Kx, dtype=float)
        try:
            model = ModalModel.from_matrices(M, K, b, c)
        except ModelError as exc:
            tally["refused"] += 1
            refusals.append(str(exc))
            continue
        res, msg, err = check(model, Mx, Kx, b, c, coll, f"chain {t} m={m.tolist()} k={k.tolist()} b={b.tolist()} c={c.tolist()}")
        tally[res] += 1
        worst = max(worst, err)
        (wrong if res == "wrong" else refusals if res == "refused" else []).append(msg)
    with tempfile.TemporaryDirectory() as tmp:
        for t in range(n_mjcf):
            m, k, b, c, coll = draw(rng)
            c = np.where(np.abs(c) > 0, np.round(c, 6), 0.0)  # MJCF coefficients: keep them exact in the text
            if not np.any(c):
                c = b.copy()
            try:
                spec = ChainSpec(masses=tuple(m), serial=tuple(k), b=tuple(b), c=tuple(c), name=f"adv{t}")
            except InputError:
                continue
            try:
                xml, arm, gear = mjcf_variant(spec, rng)
            except ValueError as exc:  # MuJoCo refuses the spec itself (a mass below mjMINVAL)
                tally["refused"] += 1
                refusals.append(f"mjcf {t} (to_xml): {str(exc).splitlines()[0]}")
                continue
            path = os.path.join(tmp, f"adv{t}.xml")
            Path(path).write_text(xml)
            try:
                a = analyze(path)
            except PhyszerosError as exc:
                tally["refused"] += 1
                refusals.append(f"mjcf {t}: {exc}")
                continue
            M0, K0, b0, c0 = chain_matrices(spec)
            Mx, Kx = chain_MK(m, k, armature=arm)
            label = f"mjcf {t} m={m.tolist()} k={k.tolist()} arm={arm.tolist()} gear={gear} b={b.tolist()} c={c.tolist()}"
            res, msg, err = check(a.modal, Mx, Kx, b0 * gear, c0, coll, label)
            tally[res] += 1
            worst = max(worst, err)
            (wrong if res == "wrong" else refusals if res == "refused" else []).append(msg)
    n_coll = sum("[collocated]" in w for w in wrong)
    print(f"{n_chain} chains, {n_mjcf} MJCF models: {tally} ({n_coll} of the wrong collocated); "
          f"worst zero error against the exact roots {worst:.3g}")
    for r in sorted(set(x.split(":")[-1][:110] for x in refusals))[:12]:
        print("  refused:", r)
    for w in wrong:
        print("  WRONG:", w)
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
