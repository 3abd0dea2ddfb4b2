"""Validation: the analytic zeros against those identified from a MuJoCo simulation.

For one model: linearise and classify (:mod:`physzeros.physics.analysis`), simulate a
force -> displacement experiment in MuJoCo (:mod:`physzeros.physics.simulate`),
identify the modal model from the record alone (:mod:`physzeros.identify`),
and compare (:func:`compare`): modes matched one to one, zeros with
multiplicity, structures, and the paper's closed form.

The verdict holds each error to ``max(base tolerance, sigmas * standard
error)``: noise-free records meet the base tolerances by orders of magnitude,
noisy ones are judged against their own uncertainty. A model whose structure
the uncertainty cannot decide (a perturbation of the identified parameters by
``sigmas`` standard errors changes it, or the analytic model sits on a special
value of alpha_v) is flagged ``near_boundary`` and judged on its zeros, not on a
type flip.
"""

from __future__ import annotations

import contextlib
import copyreg
import dataclasses
import functools
import gc
import io
import itertools
import math
import operator
import os
import pickle
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from physzeros.algebra.paper import structure_name
from physzeros.cores import mp_context, one_blas_thread, watch_parent
from physzeros.errors import IdentificationError, InputError, ModelError
from physzeros.identify import Identification, identify
from physzeros.algebra.modal import ModalModel
from physzeros.physics.analysis import Analysis, analyze_many, analyze_mjmodel
from physzeros.physics.mjcf import load_model
from physzeros.physics.signals import NOISY_VALIDATION_PERIODS, VALIDATION_PERIODS
from physzeros.physics.simulate import DEFAULT_INPUT, default_steps, make_input, simulate, simulate_many, simulate_models
from physzeros.physics.transfer import all_models, pack, unpack
from physzeros.records import Response
from physzeros.validate.comparison import Comparison, Tolerances, ValidationErrors, compare, compare_many
from physzeros.validate.noise import with_noise

__all__ = ["VERDICTS", "Validation", "Design", "validation_of", "decide", "record_floor", "record_steps", "design",
           "design_many", "linear_record", "record_plan", "identify_and_compare", "identify_and_compare_many",
           "simulate_grouped", "STABLE_FRACTION", "validate", "validate_mjmodel", "validate_many",
           "close_default_pools", "DEFAULT_POOL_IDLE"]


#: The three verdicts and the CLI's exit status of each (2 stays bad input).
VERDICTS = {"agree": 0, "disagree": 1, "unresolved": 3}


@dataclass(frozen=True)
class Validation:
    """The outcome of validating one model.

    Attributes
    ----------
    analysis : Analysis
        The analytic side.
    response : Response
        The simulated record (noise included when asked for); ``y`` from rest.
    identification : Identification
        What the identifier found from the record alone.
    y_fit : (n,) ndarray, m
        The identified model's response to the same input
        (``identification.response(response.u)``; computed on first read and
        kept, unless the verdict needed it already: a batch whose records all
        agree never pays for it, nor pickles it back from its workers).
    errors, thresholds, analytic_structure, identified_structure, structure_agrees, closed_form_agrees, near_boundary
        The comparison's fields, as documented in :class:`~physzeros.validate.comparison.Comparison`.
    agree : bool
        ``verdict == "agree"``.
    reasons : tuple of str
        Why the verdict is not ``agree`` (empty when it is): for ``unresolved``,
        which mode or zero the record cannot decide and why.
    verdict : str
        ``"agree"``: the identified model matches the analytic one within the
        tolerances. ``"disagree"``: it does not, and the record contradicts the
        analytic model (the analytic model's own response misses the record by
        more than :data:`CONSISTENT_FACTOR` times the record's floor).
        ``"unresolved"``: the comparison failed but the record cannot decide
        (it fits the analytic model as well as its precision allows: a mode
        too weak or two modes too close for the record, a model not linear at
        any amplitude tried, a zero pair whose type the precision cannot decide).
    amplitude : float, N
        The force amplitude of the record.
    superposition : float or None
        ``||y(2a) - 2 y(a)|| / ||2 y(a)||`` of the record; None for a model
        linear by construction (not checked).
    analytic_residual : float or None
        ``||y - y_analytic|| / ||y||``, the analytic model's own response
        through the record's integrator against the record; computed only when
        the comparison fails (None otherwise).
    """

    analysis: Analysis
    response: Response
    identification: Identification
    errors: ValidationErrors
    thresholds: ValidationErrors
    analytic_structure: tuple[str, ...]
    identified_structure: tuple[str, ...]
    structure_agrees: bool
    closed_form_agrees: bool | None
    near_boundary: bool
    agree: bool
    reasons: tuple[str, ...] = field(default=())
    verdict: str = "agree"
    amplitude: float = 1.0
    superposition: float | None = None
    analytic_residual: float | None = None

    @functools.cached_property
    def y_fit(self) -> np.ndarray:
        """The identified model's response to the record's input, (n,) ndarray, m (see the class docstring)."""
        return self.identification.response(self.response.u)

    @property
    def model_name(self) -> str:
        return self.analysis.model_name

    @property
    def identified(self) -> ModalModel:
        """The identified modal model (minimal form)."""
        return self.identification.model

    @property
    def steps(self) -> int:
        return self.response.n_steps

    @property
    def exit_status(self) -> int:
        """0 agree, 1 disagree, 3 unresolved."""
        return VERDICTS[self.verdict]

    def summary(self) -> str:
        """One line: verdict, errors and why."""
        e = self.errors
        head = {"agree": "agree", "disagree": "DISAGREE", "unresolved": "UNRESOLVED"}[self.verdict]
        tail = "" if self.agree else ": " + "; ".join(self.reasons)
        nb = " (near boundary)" if self.near_boundary else ""
        return (
            f"{head}{nb}: omega {e.omega:.2g}, residue {e.residue:.2g}, zeros {e.zeros:.2g}; "
            f"structure {structure_name(self.analytic_structure)} vs {structure_name(self.identified_structure)}{tail}"
        )

    def to_dict(self) -> dict:
        """The JSON object of ``physzeros validate --json``: analyze's fields plus the comparison."""
        d = self.analysis.to_dict()
        ident = self.identification
        r = self.response
        d["simulation"] = {
            "integrator": r.integrator,
            "timestep": r.dt,
            "steps": r.n_steps,
            "input": r.input_kind,
            "amplitude": self.amplitude,
            "superposition": self.superposition,
        }
        d["identified"] = ident.to_dict()
        d["errors"] = self.errors.to_dict()
        d["thresholds"] = self.thresholds.to_dict()
        d["structure_agrees"] = self.structure_agrees
        d["closed_form_agrees"] = self.closed_form_agrees
        d["near_boundary"] = self.near_boundary
        d["agree"] = self.agree
        d["verdict"] = self.verdict
        d["reasons"] = list(self.reasons)
        return d


def validation_of(analysis: Analysis, response: Response, identification: Identification, *,
                  tolerances: Tolerances = Tolerances(), amplitude: float | None = None,
                  superposition: float | None = None, limits: tuple[str, ...] = (),
                  coordinates: float = 0.0, comparison: Comparison | None = None) -> Validation:
    """The :class:`Validation` of one experiment: :func:`~physzeros.validate.comparison.compare`
    of the analytic modal model with the identification, the verdict, and the record and the fit kept beside it.

    ``limits`` are what the experiment's design could not reach (they explain
    an unresolved verdict); ``coordinates`` is the size of the absolute
    coordinates the record was computed from (m or rad; sets its rounding floor). ``comparison``:
    that comparison, when the caller made it already (:func:`~physzeros.validate.comparison.compare_many`).
    """
    c: Comparison = comparison if comparison is not None else compare(
        analysis.modal, identification, paper=analysis.paper, tolerances=tolerances, minimal=analysis.minimal)
    fit: list = []  # the identified model's response, where the verdict needs it (an agreement does not)

    def y_fit() -> np.ndarray:
        if not fit:
            fit.append(identification.response(response.u))
        return fit[0]

    verdict, reasons, r_a = decide(analysis.modal, c, response, identification, y_fit=y_fit,
                                   superposition=superposition, limits=limits, coordinates=coordinates)
    fields = {f.name: getattr(c, f.name) for f in dataclasses.fields(c)}
    fields.update(agree=verdict == "agree", reasons=reasons)
    fields.pop("undecided", None)
    out = Validation(
        analysis=analysis,
        response=response,
        identification=identification,
        verdict=verdict,
        amplitude=float(np.max(np.abs(response.u))) if amplitude is None else float(amplitude),
        superposition=superposition,
        analytic_residual=r_a,
        **fields,
    )
    if fit:
        out.__dict__["y_fit"] = fit[0]  # the cached property's value, computed for the verdict already
    return out


def record_floor(response: Response, *, coordinates: float = 0.0, superposition: float | None = None) -> float:
    r"""The relative precision of a record: what no model can be asked to fit better.

    .. math:: \max\left(\frac{\epsilon \sqrt{N} \max(C, \|y\|_\infty)}{\mathrm{rms}(y)},\ D\right)

    with ``C`` the absolute coordinates' size (rounding of each of ``N`` steps
    accumulates as a random walk) and ``D`` the superposition defect.
    """
    y = np.asarray(response.y)
    rms = float(np.sqrt(np.mean(y * y)))
    if rms == 0.0:
        return np.inf
    big = max(float(coordinates), float(np.max(np.abs(y))))
    return max(_EPS * np.sqrt(y.size) * big / rms, superposition or 0.0)


def decide(truth: ModalModel, c: Comparison, response: Response, identification: Identification, *,
           y_fit: np.ndarray | Callable[[], np.ndarray] | None = None, superposition: float | None = None,
           limits: tuple[str, ...] = (),
           coordinates: float = 0.0) -> tuple[str, tuple[str, ...], float | None]:
    """The verdict of a comparison given the record: (verdict, reasons, analytic residual or None).

    ``agree`` when the comparison agrees. Otherwise the analytic model's own
    response to the record's input (through the record's integrator map) is
    held against the record: ``r_a = ||y - y_analytic|| / ||y||``. When ``r_a``
    is within :data:`CONSISTENT_FACTOR` of the record's floor (the identified
    model's residual ``||y - y_fit|| / ||y||``, :func:`record_floor`), the record does not contradict the
    analysis and the verdict is ``unresolved``, with which mode or zero it
    cannot decide and why; else ``disagree``. A closed form that differs from
    the roots of N(S) is a disagreement of the analytic side itself, whatever
    the record. ``y_fit``: the identified model's response to the record's input, (n,) array (m), or a
    function of no arguments that gives it (called only where the verdict needs it); None: computed here.
    """
    undecided = tuple(getattr(c, "undecided", ()))
    if c.agree and not undecided:
        return "agree", (), None
    reasons = list(c.reasons)
    if c.closed_form_agrees is False:
        return "disagree", tuple(reasons), None
    truth = truth.minimal()
    r_a = _analytic_residual(truth, response)
    y = np.asarray(response.y)
    if y_fit is None:
        y_fit = identification.response(response.u)
    elif callable(y_fit):
        y_fit = y_fit()
    r_i = float(np.linalg.norm(y - y_fit)) / max(float(np.linalg.norm(y)), np.finfo(float).tiny)
    floor = max(r_i, record_floor(response, coordinates=coordinates, superposition=superposition))
    if not reasons and undecided:
        return "unresolved", undecided, r_a
    if r_a is not None and r_a > CONSISTENT_FACTOR * floor:
        reasons.append(f"the analytic model misses the record by {r_a:.3g} of its rms, "
                       f"the identified model by {r_i:.3g}: the simulation contradicts the analysis")
        return "disagree", tuple(reasons) + undecided, r_a
    why = list(limits) + _diagnose(truth, identification, response) + list(undecided)
    if not identification.success and identification.model.n_modes == 0:
        why.insert(0, identification.message)
    if superposition is not None and superposition > SUPERPOSITION_RTOL and not limits:
        why.append(f"the record departs from linear by {superposition:.3g} (superposition), beyond "
                   f"{SUPERPOSITION_RTOL:g}: the identifier fits that departure too")
    fit = "cannot be computed" if r_a is None else f"{r_a:.3g}"
    why.append(f"the record fits the analytic model to {fit} of its rms, the identified model to {r_i:.3g} "
               f"(record floor {floor:.3g}): the record does not contradict the analysis within its precision")
    return "unresolved", tuple(reasons + why), r_a


