r"""Exact discrete maps of one undamped mode under each simulator integrator.

One mode of :math:`G(s) = \sum_i \alpha_i/(s^2 + \omega_i^2)` with unit residue is
the oscillator :math:`\ddot\eta = -\omega^2\eta + f`, state
:math:`x = (\eta, \dot\eta)`,

.. math::

    A = \begin{pmatrix} 0 & 1 \\ -\omega^2 & 0 \end{pmatrix}, \quad
    B = \begin{pmatrix} 0 \\ 1 \end{pmatrix}, \quad C = (1, 0).

With the force :math:`u_k` held over :math:`[t_k, t_k + \Delta t)` and the
output sampled *before* step :math:`k` is integrated, an integrator's step is
:math:`x_{k+1} = A_d x_k + B_d u_k`, :math:`y_k = C x_k`, :math:`x_0 = 0`, so
:math:`y_k` depends on :math:`u_0, \dots, u_{k-1}` only. With
:math:`x = \omega\Delta t`:

``"zoh"`` (exact continuous dynamics, force held: the matrix exponential)

.. math::

    A_d = \begin{pmatrix} \cos x & \sin x/\omega \\ -\omega\sin x & \cos x \end{pmatrix},
    \quad B_d = \begin{pmatrix} (1-\cos x)/\omega^2 \\ \sin x/\omega \end{pmatrix};

``"Euler"``, ``"implicitfast"``, ``"implicit"`` (semi-implicit Euler; identical
for undamped models): :math:`v^+ = v + \Delta t(-\omega^2 q + u)`,
:math:`q^+ = q + \Delta t v^+`,

.. math::

    A_d = \begin{pmatrix} 1 - x^2 & \Delta t \\ -\omega^2\Delta t & 1 \end{pmatrix},
    \quad B_d = \begin{pmatrix} \Delta t^2 \\ \Delta t \end{pmatrix};

``"RK4"`` (classical Runge-Kutta, :math:`R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`)

.. math::

    A_d = R(\Delta t A), \quad
    B_d = \Delta t\,(I + \Delta t A/2 + \Delta t^2 A^2/6 + \Delta t^3 A^3/24)\,B .

Each map is the second-order recursion
:math:`H(z) = (b_1 z^{-1} + b_2 z^{-2})/(1 + a_1 z^{-1} + a_2 z^{-2})` with
:math:`a_1 = -\operatorname{tr} A_d`, :math:`a_2 = \det A_d`,
:math:`b_1 = B_{d,1}`, :math:`b_2 = A_{d,12}B_{d,2} - A_{d,22}B_{d,1}`, which
scipy's compiled ``lfilter`` runs (:func:`physzeros.identify.recursion.lfilter`,
loaded without the rest of ``scipy.signal``). The rigid-body mode is
:math:`\omega = 0` of the same maps (a double pole at :math:`z = 1`). Derivatives
with respect to :math:`\omega` come from the complex-step method (every
coefficient is analytic in :math:`\omega`, and so is the recursion), exact to
rounding with no step size to tune.

This module is pure numpy/scipy: it knows nothing of MuJoCo, MJCF or matrices
M, K (docs/theory.md, section 6).

References
----------
.. [1] docs/theory.md, section 6 (the integrators' maps, checked against MuJoCo's
   one-step map).
.. [2] J. R. R. A. Martins, P. Sturdza, J. J. Alonso, "The complex-step
   derivative approximation", ACM Trans. Math. Softw. 29(3), 245-262 (2003).
.. [3] E. Hairer, G. Wanner, C. Lubich, *Geometric Numerical Integration*,
   2nd ed., Springer (2006), Sec. I.1 (symplectic Euler).
"""

from __future__ import annotations

import functools

import numpy as np

from physzeros.algebra.integrators import canonical_integrator
from physzeros.errors import InputError
from physzeros.identify import recursion as _recursion_module
from physzeros.identify.recursion import lfilter

__all__ = [
    "mode_matrices",
    "mode_coefficients",
    "mode_eigenvalue",
    "omegas_from_angles",
    "mode_responses",
    "mode_responses_and_derivatives",
    "mode_responses_statespace",
]

#: Complex-step size (relative to omega): far below rounding, so the real part
#: is the value and imag/h the derivative, both to full precision.
_CSTEP = 1e-30


