"""Force -> displacement responses of MuJoCo models, one or many at a time.

A simulated experiment starts from ``qpos0`` at rest, holds the force ``u[k]``
on one actuator over step ``k`` and samples one displacement sensor before
every step. The result is a :class:`Response`, the one record type the
identifier reads, whatever produced it (this module, a CSV from a test rig).

Timing convention (the contract the identifier relies on)
---------------------------------------------------------
For ``k = 0 .. n-1``, with ``t_k = k dt``::

    ctrl[actuator] = u[k]      # held over [t_k, t_k + dt)
    y[k] = sensor(x_k)         # x_k: the state at t_k, BEFORE step k
    x_{k+1} = Phi(x_k, u[k])   # one mj_step with the model's integrator

so ``y[0]`` is the sensor at the initial state and ``y[k]`` depends on
``u[0] .. u[k-1]`` only. This is what MuJoCo gives: ``mj_step`` evaluates the
sensors in its ``mj_forward`` stage, before it integrates, so after the step
``sensordata`` still describes the pre-step state (and ``mujoco.rollout``
records it in that same slot, one sample behind its ``state``).

Functions
---------
simulate          one response (``mujoco.rollout``; bit-identical to a mj_step loop)
simulate_many     many responses of one model, per-simulation inputs, masses, stiffnesses
simulate_models   many responses of models of equal sizes (e.g. one generator, other numbers)
make_input        an input signal by name (default ``"pulse"``)     } from physzeros.signals,
default_duration  3 periods of the slowest flexible mode, in s     } re-exported here
default_steps     the same, in steps                                }
noise             white Gaussian measurement noise at a given SNR
with_noise        a Response with noise added to ``y``
save_response     CSV or NPZ, by extension
load_response     CSV (ours, or three columns from elsewhere) or NPZ
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from mujoco import rollout as mj_rollout

from physzeros.errors import DataError, InputError, ModelError, UnsupportedModelError
from physzeros.mjcf import Selection, select
from physzeros.signals import (  # re-exported: an experiment is designed here too
    DEFAULT_INPUT,
    DEFAULT_PERIODS,
    INPUT_KINDS,
    default_duration,
    default_steps,
    make_input,
)

__all__ = [
    "Response",
    "INTEGRATORS",
    "ZOH",
    "INPUT_KINDS",
    "DEFAULT_INPUT",
    "DEFAULT_PERIODS",
    "MIN_ROWS",
    "DT_RTOL",
    "simulate",
    "simulate_many",
    "simulate_models",
    "make_input",
    "default_duration",
    "default_steps",
    "noise",
    "with_noise",
    "vibration_part",
    "save_response",
    "load_response",
]

_MJ_INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}
#: Integrator names of simulated records, as in MJCF's ``<option integrator>``.
INTEGRATORS = tuple(_MJ_INTEGRATORS)
#: ``Response.integrator`` of a record with no integrator: physical data, taken
#: as exact samples of the continuous system under a zero-order-held force.
ZOH = "zoh"
#: Fewest rows a record file must have.
MIN_ROWS = 10
#: Tolerance on uniform sampling in a loaded file: ``|t[k+1] - t[k] - dt| <= DT_RTOL * dt``.
DT_RTOL = 1e-3
_UNKNOWN = "unknown"
_BAD_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
_CSV_COLUMNS = ("time_s", "force_N", "displacement_m")
_META_KEYS = ("dt", "integrator", "input_kind", "actuator", "sensor", "model")


# --------------------------------------------------------------------------- Response


@dataclass(frozen=True, eq=False)
class Response:
    """A force -> displacement record with its sampling convention.

    Attributes
    ----------
    t : (n,) ndarray, s
        Sample times, uniformly ``dt`` apart (``t[k] = k dt`` when simulated).
    u : (n,) ndarray, N
        ``u[k]`` is the force held constant over ``[t[k], t[k] + dt)`` (the
        actuator's control; a force in N for a motor with gear 1).
    y : (n,) ndarray, m (or rad)
        ``y[k]`` is the sensor value at ``t[k]``: the state *before* step
        ``k`` is integrated, so ``y[0]`` is the initial displacement and
        ``y[k]`` depends on ``u[0] .. u[k-1]`` only, never on ``u[k]``.
    dt : float, s
        Sample interval, equal to the simulation step.
    integrator : str
        One of :data:`INTEGRATORS` for a simulated record (the discrete map
        that produced it), or ``"zoh"`` for physical data (exact samples).
    input_kind : str
        How ``u`` was made: one of :data:`INPUT_KINDS`, ``"custom"`` or
        ``"unknown"``.
    actuator, sensor, model : str
        Names of the actuator, the sensor and the MJCF model (``"unknown"``
        for data from elsewhere).

    Notes
    -----
    The arrays are read-only float64 copies. Equivalently, with the state
    ``x`` and the integrator's one-step map ``x_{k+1} = F x_k + G u_k``,
    ``y_k = c^T x_k``: the transfer function from ``u`` to ``y`` is strictly
    proper (one step of delay).
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    dt: float
    integrator: str
    input_kind: str = "custom"
    actuator: str = _UNKNOWN
    sensor: str = _UNKNOWN
    model: str = _UNKNOWN

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("t", "u", "y"):
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.ndim != 1:
                raise InputError(f"Response.{name} must be 1-D, got shape {a.shape}")
            a.flags.writeable = False
            arrays[name] = a
        n = arrays["t"].size
        for name in ("u", "y"):
            if arrays[name].size != n:
                raise InputError(f"Response.{name} has {arrays[name].size} samples but t has {n}: they must match")
        dt = float(self.dt)
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"Response.dt = {self.dt!r} is out of range: it must be a finite number > 0 (s)")
        if self.integrator not in INTEGRATORS + (ZOH,):
            raise InputError(
                f"Response.integrator = {self.integrator!r} is not known: choose one of "
                f"{', '.join(INTEGRATORS + (ZOH,))}"
            )
        for name, a in arrays.items():
            object.__setattr__(self, name, a)
        object.__setattr__(self, "dt", dt)

    @property
    def n_steps(self) -> int:
        """Number of samples ``n``."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """``n * dt`` (s): the time the input covers."""
        return self.n_steps * self.dt


# --------------------------------------------------------------------------- model preparation


def _check_model(model: mujoco.MjModel) -> None:
    if not isinstance(model, mujoco.MjModel):
        raise InputError(f"model must be a mujoco.MjModel, got {type(model).__name__}")


def _model_name(model: mujoco.MjModel) -> str:
    raw = bytes(model.names)
    return raw[: raw.find(b"\0")].decode() if raw else ""


def _integrator_name(model: mujoco.MjModel) -> str:
    for name, value in _MJ_INTEGRATORS.items():
        if model.opt.integrator == value:
            return name
    kind = mujoco.mjtIntegrator(model.opt.integrator).name
    raise UnsupportedModelError(
        f"model integrator {kind} has no closed-form one-step map: give integrator= one of {', '.join(INTEGRATORS)}"
    )


def _prepare(model: mujoco.MjModel, integrator: str | None, timestep: float | None) -> mujoco.MjModel:
    """A copy of the model to run, with the overrides (the caller's is never mutated)."""
    _check_model(model)
    if integrator is not None and integrator not in _MJ_INTEGRATORS:
        raise InputError(f"integrator = {integrator!r} is not known: choose one of {', '.join(INTEGRATORS)}")
    if timestep is not None:
        try:
            h = float(timestep)
        except (TypeError, ValueError):
            raise InputError(f"timestep must be a number of seconds, got {timestep!r}") from None
        if not (math.isfinite(h) and h > 0):
            raise InputError(f"timestep = {timestep!r} is out of range: it must be a finite number > 0 (s)")
    m = copy.copy(model)
    if integrator is not None:
        m.opt.integrator = _MJ_INTEGRATORS[integrator]
    if timestep is not None:
        m.opt.timestep = h
    _integrator_name(m)
    if _constraint_free(m):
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


def _sensor_adr(model: mujoco.MjModel, sel: Selection) -> int:
    if model.sensor_dim[sel.sensor_id] != 1:
        raise UnsupportedModelError(
            f"sensor {sel.sensor!r} has dimension {model.sensor_dim[sel.sensor_id]}: "
            "a displacement sensor must be scalar (tendonpos, jointpos, ...)"
        )
    return int(model.sensor_adr[sel.sensor_id])


def _check_u(u: np.ndarray, ndim: int) -> np.ndarray:
    shape = "(n_steps,)" if ndim == 1 else "(nsim, n_steps)"
    try:
        a = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"u must be a numeric array of shape {shape}, got {type(u).__name__}") from None
    if a.ndim != ndim or 0 in a.shape:
        raise InputError(f"u must have shape {shape} with no empty axis, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError("u contains non-finite values: every force must be finite")
    return a


def _check_ctrlrange(model: mujoco.MjModel, sel: Selection, u: np.ndarray) -> None:
    """MuJoCo would clamp the control or the actuator force silently; then Response.u would lie."""
    i = sel.actuator_id
    clamp_off = model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL
    umin, umax = float(u.min()), float(u.max())
    if model.actuator_ctrllimited[i] and not clamp_off:
        lo, hi = (float(x) for x in model.actuator_ctrlrange[i])
        if umin < lo or umax > hi:
            raise InputError(
                f"u spans [{umin:g}, {umax:g}] but actuator {sel.actuator!r} has ctrlrange "
                f"[{lo:g}, {hi:g}]: MuJoCo would clamp it; scale the input or widen ctrlrange"
            )
    if model.actuator_forcelimited[i]:
        # a pure-force actuator's force is gain * ctrl (linearize refuses any other kind)
        gain = float(model.actuator_gainprm[i, 0])
        fmin, fmax = sorted((gain * umin, gain * umax))
        lo, hi = (float(x) for x in model.actuator_forcerange[i])
        if fmin < lo or fmax > hi:
            raise InputError(
                f"the force spans [{fmin:g}, {fmax:g}] but actuator {sel.actuator!r} has forcerange "
                f"[{lo:g}, {hi:g}]: MuJoCo would clip it; scale the input (--amplitude) or widen forcerange"
            )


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
    return sensordata[0, :, adr].copy(), bad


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


def _run_batch(b: mj_batch.Batch, m: mujoco.MjModel, sel: Selection, u2: np.ndarray, adr: int) -> np.ndarray:
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)  # qpos0 at rest, time 0, like mj_resetData
    out = b.rollout(u2.shape[1], _control(m, sel, u2), record=("sensordata",))
    bad = np.zeros(b.nsim, dtype=bool)
    for w in _BAD_WARNINGS:
        bad |= b.warning[:, int(w), 0] > 0
    y = out["sensordata"][:, :, adr]
    bad |= ~np.all(np.isfinite(y), axis=1)
    if bad.any():
        raise _diverged(m, sel, f"{int(bad.sum())} of {b.nsim} simulations (first: {int(np.flatnonzero(bad)[0])}) ")
    return y


