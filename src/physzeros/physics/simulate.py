"""Force -> displacement responses of MuJoCo models, one or many at a time.

A simulated experiment starts from ``qpos0`` at rest, holds the force ``u[k]``
on one actuator over step ``k`` and samples one displacement sensor before
every step. The record's ``y`` is the displacement *from rest*: the sensor's
reading minus its reading at ``qpos0`` before any force (:func:`rest_reading`).
A sensor that reads non-zero at rest (a jointpos of a joint with ``ref``, the
length of a spatial tendon, an actuatorpos on one) thus gives ``y[0] = 0``
like any other, which is what the identifier's model of a record from rest
assumes; for the usual sensors, which read 0 at rest, nothing changes. The result is a :class:`Response`, the one record type the
identifier reads, whatever produced it (this module, a CSV from a test rig).

Timing convention (the contract the identifier relies on)
---------------------------------------------------------
For ``k = 0 .. n-1``, with ``t_k = k dt``::

    ctrl[actuator] = u[k]      # held over [t_k, t_k + dt)
    y[k] = sensor(x_k) - sensor(x_0)   # x_k: the state at t_k, BEFORE step k
    x_{k+1} = Phi(x_k, u[k])   # one mj_step with the model's integrator

so ``y[0] = 0`` is the sensor at the initial state (less itself) and ``y[k]`` depends on
``u[0] .. u[k-1]`` only. This is what MuJoCo gives: ``mj_step`` evaluates the
sensors in its ``mj_forward`` stage, before it integrates, so after the step
``sensordata`` still describes the pre-step state (and ``mujoco.rollout``
records it in that same slot, one sample behind its ``state``).

Functions
---------
simulate          one response (``mujoco.rollout``; bit-identical to a mj_step loop)
simulate_many     many responses of one model, per-simulation inputs, masses, stiffnesses
simulate_models   many responses of models of equal sizes (e.g. one generator, other numbers)
rest_reading      the sensor at qpos0 before any force (what y is relative to)
linear_by_construction  whether the equations of motion are linear at any amplitude
length_scales     the model's own length scale per DoF (m, or 1 rad for a hinge)
coordinate_scale  the size of the absolute coordinates a sensor reading is computed from
make_input        an input signal by name (default ``"pulse"``)     } from physzeros.physics.signals,
default_duration  3 periods of the slowest flexible mode, in s     } re-exported here
default_steps     the same, in steps                                }
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from mujoco import rollout as mj_rollout

from physzeros.algebra.integrators import SIMULATED
from physzeros.errors import InputError, ModelError, UnsupportedModelError
from physzeros.physics.build import MJ_INTEGRATORS, integrator_name
from physzeros.records import Response
from physzeros.physics.mjcf import Selection, new_batch, select
from physzeros.physics.signals import (  # re-exported: an experiment is designed here too
    DEFAULT_INPUT,
    DEFAULT_PERIODS,
    INPUT_KINDS,
    default_duration,
    default_steps,
    make_input,
)

__all__ = [
    "INPUT_KINDS",
    "DEFAULT_INPUT",
    "DEFAULT_PERIODS",
    "simulate",
    "simulate_many",
    "simulate_models",
    "rest_reading",
    "linear_by_construction",
    "linear_by_construction_many",
    "length_scales",
    "coordinate_scale",
    "Geometry",
    "geometry",
    "force_limit",
    "make_input",
    "default_duration",
    "default_steps",
]

_BAD_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


# --------------------------------------------------------------------------- model preparation


def _check_model(model: mujoco.MjModel) -> None:
    if not isinstance(model, mujoco.MjModel):
        raise InputError(f"model must be a mujoco.MjModel, got {type(model).__name__}")


def _model_name(model: mujoco.MjModel) -> str:
    raw = bytes(model.names)
    return raw[: raw.find(b"\0")].decode() if raw else ""


def _integrator_name(model: mujoco.MjModel) -> str:
    name = integrator_name(model)
    if name is not None:
        return name
    kind = mujoco.mjtIntegrator(model.opt.integrator).name
    raise UnsupportedModelError(
        f"model integrator {kind} has no closed-form one-step map: give integrator= one of {', '.join(SIMULATED)}"
    )


def _prepare(model: mujoco.MjModel, integrator: str | None, timestep: float | None, *,
             into=None, constraint_free: bool | None = None) -> mujoco.MjModel:
    """A copy of the model to run, with the overrides (the caller's is never mutated).

    ``into``: a function that writes the model into a scratch model of its
    layout and returns that (:func:`simulate_models`' reuse), instead of
    ``copy.copy``; everything else is the same. ``constraint_free``:
    :func:`_constraint_free` of the model, when the caller read it already
    (:func:`_constraint_free_many`; the overrides do not change it).
    """
    _check_model(model)
    if integrator is not None and integrator not in MJ_INTEGRATORS:
        raise InputError(f"integrator = {integrator!r} is not known: choose one of {', '.join(SIMULATED)}")
    if timestep is not None:
        try:
            h = float(timestep)
        except (TypeError, ValueError):
            raise InputError(f"timestep must be a number of seconds, got {timestep!r}") from None
        if not (math.isfinite(h) and h > 0):
            raise InputError(f"timestep = {timestep!r} is out of range: it must be a finite number > 0 (s)")
    m = copy.copy(model) if into is None else into(model)
    if integrator is not None:
        m.opt.integrator = MJ_INTEGRATORS[integrator]
    if timestep is not None:
        m.opt.timestep = h
    _integrator_name(m)
    if _constraint_free(m) if constraint_free is None else constraint_free:
        # Nothing can create a constraint row, so the constraint stage only
        # copies qacc_smooth to qacc: skipping it changes no bit (tested) and
        # saves ~15% of a step.
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return m


def _constraint_free(model: mujoco.MjModel) -> bool:
    """Whether no constraint can ever become active (conservative)."""
    if model.neq or model.nflex or model.npair:
        return False
    if np.any(model.jnt_limited) or np.any(model.tendon_limited):
        return False
    if np.any(model.dof_frictionloss) or np.any(model.tendon_frictionloss):
        return False
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        return True
    # two geoms collide only if contype_i & conaffinity_j or contype_j & conaffinity_i
    contype = int(np.bitwise_or.reduce(model.geom_contype)) if model.ngeom else 0
    conaffinity = int(np.bitwise_or.reduce(model.geom_conaffinity)) if model.ngeom else 0
    return (contype & conaffinity) == 0


#: The sizes :func:`_constraint_free_many` needs equal across its models to read their fields stacked.
_CONSTRAINT_SIZES = ("neq", "nflex", "npair", "ngeom", "njnt", "ntendon", "nv")


def _constraint_free_many(models) -> list[bool]:
    """``[_constraint_free(m) for m in models]`` (its twin, tested), each field read for all models at once
    (:func:`_stacked`); models of other sizes than the first's are each asked :func:`_constraint_free`."""
    m0 = models[0]
    sizes = [getattr(m0, name) for name in _CONSTRAINT_SIZES]
    if any([getattr(m, name) for name in _CONSTRAINT_SIZES] != sizes for m in models):
        return [_constraint_free(m) for m in models]
    k = len(models)
    if m0.neq or m0.nflex or m0.npair:
        return [False] * k

    def rows_any(name):
        return _stacked(models, name).reshape(k, -1).any(axis=1)

    free = ~(rows_any("jnt_limited") | rows_any("tendon_limited") | rows_any("dof_frictionloss")
             | rows_any("tendon_frictionloss"))
    off = (np.array([m.opt.disableflags for m in models]) & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)) != 0
    if m0.ngeom:  # two geoms collide only if contype_i & conaffinity_j or contype_j & conaffinity_i
        contype = np.bitwise_or.reduce(_stacked(models, "geom_contype"), axis=1)
        conaffinity = np.bitwise_or.reduce(_stacked(models, "geom_conaffinity"), axis=1)
        off |= (contype & conaffinity) == 0
    else:
        off[:] = True
    return (free & off).tolist()


#: Whether :func:`simulate_models` reads its models' constraint test stacked (:func:`_constraint_free_many`);
#: False: each model's own :func:`_constraint_free`, the twin.
CONSTRAINT_FREE_MANY = True


def _sensor_adr(model: mujoco.MjModel, sel: Selection) -> int:
    if model.sensor_dim[sel.sensor_id] != 1:
        raise UnsupportedModelError(
            f"sensor {sel.sensor!r} has dimension {model.sensor_dim[sel.sensor_id]}: "
            "a displacement sensor must be scalar (tendonpos, jointpos, ...)"
        )
    return int(model.sensor_adr[sel.sensor_id])


def _check_u(u: np.ndarray, ndim: int, name: str = "u") -> np.ndarray:
    shape = "(n_steps,)" if ndim == 1 else "(nsim, n_steps)"
    try:
        a = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric array of shape {shape}, got {type(u).__name__}") from None
    if a.ndim != ndim or 0 in a.shape:
        raise InputError(f"{name} must have shape {shape} with no empty axis, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} contains non-finite values: every force must be finite")
    return a


def _check_inputs(u) -> np.ndarray | list[np.ndarray]:
    """``u`` checked: a (nsim, n_steps) float64 array, or a list of 1-D float64 rows of their own lengths.

    A list or tuple of 1-D inputs whose lengths differ is kept ragged (each
    row checked as ``u[i]``); anything else is checked as one (nsim, n_steps)
    array, with the words it always had.
    """
    if (isinstance(u, (list, tuple)) and len(u) > 1 and all(np.ndim(r) == 1 for r in u)
            and len({len(r) for r in u}) > 1):
        return [_check_u(r, 1, name=f"u[{i}]") for i, r in enumerate(u)]
    return _check_u(u, 2)


def _check_ctrlrange(model: mujoco.MjModel, sel: Selection, u: np.ndarray, span=None) -> None:
    """MuJoCo would clamp the control or the actuator force silently; then Response.u would lie.
    ``span``: ``(u.min(), u.max())`` as floats, when the caller has them (:func:`_spans`)."""
    i = sel.actuator_id
    clamp_off = model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL
    umin, umax = (float(u.min()), float(u.max())) if span is None else span
    if model.actuator_ctrllimited[i] and not clamp_off:
        lo, hi = (float(x) for x in model.actuator_ctrlrange[i])
        if umin < lo or umax > hi:
            raise InputError(
                f"u spans [{umin:g}, {umax:g}] but actuator {sel.actuator!r} has ctrlrange "
                f"[{lo:g}, {hi:g}]: MuJoCo would clamp it; lower the amplitude (--amplitude) or widen ctrlrange"
            )
    if model.actuator_forcelimited[i]:
        # a pure-force actuator's force is gain * ctrl (linearize refuses any other kind)
        gain = float(model.actuator_gainprm[i, 0])
        fmin, fmax = sorted((gain * umin, gain * umax))
        lo, hi = (float(x) for x in model.actuator_forcerange[i])
        if fmin < lo or fmax > hi:
            raise InputError(
                f"the force spans [{fmin:g}, {fmax:g}] but actuator {sel.actuator!r} has forcerange "
                f"[{lo:g}, {hi:g}]: MuJoCo would clip it; lower the amplitude (--amplitude) or widen forcerange"
            )


def _spans(u2) -> list:
    """``[(float(u.min()), float(u.max())) for u in u2]`` (its twin, tested) of checked inputs (finite: a
    (nsim, n) array or a list of 1-D rows), each row's extremes by one ``minimum.reduceat`` and
    ``maximum.reduceat`` of them all. An extreme that is zero is the row's own ``min()`` or ``max()``: a zero
    of either sign may be the extreme, and which one a reduction finds depends on its order (elsewhere the
    extreme is one value, whatever the order)."""
    rows = list(u2)
    if not rows:
        return []
    starts = np.cumsum([0] + [r.size for r in rows[:-1]])
    flat = np.concatenate(rows)
    lo, hi = np.minimum.reduceat(flat, starts).tolist(), np.maximum.reduceat(flat, starts).tolist()
    return [(float(r.min()) if a == 0.0 else a, float(r.max()) if b == 0.0 else b) for r, a, b in zip(rows, lo, hi)]


#: Whether :func:`simulate_models` takes each input's extremes from one pass over them all (:func:`_spans`);
#: False: each input's own ``min()`` and ``max()`` in :func:`_check_ctrlrange`, the twin.
SPANS_AT_ONCE = True


def force_limit(model: mujoco.MjModel, *, actuator: str | None = None) -> float:
    """The largest ``|u|`` the actuator passes without clamping or clipping (inf when unlimited).

    The smaller of its control range (when MuJoCo clamps controls) and its
    force range over its gain (for a force-limited motor), each taken on the
    side nearer zero, so that both ``+u`` and ``-u`` pass.
    """
    _check_model(model)
    ids = [i for i in range(model.nu)]
    if actuator is None:
        if model.nu != 1:
            raise InputError(f"the model has {model.nu} actuators: name one (actuator=...)")
        i = 0
    else:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)
        if i < 0 and actuator.startswith("actuator") and actuator[8:].isdigit() and int(actuator[8:]) in ids:
            i = int(actuator[8:])  # the name linearize gives an unnamed actuator
        if i < 0:
            raise InputError(f"actuator {actuator!r} is not in the model: give one of its actuators' names")
    out = math.inf
    clamp_off = model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL
    if model.actuator_ctrllimited[i] and not clamp_off:
        out = min(out, min(abs(float(x)) for x in model.actuator_ctrlrange[i]))
    if model.actuator_forcelimited[i]:
        gain = abs(float(model.actuator_gainprm[i, 0]))
        if gain > 0:
            out = min(out, min(abs(float(x)) for x in model.actuator_forcerange[i]) / gain)
    return out


