r"""Frequencies and residues of many free three-mass chains at once: the analytic core of a sweep.

A chain m1 -k12- m2 -k23- m3 with a cross spring k13, no spring to ground,
``M = diag(m)`` and ``K`` the Laplacian of the springs, has one rigid-body mode
and two flexible modes (docs/theory.md, section 4), and

.. math::

    G(s) = c^T (M s^2 + K)^{-1} b
         = \frac{\alpha_R}{s^2} + \frac{\alpha_u}{s^2 + \lambda_u} + \frac{\alpha_v}{s^2 + \lambda_v},
    \qquad \det(M S + K) = S\,(m_1 m_2 m_3 S^2 + e_1 S + e_2).

:func:`chain_modes` solves this in closed form, a few dozen vector operations
per chunk; :func:`chain_modes_eigh` is its slow, obvious twin (batched
``numpy.linalg.eigh`` of :math:`M^{-1/2} K M^{-1/2}`), which it is tested against.

The closed form
---------------
The rigid-body mode is :math:`\phi_R = \mathbf 1/\sqrt{m_1+m_2+m_3}`, so
:math:`\alpha_R = (\textstyle\sum c)(\sum b)/(m_1+m_2+m_3)` exactly (0 when
either sum is 0). In the mass-normalised coordinates the flexible modes lie
in the plane orthogonal to :math:`\sqrt m`, spanned by the orthonormal

.. math::

    u_1 = \frac{(\sqrt{m_3}, 0, -\sqrt{m_1})}{\sqrt{m_1+m_3}}, \qquad
    u_2 = \frac{(\sqrt{m_1 m_2}, -(m_1+m_3), \sqrt{m_3 m_2})}{\sqrt{(m_1+m_3)\,m_T}},
    \qquad m_T = m_1+m_2+m_3

(:math:`u_1` is the antisymmetric mode of a symmetric chain). With
:math:`M^{-1/2} K M^{-1/2} = \sum k_{ij} w_{ij} w_{ij}^T`,
:math:`w_{ij} = e_i/\sqrt{m_i} - e_j/\sqrt{m_j}`, the projected 2x2 stiffness
:math:`\begin{pmatrix} A & B \\ B & D \end{pmatrix}` is

.. math::

    A = \frac{k_{12} m_3/m_1 + k_{23} m_1/m_3}{m_1+m_3} + k_{13}\frac{m_1+m_3}{m_1 m_3}, \quad
    D = \frac{(k_{12}+k_{23})\,m_T}{m_2 (m_1+m_3)}, \quad
    B = \sqrt{\frac{m_T}{m_1 m_2 m_3}}\;\frac{k_{12} m_3 - k_{23} m_1}{m_1+m_3}

(:math:`u_2^T w_{13} = 0`, so k13 enters A only). Its trace and determinant
are the sum and product of the flexible eigenvalues,
:math:`e_1/(m_1m_2m_3)` and :math:`e_2/(m_1m_2m_3)` with

.. math::

    e_1 = m_1 m_2 (k_{23}+k_{13}) + m_1 m_3 (k_{12}+k_{23}) + m_2 m_3 (k_{12}+k_{13}), \qquad
    e_2 = m_T\,(k_{12}k_{23} + k_{12}k_{13} + k_{23}k_{13})

(every cofactor of a Laplacian is its spanning-tree polynomial), which reduce
to docs/theory.md, section 4 for k13 = 0. The eigenvalues are taken without
cancellation:

.. math::

    \lambda_v = \tfrac{A+D}{2} + \operatorname{hypot}\!\big(\tfrac{A-D}{2}, B\big), \qquad
    \lambda_u = \frac{e_2/(m_1 m_2 m_3)}{\lambda_v}

(the half-gap is a hypotenuse, never :math:`\sqrt{p^2-4q}`, so nearly
coincident modes, eta -> 1, keep the gap to rounding of the largest
eigenvalue, as a symmetric eigensolver does), and the eigenvector of
:math:`\lambda_v` in the plane is :math:`(t + h, B)` for :math:`t = (A-D)/2 \ge 0`,
else :math:`(B, h - t)`, normalised (:math:`h` the half-gap; both forms are
sums of terms of one sign). With :math:`\tilde c = (u_1, u_2)^T M^{-1/2} c`,

.. math::

    \tilde c_1 = \frac{m_3 c_1 - m_1 c_3}{\sqrt{m_1 m_3 (m_1+m_3)}}, \qquad
    \tilde c_2 = \frac{m_2 (c_1 + c_3) - (m_1+m_3) c_2}{\sqrt{m_2 (m_1+m_3) m_T}},

the same for b, and :math:`r_v = (\cos\theta, \sin\theta)`,
:math:`r_u = (-\sin\theta, \cos\theta)`, the residues are
:math:`\alpha_i = (\tilde c \cdot r_i)(\tilde b \cdot r_i)`. A residue that
vanishes by symmetry (a symmetric chain driven and sensed symmetrically has
:math:`\tilde b_1 = \tilde c_1 = 0` and :math:`B = 0` to rounding) comes out at
rounding level of the largest, which :data:`physzeros.algebra.modal.RESIDUE_RTOL` drops.

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system" (Rath, Cui and Awtar, ASME Letters in Dynamic Systems and Control, 2021);
   docs/theory.md, sections 3 and 4.
.. [2] G. H. Golub and C. F. Van Loan, *Matrix Computations*, 4th ed., section 8.5.2
   (the symmetric Schur decomposition of a 2x2 matrix).
"""

