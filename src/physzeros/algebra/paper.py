r"""The paper's closed-form view of a three-mode system with one rigid-body mode.

.. math::

    G(s) = \frac{1}{s^2} + \frac{\alpha_u}{s^2 + \omega_u^2}
         + \frac{\alpha_v}{s^2 + \omega_v^2}, \qquad 0 < \omega_u < \omega_v,

after normalising by :math:`\alpha_R` (and flipping the sign of G when
:math:`\alpha_R < 0`, which does not move zeros). With
:math:`\kappa = \alpha_u/\alpha_v` and :math:`\eta = \omega_u/\omega_v`
(docs/theory.md, section 3.7, misprint 1: not the squared ratio),
:math:`N(S) = aS^2 + bS + c` with

.. math::

    a = 1 + \alpha_v(1 + \kappa), \quad
    b = \omega_v^2[\alpha_v(\kappa + \eta^2) + 1 + \eta^2], \quad
    c = \eta^2\omega_v^4,

and the special values of :math:`\alpha_v` (docs/theory.md, section 3.7, misprint 2, corrects Eq. 7)

.. math::

    \alpha_{v,\mathrm{break}} = \frac{1-\eta^2}{(\eta + \sqrt{-\kappa})^2}, \quad
    \alpha_{v,\mathrm{rejoin}} = \frac{1-\eta^2}{(\eta - \sqrt{-\kappa})^2}, \quad
    \alpha_{v,\mathrm{trans}} = \frac{-1}{1 + \kappa}.

The structure is decided by the ordered rules of docs/theory.md, section 3.5. Everything here
is pure numpy and has a vectorised twin for sweeps.

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system", Sections 4-5,
   Eqs. 5-8, Fig. 2; docs/theory.md, section 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from physzeros.errors import InputError, NotPaperSystemError
from physzeros.algebra.modal import DEGREE_RTOL, ModalModel, roots_batched

__all__ = [
    "STRUCTURES",
    "structure_name",
    "PaperView",
    "paper_view",
    "paper_views",
    "case_of",
    "special_values",
    "special_values_array",
    "boundary_functions",
    "paper_coefficients",
    "degree_zero",
    "predicted_structure",
    "classify_closed_form",
    "classify_by_roots",
    "structure_code",
]

#: Every zero structure a free three-mass chain can have, indexed by the
#: integer codes the vectorised classifiers return. The first seven are the
#: paper's system's; the last, ``("ORIGIN",)``, never is (its N(0) =
#: eta^2 omega_v^4 > 0 after normalising by alpha_R != 0) but a chain with
#: alpha_R = 0 and zero static gain has it (a zero pair at s = 0; see
#: :data:`physzeros.algebra.modal.ORIGIN`). Codes are only ever appended.
STRUCTURES: tuple[tuple[str, ...], ...] = (
    (),
    ("MMP",),
    ("RMP-RNMP",),
    ("MMP", "MMP"),
    ("MMP", "RMP-RNMP"),
    ("RMP-RNMP", "RMP-RNMP"),
    ("CMP-CNMP",),
    ("ORIGIN",),
)
_CODE = {s: i for i, s in enumerate(STRUCTURES)}


def structure_name(structure) -> str:
    """The one spelling of a zero structure in text: kinds joined by ``+``, ``"none"`` when empty.

    ``("MMP", "MMP")`` -> ``"MMP+MMP"``, ``("CMP-CNMP",)`` -> ``"CMP-CNMP"``,
    ``()`` -> ``"none"``. Reports, verdict lines, sweep results and maps all
    use it; JSON keeps the list. Any sequence of kind names is accepted (a
    chain's structures need not be the paper's).
    """
    kinds = [str(k) for k in structure]
    return "+".join(kinds) if kinds else "none"


def structure_code(structure) -> int:
    """Index of a structure (sorted tuple of kinds) in :data:`STRUCTURES`."""
    key = tuple(sorted(structure))
    if key not in _CODE:
        raise InputError(f"structure {list(key)} is not one a three-mass chain can have: {list(STRUCTURES)}")
    return _CODE[key]


@dataclass(frozen=True)
class PaperView:
    r"""The paper's quantities for one model (residues normalised by :math:`\alpha_R`).

    Attributes
    ----------
    omega_u, omega_v : float, rad/s
        The two flexible frequencies, ``omega_u < omega_v``.
    alpha_R : float
        The rigid-body residue before normalisation (after the sign flip it is positive).
    alpha_u, alpha_v : float
        Flexible residues divided by :math:`\alpha_R` (dimensionless).
    sign_flipped : bool
        True when :math:`\alpha_R < 0` and G's sign was flipped.
    kappa : float
        :math:`\alpha_u/\alpha_v`.
    eta : float
        :math:`\omega_u/\omega_v`, in (0, 1).
    case : str
        "a" (kappa > 0), "b" (-eta^2 < kappa < 0), "c" (-1 < kappa < -eta^2), "d" (kappa < -1);
        the boundary values kappa = -eta^2 and -1 count to (b) and (c) (:func:`case_of`).
    panel : str
        "top" (alpha_v > 0) or "bottom" (alpha_v < 0).
    alpha_v_break_away, alpha_v_rejoin, alpha_v_transition : float or None
        Special values of alpha_v; None where they do not exist (break-away and
        re-join only for kappa < 0, re-join infinite at kappa = -eta^2 is None,
        transition none at kappa = -1).
    a, b, c : float
        Coefficients of N(S) = a S^2 + b S + c (normalised, S in rad^2/s^2).
    predicted : tuple of str
        Structure from the closed-form rules.
    alternating_signs : bool
        alpha_R > 0, alpha_u < 0, alpha_v > 0 after the flip: necessary for CNMP zeros.
    margin : float or None
        Smallest relative distance :math:`|\alpha_v - v|/|v|` to a special value v
        of the same panel (sign) as alpha_v; None when the panel has none (the
        structure then holds for every alpha_v of that sign).
    nearest : str or None
        Which special value that is ("break-away", "re-join", "transition").
    """

    omega_u: float
    omega_v: float
    alpha_R: float
    alpha_u: float
    alpha_v: float
    sign_flipped: bool
    kappa: float
    eta: float
    case: str
    panel: str
    alpha_v_break_away: float | None
    alpha_v_rejoin: float | None
    alpha_v_transition: float | None
    a: float
    b: float
    c: float
    predicted: tuple[str, ...]
    alternating_signs: bool
    margin: float | None
    nearest: str | None

    def to_dict(self) -> dict:
        """The JSON ``"paper"`` object (a superset of the documented contract)."""
        return {
            "kappa": self.kappa,
            "eta": self.eta,
            "alpha_v": self.alpha_v,
            "alpha_u": self.alpha_u,
            "alpha_R": self.alpha_R,
            "omega_u": self.omega_u,
            "omega_v": self.omega_v,
            "sign_flipped": self.sign_flipped,
            "case": self.case,
            "panel": self.panel,
            "alpha_v_break_away": self.alpha_v_break_away,
            "alpha_v_rejoin": self.alpha_v_rejoin,
            "alpha_v_transition": self.alpha_v_transition,
            "predicted": list(self.predicted),
            "alternating_signs": self.alternating_signs,
            "margin": self.margin,
            "nearest": self.nearest,
        }


def case_of(kappa: float, eta: float) -> str:
    """The paper's case letter for ``kappa`` and ``eta`` (see :class:`PaperView`).

    The paper's cases are open intervals; a boundary value is assigned to the
    case on its right: kappa = -eta^2 to (b) (re-join at infinity there) and
    kappa = -1 to (c) (no transition there). kappa = 0 is no case (alpha_u = 0).
    """
    if kappa > 0:
        return "a"
    if kappa >= -eta * eta:
        return "b"
    if kappa >= -1.0:
        return "c"
    return "d"


def special_values_array(kappa, eta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Break-away, re-join and transition values of alpha_v, vectorised (the one home of these formulas).

    .. math::

        \alpha_{v,\mathrm{break}} = \frac{1-\eta^2}{(\eta + \sqrt{-\kappa})^2}, \quad
        \alpha_{v,\mathrm{rejoin}} = \frac{1-\eta^2}{(\eta - \sqrt{-\kappa})^2}, \quad
        \alpha_{v,\mathrm{trans}} = \frac{-1}{1+\kappa}

    (the reference text's Eq. 7 corrected, see ``docs/theory.md``).

    Parameters
    ----------
    kappa, eta : array_like, broadcast together

    Returns
    -------
    (brk, rej, trans) : ndarrays
        NaN where a value does not exist: break-away and re-join for
        kappa >= 0, re-join at kappa = -eta^2 (infinite), transition at kappa = -1.
    """
    kappa, eta = np.broadcast_arrays(np.asarray(kappa, float), np.asarray(eta, float))
    neg = kappa < 0
    e2 = eta * eta
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(np.where(neg, -kappa, 0.0))
        # products, not ``** 2``: a numpy scalar's power is libm's pow, which can differ from x * x by
        # an ulp, while an array's is x * x; so one row and a column of rows give the same bits
        p, q = eta + r, eta - r
        brk = np.where(neg, (1 - e2) / (p * p), np.nan)
        rej = np.where(neg & (eta != r), (1 - e2) / (q * q), np.nan)
        trans = np.where(kappa != -1.0, -1.0 / (1.0 + kappa), np.nan)
    return brk, rej, trans


