"""Validation: the analytic zeros against those identified from a MuJoCo simulation.

For one model: linearise and classify (:mod:`physzeros.analysis`), simulate a
force -> displacement experiment in MuJoCo (:mod:`physzeros.simulate`),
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

import dataclasses
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from physzeros.analysis import Analysis, analyze_mjmodel
from physzeros.errors import InputError
from physzeros.identify import Identification, identify
from physzeros.mjcf import load_model
from physzeros.modal import (
    OMEGA_RTOL,
    RESIDUE_RTOL,
    ModalModel,
    classify_roots,
    numerator_coefficients,
    structure_of_roots,
)
from physzeros.modal import _roots as _poly_roots  # the solver ModalModel.S_roots uses
from physzeros.parallel import mp_context, one_blas_thread
from physzeros.signals import NOISY_VALIDATION_PERIODS, VALIDATION_PERIODS
from physzeros.simulate import (
    DEFAULT_INPUT,
    Response,
    default_steps,
    make_input,
    simulate,
    simulate_models,
    with_noise,
)
from physzeros.testing import match_zeros

__all__ = ["Tolerances", "ValidationErrors", "Validation", "compare", "record_steps", "validate", "validate_mjmodel", "validate_many"]


@dataclass(frozen=True)
class Tolerances:
    """What "agree" means.

    Attributes
    ----------
    omega : float
        Relative error of each frequency (a rigid-body mode: against the largest).
    residue : float
        Error of each residue relative to the largest ``|residue|``.
    zeros : float
        Relative error of each zero.
    sigmas : float
        An error within this many standard errors also agrees (noisy records).

    The base values sit three orders of magnitude above what noise-free RK4
    records give (1e-9 / 1e-8, see ``scripts/bench_identify.py``) and far below
    what a changed spring does (a 1 % stiffness change moves a frequency by 0.5 %).
    """

    omega: float = 1e-6
    residue: float = 1e-5
    zeros: float = 1e-5
    sigmas: float = 6.0


@dataclass(frozen=True)
class ValidationErrors:
    """Largest errors, identified vs analytic (inf when the counts differ).

    Attributes
    ----------
    omega : float
        max relative error of the frequencies.
    residue : float
        max residue error relative to the largest analytic ``|residue|``.
    zeros : float
        max relative error of the zeros (0 when neither side has zeros).
    """

    omega: float
    residue: float
    zeros: float

    def to_dict(self) -> dict:
        return {"omega": self.omega, "residue": self.residue, "zeros": self.zeros}


@dataclass(frozen=True)
class Validation:
    """The outcome of validating one model.

    Attributes
    ----------
    analysis : Analysis
        The analytic side.
    response : Response
        The simulated record (noise included when asked for).
    identification : Identification
        What the identifier found from the record alone.
    y_fit : (n,) ndarray, m
        The identified model's response to the same input.
    errors : ValidationErrors
    thresholds : ValidationErrors
        The limits the errors were held to (base tolerance or uncertainty, whichever is larger).
    analytic_structure, identified_structure : tuple of str
    structure_agrees : bool
    closed_form_agrees : bool or None
        The paper's closed form equals the roots of N(S) (analytic side; None when not a paper system).
    near_boundary : bool
        The structure is within the uncertainty of a change.
    agree : bool
        The verdict.
    reasons : tuple of str
        Why ``agree`` is False (empty when it is True).
    """

    analysis: Analysis
    response: Response
    identification: Identification
    y_fit: np.ndarray
    errors: ValidationErrors
    thresholds: ValidationErrors
    analytic_structure: tuple[str, ...]
    identified_structure: tuple[str, ...]
    structure_agrees: bool
    closed_form_agrees: bool | None
    near_boundary: bool
    agree: bool
    reasons: tuple[str, ...] = field(default=())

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

    def summary(self) -> str:
        """One line: verdict, errors and why."""
        e = self.errors
        head = "agree" if self.agree else "DISAGREE"
        tail = "" if self.agree else ": " + "; ".join(self.reasons)
        nb = " (near boundary)" if self.near_boundary else ""
        return (
            f"{head}{nb}: omega {e.omega:.2g}, residue {e.residue:.2g}, zeros {e.zeros:.2g}; "
            f"structure {list(self.analytic_structure)} vs {list(self.identified_structure)}{tail}"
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
        }
        d["identified"] = ident.to_dict()
        d["errors"] = self.errors.to_dict()
        d["thresholds"] = self.thresholds.to_dict()
        d["structure_agrees"] = self.structure_agrees
        d["closed_form_agrees"] = self.closed_form_agrees
        d["near_boundary"] = self.near_boundary
        d["agree"] = self.agree
        d["reasons"] = list(self.reasons)
        return d


# ---------------------------------------------------------------- comparison


def _match_modes(a: ModalModel, b: ModalModel):
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(a.omegas[:, None] - b.omegas[None, :])
    return linear_sum_assignment(cost)


def _roots_of(omegas: np.ndarray, residues: np.ndarray, degree_rtol: float) -> np.ndarray:
    """``ModalModel(omegas, residues).S_roots(degree_rtol=...)``, without building models.

    The fast path for the perturbation loops below: the modes are sorted as
    ``ModalModel`` sorts them and, when they are already minimal (no equal
    frequencies, no negligible residue, all finite and >= 0: the case of an
    identified model moved by its standard errors), N(S) comes from
    :func:`~physzeros.modal.numerator_coefficients` and its roots from the same
    solver, so the result is bit-identical to its twin; any other case is
    handed to the twin itself (tested).
    """
    om = np.asarray(omegas, dtype=float).tolist()  # plain floats: n is a handful, numpy calls cost more
    al = np.asarray(residues, dtype=float).tolist()
    if not om or not all(math.isfinite(v) for v in om + al) or min(om) < 0.0:
        return ModalModel(omegas, residues).S_roots(degree_rtol=degree_rtol)
    order = sorted(range(len(om)), key=om.__getitem__)  # stable, as ModalModel's argsort
    om = [om[i] for i in order]
    al = [al[i] for i in order]
    top, amax = om[-1], max(abs(a) for a in al)
    if any(b - a <= OMEGA_RTOL * top for a, b in zip(om, om[1:])) or any(abs(a) <= RESIDUE_RTOL * amax for a in al):
        return ModalModel(omegas, residues).S_roots(degree_rtol=degree_rtol)
    return _poly_roots(numerator_coefficients(np.array(om), np.array(al), degree_rtol=degree_rtol))


def _model_roots(omegas: np.ndarray, residues: np.ndarray, degree_rtol: float) -> np.ndarray:
    """The slow, obvious twin of :func:`_roots_of`: through a ``ModalModel``."""
    return ModalModel(omegas, residues).S_roots(degree_rtol=degree_rtol)


def _zero_std(model: ModalModel, omega_std, residue_std, degree_rtol, *, roots=_roots_of) -> np.ndarray:
    """First-order standard errors of the zeros (sorted as ``model.zeros()``), by finite differences.

    Each parameter in turn is moved by one standard error; the zeros, matched
    with multiplicity, move by ``dz_i``; the standard error is
    ``sqrt(sum over parameters of dz^2)`` (inf when a move changes the degree).
    ``roots`` solves N(S) of the moved model (:func:`_model_roots` is the twin
    the tests compare with).
    """
    base = np.array([z.s for z in model.zeros(degree_rtol=degree_rtol)])
    if base.size == 0:
        return np.zeros(0)
    var = np.zeros(base.size)
    for which, stds in (("omega", omega_std), ("residue", residue_std)):
        for i, sd in enumerate(stds):
            if not np.isfinite(sd):
                return np.full(base.size, np.inf)
            if sd == 0.0:
                continue
            om, al = model.omegas.copy(), model.residues.copy()
            if which == "omega":
                om[i] += sd
            else:
                al[i] += sd
            pert = np.array([z.s for z in classify_roots(roots(om, al, degree_rtol))])
            if pert.size != base.size:
                return np.full(base.size, np.inf)  # the degree itself is uncertain
            ia, ib, _ = match_zeros(pert, base)
            dz = np.zeros(base.size)
            dz[ib] = np.abs(pert[ia] - base[ib])
            var += dz**2
    return np.sqrt(var)


def _structure_uncertain(model: ModalModel, omega_std, residue_std, degree_rtol, sigmas, *, roots=_roots_of) -> bool:
    """Whether moving any one parameter by +-sigmas standard errors changes the structure."""
    ref = model.structure(degree_rtol=degree_rtol)
    for which, stds in (("omega", omega_std), ("residue", residue_std)):
        for i, sd in enumerate(stds):
            for sign in (-1.0, 1.0):
                om, al = model.omegas.copy(), model.residues.copy()
                if which == "omega":
                    om[i] = max(0.0, om[i] + sign * sigmas * sd) if om[i] > 0 else om[i]
                else:
                    al[i] += sign * sigmas * sd
                if structure_of_roots(roots(om, al, degree_rtol)) != ref:
                    return True
    return False


def compare(
    analysis: Analysis,
    response: Response,
    identification: Identification,
    *,
    tolerances: Tolerances = Tolerances(),
) -> Validation:
    """Compare the analytic model of ``analysis`` with ``identification``.

    Parameters
    ----------
    analysis : Analysis
        The analytic side.
    response : Response
        The record the identification was made from.
    identification : Identification
        The identified side.
    tolerances : Tolerances
        What counts as agreement.

    Returns
    -------
    Validation
    """
    tol = tolerances
    true = analysis.modal.minimal()
    ident = identification
    got = ident.model
    reasons: list[str] = []

    a_struct = true.structure()
    i_struct = got.structure(degree_rtol=ident.degree_rtol)

    # modes, one to one
    w_max = float(np.max(true.omegas)) if true.n_modes else 1.0
    r_max = float(np.max(np.abs(true.residues))) if true.n_modes else 1.0
    if got.n_modes != true.n_modes:
        e_w = e_r = np.inf
        t_w, t_r = tol.omega, tol.residue
        reasons.append(f"{got.n_modes} modes identified, {true.n_modes} in the model")
    else:
        ia, ib = _match_modes(got, true)
        scale_w = np.where(true.omegas[ib] > 0, true.omegas[ib], w_max)
        err_w = np.abs(got.omegas[ia] - true.omegas[ib]) / scale_w
        err_r = np.abs(got.residues[ia] - true.residues[ib]) / r_max
        lim_w = np.maximum(tol.omega, tol.sigmas * ident.omega_std[ia] / scale_w)
        lim_r = np.maximum(tol.residue, tol.sigmas * ident.residue_std[ia] / r_max)
        e_w, e_r = float(err_w.max()), float(err_r.max())
        t_w, t_r = float(lim_w[np.argmax(err_w / lim_w)]), float(lim_r[np.argmax(err_r / lim_r)])
        if np.any(err_w > lim_w):
            reasons.append(f"omega error {e_w:.3g} > {t_w:.3g}")
        if np.any(err_r > lim_r):
            reasons.append(f"residue error {e_r:.3g} > {t_r:.3g}")

    # zeros, with multiplicity
    za = np.array([z.s for z in true.zeros()])
    zi = np.array([z.s for z in got.zeros(degree_rtol=ident.degree_rtol)])
    if za.size != zi.size:
        e_z, t_z = np.inf, tol.zeros
        reasons.append(f"{zi.size} zeros identified, {za.size} in the model")
    elif za.size == 0:
        e_z, t_z = 0.0, tol.zeros
    else:
        zstd = _zero_std(got, ident.omega_std, ident.residue_std, ident.degree_rtol)
        ii, ia_, _ = match_zeros(zi, za)
        err_z = np.abs(zi[ii] - za[ia_]) / np.abs(za[ia_])
        lim_z = np.maximum(tol.zeros, tol.sigmas * zstd[ii] / np.abs(za[ia_]))
        e_z = float(err_z.max())
        t_z = float(lim_z[np.argmax(err_z / lim_z)])
        if np.any(err_z > lim_z):
            reasons.append(f"zero error {e_z:.3g} > {t_z:.3g}")

    near = bool(
        (analysis.paper is not None and analysis.paper.margin is not None and analysis.paper.margin <= 1e-6)
        or _structure_uncertain(got, ident.omega_std, ident.residue_std, ident.degree_rtol, tol.sigmas)
    )
    structure_agrees = a_struct == i_struct
    if not structure_agrees and not near:
        reasons.append(f"structure {list(i_struct)} identified, {list(a_struct)} in the model")
    closed = None
    if analysis.paper is not None:
        closed = tuple(analysis.paper.predicted) == a_struct
        if not closed:
            reasons.append(f"closed form predicts {list(analysis.paper.predicted)}, roots give {list(a_struct)}")

    y_fit = ident.response(response.u)
    return Validation(
        analysis=analysis,
        response=response,
        identification=ident,
        y_fit=y_fit,
        errors=ValidationErrors(e_w, e_r, e_z),
        thresholds=ValidationErrors(t_w, t_r, t_z),
        analytic_structure=a_struct,
        identified_structure=i_struct,
        structure_agrees=structure_agrees,
        closed_form_agrees=closed,
        near_boundary=near,
        agree=not reasons,
        reasons=tuple(reasons),
    )


# ---------------------------------------------------------------- the experiment


def record_steps(omegas: np.ndarray, dt: float, *, periods: float, noisy: bool) -> int:
    """Record length (steps of ``dt``) of a validation experiment.

    ``periods`` periods of the slowest flexible mode; with noise, also
    ``periods`` periods of the beat between the two closest modes (frequency
    spacing ``d omega`` needs ``T >~ 2 pi / d omega`` to be resolved against
    noise; noise-free records are exact and need no resolution).
    """
    n = default_steps(omegas, dt, periods=periods)
    if noisy:
        gaps = np.diff(np.sort(omegas))
        gaps = gaps[gaps > 0]
        if gaps.size:
            n = max(n, int(np.ceil(periods * 2.0 * np.pi / float(gaps.min()) / dt)))
    return n


def _experiment(analysis: Analysis, dt: float, *, input_kind: str, periods: float, seed: int, noisy: bool,
                steps: int | None = None, amplitude: float = 1.0) -> np.ndarray:
    omegas = analysis.modal.minimal().omegas
    if omegas.size == 0 or not np.any(omegas > 0):
        raise InputError(
            f"model {analysis.model_name!r} has no flexible mode its actuator/sensor pair sees: nothing to validate"
        )
    n = record_steps(omegas, dt, periods=periods, noisy=noisy) if steps is None else int(steps)
    if n < 2:
        raise InputError(f"steps = {n} is too few: a record needs at least 2 steps")
    return make_input(input_kind, n, dt, omegas=omegas[omegas > 0], amplitude=amplitude, rng=np.random.default_rng(seed))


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
    amplitude: float = 1.0,
    analytic: Analysis | None = None,
    tolerances: Tolerances = Tolerances(),
) -> Validation:
    """:func:`validate` for a compiled ``mujoco.MjModel``.

    ``analytic`` replaces the model's own analysis (to check a model against
    what it was meant to be: a regression test, or a test that edits the MJCF
    behind the analytic side's back).
    """
    analysis = analytic if analytic is not None else analyze_mjmodel(mjmodel, name=name, actuator=actuator, sensor=sensor)
    dt = float(timestep) if timestep is not None else float(mjmodel.opt.timestep)
    noisy = noise_snr_db is not None
    if periods is None:
        periods = NOISY_VALIDATION_PERIODS if noisy else VALIDATION_PERIODS
    u = _experiment(analysis, dt, input_kind=input_kind, periods=periods, seed=seed, noisy=noisy,
                    steps=steps, amplitude=amplitude)
    resp = simulate(mjmodel, u, actuator=actuator, sensor=sensor, integrator=integrator, timestep=timestep, input_kind=input_kind)
    if noise_snr_db is not None:
        resp = with_noise(resp, snr_db=noise_snr_db, rng=np.random.default_rng(seed + 1))
    ident = identify(resp.u, resp.y, resp.dt, integrator=resp.integrator)
    return compare(analysis, resp, ident, tolerances=tolerances)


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
    amplitude: float = 1.0,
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
    amplitude : float
        Force amplitude, N (within a force-limited actuator's forcerange).
    tolerances : Tolerances

    Returns
    -------
    Validation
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
) -> list[Validation]:
    """Validate many models of equal sizes at once.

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
        Compiled from one structure (same sizes), each with one actuator and
        one sensor; never modified. Their timesteps may differ.
    names : sequence of str
        One per model.
    input_kind, periods
        As in :func:`validate`.
    timestep : float, optional
        Simulate every model at this step (s) instead of its own.
    nthread : int
        With ``workers=1``: threads MuJoCo steps each batch on (0: every CPU).
    workers : int
        Processes to validate on. 1 (default): this process. ``n > 1``: the
        models are split into contiguous chunks, each linearised, simulated
        (MuJoCo on one thread), identified and compared in one of ``n`` worker
        processes (forked where the platform allows, else spawned), and
        warnings are re-raised here; 0: one per CPU. BLAS runs on one thread
        throughout (its matrices are small: threads only contend).
    tolerances : Tolerances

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
    if not mjmodels:
        return []
    workers = min(int(workers) or (os.cpu_count() or 1), len(mjmodels))
    job = dict(input_kind=input_kind, periods=periods, timestep=timestep, tolerances=tolerances)
    if workers == 1:
        out, caught = _validate_chunk(mjmodels, names, nthread=nthread, **job)
        _reissue(caught)
        return out
    import concurrent.futures as cf

    # two chunks per worker: a slow chunk (another process on the core) holds back less
    bounds = np.linspace(0, len(mjmodels), min(2 * workers, len(mjmodels)) + 1).round().astype(int)
    chunks = [slice(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:])]
    with cf.ProcessPoolExecutor(workers, mp_context=mp_context()) as pool:
        futures = [pool.submit(_validate_chunk, mjmodels[c], names[c], nthread=1, **job) for c in chunks]
        parts = [f.result() for f in futures]
    out = []
    for part, caught in parts:
        out.extend(part)
        _reissue(caught)
    return out