from __future__ import annotations

import numpy as np

__all__ = ["RIGID_RTOL", "chain_modes", "chain_modes_eigh"]

#: Eigenvalues of the mass-normalised stiffness at most this fraction of the
#: largest are the rigid-body mode (omega = 0 exactly), as in
#: :meth:`physzeros.algebra.modal.ModalModel.from_matrices`.
RIGID_RTOL = 1e-10


def _inputs(masses, k12, k23, k13, b, c):
    m = np.asarray(masses, dtype=float)
    n = m.shape[0]
    k = [np.broadcast_to(np.asarray(x, dtype=float), (n,)) for x in (k12, k23, k13)]
    b = np.broadcast_to(np.asarray(b, dtype=float), (n, 3))
    c = np.broadcast_to(np.asarray(c, dtype=float), (n, 3))
    return m, k, b, c


def chain_modes(masses, k12, k23, k13, b, c, *, rounding: bool = False) -> tuple[np.ndarray, ...]:
    r"""Frequencies and residues of many free three-mass chains, in closed form.

    The module docstring derives it: the rigid-body mode exactly, the two
    flexible modes from the 2x2 stiffness projected on the plane orthogonal
    to it (a hypotenuse for the gap, a Givens rotation for the modes).

    Parameters
    ----------
    masses : (n, 3) array_like, kg, > 0
    k12, k23, k13 : (n,) array_like, N/m, >= 0
        At least two of them > 0 in every row (one rigid-body mode).
    b, c : (n, 3) array_like
        Actuator and sensor weights.
    rounding : bool
        Also return each residue's rounding scale and bound
        (:func:`physzeros.algebra.modal.rounding_of_modes`, the fields
        ``residue_scales`` and ``residue_errors`` of a
        :class:`~physzeros.algebra.modal.ModalModel`), so that a chain with a
        light mass keeps its soft modes (their residues are judged against
        their own scale, not the stiff mode's 1/m).

    Returns
    -------
    omegas : (n, 3) ndarray, rad/s, ascending
        ``omegas[:, 0] == 0`` (the rigid-body mode, by structure); the second
        is 0 only when a mass has no spring (q = 0), whatever the ratio of the
        springs or masses: k12 = 1, k23 = 1e12 N/m keep their soft mode, which
        :func:`chain_modes_eigh`'s threshold (:data:`RIGID_RTOL`) would call
        rigid; the two agree wherever the eigensolver is accurate.
    residues : (n, 3) ndarray, 1/kg
        In the order of ``omegas``.
    residue_scales, residue_errors : (n, 3) ndarray, 1/kg
        Only with ``rounding=True``. The rows of the mass-normalised mode
        shapes have norms :math:`1/\sqrt{m_j}` (:math:`\Phi\Phi^T = M^{-1}`).

    Notes
    -----
    Agrees with :func:`chain_modes_eigh` to rounding of the largest
    eigenvalue and residue, times ``omega_v^2 / (omega_v^2 - omega_u^2)`` for
    the residues of nearly coincident modes (both solvers' eigenvectors are
    that sensitive); about 20x faster.
    """
    m, (k12, k23, k13), b, c = _inputs(masses, k12, k23, k13, b, c)
    m1, m2, m3 = m[:, 0], m[:, 1], m[:, 2]
    m13 = m1 + m3
    mt = m13 + m2
    m1m3 = m1 * m3
    inv_m123 = 1.0 / (m1m3 * m2)
    # the projected 2x2 stiffness [[A, B], [B, D]]
    A = (k12 * (m3 / m1) + k23 * (m1 / m3)) / m13 + k13 * (m13 / m1m3)
    D = (k12 + k23) * mt / (m2 * m13)
    B = np.sqrt(mt * inv_m123) * (k12 * m3 - k23 * m1) / m13
    q = mt * (k12 * k23 + k13 * (k12 + k23)) * inv_m123  # lambda_u lambda_v = e2 / (m1 m2 m3)
    t = 0.5 * (A - D)
    h = np.hypot(t, B)
    lam_v = 0.5 * (A + D) + h
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_u = np.minimum(q / lam_v, lam_v)
    # lam_u = q / lam_v is a quotient of sums of products of one sign: accurate to a few ulp at any
    # stiffness or mass ratio, so it is zero only when q is (a mass with no spring), never by a threshold
    lam_u[~(q > 0.0) | ~np.isfinite(lam_u)] = 0.0  # NaN (lam_v = 0: no spring) too
    # the eigenvector of lambda_v in the plane, from terms of one sign
    pos = t >= 0
    x = np.where(pos, t + h, B)
    y = np.where(pos, B, h - t)
    r = np.hypot(x, y)
    flat = r == 0  # A = D and B = 0: a double eigenvalue, any basis
    r[flat] = 1.0
    x[flat] = 1.0
    cos, sin = x / r, y / r
    # weights on the plane's basis: (u1, u2)^T M^-1/2 w
    s1 = 1.0 / np.sqrt(m1m3 * m13)
    s2 = 1.0 / np.sqrt(m2 * m13 * mt)
    cb = []
    for w in (c, b):
        w1, w2, w3 = w[:, 0], w[:, 1], w[:, 2]
        p1 = (m3 * w1 - m1 * w3) * s1
        p2 = (m2 * (w1 + w3) - m13 * w2) * s2
        cb.append((cos * p1 + sin * p2, cos * p2 - sin * p1))  # on r_v, on r_u
    (cv, cu), (bv, bu) = cb
    omegas = np.empty((m.shape[0], 3))
    omegas[:, 0] = 0.0
    np.sqrt(lam_u, out=omegas[:, 1])
    np.sqrt(lam_v, out=omegas[:, 2])
    residues = np.empty((m.shape[0], 3))
    residues[:, 0] = c.sum(axis=1) * b.sum(axis=1) / mt
    np.multiply(cu, bu, out=residues[:, 1])
    np.multiply(cv, bv, out=residues[:, 2])
    if not rounding:
        return omegas, residues
    from physzeros.algebra.modal import rounding_of_modes

    inv_sqrt_mt = 1.0 / np.sqrt(mt)
    x = np.column_stack([c.sum(axis=1) * inv_sqrt_mt, cu, cv])  # c . phi_i
    y = np.column_stack([b.sum(axis=1) * inv_sqrt_mt, bu, bv])  # b . phi_i
    rows = 1.0 / np.sqrt(m)  # norms of the rows of Phi
    scales, errors = rounding_of_modes(
        omegas, x, y, np.sum(np.abs(c) * rows, axis=1)[:, None], np.sum(np.abs(b) * rows, axis=1)[:, None]
    )
    return omegas, residues, scales, errors