def _analytic_residual(truth: ModalModel, response: Response) -> float | None:
    """``||y - sum_i alpha_i h_i(u)|| / ||y||`` with the record's own integrator map (None when it has none here)."""
    from physzeros.identify import discrete

    y = np.asarray(response.y)
    ny = float(np.linalg.norm(y))
    if ny == 0.0 or truth.n_modes == 0:
        return None
    try:
        h = discrete.mode_responses(truth.omegas, response.u, response.dt, integrator=response.integrator)
    except Exception:  # a mode beyond the map's range: the record itself would have diverged
        return None
    return float(np.linalg.norm(y - truth.residues @ h)) / ny


def _diagnose(truth: ModalModel, ident: Identification, response: Response) -> list[str]:
    """Which analytic modes the record leaves undecided, and why (weak, or too close to a neighbour)."""
    from physzeros.identify import discrete

    out = []
    T = response.n_steps * response.dt
    w = truth.omegas
    gaps = np.diff(w)
    for i in np.flatnonzero(gaps * T < 2.0 * np.pi):
        out.append(f"modes {i + 1} and {i + 2} ({w[i]:.12g} and {w[i + 1]:.12g} rad/s) are {gaps[i]:.3g} rad/s apart: "
                   f"the record's {response.n_steps} steps hold {gaps[i] * T:.3g} rad of their beat")
    za, zi = truth.zeros(), ident.model.zeros(degree_rtol=ident.degree_rtol)
    if len(za) != len(zi) and ident.model.n_modes == truth.n_modes:  # same modes, another degree of N(S)
        far = max((abs(z.s) for z in zi), default=0.0)
        out.append(f"N(S) has {len(za) // 2} roots in the model, {len(zi) // 2} identified (largest |zero| "
                   f"{far:.3g} rad/s): the identified degree of N(S) is decided against the tolerance "
                   f"{ident.degree_rtol:.3g} its residues' uncertainty gives, and the model's N(S) drops further")
    try:
        h = discrete.mode_responses(w, response.u, response.dt, integrator=response.integrator)
    except Exception:
        return out
    y = np.asarray(response.y)
    share = np.linalg.norm(truth.residues[:, None] * h, axis=1) / max(float(np.linalg.norm(y)), np.finfo(float).tiny)
    got = ident.model.omegas
    for i in np.argsort(share):
        near = got.size and float(np.min(np.abs(got - w[i]))) <= 1e-3 * max(w[i], float(w.max()) * 1e-6)
        if not near:
            out.append(f"mode {i + 1} ({w[i]:.9g} rad/s, residue {truth.residues[i]:.3g}) carries {share[i]:.3g} of the "
                       f"record's rms and was not identified (fit residual {ident.fit_residual:.3g})")
    return out


# ---------------------------------------------------------------- the experiment

#: Longest record ``validate`` designs (steps), unless told otherwise (``--max-steps``).
MAX_STEPS = 2_000_000
#: A noise-free record resolves two modes ``d omega`` apart when it lasts
#: ``T >= BEAT_RADIANS / d omega`` (one radian of their beat): rounding is the only
#: noise, and the shipped close-mode model (1.4 rad of beat in 2 periods) meets the
#: 1e-9 targets.
BEAT_RADIANS = 1.0
#: The band of the predicted peak response, as a fraction of the model's own
#: length scale (:func:`~physzeros.physics.simulate.length_scales`), in which a
#: model whose equations are linear by construction keeps the 1 N default.
LINEAR_BAND = (1e-6, 1e-2)
#: Where the amplitude puts the predicted peak when it leaves that band.
LINEAR_TARGET = 1e-3
#: The first predicted peak (same units) for a model that is linear only near
#: qpos0 (hinges, spatial tendons, gravity); each failed superposition check
#: divides the amplitude by :data:`AMPLITUDE_STEP`, :data:`AMPLITUDE_TRIES` tries in all
#: (fewer when the defect grows: see :func:`linear_record`).
NEAR_TARGET = 1e-4
AMPLITUDE_STEP = 10.0
AMPLITUDE_TRIES = 4
#: Superposition: the record at twice the amplitude is twice the record, and the
#: record at the opposite force its opposite, when
#: ``max(||y(2a) - 2 y(a)||, ||y(-a) + y(a)||) <= SUPERPOSITION_RTOL ||2 y(a)||``. A quadratic
#: nonlinearity of relative size ``d`` in the record gives a defect ``d``; the
#: identifier fits structure down to about 1e-9 of a noise-free record with
#: extra modes (a spurious rigid mode, an offset: measured on a spring between
#: sites offset across the axis, whose defects of 6e-9 .. 6e-8 each gave 2-3
#: spurious modes), so the record must be linear to that.
SUPERPOSITION_RTOL = 1e-9
#: The weakest mode's predicted displacement must be at least this fraction of
#: the absolute coordinates (:func:`~physzeros.physics.simulate.coordinate_scale`),
#: i.e. ``1e7 eps``; a model that is linear by construction gets the amplitude
#: that lifts it there (up to the top of :data:`LINEAR_BAND`).
LIFT = 1e-9
#: A record the analytic model fits within this factor of the record's own
#: floor (the identified fit, the rounding, the superposition defect) does not
#: contradict the analysis: a failed comparison is then unresolved, not disagree.
CONSISTENT_FACTOR = 10.0

_EPS = float(np.finfo(float).eps)


def record_steps(omegas: np.ndarray, dt: float, *, periods: float, noisy: bool, max_steps: int | None = None) -> int:
    """Record length (steps of ``dt``) of a validation experiment.

    ``periods`` periods of the slowest flexible mode, and long enough to
    resolve the two closest modes (spacing ``d omega``): noise-free,
    ``T >= BEAT_RADIANS / d omega``; with noise, ``periods`` periods of their
    beat, ``T >= periods 2 pi / d omega``. At most ``max_steps`` when given.
    """
    n = default_steps(omegas, dt, periods=periods)
    gaps = np.diff(np.sort(omegas))
    gaps = gaps[gaps > 0]
    if gaps.size:
        beat = periods * 2.0 * np.pi if noisy else BEAT_RADIANS
        n = max(n, int(np.ceil(beat / float(gaps.min()) / dt * (1 - 1e-12))))
    return n if max_steps is None else min(n, int(max_steps))


#: Largest ``omega_max * dt`` a validation simulates: 90 % of the integrator's
#: stability limit for an undamped mode (RK4: 2 sqrt(2); semi-implicit Euler and
#: the implicit integrators, which give its map here: 2), from
#: :data:`physzeros.algebra.integrators.TABLE`.
STABLE_FRACTION = 0.9


def record_plan(modal: ModalModel, dt: float, integrator: str, *, periods: float, noisy: bool = False,
                max_steps: int | None = MAX_STEPS, minimal: ModalModel | None = None) -> tuple[int | None, str | None]:
    """The one record-length and stability policy of every validation: ``(steps, None)`` or ``(None, why not)``.

    A model whose actuator/sensor pair sees no flexible mode, or whose fastest
    mode has ``omega dt`` beyond :data:`STABLE_FRACTION` of the integrator's
    stability limit, is not simulated (the reason says why); any other gets
    :func:`record_steps` of its minimal form's frequencies (``minimal``, when
    the caller has it already).
    """
    from physzeros.algebra.integrators import TABLE

    om = (modal.minimal() if minimal is None else minimal).omegas
    if om.size == 0 or not np.any(om > 0):
        return None, "no flexible mode is seen by this actuator/sensor pair: nothing to validate"
    limit = STABLE_FRACTION * TABLE[integrator].stable_omega_dt
    wdt = float(np.max(modal.omegas)) * dt
    if wdt > limit:
        return None, (f"omega * dt = {wdt:.3g} is beyond {integrator}'s stable {limit:.3g}: "
                      "not simulated (shorten the timestep)")
    return record_steps(om, dt, periods=periods, noisy=noisy, max_steps=max_steps), None


def identify_and_compare(truth: ModalModel, response: Response, *, paper=None, n_modes: int | None = None,
                         n_dofs: int | None = None, tolerances: Tolerances = Tolerances()):
    """The one identify + compare step of every validation: ``(identification, comparison)``.

    The identifier's automatic order search reaches at least ``n_dofs + 2``
    modes (the model's size, when known; see :func:`_search`). ``validate`` and
    ``validate_many`` identify through the same :func:`_identified` and compare
    in :func:`validation_of`, which adds the verdict.
    """
    ident = _identified(response, n_modes=n_modes, n_dofs=n_dofs, unresolved_allowed=False)
    return ident, compare(truth, ident, paper=paper, tolerances=tolerances)


def identify_and_compare_many(truths, responses, *, papers, n_dofs: int | None = None,
                              tolerances: Tolerances = Tolerances(), batch: bool = True) -> list:
    """:func:`identify_and_compare` of each ``(truth, response, paper)``, the records identified in one
    batch (:func:`identified_many`); one ``(identification, comparison)`` per record, or the
    :class:`~physzeros.errors.PhyszerosError` that record's step raised. Warnings are issued in the
    loop's order. ``batch=False`` is the twin: the records identified one by one and compared one by one
    (:func:`~physzeros.validate.comparison.compare`; the batch compares with
    :func:`~physzeros.validate.comparison.compare_many`; the same bits, tested).
    """
    from physzeros.errors import PhyszerosError

    responses = list(responses)
    truths, papers = list(truths), list(papers)
    got = identified_many(responses, n_dofs=[n_dofs] * len(responses), unresolved_allowed=[False] * len(responses),
                          batch=batch)
    compared: dict = {}
    if batch:  # the comparisons' perturbation moves solved in one batch too (the same bits)
        ok = [i for i, (ident, _) in enumerate(got) if not isinstance(ident, Exception)]
        compared = dict(zip(ok, compare_many([truths[i] for i in ok], [got[i][0] for i in ok],
                                             papers=[papers[i] for i in ok], tolerances=tolerances)))
    out: list = []
    for i, (truth, paper, (ident, ws)) in enumerate(zip(truths, papers, got)):
        reissue_caught(ws)
        if isinstance(ident, Exception):
            out.append(ident)
            continue
        if batch:
            c = compared[i]
            out.append(c if isinstance(c, PhyszerosError) else (ident, c))
            continue
        try:
            out.append((ident, compare(truth, ident, paper=paper, tolerances=tolerances)))
        except PhyszerosError as exc:
            out.append(exc)
    return out


@dataclass(frozen=True)
class Design:
    """A designed validation experiment.

    Attributes
    ----------
    u : (steps,) ndarray, N
        The force, at :attr:`amplitude`.
    amplitude : float, N
    rule : str
        How the amplitude was chosen.
    peak_fraction : float
        Predicted largest ``|q_j| / scale_j`` at that amplitude (linear model).
    linear_by_construction : bool
        The equations of motion are linear at any amplitude (no superposition check needed).
    coordinate_scale : float, m or rad
        The absolute coordinates' size (:class:`~physzeros.physics.simulate.Geometry`): sets the record's rounding floor.
    limits : tuple of str
        What the design could not reach within its budget (record capped at ``max_steps``).
    """

    u: np.ndarray
    amplitude: float
    rule: str
    peak_fraction: float
    linear_by_construction: bool
    coordinate_scale: float = 0.0
    limits: tuple[str, ...] = ()


def _peak_per_unit(lin, scales: np.ndarray, u: np.ndarray, dt: float, input_kind: str, *, rigid: bool,
                   modes=None) -> float:
    """Bound on ``max_j |q_j(t)| / scale_j`` over the record for the input ``u`` (linear model, all DoFs).

    With the mass-normalised modes ``phi_i`` of ``(K, M)``, ``q = sum_i phi_i
    (phi_i . b) y_i`` and ``|y_i| <= g_i``: a pulse ``dt |u|max min(1/omega, T)``,
    a step ``|u|max min(2/omega^2, T^2/2)``, any other input ``dt ||u||_1
    min(1/omega, T)``. ``rigid=False`` leaves the rigid-body modes out (a
    translation of a model linear by construction changes nothing).
    ``modes``: :func:`_modes_of` the linearisation, when the caller has it
    (:func:`_modes_many`).
    """
    lam, phi, phib = _modes_of(lin) if modes is None else modes
    w = np.sqrt(lam)
    T = u.size * dt
    is_rigid = lam <= 1e-10 * float(np.max(lam, initial=0.0))
    with np.errstate(divide="ignore"):
        inv_w = np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), np.inf)
    if input_kind == "pulse":
        g = dt * float(np.max(np.abs(u))) * np.minimum(inv_w, T)
    elif input_kind == "step":
        g = float(np.max(np.abs(u))) * np.minimum(2.0 * inv_w**2, T * T / 2.0)
    else:
        g = dt * float(np.sum(np.abs(u))) * np.minimum(inv_w, T)
    if not rigid:
        g = np.where(is_rigid, 0.0, g)
    q = (np.abs(phi) * phib * g).sum(axis=1)
    return float(np.max(q / scales))