def special_values(kappa: float, eta: float) -> tuple[float | None, float | None, float | None]:
    """``(break_away, rejoin, transition)`` values of alpha_v; None where none exists."""
    return tuple(None if np.isnan(v) else float(v) for v in special_values_array(kappa, eta))  # type: ignore[return-value]


def boundary_functions(kappa, eta, alpha_v) -> dict[str, np.ndarray]:
    """Smooth functions of (kappa, eta, alpha_v) whose zero sets are the paper's boundaries.

    ``alpha_v (eta +- sqrt(-kappa))^2 - (1 - eta^2)`` vanishes at break-away
    (+) and re-join (-), ``1 + alpha_v (1 + kappa)`` (the leading coefficient
    of N(S)) at the transition: the same formulas as
    :func:`special_values_array`, cleared of their denominators so that they
    stay finite where the values go to infinity.

    Parameters
    ----------
    kappa, eta, alpha_v : array_like, broadcast together
        NaN where a configuration is not the paper's system.

    Returns
    -------
    dict
        ``"break-away"``, ``"re-join"`` (NaN where kappa >= 0) and ``"transition"``.
    """
    k, e, a = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (kappa, eta, alpha_v)))
    with np.errstate(invalid="ignore"):
        r = np.sqrt(np.where(k < 0, -k, np.nan))
        return {
            "break-away": a * (e + r) ** 2 - (1 - e * e),
            "re-join": a * (e - r) ** 2 - (1 - e * e),
            "transition": paper_coefficients(k, e, a)[0],
        }


