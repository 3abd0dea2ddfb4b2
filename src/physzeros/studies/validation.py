r"""The depth-"validate" columns of one chunk: simulate every configuration, identify it, compare.

For each configuration of a chunk (:func:`physzeros.studies.analytic.evaluate_chunk`
calls :func:`validate_columns` at depth "validate"), the actuator is driven by
the study's input (:func:`physzeros.physics.simulate.make_input`, seeded by the
configuration's index, 1 N: the chains physzeros generates are linear at any
amplitude). The batch pipeline is ``validate_many``'s
(:mod:`physzeros.validate.experiment`): one record-length and stability policy
(:func:`~physzeros.validate.experiment.record_plan`: a configuration that no
flexible mode reaches, or whose :math:`\omega_{max}\,dt` is beyond 90 % of the
integrator's limit, is not simulated and its ``reasons`` say why), one grouped
MuJoCo simulation (:func:`~physzeros.validate.experiment.simulate_grouped`: the
configurations' masses and stiffnesses as per-simulation fields of one model,
or, when a chain's weights vary, each configuration its own model copy with its
numbers), one identify + compare step
(:func:`~physzeros.validate.experiment.identify_and_compare_many`: the chunk's
records identified in one batch, :func:`physzeros.identify.batch.identify_many`,
bit-identical to :func:`~physzeros.validate.experiment.identify_and_compare` one by one).

The columns: ``n_steps``, ``identified_modes``, ``identified_omega_1 ..``,
``identified_alpha_1 ..`` (NaN-padded), ``identified_structure``,
``identified_structure_code`` (-1 outside STRUCTURES), ``fit_residual``,
``error_omega``, ``error_residue``, ``error_zeros``, ``structure_agrees``,
``near_boundary``, ``agree``, ``verdict`` and ``reasons``. ``verdict`` is
:func:`~physzeros.validate.experiment.decide`'s, as ``physzeros validate``
gives it: ``agree``; ``disagree`` only where the analytic model's own response
misses the record beyond its floor; else ``unresolved`` (a configuration not
simulated, an identification that failed, a record that cannot decide), with
the reasons.

References
----------
.. [1] Rath, Cui and Awtar, "On the zeros of an undamped three-DoF flexible
   system", ASME Letters in Dynamic Systems and Control, 2021; docs/theory.md.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
import pyarrow as pa

from physzeros.algebra.chain import ChainSpec
from physzeros.algebra.modal import ModalModel
from physzeros.algebra.paper import STRUCTURES, PaperView, paper_view, paper_views, structure_name
from physzeros.errors import NotPaperSystemError, PhyszerosError, StudyError
from physzeros.physics.build import integrator_name, to_spec
from physzeros.physics.simulate import make_input
from physzeros.studies.configurations import chain_arrays, mjcf_fields
from physzeros.studies.schema import ChainBase, MjcfBase, Study
from physzeros.validate.experiment import decide, identify_and_compare_many, record_plan, simulate_grouped

__all__ = ["validate_columns"]

def _chain_template(study: Study, params: dict[str, np.ndarray]):
    """The chain base compiled with every varied spring and weight present (values set per simulation)."""
    assert isinstance(study.base, ChainBase), "called for chain bases only"
    spec = study.base.spec
    varied = {(p.target, p.index) for p in study.parameters}
    kw: dict[str, Any] = {}
    for f in ("k12", "k23", "k13"):
        kw[f] = 1.0 if (f, -1) in varied else getattr(spec, f)
    for f in ("b", "c"):
        kw[f] = tuple(1.0 if (f, i) in varied else w for i, w in enumerate(getattr(spec, f)))
    tmpl = ChainSpec(masses=spec.masses, b=kw["b"], c=kw["c"], k12=kw["k12"], k23=kw["k23"], k13=kw["k13"],
                     timestep=spec.timestep, integrator=spec.integrator, name=spec.name)
    return to_spec(tmpl).compile()


def _set_chain(m, arr: dict[str, np.ndarray], i: int) -> None:
    """Write configuration ``i``'s exact numbers into a chain model (masses, springs, weights)."""
    for j in range(3):
        m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"mass{j + 1}")] = arr["masses"][i, j]
    for name, f in (("spring12", "k12"), ("spring23", "k23"), ("spring13", "k13")):
        t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
        if t >= 0:
            m.tendon_stiffness[t] = arr[f][i]
    for name, f in (("drive_path", "b"), ("pickup_path", "c")):
        t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
        for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
            m.wrap_prm[w] = arr[f][i, int(m.wrap_objid[w])]


def _chain_truths(omegas: np.ndarray, residues: np.ndarray, n: int, *,
                  batch: bool = True) -> list[tuple[ModalModel, PaperView | None]]:
    """The analytic modal model and paper view of each chain configuration, from the vectorised modes.

    The views come from :func:`~physzeros.algebra.paper.paper_views` (the chunk's at once);
    ``batch=False`` is its twin, :func:`~physzeros.algebra.paper.paper_view` one by one (same bits, tested).
    """
    modals = [ModalModel(omegas[i], residues[i]) for i in range(n)]
    if batch:
        views = paper_views(modals)
        for v in views:
            if isinstance(v, Exception) and not isinstance(v, NotPaperSystemError):
                raise v  # what paper_view raises beyond "not the paper's system"
        return [(m, v if isinstance(v, PaperView) else None) for m, v in zip(modals, views)]
    out: list[tuple[ModalModel, PaperView | None]] = []
    for modal in modals:
        try:
            view: PaperView | None = paper_view(modal)
        except NotPaperSystemError:
            view = None
        out.append((modal, view))
    return out