def simulate_many(
    model: mujoco.MjModel,
    u: np.ndarray,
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
    u : (nsim, n_steps) array_like, N
        One input per simulation (``np.broadcast_to`` one to share it).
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
    u2 = _check_u(u, 2)
    nsim = u2.shape[0]
    _check_ctrlrange(m, sel, u2.ravel())
    nthread = _check_nthread(nthread)
    fields = {
        "body_mass": _per_sim("body_mass", body_mass, nsim, m.nbody, positive=True),
        "tendon_stiffness": _per_sim("tendon_stiffness", tendon_stiffness, nsim, m.ntendon, positive=False),
        "jnt_stiffness": _per_sim("joint_stiffness", joint_stiffness, nsim, m.njnt, positive=False),
    }
    b = mj_batch.Batch(m, nsim, nthread)
    for field, values in fields.items():
        if values is not None:
            b.expand(field)[...] = values
    if fields["body_mass"] is not None:
        b.set_const()  # the constants mj_setConst derives from the masses
    y = _run_batch(b, m, sel, u2, adr)
    return tuple(_response(m, sel, u2[i], y[i], input_kind) for i in range(nsim))


def simulate_models(
    models: Sequence[mujoco.MjModel],
    u: np.ndarray,
    *,
    actuator: str | None = None,
    sensor: str | None = None,
    integrator: str | None = None,
    timestep: float | None = None,
    nthread: int = 0,
    input_kind: str = "custom",
) -> tuple[Response, ...]:
    """Simulate one experiment on each of several models at once.

    The models must have the same sizes (as models compiled from one
    generator with different numbers do); simulation ``i`` is
    bit-identical to ``simulate(models[i], u[i], ...)``.

    Parameters
    ----------
    models : sequence of mujoco.MjModel
        ``nsim`` models; never modified.
    u : (nsim, n_steps) array_like, N
        One input per model.
    actuator, sensor, integrator, timestep, nthread, input_kind
        As in :func:`simulate_many`; names are looked up in every model.

    Returns
    -------
    tuple of Response
    """
    if isinstance(models, mujoco.MjModel) or not isinstance(models, Sequence) or not models:
        raise InputError("models must be a non-empty sequence of mujoco.MjModel (use simulate_many for one model)")
    ms = [_prepare(m, integrator, timestep) for m in models]
    sels = [select(m, actuator=actuator, sensor=sensor) for m in ms]
    u2 = _check_u(u, 2)
    if u2.shape[0] != len(ms):
        raise InputError(f"u has {u2.shape[0]} rows but there are {len(ms)} models: give one input per model")
    for i, (m, s) in enumerate(zip(ms, sels)):
        if (m.nq, m.nv, m.nu, m.na, m.nsensordata, m.nbody) != (
            ms[0].nq, ms[0].nv, ms[0].nu, ms[0].na, ms[0].nsensordata, ms[0].nbody
        ) or (s.actuator_id, s.sensor_id, _sensor_adr(m, s)) != (
            sels[0].actuator_id, sels[0].sensor_id, _sensor_adr(ms[0], sels[0])
        ):
            raise InputError(
                f"models[{i}] differs in its sizes or in the actuator/sensor index from models[0]: "
                "give models compiled from one structure"
            )
        _check_ctrlrange(m, s, u2[i])
    nthread = _check_nthread(nthread)
    b = mj_batch.Batch(ms[0], len(ms), nthread)
    try:
        b.set_models(ms)
    except ValueError as exc:
        raise InputError(f"models do not share one data layout: {' '.join(str(exc).split())}") from None
    y = _run_batch(b, ms[0], sels[0], u2, _sensor_adr(ms[0], sels[0]))
    return tuple(_response(ms[i], sels[i], u2[i], y[i], input_kind) for i in range(len(ms)))


# --------------------------------------------------------------------------- noise


def noise(y: np.ndarray, *, snr_db: float, rng: np.random.Generator, signal: np.ndarray | None = None) -> np.ndarray:
    """Add white Gaussian noise at a signal-to-noise ratio over the record.

    .. math:: \\mathrm{SNR} = 10 \\log_{10} \\frac{\\overline{s^2}}{\\sigma^2}

    with ``s = signal`` (default: ``y`` itself, the whole record, rigid-body
    drift included; :func:`with_noise` passes the vibration part instead).

    Parameters
    ----------
    y : (n,) array_like, m
        Noise-free record, not all zero.
    snr_db : float, dB
        Finite.
    rng : numpy.random.Generator

    Returns
    -------
    (n,) ndarray, m
        ``y + sigma * N(0, 1)``, a new array.
    """
    a = np.asarray(y, dtype=np.float64)
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise InputError(f"y must be a non-empty finite 1-D array, got shape {a.shape}")
    snr = float(snr_db)
    if not math.isfinite(snr):
        raise InputError(f"snr_db = {snr_db!r} is out of range: it must be a finite number of dB")
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    ref = a if signal is None else np.asarray(signal, dtype=np.float64)
    if ref.shape != a.shape:
        raise InputError(f"signal has shape {ref.shape}, y has {a.shape}: they must match")
    power = float(np.mean(ref**2))
    if power == 0.0:
        raise InputError("the signal is identically zero: a signal-to-noise ratio is undefined")
    sigma = math.sqrt(power / 10.0 ** (snr / 10.0))
    return a + sigma * rng.standard_normal(a.size)


def vibration_part(response: Response) -> np.ndarray:
    """``y`` less its least-squares fit by the rigid-body response to ``u``.

    The rigid-body response is that of a mode with omega = 0 under the
    record's integrator (:func:`physzeros.discrete.mode_responses`), so this
    is computed from the record alone. For a free chain it is the part of the
    displacement that carries the flexible modes: the rigid-body drift (a ramp
    for a pulse, a parabola for a step) would otherwise dominate any
    signal-power measure and grow with the record's length.
    """
    from physzeros import discrete

    integrator = response.integrator if response.integrator in discrete.INTEGRATORS else ZOH
    h = discrete.mode_responses(np.zeros(1), response.u, response.dt, integrator=integrator)[0]
    hh = float(h @ h)
    return response.y - (float(h @ response.y) / hh) * h if hh > 0 else response.y.copy()


def with_noise(response: Response, *, snr_db: float, rng: np.random.Generator) -> Response:
    """``response`` with :func:`noise` added to ``y`` (all else unchanged).

    The SNR is that of the vibration (:func:`vibration_part`): at 60 dB the
    noise is 1e-3 of the RMS of the flexible motion, whatever the record's
    length and the rigid-body drift.
    """
    return dataclasses.replace(response, y=noise(response.y, snr_db=snr_db, rng=rng, signal=vibration_part(response)))


# --------------------------------------------------------------------------- I/O


def _kind_of(path: str) -> str:
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".csv", ".npz"):
        raise InputError(f"response file {path!r} has extension {ext!r}: use .csv or .npz")
    return ext