def _omegas(omegas) -> np.ndarray:
    w = np.atleast_1d(np.asarray(omegas))
    if w.ndim != 1:
        raise InputError(f"omegas must be 1-D, got shape {w.shape}")
    if not np.iscomplexobj(w):
        w = w.astype(float)
    return w


def _dt(dt) -> float:
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise InputError(f"dt must be a finite time step > 0 s, got {dt!r}")
    return dt


def _sinc(h):
    """sin(h)/h, analytic (complex arguments allowed), exact at h = 0."""
    h = np.asarray(h)
    small = np.abs(h) < 1e-3
    hs = np.where(small, 1.0, h)
    h2 = h * h
    return np.where(small, 1.0 - h2 / 6.0 + h2 * h2 / 120.0, np.sin(hs) / hs)


def mode_matrices(omegas, dt: float, *, integrator: str) -> tuple[np.ndarray, np.ndarray]:
    r"""The one-step map :math:`(A_d, B_d)` of unit modes.

    Parameters
    ----------
    omegas : (n,) array_like, rad/s
        Natural frequencies (0 for a rigid-body mode). Complex values are
        allowed (complex-step differentiation).
    dt : float, s
        Time step.
    integrator : str
        One of :data:`~physzeros.algebra.integrators.RECORD_INTEGRATORS`.

    Returns
    -------
    Ad : (n, 2, 2) ndarray
    Bd : (n, 2) ndarray
        State ``(displacement, velocity)``; force input.
    """
    kind = canonical_integrator(integrator)
    dt = _dt(dt)
    w = _omegas(omegas)
    x = w * dt
    x2 = x * x
    one = np.ones_like(x)
    if kind == "zoh":
        c = np.cos(x)
        sx = dt * _sinc(x)  # sin(x)/omega
        g = 0.5 * dt * dt * _sinc(0.5 * x) ** 2  # (1 - cos x)/omega^2
        Ad = np.stack([np.stack([c, sx], -1), np.stack([-w * w * sx, c], -1)], -2)
        Bd = np.stack([g, sx], -1)
    elif kind == "euler":
        Ad = np.stack([np.stack([1.0 - x2, dt * one], -1), np.stack([-w * w * dt, one], -1)], -2)
        Bd = np.stack([dt * dt * one, dt * one], -1)
    else:  # rk4: R(dt A) = c I + dt s A, with A^2 = -omega^2 I
        c = 1.0 - x2 / 2.0 + x2 * x2 / 24.0
        s = 1.0 - x2 / 6.0
        Ad = np.stack([np.stack([c, dt * s], -1), np.stack([-w * w * dt * s, c], -1)], -2)
        Bd = np.stack([dt * dt * (0.5 - x2 / 24.0), dt * s], -1)
    return Ad, Bd


def mode_coefficients(omegas, dt: float, *, integrator: str) -> tuple[np.ndarray, np.ndarray]:
    r"""Numerator and denominator of each unit mode's discrete transfer function.

    .. math::

        H(z) = \frac{b_1 z^{-1} + b_2 z^{-2}}{1 + a_1 z^{-1} + a_2 z^{-2}},

    in closed form per integrator (zoh: :math:`a = (1, -2\cos x, 1)`,
    :math:`b_1 = b_2 = (1-\cos x)/\omega^2`; Euler: :math:`a = (1, x^2 - 2, 1)`,
    :math:`b = (0, \Delta t^2, 0)`; RK4 from :math:`A_d, B_d` above).

    Parameters
    ----------
    omegas : (n,) array_like, rad/s (complex allowed)
    dt : float, s
    integrator : str

    Returns
    -------
    b : (n, 3) ndarray
        ``[0, b1, b2]`` (the leading 0: y_k is read before step k).
    a : (n, 3) ndarray
        ``[1, a1, a2]``.
    """
    Ad, Bd = mode_matrices(omegas, dt, integrator=integrator)
    a1 = -(Ad[:, 0, 0] + Ad[:, 1, 1])
    a2 = Ad[:, 0, 0] * Ad[:, 1, 1] - Ad[:, 0, 1] * Ad[:, 1, 0]
    b1 = Bd[:, 0]
    b2 = Ad[:, 0, 1] * Bd[:, 1] - Ad[:, 1, 1] * Bd[:, 0]
    kind = canonical_integrator(integrator)
    if kind in ("zoh", "euler"):
        a2 = np.ones_like(a2)  # det = 1 exactly (area-preserving maps)
    if kind == "zoh":
        b2 = b1  # (1 - cos x)/omega^2 twice, exactly
    zero = np.zeros_like(a1)
    b = np.stack([zero, b1, b2], -1)
    a = np.stack([np.ones_like(a1), a1, a2], -1)
    return b, a


