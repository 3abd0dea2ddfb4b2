r"""Running a sweep study: configurations in chunks, on local processes or a Dask cluster, resumable.

A :class:`~physzeros.study.Study` is cut into chunks of ``chunk_size``
configurations. Each chunk is one pure computation, :func:`evaluate_chunk`
(study, chunk index) -> Arrow table, run wherever the executor puts it; the
process that called :func:`run_study` alone writes files:

- ``OUT/_manifest.json``: the study's canonical hash, chunk size, number of
  chunks and configurations, the columns, and whether the run completed;
- ``OUT/_study.toml``: a copy of the study text;
- ``OUT/chunk-000012.parquet``: the rows of chunk 12, written to a hidden
  temporary name and renamed with ``os.replace``, so a file that exists is
  complete;
- ``OUT/_results.csv`` on request: every row, in configuration order.

The folder is a Parquet dataset: ``pandas.read_parquet("OUT/")`` (or
``pyarrow.parquet.read_table``, ``polars.read_parquet("OUT/*.parquet")``)
reads every chunk in order, one row per configuration (files starting with
``_`` or ``.`` are skipped by those readers). A run that is killed and started
again on the same folder skips the chunks that exist; every chunk is a pure
function of the study and its index, so the resumed result is bit-identical to
an uninterrupted one. A different study on the same folder is refused.

The analytic depth for a chain base is vectorised over a chunk:

.. math::

    \tilde K = M^{-1/2} K M^{-1/2}, \qquad \tilde K v_i = \lambda_i v_i
    \ (\text{batched } \texttt{numpy.linalg.eigh}), \qquad
    \phi_i = M^{-1/2} v_i, \qquad \alpha_i = (c^T\phi_i)(b^T\phi_i),

eigenvalues within ``1e-10`` of the largest set to exactly 0 (the rigid-body
mode), then the paper's view by :func:`physzeros.paper.classify_closed_form`.
Rows that are not the paper's system (a cancelled mode, equal frequencies,
alpha_R = 0) are finished one by one through :class:`~physzeros.modal.ModalModel`
and :func:`~physzeros.paper.paper_view`, exactly as a loop would.

The columns
-----------
``config`` (int64, 0-based index), one float64 column per varied parameter
(its name in the study), ``omega_1 .. omega_n`` (rad/s, ascending) and
``alpha_1 .. alpha_n`` (residues, 1/kg, not normalised), ``paper`` (bool: the
paper's system), ``sign_flipped``, ``alpha_u`` and ``alpha_v`` (normalised by
alpha_R), ``kappa``, ``eta``, ``structure`` ("CMP-CNMP", "MMP+RMP-RNMP",
"none", ...) and ``structure_code`` (int8 index into
:data:`physzeros.paper.STRUCTURES`), ``case`` ("a".."d"), ``panel``
("top"/"bottom"), ``alpha_v_break_away``, ``alpha_v_rejoin``,
``alpha_v_transition`` (NaN where none exists), ``margin_break_away``,
``margin_rejoin``, ``margin_transition`` (signed relative distances
:math:`(\alpha_v - v)/|v|`), ``margin`` and ``nearest`` (the smallest
:math:`|\cdot|` of those and its name), ``alternating_signs``,
``paper_reason`` (why not the paper's system, else null).
At depth "validate" also ``n_steps``, ``identified_modes``,
``identified_omega_1 ..``, ``identified_alpha_1 ..`` (NaN-padded),
``identified_structure``, ``identified_structure_code`` (-1 outside
STRUCTURES), ``fit_residual``, ``error_omega``, ``error_residue``,
``error_zeros``, ``structure_agrees``, ``near_boundary``, ``agree`` and
``reasons``.

References
----------
.. [1] "On the zeros of an undamped three-DoF flexible system" (the seed paper),
   THEORY.md sections 1, 3 and 4.
"""

from __future__ import annotations

import contextlib
import copy
import json
import os
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from physzeros.errors import InputError, NotPaperSystemError, PhyszerosError, StudyError
from physzeros.modal import OMEGA_RTOL, RESIDUE_RTOL, ModalModel
from physzeros.paper import STRUCTURES, classify_closed_form, paper_view, structure_code
from physzeros.study import ChainBase, MjcfBase, Study

__all__ = [
    "RIGID_RTOL",
    "STRUCTURE_NAMES",
    "MANIFEST",
    "ChunkResult",
    "SweepResult",
    "LocalExecutor",
    "DaskExecutor",
    "chain_modes",
    "paper_columns",
    "evaluate_chunk",
    "run_study",
    "read_results",
    "chunk_path",
]

#: Eigenvalues of the mass-normalised stiffness at most this fraction of the
#: largest are the rigid-body mode (omega = 0 exactly), as in
#: :meth:`physzeros.modal.ModalModel.from_matrices`.
RIGID_RTOL = 1e-10
#: The ``structure`` strings, indexed by ``structure_code``.
STRUCTURE_NAMES = tuple("+".join(s) if s else "none" for s in STRUCTURES)
#: Name of the manifest file in an output folder.
MANIFEST = "_manifest.json"
_STUDY_COPY = "_study.toml"
_CSV = "_results.csv"
_CASES = ("a", "b", "c", "d")
_PANELS = ("top", "bottom")
_NEAREST = ("break-away", "re-join", "transition")
_COMPRESSION = "snappy"


