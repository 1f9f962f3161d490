"""The simulated iiwa14 behind the Robot interface: model, kinematics, control."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from nudgebot.errors import NudgebotError
from nudgebot.robot.base import Applied, RobotState
from nudgebot.robot.friction import friction_compensation
from nudgebot.robot.iiwa.arm import MujocoRobot
from nudgebot.robot.iiwa.model import EE_SITE, HOME_Q, TORQUE_LIMITS_NM, iiwa14_spec, iiwa14_xml, load_model

D_HIGH = np.array([85.0, 85.0, 85.0, 13.0, 13.0, 13.0])  # N·s/m, N·m·s/rad (paper table)
D_LOW = np.ones(6)


@pytest.fixture
def robot() -> MujocoRobot:
    r = MujocoRobot()
    r.connect()
    return r


@pytest.fixture
def ideal_robot() -> MujocoRobot:
    """The idealised arm: the shipped model with its joints' Coulomb friction zeroed (nothing to compensate),
    for the checks of the command's exact mathematics."""
    model = load_model()
    model.dof_frictionloss[:] = 0.0
    r = MujocoRobot(model)
    r.connect()
    return r


# -- helpers (independent of nudgebot.geometry on purpose) ---------------------


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions (4,)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of a unit wxyz quaternion (shortest way)."""
    if q[0] < 0:
        q = -q
    s = np.linalg.norm(q[1:])
    return 2.0 * np.arctan2(s, q[0]) * q[1:] / s if s > 1e-15 else 2.0 * q[1:]


def conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def run_damped(robot: MujocoRobot, damping: np.ndarray, steps: int, on_step=None) -> None:
    """Closed loop: read → wrench −D·twist → send_wrench → step, ``steps`` times."""
    for k in range(steps):
        s = robot.read()
        robot.send_wrench(-damping * s.ee_twist)
        if on_step is not None:
            on_step(k, s)
        robot.step()


# -- the model ------------------------------------------------------------------


def test_model_loads_offline_from_package_data():
    m = load_model()
    assert (m.nq, m.nv, m.nu) == (7, 7, 7)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, EE_SITE) >= 0
    assert m.opt.timestep == pytest.approx(0.001)
    assert m.opt.gravity[2] == pytest.approx(-9.81)
    assert m.nmesh == 0  # nothing to download or ship besides the XML
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    # The same model from the string and from an MjSpec, e.g. with a marker added.
    assert load_model(xml=iiwa14_xml()).nv == 7
    spec = iiwa14_spec()
    marker = spec.worldbody.add_body(name="marker", pos=[0.4, 0.2, 0.1])
    marker.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0], contype=0, conaffinity=0)
    cup = spec.worldbody.add_body(name="cup", pos=[0.3, -0.3, 0.5])  # a free object: nv > 7
    cup.add_freejoint()
    cup.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, 0.05], contype=0, conaffinity=0)
    r = MujocoRobot(spec.compile())
    r.connect()
    s0 = r.read()
    assert r.model.nv == 13 and s0.jacobian.shape == (6, 7)
    assert np.allclose(s0.ee_position, [0.5, 0.0, 0.35], atol=1e-3)
    for _ in range(200):
        r.send_wrench(np.zeros(6))
        r.step()
    assert np.linalg.norm(r.read().ee_position - s0.ee_position) < 1e-4


def test_torque_motors_and_limits_match_kuka_data():
    m = load_model()
    assert np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
    assert np.all(m.actuator_gainprm[:, 0] == 1.0) and np.all(m.actuator_biasprm == 0.0)  # motors, not servos
    assert np.allclose(m.actuator_gear[:, 0], 1.0)
    assert np.allclose(m.actuator_ctrlrange[:, 1], TORQUE_LIMITS_NM)
    assert np.allclose(m.actuator_ctrlrange[:, 0], -TORQUE_LIMITS_NM)
    limits_deg = np.array([170, 120, 170, 120, 170, 120, 175])
    assert np.all(m.jnt_limited == 1)
    assert np.allclose(np.degrees(m.jnt_range[:, 1]), limits_deg, atol=1e-6)
    assert np.allclose(np.degrees(m.jnt_range[:, 0]), -limits_deg, atol=1e-6)
    assert np.all(m.dof_armature >= 0.05)


def test_straight_arm_matches_published_kinematics():
    m = load_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    z = d.xanchor[:, 2]  # joint positions, world
    assert z[0] == pytest.approx(0.1575)
    assert z[1] == pytest.approx(0.36)
    assert z[3] == pytest.approx(0.78)
    assert z[5] == pytest.approx(1.18)
    assert np.allclose(d.site_xpos[0], [0.0, 0.0, 1.306])
    assert np.allclose(d.site_xmat[0].reshape(3, 3)[:, 2], [0, 0, 1])  # EE z out of the flange
    axes = [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]]
    assert np.allclose(d.xaxis, axes)  # joint axes, world


def test_home_pose_points_down_at_the_table(robot: MujocoRobot):
    s = robot.read()
    assert isinstance(s, RobotState)
    assert np.allclose(s.q, HOME_Q) and np.allclose(s.qd, 0.0) and s.time_s == 0.0
    assert np.allclose(s.ee_position, [0.5, 0.0, 0.35], atol=1e-3)
    z_axis = robot.data.site_xmat[0].reshape(3, 3)[:, 2]
    assert np.allclose(z_axis, [0, 0, -1], atol=1e-4)
    elbow_z, shoulder_z = robot.data.xanchor[3, 2], robot.data.xanchor[1, 2]
    assert elbow_z > shoulder_z + 0.2  # elbow up
    assert np.linalg.cond(s.jacobian) < 20  # well conditioned
    lo, hi = robot.joint_limits
    assert np.all(np.minimum(HOME_Q - lo, hi - HOME_Q) > np.radians(15))


# -- kinematics -----------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobian_matches_finite_differences(robot: MujocoRobot, seed: int):
    rng = np.random.default_rng(seed)
    lo, hi = robot.joint_limits
    q0 = HOME_Q if seed == 0 else rng.uniform(0.7 * lo, 0.7 * hi)
    robot.set_joint_positions(q0)
    jac = robot.read().jacobian  # (6, 7) world
    assert jac.shape == (6, 7)
    eps = 1e-6
    fd = np.zeros((6, 7))
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        robot.set_joint_positions(q0 + dq)
        plus = robot.read()
        robot.set_joint_positions(q0 - dq)
        minus = robot.read()
        fd[:3, i] = (plus.ee_position - minus.ee_position) / (2 * eps)
        # world-frame angular velocity: log(q₊ ⊗ q₋⁻¹) / 2ε
        fd[3:, i] = quat_log(quat_mul(plus.ee_quat, conj(minus.ee_quat))) / (2 * eps)
    assert np.allclose(jac, fd, atol=1e-6), np.abs(jac - fd).max()


def test_twist_is_jacobian_times_joint_velocity(robot: MujocoRobot):
    qd = np.linspace(-0.5, 0.5, 7)
    robot.set_joint_positions(HOME_Q, qd)
    s = robot.read()
    assert np.allclose(s.ee_twist, s.jacobian @ qd)
    assert np.allclose(s.qd, qd)
    # ... and is the EE velocity: position advances by twist·dt over one step
    robot.send_torques(robot.data.qfrc_bias.copy())
    robot.step()
    assert np.allclose((robot.read().ee_position - s.ee_position) / 0.001, s.ee_twist[:3], atol=2e-3)


def test_read_returns_copies(robot: MujocoRobot):
    s = robot.read()
    s.q[:] = 99.0
    s.jacobian[:] = 0.0
    s2 = robot.read()
    assert np.allclose(s2.q, HOME_Q) and np.any(s2.jacobian != 0.0)


def test_unchecked_read_and_send_match_the_checked_ones():
    # two arms from the same random states (one near its limits), one driven through read/send_wrench
    # and apply_external_force, the other through the 1 kHz path: same state, same torques, step after step
    rng = np.random.default_rng(7)
    checked, fast = MujocoRobot(), MujocoRobot()
    checked.connect()
    fast.connect()
    lo, hi = checked.joint_limits
    clipped = 0
    for q in (rng.uniform(0.7 * lo, 0.7 * hi), np.where(rng.uniform(size=7) < 0.5, lo + 0.05, hi - 0.05)):
        qd = rng.normal(size=7) * 0.3
        checked.set_joint_positions(q, qd)
        fast.set_joint_positions(q, qd)
        for step in range(60):
            a, b = checked.read(), fast.read_unchecked()
            for name in RobotState._fields:
                np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
            wrench = -D_HIGH * a.ee_twist + rng.normal(size=6) * (5.0 if step % 7 else 400.0)  # some clip
            person = rng.normal(size=6) * 5.0 if step % 20 < 10 else np.zeros(6)  # pushes on and off
            checked.apply_external_force(person[:3], person[3:])
            fast.apply_external_wrench_unchecked(person)
            applied = checked.send_wrench(wrench)
            fast.send_wrench_unchecked(wrench)
            # the fast path leaves the clipping to MuJoCo's ctrlrange: the same torques once clipped
            np.testing.assert_array_equal(np.clip(fast.data.ctrl, -TORQUE_LIMITS_NM, TORQUE_LIMITS_NM),
                                          checked.data.ctrl)
            np.testing.assert_array_equal(checked.data.ctrl, applied.joint_torques)
            checked.step()
            fast.step()
            np.testing.assert_array_equal(fast.data.actuator_force, checked.data.actuator_force)
            np.testing.assert_array_equal(checked.data.actuator_force, applied.joint_torques)
            clipped += applied.clipped
    assert clipped > 0  # the torque limits were met, so MuJoCo's clipping was exercised
    # the unchecked state is a view: it follows the arm (read() is the one to keep)
    view = fast.read_unchecked()
    before = view.ee_position.copy()
    fast.send_wrench_unchecked(np.array([0.0, 30.0, 0.0, 0.0, 0.0, 0.0]))
    fast.step(20)
    assert not np.array_equal(view.ee_position, before)
    fast.disconnect()
    with pytest.raises(NudgebotError, match="connect"):
        fast.read_unchecked()
    with pytest.raises(NudgebotError, match="connect"):
        fast.send_wrench_unchecked(np.zeros(6))


# -- control --------------------------------------------------------------------


def test_gravity_is_on_without_compensation(robot: MujocoRobot):
    p0 = robot.read().ee_position
    for _ in range(300):
        robot.send_torques(np.zeros(7))
        robot.step()
    assert np.linalg.norm(robot.read().ee_position - p0) > 0.01


def test_gravity_compensation_holds_the_arm_still(robot: MujocoRobot):
    p0, quat0 = robot.read().ee_position, robot.read().ee_quat
    for _ in range(2000):
        applied = robot.send_wrench(np.zeros(6))
        assert not applied.clipped
        robot.step()
    s = robot.read()
    assert s.time_s == pytest.approx(2.0)
    assert np.linalg.norm(s.ee_position - p0) < 1e-3
    assert np.linalg.norm(quat_log(quat_mul(s.ee_quat, conj(quat0)))) < 1e-3


def test_cartesian_damping_is_stable_at_1khz(robot: MujocoRobot):
    qd0 = np.array([0.5, -0.5, 0.5, 0.5, -0.5, 0.8, -0.8])  # rad/s
    robot.set_joint_positions(HOME_Q, qd0)
    peak = [0.0]

    def track(k, s):
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.qd))
        peak[0] = max(peak[0], float(np.abs(s.qd).max()))

    run_damped(robot, D_HIGH, 3000, track)
    s = robot.read()
    assert peak[0] < 2.0 * np.abs(qd0).max()  # no blow-up
    assert np.abs(s.qd).max() < 0.02
    assert np.linalg.norm(s.ee_twist) < 0.01


@pytest.mark.parametrize("direction", [[1, 0, 0], [0, 1, 0], [0, 0, -1], [-1, 1, 1]])
def test_force_spike_leaves_the_arm_stable(robot: MujocoRobot, direction: list[float]):
    lo, hi = robot.joint_limits
    force = 1000.0 * np.asarray(direction, float) / np.linalg.norm(direction)  # N
    settled_at = [None]

    def watch(k, s):
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.qd))
        assert np.all(s.q >= lo - 0.02) and np.all(s.q <= hi + 0.02)  # limits (MuJoCo's are soft)
        if k == 0:
            robot.apply_external_force(force)
        elif k == 10:  # 10 ms spike
            robot.clear_external_force()
        if k > 10 and settled_at[0] is None and np.abs(s.qd).max() < 0.1:
            settled_at[0] = k

    run_damped(robot, D_HIGH, 2010, watch)
    s = robot.read()
    assert np.abs(s.qd).max() < 0.1  # back under 0.1 rad/s within 2 s of the spike
    assert settled_at[0] is not None


def test_torques_above_limits_come_back_clipped(ideal_robot: MujocoRobot):
    robot = ideal_robot
    applied = robot.send_torques(2.0 * TORQUE_LIMITS_NM * np.array([1, -1, 1, -1, 1, -1, 1]))
    assert isinstance(applied, Applied) and applied.clipped
    assert np.allclose(applied.joint_torques, TORQUE_LIMITS_NM * np.array([1, -1, 1, -1, 1, -1, 1]))
    assert np.allclose(robot.data.ctrl, applied.joint_torques)

    small = robot.send_torques(0.5 * TORQUE_LIMITS_NM)
    assert not small.clipped and np.allclose(small.joint_torques, 0.5 * TORQUE_LIMITS_NM)

    huge = robot.send_wrench(np.array([0.0, 0.0, -1e5, 0.0, 0.0, 0.0]))
    assert huge.clipped
    assert np.all(np.abs(huge.joint_torques) <= TORQUE_LIMITS_NM + 1e-9)
    assert np.abs(huge.wrench[2]) < 1e5  # what was actually applied, not what was asked
    assert huge.wrench[2] < 0.0

    w = np.array([1.0, -2.0, 3.0, 0.1, -0.2, 0.3])
    ok = robot.send_wrench(w)
    assert not ok.clipped and np.allclose(ok.wrench, w)
    # Applied torques are Jᵀw + gravity compensation (+ the null-space term, zero at home).
    s = robot.read()
    assert np.allclose(ok.joint_torques, s.jacobian.T @ w + robot.data.qfrc_bias, atol=1e-6)


def test_constant_push_along_y_moves_the_ee_along_y(robot: MujocoRobot):
    p0 = robot.read().ee_position
    robot.apply_external_force([0.0, 20.0, 0.0])
    run_damped(robot, D_LOW, 300)
    dp = robot.read().ee_position - p0
    assert dp[1] > 0.02
    assert dp[1] > 2 * abs(dp[0]) and dp[1] > 2 * abs(dp[2])


def test_external_force_acts_at_the_ee_point(ideal_robot: MujocoRobot):
    """A human wrench at the EE cancelled by the same wrench commanded: no motion.

    Would fail if the force were applied at the link's CoM or origin (the
    moment would not cancel) or in the wrong frame.
    """
    robot = ideal_robot
    f, m = np.array([30.0, -20.0, 40.0]), np.array([1.0, -2.0, 0.5])
    s0 = robot.read()
    robot.apply_external_force(f, m)
    assert np.allclose(robot.external_wrench, np.r_[f, m])
    for _ in range(1000):
        robot.send_wrench(-np.r_[f, m])
        robot.step()
    s = robot.read()
    assert np.linalg.norm(s.ee_position - s0.ee_position) < 1e-3
    assert np.linalg.norm(quat_log(quat_mul(s.ee_quat, conj(s0.ee_quat)))) < 1e-3


def test_null_space_posture_brings_the_elbow_back(robot: MujocoRobot):
    jac = robot.read().jacobian
    n = np.linalg.svd(jac)[2][-1]  # (7,) self-motion direction
    robot.set_joint_positions(HOME_Q + 0.2 * n)
    p0 = robot.read().ee_position
    err0 = np.linalg.norm(robot.read().q - HOME_Q)
    run_damped(robot, D_HIGH, 4000)
    s = robot.read()
    assert np.linalg.norm(s.q - HOME_Q) < 0.3 * err0
    assert np.linalg.norm(s.ee_position - p0) < 0.01  # the EE barely moved meanwhile


@pytest.mark.parametrize(("damping", "tolerance_rad"), [(D_HIGH, 0.01), (D_LOW, 0.03)])
def test_joint_limits_hold_under_a_sustained_push(robot: MujocoRobot, damping, tolerance_rad):
    """150 N for 3 s folds the arm into several limits (under low damping at
    unrealistic joint speeds, > 10 rad/s); MuJoCo's limits are soft, hence the tolerance."""
    lo, hi = robot.joint_limits
    robot.apply_external_force([-150.0, 0.0, 150.0])
    worst = [0.0]

    def watch(k, s):
        assert np.all(np.isfinite(s.q))
        worst[0] = max(worst[0], float(np.max(np.maximum(lo - s.q, s.q - hi))))

    run_damped(robot, damping, 3000, watch)
    assert worst[0] < tolerance_rad