def save_response(response: Response, path: str | os.PathLike) -> None:
    """Write a Response as CSV or NPZ, chosen by the extension of ``path``.

    CSV: leading ``# key: value`` lines (dt, integrator, input_kind, actuator,
    sensor, model), then the header ``time_s,force_N,displacement_m`` and one
    row per sample, numbers with 17 significant digits (exact round trip).
    NPZ: arrays ``t``, ``u``, ``y`` and the metadata as 0-d string arrays.
    """
    if not isinstance(response, Response):
        raise InputError(f"response must be a Response, got {type(response).__name__}")
    p = os.fspath(path)
    meta = {k: getattr(response, k) for k in _META_KEYS}
    for k, v in meta.items():
        if k != "dt" and ("\n" in v or "\r" in v):
            raise InputError(f"Response.{k} = {v!r} contains a line break: it cannot be stored")
    if _kind_of(p) == ".npz":
        strings = {k: np.array(repr(float(v)) if k == "dt" else v) for k, v in meta.items()}
        np.savez(p, t=response.t, u=response.u, y=response.y, **strings)
        return
    lines = [f"# {k}: {float(v)!r}" if k == "dt" else f"# {k}: {v}" for k, v in meta.items()]
    lines.append(",".join(_CSV_COLUMNS))
    lines += [f"{t:.17g},{u:.17g},{y:.17g}" for t, u, y in zip(response.t, response.u, response.y)]
    with open(p, "w", encoding="utf-8", newline="\n") as f:
        f.write("\n".join(lines) + "\n")


