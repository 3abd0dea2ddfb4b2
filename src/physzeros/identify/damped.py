r"""Black-box identification of a damped modal model from one force-displacement record.

The record is a force :math:`u_k` held over each step and the displacement
:math:`y_k` read before step :math:`k`, from rest. The model is

.. math::

    G(s) = \frac{\alpha_R}{s^2} + \frac{\beta_R}{s} + \sum_i \frac{r_i}{s - p_i}

(:class:`~physzeros.algebra.damping.DampedModalModel`). For the maps that
are a function of :math:`h A` alone, each continuous pole maps on its own:
a mode :math:`\xi' = p\,\xi + u` steps as :math:`\xi_{k+1} = \mu\,\xi_k +
\beta\,u_k` with

- RK4: :math:`\mu = R(hp)`, :math:`R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`,
  :math:`\beta = h\,(R(hp) - 1)/(hp)` (the polynomial
  :math:`h(1 + z/2 + z^2/6 + z^3/24)`);
- ``zoh`` (exact sampling): :math:`\mu = e^{hp}`, :math:`\beta = h\,(e^{hp} - 1)/(hp)`;

and the rigid-body Jordan pair steps exactly under both (:math:`A^2 = 0`).
So the record is inverted exactly, whatever the damping: the poles are fitted
in the continuous plane and mapped forward, never approximated. The
identification:

1. *Start.* The strided Hankel subspace of :mod:`physzeros.identify.subspace`
   gives discrete poles at each rank; each maps back through the inverse of
   :math:`R` (the root of the quartic :math:`R(z) = \mu` nearest to
   :math:`\log\mu`) or the logarithm.
2. *Refine.* Levenberg-Marquardt on the variable-projection residual over the
   continuous poles, residues re-solved by linear least squares each time.
3. *Order.* Ranks grow until the relative residual reaches the noise-free
   floor (:data:`FLOOR`), or three more ranks have not halved it (the noise
   floor); the best fit so far is kept. A noise-free record goes straight to
   the rank its Hankel singular values show (a gap below :data:`RANK_GAP`)
   and keeps that fit when it reaches the floor: the search's own result, without its
   lower ranks' fits (:func:`_jump`).
4. *Prune.* Terms (:math:`\alpha_R`, :math:`\beta_R`, a residue) below three
   standard errors or :data:`TERM_RTOL` of the largest are dropped and the
   rest refitted; standard errors from :math:`s^2 (J^TJ)^{-1}` of the final
   joint Jacobian, propagated to the zeros' real parts by finite differences;
   a zero whose uncertainty exceeds its magnitude is not resolved from
   infinity and is dropped.

Euler, implicit and implicitfast: their maps contain :math:`(M + hC_\text{impl})^{-1}`
(Euler makes joint damping implicit and tendon damping explicit;
implicit(fast) both implicit), which decouples by mode only when the
implicit part of C is itself modal (proportional damping). A black-box record
does not say which damping was implicit. implicit and implicitfast records are
inverted exactly when the damping's implicit part is modal: a mode's map is
:math:`v^+ = (v - hkq + hu)/(1 + hc)`, :math:`q^+ = q + hv^+`, so a discrete
pair gives :math:`\det = 1/(1 + hc)` and :math:`\mathrm{tr} = 1 + (1 - h^2k)/(1 + hc)`.
Measured on one step of MuJoCo 4: the implicit matrix is :math:`M + h\,\mathrm{diag}(C)`
for a fixed tendon across bodies that are separate kinematic trees (the force
:math:`-Cv` itself is complete), so the map is modal for mass-proportional
joint damping of such chains and biased otherwise (stiffness-proportional
tendon damping: zeros off by 4.6e-4 relative on the shipped model).
:func:`physzeros.validate.damped.validate_damped` refuses the biased cases.

This module imports nothing that knows MJCF, M, K or MuJoCo.

References
----------
.. [1] G. H. Golub, V. Pereyra, "Separable nonlinear least squares: the
   variable projection method and its applications", Inverse Problems 19
   (2003) R1-R26.
.. [2] J.-N. Juang, R. S. Pappa, "An eigensystem realization algorithm for
   modal parameter identification and model reduction", J. Guidance 8(5),
   620-627 (1985).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from physzeros._checks import readonly as _readonly
from physzeros.algebra.damping import DampedModalModel, zero_type
from physzeros.cores import one_blas_thread
from physzeros.errors import IdentificationError, InputError
from physzeros.identify.discrete import lfilter
from physzeros.identify.subspace import Subspace

__all__ = ["FLOOR", "RANK_GAP", "TERM_RTOL", "DAMPED_MAPS", "DampedIdentification", "identify_damped"]

#: Noise-free records of a linear map fit to ~1e-13 of their size; an order whose
#: relative residual is below this is exact.
FLOOR = 1e-9
#: A term whose magnitude is below this fraction of the largest is rounding, not a mode.
TERM_RTOL = 1e-7
#: The maps inverted exactly for any viscous damping.
DAMPED_MAPS = ("RK4", "zoh")
#: MuJoCo's implicit maps, inverted exactly for modal (proportional) damping; a non-proportional
#: record is biased (the map's (M + h C)^-1 couples the modes).
IMPLICIT_MAPS = ("implicit", "implicitfast")


def _R(z):
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def _map(p: np.ndarray, dt: float, integrator: str) -> tuple[np.ndarray, np.ndarray]:
    """(mu, beta) of continuous poles p under the integrator's one-step map."""
    z = p * dt
    if integrator == "RK4":
        return _R(z), dt * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))
    return np.exp(z), dt * np.expm1(z) / z