def _modes_of(lin):
    """(lam, phi, |phi^T b|): the eigenvalues (clipped at 0) and mass-normalised modes of (K, M), and each
    mode's force weight, for :func:`_peak_per_unit`."""
    L = np.linalg.cholesky(lin.M)  # K phi = lam M phi as a standard symmetric problem
    Li = np.linalg.inv(L)
    lam, v = np.linalg.eigh(Li @ lin.K @ Li.T)
    phi = Li.T @ v  # mass-normalised: phi^T M phi = I
    return np.maximum(lam, 0.0), phi, np.abs(phi.T @ lin.b)


def _modes_many(lins) -> list:
    """``[_modes_of(lin) for lin in lins]`` for linearisations of one size, the factorisations stacked: numpy's
    LAPACK and BLAS gufuncs take each matrix of a stack as they take it alone (the same bits, tested)."""
    M = np.stack([lin.M for lin in lins])
    K = np.stack([lin.K for lin in lins])
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    LiT = np.swapaxes(Li, 1, 2)
    lam, v = np.linalg.eigh(Li @ K @ LiT)
    phi = LiT @ v
    lam = np.maximum(lam, 0.0)
    return [(lam[i], phi[i], np.abs(phi[i].T @ lin.b)) for i, lin in enumerate(lins)]


def _amplitude_cap(mjmodel, analysis: Analysis, u1: np.ndarray, peak: float | None = None) -> float:
    """The largest amplitude whose input the actuator passes unclipped (inf when unlimited); ``peak``:
    ``max |u1|``, when known."""
    from physzeros.physics.simulate import force_limit

    peak = float(np.max(np.abs(u1))) if peak is None else peak
    return force_limit(mjmodel, actuator=analysis.actuator) / peak if peak > 0 else np.inf


def design(
    mjmodel,
    analysis: Analysis,
    dt: float,
    *,
    input_kind: str = DEFAULT_INPUT,
    periods: float,
    seed: int = 0,
    noisy: bool = False,
    steps: int | None = None,
    amplitude: float | None = None,
    max_steps: int = MAX_STEPS,
    integrator: str | None = None,
) -> Design:
    """Design the validation experiment of one model: record length, input, amplitude.

    Record length: :func:`record_steps` (``steps`` when given), capped at
    ``max_steps``; a cap that leaves the closest pair unresolved is listed in
    ``limits``.

    Amplitude (when ``amplitude`` is None), from the linear model and the
    model's own length scales (:func:`~physzeros.physics.simulate.length_scales`):
    ``p`` is the predicted peak of ``max_j |q_j| / scale_j`` per newton
    (:func:`_peak_per_unit`). A model linear by construction keeps 1 N when
    ``p`` lies in :data:`LINEAR_BAND`, else gets ``LINEAR_TARGET / p``; then,
    if its weakest mode would move less than :data:`LIFT` of the absolute
    coordinates, the amplitude rises to lift it there, at most to the band's
    top. Any other model starts at ``NEAR_TARGET / p`` (checked by
    superposition in :func:`validate_mjmodel`). Never above the actuator's
    force or control range.
    """
    return _design(mjmodel, analysis, dt, input_kind=input_kind, periods=periods, seed=seed, noisy=noisy,
                   steps=steps, amplitude=amplitude, max_steps=max_steps, integrator=integrator)


def design_many(mjmodels, analyses, dts, *, input_kind: str = DEFAULT_INPUT, periods: float) -> list[Design]:
    """``[design(m, a, dt, input_kind=..., periods=...) for m, a, dt in zip(...)]``, the models' geometry,
    linearity and modes read together for each layout
    (:func:`~physzeros.physics.simulate.linear_by_construction_many`, ``_geometries``,
    :func:`_modes_many`: the same answers as one by one, tested).

    Designed in order; the first model ``design`` refuses raises its error, as
    the loop would. A model whose pair the batch cannot read gets ``design`` itself.
    """
    from physzeros.errors import PhyszerosError
    from physzeros.physics.mjcf import layout, select
    from physzeros.physics.simulate import _GEOMETRY_STRUCTURE, _geometries, _sensor_adr, _shared
    from physzeros.physics.simulate import linear_by_construction_many

    mjmodels, analyses, dts = list(mjmodels), list(analyses), list(dts)
    shapes: list = [None] * len(mjmodels)
    groups: dict = {}
    for i, (m, a) in enumerate(zip(mjmodels, analyses)):
        try:
            sel = select(m, actuator=a.actuator, sensor=a.sensor)
            _sensor_adr(m, sel)  # a scalar sensor, as geometry() asks
        except PhyszerosError:
            continue  # design() raises it, in its turn
        groups.setdefault(layout(m), []).append((i, sel.sensor_id))
    for members in groups.values():
        ms = [mjmodels[i] for i, _ in members]
        lins = [analyses[i].linearization for i, _ in members]
        if len({lin.n_dofs for lin in lins}) == 1:
            try:
                modes = _modes_many(lins)
            except np.linalg.LinAlgError:  # an M that is not positive definite: design() says so, in its turn
                modes = [None] * len(lins)
        else:
            modes = [None] * len(lins)
        # whether the models share the structure both stacked reads need: asked once for both (None: each asks)
        shared = _shared(ms, _GEOMETRY_STRUCTURE) if SHARED_ONCE and len(ms) > 1 else None
        for (i, _), lbc, geo, mode in zip(members, linear_by_construction_many(ms, shared=shared),
                                          _geometries(ms, [s for _, s in members], shared=shared), modes):
            shapes[i] = (bool(lbc), geo, mode)
    out = []
    for m, a, dt, shape in zip(mjmodels, analyses, dts, shapes):
        d = None if shape is None else _design_lean(m, a, dt, input_kind=input_kind, periods=periods, shape=shape)
        out.append(_design(m, a, dt, input_kind=input_kind, periods=periods, shape=shape) if d is None else d)
    return out


#: Whether :func:`design_many` asks once whether a layout's models share the structure that
#: ``linear_by_construction_many`` and ``_geometries`` read stacked; False: each asks (the twin).
SHARED_ONCE = True


#: The most modes :func:`_design_lean` sums in Python floats: numpy sums fewer than 8 terms left to right
#: (its pairwise sum unrolls by 8 from there on), so below this a Python sum is the same bits.
_LEAN_MODES = 8


def _design_lean(mjmodel, analysis: Analysis, dt: float, *, input_kind: str, periods: float, shape) -> Design | None:
    """:func:`_design` at its defaults (seed 0, no noise, no ``steps`` or ``amplitude``, ``MAX_STEPS``)
    for what :func:`design_many` read (``shape``, its modes included), in Python floats; None where
    ``_design`` must answer: a refusal (it says why), a record capped by ``max_steps`` (its limit's words),
    an integrator without a map, more than :data:`_LEAN_MODES` DoFs or modes, a value not finite.

    Each step is ``_design``'s (:func:`record_plan`, :func:`record_steps`, :func:`_peak_per_unit`, the
    lift) on Python floats in numpy's order: the same bits (its twin, tested on every model the
    suite has: tests/test_design_many.py). About 40 us a model, against 0.16 ms.
    """
    from physzeros.algebra.integrators import TABLE
    from physzeros.physics.build import integrator_name

    by_construction, geo, modes = shape
    if modes is None:
        return None
    lam_a, phi_a, phib_a = modes
    modal = analysis.minimal
    om = modal.omegas.tolist()
    if len(om) >= _LEAN_MODES or len(lam_a) >= _LEAN_MODES or not om:
        return None
    name = integrator_name(mjmodel)
    if name is None:
        return None
    flexible = [w for w in om if w > 0]
    everything = analysis.modal.omegas.tolist()
    dt, periods = float(dt), float(periods)
    al = modal.residues.tolist()
    # a sum is finite only when every term is (an inf or nan propagates; an overflow only sends it to the twin)
    if not flexible or not math.isfinite(sum(om) + sum(everything) + sum(al)) or min(om) < 0:
        return None
    if not (math.isfinite(dt) and dt > 0 and math.isfinite(periods) and periods > 0):
        return None
    # record_plan: the stability limit, then record_steps of the minimal form's frequencies
    if max(everything) * dt > STABLE_FRACTION * TABLE[name].stable_omega_dt:
        return None
    slowest = min(flexible)
    n = int(math.ceil(periods * 2.0 * math.pi / slowest / dt * (1 - 1e-12)))  # default_steps
    w = sorted(om)
    gaps = [b - a for a, b in zip(w, w[1:]) if b - a > 0]
    if gaps:
        n = max(n, int(math.ceil(BEAT_RADIANS / min(gaps) / dt * (1 - 1e-12))))
    if 2.0 * math.pi / slowest / dt > MAX_STEPS or n > MAX_STEPS or n < 2:
        return None
    u1 = make_input(input_kind, n, dt, omegas=np.array(flexible),
                    amplitude=1.0, rng=np.random.default_rng(0) if input_kind in ("random", "multisine") else None)
    # _peak_per_unit
    lam, phib = lam_a.tolist(), phib_a.tolist()
    phi = np.abs(phi_a).tolist()
    if not math.isfinite(sum(lam) + sum(phib)):
        return None
    T = u1.size * dt
    top = max([0.0, *lam])
    peak = float(np.max(np.abs(u1)))
    size = peak if input_kind == "pulse" or input_kind == "step" else float(np.sum(np.abs(u1)))
    g = []
    for x in lam:
        wx = math.sqrt(x)
        inv = 1.0 / wx if wx > 0 else math.inf
        if input_kind == "step":
            gx = size * min(2.0 * (inv * inv), T * T / 2.0)  # numpy's inv_w**2 is its square
        else:
            gx = dt * size * min(inv, T)
        g.append(0.0 if by_construction and x <= 1e-10 * top else gx)
    scales = geo.length_scales.tolist()
    ratios = []
    for row, sc in zip(phi, scales):
        q = 0.0
        for p_i, b_i, g_i in zip(row, phib, g):
            q += p_i * b_i * g_i
        ratios.append(q / sc)
    if not math.isfinite(sum(ratios)):
        return None
    p = max(ratios)
    cap = _amplitude_cap(mjmodel, analysis, u1, peak)
    a, rule = _amplitude_rule(
        p, lambda: min(abs(r) / x for r, x in zip(al, om) if x > 0) * _per_unit_gain(u1, dt, input_kind),
        geo.coordinate_scale, by_construction)
    if a > cap:
        a, rule = cap, f"{cap:.3g} N: the actuator's force range (" + rule + ")"
    return Design(u=u1 * a, amplitude=a, rule=rule, peak_fraction=p * a, linear_by_construction=by_construction,
                  coordinate_scale=geo.coordinate_scale, limits=())


def _design(mjmodel, analysis: Analysis, dt: float, *, input_kind: str = DEFAULT_INPUT, periods: float, seed: int = 0,
            noisy: bool = False, steps: int | None = None, amplitude: float | None = None,
            max_steps: int = MAX_STEPS, integrator: str | None = None, shape=None) -> Design:
    """:func:`design`; ``shape``: the model's (linear by construction, Geometry, :func:`_modes_of` or None) when
    the caller read them already (:func:`design_many`), else read here."""
    from physzeros.physics.simulate import geometry, linear_by_construction

    modal = analysis.minimal
    omegas = modal.omegas
    if omegas.size == 0 or not np.any(omegas > 0):
        raise InputError(
            f"model {analysis.model_name!r} has no flexible mode its actuator/sensor pair sees: nothing to validate"
        )
    limits: list[str] = []
    from physzeros.physics.build import integrator_name

    name = integrator if integrator is not None else integrator_name(mjmodel)
    want = None
    if name is not None:
        want, refusal = record_plan(analysis.modal, dt, name, periods=periods, noisy=noisy, max_steps=None,
                                    minimal=modal)
        if refusal is not None:
            raise ModelError(f"model {analysis.model_name!r}: {refusal}")
    if steps is None:
        slowest = float(np.min(omegas[omegas > 0]))
        one_period = 2.0 * np.pi / slowest / dt
        if one_period > max_steps:  # no record within the budget sees even one period: refuse before simulating
            raise InputError(
                f"timestep {dt:g} s: one period of the slowest flexible mode ({slowest:.6g} rad/s) takes "
                f"{one_period:.3g} steps, more than max_steps = {int(max_steps)}: use a timestep of at least "
                f"{2.0 * np.pi / slowest / max_steps:.3g} s (--timestep) or raise --max-steps"
            )
        if want is None:
            want = record_steps(omegas, dt, periods=periods, noisy=noisy)
        n = min(want, int(max_steps))
        if want > n:
            w = np.sort(omegas)
            i = int(np.argmin(np.diff(w)))
            limits.append(
                f"modes at {w[i]:.12g} and {w[i + 1]:.12g} rad/s are {w[i + 1] - w[i]:.3g} rad/s apart: resolving them "
                f"needs {want} steps, more than max_steps = {int(max_steps)}"
            )
    else:
        n = int(steps)
    if n < 2:
        raise InputError(f"steps = {n} is too few: a record needs at least 2 steps")
    flexible = omegas[omegas > 0]
    u1 = make_input(input_kind, n, dt, omegas=flexible, amplitude=1.0, rng=np.random.default_rng(seed))
    lin = analysis.linearization
    if shape is None:
        by_construction = linear_by_construction(mjmodel)
        geo = geometry(mjmodel, actuator=analysis.actuator, sensor=analysis.sensor)
        modes = None
    else:
        by_construction, geo, modes = shape
    p = _peak_per_unit(lin, geo.length_scales, u1, dt, input_kind, rigid=not by_construction, modes=modes)
    cap = _amplitude_cap(mjmodel, analysis, u1)
    if amplitude is not None:
        a, rule = float(amplitude), "given"
    else:
        flex = modal.omegas > 0
        a, rule = _amplitude_rule(
            p, lambda: float(np.min(np.abs(modal.residues[flex]) / modal.omegas[flex])) * _per_unit_gain(u1, dt, input_kind),
            geo.coordinate_scale, by_construction)
    if amplitude is None and a > cap:
        a, rule = cap, f"{cap:.3g} N: the actuator's force range (" + rule + ")"
    return Design(u=u1 * a, amplitude=a, rule=rule, peak_fraction=p * a, linear_by_construction=by_construction,
                  coordinate_scale=geo.coordinate_scale, limits=tuple(limits))