def _finish(p: str, t: np.ndarray, u: np.ndarray, y: np.ndarray, meta: dict) -> Response:
    if t.size < MIN_ROWS:
        raise DataError(f"response file {p!r} has {t.size} rows: at least {MIN_ROWS} are needed")
    for name, a in (("time_s", t), ("force_N", u), ("displacement_m", y)):
        if not np.all(np.isfinite(a)):
            k = int(np.flatnonzero(~np.isfinite(a))[0])
            raise DataError(f"response file {p!r}: {name} is not finite at row {k}: every value must be finite")
    steps = np.diff(t)
    if "dt" in meta:
        try:
            dt = float(meta["dt"])
        except ValueError:
            raise DataError(f"response file {p!r}: dt = {meta['dt']!r} is not a number") from None
    else:
        dt = float(np.median(steps))  # robust to the one bad row the check below names
    if not (math.isfinite(dt) and dt > 0):
        raise DataError(f"response file {p!r}: time step {dt!r} s is not > 0: time_s must increase")
    dev = np.abs(steps - dt)
    if dev.max() > DT_RTOL * dt:
        k = int(np.argmax(dev))
        raise DataError(
            f"response file {p!r}: time step {float(steps[k]):g} s at row {k + 1} differs from dt = {dt:g} s "
            f"by more than {DT_RTOL:g} * dt: samples must be uniform"
        )
    integrator = meta.get("integrator", ZOH)
    if integrator not in INTEGRATORS + (ZOH,):
        raise DataError(
            f"response file {p!r}: integrator {integrator!r} is not known: "
            f"expected one of {', '.join(INTEGRATORS + (ZOH,))}"
        )
    return Response(
        t=t,
        u=u,
        y=y,
        dt=dt,
        integrator=integrator,
        input_kind=meta.get("input_kind", _UNKNOWN),
        actuator=meta.get("actuator", _UNKNOWN),
        sensor=meta.get("sensor", _UNKNOWN),
        model=meta.get("model", _UNKNOWN),
    )