def chain_modes_eigh(masses, k12, k23, k13, b, c) -> tuple[np.ndarray, np.ndarray]:
    r"""Frequencies and residues of many free three-mass chains by a batched symmetric eigensolver.

    The slow, obvious twin of :func:`chain_modes` (same parameters and returns):

    .. math::

        \tilde K = M^{-1/2} K M^{-1/2} = V \Lambda V^T, \quad
        \omega_i = \sqrt{\lambda_i}, \quad \Phi = M^{-1/2} V, \quad
        \alpha_i = (c^T\phi_i)(b^T\phi_i)

    Eigenvalues at most :data:`RIGID_RTOL` times the largest are set to 0.
    """
    m, k, b, c = _inputs(masses, k12, k23, k13, b, c)
    n = m.shape[0]
    d = 1.0 / np.sqrt(m)  # M^-1/2 (diagonal)
    Kt = np.empty((n, 3, 3))
    Kt[:, 0, 0] = (k[0] + k[2]) * d[:, 0] * d[:, 0]
    Kt[:, 1, 1] = (k[0] + k[1]) * d[:, 1] * d[:, 1]
    Kt[:, 2, 2] = (k[1] + k[2]) * d[:, 2] * d[:, 2]
    Kt[:, 0, 1] = Kt[:, 1, 0] = -k[0] * d[:, 0] * d[:, 1]
    Kt[:, 1, 2] = Kt[:, 2, 1] = -k[1] * d[:, 1] * d[:, 2]
    Kt[:, 0, 2] = Kt[:, 2, 0] = -k[2] * d[:, 0] * d[:, 2]
    lam, V = np.linalg.eigh(Kt)
    scale = np.maximum(np.max(np.abs(lam), axis=1, keepdims=True), np.finfo(float).tiny)
    lam[np.abs(lam) <= RIGID_RTOL * scale] = 0.0
    omegas = np.sqrt(np.maximum(lam, 0.0))
    # c^T phi_i = sum_j c_j d_j V[j, i], phi = M^-1/2 V (mass-normalised)
    cd = c * d
    bd = b * d
    cphi = cd[:, 0, None] * V[:, 0, :] + cd[:, 1, None] * V[:, 1, :] + cd[:, 2, None] * V[:, 2, :]
    bphi = bd[:, 0, None] * V[:, 0, :] + bd[:, 1, None] * V[:, 1, :] + bd[:, 2, None] * V[:, 2, :]
    return omegas, cphi * bphi