def _amplitude_rule(p: float, weakest, coordinate_scale: float, by_construction: bool) -> tuple[float, str]:
    """The designed force amplitude (N) and its rule, before the actuator's force range caps it.

    ``p``: the predicted peak displacement per newton, as a fraction of the length scale;
    ``weakest()``: the weakest flexible mode's peak displacement per newton (m), called only where
    the lift needs it; ``coordinate_scale``: the sensor's rounding scale (m). One home for
    :func:`_design` and its lean path :func:`_design_lean`.
    """
    if not (math.isfinite(p) and p > 0):
        return 1.0, "1 N: no displacement predicted"
    if not by_construction:
        a = NEAR_TARGET / p
        return a, f"{a:.3g} N: predicted peak {NEAR_TARGET:g} of the length scale (linear near qpos0 only)"
    lo, hi = LINEAR_BAND
    if lo <= p <= hi:
        a, rule = 1.0, f"1 N: predicted peak {p:.3g} of the length scale, within [{lo:g}, {hi:g}]"
    else:
        a = LINEAR_TARGET / p
        rule = f"{a:.3g} N: 1 N would move {p:.3g} of the length scale, outside [{lo:g}, {hi:g}]"
    w = weakest()
    floor = LIFT * coordinate_scale
    if w * a < floor:
        a_lift = min(floor / w, hi / p)
        if a_lift > a:
            a, rule = a_lift, f"{a_lift:.3g} N: lifts the weakest mode to {w * a_lift:.3g} m (rounding {floor:.3g})"
    return a, rule


def _per_unit_gain(u1: np.ndarray, dt: float, input_kind: str) -> float:
    """``|y_i| * omega_i / |alpha_i|`` of a flexible mode for the unit input (as in :func:`_peak_per_unit`)."""
    if input_kind == "pulse":
        return dt
    return dt * float(np.sum(np.abs(u1)))


def _superposition(mjmodel, u: np.ndarray, *, actuator, sensor, integrator, timestep, input_kind):
    """(record at u, superposition defect), the three records simulated in one batch.

    The defect is ``max(||y(2u) - 2 y(u)||, ||y(-u) + y(u)||) / ||2 y(u)||``:
    scaling alone would pass a one-sided spring (positively homogeneous), the
    opposite force catches it.
    """
    r1, r2, r3 = simulate_many(mjmodel, np.stack([u, 2.0 * u, -u]), actuator=actuator, sensor=sensor,
                               integrator=integrator, timestep=timestep, nthread=1, input_kind=input_kind)
    den = 2.0 * float(np.linalg.norm(r1.y))
    bad = max(float(np.linalg.norm(r2.y - 2.0 * r1.y)), float(np.linalg.norm(r3.y + r1.y)))
    return r1, (bad / den if den > 0 else np.inf)


def linear_record(mjmodel, d: Design, auto: bool, *, actuator, sensor, integrator, timestep, input_kind):
    """The record of the design, checked by superposition when the model is not linear by construction.

    Returns (response, amplitude, defect or None, limits). A record passes
    when its defect is at most :data:`SUPERPOSITION_RTOL`. With an automatic
    amplitude, a failed check divides the amplitude by AMPLITUDE_STEP, at
    most AMPLITUDE_TRIES tries, and stops early when the defect grew
    (rounding, not the nonlinearity, then dominates: a smaller force only
    makes it worse); the record kept is the one of the smallest defect.
    """
    kw = dict(actuator=actuator, sensor=sensor, integrator=integrator, timestep=timestep, input_kind=input_kind)
    if d.linear_by_construction:
        return simulate(mjmodel, d.u, **kw), d.amplitude, None, ()
    tried: list[tuple[float, float, Response]] = []
    a, u = d.amplitude, d.u
    for k in range(AMPLITUDE_TRIES if auto else 1):
        resp, defect = _superposition(mjmodel, u, **kw)
        if defect <= SUPERPOSITION_RTOL:
            return resp, a, defect, ()
        if tried and defect > tried[-1][1]:
            tried.append((a, defect, resp))
            break
        tried.append((a, defect, resp))
        a, u = a / AMPLITUDE_STEP, u / AMPLITUDE_STEP
    best = min(tried, key=lambda t: t[1])
    what = ", ".join(f"{dd:.2g} at {aa:.3g} N" for aa, dd, _ in tried)
    return best[2], best[0], best[1], (
        f"the model is not linear at any amplitude tried: the record at twice the force is not twice the record "
        f"(defect {what}; tolerance {SUPERPOSITION_RTOL:g})",)


def validate_mjmodel(
    mjmodel,
    *,
    name: str,
    actuator: str | None = None,
    sensor: str | None = None,
    input_kind: str = DEFAULT_INPUT,
    periods: float | None = None,
    integrator: str | None = None,
    timestep: float | None = None,
    noise_snr_db: float | None = None,
    seed: int = 0,
    steps: int | None = None,
    amplitude: float | None = None,
    n_modes: int | None = None,
    max_steps: int = MAX_STEPS,
    analytic: Analysis | None = None,
    tolerances: Tolerances = Tolerances(),
) -> Validation:
    """:func:`validate` for a compiled ``mujoco.MjModel``.

    A damped model (``Analysis.damped``) returns a
    :class:`physzeros.validate.damped.DampedValidation` instead.

    ``analytic`` replaces the model's own analysis (to check a model against
    what it was meant to be: a regression test, or a test that edits the MJCF
    behind the analytic side's back).
    """
    _check_budget(max_steps, n_modes)
    analysis = analytic if analytic is not None else analyze_mjmodel(mjmodel, name=name, actuator=actuator, sensor=sensor)
    dt = float(timestep) if timestep is not None else float(mjmodel.opt.timestep)
    noisy = noise_snr_db is not None
    if periods is None:
        periods = NOISY_VALIDATION_PERIODS if noisy else VALIDATION_PERIODS
    d = design(mjmodel, analysis, dt, input_kind=input_kind, periods=periods, seed=seed, noisy=noisy,
               steps=steps, amplitude=amplitude, max_steps=max_steps, integrator=integrator)
    resp, a, defect, lin_limits = linear_record(
        mjmodel, d, d.rule != "given", actuator=actuator, sensor=sensor, integrator=integrator, timestep=timestep,
        input_kind=input_kind)
    if noise_snr_db is not None:
        resp = with_noise(resp, snr_db=noise_snr_db, rng=np.random.default_rng(seed + 1))
    if analysis.damped is not None:  # damped models: their own pipeline (validate.damped)
        return _damped(analysis, resp)
    ident = _identified(resp, n_modes=n_modes, n_dofs=analysis.linearization.n_dofs,
                        unresolved_allowed=bool(d.limits or lin_limits))
    return validation_of(analysis, resp, ident, tolerances=tolerances, amplitude=a, superposition=defect,
                         limits=d.limits + lin_limits, coordinates=d.coordinate_scale)


def _identified(resp: Response, *, n_modes, n_dofs, unresolved_allowed: bool) -> Identification:
    """The identification of a record; when the identifier refuses a record the design already
    knows it cannot decide (``unresolved_allowed``), an empty identification that says why.

    The empty one has no mode, ``success`` False and the identifier's message,
    so that the comparison fails and the verdict is ``unresolved`` with the
    design's limits as the reason; any other refusal is raised as it is.
    """
    from physzeros.errors import IdentificationError

    try:
        return identify(resp.u, resp.y, resp.dt, integrator=resp.integrator, n_modes=n_modes,
                        **_search(n_modes, n_dofs))
    except IdentificationError as exc:
        if not unresolved_allowed:
            raise
        return _empty_identification(resp, f"identification failed: {' '.join(str(exc).split())}")


def identified_many(responses, *, n_dofs, unresolved_allowed, batch: bool = True) -> list:
    """:func:`_identified` of each record (``n_modes=None``), the records identified in one batch
    (:func:`physzeros.identify.batch.identify_many`, bit-identical to the loop).

    ``n_dofs`` and ``unresolved_allowed`` are sequences, one entry per record.
    Returns one ``(identification or the IdentificationError to raise, warnings)`` per record,
    ``warnings`` the list of :class:`warnings.WarningMessage` the identification issued (not yet
    issued: :func:`reissue_caught` issues them where the loop would). ``batch=False`` is the twin: the loop.
    """
    from physzeros.identify.batch import identify_many

    responses = list(responses)
    out: list = [None] * len(responses)
    groups: dict[tuple, list[int]] = {}
    for i, d in enumerate(n_dofs):
        groups.setdefault(tuple(sorted(_search(None, d).items())), []).append(i)
    for opts, idx in groups.items():
        caught: list = []
        if batch:
            got = identify_many([(responses[i].u, responses[i].y, responses[i].dt, responses[i].integrator) for i in idx],
                                errors="return", caught=caught, **dict(opts))
        else:
            got = []
            for i in idx:
                with warnings.catch_warnings(record=True) as ws:
                    warnings.simplefilter("always")
                    try:
                        r = responses[i]
                        got.append(identify(r.u, r.y, r.dt, integrator=r.integrator, **dict(opts)))
                    except IdentificationError as exc:
                        got.append(exc)
                caught.append(list(ws))
        for i, ident, ws in zip(idx, got, caught):
            if isinstance(ident, IdentificationError) and unresolved_allowed[i]:
                ident = _empty_identification(responses[i], f"identification failed: {' '.join(str(ident).split())}")
            out[i] = (ident, ws)
    return out


def reissue_caught(caught) -> None:
    """Issue recorded :class:`warnings.WarningMessage` objects again, in order (category and message kept)."""
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=2)


def _empty_identification(resp: Response, message: str) -> Identification:
    known: dict[str, Any] = dict(model=ModalModel(np.zeros(0), np.zeros(0)), omega_std=np.zeros(0), residue_std=np.zeros(0),
                 covariance=np.zeros((0, 0)), fit_residual=1.0, noise_std=float("nan"), n_modes_selected=0,
                 order_rule="none: the identifier refused the record", order_trials=(), rejected=(), rigid_body=False,
                 degree_rtol=1e-9, integrator=resp.integrator, dt=resp.dt, n_samples=resp.n_steps, success=False,
                 status=0, message=message)
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(Identification):
        if f.name in known:
            kw[f.name] = known[f.name]
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            kw[f.name] = None  # a field this module does not know: nothing was identified
    return Identification(**kw)


def _check_budget(max_steps, n_modes) -> None:
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 16:
        raise InputError(f"max_steps = {max_steps!r} is out of range: it must be an integer >= 16")
    if n_modes is not None and (isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1):
        raise InputError(f"n_modes = {n_modes!r} is out of range: it must be an integer >= 1")


def _search(n_modes, n_dofs: int | None) -> dict:
    """Options of the identifier's automatic order search: high enough for the model at hand.

    The identifier's own default cap may be below a long chain's order; the
    search then goes up to the model's degrees of freedom plus two (spurious
    modes beyond them are what the comparison reports), never below the
    identifier's default.
    """
    if n_modes is not None or n_dofs is None:
        return {}
    default = _identify_cap()
    return {} if default is None else {"max_modes": max(default, int(n_dofs) + 2)}


