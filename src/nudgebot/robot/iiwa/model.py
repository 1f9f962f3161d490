"""The KUKA LBR iiwa 14 R820 model: the shipped MJCF, its names, torque limits and home pose."""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from nudgebot.errors import NudgebotError

__all__ = ["ACTUATOR_NAMES", "EE_BODY", "EE_SITE", "HOME_Q", "JOINT_NAMES", "TORQUE_LIMITS_NM", "ArmIndices", "arm_indices",
           "check_within_limits", "iiwa14_spec", "iiwa14_xml", "load_model"]

JOINT_NAMES = tuple(f"iiwa_joint{i}" for i in range(1, 8))
ACTUATOR_NAMES = tuple(f"iiwa_motor{i}" for i in range(1, 8))
EE_SITE = "ee"
EE_BODY = "iiwa_link7"
TORQUE_LIMITS_NM = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])  # (7,)

# Home: EE at (0.5, 0.0, 0.35) m, flange z axis pointing straight down, elbow
# up, all joints ≥ 17° inside their limits. Solved once by damped least
# squares; tests/robot/iiwa/test_iiwa_arm.py checks the pose.
HOME_Q = np.array([0.0, 0.4784134, 0.0, -1.7896341, 0.0, 0.8735452, 0.0])  # (7,) rad

_ASSET = "assets/iiwa14.xml"


def iiwa14_xml() -> str:
    """The shipped MJCF of the iiwa14 (with table plane) as a string."""
    return importlib.resources.files("nudgebot.robot.iiwa").joinpath(_ASSET).read_text(encoding="utf-8")


def iiwa14_spec() -> mujoco.MjSpec:
    """An editable ``MjSpec`` of the shipped model: add markers, then ``compile()``."""
    return mujoco.MjSpec.from_string(iiwa14_xml())


def load_model(path: str | os.PathLike[str] | None = None, *, xml: str | None = None) -> mujoco.MjModel:
    """Compile a model: the shipped iiwa14 by default, else an MJCF file or string.

    Raises NudgebotError for a missing file or an MJCF that does not compile.
    """
    if path is not None and xml is not None:
        raise NudgebotError("load_model: give either a path or an xml string, not both")
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise NudgebotError(f"MJCF file not found: {str(p)!r} (expected an existing .xml file)")
        source = p.read_text(encoding="utf-8")
    else:
        source = iiwa14_xml() if xml is None else xml
    try:
        return mujoco.MjModel.from_xml_string(source)
    except ValueError as exc:  # MuJoCo reports parse/compile errors as ValueError
        raise NudgebotError(f"MJCF does not compile: {exc}") from exc


class ArmIndices(NamedTuple):
    """Where the iiwa14 sits in a compiled model: joint ids (7,), the EE site and body ids, and the
    contiguous qpos, dof and actuator slices (7 each)."""

    joint_ids: np.ndarray
    site: int
    body: int
    qpos: slice
    dof: slice
    actuator: slice


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        kind = obj.name[6:].lower()
        raise NudgebotError(f"model has no {kind} named {name!r} (expected the iiwa14 MJCF)")
    return i


def arm_indices(model: mujoco.MjModel) -> ArmIndices:
    """The iiwa14's indices in ``model`` (any model that contains its MJCF), else a NudgebotError."""
    joint_ids = np.array([_id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES])
    actuators = np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ACTUATOR_NAMES])
    slices = []
    for what, adr in (("qpos", model.jnt_qposadr[joint_ids]), ("dof", model.jnt_dofadr[joint_ids]),
                      ("actuator", actuators)):
        if not np.array_equal(adr, np.arange(adr[0], adr[0] + 7)):
            raise NudgebotError(f"the iiwa14 {what} indices must be contiguous, got {adr.tolist()}")
        slices.append(slice(int(adr[0]), int(adr[0]) + 7))
    return ArmIndices(joint_ids, _id(model, mujoco.mjtObj.mjOBJ_SITE, EE_SITE),
                      _id(model, mujoco.mjtObj.mjOBJ_BODY, EE_BODY), *slices)


def check_within_limits(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, name: str) -> None:
    """``q`` (7,) rad within ``lower`` … ``upper`` (7,) rad, the joint limits, else a NudgebotError naming ``name``."""
    bad = (q < lower) | (q > upper)
    if np.any(bad):
        raise NudgebotError(
            f"{name} outside the joint limits at joints {np.flatnonzero(bad) + 1}: "
            f"expected {np.round(lower, 4)} ≤ {name} ≤ {np.round(upper, 4)} rad"
        )