def mode_eigenvalue(omegas, dt: float, *, integrator: str) -> np.ndarray:
    r"""The discrete eigenvalue :math:`p` (upper half-plane) of each unit mode.

    zoh: :math:`e^{jx}`; Euler: :math:`e^{j\theta}` with
    :math:`\cos\theta = 1 - x^2/2`; RK4: :math:`R(jx)`.

    Returns
    -------
    (n,) complex ndarray
    """
    kind = canonical_integrator(integrator)
    x = _omegas(omegas).astype(float) * _dt(dt)
    if kind == "zoh":
        return np.exp(1j * x)
    if kind == "euler":
        return (1.0 - x * x / 2.0) + 1j * x * np.sqrt(np.maximum(1.0 - x * x / 4.0, 0.0))
    z = 1j * x
    return 1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0


def omegas_from_angles(theta, dt: float, *, integrator: str) -> np.ndarray:
    r"""Invert the integrator's map: the :math:`\omega` whose discrete eigenvalue has angle ``theta``.

    zoh: :math:`\omega = \theta/\Delta t`; Euler: :math:`\omega = 2\sin(\theta/2)/\Delta t`;
    RK4: Newton's method on :math:`\arg R(jx) = \theta`, started at :math:`x = \theta`
    (angles are clipped to those of :math:`0 \le x \le 2.4`, where the angle increases).

    Parameters
    ----------
    theta : (n,) array_like, rad per step, in [0, pi]
    dt : float, s
    integrator : str

    Returns
    -------
    (n,) ndarray, rad/s
    """
    kind = canonical_integrator(integrator)
    dt = _dt(dt)
    th = np.abs(np.atleast_1d(np.asarray(theta, dtype=float)))
    if kind == "zoh":
        return th / dt
    if kind == "euler":
        return 2.0 * np.sin(np.minimum(th, np.pi) / 2.0) / dt
    x_hi = _X_MAX_RK4
    th = np.minimum(th, _rk4_angle_cap())
    return np.abs(_newton_rk4(th, x_hi)) / dt


@functools.cache
def _rk4_angle_cap() -> np.float64:
    """The largest angle the RK4 inversion takes, ``_angle_rk4(np.array([_X_MAX_RK4]))[0]`` (computed once)."""
    return _angle_rk4(np.array([_X_MAX_RK4]))[0]


#: Newton iterations of the RK4 angle inversion at most.
_NEWTON_RK4 = 40


def _newton_rk4(th: np.ndarray, x_hi: float, *, cycles: bool = True) -> np.ndarray:
    """Newton's method on arg R(jx) = th from x = th, at most ``_NEWTON_RK4`` iterations.

    The iteration is a fixed map of x, so once an iterate repeats the one two
    iterations back (rounding makes some angles alternate between two
    neighbouring floats for ever) the rest is known: the iterate of the last
    iteration is the one of the same parity. ``cycles=False`` is the slow twin
    that runs every iteration with the formulas written out (bit-identical,
    tested); the fast one also computes each of R(jx)'s parts once per
    iteration (the angle and its derivative share them: the same operations
    on the same numbers) through the ufuncs themselves, without their wrappers.
    """
    if not cycles:
        return _newton_rk4_slow(th, x_hi)
    if th.ndim == 1 and th.size <= _NEWTON_SCALAR:
        return _newton_rk4_scalar(th, x_hi)
    x = th.copy()
    prev = None
    mul, sub, add, div = np.multiply, np.subtract, np.add, np.divide
    for it in range(_NEWTON_RK4):
        x2 = mul(x, x)
        a = sub(1.0, div(x2, 2.0))  # 1 - x^2/2
        re = add(a, div(mul(x2, x2), 24.0))
        t = div(mul(x2, x), 6.0)  # x^3/6
        im = sub(x, t)
        # d arg R(jx)/dx = (re im' - im re') / |R|^2 > 0 on [0, x_hi]
        d = div(sub(mul(re, a), mul(im, add(np.negative(x), t))), add(mul(re, re), mul(im, im)))
        step = div(sub(np.arctan2(im, re), th), d)
        x_new = _clip(sub(x, step), 0.0, x_hi)
        # at a fixed point every later iteration returns the same x: stop there too
        if (x_new == x).all() or (np.abs(step) <= mul(1e-16, np.maximum(np.abs(x_new), 1e-300))).all():
            return x_new
        if prev is not None and (x_new == prev).all():
            # a 2-cycle (the stopping tests above repeat with it, so they never pass): the
            # remaining iterations alternate x, x_new, x, ...; the last one is of this parity
            return x_new if (_NEWTON_RK4 - 1 - it) % 2 == 0 else x
        prev, x = x, x_new
    return x


