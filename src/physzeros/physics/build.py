"""Chains as MuJoCo models: :class:`~physzeros.algebra.chain.ChainSpec` -> ``mujoco.MjSpec`` -> MJCF text.

The MJCF idiom is described in :mod:`physzeros.algebra.chain`; numbers are
written at :data:`~physzeros.algebra.chain.XML_PRECISION` significant digits,
so the same spec always gives the same bytes.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco

import physzeros.physics.mjcf  # noqa: F401  (importing it turns MuJoCo's log lines into Python warnings)
from physzeros.algebra.chain import ACTUATOR_NAME, SENSOR_NAME, XML_PRECISION, ChainSpec, _round
from physzeros.algebra.integrators import SIMULATED

__all__ = ["MJ_INTEGRATORS", "integrator_enum", "integrator_name", "to_spec", "to_xml"]

#: MuJoCo's enum value of each simulated integrator, by its MJCF name.
MJ_INTEGRATORS = {name: getattr(mujoco.mjtIntegrator, f"mjINT_{name.upper()}") for name in SIMULATED}

_SPACING = 1.0  # m, x distance between the bodies' frames (cosmetic: slides start at 0)
_INERTIA_PER_MASS = 1e-3  # m^2, diaginertia = 1e-3 * m (a 5 cm sphere); irrelevant to slides


def integrator_enum(name: str) -> mujoco.mjtIntegrator:
    """MuJoCo's enum for an integrator named as in MJCF (one of ``SIMULATED``)."""
    return MJ_INTEGRATORS[name]


def integrator_name(model: mujoco.MjModel) -> str | None:
    """The MJCF name of ``model``'s integrator, or None when it has no closed-form map here."""
    code = model.opt.integrator  # read once: each ``model.opt`` is a new wrapper
    return next((k for k, v in MJ_INTEGRATORS.items() if v == code), None)


def _fmt(x: float) -> str:
    """``x`` as MJCF text at :data:`XML_PRECISION` significant digits; ``-0`` -> ``0``."""
    s = f"{float(x):.{XML_PRECISION}g}"
    return "0" if s in ("0", "-0") else s


def _joint(i: int) -> str:
    return f"x{i + 1}"


def to_spec(spec: ChainSpec) -> mujoco.MjSpec:
    """Build the chain as a ``mujoco.MjSpec`` (see the module docstring for the idiom).

    Numbers are rounded to :data:`XML_PRECISION` significant digits, so that
    ``to_spec(spec).compile()`` and the model compiled from :func:`to_xml` are
    identical.

    Parameters
    ----------
    spec : ChainSpec

    Returns
    -------
    mujoco.MjSpec
        Not yet compiled.
    """
    s = mujoco.MjSpec()
    s.modelname = spec.name
    s.option.timestep = _round(spec.timestep)
    s.option.gravity = [0.0, 0.0, 0.0]
    s.option.integrator = MJ_INTEGRATORS[spec.integrator]
    for i, m in enumerate(spec.masses):
        body = s.worldbody.add_body(name=f"mass{i + 1}", pos=[i * _SPACING, 0.0, 0.0])
        body.explicitinertial = True
        body.mass = _round(m)
        body.ipos = [0.0, 0.0, 0.0]
        body.inertia = [_round(_INERTIA_PER_MASS * m)] * 3
        body.add_joint(name=_joint(i), type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    for name, i, j, k in spec.springs():
        t = s.add_tendon(name=name, stiffness=[_round(k), 0.0, 0.0], springlength=[0.0, 0.0])
        t.wrap_joint(_joint(i), -1.0)
        t.wrap_joint(_joint(j), 1.0)
    for name, weights in (("drive_path", spec.b), ("pickup_path", spec.c)):
        t = s.add_tendon(name=name, springlength=[0.0, 0.0])
        for i, w in enumerate(weights):
            if w != 0.0:
                t.wrap_joint(_joint(i), _round(w))
    act = s.add_actuator(name=ACTUATOR_NAME, trntype=mujoco.mjtTrn.mjTRN_TENDON, target="drive_path")
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    s.add_sensor(
        name=SENSOR_NAME,
        type=mujoco.mjtSensor.mjSENS_TENDONPOS,
        objtype=mujoco.mjtObj.mjOBJ_TENDON,
        objname="pickup_path",
    )
    return s


def to_xml(spec: ChainSpec) -> str:
    """The chain as MJCF text, numbers at :data:`XML_PRECISION` significant digits.

    ``MjSpec.to_xml`` writes the document; its numbers (6 significant digits in
    MuJoCo 4) are then rewritten from the spec at full precision, the motor is
    spelled ``<motor>``, and the layout is normalised, so the same spec always
    gives the same bytes.

    Parameters
    ----------
    spec : ChainSpec

    Returns
    -------
    str
        An MJCF document ending in a newline.
    """
    root = ET.fromstring(to_spec(spec).to_xml())
    option = root.find("option")
    assert option is not None  # to_spec always writes <option>
    option.set("timestep", _fmt(spec.timestep))
    bodies = {b.get("name"): b for b in root.iter("body")}
    for i, m in enumerate(spec.masses):
        inertial = bodies[f"mass{i + 1}"].find("inertial")
        assert inertial is not None  # to_spec gives every mass body an <inertial>
        inertial.set("mass", _fmt(m))
        inertial.set("diaginertia", " ".join([_fmt(_round(_INERTIA_PER_MASS * m))] * 3))
    tendons = {t.get("name"): t for t in root.iter("fixed")}
    for name, _, _, k in spec.springs():
        tendons[name].set("stiffness", _fmt(k))
    for name, weights in (("drive_path", spec.b), ("pickup_path", spec.c)):
        joints = tendons[name].findall("joint")
        nonzero = [w for w in weights if w != 0.0]
        if len(joints) != len(nonzero):  # pragma: no cover - guards MjSpec's writer
            raise RuntimeError(f"MjSpec wrote {len(joints)} joints for tendon {name!r}, expected {len(nonzero)}")
        for el, w in zip(joints, nonzero):
            el.set("coef", _fmt(w))
    act = root.find("actuator/general")
    if act is not None:
        act.tag = "motor"
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


