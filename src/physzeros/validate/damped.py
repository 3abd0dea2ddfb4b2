"""Validation of a damped model: its poles and zeros against those identified from its MuJoCo record.

The analytic side is :attr:`Analysis.damped` (the Rosenbrock pencil); the
record comes from :func:`physzeros.physics.simulate.simulate` (RK4, or any map
in :data:`~physzeros.identify.damped.DAMPED_MAPS`), the identification from
:func:`~physzeros.identify.damped.identify_damped` alone. Poles and zeros are
matched one to one (``linear_sum_assignment`` on distance); each error is
relative to the analytic value's magnitude and held to
``max(base tolerance, sigmas * standard error)``. A zero whose real part is
within ``sigmas`` standard errors of 0 is ``UNDECIDED``: it is reported, the
verdict is then taken on its position only and flagged ``near_boundary``,
never called a type flip; where the analysis puts that zero on the axis
(``MMP``: a damper the zero's dynamics do not see) the identification agrees
with it.

A failed check is ``disagree`` only when the record contradicts the analysis,
by the undamped verdict's rule (:func:`physzeros.validate.experiment.decide`):
the analytic damped model's own response to the record's input, through the
record's map, is held against the record; within
:data:`~physzeros.validate.experiment.CONSISTENT_FACTOR` of the record's floor
(the identified fit's residual, :func:`~physzeros.validate.experiment.record_floor`)
the record does not tell the two models apart and the verdict is
``unresolved``, with the reason (e.g. a real pole whose time constant exceeds
the record: lightly damped free chains damped to ground, whose slow pole at
``-a`` over a record of a few periods looks like a rigid-body mode).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from physzeros.algebra.damping import DampedModalModel
from physzeros.algebra.paper import structure_name
from physzeros.errors import InputError
from physzeros.identify.damped import IMPLICIT_MAPS, DampedIdentification, identify_damped
from physzeros.physics.analysis import Analysis
from physzeros.records import Response

__all__ = ["DampedTolerances", "DampedErrors", "DampedValidation", "compare_damped", "validate_damped"]


@dataclass(frozen=True)
class DampedTolerances:
    """Base relative tolerances of a noise-free damped validation (RK4 records invert exactly:
    the fit reaches ~1e-14, so poles and zeros come out near 1e-12)."""

    pole: float = 1e-8
    residue: float = 1e-6
    zeros: float = 1e-8
    sigmas: float = 3.0


@dataclass(frozen=True)
class DampedErrors:
    """Largest relative errors: ``omega`` (poles), ``residue``, ``zeros`` (names shared with the undamped table)."""

    omega: float
    residue: float
    zeros: float

    def to_dict(self) -> dict:
        return {"poles": self.omega, "residue": self.residue, "zeros": self.zeros}


@dataclass(frozen=True)
class DampedValidation:
    """The outcome of validating one damped model.

    Attributes
    ----------
    analysis : Analysis
    response : Response
    identification : DampedIdentification
    errors, thresholds : DampedErrors
    analytic_structure, identified_structure : tuple of str
        Sorted zero types (identified ones may be ``UNDECIDED``).
    undecided : tuple of complex
        Identified zeros whose half plane the uncertainty cannot decide.
    near_boundary : bool
        Some zero is undecided.
    agree : bool
    reasons : tuple of str
    """

    analysis: Analysis
    response: Response
    identification: DampedIdentification
    errors: DampedErrors
    thresholds: DampedErrors
    analytic_structure: tuple[str, ...]
    identified_structure: tuple[str, ...]
    undecided: tuple[complex, ...]
    near_boundary: bool
    agree: bool
    reasons: tuple[str, ...] = field(default=())
    damped: bool = True
    #: a failed check the record cannot decide: the analytic model fits the record to its floor
    consistent: bool = False

    @property
    def model_name(self) -> str:
        return self.analysis.model_name

    @property
    def verdict(self) -> str:
        """``"disagree"`` when a check fails, ``"unresolved"`` when only an undecided half plane is
        left (the evidence does not decide the type), else ``"agree"``."""
        if self.reasons:
            return "unresolved" if self.consistent else "disagree"
        return "unresolved" if self.undecided else "agree"

    @property
    def steps(self) -> int:
        return self.response.n_steps

    def summary(self) -> str:
        e = self.errors
        head = "agree" if self.agree else "DISAGREE"
        tail = "" if self.agree else ": " + "; ".join(self.reasons)
        nb = f" ({len(self.undecided)} zero(s) undecided)" if self.near_boundary else ""
        return (f"{head}{nb}: poles {e.omega:.2g}, residue {e.residue:.2g}, zeros {e.zeros:.2g}; "
                f"types {structure_name(self.analytic_structure)} vs {structure_name(self.identified_structure)}{tail}")

    def to_dict(self) -> dict:
        d = self.analysis.to_dict()
        r = self.response
        d["simulation"] = {"integrator": r.integrator, "timestep": r.dt, "steps": r.n_steps, "input": r.input_kind}
        d["identified"] = self.identification.to_dict()
        d["errors"] = self.errors.to_dict()
        d["thresholds"] = self.thresholds.to_dict()
        d["structure_agrees"] = self.analytic_structure == self.identified_structure
        d["undecided"] = [{"re": float(z.real), "im": float(z.imag)} for z in self.undecided]
        d["near_boundary"] = self.near_boundary
        d["agree"] = self.agree
        d["verdict"] = self.verdict
        d["reasons"] = list(self.reasons)
        return d


def _match(ref: np.ndarray, got: np.ndarray):
    cost = np.abs(ref[:, None] - got[None, :])
    return linear_sum_assignment(cost)


def compare_damped(analysis: Analysis, response: Response, ident: DampedIdentification, *,
                   tolerances: DampedTolerances = DampedTolerances()) -> DampedValidation:
    """Compare the analytic damped model with an identification (see the module docstring)."""
    assert analysis.damped is not None
    true = analysis.damped.modal
    got = ident.model
    reasons: list[str] = []
    tol = tolerances
    # poles with residues
    if true.poles.size != got.poles.size:
        reasons.append(f"{got.poles.size} poles identified, {true.poles.size} expected")
        e_p = e_r = thr_p = thr_r = float("inf")
    else:
        i, j = _match(true.poles, got.poles)
        e_each = np.abs(true.poles[i] - got.poles[j]) / np.abs(true.poles[i])
        e_p = float(np.max(e_each, initial=0.0))
        thr_p = float(max(tol.pole, np.max(tol.sigmas * ident.pole_std[j] / np.abs(true.poles[i]), initial=0.0)))
        rmax = float(np.max(np.abs(true.residues), initial=0.0))
        e_r = float(np.max(np.abs(true.residues[i] - got.residues[j]), initial=0.0)) / max(rmax, 1e-300)
        thr_r = tol.residue
    for name, a_, b_ in (("alpha_R", true.alpha_R, got.alpha_R), ("beta_R", true.beta_R, got.beta_R)):
        if (a_ == 0.0) != (b_ == 0.0):
            reasons.append(f"{name} {b_:.6g} identified, {a_:.6g} expected")
    # zeros, types
    tz = np.array([z.s for z in analysis.damped.zeros], dtype=complex)
    ttypes = [z.type for z in analysis.damped.zeros]
    gz, gtypes, gsd = ident.zeros, list(ident.zero_types(sigmas=tol.sigmas)), ident.zero_re_std
    undecided: list[complex] = []
    if tz.size != gz.size:
        reasons.append(f"{gz.size} zeros identified, {tz.size} expected")
        e_z = thr_z = float("inf")
        id_types = sorted(gtypes)
    else:
        i, j = _match(tz, gz) if tz.size else (np.zeros(0, int), np.zeros(0, int))
        scale = np.maximum(np.abs(tz[i]), 1e-300)
        e_z = float(np.max(np.abs(tz[i] - gz[j]) / scale, initial=0.0))
        thr_z = float(max(tol.zeros, np.max(tol.sigmas * gsd[j] / scale, initial=0.0)))
        for ii, jj in zip(i, j):
            if gtypes[jj] == "UNDECIDED" and ttypes[ii] == "MMP":
                gtypes[jj] = "MMP"  # on the axis, as the analysis says (to its 3 standard errors): decided, right
                continue
            if gtypes[jj] == "UNDECIDED":
                undecided.append(complex(gz[jj]))
            elif gtypes[jj] != ttypes[ii]:
                reasons.append(f"zero {tz[ii]:.6g} is {ttypes[ii]}, identified {gtypes[jj]} at {gz[jj]:.6g}")
        id_types = sorted(gtypes)
    if e_p > thr_p:
        reasons.append(f"pole error {e_p:.3g} > {thr_p:.3g}")
    if e_r > thr_r:
        reasons.append(f"residue error {e_r:.3g} > {thr_r:.3g}")
    if e_z > thr_z:
        reasons.append(f"zero error {e_z:.3g} > {thr_z:.3g}")
    consistent = False
    if reasons:
        consistent, why = _record_decides(analysis.linearization, response, ident)
        reasons.extend(why)
    return DampedValidation(
        analysis=analysis, response=response, identification=ident,
        errors=DampedErrors(e_p, e_r, e_z), thresholds=DampedErrors(thr_p, thr_r, thr_z),
        analytic_structure=tuple(sorted(ttypes)), identified_structure=tuple(id_types),
        undecided=tuple(undecided), near_boundary=bool(undecided), agree=not reasons, reasons=tuple(reasons),
        consistent=consistent,
    )


def analytic_record(lin, u, dt: float, integrator: str) -> np.ndarray:
    r"""The record the linearised model ``(M, C, K, b, c)`` gives for the force ``u`` under ``integrator``'s map.

    From rest, pre-step samples :math:`y_k = c^T q_k`, the force held over each
    step; :math:`x = (q, v)`, :math:`x' = A x + B u`. RK4: :math:`\Phi =
    \sum_{k \le 4} (hA)^k/k!`, :math:`\Gamma = h \sum_{k \le 3} (hA)^k/(k+1)!\,B`;
    ``zoh``: the matrix exponential; implicit and implicitfast:
    :math:`v^+ = v + h (M + h\,\mathrm{diag}\,C)^{-1}(b u - K q - C v)`,
    :math:`q^+ = q + h v^+` (MuJoCo's implicit damping). Computed from the
    matrices, not from a modal form: near-coincident real poles (a free chain
    damped to ground: 0 and -a) leave a modal form's residues ill-conditioned.

    Returns
    -------
    (N,) ndarray, the sensor's unit (m for a slide joint)
    """
    import scipy.linalg

    M, C, K = (np.asarray(x, dtype=float) for x in (lin.M, lin.C, lin.K))
    b, c = np.asarray(lin.b, dtype=float).ravel(), np.asarray(lin.c, dtype=float).ravel()
    n, h = b.size, float(dt)
    u = np.asarray(u, dtype=float).ravel()
    if integrator in IMPLICIT_MAPS:
        Mh = M + h * np.diag(np.diag(C))
        G = np.linalg.solve(Mh, np.column_stack([-K, -C, b]))
        # v+ = v + h G (q, v, u); q+ = q + h v+
        Pv = np.hstack([h * G[:, :n], np.eye(n) + h * G[:, n:2 * n]])
        Phi = np.vstack([np.hstack([np.eye(n), np.zeros((n, n))]) + h * Pv, Pv])
        Gam = np.concatenate([h * h * G[:, 2 * n], h * G[:, 2 * n]])
    else:
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
        B = np.concatenate([np.zeros(n), np.linalg.solve(M, b)])
        if integrator == "zoh":
            big = np.zeros((2 * n + 1, 2 * n + 1))
            big[:2 * n, :2 * n], big[:2 * n, 2 * n] = A * h, B * h
            E = scipy.linalg.expm(big)
            Phi, Gam = E[:2 * n, :2 * n], E[:2 * n, 2 * n]
        else:  # RK4 (the identifier refuses every other map of a damped record)
            hA = h * A
            P = [np.eye(2 * n)]
            for _ in range(4):
                P.append(P[-1] @ hA)
            Phi = P[0] + P[1] + P[2] / 2 + P[3] / 6 + P[4] / 24
            Gam = h * (P[0] + P[1] / 2 + P[2] / 6 + P[3] / 24) @ B
    x = np.zeros(2 * n)
    y = np.empty(u.size)
    for k in range(u.size):
        y[k] = c @ x[:n]
        x = Phi @ x + Gam * u[k]
    return y


def _record_decides(lin, response: Response, ident: DampedIdentification) -> tuple[bool, list[str]]:
    """(the record does not contradict the analysis, what to add to the reasons): the rule of
    :func:`physzeros.validate.experiment.decide`, on the damped model's own record."""
    from physzeros.validate.experiment import CONSISTENT_FACTOR, record_floor

    y = np.asarray(response.y)
    ny = max(float(np.linalg.norm(y)), np.finfo(float).tiny)
    with np.errstate(all="ignore"):
        y_a = analytic_record(lin, response.u, response.dt, response.integrator)
    r_a = float(np.linalg.norm(y - y_a)) / ny
    r_i = float(ident.fit_residual)
    floor = max(r_i, record_floor(response))
    if not np.isfinite(r_a) or r_a > CONSISTENT_FACTOR * floor:
        return False, [f"the analytic model misses the record by {r_a:.3g} of its rms, the identified model by "
                       f"{r_i:.3g}: the simulation contradicts the analysis"]
    why = []
    T = response.n_steps * response.dt
    true = DampedModalModel.from_matrices(lin.M, lin.C, lin.K, lin.b, lin.c)
    for p in true.poles[true.poles.imag == 0]:
        if abs(p) * T < 1.0:
            why.append(f"the real pole at {p.real:.6g} rad/s has time constant {1 / abs(p):.3g} s, longer than the "
                       f"{T:.3g} s record: the record does not tell it from a rigid-body mode")
    why.append(f"the record fits the analytic model to {r_a:.3g} of its rms, the identified model to {r_i:.3g} "
               f"(record floor {floor:.3g}): the record does not contradict the analysis within its precision")
    return True, why


def validate_damped(analysis: Analysis, response: Response, *,
                    tolerances: DampedTolerances = DampedTolerances()) -> DampedValidation:
    """Identify the damped model from ``response`` alone and compare it with ``analysis``.

    Raises
    ------
    InputError
        An implicit or implicitfast record of a model whose damping is not diagonal and
        mass-proportional: MuJoCo's implicit matrix ``M + h diag(C)`` then couples the modes and
        the identification would be biased (simulate with RK4).
    """
    lin = analysis.linearization
    if response.integrator in IMPLICIT_MAPS:
        kind = analysis.damped.damping if analysis.damped is not None else None
        C = lin.C
        diagonal = C is not None and bool(np.all(C == np.diag(np.diag(C))))
        if kind is None or kind.kind != "rayleigh" or kind.b != 0.0 or not diagonal:
            raise InputError(
                f"model {analysis.model_name!r}: an {response.integrator} record is biased unless the damping is "
                "diagonal and mass-proportional (MuJoCo's implicit matrix is M + h diag(C)): validate with RK4"
            )
    ident = identify_damped(response.u, response.y, response.dt, integrator=response.integrator)
    return compare_damped(analysis, response, ident, tolerances=tolerances)