def _control(model: mujoco.MjModel, sel: Selection, u: np.ndarray) -> np.ndarray:
    """(nsim, n, nu) controls: u on the chosen actuator, 0 on the others."""
    u2 = u.reshape(-1, u.shape[-1])
    control = np.zeros((u2.shape[0], u2.shape[1], model.nu))
    control[:, :, sel.actuator_id] = u2
    return control


def _diverged(model: mujoco.MjModel, sel: Selection, which: str) -> ModelError:
    return ModelError(
        f"the simulation {which}diverged (MuJoCo reported bad qpos/qvel/qacc): "
        f"timestep {model.opt.timestep!r} s is too long for integrator {_integrator_name(model)} "
        f"on this model, or the force on {sel.actuator!r} is too large; choose a shorter timestep="
    )


def _response(model: mujoco.MjModel, sel: Selection, u: np.ndarray, y: np.ndarray, kind: str) -> Response:
    dt = float(model.opt.timestep)
    return Response(
        t=np.arange(u.size) * dt,
        u=u,
        y=y,
        dt=dt,
        integrator=_integrator_name(model),
        input_kind=kind,
        actuator=sel.actuator,
        sensor=sel.sensor,
        model=_model_name(model),
    )


def rest_reading(model: mujoco.MjModel, *, actuator: str | None = None, sensor: str | None = None) -> float:
    """The sensor's reading at ``qpos0`` at rest, before any force (m or rad).

    A simulated record's ``y`` is the sensor less this value, so that every
    record starts at ``y[0] = 0``. It is non-zero for a jointpos of a joint
    with ``ref``, the tendonpos of a spatial tendon (its length), an
    actuatorpos on a spatial tendon (gear times that length).

    Parameters
    ----------
    model : mujoco.MjModel
    actuator, sensor : str, optional
        The experiment's pair, as in :func:`simulate`.

    Returns
    -------
    float
    """
    return geometry(model, actuator=actuator, sensor=sensor).rest