def _inverse(mu: complex, dt: float, integrator: str) -> complex:
    """The continuous pole of a discrete one: exact inverse of the map (RK4: the quartic's root nearest log mu)."""
    if integrator in IMPLICIT_MAPS:
        return _inverse_implicit(mu, dt)
    guess = np.log(complex(mu))
    if integrator == "zoh":
        return guess / dt
    roots = np.roots([1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0 - complex(mu)])
    z = roots[np.argmin(np.abs(roots - guess))]
    return complex(z) / dt


def _inverse_implicit(mu: complex, dt: float) -> complex:
    """Continuous pole of a discrete one under the implicit map: a pair gives det = 1/(1 + h c) and
    trace = 1 + (1 - h^2 k)/(1 + h c); a real one is the damped rigid-body mode, mu = 1/(1 - h p)."""
    mu = complex(mu)
    h = dt
    if mu.imag == 0.0:
        return complex((1.0 - 1.0 / mu.real) / h)
    D, T = abs(mu) ** 2, 2.0 * mu.real
    c = (1.0 / D - 1.0) / h
    k = (1.0 - (T - 1.0) / D) / (h * h)
    return complex(-0.5 * c, np.sqrt(max(k - 0.25 * c * c, 0.0)))


@dataclass(frozen=True)
class DampedIdentification:
    """What the damped identifier found from a record alone.

    Attributes
    ----------
    model : DampedModalModel
        Poles (rad/s), residues, alpha_R, beta_R in the record's units (y per u).
    pole_std : (m,) ndarray, rad/s
        Standard error of each pole (magnitude of its complex error), in ``model.poles`` order.
    zeros : (z,) complex ndarray, rad/s
        The identified model's zeros.
    zero_re_std : (z,) ndarray, rad/s
        Standard error of each zero's real part.
    fit_residual : float
        ||y - y_fit|| / ||y||.
    integrator : str
        The map that was inverted.
    dt : float, s
        The record's step.
    """

    model: DampedModalModel
    pole_std: np.ndarray
    zeros: np.ndarray
    zero_re_std: np.ndarray
    fit_residual: float
    integrator: str
    dt: float

    def zero_types(self, *, sigmas: float = 3.0) -> tuple[str, ...]:
        """Each zero's type, or ``"UNDECIDED"`` when its real part is within ``sigmas`` standard errors of 0."""
        w = self.model.frequency_scale()
        out = []
        for z, sd in zip(self.zeros, self.zero_re_std):
            t = zero_type(z, scale=w)
            if z.imag != 0 and abs(z.real) <= sigmas * sd:
                t = "UNDECIDED"
            out.append(t)
        return tuple(out)

    def to_dict(self) -> dict:
        """JSON form: the model, the zeros with their types and real-part errors, the residual."""
        d = self.model.to_dict()
        d["poles"] = [{"re": float(p.real), "im": float(p.imag), "std": float(s)}
                      for p, s in zip(self.model.poles, self.pole_std)]
        d["zeros"] = [{"re": float(z.real), "im": float(z.imag), "type": t, "re_std": float(s)}
                      for z, t, s in zip(self.zeros, self.zero_types(), self.zero_re_std)]
        d["fit_residual"] = float(self.fit_residual)
        d["integrator"] = self.integrator
        return d

    def response(self, u) -> np.ndarray:
        """The identified model's record for the force ``u`` (same map and step)."""
        m = self.model
        cols, coefs = _columns_for(m, np.asarray(u, float), self.dt, self.integrator)
        return cols @ coefs


def _rigid_columns(u: np.ndarray, dt: float, integrator: str = "RK4") -> np.ndarray:
    """x1, x2 of the rigid pair x1' = x2, x2' = u under the map, pre-step samples from rest.

    RK4 and zoh: x1+ = x1 + h x2 + h^2 u / 2 (exact); implicit(fast): x2+ = x2 + h u, x1+ = x1 + h x2+.
    """
    half = 1.0 if integrator in IMPLICIT_MAPS else 0.5
    x2 = np.concatenate([[0.0], np.cumsum(dt * u)[:-1]])
    x1 = np.concatenate([[0.0], np.cumsum(dt * x2[:-1] + half * dt * dt * u[:-1])]) if u.size > 1 else np.zeros(1)
    return np.column_stack([x1[: u.size], x2])


