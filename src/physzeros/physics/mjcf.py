"""Loading MJCF files and choosing the actuator and the sensor of an experiment.

This is the one place that turns a path into an ``mujoco.MjModel`` and a
user's ``--actuator`` / ``--sensor`` name into an index, so that analysis and
simulation see the same model and the same pair.

MuJoCo's own warnings ("Nan, Inf or huge value in QACC ...") would otherwise
go to stdout as ``WARNING: ...`` lines (into a JSON answer) and append to a
``MUJOCO_LOG.TXT`` in whatever folder the user stands in. Importing this module
installs a handler (:func:`capture_mujoco_warnings`) that turns each into a
Python :class:`MujocoWarning` instead, which the CLI prints as one line.
"""

from __future__ import annotations

import functools
import hashlib
import os
import threading
import warnings
from dataclasses import dataclass

import mujoco
import numpy as np

from physzeros.errors import ModelError, PhyszerosWarning, SelectionError

__all__ = [
    "MujocoWarning",
    "Selection",
    "LARGEST",
    "capture_mujoco_warnings",
    "check_numbers",
    "load_model",
    "load_model_bytes",
    "load_model_string",
    "model_bytes",
    "model_sha256",
    "layout",
    "select",
]


class MujocoWarning(PhyszerosWarning, RuntimeWarning):
    """A warning MuJoCo raised (its text as the message), e.g. an unstable simulation."""


def _on_mujoco_warning(message: str) -> None:
    try:
        warnings.warn(" ".join(str(message).split()), MujocoWarning, stacklevel=2)
    except Exception:  # noqa: BLE001 - an exception must not cross MuJoCo's C frames; the filter said "error"
        pass


def capture_mujoco_warnings() -> None:
    """Route MuJoCo's warnings to Python's :mod:`warnings` as :class:`MujocoWarning`.

    MuJoCo then writes no ``MUJOCO_LOG.TXT`` and prints no ``WARNING:`` line;
    installed on import of this module (idempotent).
    """
    mujoco.set_mju_user_warning(_on_mujoco_warning)


capture_mujoco_warnings()


@dataclass(frozen=True)
class Selection:
    """The actuator and sensor an experiment uses.

    Attributes
    ----------
    actuator_id, sensor_id : int
        Indices into ``model.actuator_*`` and ``model.sensor_*``.
    actuator, sensor : str
        Their names (``"actuator<i>"`` / ``"sensor<i>"`` when unnamed).
    """

    actuator_id: int
    sensor_id: int
    actuator: str
    sensor: str