# --------------------------------------------------------------------------- the analytic core
def chain_modes(masses, k12, k23, k13, b, c) -> tuple[np.ndarray, np.ndarray]:
    r"""Frequencies and residues of many free three-mass chains at once.

    .. math::

        \tilde K = M^{-1/2} K M^{-1/2} = V \Lambda V^T, \quad
        \omega_i = \sqrt{\lambda_i}, \quad \Phi = M^{-1/2} V, \quad
        \alpha_i = (c^T\phi_i)(b^T\phi_i)

    Parameters
    ----------
    masses : (n, 3) array_like, kg, > 0
    k12, k23, k13 : (n,) array_like, N/m, >= 0
    b, c : (n, 3) array_like
        Actuator and sensor weights.

    Returns
    -------
    omegas : (n, 3) ndarray, rad/s, ascending
        Eigenvalues at most :data:`RIGID_RTOL` times the largest are set to 0.
    residues : (n, 3) ndarray, 1/kg
        In the order of ``omegas``.
    """
    m = np.asarray(masses, dtype=float)
    n = m.shape[0]
    k = [np.broadcast_to(np.asarray(x, dtype=float), (n,)) for x in (k12, k23, k13)]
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
    cd = np.asarray(c, dtype=float) * d
    bd = np.asarray(b, dtype=float) * d
    cphi = cd[:, 0, None] * V[:, 0, :] + cd[:, 1, None] * V[:, 1, :] + cd[:, 2, None] * V[:, 2, :]
    bphi = bd[:, 0, None] * V[:, 0, :] + bd[:, 1, None] * V[:, 1, :] + bd[:, 2, None] * V[:, 2, :]
    residues = cphi * bphi
    return omegas, residues


def _dictionary(codes: np.ndarray, names: tuple[str, ...]) -> pa.DictionaryArray:
    """A dictionary-encoded string column with a fixed dictionary; code -1 is null."""
    codes = np.ascontiguousarray(codes, dtype=np.int8)
    n = codes.size
    mask = codes < 0
    if mask.any():
        valid = pa.py_buffer(np.packbits(~mask, bitorder="little"))
        idx = pa.Array.from_buffers(pa.int8(), n, [valid, pa.py_buffer(np.where(mask, 0, codes).astype(np.int8))])
    else:
        idx = pa.Array.from_buffers(pa.int8(), n, [None, pa.py_buffer(codes)])
    return pa.DictionaryArray.from_arrays(idx, pa.array(names, type=pa.string()))


def paper_columns(omegas: np.ndarray, residues: np.ndarray) -> dict[str, pa.Array | np.ndarray]:
    """The paper's view and the zero structure of many modal models, vectorised.

    Parameters
    ----------
    omegas : (n, n_modes) ndarray, rad/s, ascending per row (0 for a rigid-body mode)
    residues : (n, n_modes) ndarray

    Returns
    -------
    dict of column name -> (n,) array
        The columns ``paper`` .. ``paper_reason`` of the module docstring.

    Notes
    -----
    Rows with three distinct modes, a rigid-body mode first and no residue
    below :data:`physzeros.modal.RESIDUE_RTOL` of the largest are the paper's
    system and are classified by the closed form; every other row goes
    through ``ModalModel(...)`` (roots of the minimal N(S)) and
    :func:`~physzeros.paper.paper_view`, one by one.
    """
    omegas = np.asarray(omegas, dtype=float)
    residues = np.asarray(residues, dtype=float)
    n, nm = omegas.shape
    f = np.full
    out = {
        "paper": np.zeros(n, dtype=bool),
        "sign_flipped": np.zeros(n, dtype=bool),
        "alpha_u": f(n, np.nan),
        "alpha_v": f(n, np.nan),
        "kappa": f(n, np.nan),
        "eta": f(n, np.nan),
        "structure_code": np.zeros(n, dtype=np.int8),
        "case": f(n, -1, dtype=np.int8),
        "panel": f(n, -1, dtype=np.int8),
        "alpha_v_break_away": f(n, np.nan),
        "alpha_v_rejoin": f(n, np.nan),
        "alpha_v_transition": f(n, np.nan),
        "margin_break_away": f(n, np.nan),
        "margin_rejoin": f(n, np.nan),
        "margin_transition": f(n, np.nan),
        "margin": f(n, np.nan),
        "nearest": f(n, -1, dtype=np.int8),
        "alternating_signs": np.zeros(n, dtype=bool),
    }
    if nm == 3:
        amax = np.max(np.abs(residues), axis=1)
        wmax = omegas[:, -1]
        fast = (
            (omegas[:, 0] == 0.0)
            & (omegas[:, 1] - omegas[:, 0] > OMEGA_RTOL * wmax)
            & (omegas[:, 2] - omegas[:, 1] > OMEGA_RTOL * wmax)
            & np.all(np.abs(residues) > RESIDUE_RTOL * amax[:, None], axis=1)
        )
    else:
        fast = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(fast)
    if idx.size:
        aR, au, av = residues[idx, 0], residues[idx, 1], residues[idx, 2]
        alpha_u, alpha_v = au / aR, av / aR
        w_u, w_v = omegas[idx, 1], omegas[idx, 2]
        kappa = alpha_u / alpha_v
        eta = w_u / w_v
        e2 = eta * eta
        neg = kappa < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.sqrt(np.where(neg, -kappa, 0.0))
            brk = np.where(neg, (1 - e2) / (eta + r) ** 2, np.nan)
            rej = np.where(neg & (eta != r), (1 - e2) / (eta - r) ** 2, np.nan)
            trans = np.where(kappa != -1.0, -1.0 / (1.0 + kappa), np.nan)
            margins = [(alpha_v - v) / np.abs(v) for v in (brk, rej, trans)]
        absm = np.stack([np.where(np.isnan(m), np.inf, np.abs(m)) for m in margins])
        near = np.argmin(absm, axis=0)
        mmin = np.take_along_axis(absm, near[None], axis=0)[0]
        has = np.isfinite(mmin)
        out["paper"][idx] = True
        out["sign_flipped"][idx] = aR < 0
        out["alpha_u"][idx] = alpha_u
        out["alpha_v"][idx] = alpha_v
        out["kappa"][idx] = kappa
        out["eta"][idx] = eta
        out["structure_code"][idx] = classify_closed_form(kappa, eta, alpha_v)
        out["case"][idx] = np.where(kappa > 0, 0, np.where(kappa >= -e2, 1, np.where(kappa >= -1.0, 2, 3)))
        out["panel"][idx] = np.where(alpha_v > 0, 0, 1)
        out["alpha_v_break_away"][idx] = brk
        out["alpha_v_rejoin"][idx] = rej
        out["alpha_v_transition"][idx] = trans
        out["margin_break_away"][idx] = margins[0]
        out["margin_rejoin"][idx] = margins[1]
        out["margin_transition"][idx] = margins[2]
        out["margin"][idx] = np.where(has, mmin, np.nan)
        out["nearest"][idx] = np.where(has, near, -1)
        out["alternating_signs"][idx] = (alpha_u < 0) & (alpha_v > 0)
    reasons = None
    slow = np.flatnonzero(~fast)
    if slow.size:
        reasons = np.full(n, None, dtype=object)
        for i in slow:
            _slow_row(out, reasons, i, ModalModel(omegas[i], residues[i]))
    out["structure"] = _dictionary(out["structure_code"], STRUCTURE_NAMES)
    out["case"] = _dictionary(out["case"], _CASES)
    out["panel"] = _dictionary(out["panel"], _PANELS)
    out["nearest"] = _dictionary(out["nearest"], _NEAREST)
    out["paper_reason"] = pa.nulls(n, pa.string()) if reasons is None else pa.array(reasons, type=pa.string())
    return out


