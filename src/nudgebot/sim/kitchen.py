"""The kitchen world: the iiwa14, the scene's objects as visual markers, and who holds what.

Objects are mocap bodies without collision (the objects are virtual, as in the
paper's hybrid digital twin). The bookkeeping of positions and holdings is
:class:`nudgebot.task.world.ObjectWorld`'s; this world moves the markers with it. An item the robot
holds hangs on its hand with its weight (``mass_kg``): a load in the physics, whatever the arm's
model of it (its payload) says.
"""

from __future__ import annotations

import mujoco
import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.robot.iiwa.arm import MujocoRobot
from nudgebot.robot.iiwa.model import iiwa14_spec
from nudgebot.task.actions import ActionGeometry, SemanticAction
from nudgebot.task.scene import Scene
from nudgebot.task.world import ObjectWorld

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


class KitchenWorld(ObjectWorld):
    """The simulated iiwa (``robot``, also the physics stepper) and the objects as markers it can be seen with.
    ``force_estimate``: the arm's external-force estimate, ``"observer"`` (a real arm's) or ``"exact"``."""

    def __init__(self, scene: Scene, geometry: ActionGeometry = ActionGeometry(),
                 force_estimate: str = "observer") -> None:
        super().__init__(scene, geometry)
        self.model = build_kitchen_model(scene)
        self.robot = MujocoRobot(self.model, force_estimate=force_estimate)
        self.robot.connect()
        self._mocap = {o.name: int(self.model.body_mocapid[self.model.body(marker_name(o.name)).id])
                       for o in scene.objects}
        self._mocap_pos = self.robot.data.mocap_pos  # (n_mocap, 3) m world, a view into MjData
        for name in self.positions:
            self.moved(name)
        self._load_hand()

    def apply_effect(self, action: SemanticAction, ee_position: np.ndarray) -> str | None:
        effect = super().apply_effect(action, ee_position)
        self._load_hand()
        return effect

    def _load_hand(self) -> None:
        """The held item's weight on the hand (nothing held: none)."""
        held = self.robot_holding
        self.robot.set_hand_load(self.scene[held].mass_kg if held is not None else 0.0)

    def moved(self, name: str) -> None:
        self._mocap_pos[self._mocap[name]] = self.positions[name]
