r"""Where to put the actuator and the sensor: a scan of placements, ranked by their zeros.

For a chain :math:`M q'' + K q = b u,\ y = c^T q` with n DoFs (mass i is DoF
i), :func:`scan_placements` tries

- a point force at each mass, :math:`b = e_k`, with
- a point sensor at each mass, :math:`c = e_j` (all n x n pairs, collocated included),
- a relative sensor between two masses, :math:`c = e_j - e_i` (i < j),
- a sensor point moving along the chain, as on a lever,

  .. math::

      c = (1 - \lambda) e_i + \lambda e_{i+1},

  for each adjacent pair over a grid of :math:`\lambda`, beyond the ends too
  (:math:`\lambda < 0` or :math:`> 1`); :math:`\lambda = 0` and 1 are the point
  sensors and are not repeated;

or, optionally, the model's own actuator with every scanned sensor, and each
point force with the model's own sensor. Each placement gets its modes,
residues and typed zeros (:class:`~physzeros.algebra.modal.ModalModel`), the paper's
view when it applies (:func:`~physzeros.algebra.paper.paper_view`), a margin and an
advice string that follow from docs/theory.md, sections 3 and 4.

The margin
----------
``margin`` is the relative distance :math:`|\alpha_v - v|/|v|` from the
placement's normalised :math:`\alpha_v` to the nearest special value v
(break-away, re-join, transition) at which, with :math:`\kappa` and
:math:`\eta` held, the placement changes between minimum phase and NMP. Only
special values of the placement's own panel (the sign of :math:`\alpha_v`)
count, since reaching the other panel means :math:`\alpha_v` passes through 0.
A value where the structure changes but the status does not (re-join in case
(c): a CNMP quartet becomes two RNMP pairs) is not a boundary. With a drop of
degree (:math:`a = 0`: the residues sum to zero, as for a point force and a
point sensor at different masses of a chain with diagonal M) alpha_v sits
exactly on the transition (and, when b = 0 too, on re-join); those values are
left out, because the zero pair they would exchange is at infinity: a small
change of b or c brings it in only far above the modes, where
:math:`S \approx -b/a`. The advice says so, and among equal margins such
placements rank after the others. Where no
boundary exists the margin is infinite (robust): case (a) top (all residues of
one sign), case (d) bottom, collocated pairs, and any placement whose nonzero
residues all have one sign (only MMP zeros, interlacing the poles).

This is not always :attr:`PaperView.margin <physzeros.algebra.paper.PaperView>`, which
is the distance to the nearest special value of any kind, and it is not
"infinite whenever the residues do not alternate": non-alternating residues rule
out CNMP zeros only (docs/theory.md, section 3); in cases (a), (b) and (c) bottom an
RMP-RNMP pair still appears past the transition :math:`\alpha_v = -1/(1+\kappa)`.

The ranking
-----------
Minimum-phase placements first, larger margin first (infinite, then finite,
then those without a closed-form margin; among equal margins, a drop of
degree last); then NMP placements, fewer NMP zeros
first, then smaller margin (closer to minimum phase). Ties are broken by
collocation (a collocated placement first among equal minimum-phase margins),
then by the label, then by scan order. Placements whose zeros double precision
cannot type (``Placement.undecided``, with the reason) rank after all others.
Margins are compared at 9 significant digits, so
mirror-image placements whose margins differ by rounding tie and fall back to
the label.

Everything but :func:`placement_study` is pure numpy; that one function
linearises an MJCF model through MuJoCo (imported on call).

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system" (Rath, Cui and Awtar,
   ASME Letters in Dynamic Systems and Control, 2021), Sections 4-5 (cases, panels, break-away, re-join,
   transition); docs/theory.md, sections 3 and 4 (alternating signs, collocation,
   serial chains, levers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from physzeros._checks import readonly as _readonly
from physzeros.errors import InputError, ModelError, NotPaperSystemError
from physzeros.algebra.modal import UNDECIDED, ModalModel, classify_roots, structure_of_roots
from physzeros.algebra.paper import STRUCTURES, PaperView, classify_closed_form, paper_view

__all__ = [
    "FRAGILE_MARGIN",
    "DEFAULT_LAMBDAS",
    "Placement",
    "lambda_grid",
    "scan_placements",
    "rank_placements",
]

#: A minimum-phase placement within this relative margin of a boundary is
#: called fragile in its advice.
FRAGILE_MARGIN = 0.05
#: Digits the lambda grid is rounded to, so that 0 and 1 come out exact.
_LAMBDA_DECIMALS = 12
#: Significant digits at which margins are compared when ranking.
_RANK_DIGITS = 9
#: With a drop of degree, special values within this relative distance of
#: alpha_v are the ones it sits on (a = 0 is decided at DEGREE_RTOL = 1e-9 of
#: the terms, so alpha_v agrees with the transition to about that).
_ON_SPECIAL_RTOL = 1e-8
#: Relative tolerance for "c is a positive multiple of b" (collocated).
_COLLOCATED_RTOL = 1e-12

_NMP_TYPES = ("RNMP", "CNMP")
_NMP_KINDS = ("RMP-RNMP", "CMP-CNMP")


def lambda_grid(lambda_min: float, lambda_max: float, steps: int) -> np.ndarray:
    r"""The lever positions :math:`\lambda`: ``steps`` evenly spaced values.

    Parameters
    ----------
    lambda_min, lambda_max : float
        Ends of the range, finite, ``lambda_min <= lambda_max`` (dimensionless:
        0 is mass i, 1 is mass i + 1).
    steps : int
        Number of values, >= 1 (1 gives ``lambda_min`` alone).

    Returns
    -------
    (m,) ndarray, read-only
        Ascending, rounded to 12 decimals (so 0 and 1 are exact), duplicates
        removed (``m <= steps``).

    Raises
    ------
    InputError
        A non-finite end, an empty range, or fewer than one step.
    """
    lo, hi = float(lambda_min), float(lambda_max)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"the lambda range must be finite, got [{lo!r}, {hi!r}]")
    if lo > hi:
        raise InputError(f"the lambda range [{lo:g}, {hi:g}] is empty: lambda-min must be <= lambda-max")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError(f"lambda-steps must be an integer >= 1, got {steps!r}")
    grid = np.round(np.linspace(lo, hi, int(steps)), _LAMBDA_DECIMALS) + 0.0  # + 0.0: no -0
    return _readonly(np.unique(grid))


#: The default lever grid: -0.5 to 1.5 in steps of 0.1.
DEFAULT_LAMBDAS = lambda_grid(-0.5, 1.5, 21)


@dataclass(frozen=True)
class Placement:
    r"""One actuator/sensor placement and what its zeros say about it.

    Attributes
    ----------
    rank : int
        1 is best (see the module docstring); 0 before ranking.
    label : str
        E.g. ``"force at mass 1, sensor at mass 3"``; masses count from 1.
    actuator, sensor : str
        The two halves of the label.
    actuator_kind : str
        ``"point"`` (a force at one mass) or ``"model"`` (the model's own actuator).
    sensor_kind : str
        ``"point"``, ``"relative"`` (:math:`e_j - e_i`), ``"lever"``
        (:math:`(1-\lambda)e_i + \lambda e_{i+1}`) or ``"model"``.
    lam : float or None
        :math:`\lambda` of a lever sensor, None otherwise.
    b, c : (n,) ndarray, read-only
        Actuator and sensor weights (dimensionless).
    collocated : bool
        c is a positive multiple of b.
    modal : ModalModel
        All modes (rad/s) and residues, cancelled ones included.
    structure : tuple of str
        The zero structure from the roots of N(S) (``ModalModel.structure``).
    nmp : bool
        An RMP-RNMP pair or a CMP-CNMP quartet is present.
    n_nmp_zeros : int
        Number of RNMP and CNMP zeros.
    paper : PaperView or None
        The paper's view; None when the model is not its system.
    paper_reason : str or None
        Why ``paper`` is None.
    margin : float or None
        Relative distance of alpha_v to the nearest special value of its panel
        at which the placement changes between minimum phase and NMP; ``inf``
        when there is none (robust, if minimum phase); None when there is no
        closed form.
    margin_to : str or None
        Which special value that is ("break-away", "re-join", "transition").
    margin_alpha_v : float or None
        Its value (normalised by alpha_R, like ``paper.alpha_v``).
    advice : str
        One line that follows from docs/theory.md, sections 3-4.
    undecided : str or None
        Why double precision cannot type this placement's zeros (a zero whose
        rounding bound leaves its type or existence open,
        :meth:`~physzeros.algebra.modal.ModalModel.undecided`, or a mode whose
        cancellation it cannot decide); then ``structure`` is
        ``("UNDECIDED",)``, ``nmp`` is False, the placement ranks last and
        its JSON zeros have the type ``"UNDECIDED"``. None: decided.
    """

    rank: int
    label: str
    actuator: str
    sensor: str
    actuator_kind: str
    sensor_kind: str
    lam: float | None
    b: np.ndarray
    c: np.ndarray
    collocated: bool
    modal: ModalModel
    structure: tuple[str, ...]
    nmp: bool
    n_nmp_zeros: int
    paper: PaperView | None
    paper_reason: str | None
    margin: float | None
    margin_to: str | None
    margin_alpha_v: float | None
    advice: str
    undecided: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "b", _readonly(self.b))
        object.__setattr__(self, "c", _readonly(self.c))

    @property
    def robust(self) -> bool:
        """True when the placement is minimum phase and no change of alpha_v within its panel makes
        it NMP (margin infinite)."""
        return not self.nmp and self.margin is not None and math.isinf(self.margin)

    def to_dict(self) -> dict:
        """The JSON object of ``physzeros placement --json`` (an infinite margin is written as null,
        with ``robust`` true)."""
        d = {
            "rank": self.rank,
            "label": self.label,
            "actuator": self.actuator,
            "sensor": self.sensor,
            "actuator_kind": self.actuator_kind,
            "sensor_kind": self.sensor_kind,
            "lambda": self.lam,
            "b": [float(x) for x in self.b],
            "c": [float(x) for x in self.c],
            "collocated": self.collocated,
        }
        if self.undecided is None:
            d.update(self.modal.to_dict())
            d["cancelled_omegas"] = [float(w) for w in self.modal.cancelled_omegas()]
        else:
            d["modes"] = [{"omega": float(w), "residue": float(a)} for w, a in zip(self.modal.omegas, self.modal.residues)]
            d["zeros"] = [dict(z.to_dict(), type=UNDECIDED) for z in self._located]
            d["structure"] = list(self.structure)
            d["cancelled_omegas"] = None
        d.update(
            {
                "nmp": self.nmp,
                "n_nmp_zeros": self.n_nmp_zeros,
                "paper": None if self.paper is None else self.paper.to_dict(),
                "paper_reason": self.paper_reason,
                "margin": self.margin,
                "margin_to": self.margin_to,
                "margin_alpha_v": self.margin_alpha_v,
                "robust": self.robust,
                "advice": self.advice,
            }
        )
        if self.undecided is not None:
            d["undecided"] = self.undecided
        return d

    @property
    def _located(self) -> tuple:
        """The zeros where the modes put them, for an undecided placement (untyped; empty if unknown)."""
        try:
            return classify_roots(self.modal.S_roots())
        except ModelError:
            return ()


# ---------------------------------------------------------------- the margin
#: Whether each of the paper's structures (by code) has NMP zeros.
_NMP_BY_CODE = np.array([any(k in _NMP_KINDS for k in s) for s in STRUCTURES])


def _is_nmp_code(codes: np.ndarray) -> np.ndarray:
    return _NMP_BY_CODE[codes]


def _degree_drop(view: PaperView) -> bool:
    """a = 0 (within the degree tolerance): alpha_v sits on the transition, a zero pair at infinity."""
    return len(view.predicted) < 2


def _status_margin(view: PaperView) -> tuple[float, str | None, float | None]:
    """``(margin, name, value)`` of the nearest minimum-phase/NMP boundary of ``view``'s panel.

    The panel's special values cut it into intervals; the status is evaluated
    by the closed form inside each (midpoints; half the first value; twice the
    last), and a value is a boundary when the status differs either side.
    With a drop of degree, the special values alpha_v sits on are left out:
    the pair they would exchange is at infinity (see the module docstring).
    """
    sign = 1.0 if view.alpha_v > 0 else -1.0
    drop = _degree_drop(view)
    named = [
        (v, n)
        for v, n in (
            (view.alpha_v_break_away, "break-away"),
            (view.alpha_v_rejoin, "re-join"),
            (view.alpha_v_transition, "transition"),
        )
        if v is not None and v * sign > 0 and not (drop and abs(view.alpha_v - v) <= _ON_SPECIAL_RTOL * abs(v))
    ]
    if not named:
        return math.inf, None, None
    named.sort(key=lambda vn: abs(vn[0]))
    mags = [abs(v) for v, _ in named]
    probes = [mags[0] / 2] + [(x + y) / 2 for x, y in zip(mags, mags[1:])] + [mags[-1] * 2]
    status = _is_nmp_code(classify_closed_form(view.kappa, view.eta, sign * np.array(probes)))
    best: tuple[float, str | None, float | None] = (math.inf, None, None)
    for i, (v, name) in enumerate(named):
        if status[i] != status[i + 1]:
            m = abs(view.alpha_v - v) / abs(v)
            if m < best[0]:
                best = (float(m), name, float(v))
    return best


def _one_sign(model: ModalModel) -> bool:
    al = model.minimal().residues
    return al.size > 0 and (bool(np.all(al > 0)) or bool(np.all(al < 0)))


def _short_reason(model: ModalModel) -> str:
    m = model.minimal()
    if not m.has_rigid_body_mode:
        if model.n_modes and not model.has_rigid_body_mode:
            return "no rigid-body mode"
        return "alpha_R = 0"
    return f"{m.n_modes} modes"


# ---------------------------------------------------------------- the advice
def _pct(m: float) -> str:
    return f"{100 * m:.3g} %"


def _describe(structure: tuple[str, ...]) -> str:
    if not structure:
        return "no zeros"
    counts = {k: structure.count(k) for k in sorted(set(structure))}
    names = {"MMP": "MMP pair", "RMP-RNMP": "RMP-RNMP pair", "CMP-CNMP": "CMP-CNMP quartet", "ORIGIN": "ORIGIN pair"}
    return ", ".join(f"{n} {names[k]}{'s' if n > 1 else ''}" for k, n in counts.items())


def _g(x: float) -> str:
    return f"{x:.4g}"


def _advice(model, structure, nmp, collocated, view, margin, margin_to, margin_v) -> str:
    """The advice line (see the module docstring for what the margin means)."""
    g = _g
    if collocated:
        return "collocated: only MMP zeros, interlacing the poles, for any masses and springs"
    if view is None:
        if _one_sign(model):
            return "all residues have one sign: only MMP zeros, interlacing the poles"
        status = "NMP" if nmp else "minimum phase"
        return f"{status}: {_describe(structure)}; no closed-form margin ({_short_reason(model)})"
    av = view.alpha_v
    alternating = view.alternating_signs
    if view.case == "a" and view.panel == "top":
        return "no NMP zeros for any alpha_v: residues do not alternate (all one sign, case (a), top)"
    if view.case == "d" and view.panel == "bottom":
        return "no NMP zeros for any alpha_v: residues do not alternate (case (d), bottom)"
    tail = "" if alternating else "; residues do not alternate: no CNMP zeros for any alpha_v"
    if nmp:
        if "CMP-CNMP" in structure:
            rej = "infinity" if view.alpha_v_rejoin is None else g(view.alpha_v_rejoin)
            head = (
                f"CNMP quartet: alpha_v = {g(av)} lies between break-away "
                f"{g(view.alpha_v_break_away)} and re-join {rej}"
            )
        elif structure == ("RMP-RNMP", "RMP-RNMP"):
            head = (
                f"two RMP-RNMP pairs: alpha_v = {g(av)} is past re-join "
                f"{'infinity' if view.alpha_v_rejoin is None else g(view.alpha_v_rejoin)} "
                f"(case ({view.case}): the quartet has split on the real axis)"
            )
        elif len(structure) == 1:
            head = (
                f"RMP-RNMP pair: alpha_v = {g(av)} sits on the transition {g(view.alpha_v_transition)} "
                "(degree drop: a second pair is at infinity)"
            )
        else:
            head = f"RMP-RNMP pair: past the transition alpha_v = {g(view.alpha_v_transition)} (alpha_v = {g(av)})"
        if margin is not None and math.isinf(margin):
            head += "; NMP for any alpha_v of this panel"
        elif margin is not None:
            head += f"; minimum phase {_pct(margin)} away, at {margin_to} {g(margin_v)}"
        return head + tail
    if _degree_drop(view):
        infinite = "two pairs" if not structure else "a second pair"
        head = (
            f"minimum phase ({_describe(structure)}); degree drop on the transition alpha_v = "
            f"{g(view.alpha_v_transition)}: {infinite} at infinity, which a small change of b or c "
            "can bring in far above omega_v as RMP-RNMP"
        )
        if margin is not None and not math.isinf(margin):
            head += f"; {_pct(margin)} from {margin_to} {g(margin_v)}"
    elif margin is None or math.isinf(margin):  # pragma: no cover - a/top and d/bottom returned above
        head = "minimum phase for any alpha_v of this panel"
    elif margin < FRAGILE_MARGIN:
        head = f"minimum phase now but within {_pct(margin)} of {margin_to} alpha_v = {g(margin_v)}: fragile"
    else:
        head = f"minimum phase: alpha_v = {g(av)} is {_pct(margin)} from {margin_to} {g(margin_v)}"
    return head + tail


# ------------------------------------------------------------------ the scan
def _collocated(b: np.ndarray, c: np.ndarray) -> bool:
    bb = float(b @ b)
    if bb == 0.0:
        return False
    t = float(c @ b) / bb
    return t > 0 and float(np.linalg.norm(c - t * b)) <= _COLLOCATED_RTOL * float(np.linalg.norm(c))


def _evaluate(modes, b, c, *, label, actuator, sensor, actuator_kind, sensor_kind, lam) -> Placement:
    """One placement; ``modes`` is ``(omegas, phi)`` of the chain, solved once for the whole scan."""
    omegas, phi, tree, M, K = modes
    # from_matrices, not re-solved: the modes, then what the matrices decide (N(S)'s degree, the
    # rigid-body residue's structure), then the spring tree's residues and zeros
    model = ModalModel.from_modes(omegas, phi, b, c).with_matrices(M, K, b, c).with_tree_residues(tree, b, c)
    model = model.with_structure(tree, b, c)
    try:
        roots = model.S_roots()  # once: zeros and structure are both typed from them
        undecided = model.undecided(roots)
    except ModelError as exc:  # a cancellation double precision cannot decide
        undecided = str(exc)
    if undecided is not None:
        return Placement(
            rank=0, label=label, actuator=actuator, sensor=sensor, actuator_kind=actuator_kind,
            sensor_kind=sensor_kind, lam=lam, b=b, c=c, collocated=_collocated(b, c), modal=model,
            structure=(UNDECIDED,), nmp=False, n_nmp_zeros=0, paper=None,
            paper_reason="the zeros are undecided in double precision", margin=None, margin_to=None,
            margin_alpha_v=None, advice=f"undecided: {undecided}", undecided=undecided,
        )
    structure = structure_of_roots(roots)
    zeros = classify_roots(roots)
    n_nmp = sum(z.type in _NMP_TYPES for z in zeros)
    collocated = _collocated(b, c)
    try:
        view, reason = paper_view(model), None
    except NotPaperSystemError as exc:
        view, reason = None, str(exc)
    if collocated or _one_sign(model):
        margin, margin_to, margin_v = math.inf, None, None
    elif view is None:
        margin, margin_to, margin_v = None, None, None
    else:
        margin, margin_to, margin_v = _status_margin(view)
    advice = _advice(model, structure, n_nmp > 0, collocated, view, margin, margin_to, margin_v)
    return Placement(
        rank=0,
        label=label,
        actuator=actuator,
        sensor=sensor,
        actuator_kind=actuator_kind,
        sensor_kind=sensor_kind,
        lam=lam,
        b=b,
        c=c,
        collocated=collocated,
        modal=model,
        structure=structure,
        nmp=n_nmp > 0,
        n_nmp_zeros=int(n_nmp),
        paper=view,
        paper_reason=reason,
        margin=margin,
        margin_to=margin_to,
        margin_alpha_v=margin_v,
        advice=advice,
    )


def _modes(M: np.ndarray, K: np.ndarray):
    """The chain's frequencies, mass-normalised shapes, spring tree (or None), M and K, as ModalModel.from_matrices has them."""
    from physzeros.algebra.modal import modes_of, spring_tree

    e = np.zeros(M.shape[0])
    e[0] = 1.0
    ModalModel.from_matrices(M, K, e, e)  # the same checks and errors (shapes, finite, definite)
    omegas, phi = modes_of(M, K)
    return omegas, phi, spring_tree(M, K), M, K