def linear_by_construction(model: mujoco.MjModel) -> bool:
    """Whether the model's equations of motion are linear in (q, u) at any amplitude.

    True when every joint is a slide (the bodies never rotate, so the inertia
    and every Jacobian are constant), every tendon is fixed (a linear
    combination of joint positions), every spring's law is linear (no
    polynomial, plastic or dead-band spring), no gravity acts along a slide,
    and no constraint (contact, limit, equality, friction loss) can ever act.
    Such a model responds to ``a u`` with ``a`` times its response to ``u``
    to rounding, whatever ``a``; every other model (hinges, spatial tendons,
    gravity on a pendulum, pretension) is linear only near ``qpos0``.
    """
    _check_model(model)
    if model.njnt == 0 or (model.jnt_type != mujoco.mjtJoint.mjJNT_SLIDE).any():
        return False
    if model.nwrap and (model.wrap_type != mujoco.mjtWrap.mjWRAP_JOINT).any():
        return False
    if model.jnt_stiffnesspoly.any() or model.tendon_stiffnesspoly.any():
        return False
    if (model.jnt_springyield > 0.0).any() or (model.tendon_springyield > 0.0).any():
        return False
    lo, hi = model.tendon_lengthspring[:, 0], model.tendon_lengthspring[:, 1]
    if ((model.tendon_stiffness != 0.0) & (lo != hi)).any():
        return False
    if not np.isin(model.actuator_trntype, (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_TENDON)).all():
        return False
    return _constraint_free(model)


@dataclass(frozen=True)
class Geometry:
    """The sizes of a model at ``qpos0`` that an experiment is designed against.

    Attributes
    ----------
    length_scales : (nv,) ndarray, m (slide DoFs) or rad (hinge DoFs)
        What a displacement of each DoF is small against: 1 rad for a hinge;
        for a slide, the model's smallest length, i.e. the smallest positive
        distance (above 1e-9 m, below which two points are placed together)
        between any two of the world origin, the moving bodies and the sites,
        and the smallest spatial tendon length; 1 m when there is none.
    coordinate_scale : float, m or rad
        ``max(|rest reading|, |qpos0|, |body and site positions|, |tendon
        lengths|)``: the simulation rounds each to ``eps`` of itself, so a
        displacement is known to about ``eps`` times this per step, whatever
        its own size.
    rest : float, m or rad
        The sensor's reading at rest (:func:`rest_reading`).
    """

    length_scales: np.ndarray
    coordinate_scale: float
    rest: float


def geometry(model: mujoco.MjModel, *, actuator: str | None = None, sensor: str | None = None) -> Geometry:
    """The model's :class:`Geometry` at ``qpos0`` (one ``mj_forward``), for the experiment's actuator/sensor pair."""
    _check_model(model)
    sel = select(model, actuator=actuator, sensor=sensor)
    _sensor_adr(model, sel)  # a scalar sensor
    return _geometry(model, sel.sensor_id)