def test_soft_limit_torque_pushes_out_of_the_margin(robot: MujocoRobot):
    lo, hi = robot.joint_limits
    q = HOME_Q.copy()
    q[6] = hi[6] - 0.05  # 0.05 rad from the limit, inside the 0.15 rad margin
    q[3] = lo[3] + 0.05
    robot.set_joint_positions(q)
    applied = robot.send_torques(np.zeros(7))
    k = 0.5 * TORQUE_LIMITS_NM / 0.15  # N·m/rad
    assert applied.joint_torques[6] == pytest.approx(-k[6] * 0.10)
    assert applied.joint_torques[3] == pytest.approx(k[3] * 0.10)
    assert np.allclose(np.delete(applied.joint_torques, [3, 6]), 0.0)
    robot.set_joint_positions(HOME_Q)
    assert np.allclose(robot.send_torques(np.zeros(7)).joint_torques, 0.0)


def test_limit_torque_is_the_clipped_spring_on_every_joint(robot: MujocoRobot):
    """Random poses with joints inside, near and far from their margins: the torque equals
    K_lim (clip(q, lo + margin, hi − margin) − q) on all seven joints (computed per joint, for the
    joints the near-limit band flags, in the robot)."""
    rng = np.random.default_rng(11)
    lo, hi = robot.joint_limits
    k = 0.5 * TORQUE_LIMITS_NM / 0.15  # N·m/rad, the default 0.15 rad margin
    for _ in range(30):
        q = rng.uniform(lo, hi)
        edge = rng.uniform(size=7) < 0.4
        q[edge] = np.where(rng.uniform(size=edge.sum()) < 0.5, lo[edge] + rng.uniform(0.0, 0.3, edge.sum()),
                           hi[edge] - rng.uniform(0.0, 0.3, edge.sum()))
        robot.set_joint_positions(q)
        want = np.clip(k * (np.clip(q, lo + 0.15, hi - 0.15) - q), -TORQUE_LIMITS_NM, TORQUE_LIMITS_NM)
        np.testing.assert_allclose(robot.send_torques(np.zeros(7)).joint_torques, want, rtol=1e-12, atol=1e-12)


