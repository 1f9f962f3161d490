"""The arms' chains in numpy against what ships: the iiwa14's MJCF in MuJoCo, the FR3's DH frames."""

import math

import mujoco
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.robot.chain import FR3, IIWA14, forward
from nudgebot.robot.franka.kinematics import fr3_frames
from nudgebot.robot.iiwa.model import EE_SITE, HOME_Q, load_model

_MODEL = load_model()
_DATA = mujoco.MjData(_MODEL)
_SITE = mujoco.mj_name2id(_MODEL, mujoco.mjtObj.mjOBJ_SITE, EE_SITE)
joints = st.lists(st.floats(-2.9, 2.9), min_size=7, max_size=7).map(np.array)


def test_the_iiwa_chain_rests_where_the_simulator_does():
    assert np.array_equal(IIWA14.home, HOME_Q)


@settings(max_examples=40, deadline=None)
@given(joints)
def test_the_iiwa_chain_puts_the_hand_where_mujoco_does(q):
    _DATA.qpos[:7] = q
    mujoco.mj_kinematics(_MODEL, _DATA)
    mujoco.mj_comPos(_MODEL, _DATA)
    jac = np.zeros((6, _MODEL.nv))
    mujoco.mj_jacSite(_MODEL, _DATA, jac[:3], jac[3:], _SITE)
    p, r, j = forward(IIWA14, q[None])
    assert np.allclose(p[0], _DATA.site_xpos[_SITE], atol=1e-12)
    assert np.allclose(r[0], _DATA.site_xmat[_SITE].reshape(3, 3), atol=1e-12)
    assert np.allclose(j[0], jac[:, :7], atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(joints)
def test_the_fr3_chain_is_the_dh_flange_plus_the_hand(q):
    flange = fr3_frames(q)[-1]
    p, r, _ = forward(FR3, q[None])
    assert np.allclose(p[0], flange[:3, 3] + flange[:3, 2] * 0.1034, atol=1e-12)
    # the tool frame: O_T_EE (the flange turned −45° about z) turned π about z, as FrankaRobot reads it
    c, s = math.cos(-math.pi / 4 + math.pi), math.sin(-math.pi / 4 + math.pi)
    assert np.allclose(r[0], flange[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(joints)
def test_each_jacobian_column_is_the_hand_s_velocity_for_that_joint(q):
    for chain in (IIWA14, FR3):
        p, r, j = forward(chain, q[None])
        for k in range(7):
            step = q.copy()
            step[k] += 1e-6
            p2, _, _ = forward(chain, step[None])
            assert np.allclose((p2[0] - p[0]) / 1e-6, j[0, :3, k], atol=1e-5)


def test_both_arms_point_the_hand_down_at_rest():
    for chain in (IIWA14, FR3):
        _, r, _ = forward(chain, chain.home[None])
        assert np.allclose(r[0][:, 2], [0.0, 0.0, -1.0], atol=1e-7)