def _scanned_sensors(n: int, lambdas: np.ndarray) -> list[tuple[str, str, float | None, np.ndarray]]:
    """``(description, kind, lambda, c)`` of every scanned sensor, in scan order."""
    eye = np.eye(n)
    out: list[tuple[str, str, float | None, np.ndarray]] = [
        (f"sensor at mass {j + 1}", "point", None, eye[j]) for j in range(n)
    ]
    for i in range(n):
        for j in range(i + 1, n):
            out.append((f"relative sensor mass {j + 1} - mass {i + 1}", "relative", None, eye[j] - eye[i]))
    for i in range(n - 1):
        for lam in lambdas:
            lam = float(lam)
            if lam in (0.0, 1.0):
                continue  # the point sensors at mass i and i + 1
            c = (1.0 - lam) * eye[i] + lam * eye[i + 1]
            out.append((f"sensor at lambda={lam:.6g} between masses {i + 1} and {i + 2}", "lever", lam, c))
    return out


def _check_weights(v, n: int, what: str) -> np.ndarray | None:
    if v is None:
        return None
    arr = np.asarray(v, dtype=float)
    if arr.shape != (n,):
        raise InputError(f"{what} must have shape ({n},) to match M, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or not np.any(arr):
        raise InputError(f"{what} must be finite and not all zero, got {arr.tolist()}")
    return arr


def scan_placements(
    M,
    K,
    *,
    lambdas: Sequence[float] | np.ndarray = DEFAULT_LAMBDAS,
    b=None,
    c=None,
    actuator_name: str = "model actuator",
    sensor_name: str = "model sensor",
    progress=None,
) -> tuple[Placement, ...]:
    r"""Scan actuator/sensor placements on a chain and rank them by their zeros.

    Parameters
    ----------
    M : (n, n) array, kg
        Symmetric positive definite; DoF i is "mass i + 1" in the labels.
    K : (n, n) array, N/m
        Symmetric positive semi-definite.
    lambdas : (m,) array_like, dimensionless
        Lever positions for the moving sensor point (:func:`lambda_grid`);
        finite; 0 and 1 are skipped (they are point sensors); empty: no levers.
    b : (n,) array or None
        The model's own actuator. Given, it is kept and only the sensors are
        scanned (point, relative and lever sensors).
    c : (n,) array or None
        The model's own sensor. Given, it is kept and only the actuators are
        scanned (a point force at each mass).
    actuator_name, sensor_name : str
        How the labels name the kept actuator and sensor.
    progress : callable, optional
        ``progress(done, total)`` after each placement (the CLI's progress bar).

    With neither ``b`` nor ``c``, every point force is tried with every
    scanned sensor. With both, the union of the two scans and the model's own
    pair.

    Returns
    -------
    tuple of Placement
        Ranked, best first (:func:`rank_placements`).

    Raises
    ------
    InputError
        Bad shapes, non-finite ``lambdas``, ``b`` or ``c``, or all-zero ``b`` or ``c``.
    ModelError
        M not positive definite or K not positive semi-definite.

    Notes
    -----
    On a serial chain (M diagonal, K a chain Laplacian) a point force and a
    point sensor give only MMP zeros or none, collocated pairs only MMP zeros
    interlacing the poles (docs/theory.md, sections 3-4); NMP zeros come from
    relative and lever sensors, or from the model's own weights.
    """
    M = np.asarray(M, dtype=float)
    K = np.asarray(K, dtype=float)
    if M.ndim != 2 or M.shape[0] != M.shape[1] or M.shape[0] < 1 or K.shape != M.shape:
        raise InputError(f"M and K must be square (n, n) of one size n >= 1, got shapes {M.shape} and {K.shape}")
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(K))):
        raise InputError("M and K must be finite: got NaN or infinity")
    n = M.shape[0]
    lam = np.asarray(lambdas, dtype=float)
    if lam.ndim != 1 or not np.all(np.isfinite(lam)):
        raise InputError(f"lambdas must be a 1-D sequence of finite numbers, got {np.asarray(lambdas).tolist()!r}")
    b_kept = _check_weights(b, n, "b")
    c_kept = _check_weights(c, n, "c")
    eye = np.eye(n)
    sensors = _scanned_sensors(n, lam)
    todo = []  # (b, c, actuator description, actuator kind, sensor description, sensor kind, lambda)
    if b_kept is None and c_kept is None:
        for k in range(n):
            for desc, kind, lv, cv in sensors:
                todo.append((eye[k], cv, f"force at mass {k + 1}", "point", desc, kind, lv))
    if b_kept is not None:
        for desc, kind, lv, cv in sensors:
            todo.append((b_kept, cv, actuator_name, "model", desc, kind, lv))
    if c_kept is not None:
        for k in range(n):
            todo.append((eye[k], c_kept, f"force at mass {k + 1}", "point", sensor_name, "model", None))
    if b_kept is not None and c_kept is not None:
        todo.append((b_kept, c_kept, actuator_name, "model", sensor_name, "model", None))
    modes = _modes(M, K)
    out = []
    for i, (bv, cv, ad, ak, sd, sk, lv) in enumerate(todo):
        out.append(_evaluate(
            modes, bv, cv, label=f"{ad}, {sd}", actuator=ad, sensor=sd, actuator_kind=ak, sensor_kind=sk, lam=lv
        ))
        if progress is not None:
            progress(i + 1, len(todo))
    return rank_placements(out)


def _rounded(x: float) -> float:
    return float(f"{x:.{_RANK_DIGITS}g}")


def _rank_key(p: Placement, index: int) -> tuple:
    if p.undecided is not None:  # neither minimum phase nor NMP in double precision: after both
        return (2, p.label, index)
    m = p.margin
    drop = p.paper is not None and _degree_drop(p.paper)
    if not p.nmp:
        group, val = (1, 0.0) if m is None else (0, -_rounded(m))
        return (0, group, val, drop, not p.collocated, p.label, index)
    group, val = (1, 0.0) if m is None else (0, _rounded(m))
    return (1, p.n_nmp_zeros, group, val, p.label, index)


def rank_placements(placements: Sequence[Placement]) -> tuple[Placement, ...]:
    """Sort placements best first and number them from 1 (see the module docstring).

    Parameters
    ----------
    placements : sequence of Placement
        In any order; ties beyond the label keep this order.

    Returns
    -------
    tuple of Placement
        New objects with ``rank`` set.
    """
    order = sorted(range(len(placements)), key=lambda i: _rank_key(placements[i], i))
    return tuple(replace(placements[i], rank=r + 1) for r, i in enumerate(order))
