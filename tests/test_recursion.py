"""The blocked recursion (physzeros.identify.recursion) against scipy.signal.lfilter, its twin.

Both are measured against the direct recursion run in extended precision
(numpy's longdouble: a 64-bit mantissa on x86-64, 2^11 times finer than double)
on long records, poles on and just inside the unit circle, so "as accurate as
lfilter" is a measured statement: our normwise error is at most twice lfilter's
plus a few hundred ulps (whichever is larger), case by case.
"""

import numpy as np
import pytest
from scipy.signal import lfilter as scipy_lfilter

from physzeros.errors import InputError
from physzeros.identify import recursion
from physzeros.identify.recursion import lfilter, pole_responses

EPS = np.finfo(float).eps
LONG = 100_000

# (name, b, a, complex input): the identifier's own filters and their edges
CASES = [
    # first order, one delay (discrete._recursion, damped.py's pairs): on the circle, just inside, real
    ("pole on the circle", [0.0, 1.0], [1.0, -np.exp(0.3j)], False),
    ("pole 1e-6 inside", [0.0, 1.0], [1.0, -(1 - 1e-6) * np.exp(2.9j)], False),
    ("slow pole 1e-3 inside", [0.0, 1.0], [1.0, -(1 - 1e-3) * np.exp(1e-3j)], False),
    ("real pole at 1 (integrator)", [0.0, 0.01], [1.0, -1.0], False),
    ("real pole at -1", [0.0, 1.0], [1.0, 1.0], False),
    ("real pole inside", [0.0, 0.01], [1.0, -0.999], False),
    ("complex input", [0.0, 0.3 + 0.1j], [1.0, -0.9995 * np.exp(0.2j)], True),
    # second order (discrete's slow modes, complex step; damped.py's implicit pairs)
    ("rigid-body double pole, complex step", [0.0, 5e-5 + 1e-34j, 5e-5 - 1e-34j], [1.0, -2.0 + 1e-34j, 1.0], False),
    ("near-double pole x = 1e-4", [0.0, 5e-5, 5e-5], [1.0, -2 * np.cos(1e-4), 1.0], False),
    ("pair on the circle", [0.0, 0.5, 0.5], [1.0, -2 * np.cos(0.3), 1.0], False),
    ("damped pair", [0.0, 1e-4, -0.9e-4], [1.0, -1.998, 0.999], False),
    ("FIR of 3, pole of 1", [0.2, -0.3, 0.1], [1.0, -0.99], False),
]


def _reference(b, a, x):
    """The direct recursion in extended precision, (N,) complex longdouble."""
    ld = np.clongdouble
    b = np.asarray(b, dtype=ld) / ld(a[0])
    a = np.asarray(a, dtype=ld) / ld(a[0])
    x = np.asarray(x, dtype=ld)
    v = np.zeros(x.size, dtype=ld)
    for i, bi in enumerate(b):
        v[i:] += bi * x[: x.size - i]
    y = np.zeros(x.size, dtype=ld)
    y1 = y2 = ld(0)
    a1 = a[1] if a.size > 1 else ld(0)
    a2 = a[2] if a.size > 2 else ld(0)
    vl = v.tolist()  # Python-level loop over longdouble scalars: the reference, not the fast path
    for k in range(x.size):
        yk = vl[k] - a1 * y1 - a2 * y2
        y[k] = yk
        y2, y1 = y1, yk
    return y


def _normwise(y, ref):
    """max |y - ref| / max |ref|, real and imaginary parts apart (the complex step's imaginary part is 1e-30 small)."""
    ref = np.asarray(ref)
    if not np.any(ref):
        return float(np.abs(y).max(initial=0.0))  # an exact zero must come out zero
    out = []
    for part in (np.real, np.imag):
        r = part(ref).astype(float)
        scale = np.abs(r).max()
        if scale > 0:
            out.append(float(np.abs(part(y) - r).max() / scale))
    return max(out)


@pytest.fixture(scope="module")
def long_records():
    rng = np.random.default_rng(12)
    x = rng.standard_normal(LONG)
    xc = x + 1j * rng.standard_normal(LONG)
    refs = {name: _reference(b, a, xc if cplx else x) for name, b, a, cplx in CASES}
    return x, xc, refs


@pytest.mark.parametrize("N", [2500, LONG])
@pytest.mark.parametrize("name, b, a, cplx", CASES, ids=[c[0] for c in CASES])
def test_long_records_are_as_accurate_as_lfilter(long_records, N, name, b, a, cplx):
    # 2,500 samples (a typical record) and 1e5; the reference of the first N
    # samples is the first N of the long one (a recursion from rest is causal)
    x, xc, refs = long_records
    xin = (xc if cplx else x)[:N]
    ref = refs[name][:N]
    ours = _normwise(lfilter(b, a, xin), ref)
    theirs = _normwise(scipy_lfilter(b, a, xin), ref)
    # the direct recursion's error grows with the record (its N chained products, and
    # N^2 for a double pole); ours makes L in-block products plus log2(N/L) carries with
    # factors squared in extended precision: at most twice lfilter's, or 256 ulps where
    # lfilter is itself near rounding (the reference's own error is ~2^-11 of double's)
    assert ours <= max(2 * theirs, 256 * EPS), (name, ours, theirs)