#: Angles up to which :func:`_newton_rk4` iterates on Python floats (:func:`_newton_rk4_scalar`) instead of arrays.
_NEWTON_SCALAR = 4


def _newton_rk4_scalar(th: np.ndarray, x_hi: float) -> np.ndarray:
    """:func:`_newton_rk4` of a few angles (1-D ``th``) on Python floats: the same iterations, the same
    stopping tests on all the angles together, bit for bit (tested against the array path and the slow twin).

    Python's float arithmetic is IEEE double, as numpy's float64 loops (each +, -, *, / correctly rounded,
    the same operations in the same order); the angle goes through numpy's ``arctan2`` loop on the array of
    all the angles, as in the array path; the clip and the maximum follow numpy's comparisons (a NaN passes
    through). For the two or three angles of one record, a fifth of the array path's cost (about 20 ufunc
    calls per iteration on two-element arrays).
    """
    th_l = th.tolist()
    x = th_l
    prev = None
    arctan2 = np.arctan2
    for it in range(_NEWTON_RK4):
        res, ims, ds = [], [], []
        for xi in x:
            x2 = xi * xi
            a = 1.0 - x2 / 2.0
            re = a + x2 * x2 / 24.0
            t = x2 * xi / 6.0
            im = xi - t
            res.append(re)
            ims.append(im)
            ds.append((re * a - im * (-xi + t)) / (re * re + im * im))
        ang = arctan2(np.array(ims), np.array(res)).tolist()
        x_new = []
        done_step = True
        for xi, an, ti, di in zip(x, ang, th_l, ds):
            step = (an - ti) / di
            v = xi - step
            v = v if (v > 0.0 or v != v) else 0.0  # numpy's clip: max(v, 0), then min(., x_hi)
            v = v if (v < x_hi or v != v) else x_hi
            av = abs(v)
            if not abs(step) <= 1e-16 * (av if (av >= 1e-300 or av != av) else 1e-300):
                done_step = False
            x_new.append(v)
        if x_new == x or done_step:
            return np.array(x_new)
        if prev is not None and x_new == prev:
            return np.array(x_new if (_NEWTON_RK4 - 1 - it) % 2 == 0 else x)
        prev, x = x, x_new
    return np.array(x)


#: numpy's clip ufunc (``np.clip`` without its Python wrapper; the same loop).
_clip = np.clip if not hasattr(np, "_core") or not hasattr(np._core.umath, "clip") else np._core.umath.clip


def _newton_rk4_slow(th: np.ndarray, x_hi: float) -> np.ndarray:
    """The slow twin of :func:`_newton_rk4`: all ``_NEWTON_RK4`` iterations, formulas written out."""
    x = th.copy()
    for _ in range(_NEWTON_RK4):
        x2 = x * x
        re = 1.0 - x2 / 2.0 + x2 * x2 / 24.0
        im = x - x2 * x / 6.0
        d = (re * (1.0 - x2 / 2.0) - im * (-x + x2 * x / 6.0)) / (re * re + im * im)
        step = (_angle_rk4(x) - th) / d
        x_new = np.clip(x - step, 0.0, x_hi)
        if np.array_equal(x_new, x) or np.all(np.abs(step) <= 1e-16 * np.maximum(np.abs(x_new), 1e-300)):
            return x_new
        x = x_new
    return x