def _rotation(q: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in q / np.linalg.norm(q))
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _positions0(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """World positions of the bodies and the sites at qpos0, from the model's own frames.

    At qpos0 every body sits where the MJCF placed it, so composing the local
    frames (``body_pos``, ``body_quat``, parents before children) gives what
    ``mj_kinematics`` would, without allocating an MjData (a millisecond).
    """
    body_pos, parent = np.asarray(model.body_pos), model.body_parentid
    if np.all(model.body_quat == np.array([1.0, 0.0, 0.0, 0.0])):  # no body rotated: frames only translate
        xpos = np.zeros((model.nbody, 3))
        for b in range(1, model.nbody):
            xpos[b] = xpos[parent[b]] + body_pos[b]
        return xpos, xpos[model.site_bodyid] + model.site_pos
    xpos = np.zeros((model.nbody, 3))
    xmat = np.zeros((model.nbody, 3, 3))
    xmat[0] = np.eye(3)
    for b in range(1, model.nbody):
        p = int(parent[b])
        xpos[b] = xpos[p] + xmat[p] @ body_pos[b]
        xmat[b] = xmat[p] @ _rotation(model.body_quat[b])
    sites = np.array([xpos[int(model.site_bodyid[s])] + xmat[int(model.site_bodyid[s])] @ model.site_pos[s]
                      for s in range(model.nsite)]).reshape(-1, 3)
    return xpos, sites


def _rest_of(model: mujoco.MjModel, sensor_id: int) -> float:
    """A displacement sensor's reading at qpos0 (the model's constants computed there by mj_setConst)."""
    stype, obj = int(model.sensor_type[sensor_id]), int(model.sensor_objid[sensor_id])
    if stype == mujoco.mjtSensor.mjSENS_JOINTPOS:
        return float(model.qpos0[int(model.jnt_qposadr[obj])])
    if stype == mujoco.mjtSensor.mjSENS_TENDONPOS:
        return float(model.tendon_length0[obj])
    if stype == mujoco.mjtSensor.mjSENS_ACTUATORPOS:
        return float(model.actuator_length0[obj])
    data = mujoco.MjData(model)  # any other sensor: ask MuJoCo
    mujoco.mj_forward(model, data)
    return float(data.sensordata[int(model.sensor_adr[sensor_id])])


def _geometry(model: mujoco.MjModel, sensor_id: int | None) -> Geometry:
    xpos, site_xpos = _positions0(model)
    moving = np.flatnonzero(model.body_dofnum[1:] > 0) + 1
    P = np.concatenate([np.zeros((1, 3)), xpos[moving], site_xpos])
    d = np.sqrt(((P[:, None, :] - P[None, :, :]) ** 2).sum(axis=-1)).ravel()
    if model.ntendon:
        idx = np.concatenate([np.arange(a, a + k) for a, k in zip(model.tendon_adr, model.tendon_num)])
        tid = np.repeat(np.arange(model.ntendon), model.tendon_num)
        spatial = np.unique(tid[model.wrap_type[idx] != mujoco.mjtWrap.mjWRAP_JOINT])
        d = np.concatenate([d, np.abs(model.tendon_length0[spatial])])
    d = d[d > 1e-9]
    scales = np.full(model.nv, float(d.min()) if d.size else 1.0)
    scales[model.jnt_dofadr[model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE]] = 1.0
    rest = 0.0 if sensor_id is None else _rest_of(model, sensor_id)
    big = max(abs(rest), float(np.abs(model.qpos0).max(initial=0.0)), float(np.abs(xpos).max(initial=0.0)),
              float(np.abs(site_xpos).max(initial=0.0)), float(np.abs(model.tendon_length0).max(initial=0.0)))
    return Geometry(length_scales=scales, coordinate_scale=big, rest=rest)


def length_scales(model: mujoco.MjModel) -> np.ndarray:
    """:attr:`Geometry.length_scales` of the model: (nv,) ndarray, m (slide DoFs) or rad (hinge DoFs)."""
    _check_model(model)
    return _geometry(model, None).length_scales


def coordinate_scale(model: mujoco.MjModel, *, actuator: str | None = None, sensor: str | None = None) -> float:
    """:attr:`Geometry.coordinate_scale` of the model (m or rad)."""
    return geometry(model, actuator=actuator, sensor=sensor).coordinate_scale


# --------------------------------------------------------------------------- many models of one layout


def _stacked(models, name: str) -> np.ndarray:
    """Field ``name`` of each model, stacked (k, ...): the models share one layout."""
    return np.array([getattr(m, name) for m in models])


def _shared(models, names) -> bool:
    """Whether every model has model 0's values of these (structural) fields."""
    for name in names:
        a = _stacked(models, name)
        if not np.array_equal(a, np.broadcast_to(a[:1], a.shape)):
            return False
    return True


#: The fields that fix where :func:`_geometries` and :func:`linear_by_construction_many` look: equal across a
#: group, else each model goes its own way.
_GEOMETRY_STRUCTURE = ("body_parentid", "body_dofnum", "site_bodyid", "tendon_adr", "tendon_num", "wrap_type",
                       "jnt_type", "jnt_dofadr")


#: The most numbers (float64) of pairwise differences :func:`_geometries` holds at once (2^22: 32 MiB).
GEOMETRY_FLOATS = 1 << 22


def _geometries(models, sensor_ids, *, shared: bool | None = None) -> list[Geometry]:
    """``[_geometry(m, s) for m, s in zip(models, sensor_ids)]`` for models of one layout, the sums and maxima on
    stacked arrays (each element the same arithmetic: the same bits, tested against :func:`_geometry`, the twin).

    Models whose bodies are rotated at qpos0, or whose structure differs from
    the first model's, are each computed by :func:`_geometry`. ``shared``:
    ``_shared(models, _GEOMETRY_STRUCTURE)``, when the caller asked it already.
    Each model's ``length_scales`` is its row of one stack.
    """
    k = len(models)
    m0 = models[0]
    if k == 1 or not (_shared(models, _GEOMETRY_STRUCTURE) if shared is None else shared):
        return [_geometry(m, s) for m, s in zip(models, sensor_ids)]
    points = 1 + m0.nbody + m0.nsite
    block = max(1, GEOMETRY_FLOATS // (3 * points * points))  # the pairwise differences of a block at most
    if k > block:
        return [g for start in range(0, k, block)
                for g in _geometries(models[start : start + block], sensor_ids[start : start + block], shared=True)]
    quat = _stacked(models, "body_quat")
    plain = np.all(quat == np.array([1.0, 0.0, 0.0, 0.0]), axis=(1, 2))  # frames only translate (_positions0)
    out: list = [None] * k
    for i in np.flatnonzero(~plain).tolist():
        out[i] = _geometry(models[i], sensor_ids[i])
    idx = np.flatnonzero(plain)
    if not idx.size:
        return out
    ms = [models[i] for i in idx.tolist()]
    body_pos, parent = _stacked(ms, "body_pos"), m0.body_parentid
    xpos = np.zeros((len(ms), m0.nbody, 3))
    for b in range(1, m0.nbody):
        xpos[:, b] = xpos[:, parent[b]] + body_pos[:, b]
    site_xpos = xpos[:, m0.site_bodyid] + _stacked(ms, "site_pos")
    moving = np.flatnonzero(m0.body_dofnum[1:] > 0) + 1
    P = np.concatenate([np.zeros((len(ms), 1, 3)), xpos[:, moving], site_xpos], axis=1)
    d = np.sqrt(((P[:, :, None, :] - P[:, None, :, :]) ** 2).sum(axis=-1)).reshape(len(ms), -1)
    length0 = _stacked(ms, "tendon_length0")
    if m0.ntendon:
        at = np.concatenate([np.arange(a, a + n) for a, n in zip(m0.tendon_adr, m0.tendon_num)])
        tid = np.repeat(np.arange(m0.ntendon), m0.tendon_num)
        spatial = np.unique(tid[m0.wrap_type[at] != mujoco.mjtWrap.mjWRAP_JOINT])
        d = np.concatenate([d, np.abs(length0[:, spatial])], axis=1)
    far = d > 1e-9
    smallest = np.where(far.any(axis=1), np.min(np.where(far, d, np.inf), axis=1, initial=np.inf), 1.0)
    hinge = m0.jnt_dofadr[m0.jnt_type == mujoco.mjtJoint.mjJNT_HINGE]
    qpos0 = _stacked(ms, "qpos0")
    big_q = np.abs(qpos0).reshape(len(ms), -1).max(axis=1, initial=0.0)
    big_x = np.abs(xpos).reshape(len(ms), -1).max(axis=1, initial=0.0)
    big_s = np.abs(site_xpos).reshape(len(ms), -1).max(axis=1, initial=0.0)
    big_t = np.abs(length0).reshape(len(ms), -1).max(axis=1, initial=0.0)
    scales = np.repeat(smallest[:, None], m0.nv, axis=1)  # each row np.full(nv, smallest[j])
    scales[:, hinge] = 1.0
    bigs = np.stack([big_q, big_x, big_s, big_t], axis=1).tolist()
    for j, (i, m) in enumerate(zip(idx.tolist(), ms)):
        s = sensor_ids[i]
        rest = 0.0 if s is None else _rest_of(m, s)
        out[i] = Geometry(length_scales=scales[j], coordinate_scale=max(abs(rest), *bigs[j]), rest=rest)
    return out


def linear_by_construction_many(models, *, shared: bool | None = None) -> np.ndarray:
    """(k,) bool: :func:`linear_by_construction` of each model (models of one layout), on stacked fields.

    The same answers as the loop (tested); models whose structure differs
    from the first's are each asked :func:`linear_by_construction`.
    ``shared``: ``_shared(models, _GEOMETRY_STRUCTURE)``, when the caller asked it already.
    """
    models = list(models)
    for m in models:
        _check_model(m)
    m0 = models[0]
    if len(models) == 1 or not (_shared(models, _GEOMETRY_STRUCTURE + ("actuator_trntype",)) if shared is None
                                else shared and _shared(models, ("actuator_trntype",))):
        return np.array([linear_by_construction(m) for m in models], dtype=bool)
    k = len(models)
    if m0.njnt == 0 or (m0.jnt_type != mujoco.mjtJoint.mjJNT_SLIDE).any():
        return np.zeros(k, dtype=bool)
    if m0.nwrap and (m0.wrap_type != mujoco.mjtWrap.mjWRAP_JOINT).any():
        return np.zeros(k, dtype=bool)
    if not np.isin(m0.actuator_trntype, (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_TENDON)).all():
        return np.zeros(k, dtype=bool)

    def rows_any(a):
        return a.reshape(k, -1).any(axis=1)

    bad = rows_any(_stacked(models, "jnt_stiffnesspoly") != 0) | rows_any(_stacked(models, "tendon_stiffnesspoly") != 0)
    bad |= rows_any(_stacked(models, "jnt_springyield") > 0.0) | rows_any(_stacked(models, "tendon_springyield") > 0.0)
    spring = _stacked(models, "tendon_lengthspring").reshape(k, -1, 2)
    bad |= rows_any((_stacked(models, "tendon_stiffness") != 0.0) & (spring[:, :, 0] != spring[:, :, 1]))
    # _constraint_free, with its conservative rules
    if m0.neq or m0.nflex or m0.npair:
        return np.zeros(k, dtype=bool)
    bad |= rows_any(_stacked(models, "jnt_limited") != 0) | rows_any(_stacked(models, "tendon_limited") != 0)
    bad |= rows_any(_stacked(models, "dof_frictionloss") != 0) | rows_any(_stacked(models, "tendon_frictionloss") != 0)
    no_contact = (np.array([m.opt.disableflags for m in models]) & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)) != 0
    if m0.ngeom:
        contype = np.bitwise_or.reduce(_stacked(models, "geom_contype"), axis=1)
        conaffinity = np.bitwise_or.reduce(_stacked(models, "geom_conaffinity"), axis=1)
        no_contact |= (contype & conaffinity) == 0
    else:
        no_contact[:] = True
    return ~bad & no_contact


# --------------------------------------------------------------------------- simulation


def _rollout_sensor(model: mujoco.MjModel, control: np.ndarray, adr: int) -> tuple[np.ndarray, bool]:
    """One rollout from qpos0 at rest; (y, diverged). The fast path."""
    n = control.shape[1]
    data = mujoco.MjData(model)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty((1, mujoco.mj_stateSize(model, full)))
    mujoco.mj_getState(model, data, state0[0], full)
    sensordata = np.empty((1, n, model.nsensordata))
    mj_rollout.rollout(
        [model],
        [data],
        state0,
        np.ascontiguousarray(control),
        skip_checks=True,
        nstep=n,
        state=None,
        sensordata=sensordata,
    )
    bad = any(data.warning[w].number for w in _BAD_WARNINGS)
    y = sensordata[0, :, adr]
    return y - y[0], bad  # y[0] is the reading at qpos0 before any force: the rest reading


def simulate(
    model: mujoco.MjModel,
    u: np.ndarray,
    *,
    actuator: str | None = None,
    sensor: str | None = None,
    integrator: str | None = None,
    timestep: float | None = None,
    input_kind: str = "custom",
) -> Response:
    """Simulate the response of one sensor to a force on one actuator.

    Starts from ``qpos0`` at rest (``mj_resetData``; keyframes are ignored),
    sets ``ctrl[actuator] = u[k]`` (all other controls 0) before step ``k``
    and records the sensor so that ``y[k]`` is its value *before* step ``k``
    (see the module docstring and :class:`Response`).

    Parameters
    ----------
    model : mujoco.MjModel
        The model; never modified.
    u : (n_steps,) array_like, N
        Force held over each step (for instance from :func:`make_input`).
    actuator, sensor : str, optional
        Names; may be omitted when the model has exactly one.
    integrator : {"RK4", "Euler", "implicitfast", "implicit"}, optional
        Override the model's integrator (on a copy of the model).
    timestep : float, s, optional
        Override the model's timestep (on a copy of the model).
    input_kind : str
        Label stored in ``Response.input_kind``.

    Returns
    -------
    Response
        ``t = arange(n) * dt``, ``u``, ``y``, ``dt = timestep``.

    Raises
    ------
    InputError
        Bad ``u`` (shape, non-finite, outside the actuator's ctrlrange),
        unknown integrator, non-positive timestep.
    SelectionError
        No such actuator or sensor, or an ambiguous choice.
    UnsupportedModelError
        The sensor is not scalar, or the model's integrator has no
        closed-form map (``discrete``) and none is given.
    ModelError
        The simulation diverged (MuJoCo's bad-qacc warning): the step is too
        long for the integrator. MuJoCo itself then writes its warning to
        stderr and appends it to ``MUJOCO_LOG.TXT`` in the working directory.

    Notes
    -----
    Runs ``mujoco.rollout`` on the calling thread; it is bit-identical to a
    Python loop over ``mj_step`` on ``model`` (tested) and somewhat faster.
    On a model where no constraint can arise (no equality, limit, friction
    loss, flex or possible contact) the copy also skips MuJoCo's constraint
    stage, which changes no bit of the result.
    """
    m = _prepare(model, integrator, timestep)
    sel = select(m, actuator=actuator, sensor=sensor)
    adr = _sensor_adr(m, sel)
    u1 = _check_u(u, 1)
    _check_ctrlrange(m, sel, u1)
    y, bad = _rollout_sensor(m, _control(m, sel, u1), adr)
    if bad or not np.all(np.isfinite(y)):
        raise _diverged(m, sel, "")
    return _response(m, sel, u1, y, input_kind)


def _per_sim(name: str, values: np.ndarray | None, nsim: int, width: int, *, positive: bool) -> np.ndarray | None:
    if values is None:
        return None
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (nsim, width):
        raise InputError(f"{name} must have shape (nsim, {width}) = ({nsim}, {width}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} contains non-finite values: each must be finite")
    if positive:
        bad = a[:, 1:][a[:, 1:] <= 0]  # column 0 is the world body
        if bad.size:
            raise InputError(f"{name} contains {bad[0]!r}: every body mass (columns 1..) must be > 0 (kg)")
    elif np.any(a < 0):
        raise InputError(f"{name} contains {a[a < 0][0]!r}: every stiffness must be >= 0")
    return a


def _check_nthread(nthread: int) -> int:
    if isinstance(nthread, bool) or not isinstance(nthread, (int, np.integer)) or nthread < 0:
        raise InputError(f"nthread = {nthread!r} is out of range: it must be an integer >= 0 (0: all CPUs)")
    return int(nthread)


#: What a call of :func:`_run_batch` on records of their own lengths costs beyond its steps, in simulation
#: steps: per call (``Batch.rollout``'s and this module's Python), and per simulation it steps (loading and
#: saving its state row). Measured on 3-mass chains, 2-core machine (scripts/bench_validate.py's notes): a step
#: 4-5 us, a call 20-30 us, a simulation's row 1-2 us.
CALL_STEPS = 6.0
SIM_STEPS = 0.3


def _length_groups(lengths: np.ndarray, *, call: float = CALL_STEPS, per_sim: float = SIM_STEPS) -> list[int]:
    """The rollout calls for records of these lengths: the longest length of each call's records (ascending).

    A call ending at ``b`` steps the records longer than the previous end
    and at most ``b`` long, each for ``b`` steps (a shorter one held at its
    last input, then cut), and costs ``call + n (per_sim + b)`` steps for
    its ``n`` records; the ends, chosen among the distinct lengths, minimise
    the sum (dynamic programming over the lengths). ``call = per_sim = 0``:
    one call per distinct length, no record stepped beyond its end.
    """
    v, c = np.unique(lengths, return_counts=True)
    if v.size == 1:
        return [int(v[0])]
    upto = np.concatenate([[0], np.cumsum(c)])  # records shorter than v[i]: upto[i]
    # cost[i, j]: the call of the records of lengths v[i] .. v[j] (i <= j), each stepped v[j] steps
    cost = call + (upto[None, 1:] - upto[:-1, None]) * (per_sim + v[None, :].astype(np.float64))
    best = np.zeros(v.size + 1)  # best[j]: the cheapest calls of the records up to v[j - 1] long
    back = [0] * (v.size + 1)
    for j in range(v.size):
        cand = best[: j + 1] + cost[: j + 1, j]
        k = int(cand.argmin())
        best[j + 1], back[j + 1] = cand[k], k
    ends, j = [], v.size
    while j:
        ends.append(int(v[j - 1]))
        j = back[j]
    return ends[::-1]


def _run_batch(b: mj_batch.Batch, m: mujoco.MjModel, sel: Selection, u2, adr: int, *,
               costs: tuple[float, float] | None = None, models: Sequence[mujoco.MjModel] | None = None):
    """Each simulation's ``y`` from rest: a (nsim, n) array for a (nsim, n) ``u2``, a list of rows for ragged ones.

    Ragged inputs (a list of 1-D rows of their own lengths) are stepped in
    one rollout call per group of similar lengths, on this one batch
    (``Batch.rollout(ids=...)``): each simulation is stepped once, from rest,
    for its group's longest length (:func:`_length_groups`, at ``costs =
    (call, per_sim)``, by default :data:`CALL_STEPS` and :data:`SIM_STEPS`:
    a record is stepped beyond its end only where that costs less than a
    call), its input held at its last value there, and cut back: the bits of
    one :func:`simulate` each (tested). Divergence (MuJoCo's bad
    qpos/qvel/qacc warnings within a record's own steps, or a non-finite
    sample of its own; a record that warned in a call longer than itself is
    stepped again alone for its own length to tell, though MuJoCo's warning of
    the steps beyond its end has shown) raises
    :func:`_diverged`, naming the first such simulation by its row (and
    the timestep and integrator of its own model, ``models[row]``, when the
    simulations run on models of their own).
    """
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)  # qpos0 at rest, time 0, like mj_resetData
    if isinstance(u2, np.ndarray):
        out = b.rollout(u2.shape[1], _control(m, sel, u2), record=("sensordata",))
        raw = out["sensordata"][:, :, adr]
        y = raw - raw[:, :1]  # each first sample is its simulation's reading at qpos0 before any force
        nonfinite = ~np.all(np.isfinite(y), axis=1)
    else:
        # each call's arrays hold its own records only (their lengths, not the longest of all, times theirs)
        lengths = np.array([r.size for r in u2])
        rows: list = [None] * len(u2)
        nonfinite = np.zeros(len(u2), dtype=bool)
        stepped = np.zeros(len(u2), dtype=np.int64)  # each simulation's call's length (its own, or beyond it)
        start = 0
        call, per_sim = (CALL_STEPS, SIM_STEPS) if costs is None else costs
        for end in _length_groups(lengths, call=call, per_sim=per_sim):
            ids = np.flatnonzero((lengths > start) & (lengths <= end)).astype(np.int32)
            start = end
            U = np.empty((ids.size, end))
            for j, i in enumerate(ids.tolist()):
                k = lengths[i]
                U[j, :k] = u2[i]
                U[j, k:] = u2[i][-1]  # held at its last value beyond its end, then cut
            every = ids.size == len(u2)
            rec = b.rollout(end, _control(m, sel, U), ids=None if every else ids, record=("sensordata",))
            raw = rec["sensordata"][:, :, adr]
            y_g = raw - raw[:, :1]  # as above
            own = np.arange(end) < lengths[ids][:, None]  # each record's own samples
            nonfinite[ids] = ~np.all(np.isfinite(y_g) | ~own, axis=1)
            stepped[ids] = end
            for j, i in enumerate(ids.tolist()):
                rows[i] = y_g[j, : lengths[i]]
    bad = nonfinite.copy()
    for w in _BAD_WARNINGS:
        bad |= b.warning[:, int(w), 1] > 0  # (lastinfo, number): the count; lastinfo is the DoF (0 for the first)
    if not isinstance(u2, np.ndarray):
        # a warning counts a whole call: a record stepped beyond its end may have diverged only there, where
        # simulate() of it never steps. Such a one is stepped again alone, for its own length (its samples
        # are the first run's, the same steps from rest), and its own warnings decide
        for i in np.flatnonzero(bad & ~nonfinite & (stepped > lengths)).tolist():
            b.reset(ids=[i], stage=mujoco.mjtStage.mjSTAGE_NONE)
            b.rollout(int(lengths[i]), _control(m, sel, u2[i][None, :]), ids=np.array([i], dtype=np.int32),
                      record=("sensordata",))
            bad[i] = any(b.warning[i, int(w), 1] > 0 for w in _BAD_WARNINGS)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise _diverged(m if models is None else models[first], sel,
                        f"{int(bad.sum())} of {b.nsim} simulations (first: {first}) ")
    return y if isinstance(u2, np.ndarray) else rows