def _implicit_pair(p: complex, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(num_q, num_v, den) of the implicit one-step map of the mode s^2 + c s + k with poles p, conj(p).

    v+ = (v - h k q + h u)/(1 + h c), q+ = q + h v+ (MuJoCo's implicit and implicitfast when the
    damping is modal).
    """
    c, k, h = -2.0 * p.real, abs(p) ** 2, dt
    g = 1.0 / (1.0 + h * c)
    a11, a12, a21, a22 = 1.0 - h * h * k * g, h * g, -h * k * g, g
    b1, b2 = h * h * g, h * g
    den = np.array([1.0, -(a11 + a22), a11 * a22 - a12 * a21])
    return (np.array([0.0, b1, a12 * b2 - a22 * b1]), np.array([0.0, b2, a21 * b1 - a11 * b2]), den)


def _mode_columns(p_pairs, p_real, u, dt, integrator):
    return _mode_columns_and_states(p_pairs, p_real, u, dt, integrator)[0]


def _mode_columns_and_states(p_pairs, p_real, u, dt, integrator):
    """The modes' columns, and (RK4, zoh) each mode's state xi (complex for a pair), for the Jacobian."""
    cols = []
    states: list[np.ndarray] = []
    if integrator in IMPLICIT_MAPS:
        for p in p_pairs:
            nq, nv, den = _implicit_pair(complex(p), dt)
            q, v = lfilter(nq, den, u), lfilter(nv, den, u)
            # r/(s-p) + conj = (n1 s + n0)/(s^2 + c s + k), n1 = 2 Re r, n0 = -2 Re(r conj p)
            cols += [2.0 * v - 2.0 * p.real * q, -2.0 * p.imag * q]
        for p in p_real:
            # the damped rigid-body mode's velocity (k = 0): backward Euler of v' = p v + u
            g = 1.0 / (1.0 - dt * float(p))
            cols.append(lfilter([0.0, dt * g], [1.0, -g], u))
        return cols, states
    for p in p_pairs:
        mu, be = _map(np.array([p]), dt, integrator)
        xi = lfilter([0.0, be[0]], [1.0, -mu[0]], u.astype(complex))
        cols += [2.0 * xi.real, -2.0 * xi.imag]
        states.append(xi)
    for p in p_real:
        mu, be = _map(np.array([complex(p)]), dt, integrator)
        xi = lfilter([0.0, be[0].real], [1.0, -mu[0].real], u)
        cols.append(xi)
        states.append(xi)
    return cols, states


def _map_derivative(p: complex, dt: float, integrator: str) -> tuple[complex, complex]:
    """(d mu/dp, d beta/dp) of :func:`_map` at one pole (complex-analytic derivatives)."""
    z = complex(p) * dt
    if integrator == "RK4":
        return dt * (1.0 + z * (1.0 + z * (0.5 + z / 6.0))), dt * dt * (0.5 + z * (1.0 / 3.0 + z / 8.0))
    e = np.exp(z)
    if abs(z) < 0.1:
        # (e^z (z - 1) + 1)/z^2 = sum_n (n + 1) z^n/(n + 2)!, free of the direct form's cancellation
        # (|z| < 0.1: the 14 terms leave < 1e-17)
        g, f, zn = 0.0j, 0.5, 1.0 + 0.0j
        for n in range(14):
            g += (n + 1) * f * zn
            zn *= z
            f /= n + 3
        return dt * e, dt * dt * g
    return dt * e, dt * dt * (e * (z - 1.0) + 1.0) / (z * z)


def _columns_for(m: DampedModalModel, u, dt, integrator):
    pairs = [p for p in m.poles if p.imag > 0]
    rpairs = [r for p, r in zip(m.poles, m.residues) if p.imag > 0]
    reals = [p.real for p in m.poles if p.imag == 0]
    rreal = [r.real for p, r in zip(m.poles, m.residues) if p.imag == 0]
    cols = [_rigid_columns(u, dt, integrator)]
    mode = _mode_columns(pairs, reals, u, dt, integrator)
    Phi = np.column_stack([cols[0]] + mode) if mode else cols[0]
    coefs = [m.alpha_R, m.beta_R] + [x for r in rpairs for x in (r.real, r.imag)] + rreal
    return Phi, np.array(coefs)


class _Problem:
    def __init__(self, u, y, dt, integrator, n_pairs, n_real, rigid, *, exact: bool = False):
        self.u, self.y, self.dt, self.integrator = u, y, dt, integrator
        self.n_pairs, self.n_real, self.rigid = n_pairs, n_real, rigid  # rigid: (alpha, beta) kept
        # the kept rigid-body columns: they depend on the record alone, so are built once
        rc = _rigid_columns(u, dt, integrator)
        self._rigid_cols = [col for keep, col in zip(rigid, rc.T) if keep]
        #: the Jacobian from the columns' analytic derivatives (:meth:`jac`, RK4 and zoh) when
        #: ``exact``, else by differences (see :func:`_identify` for which records take which)
        self.analytic = exact and integrator in DAMPED_MAPS
        self._last: tuple | None = None  # (x's bytes, Phi, c, the modes' states) of the last evaluation
        self._last_jac: tuple | None = None  # (x's bytes, jac(x)) of the last Jacobian

    def split(self, x):
        k = self.n_pairs
        pairs = x[:k] + 1j * x[k : 2 * k]
        return pairs, x[2 * k : 2 * k + self.n_real]

    def phi(self, x):
        pairs, reals = self.split(x)
        cols = list(self._rigid_cols)
        cols += _mode_columns(pairs, reals, self.u, self.dt, self.integrator)
        return np.column_stack(cols) if cols else np.zeros((self.u.size, 0))

    def _eval(self, x):
        """(Phi, c, states) at x, kept for the next call at the same x (least_squares asks for the
        residual and then the Jacobian at one point)."""
        key = np.asarray(x, dtype=float).tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1:]
        pairs, reals = self.split(x)
        # a trial step of the refinement can put a pole far outside the unit circle, whose column
        # grows past double range over the record: such a model explains nothing, so it is given
        # zero columns (residual y, the most any least-squares fit leaves; its Jacobian is zero)
        # and no inf/NaN reaches LAPACK
        with np.errstate(over="ignore", invalid="ignore"):
            mode, states = _mode_columns_and_states(pairs, reals, self.u, self.dt, self.integrator)
            cols = self._rigid_cols + mode
            Phi = np.column_stack(cols) if cols else np.zeros((self.u.size, 0))
            s = np.linalg.norm(Phi, axis=0)
        if Phi.shape[1] == 0:
            c = np.zeros(0)
        elif not np.all(np.isfinite(s)):  # the norm is finite iff every entry is and none overflows squared
            Phi, c, states = np.zeros(Phi.shape), np.zeros(Phi.shape[1]), None
        else:
            s[s == 0] = 1.0
            c = np.linalg.lstsq(Phi / s, self.y, rcond=None)[0] / s
        self._last = (key, Phi, c, states)
        return Phi, c, states

    def solve(self, x):
        Phi, c, _ = self._eval(x)
        return Phi, c

    def residual(self, x):
        Phi, c = self.solve(x)
        return self.y - Phi @ c

    def full(self, theta):
        """Model output of all parameters (nonlinear then linear), for the joint Jacobian."""
        nx = 2 * self.n_pairs + self.n_real
        return self.phi(theta[:nx]) @ theta[nx:]

    def _derivatives(self, x, c, r, states):
        r"""``V = d(Phi) c`` (N, nx) and ``W = d(Phi)^T r`` (p, nx): each pole's columns differentiated.

        A mode's state :math:`\xi_{k+1} = \mu\,\xi_k + \beta\,u_k` gives
        :math:`\xi'_{k+1} = \mu\,\xi'_k + \mu'\,\xi_k + \beta'\,u_k` (one more filter), with
        :math:`\mu', \beta'` of :func:`_map_derivative`; a pair's columns
        :math:`(2\,\mathrm{Re}\,\xi, -2\,\mathrm{Im}\,\xi)` have derivative
        :math:`\xi'` along Re p and :math:`j\xi'` along Im p.
        """
        pairs, reals = self.split(x)
        k, nr = self.n_pairs, len(self._rigid_cols)
        nx = 2 * k + self.n_real
        V = np.empty((self.y.size, nx))
        W = np.zeros((nr + 2 * k + self.n_real, nx))
        for i, (p, xi) in enumerate(zip(list(pairs) + list(reals), states)):
            real = i >= k
            mu = _map(np.array([complex(p)]), self.dt, self.integrator)[0][0]
            dmu, dbe = _map_derivative(complex(p), self.dt, self.integrator)
            if real:
                mu, dmu, dbe = mu.real, dmu.real, dbe.real
            D = lfilter([0.0, 1.0], [1.0, -mu], dmu * xi + dbe * self.u)
            if real:
                j, a = 2 * k + (i - k), nr + 2 * k + (i - k)
                V[:, j] = D * c[a]
                W[a, j] = D @ r
                continue
            a = nr + 2 * i
            dre, dim = 2.0 * D.real, -2.0 * D.imag  # along Re p: (2 Re D, -2 Im D); along Im p: (-2 Im D, -2 Re D)
            V[:, i] = dre * c[a] + dim * c[a + 1]
            V[:, k + i] = dim * c[a] - dre * c[a + 1]
            W[a, i], W[a + 1, i] = dre @ r, dim @ r
            W[a, k + i], W[a + 1, k + i] = dim @ r, -(dre @ r)
        return V, W

    def jac(self, x):
        r"""The variable-projection Jacobian of :meth:`residual` (Golub and Pereyra [1]_):
        :math:`-P^\perp\,\Phi'\,c - (\Phi^+)^T \Phi'^T r`, from the modes' analytic derivatives."""
        key = np.asarray(x, dtype=float).tobytes()
        if self._last_jac is not None and self._last_jac[0] == key:  # least_squares asks twice at x0
            return self._last_jac[1]
        Phi, c, states = self._eval(x)
        if states is None:  # an overflowing trial: the model explains nothing wherever it moves
            return np.zeros((self.y.size, x.size))
        r = self.y - Phi @ c
        V, W = self._derivatives(x, c, r, states)
        s = np.linalg.norm(Phi, axis=0)
        s[s == 0] = 1.0
        Q, Rs = np.linalg.qr(Phi / s)
        # Phi = Q Rs diag(s): (Phi^+)^T w = Q Rs^-T (w / s)
        J = -(V - Q @ (Q.T @ V)) - Q @ (np.linalg.pinv(Rs).T @ (W / s[:, None]))
        self._last_jac = (key, J)
        return J


def _fit(prob: _Problem, x0: np.ndarray):
    if x0.size == 0:
        return x0, prob.residual(x0)
    # the exact Jacobian converges quadratically: a step below 1e-14 of x leaves an error of its
    # square, so its fits stop there (1-3 evaluations fewer, a point of the same rounding floor:
    # shipped models' pole errors <= 1.5e-13, zeros <= 1.2e-13, as with 1e-15); the differences'
    # Jacobian converges linearly near the floor and keeps the tight tolerances
    tol = 1e-14 if prob.analytic else 1e-15
    sol = least_squares(prob.residual, x0, jac=prob.jac if prob.analytic else "2-point", method="lm",
                        x_scale="jac", xtol=tol, ftol=tol, gtol=tol, max_nfev=200 * (x0.size + 1))
    return sol.x, sol.fun


def _start(sub: Subspace, q: int, dt: float, integrator: str, N: int):
    theta, rho = sub.poles(q)
    mu = rho * np.exp(1j * theta)
    pairs = [_inverse(m, dt, integrator) for m, t in zip(mu, theta) if t > 0]
    reals = [_inverse(m, dt, integrator).real for m, t in zip(mu, theta) if t == 0 and m.real > 0]
    return pairs, reals


def identify_damped(u, y, dt: float, *, integrator: str, max_rank: int = 10,
                    sigmas: float = 3.0) -> DampedIdentification:
    """Identify a damped modal model from a record (see the module docstring).

    Parameters
    ----------
    u : (N,) array_like, N
        Force held over each step.
    y : (N,) array_like, m
        Displacement before each step, from rest.
    dt : float, s
    integrator : {"RK4", "zoh", "implicit", "implicitfast"}
        The map that made the record (the implicit ones: exact for proportional damping only).
    max_rank : int
        Largest subspace rank tried (states of the flexible part).
    sigmas : float
        Significance of a kept term, in standard errors.

    Raises
    ------
    InputError
        An integrator whose map cannot be inverted mode by mode for general damping.
    IdentificationError
        A record too short or without response.
    """
    return _identify_damped(u, y, dt, integrator=integrator, max_rank=max_rank, sigmas=sigmas)


def _identify_damped(u, y, dt: float, *, integrator: str, max_rank: int = 10, sigmas: float = 3.0,
                     jump: bool = True) -> DampedIdentification:
    """:func:`identify_damped`; ``jump=False`` is the slow twin of its Hankel-rank shortcut (:func:`_jump`)."""
    if integrator not in DAMPED_MAPS + IMPLICIT_MAPS:
        raise InputError(
            f"integrator {integrator!r}: a damped record is inverted exactly only for {', '.join(DAMPED_MAPS)} "
            f"(any damping) and {', '.join(IMPLICIT_MAPS)} (proportional damping); Euler makes joint damping "
            "implicit and tendon damping explicit, which a record does not tell apart: simulate with RK4"
        )
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if u.shape != y.shape or u.size < 16:
        raise IdentificationError(f"a record needs u and y of one length >= 16, got {u.size} and {y.size}")
    dt = float(dt)
    uscale = float(np.max(np.abs(u)))
    yscale = float(np.sqrt(np.mean(y * y)))
    if uscale == 0 or yscale == 0:
        raise IdentificationError("the record has no force or no response: nothing to identify")
    us, ys = u / uscale, y / yscale
    # BLAS on one thread: these matrices (a Hankel of ~50 x N, N x ~10 least squares) are far too
    # small for OpenBLAS's threads, which cost 100x on a loaded 2-core machine (physzeros.cores)
    with one_blas_thread:
        return _identify(us, ys, uscale, yscale, dt, integrator, max_rank, sigmas, jump=jump)


def _identify(us, ys, uscale, yscale, dt, integrator, max_rank, sigmas, *, jump: bool = True) -> DampedIdentification:
    """The identification of the scaled record ``(us, ys)``; ``jump=False`` is the slow twin of the
    Hankel-rank shortcut (:func:`_jump`): the search from rank 1 up."""
    N = ys.size
    n_rows = min(max(2 * max_rank + 4, 12), max(4, (N // 2 - 2) // 2))
    sub = Subspace(us, ys, n_rows=n_rows)
    # a record whose Hankel singular values drop below RANK_GAP is noise-free: its fits take the
    # analytic Jacobian (same minimum to rounding, 2-4x faster). A noisy record keeps the Jacobian
    # by differences: there the exact one walks a spurious pair of the highest ranks onto the
    # Nyquist frequency (Im p dt = pi, where its two columns become dependent) and pruning then
    # fails (measured: right pole count on 32 of 36 noisy records against 36 of 36)
    exact = _gap_rank(sub) is not None
    best = _jump(sub, us, ys, dt, integrator, max_rank, exact=exact) if jump else None
    history: list[float] = []
    for q in range(1, min(max_rank, sub.r) + 1) if best is None else ():
        fitted = _rank_fit(sub, q, us, ys, dt, integrator, exact=exact)
        if fitted is None:  # pragma: no cover - a failed start at one rank
            continue
        rel = fitted[0]
        if best is None or rel < best[0]:
            best = fitted
        history.append(best[0])
        # exact at the floor; or three more ranks have not halved the residual: the noise floor
        if rel <= FLOOR or (len(history) > 3 and history[-1] > 0.5 * history[-4]):
            break
    if best is None:
        raise IdentificationError("no subspace rank gave a model: the record is too short or has no dynamics")
    rel, prob, x = best
    prob, x, known = _prune(prob, x, sigmas)
    return _result(prob, x, uscale, yscale, integrator, dt, known=known)


def _rank_fit(sub: Subspace, q: int, us, ys, dt, integrator, *, exact: bool = False):
    """(relative residual, problem, poles) of the refined fit from the subspace start at rank ``q``;
    None when the start fails."""
    pairs, reals = _start(sub, q, dt, integrator, ys.size)
    prob = _Problem(us, ys, dt, integrator, len(pairs), len(reals), (True, True), exact=exact)
    x0 = np.concatenate([np.real(pairs), np.imag(pairs), reals]) if (pairs or reals) else np.zeros(0)
    try:
        x, res = _fit(prob, x0)
    except (np.linalg.LinAlgError, ValueError):  # pragma: no cover - a failed start at one rank
        return None
    return float(np.linalg.norm(res) / np.linalg.norm(ys)), prob, x


#: A noise-free record's Hankel singular values drop below this fraction of the largest after its rank.
RANK_GAP = 1e-9


def _gap_rank(sub: Subspace) -> int | None:
    """The rank after which the Hankel singular values drop below :data:`RANK_GAP` of the largest
    (a noise-free record's signature), or None when they do not."""
    sv = sub.sv
    if sv.size == 0 or not sv[0] > 0:
        return None
    q = int(np.count_nonzero(sv > RANK_GAP * sv[0]))
    return None if q == sv.size else q


def _jump(sub: Subspace, us, ys, dt, integrator, max_rank: int, *, exact: bool = False):
    """The shortcut of the rank search: straight to the rank the Hankel singular values show.

    A noise-free record's singular values drop by many decades after its rank
    (below :data:`RANK_GAP` of the largest; the identifier of
    :mod:`physzeros.identify.fit` takes the same shortcut). The search's own fit
    at that rank (same start, same refinement) is kept when its residual
    reaches :data:`FLOOR`: the search from rank 1 up stops there too, with the
    same fit, since every lower rank that reached the floor would have stopped
    it first (the one case it would not: the noise rule stopping it below the rank after
    three ranks that did not halve the residual, a worse fit). Otherwise (noise, no gap,
    a rank beyond ``max_rank``) None, and the search runs from rank 1 up. The
    fits at the lower ranks, which cannot reach the floor and take most of the
    search's time, are skipped.
    """
    q = _gap_rank(sub)
    if q is None or not 1 <= q <= min(max_rank, sub.r):
        return None
    fitted = _rank_fit(sub, q, us, ys, dt, integrator, exact=exact)
    if fitted is None or not fitted[0] <= FLOOR:
        return None
    return fitted


def _covariance(prob: _Problem, x: np.ndarray):
    """``(theta, cov)``: all parameters (poles' parts, then the linear coefficients) and
    :math:`s^2 (J^T J)^+` of the model output's Jacobian J. RK4 and zoh: J from the columns' analytic
    derivatives (:meth:`_Problem._derivatives`); :func:`_covariance_differences` is its slow twin and
    serves the implicit maps."""
    Phi, c, states = prob._eval(x)
    if not prob.analytic or states is None:
        return _covariance_differences(prob, x)
    theta = np.concatenate([x, c])
    r = prob.y - Phi @ c
    V, _ = prob._derivatives(x, c, r, states)
    J = np.hstack([V, Phi])
    dof = max(prob.y.size - theta.size, 1)
    s2 = float(r @ r) / dof
    return theta, s2 * np.linalg.pinv(J.T @ J)


def _covariance_differences(prob: _Problem, x: np.ndarray):
    """:func:`_covariance` with J by central differences of the model output (the slow twin)."""
    Phi, c = prob.solve(x)
    theta = np.concatenate([x, c])
    r = prob.y - Phi @ c
    J = np.empty((prob.y.size, theta.size))
    nx = x.size
    for i in range(theta.size):
        h = 1e-7 * max(abs(theta[i]), 1e-3)
        tp, tm = theta.copy(), theta.copy()
        tp[i] += h
        tm[i] -= h
        if i < nx:
            J[:, i] = (prob.full(tp) - prob.full(tm)) / (2 * h)
        else:
            # a linear parameter leaves the columns as they are: prob.full's product with the same Phi
            J[:, i] = (Phi @ tp[nx:] - Phi @ tm[nx:]) / (2 * h)
    dof = max(prob.y.size - theta.size, 1)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    return theta, cov


def _prune(prob: _Problem, x: np.ndarray, sigmas: float):
    """Drop insignificant rigid terms and modes, refit: ``(prob, x, (theta, cov))``, the last the
    final fit's :func:`_covariance` when it was computed (else None)."""
    for _ in range(4):
        theta, cov = _covariance(prob, x)
        nx = x.size
        c = theta[nx:]
        sd = np.sqrt(np.maximum(np.diag(cov)[nx:], 0.0))
        top = float(np.max(np.abs(c))) if c.size else 0.0
        weak = (np.abs(c) <= sigmas * sd) | (np.abs(c) <= TERM_RTOL * top)
        k = 0
        rigid = list(prob.rigid)
        for i in range(2):
            if rigid[i]:
                if weak[k]:
                    rigid[i] = False
                k += 1
        pairs, reals = prob.split(x)
        keep_p = [not (weak[k + 2 * i] and weak[k + 2 * i + 1]) for i in range(len(pairs))]
        k2 = k + 2 * len(pairs)
        keep_r = [not weak[k2 + i] for i in range(len(reals))]
        if tuple(rigid) == prob.rigid and all(keep_p) and all(keep_r):
            return prob, x, (theta, cov)
        pairs = [p for p, kk in zip(pairs, keep_p) if kk]
        reals = [p for p, kk in zip(reals, keep_r) if kk]
        prob = _Problem(prob.u, prob.y, prob.dt, prob.integrator, len(pairs), len(reals), tuple(rigid),
                        exact=prob.analytic)
        x0 = np.concatenate([np.real(pairs), np.imag(pairs), reals]) if (pairs or reals) else np.zeros(0)
        x, _ = _fit(prob, x0)
    return prob, x, None


def _terms(prob: _Problem, theta: np.ndarray, gain: float):
    """``(poles, residues, alpha_R, beta_R)`` of the parameters ``theta``, conjugates included, in the
    problem's order (pairs, then real poles)."""
    nx = 2 * prob.n_pairs + prob.n_real
    x, c = theta[:nx], theta[nx:] * gain
    pairs, reals = prob.split(x)
    k = 0
    ab = [0.0, 0.0]
    for i in range(2):
        if prob.rigid[i]:
            ab[i] = float(c[k])
            k += 1
    poles, res = [], []
    for p in pairs:
        r = complex(c[k], c[k + 1])
        k += 2
        poles += [p, np.conj(p)]
        res += [r, np.conj(r)]
    for p in reals:
        poles.append(complex(p))
        res.append(complex(c[k]))
        k += 1
    return np.array(poles, complex), np.array(res, complex), ab[0], ab[1]


def _model_of(prob: _Problem, theta: np.ndarray, gain: float) -> DampedModalModel:
    return DampedModalModel(*_terms(prob, theta, gain))


def _factor(cov: np.ndarray) -> np.ndarray:
    """A factor L with L L^T = cov: Cholesky, or, where rounding leaves cov semi-definite (a lightly
    noisy record's nearly dependent parameters), its symmetric square root with negative
    eigenvalues (rounding) set to zero."""
    try:
        return np.linalg.cholesky(cov + 1e-300 * np.eye(cov.shape[0]))
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(0.5 * (cov + cov.T))
        return V * np.sqrt(np.clip(lam, 0.0, None))


def _result(prob: _Problem, x, uscale, yscale, integrator, dt, *, known=None) -> DampedIdentification:
    # known: (theta, cov) of this very fit, from _prune (the same computation, not repeated)
    theta, cov = known if known is not None else _covariance(prob, x)
    gain = yscale / uscale
    model = _model_of(prob, theta, gain)
    zeros = model.zeros()
    # propagate to the poles and the zeros' real parts by finite differences of theta
    L = _factor(cov) if np.all(np.isfinite(cov)) else None
    pole_std = np.zeros(model.poles.size)
    zre_std = np.zeros(zeros.size)
    fast = _propagate_newton(prob, theta, gain, L, model, zeros) if (L is not None and prob.analytic) else None
    if fast is not None:
        pole_std, zre_std = fast
    elif L is not None:
        for i in range(theta.size):
            col = L[:, i]
            if not np.any(col):
                continue
            step = theta + col
            mi = _model_of(prob, step, gain)
            if mi.poles.size == model.poles.size:
                pole_std += np.abs(_align(mi.poles, model.poles) - model.poles) ** 2
            zi = mi.zeros()
            if zi.size == zeros.size:
                zre_std += (_align(zi, zeros) - zeros).real ** 2
    if fast is None:
        pole_std, zre_std = np.sqrt(pole_std), np.sqrt(zre_std)
    # a zero whose uncertainty exceeds its magnitude is not resolved from infinity (a noisy
    # Markov parameter that should vanish): it is dropped
    resolved = ~(zre_std > np.abs(zeros))
    zeros, zre_std = zeros[resolved], zre_std[resolved]
    rel = float(np.linalg.norm(prob.residual(x)) / np.linalg.norm(prob.y))
    out = DampedIdentification(model=model, pole_std=_readonly(pole_std), zeros=_readonly(zeros, dtype=complex),
                               zero_re_std=_readonly(zre_std), fit_residual=rel, integrator=integrator, dt=dt)
    return out


#: :func:`_propagate_newton` holds where every one-sigma step moves each zero by at most this
#: fraction of its magnitude (its second-order error is then below 1e-6 of the step).
NEWTON_RTOL = 1e-6


def _propagate_newton(prob: _Problem, theta, gain, L, model: DampedModalModel, zeros: np.ndarray):
    r"""``(pole_std, zero_re_std)`` of :func:`_result` where the steps are small (the fast path).

    The slow twin moves theta one standard error along each column of the covariance factor L
    and computes the moved model's poles (assigned to the nominal ones) and zeros (the pencil,
    assigned likewise). Here each moved pole is read from theta directly, in the problem's
    order, and each moved zero is one Newton step :math:`z - \Delta G(z)/G'(z)` of the moved
    model's transfer function from the nominal zero, :math:`\Delta G` its difference from the
    nominal one (so the nominal's rounding at its own zero cancels). None, for the slow twin,
    where a step moves a zero by more than :data:`NEWTON_RTOL` of its magnitude (a noisy record,
    a multiple zero).
    """
    p0, r0, a0, b0 = _terms(prob, theta, gain)
    z = zeros[:, None]

    def G(p, r, a, b):
        return a / z**2 + b / z + np.sum(r[None, :] / (z - p[None, :]), axis=1)[:, None]

    def dG(p, r, a, b):
        return -2.0 * a / z**3 - b / z**2 - np.sum(r[None, :] / (z - p[None, :]) ** 2, axis=1)[:, None]

    with np.errstate(all="ignore"):
        g0 = G(p0, r0, a0, b0)
        pole2 = np.zeros(p0.size)
        zre2 = np.zeros(zeros.size)
        for i in range(theta.size):
            col = L[:, i]
            if not np.any(col):
                continue
            p, r, a, b = _terms(prob, theta + col, gain)
            pole2 += np.abs(p - p0) ** 2
            if zeros.size:
                dz = (-(G(p, r, a, b) - g0) / dG(p, r, a, b))[:, 0]
                if not np.all(np.abs(dz) <= NEWTON_RTOL * np.abs(zeros)):
                    return None
                zre2 += dz.real**2
    # the model's poles are sorted (DampedModalModel): the same order of the problem's poles
    order = np.lexsort((p0.imag, np.abs(p0)))
    if not np.array_equal(p0[order], model.poles):  # pragma: no cover - the model is built from p0
        return None
    return np.sqrt(pole2[order]), np.sqrt(zre2)


def _align(got: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``got`` reordered to match ``ref`` one to one (nearest assignment)."""
    from scipy.optimize import linear_sum_assignment

    i, j = linear_sum_assignment(np.abs(ref[:, None] - got[None, :]))
    out = np.empty_like(ref)
    out[i] = got[j]
    return out