#: Model fields a MuJoCo batch of one model takes per simulation (``simulate_many``).
_BATCH_FIELDS = ("body_mass", "tendon_stiffness", "jnt_stiffness")


def _with_fields(base, fields: dict[str, np.ndarray], r: int):
    """A copy of the MJCF base with row ``r`` of the varied fields (masses, stiffnesses) written in."""
    m = copy.copy(base)
    for name, values in fields.items():
        getattr(m, name)[:] = values[r]
    if "body_mass" in fields:
        mujoco.mj_setConst(m, mujoco.MjData(m))  # the constants the masses determine
    return m


def _chain_fields(study: Study, m, arr: dict[str, np.ndarray], rows) -> dict[str, np.ndarray] | None:
    """What :func:`_set_chain` writes, as per-record ``body_mass`` and ``tendon_stiffness`` rows; None when
    a weight (b, c: the tendons' wrap coefficients) is varied, which no batch field holds."""
    if any(p.target in ("b", "c") for p in study.parameters):
        return None
    rows = np.asarray(rows, dtype=int)
    mass = np.tile(np.array(m.body_mass, dtype=float), (rows.size, 1))
    for j in range(3):
        mass[:, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"mass{j + 1}")] = arr["masses"][rows, j]
    stiff = np.tile(np.array(m.tendon_stiffness, dtype=float), (rows.size, 1))
    for name, f in (("spring12", "k12"), ("spring23", "k23"), ("spring13", "k13")):
        t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
        if t >= 0:
            stiff[:, t] = arr[f][rows]
    return {"body_mass": mass, "tendon_stiffness": stiff}


def _identify_compare_batch(truths, responses, sims, n_dofs: int, *, batch: bool = True) -> dict:
    """``{i: (identification, comparison) or the PhyszerosError raised}`` for the simulated configurations
    ``sims``: their records identified in one batch and their comparisons' moves solved in one
    (``identify_and_compare_many``); ``batch=False``: one by one, the twin."""
    got = identify_and_compare_many([truths[i][0] for i in sims], [responses[i] for i in sims],
                                    papers=[truths[i][1] for i in sims], n_dofs=n_dofs, batch=batch)
    return dict(zip(sims, got))



def comparison_columns(n: int) -> dict[str, np.ndarray]:
    """The columns every validated row has, whatever its model: the fit, the errors and the agreement, unset."""
    return {
        "fit_residual": np.full(n, np.nan),
        "error_omega": np.full(n, np.nan),
        "error_residue": np.full(n, np.nan),
        "error_zeros": np.full(n, np.nan),
        "structure_agrees": np.zeros(n, dtype=bool),
        "near_boundary": np.zeros(n, dtype=bool),
        "agree": np.zeros(n, dtype=bool),
    }


#: The values of the ``verdict`` column (dictionary-encoded in this order), undamped and damped rows alike.
VERDICTS = ("agree", "disagree", "unresolved")


def verdict_column(codes: np.ndarray) -> pa.DictionaryArray:
    """The ``verdict`` column of codes into :data:`VERDICTS`."""
    return pa.DictionaryArray.from_arrays(pa.array(codes, type=pa.int8()), pa.array(list(VERDICTS)))