def paper_coefficients(kappa, eta, alpha_v, omega_v=1.0):
    """``(a, b, c)`` of N(S) = a S^2 + b S + c in the paper's normalisation (alpha_R = 1), vectorised."""
    a = 1.0 + alpha_v * (1.0 + kappa)
    e2 = eta * eta  # products, not ** 2: the same bits for scalars and arrays (special_values_array)
    b = (omega_v * omega_v) * (alpha_v * (kappa + e2) + (1.0 + e2))
    c = eta**2 * omega_v**4
    # in a's shape; for a Python-float a, the numpy scalar that product times a 0-d array of ones gives
    c = np.float64(c) if type(a) is float else c * np.ones_like(a)
    return a, b, c


def degree_zero(a, kappa, eta, alpha_v):
    """Whether a counts as zero, and the scale b is judged on, as :func:`physzeros.algebra.modal.numerator_coefficients` judges them."""
    alpha_u = kappa * alpha_v
    a_zero = np.abs(a) <= DEGREE_RTOL * (1.0 + np.abs(alpha_u) + np.abs(alpha_v))
    e2 = eta * eta  # a product, not ** 2 (special_values_array)
    b_scale = (1.0 + e2) + np.abs(alpha_u) + np.abs(alpha_v) * e2  # / omega_v^2
    return a_zero, b_scale


