r"""Any MJCF model -> :math:`(M, K, b, c)` through MuJoCo, with the checks that make it valid.

.. math::

    M q'' + C q' + K q = b u, \qquad y = c^T q

is read from the compiled model at ``qpos0`` with zero velocity, never from the
numbers a generator wrote:

- :math:`M` is MuJoCo's joint-space inertia (``mj_fullM`` after ``mj_forward``),
  joint armature included;
- :math:`K = -\partial f / \partial q` with :math:`f = \text{qfrc\_passive} -
  \text{qfrc\_bias}` at zero velocity (springs of joints and tendons, gravity
  and gravity compensation), by central differences; for passive forces that
  are exactly linear the differences are exact (the step is a power of two),
  otherwise Richardson extrapolation gives :math:`O(h^4)` accuracy and the
  result is flagged as linearised about ``qpos0``;
- :math:`C = -\partial f / \partial \dot q` at ``qpos0``: joint damping
  ``diag(d)`` on its DoF, a fixed tendon's damping ``d J^T J`` (central
  differences in qvel, checked against that pattern); negative, polynomial
  and dry (frictionloss) damping are refused;
- :math:`b` is the actuator's generalised force per unit control: its moment
  row (``actuator_moment``, which already includes ``gear``) times its fixed
  gain ``gainprm[0]``;
- :math:`c = \partial y / \partial q`: a unit vector for ``jointpos``, the
  tendon Jacobian ``ten_J`` for ``tendonpos``, the actuator's moment row for
  ``actuatorpos``.

Everything outside that linear, viscously damped, force-in / displacement-out picture is
refused at this boundary with a one-line message (see :func:`linearize`).

MuJoCo 4 notes
--------------
``mjData.qM`` is gone: ``mj_fullM(m, d, dst)`` densifies ``d.M``. The actuator
moments are a CSR matrix over force outputs: row ``o = actuator_outadr[i]``
holds ``moment_rownnz[o]`` entries from ``moment_rowadr[o]`` with columns
``moment_colind``. ``ten_J`` is CSR too, with its pattern in the model
(``ten_J_rownnz``, ``ten_J_rowadr``, ``ten_J_colind``). Tendon armature spanning two kinematic trees enters only the
diagonal of ``mj_fullM`` (and of the dynamics), so it is refused rather than
guessed.

References
----------
.. [1] MuJoCo documentation, "Computation" (``mj_fullM``, passive forces,
   actuator transmission), bundled with the ``mujoco`` package under ``doc/``.
.. [2] docs/theory.md, section 1 (the modal model this linearisation feeds).
"""

from __future__ import annotations

import dataclasses
import threading
import warnings
from dataclasses import dataclass, field

import mujoco
import numpy as np

from physzeros._checks import readonly as _readonly
from physzeros.errors import LinearizationWarning, ModelError, UnsupportedModelError
from physzeros.physics.mjcf import _layout_by_field, new_batch, select
from physzeros.physics.mjcf import layout as _layout
from physzeros.algebra.modal import ModalModel

__all__ = ["FD_STEP", "LINEARITY_RTOL", "Linearization", "linearize", "linearize_many", "analyze_model"]

#: Central-difference step, m for slide and rad for hinge joints. A power of two,
#: so that exactly linear forces give exact differences.
FD_STEP = 2.0**-10
#: Passive forces count as linear when the stiffness estimates from steps h and
#: h/2 agree, and the second differences vanish, to this fraction of max|K|
#: (rounding alone stays below 1e-12 of it for models of unit size).
LINEARITY_RTOL = 1e-9
#: A constant generalised force at qpos0 counts as zero below this fraction of
#: max|K| * 1 (m or rad) + |g| * total mass (rounding of spring lengths).
CONSTANT_FORCE_RTOL = 1e-12

_OK_SENSORS = {
    mujoco.mjtSensor.mjSENS_JOINTPOS: "jointpos",
    mujoco.mjtSensor.mjSENS_TENDONPOS: "tendonpos",
    mujoco.mjtSensor.mjSENS_ACTUATORPOS: "actuatorpos",
}
_OK_TRANSMISSIONS = (
    mujoco.mjtTrn.mjTRN_JOINT,
    mujoco.mjtTrn.mjTRN_JOINTINPARENT,
    mujoco.mjtTrn.mjTRN_TENDON,
)


@dataclass(frozen=True)
class Linearization:
    """The linear model of one actuator/sensor pair, read through MuJoCo.

    Attributes
    ----------
    M : (n, n) ndarray, kg (kg m^2 for hinge DoFs)
        Joint-space inertia at ``qpos0``, symmetric positive definite.
    K : (n, n) ndarray, N/m (N m/rad for hinge DoFs)
        Stiffness ``-d(qfrc_passive - qfrc_bias)/dq`` at ``qpos0``, symmetrised.
    b : (n,) ndarray
        Generalised force per unit control (N or N m per unit ctrl).
    c : (n,) ndarray
        Sensor output per unit generalised displacement.
    actuator, sensor : str
        Names of the pair (``"actuator<i>"`` / ``"sensor<i>"`` when unnamed).
    linear : bool
        True when the passive forces are exactly linear in q; False when the
        model was linearised about ``qpos0`` (then ``note`` says why).
    note : str or None
        What the linearisation assumed, None when nothing.
    qpos0 : (n,) ndarray, m or rad
        The configuration it was taken at.
    dofs : tuple of str
        The joint name of each DoF (``"joint<i>"`` when unnamed).
    stiffness_asymmetry : float
        ``max|K_fd - K_fd^T| / max|K_fd|`` before symmetrisation (0 for springs).
    C : (n, n) ndarray, N s/m (N m s/rad for hinge DoFs)
        Viscous damping ``-d qfrc_passive / d qvel`` at ``qpos0``: joint damping
        ``diag(d)`` on its DoF plus ``d J^T J`` per damped tendon; zeros when
        the model is undamped.
    """

    M: np.ndarray
    K: np.ndarray
    b: np.ndarray
    c: np.ndarray
    actuator: str
    sensor: str
    linear: bool
    note: str | None
    qpos0: np.ndarray
    dofs: tuple[str, ...] = field(default=())
    stiffness_asymmetry: float = 0.0
    C: np.ndarray | None = None

    def __post_init__(self):
        if self.C is None:
            object.__setattr__(self, "C", np.zeros_like(np.asarray(self.M, dtype=float)))
        for name in _ARRAYS:
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    @classmethod
    def _trusted(cls, **fields) -> "Linearization":
        """``cls(**fields)`` for the arrays :func:`linearize_many`'s batch made: where each of ``M, K, b, c, qpos0,
        C`` is a float64 row of a stack made read-only (``a.base`` owns its data and is not writeable: nobody
        can change it), it is stored as it is instead of copied again, the values and flags of
        :meth:`__post_init__`'s read-only copy (tested); anything else goes through ``cls(**fields)``."""
        if not all(_frozen_row(fields.get(name)) for name in _ARRAYS):
            return cls(**fields)
        out = object.__new__(cls)
        for f in _FIELDS:
            object.__setattr__(out, f.name, fields[f.name] if f.name in fields else f.default)
        return out

    @property
    def damped(self) -> bool:
        """True when C has a nonzero entry (joint or tendon damping)."""
        return bool(np.any(self.C != 0.0))

    @property
    def n_dofs(self) -> int:
        """Number of degrees of freedom n."""
        return int(self.b.size)