def load_model(path: str | os.PathLike) -> mujoco.MjModel:
    """Compile the MJCF file at ``path``.

    Raises
    ------
    ModelError
        The file is missing, empty, not XML, or MuJoCo refuses to compile it.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ModelError(f"model file {path!r} does not exist: give the path of an MJCF (.xml) file")
    if _blank(path):
        raise ModelError(f"model file {path!r} is empty: give an MJCF file with a <mujoco> root element")
    try:
        model = mujoco.MjModel.from_xml_path(path)
    except ValueError as exc:
        raise ModelError(f"model file {path!r} is not valid MJCF: {_one_line(exc)}") from None
    check_numbers(model, f"model file {path!r}")
    return model


#: Largest magnitude of a model number that physzeros takes: its square is still a finite double
#: (the linearisation multiplies two such numbers, e.g. a gear into a sensor weight).
LARGEST = float(np.sqrt(np.finfo(float).max))

_CHECKED = (  # (MjModel field, the element, its unit, the object type naming it)
    ("body_mass", "body", "mass", "kg", mujoco.mjtObj.mjOBJ_BODY),
    ("body_inertia", "body", "inertia", "kg m^2", mujoco.mjtObj.mjOBJ_BODY),
    ("jnt_stiffness", "joint", "stiffness", "N/m or N m/rad", mujoco.mjtObj.mjOBJ_JOINT),
    ("tendon_stiffness", "tendon", "stiffness", "N/m", mujoco.mjtObj.mjOBJ_TENDON),
    ("actuator_gear", "actuator", "gear", "", mujoco.mjtObj.mjOBJ_ACTUATOR),
    ("dof_armature", "dof", "armature", "kg", mujoco.mjtObj.mjOBJ_DOF),
)


def check_numbers(model: mujoco.MjModel, where: str) -> None:
    """Refuse a compiled model whose masses, inertias, stiffnesses, gears or armatures are not
    finite or so large that their square overflows (:data:`LARGEST`): every later result would
    be an infinity or NaN, never a number.

    Raises
    ------
    ModelError
        Naming the element, the value and the fix.
    """
    for fld, kind, what, unit, obj in _CHECKED:
        values = np.asarray(getattr(model, fld), dtype=float)
        bad = ~np.isfinite(values) | (np.abs(values) > LARGEST)
        if values.ndim > 1:  # a row per element: show its worst entry
            worst = np.where(bad, np.inf, np.abs(np.nan_to_num(values))).argmax(axis=1) if values.size else []
            bad = bad.any(axis=1)
            values = values[np.arange(values.shape[0]), worst] if values.size else values[:, 0]
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            name = mujoco.mj_id2name(model, obj, i) or f"{kind} {i}"
            raise ModelError(
                f"{where}: {kind} {name!r} has {what} {float(values[i])!r}{' ' + unit if unit else ''}: physzeros needs "
                f"finite values below {LARGEST:.3g} in magnitude (their squares stay finite); rescale the units"
            )
    if not (np.isfinite(model.opt.timestep) and model.opt.timestep > 0):
        raise ModelError(f"{where}: option timestep {float(model.opt.timestep)!r} s: give a positive finite timestep")


def _blank(path: str) -> bool:
    """Whether the whole file is whitespace (read in blocks: a long run of spaces may precede garbage)."""
    with open(path, "rb") as f:
        while block := f.read(1 << 16):
            if block.strip():
                return False
    return True


def model_mjb(model: mujoco.MjModel, out: np.ndarray | None = None) -> np.ndarray:
    """:func:`model_bytes` as a uint8 array (``mj_saveModel``), written into ``out`` when given
    (``mujoco.mj_sizeModel(model)`` bytes)."""
    if out is None:
        out = np.empty(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, out)
    return out


def model_bytes(model: mujoco.MjModel) -> bytes:
    """The compiled model in MuJoCo's binary MJB form (``mj_saveModel``): everything the
    model's behaviour depends on (every ``<include>``d file, meshes, compiler results),
    none of the XML's comments or formatting."""
    return model_mjb(model).tobytes()


def model_sha256(model: mujoco.MjModel) -> str:
    """SHA-256 (hex) of :func:`model_bytes`: equal for models that compile equal."""
    return hashlib.sha256(model_bytes(model)).hexdigest()


def load_model_bytes(data: bytes) -> mujoco.MjModel:
    """The model saved by :func:`model_bytes` (a fresh copy)."""
    try:
        return mujoco.MjModel.from_binary_path("model.mjb", assets={"model.mjb": bytes(data)})
    except ValueError as exc:
        raise ModelError(f"compiled model bytes are not a MuJoCo model: {_one_line(exc)}") from None


def load_model_string(xml: str) -> mujoco.MjModel:
    """Compile an MJCF document given as a string (see :func:`load_model`)."""
    if not xml.strip():
        raise ModelError("MJCF string is empty: give a document with a <mujoco> root element")
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ModelError(f"MJCF string is not valid MJCF: {_one_line(exc)}") from None
    check_numbers(model, "MJCF string")
    return model


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _names(model: mujoco.MjModel, objtype: mujoco.mjtObj, count: int, stem: str) -> list[str]:
    out = []
    for i in range(count):
        name = mujoco.mj_id2name(model, objtype, i)
        out.append(name if name else f"{stem}{i}")
    return out


def _pick(names: list[str], wanted: str | None, kind: str, flag: str) -> int:
    if not names:
        raise SelectionError(f"the model has no {kind}: add one {kind} to the MJCF file")
    if wanted is None:
        if len(names) > 1:
            raise SelectionError(
                f"the model has {len(names)} {kind}s ({', '.join(names)}): choose one with {flag} NAME"
            )
        return 0
    if wanted not in names:
        raise SelectionError(f"no {kind} named {wanted!r}: the model has {', '.join(names)}")
    return names.index(wanted)