def _slow_row(out: dict, reasons: np.ndarray, i: int, model: ModalModel) -> None:
    """Fill row ``i`` from one ModalModel: the structure from the roots, the paper's view if any."""
    out["structure_code"][i] = structure_code(model.structure())
    try:
        v = paper_view(model)
    except NotPaperSystemError as exc:
        reasons[i] = str(exc)
        return
    nan = float("nan")
    out["paper"][i] = True
    out["sign_flipped"][i] = v.sign_flipped
    out["alpha_u"][i] = v.alpha_u
    out["alpha_v"][i] = v.alpha_v
    out["kappa"][i] = v.kappa
    out["eta"][i] = v.eta
    out["structure_code"][i] = structure_code(v.predicted)
    out["case"][i] = _CASES.index(v.case)
    out["panel"][i] = _PANELS.index(v.panel)
    for col, val in (("break_away", v.alpha_v_break_away), ("rejoin", v.alpha_v_rejoin), ("transition", v.alpha_v_transition)):
        out[f"alpha_v_{col}"][i] = nan if val is None else val
        out[f"margin_{col}"][i] = nan if val is None else (v.alpha_v - val) / abs(val)
    out["margin"][i] = nan if v.margin is None else v.margin
    out["nearest"][i] = -1 if v.nearest is None else _NEAREST.index(v.nearest)
    out["alternating_signs"][i] = v.alternating_signs