#: :class:`Linearization`'s array fields (read-only copies of what it is given).
_ARRAYS = ("M", "K", "b", "c", "qpos0", "C")
#: :class:`Linearization`'s fields in order.
_FIELDS = dataclasses.fields(Linearization)


def _frozen_row(a) -> bool:
    """Whether ``a`` is a float64 view of a read-only array that owns its data (:meth:`Linearization._trusted`)."""
    base = getattr(a, "base", None)
    return (type(a) is np.ndarray and a.dtype == np.float64 and not a.flags.writeable
            and type(base) is np.ndarray and base.base is None and not base.flags.writeable)


def _name(model: mujoco.MjModel, objtype: mujoco.mjtObj, i: int, stem: str) -> str:
    name = mujoco.mj_id2name(model, objtype, i)
    return name if name else f"{stem}{i}"


def _joint_name(model, j):
    return _name(model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")


def _tendon_name(model, t):
    return _name(model, mujoco.mjtObj.mjOBJ_TENDON, t, "tendon")


def _body_name(model, b):
    return _name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body")


def _actuator_name(model, a):
    return _name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator")


def _enum_name(enum, value) -> str:
    try:
        return enum(int(value)).name.split("_", 1)[1].lower()
    except ValueError:  # pragma: no cover - a value MuJoCo does not name
        return str(int(value))


# ----------------------------------------------------------------- the checks
def _check_dissipation(what: str, damping: float, poly: np.ndarray, frictionloss: float) -> None:
    """A joint's or tendon's dissipation must be linear viscous damping >= 0 (one line otherwise)."""
    if damping < 0.0:
        raise UnsupportedModelError(f"{what} has damping {damping:.6g}: negative damping feeds energy in, set damping >= 0")
    if np.any(poly != 0.0):
        raise UnsupportedModelError(
            f"{what} has polynomial damping {tuple(poly.tolist())}: only linear viscous damping is supported, "
            "set dampingpoly to 0"
        )
    if frictionloss != 0.0:
        raise UnsupportedModelError(
            f"{what} has frictionloss {frictionloss:.6g}: dry friction has no linear model, set frictionloss to 0 "
            "(use viscous damping)"
        )


def _check_structure(model: mujoco.MjModel) -> None:
    """Joints, constraints, dissipation, fluid, flexes, plugins."""
    if model.nv == 0:
        raise ModelError("the model has no degrees of freedom: add slide or hinge joints")
    for j in range(model.njnt):
        jtype = int(model.jnt_type[j])
        if jtype in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL):
            kind = "free" if jtype == mujoco.mjtJoint.mjJNT_FREE else "ball"
            raise UnsupportedModelError(
                f"joint {_joint_name(model, j)!r} is a {kind} joint: only slide and hinge joints are supported"
            )
        if model.jnt_limited[j]:
            lo, hi = model.jnt_range[j]
            raise UnsupportedModelError(
                f"joint {_joint_name(model, j)!r} has limits [{lo:.6g}, {hi:.6g}]: "
                "joint limits are not supported, set limited=\"false\""
            )
    for i in range(model.nv):
        _check_dissipation(f"joint {_joint_name(model, int(model.dof_jntid[i]))!r}", float(model.dof_damping[i]),
                           model.dof_dampingpoly[i], float(model.dof_frictionloss[i]))
    for t in range(model.ntendon):
        name = _tendon_name(model, t)
        _check_dissipation(f"tendon {name!r}", float(model.tendon_damping[t]),
                           model.tendon_dampingpoly[t], float(model.tendon_frictionloss[t]))
        if model.tendon_limited[t]:
            raise UnsupportedModelError(
                f"tendon {name!r} has length limits: tendon limits are not supported, set limited=\"false\""
            )
        if model.tendon_armature[t] != 0.0:
            raise UnsupportedModelError(
                f"tendon {name!r} has armature {float(model.tendon_armature[t]):.6g}: tendon armature is not "
                "supported (MuJoCo adds only its diagonal across trees), put the inertia on bodies or joints"
            )
    if model.opt.viscosity != 0.0 or model.opt.density != 0.0:
        raise UnsupportedModelError(
            f"the medium has viscosity {model.opt.viscosity:.6g} and density {model.opt.density:.6g}: "
            "fluid forces are not viscous (quadratic drag), set both to 0 and use joint or tendon damping"
        )
    active = [e for e in range(model.neq) if model.eq_active0[e]]
    if active:
        name = _name(model, mujoco.mjtObj.mjOBJ_EQUALITY, active[0], "equality")
        raise UnsupportedModelError(
            f"the model has {len(active)} active equality constraint(s) (first: {name!r}): "
            "equality constraints are not supported, remove them"
        )
    if model.nflex:
        raise UnsupportedModelError(f"the model has {model.nflex} flex(es): deformables are not supported")
    if model.nplugin:
        raise UnsupportedModelError(f"the model has {model.nplugin} plugin instance(s): plugins are not supported")


def _check_masses(model: mujoco.MjModel) -> None:
    """Every moving body has a finite mass; every body that carries a joint a positive one."""
    for bid in range(1, model.nbody):
        if model.body_weldid[bid] == 0:
            continue  # welded to the world: does not move
        mass = float(model.body_mass[bid])
        carries_joint = model.body_jntnum[bid] > 0
        if not np.isfinite(mass) or mass < 0.0 or (carries_joint and mass <= 0.0):
            raise ModelError(
                f"body {_body_name(model, bid)!r} has mass {mass!r} kg: a moving body needs a positive finite mass"
            )
        inertia = model.body_inertia[bid]
        if not np.all(np.isfinite(inertia)) or np.any(inertia < 0.0):
            raise ModelError(
                f"body {_body_name(model, bid)!r} has inertia {tuple(inertia.tolist())}: "
                "a moving body needs a finite non-negative inertia"
            )