_CAP: list[int | None] = []


def _identify_cap() -> int | None:
    """The identifier's default ``max_modes`` (None when it has no cap), looked up once."""
    if not _CAP:
        import inspect

        p = inspect.signature(identify).parameters.get("max_modes")
        # no parameter, or a default of None: the identifier's search has no cap to lift
        _CAP.append(p.default if p is not None and isinstance(p.default, int) else None)
    return _CAP[0]


def _damped(analysis: Analysis, resp: Response):
    """A damped model goes to its own pipeline (physzeros.validate.damped: damped identifier, poles and zeros)."""
    from physzeros.validate.damped import validate_damped

    return validate_damped(analysis, resp)


def validate(
    path: str | os.PathLike,
    *,
    actuator: str | None = None,
    sensor: str | None = None,
    input_kind: str = DEFAULT_INPUT,
    periods: float | None = None,
    integrator: str | None = None,
    timestep: float | None = None,
    noise_snr_db: float | None = None,
    seed: int = 0,
    steps: int | None = None,
    amplitude: float | None = None,
    n_modes: int | None = None,
    max_steps: int = MAX_STEPS,
    tolerances: Tolerances = Tolerances(),
) -> Validation:
    """Validate the MJCF model at ``path``: simulate, identify, compare.

    Parameters
    ----------
    path : path-like
        An MJCF file with (or with named) one actuator and one sensor.
    actuator, sensor : str, optional
        Names, required when the model has several.
    input_kind : str
        "pulse" (default), "step", "chirp", "multisine" or "random".
    periods : float, optional
        Record length in periods of the slowest flexible mode; with noise,
        also in periods of the beat of the closest two modes. Default 2
        noise-free (exact data), 5 with noise (more samples against it)
        (see :func:`record_steps`).
    integrator, timestep : optional
        Override the model's own (s for the timestep).
    noise_snr_db : float, optional
        White measurement noise on the displacement at this SNR (dB).
    seed : int
        Seeds the random input and the noise.
    steps : int, optional
        Record length in steps, instead of ``periods``.
    amplitude : float, optional
        Force amplitude, N (within a force-limited actuator's forcerange).
        Default: chosen from the model so that the response stays in its
        linear range (:func:`design`), and, for a model not linear by
        construction, checked by superposition: the record at twice the
        amplitude must be twice the record to :data:`SUPERPOSITION_RTOL` of
        its norm, else the amplitude is divided
        by 10, at most 4 tries, fewer when the defect grows; a model
        that fails every try is ``unresolved``, with the defects in ``reasons``.
    n_modes : int, optional
        Passed to the identifier (the rigid-body mode included); automatic when None.
    max_steps : int
        The longest record the design may ask for (default :data:`MAX_STEPS`):
        a closer pair of modes than that resolves is reported, and if the
        comparison then fails the verdict is ``unresolved``.
    tolerances : Tolerances

    Returns
    -------
    Validation
        ``verdict`` is ``"agree"``, ``"disagree"`` or ``"unresolved"`` (see :class:`Validation`).
    """
    return validate_mjmodel(
        load_model(path),
        name=Path(path).name,
        actuator=actuator,
        sensor=sensor,
        input_kind=input_kind,
        periods=periods,
        integrator=integrator,
        timestep=timestep,
        noise_snr_db=noise_snr_db,
        seed=seed,
        steps=steps,
        amplitude=amplitude,
        n_modes=n_modes,
        max_steps=max_steps,
        tolerances=tolerances,
    )


def validate_many(
    mjmodels,
    *,
    names,
    input_kind: str = DEFAULT_INPUT,
    periods: float = VALIDATION_PERIODS,
    timestep: float | None = None,
    nthread: int = 0,
    workers: int = 1,
    tolerances: Tolerances = Tolerances(),
    batch: bool = True,
    pool: "ValidationPool | None" = None,
) -> list[Validation]:
    """Validate many models at once.

    Each model gets the experiment :func:`validate_mjmodel` would give it (its
    own timestep unless ``timestep`` is given, its own record length), and the
    results equal a loop of :func:`validate_mjmodel` bit for bit, whatever
    ``workers`` is: MuJoCo's batch is bit-identical to a loop, and models whose
    records are of similar lengths are stepped together as long as the longest
    of them (the input held at its last value) and cut back to their own
    lengths, which changes no sample (a sample depends on earlier forces only).

    Parameters
    ----------
    mjmodels : sequence of mujoco.MjModel
        Each with one actuator and one sensor; never modified. Their sizes
        and timesteps may differ: the models of one data layout (the same
        sizes) are linearised, designed and simulated together.
    names : sequence of str
        One per model.
    input_kind, periods
        As in :func:`validate`.
    timestep : float, optional
        Simulate every model at this step (s) instead of its own.
    nthread : int
        With ``workers=1``: threads MuJoCo steps each batch on (0: every CPU).
    workers : int
        Processes to validate on, this one included. 1 (default): this
        process (after another thread's call validating here, if one is:
        ``warnings.catch_warnings`` is process-wide). ``n > 1``: the models are split into ``n`` contiguous chunks
        of equal size, each linearised, simulated (MuJoCo on one thread),
        identified and compared in one process: ``n - 1`` forked worker
        processes (forked where the platform allows, else spawned) take the
        first ``n - 1``, and this process validates the last itself meanwhile
        (its models and results are never pickled), unless another thread's
        call is validating here already: then every chunk goes to the
        workers. Warnings are re-raised here, once each, in the models'
        order; 0: one per CPU. An error is raised after the chunks before it
        (a list with an entry that is not an ``MjModel`` raises as ``workers=1`` does, in this process);
        an interrupt or an error ends the workers' chunks still running. BLAS
        runs on one thread throughout (its matrices are small: threads only contend).
    tolerances : Tolerances
    batch : bool
        Identify each chunk's records in one batch
        (:func:`physzeros.identify.batch.identify_many`: the small matrices of
        their subspace starts stacked into single LAPACK calls) and solve their
        comparisons' perturbation moves in one
        (:func:`~physzeros.validate.comparison.compare_many`), the default;
        False identifies and compares them one by one, the twin (the same bits, tested).
    pool : ValidationPool, optional
        Worker processes of the caller's (:class:`ValidationPool`): its
        ``workers`` (this process and the pool's forked workers) replaces
        ``workers``; the same results as without it, bit for bit. Without it,
        ``workers > 1`` runs on the default pool of ``workers - 1`` forked
        workers, kept across calls: forked at
        its first use, and forked again before any call for which this
        process's code is not what the workers were forked with (a function,
        class attribute or constant of a physzeros, numpy, scipy or mujoco
        module rebound or patched, a module imported since, a module's array
        written into, the environment changed: :func:`_code_state`), so that
        the workers never run other code than this process would. Its
        workers end after :data:`DEFAULT_POOL_IDLE` s without a call, at
        :func:`close_default_pools` and with this process. A fresh pool for
        one call: ``with ValidationPool(workers=n) as p: validate_many(..., pool=p)``.

    Returns
    -------
    list of Validation
        In the order of ``mjmodels``.
    """
    mjmodels = list(mjmodels)
    names = list(names)
    if len(names) != len(mjmodels):
        raise InputError(f"names has {len(names)} entries for {len(mjmodels)} models: give one name per model")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 0:
        raise InputError(f"workers = {workers!r} is out of range: it must be an integer >= 0 (0: every CPU)")
    if timestep is not None:
        h = float(timestep)
        if not (np.isfinite(h) and h > 0):
            raise InputError(f"timestep = {timestep!r} is out of range: it must be a finite number > 0 (s)")
    if pool is not None and not isinstance(pool, ValidationPool):
        raise InputError(f"pool = {pool!r} is not a ValidationPool: give one (physzeros.validate.ValidationPool) or None")
    if not mjmodels:
        return []
    workers = pool.workers if pool is not None else int(workers) or (os.cpu_count() or 1)
    workers = min(workers, len(mjmodels))
    job = dict(input_kind=input_kind, periods=periods, timestep=timestep, tolerances=tolerances, batch=bool(batch))
    # an entry that is not a model: refused here, as workers=1 refuses it (its analysis raises the first
    # refusal in the models' order before any record is made); sent to a worker it need not even pickle
    if workers == 1 or not all_models(mjmodels):
        # after another thread's call validating here, and none validates here beside it (_HERE)
        with _HERE:
            out, caught = _validate_chunk(mjmodels, names, nthread=nthread, **job)
        _reissue(caught)
        return out
    with contextlib.ExitStack() as stack:
        if pool is None:  # the kept default pool, forked again if this process's code changed since its fork
            pool = stack.enter_context(_DEFAULT.lease(workers))
        # this process validates a chunk of its own unless another thread's call is validating here already
        # (warnings.catch_warnings is process-wide): then every chunk goes to the forked workers
        here = _HERE.acquire(blocking=False)
        if here:
            stack.callback(_HERE.release)
        parts = _dispatch(mjmodels, names, pool, workers, job, here=here)
    out = []
    for part, caught in parts:
        out.extend(part)
        _reissue(caught)
    return out


#: Held while this process validates a ``validate_many`` call's models: a chunk beside its workers, or all of
#: a ``workers=1`` call's. One thread's call at a time does (``warnings.catch_warnings`` is process-wide: two
#: threads' blocks would restore each other's state, and warnings would go to a finished call's list); another
#: thread's call meanwhile sends all its chunks to the workers, or waits with ``workers=1``. Reentrant (a
#: call nested in the same thread nests its blocks properly); a forked child starts with it free.
_HERE = threading.RLock()


def _free_here_in_child() -> None:
    global _HERE
    _HERE = threading.RLock()  # (a thread of the parent that held it does not exist here)


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_free_here_in_child)


def _dispatch(mjmodels, names, pool: "ValidationPool", processes: int, job: dict, *, here: bool) -> list:
    """The chunks' ``(validations, warnings)`` in the models' order, validated on ``processes`` processes of
    ``pool``: ``processes - 1`` forked workers and, when ``here``, this process (the last chunk).

    One contiguous chunk per process, of equal sizes but for this process's, :data:`_CALLER_WEIGHT`
    times a worker's (from 10 models per process up): a chunk costs about 8 ms of its own (measured:
    4 and 8 chunks of 200 models cost 0.1 and 0.3 ms per validation more than 1 or 2), and the chunk
    validated here is neither sent nor sent back. Without ``here`` (another thread's call validates
    here) the workers get :data:`_CHUNKS_PER_WORKER` chunks each. The first error in the models' order
    is raised, after the chunks before it; a chunk of a worker's still running or queued then (or at an
    interrupt, here or while waiting) is ended with the workers (:meth:`ValidationPool._abandon`).
    """
    forks = min(pool.workers, processes) - 1
    count = processes if here else min(_CHUNKS_PER_WORKER * forks, len(mjmodels))
    chunks = _chunks(len(mjmodels), count, here=here)
    sent = chunks[:-1] if here else chunks
    futures: list = []
    try:
        if sent:
            executor = pool._executor()
            # each chunk's models as MJB bytes (transfer.pack), rebuilt in the worker into scratch models kept
            # per layout (transfer.unpack, checked byte for byte), not unpickled one by one; _PACKED False: the twin
            futures = [executor.submit(_validate_chunk_packed, pack(mjmodels[c]), names[c], nthread=1, **job)
                       if _PACKED else
                       executor.submit(_validate_chunk_pickled, mjmodels[c], names[c], nthread=1, **job) for c in sent]
        mine: Any = None
        if here:
            c = chunks[-1]
            try:
                mine = _validate_chunk(mjmodels[c], names[c], nthread=1, **job)
            except Exception as exc:  # raised in the models' order, after the workers' chunks before it
                mine = exc
        parts = [pickle.loads(f.result()) for f in futures]
        if isinstance(mine, Exception):
            raise mine
    except BaseException:  # an interrupt, or a chunk's error: no chunk of this call may go on running
        if not all(f.done() for f in futures):
            pool._abandon()
        raise
    return parts + ([mine] if here else [])


def _chunks(n: int, count: int, *, here: bool) -> list[slice]:
    """``count`` contiguous slices of ``n`` models, none empty (``1 <= count <= n``): of equal sizes, but
    for the last's (this process's, when ``here``), :data:`_CALLER_WEIGHT` times the others' from 10
    models per chunk up."""
    weights = np.ones(count)
    if here and n >= 10 * count:
        weights[-1] = _CALLER_WEIGHT
    bounds = (np.concatenate([[0.0], np.cumsum(weights)]) * (n / weights.sum())).round().astype(int)
    return [slice(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:])]