def drive_joint_toward_its_limit(robot: MujocoRobot, joint: int, sign: float, steps: int = 3000) -> float:
    """Command, through ``send_wrench``, 0.75 of ``joint``'s torque limit toward its ``sign`` limit, with
    joint damping (20/40 of each torque limit per rad/s); returns the least gap (rad) to that hard limit."""
    lo, hi = robot.joint_limits
    limit = hi[joint] if sign > 0 else lo[joint]
    gap = np.inf
    for _ in range(steps):
        s = robot.read()
        tau = -0.5 * TORQUE_LIMITS_NM * s.qd  # N·m
        tau[joint] += sign * 0.75 * TORQUE_LIMITS_NM[joint]
        robot.send_wrench(np.linalg.lstsq(s.jacobian.T, tau, rcond=None)[0])  # Jᵀ w = τ, the wrench that asks it
        robot.step()
        gap = min(gap, sign * (limit - robot.read().q[joint]))
    return float(gap)


@pytest.mark.parametrize(("joint", "sign"), [(3, -1.0), (5, 1.0)], ids=["elbow folding", "wrist bending"])
def test_a_command_into_a_joint_limit_stops_short_of_it(joint, sign):
    """η9 = 0.1 (the default): three quarters of the torque limit, held into a limit, balances the spring
    inside the 0.15 rad margin, 0.05 rad short (docs/design.md "Joint-limit resistance (η9)"); with the
    resistance off (η9 = 1) the same command outpushes the spring (half the limit) to the hard limit."""
    resisted, unresisted = MujocoRobot(), MujocoRobot(limit_resistance=1.0)
    resisted.connect()
    unresisted.connect()
    assert drive_joint_toward_its_limit(resisted, joint, sign) > 0.04
    assert drive_joint_toward_its_limit(unresisted, joint, sign) < 0.005