def simulate_many(
    model: mujoco.MjModel,
    u: np.ndarray | Sequence[np.ndarray],
    *,
    actuator: str | None = None,
    sensor: str | None = None,
    integrator: str | None = None,
    timestep: float | None = None,
    body_mass: np.ndarray | None = None,
    tendon_stiffness: np.ndarray | None = None,
    joint_stiffness: np.ndarray | None = None,
    nthread: int = 0,
    input_kind: str = "custom",
) -> tuple[Response, ...]:
    """Simulate many experiments on one model at once (``mujoco.batch.Batch``).

    Simulation ``i`` is exactly ``simulate(model_i, u[i], ...)`` where
    ``model_i`` is a copy of ``model`` whose ``body_mass``,
    ``tendon_stiffness`` and ``jnt_stiffness`` are replaced by row ``i`` of
    the given arrays, and, when masses are given, ``mj_setConst`` rerun: the
    results are bit-identical to that loop (tested) at any thread count.

    Parameters
    ----------
    model : mujoco.MjModel
        The model; never modified.
    u : (nsim, n_steps) array_like, N, or a list of nsim 1-D arrays
        One input per simulation (``np.broadcast_to`` one to share it); a
        list of inputs of different lengths gives each response its own
        length: the batch steps each group of similar lengths in one call
        (a record stepped beyond its end only by the few steps that save a
        call, then cut back), the same bits as one :func:`simulate` each.
    actuator, sensor, integrator, timestep, input_kind
        As in :func:`simulate`, shared by all simulations.
    body_mass : (nsim, nbody) array_like, kg, optional
        Per-simulation ``model.body_mass`` (column 0, the world, included);
        bodies 1.. must be > 0. Only the mass changes, not the inertia.
    tendon_stiffness : (nsim, ntendon) array_like, N/m, optional
        Per-simulation ``model.tendon_stiffness``, >= 0.
    joint_stiffness : (nsim, njnt) array_like, N/m or N m/rad, optional
        Per-simulation ``model.jnt_stiffness``, >= 0.
    nthread : int
        Threads, including the caller's; 0 uses all CPUs.

    Returns
    -------
    tuple of Response
        ``nsim`` responses, in the order of ``u``'s rows.

    Raises
    ------
    InputError, SelectionError, UnsupportedModelError, ModelError
        As :func:`simulate`; also on wrong shapes or values of the arrays.
    """
    m = _prepare(model, integrator, timestep)
    sel = select(m, actuator=actuator, sensor=sensor)
    adr = _sensor_adr(m, sel)
    u2 = _check_inputs(u)
    nsim = len(u2)
    _check_ctrlrange(m, sel, u2.ravel() if isinstance(u2, np.ndarray) else np.concatenate(u2))
    nthread = _check_nthread(nthread)
    fields = {
        "body_mass": _per_sim("body_mass", body_mass, nsim, m.nbody, positive=True),
        "tendon_stiffness": _per_sim("tendon_stiffness", tendon_stiffness, nsim, m.ntendon, positive=False),
        "jnt_stiffness": _per_sim("joint_stiffness", joint_stiffness, nsim, m.njnt, positive=False),
    }
    b = new_batch(m, nsim, nthread)
    for field, values in fields.items():
        if values is not None:
            b.expand(field)[...] = values
    if fields["body_mass"] is not None:
        b.set_const()  # the constants mj_setConst derives from the masses
    y = _run_batch(b, m, sel, u2, adr)
    return tuple(_response(m, sel, u2[i], y[i], input_kind) for i in range(nsim))