class ValidationPool:
    """Worker processes for :func:`validate_many`, kept across calls (``pool=``).

    ``ValidationPool(workers=n)`` validates on ``n`` processes: this one and
    ``n - 1`` forked workers (:attr:`pids`), as ``validate_many(..., workers=n)``
    does; without a pool that call runs on a default pool of ``n - 1``
    workers, forked again whenever this process's code changed; a fresh
    pool for each call would cost as much in forks and first touches of the
    parent's memory as short calls' validations. A pool forks its
    workers once, at its first use, and keeps them until :meth:`close` (or the
    end of its ``with`` block). The results are those of ``workers=1``, bit for
    bit (tested).

    The workers are forked from this process as it is at the pool's first use:
    a module changed after that (a test's monkeypatch) is not seen in them,
    though this process's own chunk of a call runs it. Patch before the first
    use, or use a fresh pool (or ``workers=1``, or ``validate_many``'s default
    pool, which forks again when the code changed) for code that patches.
    Each worker exits as soon as this process dies, however it dies
    (:func:`physzeros.cores.watch_parent`); none is left behind. A call
    during which a worker dies fails (``BrokenProcessPool``); the next call
    forks new workers.

    Parameters
    ----------
    workers : int
        Processes a call validates on, this one included (``workers - 1``
        are forked); 0 (default): one per CPU. 1: none is forked, and a
        call validates in this process alone.

    Examples
    --------
    >>> with ValidationPool(workers=2) as pool:  # doctest: +SKIP
    ...     first = validate_many(models, names=names, pool=pool)
    ...     second = validate_many(others, names=other_names, pool=pool)
    """

    def __init__(self, workers: int = 0):
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 0:
            raise InputError(f"workers = {workers!r} is out of range: it must be an integer >= 0 (0: every CPU)")

        self.workers = int(workers) or (os.cpu_count() or 1)
        self._pool: Any = None
        self._lock = threading.Lock()  # one thread forks, checks or ends the workers at a time

    def __enter__(self) -> "ValidationPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """End the workers (a later use forks new ones)."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None

    def _abandon(self) -> None:
        """End the workers now, mid-chunk (a call was interrupted or failed: its other chunks must not run on);
        a later use forks new ones, and the default pool stops serving this one."""
        with self._lock:
            if self._pool is not None:
                for p in list((self._pool._processes or {}).values()):
                    p.terminate()
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
        _DEFAULT.forget(self)

    @property
    def pids(self) -> tuple[int, ...]:
        """The forked worker processes' ids, ``workers - 1`` of them (this process, which validates a
        chunk of each call too, is not among them; empty before the first use and after :meth:`close`)."""
        return () if self._pool is None else tuple(sorted(p.pid for p in self._pool._processes.values()))

    def _executor(self):
        """The process pool of ``workers - 1`` workers, forked at the first call, and again after a worker
        died (a broken pool)."""
        with self._lock:
            return self._executor_locked()

    def _executor_locked(self):
        if self._pool is not None and (getattr(self._pool, "_broken", False) or not all(
                p.is_alive() for p in (self._pool._processes or {}).values())):
            self._pool.shutdown(wait=True, cancel_futures=True)  # a worker was killed: its pool takes no more work
            self._pool = None
        if self._pool is None:
            import concurrent.futures as cf

            one_blas_thread.prepare()  # built once here: the workers inherit it
            # the workers fork at the first submit, right after: a MuJoCo batch left in cyclic garbage here (an
            # error's traceback holds its frame) would be freed in a worker, whose collector then joins the batch's
            # threads, which are this process's (the worker aborts or waits for ever): free it here, where they run
            gc.collect()
            self._pool = cf.ProcessPoolExecutor(max(self.workers - 1, 1), mp_context=mp_context(),
                                                initializer=_worker_init)
        return self._pool


#: Modules whose namespaces (and classes) a default pool's workers must share with this process, besides
#: every ``physzeros`` module (see :func:`_code_state`).
_WATCHED_MODULES = ("numpy", "numpy.linalg", "scipy", "scipy.linalg", "scipy.linalg.lapack", "scipy.optimize",
                    "scipy.signal", "scipy.special", "mujoco", "mujoco.batch", "mujoco.rollout", "threadpoolctl")
#: MuJoCo's global callbacks (a worker forked before one was set would run without it), read into the state.
_MJCB = ("control", "passive", "act_bias", "act_dyn", "act_gain", "sensor", "time", "contactfilter")
#: The most items of a dict or list, and elements of an array, bound in a watched module whose contents
#: :func:`_code_state` reads (a larger one: only which object it is).
_OPEN_ITEMS = 1000
_OPEN_SIZE = 10_000
#: Seconds a default pool's workers wait idle for the next call before they end.
DEFAULT_POOL_IDLE = 30.0


def _code_state(glance: "_Glance | None" = None) -> tuple[tuple, list]:
    """What a forked worker must share with this process to run its code: ``(values, objects)``.

    ``values`` (compared by ``==``): the process id, the environment,
    numpy's error state, the names of the watched modules (every
    ``physzeros`` module, and :data:`_WATCHED_MODULES`), each module's
    names, each of its classes' attribute names, and the bytes of its small
    arrays. ``objects`` (compared by identity, and held, so that no id is
    reused): every module, every value bound in it, every attribute of its
    classes, each function's code and defaults, and the items of its dicts
    and lists. Rebinding any of them (an assignment, ``monkeypatch``, a
    reload), importing another watched module, or writing into a module's
    small array changes the state (a module's ``__warningregistry__``, which
    warnings it issued, does not); what it does not see is an object
    mutated in place deeper than that (a frozen dataclass forced with
    ``object.__setattr__``, a dict inside a dict).

    A memo of :data:`_MEMOS` (a dict or list of values its module's own
    code computes from the key, kept for the next call) is in ``objects``
    as itself and its entries, but not in ``values``: :func:`_same_state`
    lets it grow (a worker without the new entry computes the same value)
    and forks again when an entry it had is rebound or dropped.

    ``glance``: an empty :class:`_Glance`, filled with every place this
    walk reads, so that it can tell at a fraction of the walk's cost
    whether any of them changed since.
    """
    import sys
    import types

    import mujoco

    values: list = [os.getpid(), tuple(sorted(os.environ.items())), tuple(sorted(np.geterr().items()))]
    objects: list = [getattr(mujoco, f"get_mjcb_{cb}")() for cb in _MJCB]
    memos: list = []
    opened: set = set()  # ids of the values whose contents are in the state (each is held in objects)
    loaded = list(sys.modules.items())
    watched = [(k, v) for k, v in loaded if k == "physzeros" or k.startswith("physzeros.") or k in _WATCHED_MODULES]
    modules = sorted((k, v) for k, v in watched if v is not None)
    if glance is not None:  # (a name bound to None, which blocks its import, is skipped: the glance watches it)
        glance.begin(values, objects, modules, [k for k, v in watched if v is None], [k for k, _ in loaded])
    for name, mod in modules:
        # (a module's __warningregistry__ is which warnings it issued, not code)
        # (copied at once: another thread may bind a name meanwhile)
        # (sorted by name: the names are unique, so the pairs' comparison never reaches the values)
        # (each place read once: the glance takes what this walk read, not what a later read finds)
        space = vars(mod)
        read = list(space.items())
        items = sorted((k, v) for k, v in read if k != "__warningregistry__")
        values.append((name, tuple(k for k, _ in items)))
        objects.append(mod)
        if glance is not None:
            glance.mapping(space, read)
        for k, v in items:
            objects.append(v)
            if id(v) in opened:  # its contents are in the state already (every module's __builtins__: one dict)
                continue
            if k in _MEMOS.get(name, ()) and isinstance(v, (dict, list)):
                opened.add(id(v))
                memos.append(_Memo(v, list(v.items()) if isinstance(v, dict) else list(enumerate(v))))
                continue
            owner = getattr(v, "__module__", None) if isinstance(v, type) else None
            if owner == name:  # a class in its own module (only there)
                opened.add(id(v))
                read = list(vars(v).items())
                attrs = [(a, x) for a, x in read if a != "__slotnames__"]  # (pickle's cache)
                values.append(tuple(a for a, _ in attrs))
                objects.extend(x for _, x in attrs)
                if glance is not None:
                    glance.mapping(vars(v), read)
            elif isinstance(v, types.FunctionType):
                opened.add(id(v))
                parts = (v.__code__, v.__defaults__, v.__kwdefaults__)
                objects.extend(parts)
                if glance is not None:
                    glance.function(v, parts)
            elif isinstance(v, dict) and len(v) <= _OPEN_ITEMS:
                opened.add(id(v))
                entries = list(v.items())
                values.append(len(entries))
                objects.extend(x for entry in entries for x in entry)
                if glance is not None:
                    glance.mapping(v, entries, keys_held=True)
            elif isinstance(v, list) and len(v) <= _OPEN_ITEMS:
                opened.add(id(v))
                seq = list(v)
                values.append(len(seq))
                objects.extend(seq)
                if glance is not None:
                    glance.sequence(v, seq)
            elif isinstance(v, np.ndarray) and v.size <= _OPEN_SIZE:
                opened.add(id(v))
                data = v.tobytes()
                values.append(data)
                if glance is not None:
                    glance.array(v, data)
            elif glance is not None and isinstance(v, type):  # (not in its own module: which it is, read above)
                glance.type_(v, owner)
            elif glance is not None and isinstance(v, (dict, list, np.ndarray)):  # too large to open: unless it shrinks
                glance.large.append(v)
    if glance is not None:
        glance.end(memos)
    return tuple(values), objects + memos