#: The size fields of ``MjModel`` (``nq``, ``nv``, ..., ``nbuffer``, ``narena``): equal sizes, equal data layout
#: (filled in place at the first use, a memo of the default pool's state: ``validate.experiment._MEMOS``).
_SIZE_FIELDS: list[str] = []
#: Whether ``MjModel._sizes`` (every size at once, one array) holds all of :data:`_SIZE_FIELDS`.
_SIZES_AT_ONCE: list[bool] = []


def shares_assets(model: mujoco.MjModel) -> bool:
    """Whether ``model`` has meshes, textures, height fields, skins, flexes or plugins: parts a
    ``mujoco.batch.Batch`` shares between the models it writes out (``get_model``), so that a scratch
    model of its layout cannot stand for it."""
    return bool(model.nmesh or model.ntex or model.nhfield or model.nskin or model.nflex or model.nplugin)


def layout(model: mujoco.MjModel) -> tuple:
    """What fixes an ``MjData``'s layout: MuJoCo's compilation signature and every size of the model.

    Models of equal keys share one data layout (``mujoco.batch`` can run them together, one ``MjData`` serves
    them all).

    The sizes are read at once from ``MjModel._sizes`` (0.4 us) where the
    bindings have it and it names every size field (checked once), else one
    by one (16 us; :func:`_layout_by_field`, the twin: equal keys, tested).
    """
    if not _SIZES_AT_ONCE:
        _layout_by_field(model)
        names = getattr(model, "_size_fields", ())
        _SIZES_AT_ONCE.append(isinstance(getattr(model, "_sizes", None), np.ndarray) and len(names) == len(model._sizes)
                              and set(_SIZE_FIELDS) <= set(names))
    if _SIZES_AT_ONCE[0]:
        return (int(model.signature), model._sizes.tobytes())
    return _layout_by_field(model)


def _layout_by_field(model: mujoco.MjModel) -> tuple:
    """:func:`layout`'s key from each size field by name."""
    if not _SIZE_FIELDS:
        _SIZE_FIELDS.extend(sorted(a for a in dir(model) if a.startswith("n") and isinstance(getattr(model, a), int)))
    return (int(model.signature),) + tuple(getattr(model, a) for a in _SIZE_FIELDS)


def select(model: mujoco.MjModel, *, actuator: str | None = None, sensor: str | None = None) -> Selection:
    """Choose the actuator and sensor of the experiment by name.

    With a name of ``None`` the model must have exactly one actuator (sensor).

    Raises
    ------
    SelectionError
        None, several without a name, or an unknown name.
    """
    act_names = _names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu, "actuator")
    sen_names = _names(model, mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor, "sensor")
    ia = _pick(act_names, actuator, "actuator", "--actuator")
    js = _pick(sen_names, sensor, "sensor", "--sensor")
    return Selection(actuator_id=ia, sensor_id=js, actuator=act_names[ia], sensor=sen_names[js])


#: One thread's field-shape template of :func:`new_batch`: (layout key, MjData) or absent.
_TEMPLATE = threading.local()


def new_batch(model: mujoco.MjModel, nsim: int, nthread: int = 0, *, template: bool = True):
    """``mujoco.batch.Batch(model, nsim, nthread)``, its field-shape template a data kept per thread for the layout.

    A batch makes an ``MjData`` of its model at its first bind or record
    (``Batch._data``, 0.7-1 ms, more than a short batch's own cost), only
    to read the shapes and dtypes of MjData's fields; an ``MjData`` of any
    model of the same :func:`layout` has the same. This one is made once
    per thread and layout and never written to (nor read for its values).
    ``template=False``, or a ``mujoco.batch`` without that cached template:
    the plain batch, the twin (the same fields, shapes and records, tested).
    Its named views (``batch.joint(name)``) would read the template model's
    names: a batch made here serves ``bind``, ``rollout`` and ``forward``.
    """
    from mujoco import batch as mj_batch

    b = mj_batch.Batch(model, nsim, nthread)
    if template and isinstance(type(b).__dict__.get("_data"), functools.cached_property):
        key = layout(model)
        held = getattr(_TEMPLATE, "held", None)
        if held is None or held[0] != key:
            held = (key, mujoco.MjData(model))
            _TEMPLATE.held = held
        b.__dict__["_data"] = held[1]  # the cached property's value, as its first read would leave it
    return b
