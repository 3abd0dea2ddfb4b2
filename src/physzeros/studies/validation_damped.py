r"""The depth-"validate" columns of a damped study's chunk: simulate, identify damped, compare.

Each configuration of a damped study (a chain base with ``rayleigh_a``,
``rayleigh_b`` or ``zeta``, or an MJCF base varying ``NAME.damping`` or
carrying damping) is validated exactly as ``physzeros validate`` validates one
damped model (:func:`physzeros.validate.experiment.design`, then
:func:`~physzeros.validate.experiment.run_designs`: RK4 or the model's own
map, then :func:`physzeros.validate.damped.validate_damped`: the damped
identifier alone, poles, residues, zeros and their half planes compared with
the damped analysis). The analytic side of a chain configuration is its MuJoCo
model with the Rayleigh damping written in (joint damping :math:`a m_i`,
spring-tendon damping :math:`b k`), analysed through MuJoCo
(:func:`physzeros.physics.analysis.analyze_mjmodel`); its zeros are the
Rosenbrock pencil's, the twin of the closed form of the analytic depth's
columns. A configuration whose damping is zero (``zeta = 0``, a damper set to
0) is validated as undamped, with the same columns. The input's seed is the
study's ``seed`` plus the configuration's index, as at the undamped depth.

The columns (besides the analytic depth's, damped ones included)
---------------------------------------------------------------
``n_steps``; ``identified_poles`` (int16, nonzero poles identified, each
conjugate counted) and ``identified_pole_re_j`` / ``identified_pole_im_j``
(rad/s, j = 1 .. 2 nv, sorted by magnitude then imaginary part, NaN-padded);
``identified_zeros`` (int16) and ``identified_zero_re_j`` /
``identified_zero_im_j`` (rad/s, j = 1 .. 2 nv, NaN-padded);
``identified_structure`` (the identified zero types joined by "+", sorted,
``UNDECIDED`` for a half plane the uncertainty leaves open);
``identified_nmp_count`` (int16, identified CNMP/RNMP zeros); ``fit_residual``;
``error_omega`` (largest relative pole error), ``error_residue``,
``error_zeros``; ``structure_agrees``, ``near_boundary``, ``agree``;
``verdict`` ("agree", "disagree", "unresolved": as ``physzeros validate``) and
``reasons`` (why not agree: a failed check, an undecided half plane, or why the
configuration was not simulated or identified, which is ``unresolved``).

References
----------
.. [1] S. Rath, S. Awtar, "On the zeros of three-DoF damped flexible
   systems", J. Sound and Vibration (2023).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pyarrow as pa

from physzeros.algebra.chain import ChainSpec
from physzeros.cores import one_blas_thread
from physzeros.errors import PhyszerosError
from physzeros.physics.analysis import Analysis, analyze_mjmodel
from physzeros.physics.build import to_spec
from physzeros.studies.configurations import chain_arrays, mjcf_model_for
from physzeros.studies.schema import ChainBase, Study
from physzeros.studies.validation import VERDICTS, comparison_columns, verdict_column
from physzeros.validate.damped import validate_damped
from physzeros.validate.experiment import design, identify_and_compare, run_designs, validation_of

__all__ = ["VERDICTS", "damped_validate_columns", "chain_model"]

_NMP = ("CNMP", "RNMP")


def chain_model(arr: dict[str, np.ndarray], i: int, study: Study) -> mujoco.MjModel:
    """Configuration ``i`` of a chain study as a compiled MuJoCo model, its Rayleigh damping written in.

    ``zeta`` (where given) sets a = 0, b = 2 zeta / omega_1 of the undamped chain
    (:func:`physzeros.studies.analytic.rayleigh_of_zeta`); MuJoCo's joint damping is
    a m_i on mass i's dof and each spring tendon's damping b k.
    """
    from physzeros.studies.analytic import rayleigh_of_zeta

    assert isinstance(study.base, ChainBase), "called for chain bases only"
    spec = study.base.spec
    m3 = tuple(float(x) for x in arr["masses"][i])
    cs = ChainSpec(masses=m3, b=tuple(float(x) for x in arr["b"][i]), c=tuple(float(x) for x in arr["c"][i]),
                   k12=float(arr["k12"][i]), k23=float(arr["k23"][i]), k13=float(arr["k13"][i]),
                   timestep=spec.timestep, integrator=spec.integrator, name=spec.name)
    m = to_spec(cs).compile()
    a, b = float(arr["rayleigh_a"][i]), float(arr["rayleigh_b"][i])
    zeta = float(arr["zeta"][i])
    if not np.isnan(zeta):
        from physzeros.algebra.chain import chain_matrices
        from physzeros.algebra.modal import ModalModel

        M, K, bb, cc = chain_matrices(cs)
        om = ModalModel.from_matrices(M, K, bb, cc).omegas
        za, zb = rayleigh_of_zeta(np.asarray(om, dtype=float)[None, :], np.array([zeta]))
        a, b = float(za[0]), float(zb[0])
    for j in range(m.nbody - 1):
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"mass{j + 1}")
        if body >= 0:
            for d in range(m.body_dofadr[body], m.body_dofadr[body] + m.body_dofnum[body]):
                m.dof_damping[d] = a * m.body_mass[body]
    for name in ("spring12", "spring23", "spring13"):
        t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
        if t >= 0:
            m.tendon_damping[t] = b * m.tendon_stiffness[t]
    return m


def _models(study: Study, params, n: int) -> list[mujoco.MjModel]:
    if isinstance(study.base, ChainBase):
        arr = chain_arrays(study, params, n)
        return [chain_model(arr, i, study) for i in range(n)]
    base = study.base.load()
    return [mjcf_model_for(base, study, params, i) for i in range(n)]


def _types_name(types) -> str:
    return "+".join(sorted(types)) if types else "none"


def damped_validate_columns(study: Study, params, start: int, n: int, nthread: int, analyses=None, *,
                            undecided: Sequence[str | None] | None = None):
    """The depth-"validate" columns of a damped chunk; (columns, seconds in MuJoCo, seconds identifying).

    Configurations ``start .. start + n - 1``; ``analyses`` are the chunk's MJCF analyses when the analytic depth made them
    (reused; chain configurations are analysed here, their damping written in). A row whose analysis is
    undecided (its entry in ``undecided``, or :attr:`~physzeros.physics.analysis.Analysis.undecided`) is not
    simulated: its verdict is ``unresolved`` with the reason, never ``disagree``.
    """
    opts = study.validate
    models = _models(study, params, n)
    name = Path(study.base.path).name if not isinstance(study.base, ChainBase) else (study.base.spec.name or "chain")
    kw: dict[str, Any] = {} if isinstance(study.base, ChainBase) else dict(actuator=study.base.actuator, sensor=study.base.sensor)
    width = 2 * int(models[0].nv) if models else 0
    f = np.full
    cols: dict[str, object] = {
        "n_steps": np.zeros(n, dtype=np.int64),
        "identified_poles": np.zeros(n, dtype=np.int16),
        **{f"identified_pole_{p}_{j + 1}": f(n, np.nan) for j in range(width) for p in ("re", "im")},
        "identified_zeros": np.zeros(n, dtype=np.int16),
        **{f"identified_zero_{p}_{j + 1}": f(n, np.nan) for j in range(width) for p in ("re", "im")},
        "identified_structure": np.full(n, None, dtype=object),
        "identified_nmp_count": np.zeros(n, dtype=np.int16),
        **comparison_columns(n),
    }
    verdict = np.full(n, VERDICTS.index("unresolved"), dtype=np.int8)
    reasons: list[list[str]] = [[] for _ in range(n)]
    t_sim = t_id = 0.0
    with warnings.catch_warnings(), one_blas_thread:
        # the linearisation's notes and the identifier's one-line warnings belong to a single
        # validation's report; a sweep's rows carry the verdict and its reasons instead
        warnings.simplefilter("ignore")
        ans: list[Analysis | None] = [None] * n
        designs: list = [None] * n
        for i, m in enumerate(models):
            try:
                a = analyses[i] if analyses is not None else analyze_mjmodel(m, name=name, **kw)
                why = a.undecided if a.undecided is not None else (None if undecided is None else undecided[i])
                if why is not None:
                    reasons[i].append(f"not simulated: the analysis is undecided: {' '.join(why.split())}")
                    continue
                ans[i] = a
                designs[i] = design(m, a, float(m.opt.timestep), input_kind=opts.input_kind, periods=opts.periods,
                                    seed=opts.seed + start + i)
            except PhyszerosError as exc:
                reasons[i].append(f"not simulated: {' '.join(str(exc).split())}")
        sims = [i for i in range(n) if designs[i] is not None]
        t1 = time.perf_counter()
        runs = run_designs([models[i] for i in sims], [designs[i] for i in sims], nthread=nthread,
                           input_kind=opts.input_kind, **kw) if sims else []
        t_sim = time.perf_counter() - t1
        t1 = time.perf_counter()
        for i, (r, amp, defect, limits) in zip(sims, runs):
            a = ans[i]
            assert a is not None
            cols["n_steps"][i] = r.n_steps  # type: ignore[index]
            try:
                v, got, zeros, types, fit = _validated(a, r, designs[i], amp, defect, limits)
            except PhyszerosError as exc:
                reasons[i].append(f"identification failed: {' '.join(str(exc).split())}")
                continue
            _fill(cols, i, got, zeros, types, width)
            cols["fit_residual"][i] = fit  # type: ignore[index]
            cols["error_omega"][i] = v.errors.omega  # type: ignore[index]
            cols["error_residue"][i] = v.errors.residue  # type: ignore[index]
            cols["error_zeros"][i] = v.errors.zeros  # type: ignore[index]
            cols["structure_agrees"][i] = tuple(v.analytic_structure) == tuple(v.identified_structure)  # type: ignore[index]
            cols["near_boundary"][i] = v.near_boundary  # type: ignore[index]
            cols["agree"][i] = v.agree  # type: ignore[index]
            verdict[i] = VERDICTS.index(v.verdict)
            reasons[i].extend(v.reasons)
            for z in getattr(v, "undecided", ()):
                reasons[i].append(f"half plane of the zero at {complex(z):.6g} undecided by its uncertainty")
        t_id = time.perf_counter() - t1
    cols["identified_structure"] = pa.array(cols["identified_structure"], type=pa.string())
    cols["verdict"] = verdict_column(verdict)
    cols["reasons"] = pa.array(["; ".join(str(x) for x in r) for r in reasons], type=pa.string())
    return cols, t_sim, t_id


def _validated(a: Analysis, r, d, amp, defect, limits) -> tuple[Any, np.ndarray, np.ndarray, list[str], float]:
    """(validation, identified poles, zeros, zero types, fit residual) of one record: the damped
    pipeline, or the undamped one for a configuration whose damping is 0 (the same columns)."""
    if a.damped is not None:
        v = validate_damped(a, r)
        ident = v.identification
        return v, ident.model.poles, ident.zeros, list(ident.zero_types()), float(ident.fit_residual)
    und, _ = identify_and_compare(a.modal, r, paper=a.paper, n_dofs=a.linearization.n_dofs)
    uv = validation_of(a, r, und, amplitude=amp, superposition=defect, limits=d.limits + limits,
                       coordinates=d.coordinate_scale)
    mm = und.model.minimal()
    om = mm.omegas[mm.omegas > 0]
    poles = np.concatenate([-1j * om, 1j * om]) if om.size else np.zeros(0, complex)
    zs = mm.zeros() if mm.n_modes else ()
    return uv, poles, np.array([z.s for z in zs], dtype=complex), [z.type for z in zs], float(und.fit_residual)


def _fill(cols, i: int, poles: np.ndarray, zeros: np.ndarray, types, width: int) -> None:
    """Row ``i``'s identified poles, zeros and types (NaN-padded to ``width``)."""
    poles = np.asarray(poles, dtype=complex)
    zeros = np.asarray(zeros, dtype=complex)
    cols["identified_poles"][i] = poles.size
    cols["identified_zeros"][i] = zeros.size
    for j, p in enumerate(poles[:width]):
        cols[f"identified_pole_re_{j + 1}"][i] = p.real
        cols[f"identified_pole_im_{j + 1}"][i] = p.imag
    order = np.lexsort((zeros.imag, zeros.real, np.abs(zeros))) if zeros.size else np.zeros(0, int)
    for j, k in enumerate(order[:width]):
        cols[f"identified_zero_re_{j + 1}"][i] = zeros[k].real
        cols[f"identified_zero_im_{j + 1}"][i] = zeros[k].imag
    cols["identified_structure"][i] = _types_name(types)
    cols["identified_nmp_count"][i] = sum(t in _NMP for t in types)