def predicted_structure(kappa: float, eta: float, alpha_v: float) -> tuple[str, ...]:
    """Zero structure from the ordered closed-form rules of docs/theory.md, section 3.5."""
    return STRUCTURES[int(classify_closed_form(kappa, eta, alpha_v))]


def classify_closed_form(kappa, eta, alpha_v) -> np.ndarray:
    """Structure codes (indices into :data:`STRUCTURES`) from the closed form, vectorised.

    Parameters
    ----------
    kappa, eta, alpha_v : array_like, broadcast together
        ``alpha_v`` normalised by alpha_R; ``0 < eta < 1``; alpha_v != 0.

    Returns
    -------
    int8 ndarray
        Codes, shape of the broadcast inputs.

    Notes
    -----
    kappa = 0 (alpha_u = 0) is not the paper's system: the u-mode cancels and
    one pair remains, while these codes, like the formulas, keep the factor
    (S + omega_u^2) and give that of the limit kappa -> 0 (one extra MMP pair).
    Callers classifying residues check for a cancelled mode first
    (:func:`paper_view` does, through the minimal form).

    The rules in order: a = 0 (within :data:`physzeros.algebra.modal.DEGREE_RTOL`) ->
    one pair (MMP if b > 0, RMP-RNMP if b < 0, none if b = 0 too); alpha_v
    strictly between break-away and re-join -> a CMP-CNMP quartet; a < 0 -> MMP
    and RMP-RNMP; b > 0 -> two MMP; else two RMP-RNMP.
    """
    kappa, eta, alpha_v = np.broadcast_arrays(
        np.asarray(kappa, float), np.asarray(eta, float), np.asarray(alpha_v, float)
    )
    return _codes(kappa, eta, alpha_v, special_values_array(kappa, eta))


def _codes(kappa: np.ndarray, eta: np.ndarray, alpha_v: np.ndarray, specials) -> np.ndarray:
    """:func:`classify_closed_form` of broadcast float arrays, given their :func:`special_values_array`
    (computed once by :func:`paper_view` and :func:`paper_views`, which report them too)."""
    a, b, _ = paper_coefficients(kappa, eta, alpha_v)
    a_zero, b_scale = degree_zero(a, kappa, eta, alpha_v)
    b_zero = np.abs(b) <= DEGREE_RTOL * b_scale
    neg = kappa < 0
    brk, rej, _ = specials
    rej = np.where(neg & np.isnan(rej), np.inf, rej)  # kappa = -eta^2: re-join at infinity
    with np.errstate(invalid="ignore"):
        quartet = neg & (alpha_v > brk) & (alpha_v < rej)
    out = np.where(b > 0, _CODE[("MMP", "MMP")], _CODE[("RMP-RNMP", "RMP-RNMP")])
    out = np.where(a < 0, _CODE[("MMP", "RMP-RNMP")], out)
    out = np.where(quartet, _CODE[("CMP-CNMP",)], out)
    single = np.where(b > 0, _CODE[("MMP",)], _CODE[("RMP-RNMP",)])
    single = np.where(b_zero, _CODE[()], single)
    out = np.where(a_zero, single, out)
    return out.astype(np.int8)


