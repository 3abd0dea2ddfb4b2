"""``scipy.signal.lfilter`` without ``import scipy.signal``: scipy's compiled filter, loaded alone.

The identifier runs every mode through a first- or second-order recursion
(:mod:`physzeros.identify.discrete`, :mod:`physzeros.identify.damped`), which
``scipy.signal.lfilter`` does in C. Importing ``scipy.signal`` costs 0.7-0.9 s
in a fresh process (it loads scipy.special, scipy.optimize, scipy.interpolate,
scipy.integrate, scipy.stats, scipy.sparse, scipy.spatial, scipy.ndimage and
scipy.fft), more than the validations of the shipped models themselves;
``physzeros validate`` paid it on every start.
``lfilter`` itself is a thin layer over one compiled function,
``scipy.signal._sigtools._linear_filter`` (direct form II transposed). This
module loads that extension from its file, without running
``scipy/signal/__init__.py``, and calls it exactly as ``scipy.signal.lfilter``
does for ``len(a) > 1`` and no initial state: same arrays in, same function,
so the same bits out (tests/test_recursion.py checks that bit for bit).

The extension is private, so it is used only when it can be trusted: scipy
1.x from 1.9 on (the signature ``_linear_filter(b, a, X, Dim=-1, Vi=None)``
is the same throughout), the file found where scipy keeps it, and a
self-check on a filter whose output is exact in double. Otherwise
:func:`lfilter` imports ``scipy.signal`` and calls the public function (a slower
start, the same result); :func:`compiled_filter_in_use` says which.

A pure numpy alternative (a blocked scan: Toeplitz products inside blocks, the
state carried between blocks by recursive doubling) was built and measured
first: more accurate than the direct recursion, but 1.2-5x slower per call on
2,500-sample records, where this is no slower than ``lfilter`` (it skips
lfilter's Python checks).
"""

from __future__ import annotations

import functools
import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import numpy as np

__all__ = ["lfilter", "compiled_filter_in_use"]

#: The oldest scipy whose ``_sigtools._linear_filter`` is taken as is; scipy 2 is not assumed.
_OLDEST = (1, 9)
_NAME = "scipy.signal._sigtools"


def _version(text: str) -> tuple[int, int] | None:
    """(major, minor) of a version string such as "1.17.1" or "1.18.0rc1"; None if it has no such head."""
    parts = text.split(".")
    if len(parts) < 2 or not parts[0].isdigit():
        return None
    minor = parts[1][: len(parts[1]) - len(parts[1].lstrip("0123456789"))]
    return (int(parts[0]), int(minor)) if minor else None


def _self_check(f) -> bool:
    """The compiled filter against the recursion written out, on dyadic numbers (exact in double)."""
    b = np.array([0.5, 0.25, 0.125])
    a = np.array([1.0, -0.5, 0.25])
    x = np.array([1.0, 2.0, -1.0, 0.5, 0.0, 0.0])
    want = np.zeros(x.size)
    for k in range(x.size):
        acc = sum(b[i] * x[k - i] for i in range(3) if k - i >= 0)
        want[k] = acc - sum(a[i] * want[k - i] for i in (1, 2) if k - i >= 0)
    got = f(b, a, x, -1)
    zc = f(b.astype(complex), a.astype(complex), (1j * x).astype(complex), -1)
    return (
        isinstance(got, np.ndarray) and got.dtype == float and np.array_equal(got, want)
        and isinstance(zc, np.ndarray) and np.array_equal(zc, 1j * want)
    )


@functools.cache
def _compiled():
    """scipy's ``_linear_filter``, loaded without ``scipy.signal``; None where it cannot be trusted."""
    import scipy

    version = _version(getattr(scipy, "__version__", ""))
    if version is None or version < _OLDEST or version[0] != 1:
        return None
    module = sys.modules.get(_NAME)
    try:
        if module is None:
            folder = Path(scipy.__file__).parent / "signal"
            path = next((folder / f"_sigtools{s}" for s in importlib.machinery.EXTENSION_SUFFIXES
                         if (folder / f"_sigtools{s}").is_file()), None)
            if path is None:
                return None
            spec = importlib.util.spec_from_file_location(_NAME, path)
            if spec is None or spec.loader is None:
                return None
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            # loading an extension may register it; a later ``import scipy.signal`` must load
            # (and bind as its attribute) its own copy, as if this module had never run
            if sys.modules.get(_NAME) is module:
                del sys.modules[_NAME]
        f = getattr(module, "_linear_filter", None)
        if f is None or not _self_check(f):
            return None
    except (ImportError, OSError, AttributeError, TypeError, ValueError):
        return None
    return f


def compiled_filter_in_use() -> bool:
    """True where :func:`lfilter` runs scipy's compiled filter without importing ``scipy.signal``."""
    return _compiled() is not None


def lfilter(b, a, x) -> np.ndarray:
    r"""``scipy.signal.lfilter(b, a, x)`` (1-D, from rest), bit for bit, without importing ``scipy.signal``.

    .. math::

        a_0 y_k = \sum_{i} b_i x_{k-i} - \sum_{i \ge 1} a_i y_{k-i}

    Parameters
    ----------
    b : (m,) array_like, real or complex
    a : (n + 1,) array_like, real or complex, ``a[0] != 0``
    x : (N,) array_like, real or complex

    Returns
    -------
    (N,) ndarray
        As ``scipy.signal.lfilter``: float where ``b``, ``a`` and ``x`` are real, else complex.
    """
    b = np.atleast_1d(b)
    a = np.atleast_1d(a)
    x = np.asarray(x)
    f = _compiled()
    if f is None or a.ndim != 1 or b.ndim != 1 or a.size < 2 or b.size == 0 or x.ndim != 1:
        # what the compiled call does not cover, or cannot be trusted here: the public function
        from scipy.signal import lfilter as scipy_lfilter

        return scipy_lfilter(b, a, x)
    return f(b, a, x, -1)