#: Largest omega*dt at which RK4's eigenvalue angle still increases with omega.
_X_MAX_RK4 = 2.4


def _angle_rk4(x):
    x2 = x * x
    return np.arctan2(x - x2 * x / 6.0, 1.0 - x2 / 2.0 + x2 * x2 / 24.0)


def _inputs(u) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    if u.ndim != 1:
        raise InputError(f"u must be a 1-D force sequence, got shape {u.shape}")
    return u


#: Below this omega*dt a mode runs through the real second-order recursion
#: (exact for the rigid-body mode, whose coefficients are integers times
#: dt^2/2); above it, through the complex first-order form, whose pole angle is
#: exact to rounding (the real form's a1 = -2 cos x fixes the angle only to
#: eps/x, a relative frequency error of eps/x^2: 3e-11 at x = 0.002).
_X_COMPLEX = 1e-6


def _pole(x, dt: "float | np.ndarray", kind: str):
    """Upper discrete eigenvalue p(x) and dp/domega, computed without cancellation."""
    if kind == "zoh":
        p = np.exp(1j * x)
        return p, 1j * dt * p
    if kind == "euler":
        q = np.sqrt(1.0 - x * x / 4.0)
        p = (1.0 - x * x / 2.0) + 1j * x * q
        return p, dt * (-x + 1j * (1.0 - x * x / 2.0) / q)
    x2 = x * x
    p = (1.0 - x2 / 2.0 + x2 * x2 / 24.0) + 1j * (x - x2 * x / 6.0)
    return p, dt * ((-x + x2 * x / 6.0) + 1j * (1.0 - x2 / 2.0))


def _b_coefficients(w: np.ndarray, dt: "float | np.ndarray", kind: str) -> tuple[np.ndarray, np.ndarray]:
    """``(b1, b2)`` of :func:`mode_coefficients` in closed form, with the same operations.

    The lean twin of ``mode_coefficients(w, dt)[0][:, 1:]`` (no 2x2 matrices
    are built); bit-identical to it, real or complex ``w`` (tested).
    """
    x = w * dt
    if kind == "zoh":
        b1 = 0.5 * dt * dt * _sinc(0.5 * x) ** 2
        return b1, b1
    if kind == "euler":
        b1 = dt * dt * np.ones_like(x)
        return b1, np.zeros_like(x)  # dt dt - dt dt: exactly 0
    x2 = x * x
    c = 1.0 - x2 / 2.0 + x2 * x2 / 24.0
    s = 1.0 - x2 / 6.0
    b1 = dt * dt * (0.5 - x2 / 24.0)
    return b1, (dt * s) * (dt * s) - c * b1


def _modal_form(w: np.ndarray, dt: "float | np.ndarray", kind: str, integrator: str):
    r"""Pole p, residue r of :math:`H = r/(z-p) + \bar r/(z-\bar p)`, and their omega-derivatives.

    ``dt`` (s): one step, or one per mode (many records' modes at once: every operation is
    elementwise, so each mode's numbers are those of its record alone, tested).
    """
    x = w * dt
    p, dp = _pole(x, dt, kind)
    eps = _CSTEP * np.maximum(np.abs(w), 1.0)
    b1c, b2c = _b_coefficients(w + 1j * eps, dt, kind)
    b1, b2 = b1c.real, b2c.real
    db1, db2 = b1c.imag / eps, b2c.imag / eps
    den = p - np.conj(p)  # 2j Im p, exact to rounding
    dden = dp - np.conj(dp)
    num = b1 * p + b2
    dnum = db1 * p + b1 * dp + db2
    r = num / den
    dr = (dnum * den - num * dden) / den**2
    return p, dp, r, dr


#: omega dt above which each integrator's map is no oscillating mode (:func:`_check_omega`).
_X_LIMIT = {"euler": 2.0, "rk4": _X_MAX_RK4, "zoh": np.pi}


def _check_omega(w: np.ndarray, dt: float, kind: str) -> None:
    x = np.abs(w) * dt
    lim = _X_LIMIT[kind]
    if np.any(x > lim):
        raise InputError(
            f"omega*dt must stay below {lim:g} for the {kind} map (an oscillating mode), got {x.max():.6g}"
        )