@pytest.mark.parametrize("N", [0, 1, 2, 3, 31, 32, 33, 64, 65, 97])
@pytest.mark.parametrize("name, b, a, cplx", CASES, ids=[c[0] for c in CASES])
def test_short_records_and_block_edges_match_lfilter(N, name, b, a, cplx):
    # every length around the block (32 samples): at these lengths both are
    # within ~100 ulps of exact (lfilter's double pole: N^2 ulps), so they agree to 1e-13 normwise
    rng = np.random.default_rng(N)
    x = rng.standard_normal(N) + (1j * rng.standard_normal(N) if cplx else 0.0)
    got, want = lfilter(b, a, x), scipy_lfilter(b, a, x)
    assert got.dtype == want.dtype and got.shape == want.shape
    if N:
        assert _normwise(got, want) < 1e-13, _normwise(got, want)


def test_a0_scaling_order_zero_and_zeros_in_a():
    x = np.random.default_rng(1).standard_normal(300)
    for b, a in [([2.0, 1.0], [2.0, -1.0]), ([3.0], [2.0]), ([1.0, 2.0, 3.0], [4.0, 0.0, 0.0]), ([0.0, 1.0], [1.0, -0.5, 0.0])]:
        np.testing.assert_allclose(lfilter(b, a, x), scipy_lfilter(b, a, x), rtol=0, atol=1e-14 * np.abs(x).max() * 8)


def test_pole_responses_match_one_lfilter_per_pole_on_long_records():
    # discrete._recursion's former twin: g = G u, g2 = G g with G = z^-1/(1 - p z^-1)
    rng = np.random.default_rng(5)
    u = rng.standard_normal(LONG)
    p = np.array([np.exp(0.3j), (1 - 1e-6) * np.exp(2.9j), (1 - 1e-3) * np.exp(1e-3j), 0.5 * np.exp(1j), -1.0 + 0j])
    g, g2 = pole_responses(p, u, derivatives=True)
    g1, none = pole_responses(p, u, derivatives=False)
    assert none is None
    # the same sums either way, in a product with or without g2's columns (BLAS may block it differently)
    assert max(_normwise(g[j], g1[j]) for j in range(p.size)) < 8 * EPS
    for j in (0, 2):  # one on the circle, one slow: the reference loop is the test's cost
        ref = _reference([0.0, 1.0], [1.0, -p[j]], u)
        ref2 = _reference([0.0, 1.0], [1.0, -p[j]], ref)
        sg = scipy_lfilter([0.0, 1.0], [1.0, -p[j]], u)
        sg2 = scipy_lfilter([0.0, 1.0], [1.0, -p[j]], sg)
        # as lfilter's test above: at most twice its error or 256 ulps
        assert _normwise(g[j], ref) <= max(2 * _normwise(sg, ref), 256 * EPS)
        assert _normwise(g2[j], ref2) <= max(2 * _normwise(sg2, ref2), 256 * EPS)
    for j in range(p.size):  # all poles against lfilter itself: both within ~1e-12 of exact at 1e5 samples
        sg = scipy_lfilter([0.0, 1.0], [1.0, -p[j]], u)
        assert _normwise(g[j], sg) < 1e-11
        assert _normwise(g2[j], scipy_lfilter([0.0, 1.0], [1.0, -p[j]], sg)) < 1e-11


@pytest.mark.parametrize("N", [1, 2, 31, 32, 33, 2500])
def test_pole_responses_short_records(N):
    u = np.random.default_rng(N).standard_normal(N)
    p = np.array([0.999 * np.exp(0.1j), np.exp(2.0j), 0.3 + 0j])
    g, g2 = pole_responses(p, u, derivatives=True)
    for j in range(p.size):
        sg = scipy_lfilter([0.0, 1.0], [1.0, -p[j]], u)
        np.testing.assert_allclose(g[j], sg, rtol=0, atol=1e-14 * max(np.abs(sg).max(), 1.0))
        sg2 = scipy_lfilter([0.0, 1.0], [1.0, -p[j]], sg)
        np.testing.assert_allclose(g2[j], sg2, rtol=0, atol=1e-14 * max(np.abs(sg2).max(), 1.0))


def test_a_decaying_pole_underflows_to_zero_not_to_nan():
    # |p|^L squared again and again falls below the smallest double: the factor is set to 0
    u = np.zeros(5000)
    u[0] = 1.0
    y = lfilter([1.0], [1.0, -0.01], u)
    assert np.all(np.isfinite(y)) and y[0] == 1.0 and y[1] == pytest.approx(0.01, rel=1e-15)
    g, _ = pole_responses(np.array([0.01 + 0j]), u, derivatives=False)
    assert np.all(np.isfinite(g)) and g[0, 1] == 1.0


def test_bad_filters_are_refused():
    x = np.ones(10)
    with pytest.raises(InputError, match="orders <= 2"):
        lfilter([1.0], [1.0, 0.1, 0.1, 0.1], x)
    with pytest.raises(InputError, match="1-D"):
        lfilter([1.0], [1.0, 0.5], np.ones((2, 5)))
    with pytest.raises(InputError, match="a\\[0\\] != 0"):
        lfilter([1.0], [0.0, 1.0], x)


def test_tables_are_cached_read_only():
    a = np.array([-2.0, 1.0])
    recursion._prepared.cache_clear()
    lfilter([0.0, 1.0], np.r_[1.0, a], np.ones(1000))
    lfilter([0.0, 1.0], np.r_[1.0, a], np.ones(1000))
    info = recursion._prepared.cache_info()
    assert info.hits == 1 and info.misses == 1
    Wext, ends, factors = recursion._prepared(a.tobytes(), a.dtype.str, recursion.BLOCK, 5)
    assert not Wext.flags.writeable and not ends.flags.writeable and not any(f.flags.writeable for f in factors)