def _check_actuators(model: mujoco.MjModel, selected: int) -> None:
    """The selected actuator is a pure force; no actuator adds stiffness, damping or inertia."""
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ACTUATION:
        raise UnsupportedModelError("actuation is disabled (option/flag actuation=\"disable\"): enable it")
    for a in range(model.nu):
        name = _actuator_name(model, a)
        biastype = int(model.actuator_biastype[a])
        biasprm = model.actuator_biasprm[a]
        if biastype != mujoco.mjtBias.mjBIAS_NONE and np.any(biasprm != 0.0):
            if biastype == mujoco.mjtBias.mjBIAS_AFFINE and biasprm[1] != 0.0:
                what = f"a position servo (kp = {-biasprm[1]:.6g})"
            elif biastype == mujoco.mjtBias.mjBIAS_AFFINE and biasprm[2] != 0.0:
                what = f"a velocity servo (kv = {-biasprm[2]:.6g})"
            else:
                what = f"biased (biastype {_enum_name(mujoco.mjtBias, biastype)})"
            raise UnsupportedModelError(
                f"actuator {name!r} is {what}: it is not a pure force, use a motor"
            )
        if model.actuator_damping[a] != 0.0 or np.any(model.actuator_dampingpoly[a] != 0.0):
            raise UnsupportedModelError(
                f"actuator {name!r} has damping {float(model.actuator_damping[a]):.6g}: "
                "actuator damping is not supported, put the damping on the joint or tendon"
            )
        if model.actuator_armature[a] != 0.0:
            raise UnsupportedModelError(
                f"actuator {name!r} has armature {float(model.actuator_armature[a]):.6g}: actuator armature is "
                "not supported, put the inertia on the joint"
            )
        if model.actuator_delay[a] != 0.0 or model.actuator_history[a, 0] > 0:
            raise UnsupportedModelError(
                f"actuator {name!r} has delay {float(model.actuator_delay[a]):.6g} s and nsample "
                f"{int(model.actuator_history[a, 0])}: delayed actuators are not supported, set both to 0"
            )
    a = selected
    name = _actuator_name(model, a)
    if model.actuator_ctrlnum[a] != 1 or model.actuator_outnum[a] != 1:
        raise UnsupportedModelError(
            f"actuator {name!r} has {int(model.actuator_ctrlnum[a])} controls and {int(model.actuator_outnum[a])} "
            "force outputs: only single-input single-output actuators are supported"
        )
    if int(model.actuator_dyntype[a]) != mujoco.mjtDyn.mjDYN_NONE:
        raise UnsupportedModelError(
            f"actuator {name!r} has activation dynamics "
            f"(dyntype {_enum_name(mujoco.mjtDyn, model.actuator_dyntype[a])}): it is not a pure force, use a motor"
        )
    if int(model.actuator_gaintype[a]) != mujoco.mjtGain.mjGAIN_FIXED:
        raise UnsupportedModelError(
            f"actuator {name!r} has gaintype {_enum_name(mujoco.mjtGain, model.actuator_gaintype[a])}: "
            "it is not a pure force, use a motor (fixed gain)"
        )
    gain = float(model.actuator_gainprm[a, 0])
    if gain == 0.0 or not np.isfinite(gain):
        raise UnsupportedModelError(f"actuator {name!r} has gain {gain!r}: a motor needs a nonzero finite gain")
    trn = int(model.actuator_trntype[a])
    if trn not in _OK_TRANSMISSIONS:
        raise UnsupportedModelError(
            f"actuator {name!r} acts through a {_enum_name(mujoco.mjtTrn, trn)} transmission: "
            "only joint and tendon transmissions are supported"
        )


def _check_sensor(model: mujoco.MjModel, s: int, name: str) -> None:
    """The selected sensor reads a displacement, noise-free and without delay."""
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR:
        raise UnsupportedModelError("sensors are disabled (option/flag sensor=\"disable\"): enable them")
    stype = int(model.sensor_type[s])
    if stype not in _OK_SENSORS:
        kind = _enum_name(mujoco.mjtSensor, stype)
        raise UnsupportedModelError(
            f"sensor {name!r} is a {kind} sensor, not a displacement: use jointpos, tendonpos or actuatorpos"
        )
    if model.sensor_noise[s] != 0.0:
        raise UnsupportedModelError(
            f"sensor {name!r} has noise {float(model.sensor_noise[s]):.6g}: "
            "noisy sensors are not supported, set noise=\"0\""
        )
    if model.sensor_delay[s] != 0.0 or model.sensor_history[s, 0] > 0 or model.sensor_interval[s, 0] != 0.0:
        raise UnsupportedModelError(
            f"sensor {name!r} has delay {float(model.sensor_delay[s]):.6g} s, nsample {int(model.sensor_history[s, 0])}"
            f" and interval {float(model.sensor_interval[s, 0]):.6g} s: sensor timing is not supported, set them to 0"
        )


def _structural_nonlinearities(model: mujoco.MjModel) -> list[str]:
    """Springs whose law is not linear by construction (polynomial, plastic, dead band)."""
    out = []
    for j in range(model.njnt):
        if np.any(model.jnt_stiffnesspoly[j] != 0.0):
            out.append(f"joint {_joint_name(model, j)!r} has a polynomial spring")
        if model.jnt_springyield[j] > 0.0:
            out.append(f"joint {_joint_name(model, j)!r} has a plastic spring (springyield)")
    for t in range(model.ntendon):
        if np.any(model.tendon_stiffnesspoly[t] != 0.0):
            out.append(f"tendon {_tendon_name(model, t)!r} has a polynomial spring")
        if model.tendon_springyield[t] > 0.0:
            out.append(f"tendon {_tendon_name(model, t)!r} has a plastic spring (springyield)")
        lo, hi = model.tendon_lengthspring[t]
        if model.tendon_stiffness[t] != 0.0 and lo != hi:
            out.append(f"tendon {_tendon_name(model, t)!r} has a spring dead band [{lo:.6g}, {hi:.6g}]")
    return out


def _possible_contacts(model: mujoco.MjModel) -> str | None:
    """A sentence naming two geoms that could collide later, or None."""
    if not model.npair and not model.ngeom:
        return None  # no pair and no geom: nothing below could name one (the answer without the reads below)
    if model.opt.disableflags & (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT):
        return None
    if model.npair:
        return f"the model has {model.npair} explicit contact pair(s)"
    excluded = {int(sig) for sig in model.exclude_signature}
    filter_parent = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    geoms = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    for ii, g1 in enumerate(geoms):
        for g2 in geoms[ii + 1 :]:
            b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
            w1, w2 = int(model.body_weldid[b1]), int(model.body_weldid[b2])
            if w1 == w2:
                continue  # same rigid group: never collide
            type1, aff1 = model.geom_contype[g1], model.geom_conaffinity[g1]
            type2, aff2 = model.geom_contype[g2], model.geom_conaffinity[g2]
            if not (type1 & aff2 or type2 & aff1):
                continue
            lo, hi = min(b1, b2), max(b1, b2)
            if ((lo + 1) << 16) + hi + 1 in excluded:
                continue
            if filter_parent and w1 and w2 and (
                int(model.body_weldid[model.body_parentid[w1]]) == w2
                or int(model.body_weldid[model.body_parentid[w2]]) == w1
            ):
                continue
            g1n, g2n = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in (g1, g2))
            if g1n and g2n:
                return f"geoms {g1n!r} and {g2n!r} can collide"
            who = [f"geom {n!r}" if n else f"a geom of body {_name(model, mujoco.mjtObj.mjOBJ_BODY, b, 'body')!r}"
                   for n, b in ((g1n, b1), (g2n, b2))]  # unnamed geoms by their bodies, which a user's file names
            return f"{who[0]} and {who[1]} can collide"
    return None


# -------------------------------------------------------------- the quantities
def _mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return _checked_mass(M)