def _chain_arrays(study: Study, params: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    """Full (n, 3) masses, b, c and (n,) springs of a chain base with the parameters applied."""
    spec = study.base.spec
    arr = {
        "masses": np.tile(np.array(spec.masses), (n, 1)),
        "b": np.tile(np.array(spec.b), (n, 1)),
        "c": np.tile(np.array(spec.c), (n, 1)),
        "k12": np.full(n, spec.k12),
        "k23": np.full(n, spec.k23),
        "k13": np.full(n, spec.k13),
    }
    for p in study.parameters:
        if p.index >= 0:
            arr[p.target][:, p.index] = params[p.name]
        else:
            arr[p.target][:] = params[p.name]
    return arr


def _mjcf_model_for(base_model, study: Study, params: dict[str, np.ndarray], i: int):
    """A copy of the MJCF base with configuration ``i``'s values (mj_setConst rerun)."""
    import mujoco

    m = copy.copy(base_model)
    for p in study.parameters:
        getattr(m, p.target)[p.index] = params[p.name][i]
    mujoco.mj_setConst(m, mujoco.MjData(m))
    return m


def _mjcf_fields(base_model, study: Study, params: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
    """Per-simulation body_mass / tendon_stiffness / jnt_stiffness arrays (only the varied fields)."""
    out = {}
    for p in study.parameters:
        if p.target not in out:
            out[p.target] = np.tile(np.array(getattr(base_model, p.target), dtype=float), (n, 1))
        out[p.target][:, p.index] = params[p.name]
    return out


# --------------------------------------------------------------------------- chunks
@dataclass(frozen=True)
class ChunkResult:
    """The rows of one chunk and what they cost.

    Attributes
    ----------
    index : int
        Chunk index.
    table : pyarrow.Table
        One row per configuration of the chunk, in order.
    seconds : float, s
        Wall time of :func:`evaluate_chunk`.
    mujoco_seconds : float, s
        Of which inside MuJoCo (linearisation or simulation).
    identify_seconds : float, s
        Of which identifying and comparing (depth "validate").
    """

    index: int
    table: pa.Table
    seconds: float
    mujoco_seconds: float = 0.0
    identify_seconds: float = 0.0


def evaluate_chunk(study: Study, index: int, *, nthread: int = 1) -> ChunkResult:
    """Compute the rows of chunk ``index`` of ``study`` (a pure function of both).

    Parameters
    ----------
    study : Study
    index : int
        ``0 <= index < study.n_chunks``.
    nthread : int
        Threads MuJoCo may use for a batch of simulations (depth "validate").

    Returns
    -------
    ChunkResult
    """
    t0 = time.perf_counter()
    start, stop = study.chunk_bounds(index)
    n = stop - start
    params = study.configurations(start, stop)
    cols: dict[str, object] = {"config": np.arange(start, stop, dtype=np.int64)}
    cols.update(params)
    t_mj = 0.0
    analyses = None
    if isinstance(study.base, ChainBase):
        arr = _chain_arrays(study, params, n)
        omegas, residues = chain_modes(arr["masses"], arr["k12"], arr["k23"], arr["k13"], arr["b"], arr["c"])
    else:
        from physzeros.analysis import analyze_mjmodel

        base_model = study.base.load()
        analyses = []
        t1 = time.perf_counter()
        for i in range(n):
            m = _mjcf_model_for(base_model, study, params, i)
            analyses.append(analyze_mjmodel(m, name=Path(study.base.path).name, actuator=study.base.actuator, sensor=study.base.sensor))
        t_mj += time.perf_counter() - t1
        omegas = np.array([a.modal.omegas for a in analyses])
        residues = np.array([a.modal.residues for a in analyses])
    for j in range(omegas.shape[1]):
        cols[f"omega_{j + 1}"] = omegas[:, j]
    for j in range(omegas.shape[1]):
        cols[f"alpha_{j + 1}"] = residues[:, j]
    cols.update(paper_columns(omegas, residues))
    t_id = 0.0
    if study.depth == "validate":
        vcols, t_sim, t_id = _validate_columns(study, params, omegas, residues, start, analyses, nthread)
        t_mj += t_sim
        cols.update(vcols)
    table = pa.table(cols)
    return ChunkResult(index=index, table=table, seconds=time.perf_counter() - t0, mujoco_seconds=t_mj, identify_seconds=t_id)


# --------------------------------------------------------------------------- depth "validate"
#: Largest omega * dt simulated, per integrator: 90 % of the stability limit of
#: an undamped mode (RK4: 2 sqrt(2); semi-implicit Euler and the implicit
#: integrators, which give its map here: 2). Beyond it the row says why.
_STABLE_OMEGA_DT = {"RK4": 0.9 * 2.0 * np.sqrt(2.0), "Euler": 1.8, "implicitfast": 1.8, "implicit": 1.8}


def _chain_template(study: Study, params: dict[str, np.ndarray]):
    """The chain base compiled with every varied spring and weight present (values set per simulation)."""
    from physzeros.chain import ChainSpec, to_spec

    spec = study.base.spec
    varied = {(p.target, p.index) for p in study.parameters}
    kw = {}
    for f in ("k12", "k23", "k13"):
        kw[f] = 1.0 if (f, -1) in varied else getattr(spec, f)
    for f in ("b", "c"):
        kw[f] = tuple(1.0 if (f, i) in varied else w for i, w in enumerate(getattr(spec, f)))
    tmpl = ChainSpec(masses=spec.masses, b=kw["b"], c=kw["c"], k12=kw["k12"], k23=kw["k23"], k13=kw["k13"],
                     timestep=spec.timestep, integrator=spec.integrator, name=spec.name)
    return to_spec(tmpl).compile()


def _set_chain(m, arr: dict[str, np.ndarray], i: int) -> None:
    """Write configuration ``i``'s exact numbers into a chain model (masses, springs, weights)."""
    import mujoco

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


def _chain_analyses(study: Study, arr: dict[str, np.ndarray], omegas, residues, n: int) -> list:
    """Analysis objects of the chain configurations, from the vectorised modes."""
    from physzeros.analysis import Analysis
    from physzeros.chain import ACTUATOR_NAME, SENSOR_NAME
    from physzeros.linearize import Linearization

    out = []
    for i in range(n):
        M = np.diag(arr["masses"][i])
        K = np.zeros((3, 3))
        for (a, b), f in (((0, 1), "k12"), ((1, 2), "k23"), ((0, 2), "k13")):
            k = arr[f][i]
            K[a, a] += k
            K[b, b] += k
            K[a, b] -= k
            K[b, a] -= k
        lin = Linearization(M=M, K=K, b=arr["b"][i], c=arr["c"][i], actuator=ACTUATOR_NAME, sensor=SENSOR_NAME,
                            linear=True, note=None, qpos0=np.zeros(3), dofs=("x1", "x2", "x3"))
        modal = ModalModel(omegas[i], residues[i])
        try:
            view, reason = paper_view(modal), None
        except NotPaperSystemError as exc:
            view, reason = None, str(exc)
        out.append(Analysis(model_name=study.name, linearization=lin, modal=modal, paper=view, paper_reason=reason))
    return out


def _validate_columns(study: Study, params, omegas, residues, start: int, analyses, nthread: int):
    """The depth-"validate" columns of one chunk; (columns, seconds in MuJoCo, seconds identifying)."""
    from physzeros.simulate import Response, default_steps, make_input, simulate_many, simulate_models
    from physzeros.validate import compare
    from physzeros.identify import identify

    n, nm = omegas.shape
    opts = study.validate
    if isinstance(study.base, ChainBase):
        arr = _chain_arrays(study, params, n)
        analyses = _chain_analyses(study, arr, omegas, residues, n)
        base_model = _chain_template(study, params)
    else:
        base_model = study.base.load()
    dt = float(base_model.opt.timestep)
    from physzeros.chain import INTEGRATORS

    integrator = next((k for k, v in INTEGRATORS.items() if v == base_model.opt.integrator), None)
    if integrator is None:
        raise StudyError(f"the base model's integrator {int(base_model.opt.integrator)} has no closed-form map: use RK4, Euler, implicitfast or implicit")
    limit = _STABLE_OMEGA_DT[integrator]
    reasons: list[list[str]] = [[] for _ in range(n)]
    inputs: dict[int, np.ndarray] = {}
    for i, a in enumerate(analyses):
        om = a.modal.minimal().omegas
        if not np.any(om > 0):
            reasons[i].append("no flexible mode is seen by this actuator/sensor pair: nothing to validate")
        elif float(np.max(a.modal.omegas)) * dt > limit:
            reasons[i].append(f"omega * dt = {float(np.max(a.modal.omegas)) * dt:.3g} is beyond {integrator}'s "
                              f"stable {limit:.3g}: not simulated (shorten the base timestep)")
        else:
            steps = default_steps(om, dt, periods=opts.periods)
            rng = np.random.default_rng(opts.seed + start + i)
            inputs[i] = make_input(opts.input_kind, steps, dt, omegas=om[om > 0], rng=rng)
    sims = sorted(inputs)
    ys: dict[int, np.ndarray] = {}
    t_sim = 0.0
    if sims:
        n_max = max(inputs[i].size for i in sims)
        U = np.zeros((len(sims), n_max))
        for r, i in enumerate(sims):
            U[r, : inputs[i].size] = inputs[i]  # y[k] depends on u[:k] only: the padding changes no kept sample
        t1 = time.perf_counter()
        if isinstance(study.base, MjcfBase):
            fields = _mjcf_fields(base_model, study, {k: v[sims] for k, v in params.items()}, len(sims))
            resp = simulate_many(base_model, U, actuator=study.base.actuator, sensor=study.base.sensor, nthread=nthread,
                                 body_mass=fields.get("body_mass"), tendon_stiffness=fields.get("tendon_stiffness"),
                                 joint_stiffness=fields.get("jnt_stiffness"))
        else:
            import mujoco

            models = []
            for i in sims:
                m = copy.copy(base_model)
                _set_chain(m, arr, i)
                mujoco.mj_setConst(m, mujoco.MjData(m))
                models.append(m)
            resp = simulate_models(models, U, nthread=nthread)
        t_sim = time.perf_counter() - t1
        for r, i in enumerate(sims):
            ys[i] = resp[r].y[: inputs[i].size]
        sel_act, sel_sen = resp[0].actuator, resp[0].sensor
    f = np.full
    cols = {
        "n_steps": np.zeros(n, dtype=np.int64),
        "identified_modes": np.zeros(n, dtype=np.int16),
        **{f"identified_omega_{j + 1}": f(n, np.nan) for j in range(nm)},
        **{f"identified_alpha_{j + 1}": f(n, np.nan) for j in range(nm)},
        "identified_structure": np.full(n, None, dtype=object),
        "identified_structure_code": f(n, -1, dtype=np.int8),
        "fit_residual": f(n, np.nan),
        "error_omega": f(n, np.nan),
        "error_residue": f(n, np.nan),
        "error_zeros": f(n, np.nan),
        "structure_agrees": np.zeros(n, dtype=bool),
        "near_boundary": np.zeros(n, dtype=bool),
        "agree": np.zeros(n, dtype=bool),
    }
    t1 = time.perf_counter()
    for i in sims:
        u_i, y_i = inputs[i], ys[i]
        cols["n_steps"][i] = u_i.size
        response = Response(t=np.arange(u_i.size) * dt, u=u_i, y=y_i, dt=dt, integrator=integrator,
                            input_kind=opts.input_kind, actuator=sel_act, sensor=sel_sen, model=study.name)
        try:
            ident = identify(u_i, y_i, dt, integrator=integrator)
            v = compare(analyses[i], response, ident)
        except PhyszerosError as exc:
            reasons[i].append(f"identification failed: {' '.join(str(exc).split())}")
            continue
        got = ident.model
        k = min(got.n_modes, nm)
        cols["identified_modes"][i] = got.n_modes
        for j in range(k):
            cols[f"identified_omega_{j + 1}"][i] = got.omegas[j]
            cols[f"identified_alpha_{j + 1}"][i] = got.residues[j]
        st = tuple(v.identified_structure)
        cols["identified_structure"][i] = "+".join(st) if st else "none"
        cols["identified_structure_code"][i] = STRUCTURES.index(st) if st in STRUCTURES else -1
        cols["fit_residual"][i] = ident.fit_residual
        cols["error_omega"][i] = v.errors.omega
        cols["error_residue"][i] = v.errors.residue
        cols["error_zeros"][i] = v.errors.zeros
        cols["structure_agrees"][i] = v.structure_agrees
        cols["near_boundary"][i] = v.near_boundary
        cols["agree"][i] = v.agree
        reasons[i].extend(v.reasons)
    t_id = time.perf_counter() - t1
    cols["identified_structure"] = pa.array(cols["identified_structure"], type=pa.string())
    cols["reasons"] = pa.array(["; ".join(r) for r in reasons], type=pa.string())
    return cols, t_sim, t_id


# --------------------------------------------------------------------------- executors
def _evaluate(study: Study, index: int, nthread: int) -> ChunkResult:
    with warnings.catch_warnings(), _one_blas_thread():
        warnings.simplefilter("ignore")
        return evaluate_chunk(study, index, nthread=nthread)


class LocalExecutor:
    """Chunks on worker processes of this machine.

    Parameters
    ----------
    workers : int
        Worker processes; 0 (default) uses every CPU; 1 runs in the calling
        process (no pool).
    """

    def __init__(self, *, workers: int = 0):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise InputError(f"workers = {workers!r} is out of range: it must be an integer >= 0 (0: all CPUs)")
        self.workers = workers or (os.cpu_count() or 1)
        self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def map_chunks(self, study: Study, indices: Iterable[int]) -> Iterator[ChunkResult]:
        """Evaluate the chunks ``indices``; yields results as they complete."""
        indices = list(indices)
        if self.workers == 1 or len(indices) <= 1:
            for i in indices:
                yield _evaluate(study, i, 1)
            return
        import concurrent.futures as cf

        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=_mp_context())
        yield from _windowed(lambda i: self._pool.submit(_evaluate, study, i, 1), indices, 2 * self.workers, cf.wait, cf.FIRST_COMPLETED)


@contextlib.contextmanager
def _one_blas_thread():
    """Run the block with the BLAS libraries on one thread (threadpoolctl), then restore them.

    Parallelism here is across chunks. On the small matrices of a chunk
    (3x3 eigenproblems, the identifier's least squares on a few thousand
    samples) BLAS threads only contend: identify() ran 20x slower with two
    OpenBLAS threads while the other core was busy than with one (measured),
    and two workers whose BLAS threads spin share the cores badly.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _mp_context():
    """fork where the platform has it (workers start in milliseconds and need no importable __main__), else spawn."""
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def _windowed(submit, indices, window, wait, first_completed) -> Iterator[ChunkResult]:
    pending = set()
    it = iter(indices)
    for i in it:
        pending.add(submit(i))
        if len(pending) >= window:
            break
    while pending:
        done, pending = wait(pending, return_when=first_completed)
        for fut in done:
            yield fut.result()
            nxt = next(it, None)
            if nxt is not None:
                pending.add(submit(nxt))


class DaskExecutor:
    """Chunks on a Dask cluster.

    Parameters
    ----------
    address : str
        A scheduler address for ``dask.distributed.Client``, or ``"local"``
        to start a ``LocalCluster`` of 2 single-threaded worker processes on
        127.0.0.1 (no dashboard), closed again by :meth:`close`.

    Notes
    -----
    The workers compute and return Arrow tables; only the caller's process
    writes files, so the workers need no access to the output folder (they do
    need physzeros installed, and an MJCF base travels inside the study).
    """

    def __init__(self, address: str):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - a declared dependency
            raise InputError(f"--dask needs dask.distributed: {exc}") from None
        self._cluster = None
        try:
            if address == "local":
                self._cluster = LocalCluster(
                    n_workers=2,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    worker_dashboard_address=None,
                    host="127.0.0.1",
                )
                self.client = Client(self._cluster)
            else:
                self.client = Client(address, timeout="20s")
        except (OSError, TimeoutError) as exc:
            if self._cluster is not None:
                self._cluster.close()
            raise InputError(f"cannot reach the Dask scheduler {address!r}: {' '.join(str(exc).split())}") from None
        self.address = address
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Close the client (and the LocalCluster this executor started)."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def map_chunks(self, study: Study, indices: Iterable[int]) -> Iterator[ChunkResult]:
        """Evaluate the chunks ``indices`` on the cluster; yields results as they complete."""
        import itertools

        from dask.distributed import as_completed

        [remote] = self.client.scatter([study], broadcast=True)
        it = iter(indices)

        def submit(i):
            return self.client.submit(_evaluate, remote, i, 1, pure=False, key=f"physzeros-chunk-{study.hash[:12]}-{i}")

        first = [submit(i) for i in itertools.islice(it, 2 * self.workers)]
        if not first:
            return
        pending = as_completed(first)
        for fut in pending:
            result = fut.result()
            fut.release()
            nxt = next(it, None)
            if nxt is not None:
                pending.add(submit(nxt))
            yield result


# --------------------------------------------------------------------------- files
def chunk_path(out: str | os.PathLike, index: int) -> Path:
    """``OUT/chunk-000012.parquet`` for chunk 12."""
    return Path(out) / f"chunk-{index:06d}.parquet"


def _write_atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _write_json(path: Path, obj: dict) -> None:
    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(obj, f, indent=2, sort_keys=True)
            f.write("\n")

    _write_atomic(path, w)


def _write_chunk(out: Path, result: ChunkResult, dictionary_columns: list[str]) -> None:
    # dictionary-encode only the string columns and the grid parameters (few distinct
    # values): trying it on every float column and falling back costs 2x the write
    t = result.table
    dict_cols = [c for c in t.column_names if c in dictionary_columns or pa.types.is_dictionary(t.schema.field(c).type)]
    _write_atomic(
        chunk_path(out, result.index),
        lambda tmp: pq.write_table(t, tmp, compression=_COMPRESSION, use_dictionary=dict_cols),
    )


def _ours(out: Path) -> list[Path]:
    """Files this module writes in ``out`` (what --overwrite removes)."""
    names = [MANIFEST, _STUDY_COPY, _CSV]
    files = [out / n for n in names if (out / n).exists()]
    files += sorted(out.glob("chunk-*.parquet")) + sorted(out.glob(".chunk-*.tmp-*")) + sorted(out.glob(f".{MANIFEST}.tmp-*"))
    return files


def _manifest(study: Study, columns: list[str] | None, complete: bool) -> dict:
    return {
        "format": "physzeros-sweep",
        "study_hash": study.hash,
        "study_name": study.name,
        "study_source": study.source,
        "depth": study.depth,
        "chunk_size": study.chunk_size,
        "n_chunks": study.n_chunks,
        "n_configs": study.n_configs,
        "parameters": [p.name for p in study.parameters],
        "columns": columns,
        "complete": complete,
        "read_with": "pandas.read_parquet(folder) reads every chunk-*.parquet in configuration order",
    }


def _prepare_out(study: Study, out: Path, *, overwrite: bool) -> set[int]:
    """Create or check the output folder; the set of chunks already done."""
    if out.exists() and not out.is_dir():
        raise StudyError(f"output {os.fspath(out)!r} exists and is not a folder: give a folder with -o")
    out.mkdir(parents=True, exist_ok=True)
    man_path = out / MANIFEST
    if overwrite:
        for p in _ours(out):
            p.unlink()
    elif man_path.exists():
        try:
            man = json.loads(man_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise StudyError(f"{os.fspath(man_path)} is unreadable: use another -o or --overwrite") from None
        if man.get("study_hash") != study.hash:
            raise StudyError(
                f"{os.fspath(out)} holds results of a different study ({man.get('study_source')!r}, hash "
                f"{str(man.get('study_hash'))[:12]}; this study's is {study.hash[:12]}): the study changed since; "
                "use another -o or --overwrite"
            )
    elif any(out.glob("chunk-*.parquet")):
        raise StudyError(
            f"{os.fspath(out)} holds chunk files but no {MANIFEST}: it is not a physzeros sweep folder; "
            "use another -o or --overwrite"
        )
    for p in list(out.glob(".chunk-*.tmp-*")):  # left by a killed run
        p.unlink()
    done = set()
    for p in out.glob("chunk-*.parquet"):
        try:
            i = int(p.stem.split("-")[1])
            start, stop = study.chunk_bounds(i)
            if pq.read_metadata(p).num_rows == stop - start:
                done.add(i)
                continue
        except (ValueError, InputError, OSError, pa.ArrowException):
            pass
        p.unlink()  # not a complete chunk of this study
    if not man_path.exists() or overwrite:
        _write_json(man_path, _manifest(study, None, False))
        if os.path.isfile(study.source):
            _write_atomic(out / _STUDY_COPY, lambda tmp: tmp.write_bytes(Path(study.source).read_bytes()))
    return done


# --------------------------------------------------------------------------- run
@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_study` did.

    Attributes
    ----------
    out : str
        The output folder (a Parquet dataset of chunk files).
    n_configs, n_chunks : int
        Of the study.
    chunks_run, chunks_skipped : int
        Computed now, and found complete from an earlier run.
    configs_run : int
        Configurations computed now.
    seconds : float, s
        Wall time of this run.
    compute_seconds, mujoco_seconds, identify_seconds : float, s
        Summed over the chunks computed now (on all workers).
    csv : str or None
        The CSV file written, if asked for.
    """

    out: str
    n_configs: int
    n_chunks: int
    chunks_run: int
    chunks_skipped: int
    configs_run: int
    seconds: float
    compute_seconds: float
    mujoco_seconds: float
    identify_seconds: float
    csv: str | None = None

    @property
    def rate(self) -> float:
        """Configurations computed per second of wall time (configs/s)."""
        return self.configs_run / self.seconds if self.seconds > 0 else float("inf")

    @property
    def mujoco_share(self) -> float:
        """Fraction of the compute time spent inside MuJoCo."""
        return self.mujoco_seconds / self.compute_seconds if self.compute_seconds > 0 else 0.0

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["rate"] = self.rate
        d["mujoco_share"] = self.mujoco_share
        return d


def run_study(
    study: Study,
    out: str | os.PathLike,
    *,
    executor: LocalExecutor | DaskExecutor | None = None,
    overwrite: bool = False,
    csv: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run ``study`` into the folder ``out``, resuming what an earlier run of it left.

    Parameters
    ----------
    study : Study
    out : path-like
        Output folder, created if missing.
    executor : LocalExecutor or DaskExecutor, optional
        Where chunks are computed; default ``LocalExecutor()`` (all CPUs),
        closed at the end (one given by the caller is left open).
    overwrite : bool
        Remove this module's files from ``out`` first (a different study's
        results are otherwise refused).
    csv : bool
        Also write ``out/_results.csv`` with every row, in order.
    progress : callable(done, total), optional
        Called with configurations done so far (skipped chunks included) and
        the total, once at the start and after every chunk.

    Returns
    -------
    SweepResult

    Raises
    ------
    StudyError
        ``out`` holds a different study, or is not a sweep folder.
    """
    if not isinstance(study, Study):
        raise InputError(f"study must be a physzeros.study.Study (load_study), got {type(study).__name__}")
    t0 = time.perf_counter()
    out = Path(out)
    done = _prepare_out(study, out, overwrite=overwrite)
    todo = [i for i in range(study.n_chunks) if i not in done]
    n_done = sum(study.chunk_bounds(i)[1] - study.chunk_bounds(i)[0] for i in done)
    if progress is not None:
        progress(n_done, study.n_configs)
    own = executor is None
    ex = LocalExecutor() if own else executor
    compute = mj = ident = 0.0
    configs = 0
    columns = None
    grid_params = [p.name for p in study.parameters if not p.is_random]
    try:
        for res in ex.map_chunks(study, todo):
            _write_chunk(out, res, grid_params + ["paper_reason", "reasons", "identified_structure"])
            compute += res.seconds
            mj += res.mujoco_seconds
            ident += res.identify_seconds
            configs += res.table.num_rows
            n_done += res.table.num_rows
            columns = columns or res.table.column_names
            if progress is not None:
                progress(n_done, study.n_configs)
    finally:
        if own:
            ex.close()
    if columns is None and study.n_chunks:
        columns = pq.read_schema(chunk_path(out, 0)).names
    _write_json(out / MANIFEST, _manifest(study, columns, True))
    csv_path = None
    if csv:
        csv_path = os.fspath(out / _CSV)
        _write_csv(out, study.n_chunks, Path(csv_path))
    return SweepResult(
        out=os.fspath(out),
        n_configs=study.n_configs,
        n_chunks=study.n_chunks,
        chunks_run=len(todo),
        chunks_skipped=len(done),
        configs_run=configs,
        seconds=time.perf_counter() - t0,
        compute_seconds=compute,
        mujoco_seconds=mj,
        identify_seconds=ident,
        csv=csv_path,
    )


def _plain(table: pa.Table) -> pa.Table:
    """Dictionary columns decoded to strings (for CSV)."""
    cols = []
    for col in table.columns:
        cols.append(col.cast(pa.string()) if pa.types.is_dictionary(col.type) else col)
    return pa.table(cols, names=table.column_names)


def _write_csv(out: Path, n_chunks: int, path: Path) -> None:
    import pyarrow.csv as pcsv

    def w(tmp):
        writer = None
        try:
            for i in range(n_chunks):
                t = _plain(pq.read_table(chunk_path(out, i)))
                if writer is None:
                    writer = pcsv.CSVWriter(os.fspath(tmp), t.schema)
                writer.write_table(t)
        finally:
            if writer is not None:
                writer.close()

    _write_atomic(path, w)


def read_results(out: str | os.PathLike, *, columns: list[str] | None = None) -> pa.Table:
    """Every row of a complete sweep folder, in configuration order.

    Parameters
    ----------
    out : path-like
        A folder :func:`run_study` wrote.
    columns : list of str, optional
        Only these columns.

    Returns
    -------
    pyarrow.Table
        ``.to_pandas()`` for a DataFrame.

    Raises
    ------
    StudyError
        Not a sweep folder, or a chunk is missing (the run did not finish).
    """
    out = Path(out)
    man_path = out / MANIFEST
    if not man_path.is_file():
        raise StudyError(f"{os.fspath(out)!r} is not a sweep folder: it has no {MANIFEST}")
    man = json.loads(man_path.read_text(encoding="utf-8"))
    missing = [i for i in range(man["n_chunks"]) if not chunk_path(out, i).is_file()]
    if missing:
        raise StudyError(
            f"{os.fspath(out)} misses {len(missing)} of {man['n_chunks']} chunks (first: {missing[0]}): "
            "the run did not finish; run the same sweep command again to resume"
        )
    tables = [pq.read_table(chunk_path(out, i), columns=columns) for i in range(man["n_chunks"])]
    return pa.concat_tables(tables) if tables else pa.table({})
