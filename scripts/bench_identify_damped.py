"""Benchmark physzeros' damped identifier against peers on damped RK4 records: poles, residues, zeros, ms/record.

Records: n random seeded 3-DoF free chains (masses 0.5..3 kg, springs 50..400 N/m, force on
mass 1, a random sensor c = (c1, c2, 1)), damped either stiffness-proportionally (C = b K,
modal damping ratio of the first flexible mode 0.5 % to 5 %) or by one damper on one spring
(C = d (e_i - e_j)(e_i - e_j)^T, non-proportional, complex residues); the rigid-body mode
stays (alpha_R / s^2). A one-step pulse, u held over each step, y read before each step, from
rest, omega_max dt in [0.02, 0.05]: the RK4 one-step map of E x' = A x + B u evaluated in
numpy (the map MuJoCo's RK4 integrates; issue 11 measured the two equal to 1e-9). The truth:
DampedModalModel.from_matrices (poles, residues) and transfer_zeros (the pencil).

Tools
-----
physzeros     identify.damped.identify_damped on the first 4 periods of the slowest flexible
              mode, order found automatically, RK4 map inverted exactly.
ERA           control.eigensys_realization (python-control) on the pulse response y[1:] of
              30 periods, order 6 given (two pairs and the rigid-body Jordan pair), default
              Hankel size, and a hand-tuned variant on the response decimated so the highest
              FFT peak has omega dt ~ 0.5, 40 x 40 Hankel; discrete poles to continuous by
              log(mu)/dt (a peer does not know the integrator), the two least damped pairs.
LSCF          sdypy-EMA LSCF poles on the FRF (FFT of y over FFT of u, 30 periods, the
              rigid-body ramp removed by a least-squares line), polynomial order up to 30, the
              highest-order poles nearest the FFT peaks.
LSFD          sdypy-EMA get_constants (LSFD) residues at the LSCF poles on the same FRF.
Peers' residues other than LSFD's come from one linear least squares on the time record at
the peer's poles (exact held-force columns of each continuous pole under zoh, plus the
rigid-body columns), so such peers differ only in their poles. The zeros of every tool are
those of its DampedModalModel (the same code for all); "zeros" is the largest relative distance
of a true zero to the nearest identified one, "zeros #" the records whose zero count is right.

Run: python scripts/bench_identify_damped.py [--n 30]; prints the load average and the table.

Profile of physzeros on these records (cProfile, ms per record at load ~6, before -> after the
analytic-Jacobian speed-up): identification 113 -> 42, of which the Levenberg-Marquardt fits
62 -> 23, the covariances 16 -> 4, the standard errors 23 -> 5 and the Hankel subspace 5 -> 4
(unchanged code; the rest is the start and the pruning). What is left is spread thin: two fits of
2 evaluations and 1-2 Jacobians each (the one at the rank, the refit after pruning beta_R), each
evaluation a least-squares solve of N x 7 and 2-3 complex first-order filters of the record.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("TQDM_DISABLE", "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402
from scipy.optimize import linear_sum_assignment  # noqa: E402
from scipy.signal import lfilter  # noqa: E402

from physzeros.algebra.damping import DampedModalModel, first_order, transfer_zeros  # noqa: E402
from physzeros.identify.damped import identify_damped  # noqa: E402
from bench_identify import fft_peaks  # noqa: E402  (the same FFT peak picker as the undamped peers; scripts/ is on sys.path)


def rk4_record(M, C, K, b, c, dt, n):
    """y_k (before step k) of the RK4 map for a one-step unit pulse, from rest."""
    A, E, B, Cy = first_order(M, C, K, b, c)
    A = np.linalg.solve(E, A)
    B = np.linalg.solve(E, B)
    Z = dt * A
    eye = np.eye(A.shape[0])
    R = eye + Z + Z @ Z / 2 + Z @ Z @ Z / 6 + Z @ Z @ Z @ Z / 24
    G = dt * (eye + Z / 2 + Z @ Z / 6 + Z @ Z @ Z / 24) @ B
    x = np.zeros(A.shape[0])
    u = np.zeros(n)
    u[0] = 1.0
    y = np.empty(n)
    for k in range(n):
        y[k] = Cy @ x
        x = R @ x + G * u[k]
    return u, y


def make_records(n: int, seed: int = 11):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        m = rng.uniform(0.5, 3.0, 3)
        k12, k23 = rng.uniform(50.0, 400.0, 2)
        M = np.diag(m)
        K = np.array([[k12, -k12, 0.0], [-k12, k12 + k23, -k23], [0.0, -k23, k23]])
        b = np.array([1.0, 0.0, 0.0])
        c = np.array([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 1.0])
        w = np.sqrt(np.sort(np.abs(scipy.linalg.eigvalsh(K, M))))[1:]
        zeta = rng.uniform(0.005, 0.05)
        if len(out) % 2 == 0:
            kind, C = "rayleigh b", (2 * zeta / w[0]) * K
        else:
            e = np.zeros(3)
            i = rng.integers(0, 2)
            e[i], e[i + 1] = -1.0, 1.0
            kind = "one damper"
            C = (2 * zeta * np.sqrt(k12 * m[0])) * np.outer(e, e)
        dt = rng.uniform(0.02, 0.05) / w[-1]
        period = 2 * np.pi / w[0]
        n30 = int(np.ceil(30 * period / dt))
        true = DampedModalModel.from_matrices(M, C, K, b, c)
        if true.poles.size != 4:  # a mode invisible by chance: not the benchmark's system
            continue
        u, y = rk4_record(M, C, K, b, c, dt, n30)
        out.append(dict(kind=kind, true=true, zeros=transfer_zeros(M, C, K, b, c), u=u, y=y, dt=dt,
                        n4=int(np.ceil(4 * period / dt))))
    return out


# ------------------------------------------------------------------ residues at given poles
def ls_model(poles_up, u, y, dt):
    """DampedModalModel with residues by linear least squares at the given upper-half-plane poles (zoh columns)."""
    p = np.concatenate([poles_up, np.conj(poles_up)])
    cols = []
    for pk in p:
        mu = np.exp(pk * dt)
        beta = (mu - 1.0) / pk
        xi = lfilter([0.0, beta], [1.0, -mu], u.astype(complex))  # xi_k before step k
        cols.append(xi)
    # rigid body alpha_R/s^2 under a held force: exact double-integrator columns
    v = np.concatenate([[0.0], np.cumsum(u)[:-1]]) * dt
    q = np.concatenate([[0.0], np.cumsum(dt * v + 0.5 * dt * dt * u)[:-1]])
    X = np.column_stack(cols + [q.astype(complex)])
    # real parametrisation: conjugate pairs share conjugate residues
    k = poles_up.size
    Xr = np.column_stack([X[:, :k].real + X[:, k:2 * k].real, -(X[:, :k].imag - X[:, k:2 * k].imag), X[:, -1].real])
    coef = np.linalg.lstsq(Xr, y, rcond=None)[0]
    r = coef[:k] + 1j * coef[k:2 * k]
    return DampedModalModel(np.concatenate([poles_up, np.conj(poles_up)]), np.concatenate([r, np.conj(r)]),
                            alpha_R=float(coef[-1]))


def peer_era(rec, *, decimate=False):
    import control

    u, y, dt = rec["u"], rec["y"], rec["dt"]
    if decimate:  # the hand tuning: decimate so the highest spectral peak has omega dt ~ 0.5, 40 x 40 Hankel
        q = max(1, int(round(0.5 / (fft_peaks(None, y, dt)[-1] * dt))))
        yy = y[1::q]
        sysd, _ = control.eigensys_realization(yy, 6, m=40, n=min(40, (yy.size - 1) // 2 - 1))
    else:
        q = 1
        sysd, _ = control.eigensys_realization(y[1:], 6)
    mu = np.linalg.eigvals(sysd.A)
    p = np.log(mu.astype(complex)) / (q * dt)
    up = p[p.imag > 1e-9 * np.abs(p).max()]
    if up.size < 2:
        raise RuntimeError(f"only {up.size} oscillating pole pairs")
    # the two realization poles with the smallest damping ratio (ERA's usual selection: lightly
    # damped structural modes; order 6 leaves at most one pair beyond them)
    zeta = -up.real / np.abs(up)
    pick = np.argsort(zeta)[:2]
    return ls_model(np.sort_complex(up[pick]), u, y, dt)


def _lscf(rec):
    import sdypy.EMA as EMA

    u, y, dt = rec["u"], rec["y"], rec["dt"]
    t = np.arange(y.size) * dt
    line = np.column_stack([np.ones_like(t), t])
    r = y - line @ np.linalg.lstsq(line, y, rcond=None)[0]
    f = np.fft.rfftfreq(y.size, dt)
    H = np.fft.rfft(r) / np.fft.rfft(u)
    g = fft_peaks(None, y, dt) / (2 * np.pi)
    lo, hi = 0.5 * g[0], 1.5 * g[-1]
    sel = (f >= lo) & (f <= hi)
    model = EMA.Model(frf=H[sel][None, :], freq=f[sel], lower=lo, upper=hi, pol_order_high=30, frf_form="receptance")
    model.get_poles(show_progress=False)
    poles = np.asarray(model.all_poles[-1])
    ok = np.isfinite(poles) & (poles.imag > 0)
    idx = np.flatnonzero(ok)
    if idx.size < 2:
        raise RuntimeError("LSCF returned fewer than 2 oscillating poles")
    pick = [int(idx[np.argmin(np.abs(np.abs(poles[idx]) - 2 * np.pi * gg))]) for gg in g]
    return model, poles, pick


def peer_lscf(rec):
    _, poles, pick = _lscf(rec)
    return ls_model(np.sort_complex(poles[pick]), rec["u"], rec["y"], rec["dt"])


def peer_lsfd(rec):
    model, poles, pick = _lscf(rec)
    model.pole_ind = np.array([[len(model.all_poles) - 1, i] for i in pick])
    _, A = model.get_constants(method="lsfd", whose_poles="own")
    A = np.asarray(A).ravel()
    # LSFD models H(jw) = sum A_i/(jw - p_i) + conj, plus residual terms; alpha_R from the line fitted above
    p = poles[pick]
    t = np.arange(rec["y"].size) * rec["dt"]
    line = np.column_stack([np.ones_like(t), t])
    slope = np.linalg.lstsq(line, rec["y"], rcond=None)[0][1]
    alpha_R = slope / rec["dt"]  # a unit pulse of one step gives the momentum dt: y ~ alpha_R dt t
    return DampedModalModel(np.concatenate([p, np.conj(p)]), np.concatenate([A[:2], np.conj(A[:2])]), alpha_R=alpha_R)


def ours(rec):
    n4 = rec["n4"]
    return identify_damped(rec["u"][:n4], rec["y"][:n4], rec["dt"], integrator="RK4").model


def _match(a, b):
    if a.size != b.size or a.size == 0:
        return None
    cost = np.abs(a[:, None] - b[None, :])
    i, j = linear_sum_assignment(cost)
    return i, j


def errors(rec, got: DampedModalModel):
    true = rec["true"]
    m = _match(true.poles, got.poles)
    if m is None:
        return np.inf, np.inf, np.inf
    i, j = m
    e_p = float(np.max(np.abs(true.poles[i] - got.poles[j]) / np.abs(true.poles[i])))
    top = max(np.abs(true.residues).max(), abs(true.alpha_R))
    e_r = float(max(np.max(np.abs(true.residues[i] - got.residues[j])), abs(true.alpha_R - got.alpha_R)) / top)
    zt, zg = rec["zeros"], np.asarray(got.zeros(), dtype=complex)
    # each true zero against the nearest identified one; identified zeros beyond them (a drop of
    # degree the fit misses puts one far out) are counted in the "zeros #" column instead
    if zt.size == 0:
        e_z = 0.0
    elif zg.size == 0:
        e_z = np.inf
    else:
        e_z = float(np.max(np.min(np.abs(zt[:, None] - zg[None, :]), axis=1) / np.abs(zt)))
    return e_p, e_r, e_z, zg.size == zt.size


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="number of records")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    recs = make_records(args.n)
    kinds = {k: sum(r["kind"] == k for r in recs) for k in ("rayleigh b", "one damper")}
    print(f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}; {len(recs)} damped RK4 records "
          f"({', '.join(f'{v} {k}' for k, v in kinds.items())}); physzeros: 4 periods, order found; peers: 30 periods, "
          "order given")
    tools = {"physzeros damped": ours, "ERA (python-control)": peer_era,
             "ERA decimated": lambda rec: peer_era(rec, decimate=True)}
    try:
        import sdypy.EMA  # noqa: F401

        tools["LSCF (sdypy-EMA) + LS"] = peer_lscf
        tools["LSCF + LSFD (sdypy-EMA)"] = peer_lsfd
    except ImportError:
        print("sdypy-EMA is not installed (pip install -e '.[bench]'): LSCF/LSFD left out")
    head = (f"{'tool':26s} {'ok':>4s} {'poles med':>10s} {'poles max':>10s} {'resid med':>10s} {'resid max':>10s} "
            f"{'zeros med':>10s} {'zeros max':>10s} {'zeros #':>8s} {'ms/rec':>8s}")
    print(head)
    print("-" * len(head))
    for name, fn in tools.items():
        ep, er, ez, times, fails, count = [], [], [], [], {}, 0
        for rec in recs:
            t0 = time.perf_counter()
            try:
                got = fn(rec)
            except Exception as exc:  # a tool failing on one record is a result, not a crash
                key = f"{type(exc).__name__}: {str(exc)[:60]}"
                fails[key] = fails.get(key, 0) + 1
                continue
            times.append(time.perf_counter() - t0)
            p, r, z, same = errors(rec, got)
            count += same
            ep.append(p)
            er.append(r)
            ez.append(z)

        def f(v, g):
            return f"{g(v):10.2e}" if v else f"{'-':>10s}"

        print(f"{name:26s} {len(ep):4d} {f(ep, np.median)} {f(ep, np.max)} {f(er, np.median)} {f(er, np.max)} "
              f"{f(ez, np.median)} {f(ez, np.max)} {count:4d}/{len(recs):<3d} {1e3 * np.median(times) if times else float('nan'):8.2f}")
        for key, count in fails.items():
            print(f"{'':26s} failed on {count} records: {key}")


if __name__ == "__main__":
    main()