def _checked_mass(M: np.ndarray) -> np.ndarray:
    """The dense inertia ``M`` (n, n), or a stack of them (k, n, n), symmetrised; or the refusal of a non-finite
    or indefinite one (of any in the stack)."""
    if not np.all(np.isfinite(M)):
        raise ModelError("the mass matrix at qpos0 is not finite: check body masses and inertias")
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise ModelError(
            "the mass matrix at qpos0 is not positive definite: every DoF needs a positive mass (or inertia)"
        ) from None
    return 0.5 * (M + np.swapaxes(M, -1, -2))


def _force(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> np.ndarray:
    """qfrc_passive - qfrc_bias at configuration q, zero velocity."""
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    return data.qfrc_passive - data.qfrc_bias


def _stiffness(model: mujoco.MjModel, data: mujoco.MjData, q0: np.ndarray):
    """(K, f0, linear, asymmetry) by central differences of the generalised force."""
    n = model.nv
    h = FD_STEP
    f0 = _force(model, data, q0).copy()
    fd = np.zeros((4, n, n))  # [+h, -h, +h/2, -h/2][j]: the force with DoF j moved by that step
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        fd[0, j], fd[1, j] = _force(model, data, q0 + h * e), _force(model, data, q0 - h * e)
        fd[2, j], fd[3, j] = _force(model, data, q0 + 0.5 * h * e), _force(model, data, q0 - 0.5 * h * e)
    _force(model, data, q0)  # leave data at qpos0
    K, linear, asym = _stiffness_of(f0[None], fd[None])
    return K[0], f0, bool(linear[0]), float(asym[0])


def _stiffness_of(f0: np.ndarray, fd: np.ndarray):
    """The central differences of :func:`_stiffness` for a stack of models: (K, linear, asymmetry).

    ``f0`` (k, n) is each model's force at qpos0, ``fd`` (k, 4, n, n) its
    forces with DoF j moved by +h, -h, +h/2 and -h/2 (``fd[:, s, j]``). Every
    step is elementwise or a max, so each model's answer has the bits of a
    stack of one.
    """
    h = FD_STEP
    k, n = f0.shape
    fp, fm, fp2, fm2 = (np.swapaxes(fd[:, s], 1, 2) for s in range(4))  # column j: DoF j moved
    K_h = -(fp - fm) / (2.0 * h)
    K_h2 = -(fp2 - fm2) / h
    second = fp + fm - 2.0 * f0[:, :, None]
    if n:
        scale = np.max(np.abs(K_h), axis=(1, 2))
    else:
        scale = np.zeros(k)
    scale = np.maximum(scale, np.finfo(float).tiny)
    linear = (np.max(np.abs(K_h - K_h2), axis=(1, 2), initial=0.0) <= LINEARITY_RTOL * scale) & (
        np.max(np.abs(second), axis=(1, 2), initial=0.0) <= LINEARITY_RTOL * scale * h)
    K = K_h.copy()
    if not linear.all():  # Richardson's O(h^4) estimate, computed (as before) only where the forces are not linear
        K[~linear] = (4.0 * K_h2[~linear] - K_h[~linear]) / 3.0
    Kt = np.swapaxes(K, 1, 2)
    asym = np.max(np.abs(K - Kt), axis=(1, 2), initial=0.0) / scale
    return 0.5 * (K + Kt), linear, asym


def _damping(model: mujoco.MjModel, data: mujoco.MjData, q0: np.ndarray) -> np.ndarray:
    """C = -d(qfrc_passive - qfrc_bias)/d qvel at q0 by central differences (exact for linear damping;
    velocity-quadratic bias terms cancel), checked against diag(d) + sum d J^T J."""
    n = model.nv
    h = FD_STEP
    C = np.zeros((n, n))
    for j in range(n):
        f = []
        for sgn in (1.0, -1.0):
            data.qpos[:] = q0
            data.qvel[:] = 0.0
            data.qvel[j] = sgn * h
            mujoco.mj_forward(model, data)
            f.append((data.qfrc_passive - data.qfrc_bias).copy())
        C[:, j] = -(f[0] - f[1]) / (2.0 * h)
    _force(model, data, q0)  # leave data at qpos0, zero velocity
    return _damping_of(model, data, C)


def _damping_of(model: mujoco.MjModel, data, C: np.ndarray) -> np.ndarray:
    """The damping matrix diag(d) + sum d J^T J, checked against the differences ``C`` (:func:`_dampings_of`)."""
    return _dampings_of([model], [data], C[None])[0]


def _dampings_of(models, datas, C: np.ndarray) -> np.ndarray:
    """(k, n, n): each model's damping matrix diag(d) + sum d J^T J, checked against its differences ``C[i]``.

    ``datas[i]``: anything with MuJoCo 4's ``ten_J`` at qpos0 (an ``MjData``, or one row of a batch's), read for
    the damped tendons only. Raises the refusal when any model's differences are not that matrix.
    """
    k, n = C.shape[0], C.shape[1]
    expected = np.zeros((k, n, n))
    at = np.arange(n)
    expected[:, at, at] = np.array([m.dof_damping for m in models], dtype=float)  # np.diag of each
    for i, (model, data) in enumerate(zip(models, datas)):
        for t in np.flatnonzero(model.tendon_damping != 0.0):
            J = _tendon_row(model, data, int(t))
            expected[i] += float(model.tendon_damping[t]) * np.outer(J, J)
    scale = np.maximum(np.max(np.abs(expected), axis=(1, 2), initial=0.0), np.finfo(float).tiny)
    if np.any(np.max(np.abs(C - expected), axis=(1, 2), initial=0.0) > LINEARITY_RTOL * scale):  # pragma: no cover
        raise UnsupportedModelError(  # (a MuJoCo change)
            "the velocity-dependent forces at qpos0 are not the joint and tendon damping alone: "
            "remove other velocity-dependent terms"
        )
    return expected


def _check_constant_force(model: mujoco.MjModel, xaxis: np.ndarray, f0: np.ndarray, K: np.ndarray) -> None:
    """qpos0 is an equilibrium: no gravity along a slide (``xaxis``: the joints' axes at qpos0), no constant force."""
    gravity_on = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    g = np.asarray(model.opt.gravity, dtype=float) if gravity_on else np.zeros(3)
    gnorm = float(np.linalg.norm(g))
    if gnorm > 0.0:
        for j in range(model.njnt):
            if int(model.jnt_type[j]) != mujoco.mjtJoint.mjJNT_SLIDE:
                continue
            along = float(g @ xaxis[j])
            if abs(along) > CONSTANT_FORCE_RTOL * gnorm:
                raise UnsupportedModelError(
                    f"gravity {tuple(g.tolist())} has a component {along:.6g} m/s^2 along slide joint "
                    f"{_joint_name(model, j)!r}: set gravity perpendicular to the slides, or to 0"
                )
    total_mass = float(np.sum(model.body_mass))
    tol = CONSTANT_FORCE_RTOL * (float(np.max(np.abs(K), initial=0.0)) + gnorm * total_mass)
    worst = int(np.argmax(np.abs(f0)))
    if abs(f0[worst]) > tol:
        j = int(model.dof_jntid[worst])
        raise UnsupportedModelError(
            f"a constant force {f0[worst]:.6g} acts along joint {_joint_name(model, j)!r} at qpos0 "
            "(gravity or a pre-loaded spring): qpos0 must be an equilibrium, "
            "set springref/springlength to the rest configuration"
        )


def _moment_row(model: mujoco.MjModel, data: mujoco.MjData, a: int) -> np.ndarray:
    """Dense moment arm (d length / d q, gear included) of actuator ``a`` from MuJoCo 4's CSR layout.

    ``data``: an ``MjData``, or a batch's rows of models sharing its pattern (``actuator_moment`` (k, nJmom),
    the pattern of one): then (k, nv), each row the answer for its model.
    """
    o = int(model.actuator_outadr[a])
    start, nnz = int(data.moment_rowadr[o]), int(data.moment_rownnz[o])
    values = data.actuator_moment
    row = np.zeros(np.shape(values)[:-1] + (model.nv,))
    row[..., data.moment_colind[start : start + nnz]] = values[..., start : start + nnz]
    return row


def _tendon_row(model: mujoco.MjModel, data: mujoco.MjData, t: int) -> np.ndarray:
    """Dense Jacobian of tendon ``t``'s length from MuJoCo 4's CSR ``ten_J`` (pattern in the model; stacked
    ``ten_J`` (k, nJten) gives (k, nv), as in :func:`_moment_row`)."""
    start, nnz = int(model.ten_J_rowadr[t]), int(model.ten_J_rownnz[t])
    values = data.ten_J
    row = np.zeros(np.shape(values)[:-1] + (model.nv,))
    row[..., model.ten_J_colind[start : start + nnz]] = values[..., start : start + nnz]
    return row


def _sensor_row(model: mujoco.MjModel, data: mujoco.MjData, s: int) -> np.ndarray:
    """The sensor's c (stacked as in :func:`_moment_row` when ``data`` is a batch's rows)."""
    stype = int(model.sensor_type[s])
    obj = int(model.sensor_objid[s])
    if stype == mujoco.mjtSensor.mjSENS_JOINTPOS:
        row = np.zeros(np.shape(data.ten_J)[:-1] + (model.nv,))
        row[..., int(model.jnt_dofadr[obj])] = 1.0
        return row
    if stype == mujoco.mjtSensor.mjSENS_TENDONPOS:
        return _tendon_row(model, data, obj)
    return _moment_row(model, data, obj)  # actuatorpos: actuator length = gear * transmission length


#: One scratch ``MjData`` per thread, reused for the next model of the same layout.
_SCRATCH = threading.local()
def _scratch_data(model: mujoco.MjModel) -> mujoco.MjData:
    """An ``MjData`` for ``model`` in the state ``mujoco.MjData(model)`` starts in, reused when it can be.

    A fresh ``MjData`` and its first ``mj_forward`` cost about 0.9 ms (the
    Python wrapper's views and the first touch of its arena), more than the
    rest of a small model's linearisation; ``mj_resetData`` costs 3 us. The
    data of a model with the same sizes has the same layout (the sparsity
    patterns of M and of the tendon Jacobians live in the model, the others
    are rebuilt by every ``mj_forward``; MuJoCo's batch runs models of one
    layout on one data the same way), and ``mj_resetData(model, data)`` writes
    every state field from ``model`` as ``mj_makeData`` does: the
    linearisation is bit-identical to one on a fresh ``MjData``
    (``reuse_data=False``, tested). One per thread: a data is never shared
    between threads.
    """
    key = _layout(model)
    held = getattr(_SCRATCH, "held", None)
    if held is not None and held[0] == key:
        data = held[1]
        mujoco.mj_resetData(model, data)
        return data
    data = mujoco.MjData(model)
    _SCRATCH.held = (key, data)
    return data


def _linearize(model: mujoco.MjModel, actuator: str | None, sensor: str | None, *,
               reuse_data: bool = True) -> Linearization:
    """The linearisation; ``reuse_data=False`` is the twin on a fresh ``MjData`` (see :func:`_scratch_data`)."""
    if not isinstance(model, mujoco.MjModel):
        raise ModelError(
            f"expected a compiled mujoco.MjModel, got {type(model).__name__}: use physzeros.physics.mjcf.load_model"
        )
    sel = select(model, actuator=actuator, sensor=sensor)
    _check_structure(model)
    _check_masses(model)
    _check_actuators(model, sel.actuator_id)
    _check_sensor(model, sel.sensor_id, sel.sensor)
    reasons = _structural_nonlinearities(model)

    data = _scratch_data(model) if reuse_data else mujoco.MjData(model)
    q0 = np.array(model.qpos0, dtype=float)
    data.ctrl[:] = 0.0
    K, f0, linear_fd, asym = _stiffness(model, data, q0)
    if data.ncon:
        c0 = data.contact[0]
        n1 = _name(model, mujoco.mjtObj.mjOBJ_GEOM, int(c0.geom[0]), "geom")
        n2 = _name(model, mujoco.mjtObj.mjOBJ_GEOM, int(c0.geom[1]), "geom")
        raise UnsupportedModelError(
            f"{data.ncon} contact(s) are active at qpos0 (first: geoms {n1!r} and {n2!r}): "
            "contacts are not supported, separate the geoms or set contype/conaffinity to 0"
        )
    M = _mass_matrix(model, data)
    _check_constant_force(model, data.xaxis, f0, K)
    C = _damping(model, data, q0)
    if not linear_fd:
        reasons.append("the passive forces are not linear in q")
    linear = not reasons
    note = _note(model, reasons)
    b = _moment_row(model, data, sel.actuator_id) * float(model.actuator_gainprm[sel.actuator_id, 0])
    c = _sensor_row(model, data, sel.sensor_id)
    if not np.any(c):
        raise UnsupportedModelError(f"sensor {sel.sensor!r} does not move with any DoF at qpos0: its c is zero")
    if not np.any(b):
        raise UnsupportedModelError(f"actuator {sel.actuator!r} moves no DoF at qpos0: its b is zero")
    dofs = tuple(_joint_name(model, int(model.dof_jntid[i])) for i in range(model.nv))
    return Linearization(
        M=M,
        K=K,
        b=b,
        c=c,
        actuator=sel.actuator,
        sensor=sel.sensor,
        linear=linear,
        note=note,
        qpos0=q0,
        dofs=dofs,
        stiffness_asymmetry=asym,
        C=C,
    )


# ------------------------------------------------------- many models at once
#: The disable and enable bits the batched linearisation leaves to the one-model path: actuation and sensors
#: off are refusals (their messages come from there); a batch keeps one data per thread, which sleeping islands
#: and IPC forbid.
_BATCH_ENABLE_BITS = int(mujoco.mjtEnableBit.mjENBL_SLEEP) | int(mujoco.mjtEnableBit.mjENBL_IPC)


def linearize_many(models, *, actuator: str | None = None, sensor: str | None = None) -> list:
    """:func:`_linearize` of each model (no warning issued): one :class:`Linearization` or the
    :class:`~physzeros.errors.PhyszerosError` that model's linearisation raises, per model, in order.

    Models of one layout (:func:`_layout`) are linearised together: the checks
    read each field once for all of them, and the central differences of
    every model are one ``mujoco.batch`` forward pass (each simulation its own
    state on its own model: MuJoCo's ``mj_forward``, bit-identical to a loop).
    A model whose checks are not all clear by those stacked tests (any
    refusal, a damped tendon, a contact, an equilibrium that is not one...),
    or a group the batch cannot run, goes through :func:`_linearize` itself, so
    that every refusal is that function's, word for word. The same bits as
    :func:`_linearize` one by one (the twin; tested).
    """
    from physzeros.errors import PhyszerosError

    models = list(models)
    out = _linearize_batched(models, actuator, sensor)
    for i, lin in enumerate(out):
        if lin is None:  # the one-model path: its refusal, or its answer where the batch left the model
            try:
                out[i] = _linearize(models[i], actuator, sensor)
            except PhyszerosError as exc:
                out[i] = exc
    return out


#: The most output numbers (float64) one batched linearisation binds (2^22: 32 MiB); larger groups go in blocks.
BATCH_FLOATS = 1 << 22


def _linearize_batched(models, actuator, sensor) -> list:
    """The batched part of :func:`linearize_many`: a Linearization per model, or None where the one-model path
    must answer (a refusal, or what the batch does not cover)."""
    out: list = [None] * len(models)
    groups: dict = {}
    for i, m in enumerate(models):
        if isinstance(m, mujoco.MjModel):
            groups.setdefault(_layout(m), []).append(i)
    for idx in groups.values():
        m0 = models[idx[0]]
        P = 1 + 6 * m0.nv  # the states of one model's differences (_linearize_group)
        per_state = 2 * m0.nv + m0.nM + 2 * m0.nJmom + 2 * m0.nu + m0.nJten + 3 * m0.njnt + 1  # its outputs
        block = max(1, min(len(idx), BATCH_FLOATS // (P * per_state)))
        for start in range(0, len(idx), block):  # at most BATCH_FLOATS outputs at once (a long chain's M is big)
            part = idx[start : start + block]
            for i, lin in zip(part, _linearize_group([models[i] for i in part], actuator, sensor)):
                out[i] = lin
    return out


def _rows(ms, name: str) -> np.ndarray:
    """Field ``name`` of each model, stacked (k, ...); the models share one layout."""
    return np.array([getattr(m, name) for m in ms])


def _any_row(a: np.ndarray) -> np.ndarray:
    """(k,) bool: any entry of each model's row (of a stack :func:`_rows` made) is true."""
    return np.asarray(a.reshape(len(a), -1).any(axis=1))


def _clear(ms, sels) -> np.ndarray:
    """(k,) bool: the models :func:`_check_structure`, :func:`_check_masses`, :func:`_check_actuators` and
    :func:`_check_sensor` pass, by the same tests on stacked fields (False sends a model to the one-model path,
    whose checks then say what is wrong)."""
    k = len(ms)
    bad = np.zeros(k, dtype=bool)
    opts = [m.opt for m in ms]  # (each m.opt a new wrapper: read once)
    flags = np.array([o.disableflags for o in opts])
    enable = np.array([o.enableflags for o in opts])
    bad |= (flags & int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)) != 0
    bad |= (flags & int(mujoco.mjtDisableBit.mjDSBL_SENSOR)) != 0
    bad |= (enable & _BATCH_ENABLE_BITS) != 0
    m0 = ms[0]
    if m0.nv == 0 or m0.nq != m0.nv or m0.neq or m0.nflex or m0.nplugin:
        # (inactive equalities could pass: the one-model path decides them)
        return np.zeros(k, dtype=bool)
    # _check_structure
    jtype = _rows(ms, "jnt_type")
    bad |= _any_row((jtype == mujoco.mjtJoint.mjJNT_FREE) | (jtype == mujoco.mjtJoint.mjJNT_BALL))
    bad |= _any_row(_rows(ms, "jnt_limited") != 0)
    bad |= _any_row(_rows(ms, "dof_damping") < 0.0) | _any_row(_rows(ms, "dof_dampingpoly") != 0.0)
    bad |= _any_row(_rows(ms, "dof_frictionloss") != 0.0)
    if m0.ntendon:
        bad |= _any_row(_rows(ms, "tendon_damping") < 0.0) | _any_row(_rows(ms, "tendon_dampingpoly") != 0.0)
        bad |= _any_row(_rows(ms, "tendon_frictionloss") != 0.0) | _any_row(_rows(ms, "tendon_limited") != 0)
        bad |= _any_row(_rows(ms, "tendon_armature") != 0.0)
    bad |= np.array([o.viscosity != 0.0 or o.density != 0.0 for o in opts])
    # _check_masses
    moving = _rows(ms, "body_weldid")[:, 1:] != 0
    mass, inertia = _rows(ms, "body_mass")[:, 1:], _rows(ms, "body_inertia")[:, 1:]
    joint = _rows(ms, "body_jntnum")[:, 1:] > 0
    bad_body = ~np.isfinite(mass) | (mass < 0.0) | (joint & (mass <= 0.0))
    bad_body |= ~np.all(np.isfinite(inertia), axis=-1) | np.any(inertia < 0.0, axis=-1)
    bad |= _any_row(moving & bad_body)
    # _check_actuators: every actuator, then the selected one
    biastype = _rows(ms, "actuator_biastype")
    bad |= _any_row((biastype != mujoco.mjtBias.mjBIAS_NONE) & np.any(_rows(ms, "actuator_biasprm") != 0.0, axis=-1))
    bad |= _any_row(_rows(ms, "actuator_damping") != 0.0) | _any_row(_rows(ms, "actuator_dampingpoly") != 0.0)
    bad |= _any_row(_rows(ms, "actuator_armature") != 0.0) | _any_row(_rows(ms, "actuator_delay") != 0.0)
    bad |= _any_row(_rows(ms, "actuator_history")[:, :, 0] > 0)
    r, a = np.arange(k), np.array([s.actuator_id for s in sels])
    bad |= (_rows(ms, "actuator_ctrlnum")[r, a] != 1) | (_rows(ms, "actuator_outnum")[r, a] != 1)
    bad |= _rows(ms, "actuator_dyntype")[r, a] != mujoco.mjtDyn.mjDYN_NONE
    bad |= _rows(ms, "actuator_gaintype")[r, a] != mujoco.mjtGain.mjGAIN_FIXED
    gain = _rows(ms, "actuator_gainprm")[r, a, 0]
    bad |= (gain == 0.0) | ~np.isfinite(gain)
    bad |= ~np.isin(_rows(ms, "actuator_trntype")[r, a], [int(t) for t in _OK_TRANSMISSIONS])
    # _check_sensor, of the selected sensor
    s = np.array([x.sensor_id for x in sels])
    bad |= ~np.isin(_rows(ms, "sensor_type")[r, s], [int(t) for t in _OK_SENSORS])
    bad |= _rows(ms, "sensor_noise")[r, s] != 0.0
    bad |= (_rows(ms, "sensor_delay")[r, s] != 0.0) | (_rows(ms, "sensor_history")[r, s, 0] > 0)
    bad |= _rows(ms, "sensor_interval")[r, s, 0] != 0.0
    return ~bad


def _nonlinear_springs(ms) -> np.ndarray:
    """(k,) bool: the models :func:`_structural_nonlinearities` may name a spring of (False: it names none)."""
    out = _any_row(_rows(ms, "jnt_stiffnesspoly") != 0.0) | _any_row(_rows(ms, "jnt_springyield") > 0.0)
    if ms[0].ntendon:
        out |= _any_row(_rows(ms, "tendon_stiffnesspoly") != 0.0) | _any_row(_rows(ms, "tendon_springyield") > 0.0)
        spring = _rows(ms, "tendon_lengthspring")
        out |= _any_row((_rows(ms, "tendon_stiffness") != 0.0) & (spring[:, :, 0] != spring[:, :, 1]))
    return out


class _Row:
    """A batch's outputs read as :func:`_moment_row` and :func:`_tendon_row` read an MjData: one simulation's
    (``sim`` an int), or the stacked values of several whose patterns are one (``sim`` an index array; the
    pattern taken from the first)."""

    __slots__ = ("actuator_moment", "moment_rowadr", "moment_rownnz", "moment_colind", "ten_J")

    def __init__(self, out: dict, sim):
        first = sim if np.ndim(sim) == 0 else sim[0]
        for name in ("moment_rowadr", "moment_rownnz", "moment_colind"):
            setattr(self, name, out[name][first])
        self.actuator_moment, self.ten_J = out["actuator_moment"][sim], out["ten_J"][sim]


def _one_pattern(arrays) -> bool:
    """Whether each stacked array's rows are all its first row."""
    return all(np.array_equal(a, np.broadcast_to(a[:1], a.shape)) for a in arrays)


#: The model fields that place :func:`_moment_row`'s, :func:`_sensor_row`'s and :func:`_dense_inertia`'s entries.
_PATTERN_FIELDS = ("actuator_outadr", "sensor_type", "sensor_objid", "jnt_dofadr", "ten_J_rowadr", "ten_J_rownnz",
                   "ten_J_colind", "M_rowadr", "M_rownnz", "M_colind")


def _dense_inertia(model: mujoco.MjModel, values: np.ndarray) -> np.ndarray:
    """``mj_fullM``: the dense inertia from MuJoCo 4's CSR ``M`` (its pattern in the model), both triangles;
    stacked ``values`` (k, nM) of models of this pattern give (k, nv, nv)."""
    nv = model.nv
    rownnz, rowadr = model.M_rownnz, model.M_rowadr
    rows = np.repeat(np.arange(nv), rownnz)
    at = np.concatenate([np.arange(a, a + n) for a, n in zip(rowadr.tolist(), rownnz.tolist())])
    cols = model.M_colind[at]
    M = np.zeros(np.shape(values)[:-1] + (nv, nv))
    M[..., rows, cols] = values[..., at]
    M[..., cols, rows] = values[..., at]
    return M


def _linearize_group(ms, actuator, sensor) -> list:
    """:func:`linearize_many` of models of one layout: a Linearization per model, or None where the one-model
    path must answer (a refusal, or what this path does not cover)."""
    from physzeros.errors import PhyszerosError

    k = len(ms)
    out: list = [None] * k
    sels: list = []
    for m in ms:
        try:
            sels.append(select(m, actuator=actuator, sensor=sensor))
        except PhyszerosError:
            sels.append(None)  # the one-model path raises it
    chosen = [i for i, sel in enumerate(sels) if sel is not None]
    if not chosen:
        return out
    clear = _clear([ms[i] for i in chosen], [sels[i] for i in chosen])
    idx = np.array(chosen, dtype=int)[clear]
    if not idx.size:
        return out
    ms = [ms[i] for i in idx]
    sels = [sels[i] for i in idx]
    k, n = len(ms), ms[0].nv
    h = FD_STEP
    # the states: qpos0 at rest; qpos0 -+ h and -+ h/2 along each DoF; qvel = +-h along each DoF (as _stiffness
    # and _damping write them: the same arithmetic on the same numbers)
    P = 1 + 6 * n
    Q0 = np.array([np.array(m.qpos0, dtype=float) for m in ms])
    Q = np.repeat(Q0[:, None, :], P, axis=1)
    V = np.zeros((k, P, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        Q[:, 1 + 4 * j] = Q0 + h * e
        Q[:, 2 + 4 * j] = Q0 - h * e
        Q[:, 3 + 4 * j] = Q0 + 0.5 * h * e
        Q[:, 4 + 4 * j] = Q0 - 0.5 * h * e
        for s, sgn in enumerate((1.0, -1.0)):
            V[:, 1 + 4 * n + 2 * j + s, j] = sgn * h
    names = ("qfrc_passive", "qfrc_bias", "ncon", "M", "actuator_moment", "moment_rowadr", "moment_rownnz",
             "moment_colind", "ten_J", "xaxis")
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            b = new_batch(ms[0], k * P, 1)
            b.set_models([m for m in ms for _ in range(P)])
            outs = {name: b.bind(name) for name in names}
            # each model's state as mj_resetData leaves it (ctrl, act, mocap ... of its own), then q and qdot
            data = _scratch_data(ms[0])
            states = np.empty((k, b.nstate))
            for i, m in enumerate(ms):
                mujoco.mj_resetData(m, data)
                mujoco.mj_getState(m, data, states[i], spec)
            b.state[:] = np.repeat(states, P, axis=0)
            b.bind("qpos")[:] = Q.reshape(k * P, n)
            b.bind("qvel")[:] = V.reshape(k * P, n)
            b.forward()
        except (ValueError, RuntimeError):  # a layout or a callback the batch refuses: the one-model path
            return out
    if caught or np.any(b.warning):  # MuJoCo warned: the one-model path, which warns as it always has
        return out
    F = (outs["qfrc_passive"] - outs["qfrc_bias"]).reshape(k, P, n)
    f0 = F[:, 0]
    fd = F[:, 1 : 1 + 4 * n].reshape(k, n, 4, n).swapaxes(1, 2)
    K, linear_fd, asym = _stiffness_of(f0, fd)
    Fv = F[:, 1 + 4 * n :].reshape(k, n, 2, n)
    C = np.swapaxes(-(Fv[:, :, 0] - Fv[:, :, 1]) / (2.0 * h), 1, 2)
    at0 = np.arange(k) * P  # each model's simulation at qpos0
    keep = outs["ncon"][at0] == 0  # else the refusal of an active contact
    # one sparsity pattern for all (the common case): M, b and c read for the stack at once, else model by model
    shared = _one_pattern([outs[name][at0] for name in ("moment_rowadr", "moment_rownnz", "moment_colind")]
                          + [_rows(ms, name) for name in _PATTERN_FIELDS]) and len({(s.actuator_id, s.sensor_id)
                                                                                    for s in sels}) == 1
    # the inertia: each model's CSR M densified as mj_fullM does, the stack checked at once (one by one if not)
    if shared:
        M = _dense_inertia(ms[0], outs["M"][at0])
    else:
        M = np.stack([_dense_inertia(m, outs["M"][sim]) for m, sim in zip(ms, at0)])
    try:
        M = _checked_mass(M)
    except PhyszerosError:
        for i in range(k):
            try:
                M[i] = _checked_mass(M[i])
            except PhyszerosError:
                keep[i] = False
    # qpos0 an equilibrium: trivially where no gravity acts and no force at all (else the check itself)
    opts = [m.opt for m in ms]
    gravity = np.array([o.gravity for o in opts])
    off = (np.array([o.disableflags for o in opts]) & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)) != 0
    still = (off | np.all(gravity == 0.0, axis=1)) & np.all(f0 == 0.0, axis=1)
    rows = [_Row(outs, sim) for sim in at0]
    for i in np.flatnonzero(keep & ~still).tolist():
        try:
            _check_constant_force(ms[i], outs["xaxis"][at0[i]], f0[i], K[i])
        except PhyszerosError:
            keep[i] = False
    try:
        Cm = _dampings_of(ms, rows, C)
    except PhyszerosError:  # pragma: no cover - a MuJoCo change: the one-model path says so
        return out
    springs = _nonlinear_springs(ms)
    if shared:
        stack, a = _Row(outs, at0), sels[0].actuator_id
        gains = np.array([float(m.actuator_gainprm[a, 0]) for m in ms])
        B = _moment_row(ms[0], stack, a) * gains[:, None]
        Cs = _sensor_row(ms[0], stack, sels[0].sensor_id)
    else:
        B = np.array([_moment_row(m, row, s.actuator_id) * float(m.actuator_gainprm[s.actuator_id, 0])
                      for m, row, s in zip(ms, rows, sels)])
        Cs = np.array([_sensor_row(m, row, s.sensor_id) for m, row, s in zip(ms, rows, sels)])
    keep &= np.any(B != 0, axis=1) & np.any(Cs != 0, axis=1)  # else the refusal of a zero b or c
    stacks = (M, K, B, Cs, Q0, Cm)
    if all(type(a) is np.ndarray and a.base is None and a.dtype == np.float64 for a in stacks):
        for a in stacks:  # each model's rows are then stored as they are (Linearization._trusted)
            a.flags.writeable = False
    make = Linearization._trusted if TRUSTED_ROWS else Linearization
    linear_rows, asym_rows, spring_rows = linear_fd.tolist(), asym.tolist(), springs.tolist()
    for i in np.flatnonzero(keep).tolist():
        m, sel = ms[i], sels[i]
        reasons = _structural_nonlinearities(m) if spring_rows[i] else []
        if not linear_rows[i]:
            reasons.append("the passive forces are not linear in q")
        note = _note(m, reasons)
        out[int(idx[i])] = make(
            M=M[i], K=K[i], b=B[i], c=Cs[i], actuator=sel.actuator, sensor=sel.sensor, linear=not reasons,
            note=note, qpos0=Q0[i], dofs=tuple([_joint_name(m, j) for j in m.dof_jntid.tolist()]),
            stiffness_asymmetry=asym_rows[i], C=Cm[i])
    return out


#: Whether :func:`linearize_many`'s batch stores its stacks' rows as they are (:meth:`Linearization._trusted`);
#: False: each through the constructor's read-only copy, the twin.
TRUSTED_ROWS = True


def linearize(model: mujoco.MjModel, *, actuator: str | None = None, sensor: str | None = None) -> Linearization:
    r"""The linear model :math:`(M, K, b, c)` of one actuator/sensor pair, through MuJoCo.

    Parameters
    ----------
    model : mujoco.MjModel
        Compiled model (:func:`physzeros.physics.mjcf.load_model`).
    actuator, sensor : str or None
        Names; None requires the model to have exactly one.

    Returns
    -------
    Linearization

    Raises
    ------
    SelectionError
        No actuator or sensor, several without a name, an unknown name.
    UnsupportedModelError
        Free or ball joints; joint or tendon limits; equality constraints;
        negative or polynomial damping, friction loss (joints, tendons),
        actuator damping, fluid forces;
        tendon or actuator armature; an actuator that is not a pure force
        (activation dynamics, non-fixed gain, a bias such as a position or
        velocity servo, delay), or a non joint/tendon transmission; a sensor
        that is not a displacement (jointpos, tendonpos, actuatorpos), or has
        noise, delay or an interval; gravity along a slide, or any constant
        force at ``qpos0``; contacts active at ``qpos0``; flexes, plugins.
    ModelError
        Not an ``MjModel``; no DoF; a moving body with a non-positive or
        non-finite mass; a mass matrix that is not positive definite.

    Warns
    -----
    LinearizationWarning
        The passive forces are not exactly linear (polynomial, plastic or
        dead-band springs, geometric nonlinearity, gravity on a hinge), or
        geoms could collide later: ``note`` says what was assumed.

    Notes
    -----
    Control and force ranges are accepted: the model is linear inside them.
    Gravity perpendicular to every slide is accepted; on hinges its
    stiffness enters K (a hanging pendulum), linearised.
    """
    lin = _linearize(model, actuator, sensor)
    if lin.note is not None:
        warnings.warn(lin.note, LinearizationWarning, stacklevel=2)
    return lin


def analyze_model(model: mujoco.MjModel, *, actuator: str | None = None, sensor: str | None = None):
    """The :class:`~physzeros.algebra.modal.ModalModel` of :func:`linearize`'s matrices.

    Same parameters, errors and warnings as :func:`linearize`.

    Returns
    -------
    ModalModel
        All modes, cancelled ones included (``.minimal()`` drops them).
    """
    lin = _linearize(model, actuator, sensor)
    if lin.damped:
        raise UnsupportedModelError(
            "the model is damped and a ModalModel is undamped: use physzeros.physics.analysis.analyze_mjmodel "
            "(its .damped holds the damped poles and zeros)"
        )
    if lin.note is not None:
        warnings.warn(lin.note, LinearizationWarning, stacklevel=2)
    return ModalModel.from_matrices(lin.M, lin.K, lin.b, lin.c)


def _note(model: mujoco.MjModel, reasons: list[str]) -> str | None:
    """A linearisation's note (both paths: :func:`_linearize`, :func:`linearize_many`): why it holds only
    about qpos0 (``reasons``), and while no contact acts; None when neither."""
    notes = []
    if reasons:
        notes.append("linearised about qpos0: " + "; ".join(reasons))
    contact = _possible_contacts(model)
    if contact is not None:
        notes.append(f"valid only while no contact acts: {contact}")
    return ". ".join(notes) if notes else None
