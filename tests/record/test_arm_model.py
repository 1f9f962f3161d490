"""The arm's shape from its own model: geoms as the MJCF has them, body poses as MuJoCo's kinematics gives."""

from __future__ import annotations

import base64

import mujoco
import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.record.arm_model import ArmModel, fr3_model, iiwa_model
from nudgebot.robot.franka.kinematics import fr3_link_origins
from nudgebot.robot.iiwa.arm import MujocoRobot
from nudgebot.robot.iiwa.model import HOME_Q, JOINT_NAMES, load_model


def test_the_iiwa_is_its_mjcf_primitives_posed_as_the_simulated_robot_is():
    arm = iiwa_model()
    model = load_model()
    assert len(arm.geoms) == model.ngeom                   # every geom of the MJCF, none drawn by hand
    assert {g.type for g in arm.geoms} == {"plane", "capsule", "cylinder"}
    robot = MujocoRobot(model)
    robot.connect()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = HOME_Q + rng.uniform(-0.3, 0.3, 7)
        robot.set_joint_positions(q)
        poses = arm.body_poses(robot.read().q)
        np.testing.assert_allclose(poses[1:, :3], robot.link_positions(), atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, atol=1e-9)
    robot.disconnect()


def test_geoms_are_in_their_bodys_frame():
    # a geom's world position = its body's pose applied to its local offset, as MuJoCo's geom_xpos
    arm, model = iiwa_model(), load_model()
    data = mujoco.MjData(model)
    data.qpos[:] = HOME_Q
    mujoco.mj_kinematics(model, data)
    poses = arm.body_poses(HOME_Q)
    for i, geom in enumerate(arm.geoms):
        pose = poses[geom.body]
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, pose[3:])
        np.testing.assert_allclose(pose[:3] + rotation.reshape(3, 3) @ np.array(geom.pos), data.geom_xpos[i], atol=1e-9)


def test_the_fr3_is_franky_sims_meshes_with_the_flange_where_its_kinematics_has_it():
    pytest.importorskip("franky_sim", reason="franky-sim is not installed")
    arm = fr3_model()
    assert all(g.type == "mesh" for g in arm.geoms if g.body < arm.bodies.index("hand"))
    description = arm.description()
    vertices = np.frombuffer(base64.b64decode(description["meshes"][0]["vertices"]), dtype="<f4").reshape(-1, 3)
    faces = np.frombuffer(base64.b64decode(description["meshes"][0]["faces"]), dtype="<i4").reshape(-1, 3)
    assert len(vertices) > 100 and faces.max() < len(vertices)
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    poses = arm.body_poses(q)
    origins = fr3_link_origins(q.tolist())   # the viewer's DH chain: base, joints 1..7, flange
    np.testing.assert_allclose(poses[arm.bodies.index("fr3_link7"), :3], origins[7], atol=1e-3)


def test_a_model_without_the_arms_joints_is_refused():
    with pytest.raises(NudgebotError, match="expected joints"):
        ArmModel("iiwa14", load_model(), tuple(j.replace("iiwa", "fr3") for j in JOINT_NAMES))