def simulate_models(
    models: Sequence[mujoco.MjModel],
    u: np.ndarray | Sequence[np.ndarray],
    *,
    actuator: str | None = None,
    sensor: str | None = None,
    integrator: str | None = None,
    timestep: float | None = None,
    nthread: int = 0,
    input_kind: str = "custom",
    reuse: bool = True,
) -> tuple[Response, ...]:
    """Simulate one experiment on each of several models at once.

    The models must have the same sizes (as models compiled from one
    generator with different numbers do); simulation ``i`` is
    bit-identical to ``simulate(models[i], u[i], ...)``.

    Parameters
    ----------
    models : sequence of mujoco.MjModel
        ``nsim`` models; never modified.
    u : (nsim, n_steps) array_like, N, or a list of nsim 1-D arrays
        One input per model; inputs of different lengths as in
        :func:`simulate_many`.
    actuator, sensor, integrator, timestep, nthread, input_kind
        As in :func:`simulate_many`; names are looked up in every model.
    reuse : bool
        Prepare the models (the overrides, the skipped constraint stage) in
        scratch models kept per thread (:func:`_copier`), the default; False
        copies each model (``copy.copy``), the twin (the same bits, tested).

    Returns
    -------
    tuple of Response
    """
    if isinstance(models, mujoco.MjModel) or not isinstance(models, Sequence) or not models:
        raise InputError("models must be a non-empty sequence of mujoco.MjModel (use simulate_many for one model)")
    copier = _copier(models, nthread) if reuse else None
    if copier is None:  # the twin: a copy.copy of each model
        ms = [_prepare(m, integrator, timestep) for m in models]
    else:
        b, scratch = copier
        frees = _constraint_free_many(models) if CONSTRAINT_FREE_MANY else [None] * len(models)
        ms = [_prepare(m, integrator, timestep, into=lambda _, i=i: b.get_model(i, scratch[i]), constraint_free=f)
              for i, (m, f) in enumerate(zip(models, frees))]
    sels = [select(m, actuator=actuator, sensor=sensor) for m in ms]
    u2 = _check_inputs(u)
    if len(u2) != len(ms):
        raise InputError(f"u has {len(u2)} rows but there are {len(ms)} models: give one input per model")
    spans = _spans(u2) if SPANS_AT_ONCE else [None] * len(ms)
    # model 0's sizes and pair, read once (its own _sensor_adr raises, if it does, before any other check, as at i = 0)
    sizes0 = (ms[0].nq, ms[0].nv, ms[0].nu, ms[0].na, ms[0].nsensordata, ms[0].nbody)
    pair0 = (sels[0].actuator_id, sels[0].sensor_id, _sensor_adr(ms[0], sels[0]))
    for i, (m, s) in enumerate(zip(ms, sels)):
        if ((m.nq, m.nv, m.nu, m.na, m.nsensordata, m.nbody) != sizes0
                or (s.actuator_id, s.sensor_id, _sensor_adr(m, s)) != pair0):
            raise InputError(
                f"models[{i}] differs in its sizes or in the actuator/sensor index from models[0]: "
                "give models compiled from one structure"
            )
        _check_ctrlrange(m, s, u2[i], spans[i])
    nthread = _check_nthread(nthread)
    if copier is None:
        b = new_batch(ms[0], len(ms), nthread)
    try:
        b.set_models(ms)
    except ValueError as exc:
        raise InputError(f"models do not share one data layout: {' '.join(str(exc).split())}") from None
    y = _run_batch(b, ms[0], sels[0], u2, _sensor_adr(ms[0], sels[0]), models=ms)
    b.set_models(None)  # the scratch models are free for the next call
    return tuple(_response(ms[i], sels[i], u2[i], y[i], input_kind) for i in range(len(ms)))