class _Glance:
    """Every place a :func:`_code_state` walk read, to tell cheaply whether any changed (:meth:`unchanged`).

    It holds the walk's watched modules, each mapping it listed (the
    modules' namespaces, their own classes' ``vars``, the dicts bound in
    them), the functions, lists and small arrays it opened, the classes it
    did not open (whose ``__module__`` decided that), the dicts, lists and
    arrays it left for their size (which it would open, shrunk), the watched
    names ``sys.modules`` binds to None, the memos' entries and the
    process-wide values (pid, environment, numpy's error state, MuJoCo's
    callbacks), and the contents of each as the walk read them. When
    :meth:`unchanged` is true, a walk now would read the same keys and the
    same objects in the same places, so it would return the same state;
    when false, something may differ (a warning's first registry, pickle's
    ``__slotnames__``, a memo that grew, or a real change: the caller walks
    again, and decides). It compares in C (``map`` of ``operator.is_`` over
    the flattened contents): 0.5 ms against the walk's 3.4 (2-core machine).
    """

    def __init__(self):
        self.functions: list = []
        self.lists: list = []
        self.arrays: list = []
        self.types: list = []
        self.large: list = []  # the dicts, lists and arrays the walk did not open for their size
        self._mappings: list = []
        self._keyed: list = []  # the mappings whose keys the walk holds (compared by identity)
        self._reads: dict = {"mappings": [], "keyed": [], "functions": [], "lists": [], "arrays": [], "types": []}
        self._then: tuple = ()

    # what the walk read of each place, as it read it: the contents then, which unchanged() compares with the
    # places now (read again at the walk's end, a change another thread made meanwhile would be the glance's
    # "then" while the walk's state holds what was there before)
    def begin(self, values: list, objects: list, modules: list, nones: list, loaded: list) -> None:
        self._pid, self._environ, self._geterr = values[:3]
        self._callbacks = list(objects)
        self._module_names = frozenset(loaded)  # (sys.modules' names as the walk read them; an import since: walk again)
        self._modules = modules
        self._nones = nones  # watched names bound to None in sys.modules (a module bound there since: walk again)

    def mapping(self, m, read: list, *, keys_held: bool = False) -> None:
        """A mapping the walk listed, ``read`` its items as the walk read them; ``keys_held``: the walk holds its
        keys too (a dict bound in a module), which are then compared by identity (an equal key of another
        object is a change there), not only by ``==``."""
        self._mappings.append(m)
        self._reads["mappings"].append(read)
        if keys_held:
            self._keyed.append(m)
            self._reads["keyed"].append(read)

    def function(self, f, parts: tuple) -> None:
        """A function the walk opened, ``parts`` its code, defaults and keyword defaults as the walk read them."""
        self.functions.append(f)
        self._reads["functions"].append(parts)

    def sequence(self, seq: list, read: list) -> None:
        """A list the walk opened, ``read`` its items as the walk read them."""
        self.lists.append(seq)
        self._reads["lists"].append(read)

    def array(self, a: np.ndarray, data: bytes) -> None:
        """A small array the walk opened, ``data`` its bytes as the walk read them."""
        self.arrays.append(a)
        self._reads["arrays"].append(data)

    def type_(self, t: type, owner) -> None:
        """A class the walk did not open, ``owner`` its ``__module__`` as the walk read it."""
        self.types.append(t)
        self._reads["types"].append(owner)

    def end(self, memos: list) -> None:
        self._memos = [(memo.memo, memo.entries) for memo in memos]
        r = self._reads
        # _contents()'s layout, of what the walk read
        self._then = ([len(x) for x in r["mappings"]], [k for x in r["mappings"] for k, _ in x],
                      [v for x in r["mappings"] for _, v in x], [p for x in r["functions"] for p in x],
                      [len(x) for x in r["lists"]], [v for x in r["lists"] for v in x], list(r["arrays"]),
                      list(r["types"]), [k for x in r["keyed"] for k, _ in x])
        del self._reads

    def _contents(self) -> tuple:
        """The places' contents: (the mappings' lengths, their keys, their values, the functions' code and
        defaults, the lists' lengths, their items, the arrays' bytes, the unopened classes' modules, the keys
        of the mappings whose keys the walk holds)."""
        chain, of = itertools.chain.from_iterable, operator
        return (list(map(len, self._mappings)), list(chain(self._mappings)),
                chain(map(of.methodcaller("values"), self._mappings)),
                chain(map(of.attrgetter("__code__", "__defaults__", "__kwdefaults__"), self.functions)),
                list(map(len, self.lists)), chain(self.lists),
                list(map(of.methodcaller("tobytes"), self.arrays)),
                [getattr(t, "__module__", None) for t in self.types], chain(self._keyed))

    def unchanged(self) -> bool:
        """Whether every place the walk read holds what it held then (False: walk again to decide)."""
        import sys

        import mujoco

        if (os.getpid() != self._pid or sys.modules.keys() != self._module_names
                or tuple(sorted(os.environ.items())) != self._environ
                or tuple(sorted(np.geterr().items())) != self._geterr
                or not all(map(operator.is_, self._callbacks,
                               [getattr(mujoco, f"get_mjcb_{cb}")() for cb in _MJCB]))
                or not all(sys.modules.get(name) is mod for name, mod in self._modules)
                or any(sys.modules.get(name) is not None for name in self._nones)
                or not all(len(x) > _OPEN_ITEMS if not isinstance(x, np.ndarray) else x.size > _OPEN_SIZE
                        for x in self.large)):
            return False  # (the last: a container the walk left for its size, which it would open now)
        try:  # (a mapping changed size meanwhile, in another thread: RuntimeError)
            lens, keys, vals, funcs, list_lens, items, arrays, modules, held = self._then
            n_lens, n_keys, n_vals, n_funcs, n_list_lens, n_items, n_arrays, n_modules, n_held = self._contents()
            # the lengths first (the identities' maps stop at the shorter); the identities streamed, in C
            # (a dict's keys also by identity, as the walk holds them: an equal key of another object is a change)
            if (lens != n_lens or list_lens != n_list_lens or keys != n_keys or arrays != n_arrays
                    or modules != n_modules or not all(map(operator.is_, vals, n_vals))
                    or not all(map(operator.is_, held, n_held))
                    or not all(map(operator.is_, funcs, n_funcs)) or not all(map(operator.is_, items, n_items))):
                return False
        except RuntimeError:
            return False
        for memo, entries in self._memos:  # each entry it held is there, the same object (a memo may grow)
            if isinstance(memo, dict):
                if any(memo.get(k, _MISSING) is not v for k, v in entries):
                    return False
            elif len(memo) < len(entries) or any(memo[i] is not v for i, v in entries):
                return False
        return True


def _same_state(held: tuple[tuple, list], now: tuple[tuple, list]) -> bool:
    """Whether the :func:`_code_state` ``now`` is the ``held`` one: the same values, the same objects, and each
    memo holding at least the entries it held (the same values: a memo that only grew is the same code)."""
    (hv, ho), (nv, no) = held, now
    if hv != nv or len(ho) != len(no):
        return False
    for a, b in zip(ho, no):
        if isinstance(a, _Memo):
            if not (isinstance(b, _Memo) and b.memo is a.memo):
                return False
            memo = a.memo
            if isinstance(memo, dict):
                if any(memo.get(k, _MISSING) is not v for k, v in a.entries):
                    return False
            elif len(memo) < len(a.entries) or any(memo[i] is not v for i, v in a.entries):
                return False
        elif a is not b:
            return False
    return True


@dataclass(frozen=True)
class _Memo:
    """A memo of :data:`_MEMOS` and its entries, (key, value) pairs, as :func:`_code_state` saw them."""

    memo: Any
    entries: list


_MISSING = object()
#: Memos of the default pool's state (:func:`_code_state`), by module: a cache of values the module computes
#: from the key alone (workspace sizes, constant masks, the identifier's default cap, the covariance's rounding
#: floor per record length and row order per shape), filled at first use.
_MEMOS: dict[str, tuple[str, ...]] = {
    "physzeros.identify.fit": ("_GELSD_WORK", "_TRIU", "_EYES", "_FLOOR2", "_J_ORDER"),
    "physzeros.identify.subspace": ("_POLY", "_TRIU"),
    "physzeros.validate.experiment": ("_CAP",),
    "physzeros.physics.mjcf": ("_SIZE_FIELDS", "_SIZES_AT_ONCE"),
}


class _DefaultPools:
    """The kept pool ``validate_many`` uses without ``pool=``: one per worker count, forked at its first use.

    A call leases it (:meth:`lease`) only while :func:`_code_state` is what
    it was when the pool forked: otherwise (and after a worker died:
    :meth:`ValidationPool._executor`) a fresh one is forked, so that the
    workers always run the code this process would run; the old one ends
    when its last call does. The workers end after :data:`DEFAULT_POOL_IDLE`
    seconds without a call, at :func:`close_default_pools`, and with this
    process (:func:`physzeros.cores.watch_parent`). One daemon thread watches
    for that idleness (:meth:`_watch`), started at the first call after none
    was running, and a call's end only moves its deadline: a thread started
    at each call's end (a ``threading.Timer``) cost 0.2 ms alone and up to 4
    under load, on the call's critical path.
    """

    def __init__(self):

        self._lock = threading.Lock()
        self._held: dict = {}  # workers -> (state values, state objects, ValidationPool, its _Glance)
        self._leases: dict = {}  # id(pool) -> [pool, calls running on it]
        self._deadline = 0.0  # (time.monotonic) when the held pools end, unless a call comes first
        self._wake_at = math.inf  # when the watcher wakes next
        self._wake = threading.Event()  # set: the watcher wakes now (an earlier deadline, a close)
        self._watcher: threading.Thread | None = None

    @contextlib.contextmanager
    def lease(self, workers: int):
        with self._lock:
            held = self._held.get(workers)
            if held is None or not held[3].unchanged():  # (the glance: the walk's places, each as it was)
                glance = _Glance()
                values, objects = _code_state(glance)
                if held is not None and not _same_state((held[0], held[1]), (values, objects)):
                    self._retire(held[2])  # forked from other code: never serve it again
                    held = None
                if held is not None:  # the same code (a memo grew, a warning's registry, pickle's cache): glance anew
                    held = self._held[workers] = (held[0], held[1], held[2], glance)
            if held is None:
                pool = ValidationPool(workers=workers)
                pool._executor()  # what it prepares before its workers fork (at the first submit) is in the state
                glance = _Glance()
                values, objects = _code_state(glance)
                held = (values, objects, pool, glance)
                self._held[workers] = held
            pool = held[2]
            self._leases.setdefault(id(pool), [pool, 0])[1] += 1
        try:
            yield pool
        finally:
            with self._lock:
                lease = self._leases[id(pool)]
                lease[1] -= 1
                if not lease[1]:
                    del self._leases[id(pool)]
                    if all(h[2] is not pool for h in self._held.values()):
                        pool.close()  # retired while this call ran on it
                if not self._leases:
                    if self._held:
                        self._arm()
                    else:  # (nothing left to end: the watcher, waiting for the calls' end, ends)
                        self._wake.set()

    def _arm(self) -> None:
        """The held pools end :data:`DEFAULT_POOL_IDLE` s from now unless a call comes first (under the lock)."""
        self._deadline = time.monotonic() + DEFAULT_POOL_IDLE
        if self._watcher is None or not self._watcher.is_alive():  # (a forked child has none of its parent's)
            self._wake_at = self._deadline
            self._wake.clear()
            self._watcher = threading.Thread(target=self._watch, name="physzeros-default-pool-idle", daemon=True)
            self._watcher.start()
        elif self._deadline < self._wake_at:  # sooner than it wakes (waiting for the calls' end; a lowered idle time)
            self._wake.set()

    def _watch(self) -> None:
        """The watcher: sleeps until the deadline, ends the held pools if no call came meanwhile, then ends."""
        while True:
            with self._lock:
                now = time.monotonic()
                if self._watcher is not threading.current_thread():
                    return  # (another took its place: this one was woken by a close, too late)
                if not self._held or (not self._leases and now >= self._deadline):
                    self._close()
                    self._watcher = None
                    return
                # while calls run, no deadline: the last one's end arms one and wakes it (a wait of
                # DEFAULT_POOL_IDLE per wake-up here turned into a busy loop for the whole call at 0)
                self._wake_at = self._deadline if not self._leases else math.inf
                self._wake.clear()
                wait = None if self._leases else self._wake_at - now
            self._wake.wait(wait)

    def forget(self, pool: "ValidationPool") -> None:
        """Never lease ``pool`` again (its workers were ended mid-call: :meth:`ValidationPool._abandon`)."""
        with self._lock:
            self._held = {w: h for w, h in self._held.items() if h[2] is not pool}

    def _retire(self, pool: "ValidationPool") -> None:
        """Drop ``pool`` from the held ones; close it now unless a call still runs on it."""
        self._held = {w: h for w, h in self._held.items() if h[2] is not pool}
        if id(pool) not in self._leases:
            pool.close()

    def _close(self) -> None:
        for _, _, pool, _ in list(self._held.values()):
            self._retire(pool)
        self._wake.set()  # (the watcher, if any, finds nothing held and ends)

    def close(self) -> None:
        with self._lock:
            self._close()

    @property
    def pids(self) -> tuple[int, ...]:
        with self._lock:
            return tuple(sorted(pid for _, _, pool, _ in self._held.values() for pid in pool.pids))


_DEFAULT = _DefaultPools()


def close_default_pools() -> None:
    """End the workers of ``validate_many``'s default pool now (a later call forks new ones)."""
    _DEFAULT.close()


#: The share of a ``validate_many`` call's models this process validates, over a forked worker's
#: (:func:`_dispatch`): a worker's chunk also waits for its models' bytes and rebuilds them (about 0.05 ms
#: a model) and pickles its results (0.09 ms). Measured with equal chunks (200 chains, 2 processes, 15
#: calls, 2-core machine, load 1.0): a call took 160 ms, this process's own chunk 145 ms of it, then it
#: waited 8.5 ms for the worker and unpickled its results in 4.4: about 3 models of ~1.5 ms to move
#: here. (Whole calls, 20 interleaved rounds at weights 1.0 / 1.04 / 1.08: medians 162.6 / 162.7 /
#: 160.7 ms, within the noise.)
_CALLER_WEIGHT = 1.04
#: Chunks ``validate_many`` gives each worker when this process validates none of a call's (another thread's
#: call is validating here: :func:`_dispatch`).
_CHUNKS_PER_WORKER = 2
#: :func:`simulate_grouped`'s twin (``one_batch=False``) batches records whose lengths differ by at most this factor.
_BATCH_LENGTH_RATIO = 1.25


