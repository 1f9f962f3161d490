"""The world of a real arm with a hand: a completed pick closes the hand, a completed place opens it.

The bookkeeping is :class:`nudgebot.task.world.ObjectWorld`'s; the hand's commands go to its own
process (:class:`nudgebot.robot.franka.hand_process.HandProcess`) and return at once, so the control
loop never waits for the fingers. Their results are kept in order (:attr:`hand_results`).
"""

from __future__ import annotations

import numpy as np

from nudgebot.robot.franka.hand_process import HandProcess
from nudgebot.task.actions import ActionGeometry, SemanticAction
from nudgebot.task.scene import Scene
from nudgebot.task.world import ObjectWorld


class HandWorld(ObjectWorld):
    """grasp_width_m: the width the fingers close to (they stop at the object); grasp_force_n: N."""

    def __init__(self, scene: Scene, hand: HandProcess, geometry: ActionGeometry = ActionGeometry(),
                 grasp_width_m: float = 0.0, grasp_force_n: float = 20.0) -> None:
        super().__init__(scene, geometry)
        self.hand = hand
        self.grasp_width_m = grasp_width_m
        self.grasp_force_n = grasp_force_n

    @property
    def hand_results(self) -> list[dict]:
        return list(self.hand.results)

    def apply_effect(self, action: SemanticAction, ee_position: np.ndarray) -> str | None:
        effect = super().apply_effect(action, ee_position)
        if effect == "attached":
            self.hand.request("grasp", width_m=self.grasp_width_m, force_n=self.grasp_force_n)
        elif effect == "released":
            self.hand.request("open")
        return effect