#: One thread's scratch models: the layout key and the models of that layout (see :func:`_copier`).
_SCRATCH = threading.local()
#: Scratch models are kept between calls up to this many bytes of model buffers per thread.
SCRATCH_BYTES = 64 << 20


def _copier(models, nthread: int):
    """``(batch, scratch)`` to prepare ``models`` without a ``copy.copy`` each, or None (then copy them).

    ``copy.copy(MjModel)`` costs about 0.2 ms, mostly the Python wrapper's; a
    batch running the caller's models writes model ``i`` into ``scratch[i]``,
    an existing model of the same layout, in a few microseconds
    (``Batch.get_model(i, scratch[i])``: every field, tested equal to the
    copy's MJB bytes). The scratch models are kept per thread for the next
    call of the same layout (at most :data:`SCRATCH_BYTES`); models with
    meshes, textures, height fields, skins, flexes or plugins, and models of
    several layouts, are copied as before.
    """
    from physzeros.physics.mjcf import layout, shares_assets

    if isinstance(nthread, bool) or not isinstance(nthread, (int, np.integer)) or nthread < 0:
        return None  # simulate_models refuses it, after the checks it makes first
    if not all(isinstance(m, mujoco.MjModel) for m in models):
        return None  # _prepare says which is not
    key = layout(models[0])
    m0 = models[0]
    if shares_assets(m0):
        return None
    if any(layout(m) != key for m in models[1:]):
        return None
    held = getattr(_SCRATCH, "held", None)
    scratch = held[1] if held is not None and held[0] == key else []
    while len(scratch) < len(models):
        scratch.append(copy.copy(m0))
    _SCRATCH.held = (key, scratch) if len(scratch) * int(m0.nbuffer) <= SCRATCH_BYTES else None
    b = new_batch(m0, len(models), int(nthread))
    try:
        b.set_models(models)
    except ValueError:  # not one data layout after all: copies, and the refusal below
        return None
    return b, scratch