def validate_columns(study: Study, params, omegas, residues, start: int, truths, nthread: int, *,
                     one_model: bool = True, batch: bool = True, undecided: Sequence[str | None] | None = None):
    """The depth-"validate" columns of one chunk; (columns, seconds in MuJoCo, seconds identifying).

    ``undecided`` (one entry per row, a reason or None): rows whose analysis
    double precision leaves open (a null ``structure``) are not simulated, so
    never compared against an answer the analysis does not have; their
    ``agree`` is False and ``reasons`` says "not simulated: " and why, the
    unresolved outcome of the other rows that cannot be simulated.

    With ``one_model`` the configurations' numbers go into one MuJoCo batch of
    the base model as per-simulation fields (masses, stiffnesses), where they
    can (no chain weight varied); ``one_model=False`` is its slow twin, a model
    copy per configuration with its own ``mj_setConst`` (same bits, tested).
    With ``batch`` the chunk's records are identified in one batch
    (:func:`~physzeros.identify.batch.identify_many`), the comparisons'
    perturbation moves solved in one (:func:`~physzeros.validate.comparison.compare_many`)
    and the chains' paper views computed together (:func:`~physzeros.algebra.paper.paper_views`);
    ``batch=False`` is its twin, one by one (same bits, tested).
    """
    n, nm = omegas.shape
    opts = study.validate
    if isinstance(study.base, ChainBase):
        arr = chain_arrays(study, params, n)
        truths = _chain_truths(omegas, residues, n, batch=batch)
        base_model = _chain_template(study, params)
    else:
        base_model = study.base.load()
    dt = float(base_model.opt.timestep)
    integrator = integrator_name(base_model)
    if integrator is None:
        raise StudyError(f"the base model's integrator {int(base_model.opt.integrator)} has no closed-form map: use RK4, Euler, implicitfast or implicit")
    reasons: list[list[str]] = [[] for _ in range(n)]
    inputs: dict[int, np.ndarray] = {}
    for i, (modal, _) in enumerate(truths):
        if undecided is not None and undecided[i] is not None:
            reasons[i].append(f"not simulated: the analysis is undecided: {undecided[i]}")
            continue
        steps, refusal = record_plan(modal, dt, integrator, periods=opts.periods, max_steps=None)
        if refusal is not None or steps is None:
            reasons[i].append(refusal or "no record length")
            continue
        om = modal.minimal().omegas
        rng = np.random.default_rng(opts.seed + start + i)
        inputs[i] = make_input(opts.input_kind, steps, dt, omegas=om[om > 0], rng=rng)
    sims = sorted(inputs)
    responses = {}
    t_sim = 0.0
    if sims:
        batch_fields: dict[str, np.ndarray] | None = None
        if isinstance(study.base, MjcfBase):
            fields = mjcf_fields(base_model, study, {k: v[sims] for k, v in params.items()}, len(sims))
            names: dict[str, Any] = dict(actuator=study.base.actuator, sensor=study.base.sensor)
            if one_model and set(fields) <= set(_BATCH_FIELDS):
                batch_fields = fields
            else:
                models = [_with_fields(base_model, fields, r) for r in range(len(sims))]
        else:
            names = {}
            batch_fields = _chain_fields(study, base_model, arr, sims) if one_model else None
            if batch_fields is None:
                models = []
                for i in sims:
                    m = copy.copy(base_model)
                    _set_chain(m, arr, i)
                    mujoco.mj_setConst(m, mujoco.MjData(m))
                    models.append(m)
        t1 = time.perf_counter()
        if batch_fields is not None:
            rs = simulate_grouped(base_model, [inputs[i] for i in sims], nthread=nthread, input_kind=opts.input_kind,
                                  fields=batch_fields, **names)
        else:
            rs = simulate_grouped(models, [inputs[i] for i in sims], nthread=nthread, input_kind=opts.input_kind,
                                  **names)
        t_sim = time.perf_counter() - t1
        responses = dict(zip(sims, rs))
    f = np.full
    cols = {
        "n_steps": np.zeros(n, dtype=np.int64),
        "identified_modes": np.zeros(n, dtype=np.int16),
        **{f"identified_omega_{j + 1}": f(n, np.nan) for j in range(nm)},
        **{f"identified_alpha_{j + 1}": f(n, np.nan) for j in range(nm)},
        "identified_structure": np.full(n, None, dtype=object),
        "identified_structure_code": f(n, -1, dtype=np.int8),
        **comparison_columns(n),
    }
    verdict = np.full(n, VERDICTS.index("unresolved"), dtype=np.int8)  # not simulated, or not identified
    t1 = time.perf_counter()
    outcomes = _identify_compare_batch(truths, responses, sims, base_model.nv, batch=batch)
    for i in sims:
        cols["n_steps"][i] = responses[i].n_steps
        outcome = outcomes[i]
        if isinstance(outcome, PhyszerosError):
            reasons[i].append(f"identification failed: {' '.join(str(outcome).split())}")
            continue
        ident, v = outcome
        got = ident.model
        k = min(got.n_modes, nm)
        cols["identified_modes"][i] = got.n_modes
        for j in range(k):
            cols[f"identified_omega_{j + 1}"][i] = got.omegas[j]
            cols[f"identified_alpha_{j + 1}"][i] = got.residues[j]
        st = tuple(v.identified_structure)
        cols["identified_structure"][i] = structure_name(st)
        cols["identified_structure_code"][i] = STRUCTURES.index(st) if st in STRUCTURES else -1
        cols["fit_residual"][i] = ident.fit_residual
        cols["error_omega"][i] = v.errors.omega
        cols["error_residue"][i] = v.errors.residue
        cols["error_zeros"][i] = v.errors.zeros
        cols["structure_agrees"][i] = v.structure_agrees
        cols["near_boundary"][i] = v.near_boundary
        cols["agree"][i] = v.agree
        # the verdict as `physzeros validate` decides it: a comparison that does not agree is a
        # disagreement only where the record contradicts the analysis (an agreeing one costs nothing here)
        name, why, _ = decide(truths[i][0], v, responses[i], ident)
        verdict[i] = VERDICTS.index(name)
        reasons[i].extend(why if name != "agree" else v.reasons + v.undecided)
    t_id = time.perf_counter() - t1
    cols["identified_structure"] = pa.array(cols["identified_structure"], type=pa.string())
    cols["verdict"] = verdict_column(verdict)
    cols["reasons"] = pa.array(["; ".join(r) for r in reasons], type=pa.string())
    return cols, t_sim, t_id