def _load_csv(p: str) -> Response:
    meta: dict[str, str] = {}
    header: list[str] | None = None
    rows: list[list[str]] = []
    with open(p, encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                if header is None and ":" in s:
                    key, _, value = s[1:].partition(":")
                    if key.strip() in _META_KEYS:
                        meta[key.strip()] = value.strip()
                continue
            fields = [c.strip() for c in s.split(",")]
            if header is None:
                header = fields
                missing = [c for c in _CSV_COLUMNS if c not in header]
                if missing:
                    raise DataError(
                        f"response file {p!r} lacks column(s) {', '.join(missing)}: its header is "
                        f"{','.join(header)!r}; expected {','.join(_CSV_COLUMNS)}"
                    )
                continue
            if len(fields) != len(header):
                raise DataError(f"response file {p!r} line {lineno} has {len(fields)} fields, the header {len(header)}")
            rows.append(fields)
    if header is None:
        raise DataError(f"response file {p!r} has no header: expected {','.join(_CSV_COLUMNS)}")
    cols = [header.index(c) for c in _CSV_COLUMNS]
    try:
        data = np.array([[float(r[c]) for c in cols] for r in rows], dtype=np.float64).reshape(-1, 3)
    except ValueError as exc:
        raise DataError(f"response file {p!r} has a value that is not a number: {exc}") from None
    return _finish(p, data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy(), meta)


def _load_npz(p: str) -> Response:
    try:
        with np.load(p, allow_pickle=False) as z:
            contents = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise DataError(f"response file {p!r} is not a readable NPZ archive: {' '.join(str(exc).split())}") from None
    missing = [k for k in ("t", "u", "y") if k not in contents]
    if missing:
        raise DataError(f"response file {p!r} lacks array(s) {', '.join(missing)}: expected t, u, y")
    arrays = [np.asarray(contents[k], dtype=np.float64) for k in ("t", "u", "y")]
    if any(a.ndim != 1 for a in arrays) or len({a.size for a in arrays}) != 1:
        raise DataError(f"response file {p!r}: t, u, y must be 1-D of one length, got {[a.shape for a in arrays]}")
    meta = {k: str(contents[k]) for k in _META_KEYS if k in contents}
    return _finish(p, *arrays, meta)


def load_response(path: str | os.PathLike) -> Response:
    """Read a Response from CSV or NPZ, chosen by extension.

    A CSV may come from elsewhere: it needs a header with the columns
    ``time_s``, ``force_N`` and ``displacement_m`` (in any order, extra
    columns ignored); without metadata lines, ``dt`` is the mean time step,
    ``integrator`` is ``"zoh"`` (physical data: exact samples with the force
    held over each step) and the names are ``"unknown"``.

    Raises
    ------
    DataError
        Missing file, missing columns, non-numeric or non-finite values,
        fewer than :data:`MIN_ROWS` rows, or time steps that deviate from
        ``dt`` by more than ``DT_RTOL * dt``.
    """
    p = os.fspath(path)
    kind = _kind_of(p)
    if not os.path.isfile(p):
        raise DataError(f"response file {p!r} does not exist")
    return _load_npz(p) if kind == ".npz" else _load_csv(p)