def classify_by_roots(kappa, eta, alpha_v) -> np.ndarray:
    """Structure codes from the roots of N(S), batched (the independent twin of
    :func:`classify_closed_form`).

    The quadratic rows are solved as stacked 2x2 companion matrices by LAPACK
    (:func:`physzeros.algebra.modal.roots_batched`); rows with a drop of degree (a = 0
    within tolerance) are solved as linear. Same parameters and return as
    :func:`classify_closed_form`.
    """
    kappa, eta, alpha_v = np.broadcast_arrays(
        np.asarray(kappa, float), np.asarray(eta, float), np.asarray(alpha_v, float)
    )
    shape = kappa.shape
    k, e, av = kappa.ravel(), eta.ravel(), alpha_v.ravel()
    a, b, c = paper_coefficients(k, e, av)
    a_zero, b_scale = degree_zero(a, k, e, av)
    out = np.empty(k.size, dtype=np.int8)
    quad = ~a_zero
    if np.any(quad):
        roots = roots_batched(np.stack([a[quad], b[quad], c[quad]], axis=1))
        real = roots.imag == 0.0
        n_pos = np.sum(real & (roots.real > 0), axis=1)
        n_neg = np.sum(real & (roots.real <= 0), axis=1)
        q = np.full(n_pos.shape, _CODE[("CMP-CNMP",)], dtype=np.int8)
        q[(n_neg == 2)] = _CODE[("MMP", "MMP")]
        q[(n_neg == 1) & (n_pos == 1)] = _CODE[("MMP", "RMP-RNMP")]
        q[(n_pos == 2)] = _CODE[("RMP-RNMP", "RMP-RNMP")]
        out[quad] = q
    lin = a_zero
    if np.any(lin):
        bl, cl = b[lin], c[lin]
        b_zero = np.abs(bl) <= DEGREE_RTOL * b_scale[lin]
        S = -cl / np.where(b_zero, 1.0, bl)
        l_code = np.where(S <= 0, _CODE[("MMP",)], _CODE[("RMP-RNMP",)])
        out[lin] = np.where(b_zero, _CODE[()], l_code).astype(np.int8)
    return out.reshape(shape)


def _why_not(model: ModalModel, minimal: ModalModel | None = None) -> str | None:
    full = model
    gone = model.cancelled_omegas()  # the one rule for a zero residue (each against its own scale, if it has one)
    if full.has_rigid_body_mode and gone.size and gone[0] == 0.0:
        return "the rigid-body residue alpha_R is zero (the input cannot move the centre of mass, or the sensor cannot see it): G has no 1/s^2 term"
    m = model.minimal() if minimal is None else minimal
    if not m.has_rigid_body_mode:
        if full.n_modes and not full.has_rigid_body_mode:
            return f"the lowest mode is not rigid-body (omega = {full.omegas[0]:.6g} rad/s > 0): no closed-form case table"
        return "the rigid-body mode cancels out of G (alpha_R = 0)"
    if m.n_modes != 3:
        extra = f" (cancelled: omega = {', '.join(f'{w:.6g}' for w in gone)} rad/s)" if gone.size else ""
        return f"the minimal form has {m.n_modes} modes{extra}; the paper's system has three"
    return None


def paper_view(model: ModalModel, *, minimal: ModalModel | None = None) -> PaperView:
    """The paper's view of ``model``.

    ``minimal`` is ``model.minimal()`` when the caller has it already (it is
    then not computed again here).

    Raises
    ------
    NotPaperSystemError
        The minimal form is not three modes with one rigid-body mode and a
        nonzero rigid-body residue; the message says which.
    """
    reason = _why_not(model, minimal)
    if reason is not None:
        raise NotPaperSystemError(reason)
    m = model.minimal() if minimal is None else minimal
    aR, au, av = (float(x) for x in m.residues)
    alpha_u, alpha_v = au / aR, av / aR
    omega_u, omega_v = float(m.omegas[1]), float(m.omegas[2])
    kappa = alpha_u / alpha_v
    eta = omega_u / omega_v
    # special_values and predicted_structure with the special values computed once (the same arrays: 0-d)
    k_, e_, a_ = np.broadcast_arrays(np.asarray(kappa, float), np.asarray(eta, float), np.asarray(alpha_v, float))
    specials = special_values_array(k_, e_)
    brk, rej, trans = (None if np.isnan(v) else float(v) for v in specials)
    return _view(aR, alpha_u, alpha_v, omega_u, omega_v, kappa, eta, brk, rej, trans,
                 STRUCTURES[int(_codes(k_, e_, a_, specials))])