@pytest.mark.parametrize("site_quat", [None, (0.9, 0.1, -0.3, 0.3)], ids=["unrotated site", "rotated site"])
def test_the_ee_quaternion_is_the_sites(site_quat):
    """An unrotated EE site reads its body's quaternion, a rotated one converts its own matrix: either
    way the same rotation as the site's frame, at random poses."""
    spec = iiwa14_spec()
    if site_quat is not None:
        spec.site(EE_SITE).quat = np.array(site_quat) / np.linalg.norm(site_quat)
    robot = MujocoRobot(spec.compile())
    robot.connect()
    assert robot.quat_from_body == (site_quat is None)  # both ways are exercised
    rng = np.random.default_rng(5)
    lo, hi = robot.joint_limits
    site = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_SITE, EE_SITE)
    for _ in range(10):
        robot.set_joint_positions(rng.uniform(0.8 * lo, 0.8 * hi))
        want = np.empty(4)
        mujoco.mju_mat2Quat(want, robot.data.site_xmat[site])
        got = robot.read().ee_quat
        assert abs(abs(float(got @ want)) - 1.0) < 1e-12 and abs(np.linalg.norm(got) - 1.0) < 1e-12


# -- bad input ------------------------------------------------------------------


@pytest.mark.parametrize(
    "bad",
    [np.zeros(5), np.zeros((6, 1)), [0, 0, np.nan, 0, 0, 0], [np.inf, 0, 0, 0, 0, 0], ["a"] * 6, None],
)
def test_bad_wrench_raises_nudgebot_error(robot: MujocoRobot, bad):
    with pytest.raises(NudgebotError, match="wrench"):
        robot.send_wrench(bad)