def mode_responses(omegas, u, dt: float, *, integrator: str) -> np.ndarray:
    r"""Responses :math:`h_i = H_i(z)\,u` of unit modes to a held force sequence.

    A mode with :math:`\omega\Delta t > 10^{-6}` runs as
    :math:`g_k = p\,g_{k-1} + u_{k-1}`, :math:`h = 2\,\mathrm{Re}(r g)` (its
    partial fractions, pole angle exact to rounding); slower modes, the
    rigid-body mode included, run the real recursion of
    :func:`mode_coefficients`.

    Parameters
    ----------
    omegas : (n,) array_like, rad/s, >= 0
    u : (N,) array_like, N (force held over each step)
    dt : float, s
    integrator : str

    Returns
    -------
    (n, N) ndarray
        Displacement per unit residue at the pre-step instants
        :math:`t_k = k\Delta t`; ``h[:, 0] == 0``.
    """
    return _responses(omegas, u, dt, integrator, derivatives=False)[0]


def mode_responses_and_derivatives(omegas, u, dt: float, *, integrator: str) -> tuple[np.ndarray, np.ndarray]:
    r"""Responses of unit modes and their derivatives with respect to :math:`\omega`.

    For the complex first-order form,
    :math:`\partial h/\partial\omega = 2\,\mathrm{Re}(r' g + r p' G g)` with
    :math:`G = z^{-1}/(1 - p z^{-1})` (since :math:`\partial G/\partial p = G^2`);
    for the real form, one complex-step recursion
    :math:`H(\omega + j\epsilon)u = h + j\epsilon\,\partial h/\partial\omega + O(\epsilon^2)`.

    Parameters
    ----------
    omegas : (n,) array_like, rad/s
    u : (N,) array_like, N
    dt : float, s
    integrator : str

    Returns
    -------
    h : (n, N) ndarray
        As :func:`mode_responses`.
    dh : (n, N) ndarray
        :math:`\partial h_i/\partial\omega_i`, displacement per unit residue per rad/s.
    """
    return _responses(omegas, u, dt, integrator, derivatives=True)


#: Longest input head (samples before the force ends) the closed-form free
#: response takes; longer heads run the recursion in lfilter.
_HEAD_MAX = 16


def _responses(omegas, u, dt, integrator, *, derivatives: bool, closed_form: bool = True):
    kind = canonical_integrator(integrator)
    dt = _dt(dt)
    u = _inputs(u)
    w = np.abs(_omegas(omegas).astype(float))
    _check_omega(w, dt, kind)
    n = w.size
    h = np.empty((n, u.size))
    dh = np.empty((n, u.size)) if derivatives else None
    cplx = w * dt > _X_COMPLEX
    if np.any(cplx):
        idx = np.flatnonzero(cplx)
        p, dp, r, dr = _modal_form(w[idx], dt, kind, integrator)
        nz = np.flatnonzero(u)
        head = int(nz[-1]) + 1 if nz.size else 0
        if closed_form and head <= _HEAD_MAX and u.size > head:
            g, g2 = _free_tail(p, u, head, derivatives)
        else:
            g, g2 = _recursion(p, u, derivatives)
        h[idx] = 2.0 * (r[:, None] * g).real
        if derivatives:
            assert dh is not None
            dh[idx] = 2.0 * (dr[:, None] * g + (r * dp)[:, None] * g2).real
    for i in np.flatnonzero(~cplx):
        eps = _CSTEP * max(w[i], 1.0)
        b, a = mode_coefficients(np.array([w[i] + 1j * eps]), dt, integrator=integrator)
        z = lfilter(b[0], a[0], u)
        h[i] = z.real
        if derivatives:
            assert dh is not None
            dh[i] = z.imag / eps
    return h, dh


def rigid_response(u: np.ndarray, dt: float, kind: str) -> np.ndarray:
    """``mode_responses([0.0], u, dt, integrator=kind)[0]``, the rigid-body mode's response, bit for bit.

    That path runs the complex-step recursion at omega = 0 + 1e-30j and keeps
    its real part; there every coefficient's imaginary part is exactly 0, so
    the real part is the real recursion of the real coefficients
    (:func:`_rigid_coefficients`, the same numbers), at a fifth of the cost
    (tested bit for bit, the signs of zeros included). ``u`` a float (N,)
    array, ``dt`` > 0 (s), ``kind`` canonical.
    """
    b, a = _rigid_coefficients(float(dt), kind)
    return lfilter(b, a, u)