def _validate_chunk(mjmodels, names, *, input_kind, periods, timestep, nthread, tolerances, batch=True):
    """Validate a chunk of models in this process: (validations, warnings raised as (category, message)).

    The records are identified in one batch (:func:`identified_many`); ``batch=False`` is its twin, the loop.
    """
    with warnings.catch_warnings(record=True) as caught, one_blas_thread:
        warnings.simplefilter("always")
        # the chunk's models of one layout linearised together (analyze_many: the bits of the loop, its twin)
        analyses = (analyze_many(mjmodels, names=names) if batch
                    else [analyze_mjmodel(m, name=n) for m, n in zip(mjmodels, names)])
        dts = [float(timestep) if timestep is not None else float(m.opt.timestep) for m in mjmodels]
        designs = (design_many(mjmodels, analyses, dts, input_kind=input_kind, periods=periods) if batch
                   else [design(m, a, dt, input_kind=input_kind, periods=periods)
                         for m, a, dt in zip(mjmodels, analyses, dts)])
        runs = run_designs(mjmodels, designs, timestep=timestep, nthread=nthread, input_kind=input_kind)
        undamped = [i for i, a in enumerate(analyses) if a.damped is None]
        idents = dict(zip(undamped, identified_many(
            [runs[i][0] for i in undamped], n_dofs=[analyses[i].linearization.n_dofs for i in undamped],
            unresolved_allowed=[bool(designs[i].limits or runs[i][3]) for i in undamped], batch=batch)))
        compared: dict = {}
        if batch:  # the comparisons' perturbation moves in one batch (compare_many: the same bits)
            ok = [i for i in undamped if not isinstance(idents[i][0], Exception)]
            compared = dict(zip(ok, compare_many(
                [analyses[i].modal for i in ok], [idents[i][0] for i in ok], papers=[analyses[i].paper for i in ok],
                tolerances=tolerances, minimals=[analyses[i].minimal for i in ok])))
        out = []
        for i, (m, a, d, (r, amp, defect, limits)) in enumerate(zip(mjmodels, analyses, designs, runs)):
            if a.damped is not None:  # damped models: their own pipeline, as in validate_mjmodel
                out.append(_damped(a, r))
                continue
            ident, ws = idents[i]
            reissue_caught(ws)  # in the loop's order: this record's identification, then its comparison
            if isinstance(ident, Exception):
                raise ident
            c = compared.get(i)
            if isinstance(c, Exception):
                raise c
            out.append(validation_of(a, r, ident, tolerances=tolerances, amplitude=amp, superposition=defect,
                                     limits=d.limits + limits, coordinates=d.coordinate_scale, comparison=c))
    return out, [(w.category, str(w.message)) for w in caught]


def _validate_chunk_pickled(mjmodels, names, **job) -> bytes:
    """:func:`_validate_chunk` in a worker, its result pickled here (protocol 5, :func:`_dumps`): the
    executor then sends bytes, which the caller's ``pickle.loads`` turns back into the same objects. The C
    pickler alone takes 9 ms for 100 validations, where the executor's (``ForkingPickler``, protocol 4)
    took 20 (measured, 2-core machine)."""
    return _dumps(_validate_chunk(mjmodels, names, **job))


def _dumps(obj) -> bytes:
    """``pickle.dumps(obj, protocol=5)``, with each read-only C-contiguous array (every array of a
    validation: they are frozen) reduced by :func:`_reduce_frozen_array`; ``_LEAN_RESULTS`` False: plain
    ``pickle.dumps`` (the twin). Either comes back by ``pickle.loads`` as equal arrays of the same dtype,
    shape, strides and flags (read-only, not owning their data: a view of the pickle's bytes)."""
    if not _LEAN_RESULTS:
        return pickle.dumps(obj, protocol=5)
    f = io.BytesIO()
    p = pickle.Pickler(f, protocol=5)
    p.dispatch_table = {**copyreg.dispatch_table, np.ndarray: _reduce_frozen_array}
    p.dump(obj)
    return f.getvalue()


def _reduce_frozen_array(a: np.ndarray):
    """An array's reduction for :func:`_dumps`: a read-only C-contiguous array of numbers (bool, integer,
    float, complex) as ``np.ndarray(shape, dtype, its bytes)``; any other as numpy pickles it.

    Unpickling calls that C constructor directly, where numpy's own reduction calls a Python function
    (``numpy.core.numeric._frombuffer``, then ``reshape``) per array, and pickling needs no ``PickleBuffer``:
    a chunk of 96 validations has 1,824 arrays of 3 to a few hundred values. Pickle and unpickle
    5.0 + 3.4 -> 3.1 + 2.4 CPU ms (2-core machine). What comes back is what numpy's in-band pickle
    gives a read-only array: a read-only view of bytes, aligned, C-contiguous.
    """
    f = a.flags
    if f.writeable or not f.c_contiguous or not a.size or a.dtype.kind not in "biufc":
        return a.__reduce_ex__(5)
    return np.ndarray, (a.shape, a.dtype, a.tobytes())


def _validate_chunk_packed(packed, names, **job) -> bytes:
    """:func:`_validate_chunk_pickled` of the models :func:`physzeros.physics.transfer.pack` packed: rebuilt
    here into scratch models kept per layout (about 0.04 ms a model, against 0.1-0.2 ms to unpickle one;
    every rebuilt model's MJB bytes checked equal to those it was sent as, else it is loaded from them)."""
    models, _ = unpack(packed)
    return _validate_chunk_pickled(models, names, **job)


def _worker_init() -> None:
    """A pool worker's initializer: :func:`physzeros.cores.watch_parent`; every object it inherited from
    this process moved out of the cyclic collector's reach (``gc.freeze``) unless ``_FREEZE_INHERITED``
    is False (the twin); its youngest generation's threshold :data:`_WORKER_GEN0`. Both are the worker's
    own collector's settings: this process's are left as they are.

    A forked worker inherits this process's tracked objects (about 65,000: modules, numpy, scipy, MuJoCo)
    in its oldest generation, and a chunk's validations, kept alive through it, fill that generation
    until a full collection: in the worker one call in about 11, each walking all of them and copying the
    pages it writes their headers in (31 ms; 4 ms frozen, measured on 200 chains, 2-core machine). What the
    worker makes itself is collected as before; an inherited object it drops is freed when its count falls
    to 0 (one in a reference cycle stays until the worker ends).
    """
    if _FREEZE_INHERITED:
        gc.freeze()
    if _WORKER_GEN0 is not None:
        gc.set_threshold(_WORKER_GEN0, *gc.get_threshold()[1:])
    watch_parent()


#: A pool worker freezes what it inherited (:func:`_worker_init`); False: it does not (the twin).
_FREEZE_INHERITED = True
#: A pool worker's threshold of its youngest generation (:func:`_worker_init`); None: this process's, inherited
#: (Python's default is 700), the twin. A chunk of 96 validations allocates containers that mostly die
#: young; at 700 the collector ran 12 times in it (2.6 ms), at 5,000 once (0.95 ms; 2-core machine).
_WORKER_GEN0: int | None = 5000
#: Send a worker's chunk packed (:func:`_validate_chunk_packed`); False: each model pickled (the twin).
_PACKED = True
#: Pickle a worker's results with :func:`_reduce_frozen_array` (:func:`_dumps`); False: plain ``pickle.dumps`` (the twin).
_LEAN_RESULTS = True


def run_designs(mjmodels, designs, *, timestep=None, nthread=1, input_kind=DEFAULT_INPUT, actuator=None, sensor=None):
    """The records of designed experiments: [(response, amplitude, superposition defect or None, limits)].

    Models linear by construction are simulated in MuJoCo batches
    (:func:`simulate_grouped`, bit-identical to one ``simulate`` each); the
    others one at a time with their superposition check (:func:`_linear_record`).
    """
    out: list = [None] * len(designs)
    grouped = [i for i, d in enumerate(designs) if d.linear_by_construction]
    rs = simulate_grouped([mjmodels[i] for i in grouped], [designs[i].u for i in grouped], timestep=timestep,
                           nthread=nthread, input_kind=input_kind) if grouped else []
    for i, r in zip(grouped, rs):
        out[i] = (r, designs[i].amplitude, None, ())
    for i, d in enumerate(designs):
        if out[i] is None:
            out[i] = linear_record(mjmodels[i], d, d.rule != "given", actuator=actuator, sensor=sensor,
                                    integrator=None, timestep=timestep, input_kind=input_kind)
    return out


def simulate_grouped(mjmodels, inputs, *, timestep=None, nthread=1, input_kind="custom", actuator=None,
                     sensor=None, fields: dict[str, np.ndarray] | None = None, one_batch: bool = True) -> list[Response]:
    """``simulate(m, u)`` for each pair, in one MuJoCo batch per data layout.

    The records of different lengths go to
    :func:`~physzeros.physics.simulate.simulate_models` or
    :func:`~physzeros.physics.simulate.simulate_many` as a list: one batch
    steps each group of similar lengths in one call (a record stepped beyond
    its end only by the few steps that save a call), and every record gets
    its own samples, the same bits as ``simulate`` (tested). ``one_batch=False``
    is the twin: a new batch per group of records whose lengths differ by at
    most :data:`_BATCH_LENGTH_RATIO`, each run as long as its longest record,
    every input held at its last value after its end, and each response cut
    back to its own length.

    With ``fields`` (``{"body_mass" | "tendon_stiffness" | "jnt_stiffness":
    (len(inputs), width) array}``), ``mjmodels`` is one model and record ``i``
    is that of its copy with row ``i`` of each field written in (and
    ``mj_setConst`` rerun when masses are given): one
    :func:`~physzeros.physics.simulate.simulate_many` batch, with no model
    copied per record; bit-identical to the list of copies (tested).
    """
    if fields is not None and not set(fields) <= {"body_mass", "tendon_stiffness", "jnt_stiffness"}:
        raise InputError(f"fields {sorted(fields)} are not per-simulation fields of a batch: give body_mass, "
                         "tendon_stiffness or jnt_stiffness, or a list of models")
    # (one batch per layout groups the models, the twin the inputs: a count that differs would drop records)
    if fields is None and len(mjmodels) != len(inputs):
        raise InputError(f"{len(inputs)} inputs for {len(mjmodels)} models: give one input per model "
                         "(or one model and fields=, one row per input)")
    for k, v in (fields or {}).items():
        if np.ndim(v) != 2 or len(v) != len(inputs):
            raise InputError(f"fields[{k!r}] has shape {np.shape(v)} for {len(inputs)} inputs: "
                             "give a (len(inputs), width) array, one row per input")
    if not one_batch:
        return _simulate_grouped_padded(mjmodels, inputs, timestep=timestep, nthread=nthread, input_kind=input_kind,
                                        actuator=actuator, sensor=sensor, fields=fields)
    if not len(inputs):
        return []
    if fields is not None:
        return list(simulate_many(mjmodels, list(inputs), timestep=timestep, nthread=nthread, input_kind=input_kind,
                                  actuator=actuator, sensor=sensor, body_mass=fields.get("body_mass"),
                                  tendon_stiffness=fields.get("tendon_stiffness"),
                                  joint_stiffness=fields.get("jnt_stiffness")))
    groups: dict = {}
    if len(mjmodels) > 1:  # one MuJoCo batch runs models of one data layout only
        from physzeros.physics.mjcf import layout

        for i, m in enumerate(mjmodels):
            groups.setdefault(layout(m), []).append(i)
    else:
        groups[None] = list(range(len(mjmodels)))
    out: list[Response | None] = [None] * len(inputs)
    for group in groups.values():
        rs = simulate_models([mjmodels[i] for i in group], [inputs[i] for i in group], timestep=timestep,
                             nthread=nthread, input_kind=input_kind, actuator=actuator, sensor=sensor)
        for i, r in zip(group, rs):
            out[i] = r
    return [r for r in out if r is not None]


def _simulate_grouped_padded(mjmodels, inputs, *, timestep, nthread, input_kind, actuator, sensor,
                             fields) -> list[Response]:
    """:func:`simulate_grouped`'s twin: batches of records of similar lengths, each padded to its longest."""
    lengths = np.array([u.size for u in inputs])
    order = np.argsort(lengths, kind="stable")
    if fields is None and len(mjmodels) > 1:  # one MuJoCo batch runs models of one data layout only
        from physzeros.physics.mjcf import layout

        keys = [layout(m) for m in mjmodels]
        order = np.concatenate([order[[keys[i] == k for i in order]] for k in dict.fromkeys(keys[i] for i in order)])
    out: list[Response | None] = [None] * len(inputs)
    start = 0
    while start < order.size:
        stop = start + 1
        while (stop < order.size and lengths[order[stop]] <= _BATCH_LENGTH_RATIO * lengths[order[start]]
               and (fields is not None or len(mjmodels) == 1 or keys[order[stop]] == keys[order[start]])):
            stop += 1
        group = order[start:stop]
        n = int(lengths[group].max())
        U = np.stack([np.concatenate([inputs[i], np.full(n - inputs[i].size, inputs[i][-1])]) for i in group])
        if fields is not None:
            per = {k: v[group] for k, v in fields.items()}
            rs = simulate_many(mjmodels, U, timestep=timestep, nthread=nthread, input_kind=input_kind,
                               actuator=actuator, sensor=sensor, body_mass=per.get("body_mass"),
                               tendon_stiffness=per.get("tendon_stiffness"), joint_stiffness=per.get("jnt_stiffness"))
        else:
            rs = simulate_models([mjmodels[i] for i in group], U, timestep=timestep, nthread=nthread,
                                 input_kind=input_kind, actuator=actuator, sensor=sensor)
        for i, r in zip(group, rs):
            k = inputs[i].size
            out[i] = r if k == n else dataclasses.replace(r, t=r.t[:k], u=r.u[:k], y=r.y[:k])
        start = stop
    return [r for r in out if r is not None]


def _reissue(caught) -> None:
    for category, message in caught:
        warnings.warn(message, category, stacklevel=3)