@pytest.mark.parametrize("bad", [np.zeros(6), [0, 0, 0, 0, 0, 0, np.nan], np.full(7, -np.inf)])
def test_bad_torques_raise_nudgebot_error(robot: MujocoRobot, bad):
    with pytest.raises(NudgebotError, match=r"tau.*\(7,\)|tau.*finite"):
        robot.send_torques(bad)


def test_other_bad_input_raises_nudgebot_error(robot: MujocoRobot, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its divergence warning to ./MUJOCO_LOG.TXT
    with pytest.raises(NudgebotError, match="not found"):
        load_model(tmp_path / "no_such_robot.xml")
    with pytest.raises(NudgebotError, match="compile"):
        load_model(xml="<mujoco><worldbody><body/></worldbody>")
    with pytest.raises(NudgebotError, match="no joint named"):
        MujocoRobot(load_model(xml="<mujoco/>"))
    with pytest.raises(NudgebotError, match="MjModel"):
        MujocoRobot("iiwa14.xml")
    with pytest.raises(NudgebotError, match=r"MujocoRobot\.limit_resistance: expected a number in \[0, 1\]"):
        MujocoRobot(limit_resistance=1.5)
    with pytest.raises(NudgebotError, match="joint limits"):
        robot.set_joint_positions(np.full(7, 3.1))
    with pytest.raises(NudgebotError, match="force_world"):
        robot.apply_external_force([1.0, np.nan, 0.0])
    with pytest.raises(NudgebotError, match="n ≥ 1"):
        robot.step(0)
    for settle in (0, 5):  # diverging in the first step from t = 0, and later
        robot.reset()
        if settle:
            robot.step(settle)
        robot.set_joint_positions(HOME_Q, np.full(7, 1e11))  # beyond MuJoCo's sanity bound
        with pytest.raises(NudgebotError, match="diverged"):
            robot.step(3)
    robot.disconnect()
    with pytest.raises(NudgebotError, match="connect"):
        robot.read()


def test_a_wrench_of_task_inertia_times_a_gives_the_end_effector_acceleration_a(ideal_robot: MujocoRobot):
    robot = ideal_robot
    # from rest (J̇q̇ = 0), τ = Jᵀ Λ a + compensation accelerates the EE at a (up to the regularisation)
    accel = np.array([0.3, -0.2, 0.1, 0.0, 0.5, -0.4])  # (6,) m/s², rad/s² world
    inertia = robot.task_inertia()
    np.testing.assert_allclose(inertia, inertia.T)
    assert np.all(np.linalg.eigvalsh(inertia) > 0)
    robot.send_wrench(inertia @ accel)
    robot.step()
    measured = robot.read().ee_twist / robot.timestep_s
    np.testing.assert_allclose(measured, accel, rtol=0.05, atol=0.02)


def test_the_command_adds_the_friction_compensation_of_the_models_own_friction(robot: MujocoRobot):
    """The shipped arm has joint friction; its command is the ideal one plus friction_compensation at the
    joints' speeds, breaking away toward M⁻¹ Jᵀ w."""
    assert robot.friction.coulomb_nm == tuple(robot.model.dof_frictionloss[:7].tolist())
    assert min(robot.friction.coulomb_nm) > 0.0
    w = np.array([4.0, -2.0, 3.0, 0.1, -0.2, 0.3])
    s = robot.read()
    applied = robot.send_wrench(w)
    tau_w = s.jacobian.T @ w
    mass = np.zeros((robot.model.nv, robot.model.nv))
    mujoco.mj_fullM(robot.model, robot.data, mass)
    comp = friction_compensation(s.qd, np.linalg.solve(mass[:7, :7], tau_w), robot.friction)
    assert np.all(np.abs(comp) > 0.0)
    np.testing.assert_allclose(applied.joint_torques, tau_w + robot.data.qfrc_bias[:7] + comp, atol=1e-6)


def test_the_observer_estimate_reads_a_steady_push_and_nothing_at_rest(robot: MujocoRobot):
    """The default estimate is the momentum observer's less the friction band: zero with nobody there,
    the push (to within the band) once it has settled."""
    for _ in range(300):
        robot.send_wrench(np.zeros(6))
        robot.step()
    assert np.all(robot.external_wrench_estimate() == 0.0)
    robot.apply_external_force(np.array([0.0, 15.0, 0.0]))
    for _ in range(300):
        robot.send_wrench(np.zeros(6))
        robot.step()
    estimate = robot.external_wrench_estimate()[:3]
    assert np.linalg.norm(estimate - [0.0, 15.0, 0.0]) < 3.0


def test_a_bad_force_estimate_is_refused():
    with pytest.raises(NudgebotError, match="force_estimate"):
        MujocoRobot(force_estimate="perfect")
