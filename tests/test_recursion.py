"""lfilter without scipy.signal (physzeros.identify.recursion) against scipy.signal.lfilter, its twin.

The module calls the very compiled function ``scipy.signal.lfilter`` calls, with
the same arrays, so the twin test's tolerance is zero: bit for bit, on long
records, poles on and just inside the unit circle, real and complex, orders 1
and 2 (the filters discrete.py and damped.py run). The fallback (the public
function, where the compiled one cannot be trusted) is checked the same way.
"""

import subprocess
import sys

import numpy as np
import pytest
import scipy
from scipy.signal import lfilter as scipy_lfilter

from physzeros.identify import recursion
from physzeros.identify.recursion import compiled_filter_in_use, lfilter

LONG = 100_000

# (name, b, a, complex input): the identifier's own filters and their edges
CASES = [
    ("pole on the circle", [0.0, 1.0], [1.0, -np.exp(0.3j)], False),
    ("pole 1e-6 inside", [0.0, 1.0], [1.0, -(1 - 1e-6) * np.exp(2.9j)], False),
    ("slow pole 1e-3 inside", [0.0, 1.0], [1.0, -(1 - 1e-3) * np.exp(1e-3j)], False),
    ("real pole at 1 (integrator)", [0.0, 0.01], [1.0, -1.0], False),
    ("real pole at -1", [0.0, 1.0], [1.0, 1.0], False),
    ("real pole inside", [0.0, 0.01], [1.0, -0.999], False),
    ("complex input", [0.0, 0.3 + 0.1j], [1.0, -0.9995 * np.exp(0.2j)], True),
    ("rigid-body double pole, complex step", [0.0, 5e-5 + 1e-34j, 5e-5 - 1e-34j], [1.0, -2.0 + 1e-34j, 1.0], False),
    ("near-double pole x = 1e-4", [0.0, 5e-5, 5e-5], [1.0, -2 * np.cos(1e-4), 1.0], False),
    ("pair on the circle", [0.0, 0.5, 0.5], [1.0, -2 * np.cos(0.3), 1.0], False),
    ("damped pair", [0.0, 1e-4, -0.9e-4], [1.0, -1.998, 0.999], False),
    ("a0 != 1, FIR of 3", [0.2, -0.3, 0.1], [2.0, -1.98], False),
]
IDS = [c[0] for c in CASES]


def _input(N, cplx, seed=12):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(N)
    return x + 1j * rng.standard_normal(N) if cplx else x


def _assert_same_bits(got, want):
    assert got.dtype == want.dtype and got.shape == want.shape, (got.dtype, want.dtype, got.shape, want.shape)
    # zero tolerance: the same compiled function on the same arrays (NaN-free inputs)
    assert np.array_equal(got, want)


def test_the_compiled_filter_is_in_use_here():
    # this environment's scipy (1.x, >= 1.9) passes the version check and the self-check
    assert compiled_filter_in_use(), scipy.__version__


@pytest.mark.parametrize("name, b, a, cplx", CASES, ids=IDS)
def test_long_records_match_lfilter_bit_for_bit(name, b, a, cplx):
    x = _input(LONG, cplx)
    _assert_same_bits(lfilter(b, a, x), scipy_lfilter(b, a, x))


@pytest.mark.parametrize("N", [0, 1, 2, 3, 2500])
@pytest.mark.parametrize("name, b, a, cplx", CASES, ids=IDS)
def test_short_and_typical_records_match_lfilter_bit_for_bit(N, name, b, a, cplx):
    x = _input(N, cplx, seed=N)
    _assert_same_bits(lfilter(b, a, x), scipy_lfilter(b, a, x))


def test_what_the_compiled_call_does_not_cover_goes_to_lfilter():
    x = _input(50, False)
    for b, a, xin in [([2.0, 1.0], [2.0], x), ([1.0], [1.0, -0.5], x.tolist()), (0.5, [1.0, -0.5], x)]:
        _assert_same_bits(lfilter(b, a, xin), scipy_lfilter(b, a, xin))


def test_the_fallback_is_the_public_function(monkeypatch):
    # where the compiled filter cannot be trusted, lfilter imports scipy.signal: same bits, slower start
    monkeypatch.setattr(recursion, "_compiled", lambda: None)
    assert not compiled_filter_in_use()
    for name, b, a, cplx in CASES[:3]:
        x = _input(2500, cplx)
        _assert_same_bits(lfilter(b, a, x), scipy_lfilter(b, a, x))


@pytest.mark.parametrize("version, trusted", [("1.17.1", True), ("1.9.0", True), ("1.18.0rc1", True),
                                               ("1.8.1", False), ("2.0.0", False), ("0.19.1", False), ("dev", False)])
def test_only_known_scipy_versions_are_trusted(monkeypatch, version, trusted):
    monkeypatch.setattr(scipy, "__version__", version)
    recursion._compiled.cache_clear()
    try:
        assert (recursion._compiled() is not None) is trusted
    finally:
        recursion._compiled.cache_clear()


def test_the_self_check_refuses_a_wrong_filter():
    assert recursion._self_check(recursion._compiled())
    # a filter that ignores a (an FIR) or drops the complex part must not pass
    assert not recursion._self_check(lambda b, a, x, axis: np.convolve(b, x)[: x.size])
    assert not recursion._self_check(lambda b, a, x, axis: scipy_lfilter(b, a, x).real)


def test_scipy_signal_imported_later_still_works():
    # a fresh process: the extension loaded alone first, then the whole package, which
    # loads and binds its own (nothing of ours is left in sys.modules)
    code = (
        "import sys, numpy as np\n"
        "from physzeros.identify.recursion import lfilter\n"
        "x = np.arange(100.0)\n"
        "y = lfilter([0.0, 1.0], [1.0, -0.9], x)\n"
        "assert 'scipy.signal' not in sys.modules and 'scipy.signal._sigtools' not in sys.modules\n"
        "import scipy.signal\n"
        "assert np.array_equal(scipy.signal.lfilter([0.0, 1.0], [1.0, -0.9], x), y)\n"
        "assert scipy.signal._sigtools is sys.modules['scipy.signal._sigtools']\n"
        "assert scipy.signal._sigtools._linear_filter([0.5], [1.0, 0.5], x, -1)[3] == 1.125\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-800:]
