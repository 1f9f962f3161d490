"""The momentum observer on the simulated iiwa14, whose M, C and g MuJoCo knows exactly."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.robot.iiwa.arm import MujocoRobot
from nudgebot.robot.momentum_observer import MomentumObserver, MomentumObserverConfig, external_wrench

STIFFNESS = np.array([400.0, 400.0, 400.0, 0.0, 0.0, 0.0])  # N/m: a spring holds the EE position
DAMPING = np.array([60.0, 60.0, 60.0, 4.0, 4.0, 4.0])  # N·s/m, N·m·s/rad


class Bench:
    """The iiwa14 under a Cartesian spring-damper, with the observer fed from MuJoCo's own dynamics."""

    def __init__(self) -> None:
        self.robot = MujocoRobot()
        self.robot.connect()
        self.m, self.d = self.robot.model, self.robot.data
        self.scratch = mujoco.MjData(self.m)  # for g(q) alone: the same q at rest
        self.mass = np.zeros((7, 7))  # (7, 7) kg·m², armature included
        self.observer = MomentumObserver(MomentumObserverConfig(gain_per_s=50.0))
        self.anchor = self.robot.read().ee_position.copy()  # (3,) m world
        self._sample()

    def _sample(self) -> np.ndarray:
        """One observer update from the state the last step left; returns r (7,) N·m."""
        m, d = self.m, self.d
        mujoco.mj_fullM(m, d, self.mass)
        self.scratch.qpos[:] = d.qpos
        self.scratch.qvel[:] = 0.0
        mujoco.mj_forward(m, self.scratch)
        gravity = self.scratch.qfrc_bias.copy()  # (7,) N·m
        coriolis = d.qfrc_bias - gravity  # (7,) N·m, C q̇
        # the torque on the links besides the external one, as joint torque sensors would read it
        tau = d.qfrc_actuator + d.qfrc_passive + d.qfrc_constraint  # (7,) N·m
        return self.observer.update(self.mass, coriolis, gravity, tau, d.qvel.copy(), self.robot.timestep_s)

    def run(self, seconds: float, anchor_velocity: np.ndarray | None = None) -> list[np.ndarray]:
        """Hold the EE at the (moving) anchor for ``seconds``; the EE wrench estimates (6,) per step."""
        wrenches = []
        for _ in range(int(round(seconds / self.robot.timestep_s))):
            s = self.robot.read()
            if anchor_velocity is not None:
                self.anchor = self.anchor + anchor_velocity * self.robot.timestep_s
            error = np.concatenate((self.anchor - s.ee_position, np.zeros(3)))  # (6,) m, rotation free
            self.robot.send_wrench(STIFFNESS * error - DAMPING * s.ee_twist)
            self.robot.step()
            r = self._sample()
            wrenches.append(external_wrench(self.robot.read().jacobian, r))
        return wrenches


def test_config_is_checked() -> None:
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(NudgebotError, match="gain_per_s"):
            MomentumObserverConfig(gain_per_s=bad)
    with pytest.raises(NudgebotError, match="wrench_damping"):
        MomentumObserverConfig(wrench_damping=-1.0)


def test_update_rejects_a_period_the_gain_cannot_follow() -> None:
    observer = MomentumObserver(MomentumObserverConfig(gain_per_s=500.0))
    mass, zeros = np.eye(7), np.zeros(7)
    observer.update(mass, zeros, zeros, zeros, zeros, 0.001)
    with pytest.raises(NudgebotError, match="K_O·dt"):
        observer.update(mass, zeros, zeros, zeros, zeros, 0.004)  # K_O dt = 2: unstable


def test_external_wrench_inverts_the_jacobian_transpose() -> None:
    rng = np.random.default_rng(7)
    jacobian = rng.normal(size=(6, 7))
    wrench = rng.normal(size=6)
    null = np.linalg.svd(jacobian)[2][-1]  # (7,) a joint torque that exerts no EE wrench
    np.testing.assert_allclose(external_wrench(jacobian, jacobian.T @ wrench + 3.0 * null, 0.0), wrench,
                               atol=1e-9)


def test_nothing_pushes_nothing_is_seen() -> None:
    bench = Bench()
    wrenches = np.array(bench.run(1.0))
    assert np.all(np.isfinite(wrenches))
    assert np.abs(wrenches).max() < 1e-3  # N, N·m: at rest only rounding is left


def test_the_arm_moving_on_its_own_is_not_a_push() -> None:
    bench = Bench()
    # the anchor slides 10 cm/s sideways: the arm accelerates, moves and the Coriolis terms act
    wrenches = np.array(bench.run(1.0, anchor_velocity=np.array([0.0, 0.1, 0.0])))
    assert np.all(np.isfinite(wrenches))
    assert np.linalg.norm(wrenches[:, :3], axis=1).max() < 0.1  # N: what the Ṁ finite difference leaves


def test_a_constant_push_is_recovered_in_steady_state() -> None:
    bench = Bench()
    bench.run(0.2)
    force = np.array([12.0, -8.0, 6.0])  # N world, at the EE point
    bench.robot.apply_external_force(force)
    wrenches = np.array(bench.run(2.0))
    assert np.all(np.isfinite(wrenches))
    settled = wrenches[-200:]  # the last 0.2 s: 90 time constants after the onset
    error = np.linalg.norm(settled[:, :3] - force, axis=1).max()
    assert error < 0.2 * np.linalg.norm(force)
    assert np.abs(settled[:, 3:]).max() < 0.2 * np.linalg.norm(force) * 0.1  # N·m: the push is a pure force
    # the first millisecond after the onset sees little of it: a lag, not a jump
    assert np.linalg.norm(wrenches[0, :3]) < 0.2 * np.linalg.norm(force)
