"""The arm's shape from its own MuJoCo model, for 3D views and recordings.

The iiwa's is the shipped MJCF (primitives); the FR3's is franky-sim's (visual meshes). Geoms are
described once, in the frame of their body; a pose is then the bodies' world poses for joint angles
``q``, from MuJoCo's forward kinematics (``xpos``, ``xquat``), so nothing is drawn by hand.
"""

from __future__ import annotations

import base64
import importlib.util
import threading
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot.base import Robot
from nudgebot.robot.iiwa.arm import MujocoRobot
from nudgebot.robot.iiwa.model import JOINT_NAMES as IIWA_JOINTS
from nudgebot.robot.iiwa.model import load_model

FR3_JOINTS = tuple(f"fr3_joint{i}" for i in range(1, 8))
FR3_VISUAL_GROUP = 2      # franky-sim's visual meshes (group 3 is collision)
_TYPES = {int(mujoco.mjtGeom.mjGEOM_PLANE): "plane", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
          int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule", int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
          int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_BOX): "box",
          int(mujoco.mjtGeom.mjGEOM_MESH): "mesh"}
_MESH = int(mujoco.mjtGeom.mjGEOM_MESH)


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


@dataclass(frozen=True)
class Geom:
    """One shown geom: ``type`` (a MuJoCo name), ``size`` (MuJoCo's, m), ``pos`` (3,) m and ``quat``
    (4,) wxyz in its body's frame, ``rgba``, ``body`` (index into ArmModel.bodies), ``mesh`` (index or -1)."""

    name: str
    type: str
    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    rgba: tuple[float, float, float, float]
    body: int
    mesh: int


class ArmModel:
    """An arm's MuJoCo model, its shown geoms, and body poses for joint angles (thread-safe)."""

    def __init__(self, name: str, model: mujoco.MjModel, joints: tuple[str, ...], group: int | None = None) -> None:
        self.name = name
        self._model = model
        self._data = mujoco.MjData(model)
        self._lock = threading.Lock()
        try:
            self._qpos = np.array([model.jnt_qposadr[model.joint(j).id] for j in joints])
        except KeyError as error:
            raise NudgebotError(f"{name} model: expected joints {', '.join(joints)}: {error}") from None
        shown = [g for g in range(model.ngeom) if int(model.geom_type[g]) in _TYPES
                 and (group is None or model.geom_group[g] == group) and model.geom_rgba[g][3] > 0.0]
        body_ids = sorted({int(model.geom_bodyid[g]) for g in shown})
        self._body_ids = np.array(body_ids, dtype=int)
        mesh_ids = sorted({int(model.geom_dataid[g]) for g in shown if int(model.geom_type[g]) == _MESH})
        self._mesh_ids = mesh_ids
        self.bodies = tuple(model.body(b).name for b in body_ids)
        self.geoms = tuple(self._geom(g, body_ids.index(int(model.geom_bodyid[g])), mesh_ids) for g in shown)

    def _geom(self, g: int, body: int, mesh_ids: list[int]) -> Geom:
        m = self._model
        mat = int(m.geom_matid[g])
        rgba = m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g]
        kind = _TYPES[int(m.geom_type[g])]
        return Geom(m.geom(g).name, kind, tuple(map(float, m.geom_size[g])), tuple(map(float, m.geom_pos[g])),
                    tuple(map(float, m.geom_quat[g])), tuple(map(float, rgba)), body,
                    mesh_ids.index(int(m.geom_dataid[g])) if kind == "mesh" else -1)

    def mesh(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """(V, 3) float32 m vertices and (F, 3) int32 faces of shown mesh ``index``, in the geom's frame."""
        m, mesh = self._model, self._mesh_ids[index]
        v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
        return m.mesh_vert[v0:v0 + nv].astype(np.float32), m.mesh_face[f0:f0 + nf].astype(np.int32)

    def description(self) -> dict:
        """JSON: the arm's name, body names, geoms, and meshes as base64 little-endian float32/int32."""
        meshes = []
        for i in range(len(self._mesh_ids)):
            vert, face = self.mesh(i)
            meshes.append({"vertices": _b64(vert.astype("<f4")), "faces": _b64(face.astype("<i4"))})
        return {"arm": self.name, "bodies": list(self.bodies),
                "geoms": [{"name": g.name, "type": g.type, "size": g.size, "pos": g.pos, "quat": g.quat,
                           "rgba": g.rgba, "body": g.body, "mesh": g.mesh} for g in self.geoms],
                "meshes": meshes}

    def body_poses(self, q: np.ndarray) -> np.ndarray:
        """(B, 7) world poses [x, y, z (m), qw, qx, qy, qz] of :attr:`bodies` for joint angles ``q`` (7,) rad."""
        with self._lock:
            self._data.qpos[self._qpos] = q
            mujoco.mj_kinematics(self._model, self._data)
            return np.concatenate((self._data.xpos[self._body_ids], self._data.xquat[self._body_ids]), axis=1)


def iiwa_model() -> ArmModel:
    """The simulated iiwa14 from the shipped MJCF (its table plane included)."""
    return ArmModel("iiwa14", load_model(), IIWA_JOINTS)


def fr3_model() -> ArmModel:
    """The FR3 from franky-sim's MJCF and visual meshes; NudgebotError without franky-sim."""
    spec_found = importlib.util.find_spec("franky_sim")
    if spec_found is None or spec_found.origin is None:
        raise NudgebotError("the FR3's model comes from franky-sim: pip install franky-sim")
    assets = Path(spec_found.origin).parent / "assets"
    try:
        spec = mujoco.MjSpec.from_file(str(assets / "fr3.xml"))
        spec.meshdir = str(assets / "meshes")
        model = spec.compile()
    except ValueError as error:
        raise NudgebotError(f"franky-sim's FR3 model does not compile: {error}") from None
    return ArmModel("fr3", model, FR3_JOINTS, group=FR3_VISUAL_GROUP)


def arm_model_for(robot: Robot) -> ArmModel:
    """The model of the arm ``robot`` drives: the iiwa in simulation, else an FR3."""
    return iiwa_model() if isinstance(robot, MujocoRobot) else fr3_model()