#: Records whose lengths differ by at most this factor are simulated in one batch.
_BATCH_LENGTH_RATIO = 1.25


def _validate_chunk(mjmodels, names, *, input_kind, periods, timestep, nthread, tolerances):
    """Validate a chunk of models in this process: (validations, warnings raised as (category, message))."""
    with warnings.catch_warnings(record=True) as caught, one_blas_thread:
        warnings.simplefilter("always")
        analyses = [analyze_mjmodel(m, name=n) for m, n in zip(mjmodels, names)]
        dts = [float(timestep) if timestep is not None else float(m.opt.timestep) for m in mjmodels]
        inputs = [
            _experiment(a, dt, input_kind=input_kind, periods=periods, seed=0, noisy=False)
            for a, dt in zip(analyses, dts)
        ]
        responses = _simulate_grouped(mjmodels, inputs, timestep=timestep, nthread=nthread, input_kind=input_kind)
        out = []
        for a, r in zip(analyses, responses):
            ident = identify(r.u, r.y, r.dt, integrator=r.integrator)
            out.append(compare(a, r, ident, tolerances=tolerances))
    return out, [(w.category, str(w.message)) for w in caught]


def _simulate_grouped(mjmodels, inputs, *, timestep, nthread, input_kind) -> list[Response]:
    """``simulate(m, u)`` for each pair, in MuJoCo batches of records of similar lengths.

    A batch runs as long as its longest record, each input held at its last
    value after its end, and each response is cut back to its own input's
    length: the samples kept are those of ``simulate`` (tested).
    """
    lengths = np.array([u.size for u in inputs])
    order = np.argsort(lengths, kind="stable")
    out: list[Response | None] = [None] * len(inputs)
    start = 0
    while start < order.size:
        stop = start + 1
        while stop < order.size and lengths[order[stop]] <= _BATCH_LENGTH_RATIO * lengths[order[start]]:
            stop += 1
        group = order[start:stop]
        n = int(lengths[group].max())
        U = np.stack([np.concatenate([inputs[i], np.full(n - inputs[i].size, inputs[i][-1])]) for i in group])
        rs = simulate_models([mjmodels[i] for i in group], U, timestep=timestep, nthread=nthread, input_kind=input_kind)
        for i, r in zip(group, rs):
            k = inputs[i].size
            out[i] = r if k == n else dataclasses.replace(r, t=r.t[:k], u=r.u[:k], y=r.y[:k])
        start = stop
    return out


def _reissue(caught) -> None:
    for category, message in caught:
        warnings.warn(message, category, stacklevel=3)