def paper_views(models, *, minimals=None) -> list:
    """:func:`paper_view` of each model, the closed form's special values and structures computed for all at once.

    The batched twin of ``[paper_view(m, minimal=mm) for ...]``: the same
    formulas (:func:`special_values_array`, :func:`classify_closed_form`) on a
    column of rows instead of one row each, so each view is the same bits
    (tested); the rest is :func:`paper_view`'s own code per row.

    Parameters
    ----------
    models : sequence of ModalModel
    minimals : sequence of (ModalModel or None), optional
        Each model's minimal form when the caller has it.

    Returns
    -------
    list
        One :class:`PaperView` per model, or the :class:`~physzeros.errors.PhyszerosError`
        (:class:`~physzeros.errors.NotPaperSystemError`, a ModelError of the minimal form) that
        :func:`paper_view` raises for it.
    """
    from physzeros.errors import PhyszerosError

    models = list(models)
    minimals = [None] * len(models) if minimals is None else list(minimals)
    out: list = [None] * len(models)
    rows = []  # (index, aR, alpha_u, alpha_v, omega_u, omega_v, kappa, eta) of the paper systems
    for k, (model, minimal) in enumerate(zip(models, minimals)):
        try:
            reason = _why_not(model, minimal)
            if reason is not None:
                raise NotPaperSystemError(reason)
            m = model.minimal() if minimal is None else minimal
        except PhyszerosError as exc:
            out[k] = exc
            continue
        aR, au, av = m.residues.tolist()  # (the floats float(x) of each gives)
        alpha_u, alpha_v = au / aR, av / aR
        omega_u, omega_v = m.omegas.tolist()[1:3]
        rows.append((k, aR, alpha_u, alpha_v, omega_u, omega_v, alpha_u / alpha_v, omega_u / omega_v))
    if not rows:
        return out
    kappa = np.array([r[6] for r in rows])
    eta = np.array([r[7] for r in rows])
    av_all = np.array([r[3] for r in rows])
    brk_a, rej_a, trans_a = specials = special_values_array(kappa, eta)
    codes = np.asarray(_codes(kappa, eta, av_all, specials)).tolist()
    values = [[None if math.isnan(x) else x for x in v.tolist()] for v in (brk_a, rej_a, trans_a)]
    for j, (k, aR, alpha_u, alpha_v, omega_u, omega_v, kap, et) in enumerate(rows):
        out[k] = _view(aR, alpha_u, alpha_v, omega_u, omega_v, kap, et, values[0][j], values[1][j], values[2][j],
                       STRUCTURES[int(codes[j])])
    return out


def _view(aR, alpha_u, alpha_v, omega_u, omega_v, kappa, eta, brk, rej, trans, predicted) -> PaperView:
    """The :class:`PaperView` of these numbers (:func:`paper_view`'s and :func:`paper_views`' one assembly)."""
    a, b, c = (float(x) for x in paper_coefficients(kappa, eta, alpha_v, omega_v))
    # only the special values of alpha_v's own panel (its sign): those it can reach without
    # passing through alpha_v = 0, where the system stops being the paper's
    specials = [
        (v, n)
        for v, n in ((brk, "break-away"), (rej, "re-join"), (trans, "transition"))
        if v is not None and (v > 0) == (alpha_v > 0)
    ]
    if specials:
        margin, nearest = min((abs(alpha_v - v) / abs(v), n) for v, n in specials)
    else:
        margin, nearest = None, None
    return PaperView(
        omega_u=omega_u,
        omega_v=omega_v,
        alpha_R=abs(aR),
        alpha_u=alpha_u,
        alpha_v=alpha_v,
        sign_flipped=aR < 0,
        kappa=kappa,
        eta=eta,
        case=case_of(kappa, eta),
        panel="top" if alpha_v > 0 else "bottom",
        alpha_v_break_away=brk,
        alpha_v_rejoin=rej,
        alpha_v_transition=trans,
        a=a,
        b=b,
        c=c,
        predicted=predicted,
        alternating_signs=bool(alpha_u < 0 < alpha_v),
        margin=None if margin is None else float(margin),
        nearest=nearest,
    )


def paper_reason(model: ModalModel) -> str | None:
    """Why ``model`` is not the paper's system, or None when it is."""
    return _why_not(model)
