"""The kitchen world: the iiwa14, the scene's objects as visual markers, and who holds what.

Objects are mocap bodies without collision (the objects are virtual, as in the
paper's hybrid digital twin). Picking attaches an object to the hand: it then
follows the end effector. Placing releases it at the location.
"""

from __future__ import annotations

import mujoco
import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot.iiwa14 import iiwa14_spec
from nudgebot.robot.mujoco_iiwa import MujocoRobot
from nudgebot.task.actions import ActionGeometry, SemanticAction, Verb
from nudgebot.task.scene import Scene

# Marker looks per category: (geom type, size, rgba)
_LOOKS = {
    "A": (mujoco.mjtGeom.mjGEOM_CYLINDER, (0.06, 0.05, 0.0), (0.85, 0.55, 0.2, 1.0)),
    "B": (mujoco.mjtGeom.mjGEOM_BOX, (0.10, 0.10, 0.005), (0.35, 0.45, 0.75, 0.9)),
    "C": (mujoco.mjtGeom.mjGEOM_SPHERE, (0.03, 0.0, 0.0), (0.3, 0.75, 0.3, 1.0)),
}


def marker_name(object_name: str) -> str:
    return "obj_" + object_name.replace(" ", "_")


def build_kitchen_model(scene: Scene) -> mujoco.MjModel:
    """The iiwa14 MJCF plus one mocap marker body per object."""
    spec = iiwa14_spec()
    for obj in scene.objects:
        kind, size, rgba = _LOOKS[obj.category]
        body = spec.worldbody.add_body(name=marker_name(obj.name), pos=list(obj.position), mocap=True)
        body.add_geom(type=kind, size=list(size), rgba=list(rgba), contype=0, conaffinity=0,
                      pos=[0.0, 0.0, size[1] if kind == mujoco.mjtGeom.mjGEOM_CYLINDER else size[2]])
    try:
        return spec.compile()
    except ValueError as error:
        raise NudgebotError(f"kitchen model does not compile: {error}") from None


class KitchenWorld:
    """State: the robot, object positions (name -> (3,) m world), holdings."""

    def __init__(self, scene: Scene, geometry: ActionGeometry = ActionGeometry()) -> None:
        self.geometry = geometry
        self.model = build_kitchen_model(scene)
        self.robot = MujocoRobot(self.model)
        self.robot.connect()
        self._scene = scene
        self.positions = {o.name: np.array(o.position, dtype=float) for o in scene.objects}
        self.robot_holding = scene.robot_holding
        self.human_holding = scene.human_holding
        self._mocap = {o.name: int(self.model.body_mocapid[self.model.body(marker_name(o.name)).id])
                       for o in scene.objects}
        self._mocap_pos = self.robot.data.mocap_pos  # (n_mocap, 3) m world, a view into MjData
        self._held_offset = np.array([0.0, 0.0, -geometry.pick_height_m])  # (3,) m world: a held object from the EE
        self._held_offset.setflags(write=False)
        self._sync_markers()

    @property
    def scene(self) -> Scene:
        """An immutable snapshot of the current positions and holdings."""
        scene = self._scene.with_holdings(robot=None, human=None)
        for name, position in self.positions.items():
            # a held object is wherever the hand is; the snapshot keeps where it last stood
            if name != self.robot_holding and tuple(position) != scene[name].position:
                scene = scene.with_position(name, position)
        self._scene = scene
        return scene.with_holdings(robot=self.robot_holding, human=self.human_holding)

    def follow_hand(self, ee_position: np.ndarray) -> None:
        """Move the held object with the end effector (call at any rate; markers are visual)."""
        name = self.robot_holding
        if name is not None:
            position = self.positions[name] = ee_position + self._held_offset
            self._mocap_pos[self._mocap[name]] = position

    def apply_effect(self, action: SemanticAction, ee_position: np.ndarray) -> str | None:
        """Attach on pick, release on place; returns "attached"/"released"/None."""
        if action.verb is Verb.PICK:
            if self.robot_holding is not None:
                raise NudgebotError(f"cannot pick {action.item!r}: already holding {self.robot_holding!r}")
            self.robot_holding = action.item
            self.follow_hand(ee_position)
            return "attached"
        if action.verb is Verb.PLACE:
            if self.robot_holding is None:
                raise NudgebotError(f"cannot place at {action.item!r}: holding nothing")
            item = self.robot_holding
            self.positions[item] = self.positions[action.item].copy()
            self.robot_holding = None
            self._sync_markers(item)
            return "released"
        return None

    def _sync_markers(self, only: str | None = None) -> None:
        names = self.positions if only is None else (only,)
        for name in names:
            self._mocap_pos[self._mocap[name]] = self.positions[name]