def _rigid_coefficients(dt: float, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """``mode_coefficients([0.0], dt)`` in closed form, row 0: the maps at omega = 0 (bit for bit, tested)."""
    if kind == "zoh":
        b1 = 0.5 * dt * dt
        b = (0.0, b1, b1)
    elif kind == "euler":
        b = (0.0, dt * dt, dt * dt - dt * dt)
    else:  # rk4: Bd = dt (dt/2, 1), b2 = Ad01 Bd1 - Ad11 Bd0
        b1 = dt * dt * 0.5
        b = (0.0, b1, dt * dt - b1)
    return np.array(b), np.array([1.0, -2.0, 1.0])


def input_head(u: np.ndarray) -> int:
    """Samples up to the last nonzero force (0 for a zero force): the head :func:`_responses` runs
    before a force that ends; :func:`responses_planned` takes it once per record."""
    if u.size and u[-1] != 0:  # a force to the end (a persistent input): no scan
        return int(u.size)
    nz = np.flatnonzero(u)
    return int(nz[-1]) + 1 if nz.size else 0


def responses_planned(w: np.ndarray, u: np.ndarray, dt: float, kind: str, head: int, derivatives: bool,
                      by_mode: bool = False):
    """:func:`_responses` for a caller that evaluates one record many times: ``(h, dh)`` bit for bit.

    ``w`` (n,) float array of omegas >= 0 (rad/s), ``u`` (N,) float array, ``dt``
    a float > 0 (s), ``kind`` the canonical integrator name and ``head``
    :func:`input_head` of ``u``, all already checked; the per-call checks and
    conversions of the public functions are skipped, the arithmetic is theirs.
    A mode below the complex form's ``_X_COMPLEX`` goes the general way.
    Raises InputError for an omega dt beyond the map's oscillating range, as they do.
    ``by_mode``: the modal form by :func:`modal_form_by_mode` (rounding-level, not bit for bit).
    """
    if not complex_form(w, dt, kind):
        return _responses(w, u, dt, kind, derivatives=derivatives)
    modal = modal_form_by_mode(w, dt, kind) if by_mode else _modal_form(w, dt, kind, kind)
    return responses_of_modal_form(modal, u, head, derivatives)


def modal_form_by_mode(w: np.ndarray, dt: float, kind: str) -> tuple:
    """:func:`_modal_form` ``(p, dp, r, dr)`` of each mode of ``w`` (rad/s) alone, in scalar arithmetic, stacked.

    The same formulas on Python and numpy scalars instead of arrays: for the few modes of one record a
    fifth of the array path's cost under RK4 (whose maps are products and sums: ~60 array operations of
    two elements each, 45 against 9 us for two modes), the same under zoh. Not bit for bit: numpy's
    array loops and its scalar arithmetic may round a complex product or quotient differently (up to
    ~1e-15 relative, tested); the persistent-input start's fit uses it, the pulses' paths do not.
    ``dt`` a float > 0 (s), ``kind`` canonical; four complex (n,) arrays.
    """
    parts = [_modal_form(x, dt, kind, kind) for x in w.tolist()]
    return tuple(np.array([t[i] for t in parts], dtype=complex) for i in range(4))


def complex_form(w: np.ndarray, dt, kind: str) -> bool:
    """Whether every mode of ``w`` (rad/s) runs the complex first-order form in :func:`responses_planned`
    (omega dt above ``_X_COMPLEX`` and inside the map's oscillating range; ``dt`` s, a float or one per mode)."""
    if type(dt) is float and w.dtype == np.float64 and w.ndim == 1 and w.size <= _NEWTON_SCALAR:
        # a few modes of one record: the same products and comparisons on Python floats
        lim = _X_LIMIT[kind]
        return all(abs(v) <= lim and v > _X_COMPLEX for v in (wi * dt for wi in w.tolist()))
    x = w * dt
    return not ((np.abs(x) > _X_LIMIT[kind]).any() or not (x > _X_COMPLEX).all())


def responses_of_modal_form(modal: tuple, u: np.ndarray, head: int, derivatives: bool):
    """:func:`responses_planned` from the modes' :func:`_modal_form` ``(p, dp, r, dr)``, already computed
    (the batched identifier computes many records' at once: elementwise, the same bits)."""
    p, dp, r, dr = modal
    if head <= _HEAD_MAX and u.size > head:
        g, g2 = _free_tail(p, u, head, derivatives)
    else:
        g, g2 = _recursion(p, u, derivatives)
    h = np.multiply((r[:, None] * g).real, 2.0)
    if not derivatives:
        return h, None
    # dr g + (r dp) g2 in g's and g2's own memory (fresh arrays of this call): the same products and
    # sum as the general path's, two complex (k, N) temporaries fewer (~2 us of ~16 on 871 samples)
    np.multiply(dr[:, None], g, out=g)
    np.multiply((r * dp)[:, None], g2, out=g2)
    np.add(g, g2, out=g)
    return h, np.multiply(g.real, 2.0)


def _recursion(p: np.ndarray, u: np.ndarray, derivatives: bool):
    r""":math:`g = G u` and :math:`g_2 = G g`, :math:`G = z^{-1}/(1 - p z^{-1})`, one lfilter per pole."""
    g = np.empty((p.size, u.size), dtype=complex)
    g2 = np.empty_like(g) if derivatives else None
    f = _recursion_module._compiled()
    # the compiled filter itself where lfilter would call it (1-D arrays, a first-order denominator):
    # the same call without the wrapper's conversions
    run = lfilter if f is None or u.ndim != 1 else (lambda b, a, x: f(b, a, x, -1))
    for j in range(p.size):
        den = np.array([1.0, -p[j]])
        g[j] = run(_ONE_DELAY, den, u)
        if derivatives:
            assert g2 is not None
            g2[j] = run(_ONE_DELAY, den, g[j])
    return g, g2


def _free_tail(p: np.ndarray, u: np.ndarray, head: int, derivatives: bool):
    r""":func:`_recursion` for a force that ends: ``u[k] == 0`` for ``k >= head``.

    The first ``head`` steps run the recursion for all poles at once; after
    them the response is free, :math:`g_{m+j} = p^j g_m` and
    :math:`g_{2,m+j} = p^j g_{2,m} + j\,p^{j-1} g_m` (:math:`m` = ``head``),
    with the powers from one running product per pole (``cumprod``: the same
    multiplications the recursion makes).
    """
    n, N = p.size, u.size
    g = np.empty((n, N), dtype=complex)
    g2 = np.empty_like(g) if derivatives else None
    gk = np.zeros(n, dtype=complex)
    g2k = np.zeros(n, dtype=complex)
    for k in range(head):
        g[:, k] = gk
        if derivatives:
            assert g2 is not None
            g2[:, k] = g2k
            g2k = p * g2k + gk
        gk = p * gk + u[k]
    P = np.empty((n, N - head), dtype=complex)
    P[:, 0] = 1.0
    P[:, 1:] = p[:, None]
    np.cumprod(P, axis=1, out=P)
    g[:, head:] = gk[:, None] * P
    if derivatives:
        assert g2 is not None
        g2[:, head:] = g2k[:, None] * P
        if N - head > 1:
            j = np.arange(1, N - head)
            g2[:, head + 1 :] += (j * gk[:, None]) * P[:, :-1]
    return g, g2


_ONE_DELAY = np.array([0.0, 1.0])


def mode_responses_statespace(omegas, u, dt: float, *, integrator: str) -> np.ndarray:
    """The slow, obvious twin of :func:`mode_responses`: a loop over :math:`x_{k+1} = A_d x_k + B_d u_k`.

    Same parameters and return value; for tests.
    """
    u = _inputs(u)
    Ad, Bd = mode_matrices(_omegas(omegas).astype(float), dt, integrator=integrator)
    n = Ad.shape[0]
    out = np.zeros((n, u.size))
    x = np.zeros((n, 2))
    for k in range(u.size):
        out[:, k] = x[:, 0]
        x = np.einsum("nij,nj->ni", Ad, x) + Bd * u[k]
    return out
