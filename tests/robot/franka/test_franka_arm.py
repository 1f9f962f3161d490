"""FrankaRobot against a simulated FR3 (franky-sim's MuJoCo FR3 behind the libfranka protocol).

Each test runs its own server (conftest.start_franka_server). Timings are printed, not asserted: the
simulator is a Python 1 kHz loop on a shared machine (pytest -s shows them).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip("pylibfranka", reason="pylibfranka is not installed")
pytest.importorskip("franky_sim", reason="franky-sim is not installed")

from nudgebot.errors import NudgebotError  # noqa: E402
from nudgebot.geometry import orientation_error_floats  # noqa: E402
from nudgebot.robot.base import Applied, RobotState  # noqa: E402
from nudgebot.robot.franka.arm import FrankaRobot  # noqa: E402
from nudgebot.robot.franka.config import FR3_TORQUE_LIMITS_NM, MAX_TORQUE_RATE_NM_S, FrankaConfig  # noqa: E402
from nudgebot.robot.franka.hand import FrankaHand  # noqa: E402
from nudgebot.robot.franka.kinematics import fr3_frames, fr3_link_origins  # noqa: E402
from nudgebot.robot.franka.lib import quat_from_column_major  # noqa: E402
from nudgebot.robot.franka.realtime import ThreadPolicy, is_realtime, thread_policy  # noqa: E402
from nudgebot.robot.franka.safety import (  # noqa: E402
    LimitBands,
    limit_rate,
    limit_torques,
    saturate_wrench,
)
from nudgebot.robot.friction import JointFriction  # noqa: E402
from realtime_rights import realtime_permitted  # noqa: E402

# franky-sim's start pose: the FR3's EE (the Franka Hand's fingertip centre), base frame
START_POSITION_M = (0.554, 0.0, 0.521)
HOLD_STIFFNESS = (300.0, 300.0, 300.0, 20.0, 20.0, 20.0)  # N/m, N·m/rad
HOLD_DAMPING = (40.0, 40.0, 40.0, 2.0, 2.0, 2.0)  # N·s/m, N·m·s/rad


def hold_wrench(state: RobotState, position: list[float], quat: list[float]) -> np.ndarray:
    """A spring-damper (6,) [f N, m N·m] base frame toward the pose (``position`` m, ``quat`` wxyz)."""
    x, y, z = state.ee_position.tolist()
    ox, oy, oz = orientation_error_floats(state.ee_quat.tolist(), quat)
    vx, vy, vz, wx, wy, wz = state.ee_twist.tolist()
    kp, kd = HOLD_STIFFNESS, HOLD_DAMPING
    return np.array([kp[0] * (position[0] - x) - kd[0] * vx, kp[1] * (position[1] - y) - kd[1] * vy,
                     kp[2] * (position[2] - z) - kd[2] * vz, -kp[3] * ox - kd[3] * wx, -kp[4] * oy - kd[4] * wy,
                     -kp[5] * oz - kd[5] * wz])


def gap_figures(times_s: np.ndarray) -> str:
    gaps_ms = np.diff(times_s) * 1e3
    return f"median {np.median(gaps_ms):.2f} ms, p99 {np.percentile(gaps_ms, 99):.2f} ms, max {gaps_ms.max():.2f} ms"


# -- the torque shaping, on its own -------------------------------------------------------------------------


def test_config_is_checked() -> None:
    with pytest.raises(NudgebotError, match="max_force_n"):
        FrankaConfig(max_force_n=0.0)
    with pytest.raises(NudgebotError, match="collision_torque_nm"):
        FrankaConfig(collision_torque_nm=(100.0,) * 6)
    with pytest.raises(NudgebotError, match="posture_q"):
        FrankaConfig(posture_q=(0.0,) * 7)  # joint 4 must be negative on the FR3
    with pytest.raises(NudgebotError, match="speed_fraction"):
        FrankaConfig(speed_fraction=1.5)
    with pytest.raises(NudgebotError, match=r"FrankaConfig\.limit_resistance: expected a number in \[0, 1\]"):
        FrankaConfig(limit_resistance=-0.1)
    with pytest.raises(NudgebotError, match="host"):
        FrankaRobot("")


def test_wrench_saturation_keeps_the_direction() -> None:
    w = saturate_wrench([30.0, 40.0, 0.0, 0.0, 0.0, 20.0], 10.0, 5.0)
    np.testing.assert_allclose(w, [6.0, 8.0, 0.0, 0.0, 0.0, 5.0])
    assert saturate_wrench([1.0, 2.0, 2.0, 0.5, 0.0, 0.0], 10.0, 5.0) == [1.0, 2.0, 2.0, 0.5, 0.0, 0.0]


def test_limits_clip_and_push_away_from_joint_limits() -> None:
    bands = LimitBands.of(FrankaConfig())
    inside = [0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0]  # rad, far from every limit
    tau = [100.0, -100.0, 1.0, 0.0, 20.0, 0.0, -0.5]
    assert limit_torques(tau, inside, [0.0] * 7, bands)
    assert tau == [87.0, -87.0, 1.0, 0.0, 12.0, 0.0, -0.5]
    near_upper = list(inside)
    near_upper[0] = 2.7  # rad: inside joint 1's last 0.15 rad
    tau = [0.0] * 7
    limit_torques(tau, near_upper, [0.0] * 7, bands)
    assert tau[0] < 0.0 and tau[1:] == [0.0] * 6
    tau = [0.0, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # N·m, driving joint 2 toward its upper limit ...
    near_upper[1] = 1.7837 - 0.075  # ... from halfway into its margin
    limit_torques(tau, near_upper, [0.0] * 7, bands)
    spring = 0.5 * 87.0 / 0.15 * (1.7837 - 0.15 - near_upper[1])
    assert tau[1] == pytest.approx(20.0 * (1.0 - 0.9 * 0.5) + spring)  # η9 = 0.1: 55 % of the command is left
    tau = [0.0, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    limit_torques(tau, near_upper, [0.0] * 7, LimitBands.of(FrankaConfig(limit_resistance=1.0)))
    assert tau[1] == pytest.approx(20.0 + spring)
    fast = [0.0] * 7
    fast[4] = 5.0  # rad/s: above 80 % of joint 5's 5.26 rad/s
    tau = [0.0] * 7
    limit_torques(tau, inside, fast, bands)
    assert tau[4] < 0.0 and tau[:4] == [0.0] * 4


def test_link_origins_at_franky_sims_start_pose() -> None:
    links = fr3_link_origins([0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785])
    assert links.shape == (9, 3)
    np.testing.assert_allclose(links[0], 0.0)
    np.testing.assert_allclose(links[1], [0.0, 0.0, 0.333])  # joint 1's frame, atop the base
    # the flange above the EE point by the hand's 0.1034 m (the simulator's O_T_EE)
    np.testing.assert_allclose(links[-1], [START_POSITION_M[0], 0.0, START_POSITION_M[2] + 0.1034], atol=2e-3)


def test_quaternion_from_a_column_major_transform() -> None:
    from nudgebot.geometry import quat_from_matrix, quat_to_matrix

    rng = np.random.default_rng(3)
    for quat in rng.normal(size=(200, 4)):
        quat /= np.linalg.norm(quat)
        transform = np.eye(4)
        transform[:3, :3] = quat_to_matrix(quat)
        got = quat_from_column_major(transform.flatten(order="F").tolist())
        np.testing.assert_allclose(got, quat_from_matrix(transform[:3, :3]), atol=1e-12)
    # the hand pointing down (franky-sim's start pose): a half turn about x
    down = [1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.5, 0.0, 0.5, 1.0]
    np.testing.assert_allclose(quat_from_column_major(down), [0.0, 1.0, 0.0, 0.0], atol=1e-12)


def test_rate_limit_is_libfrankas() -> None:
    step = MAX_TORQUE_RATE_NM_S * 1e-3  # N·m per 1 ms cycle
    tau = [5.0, -5.0, 0.5, 0.0, 0.0, 0.0, 0.0]
    assert limit_rate(tau, [0.0] * 7, step)
    np.testing.assert_allclose(tau, [step, -step, 0.5, 0.0, 0.0, 0.0, 0.0])


# -- against the simulated FR3 ------------------------------------------------------------------------------


@pytest.mark.slow
def test_connects_and_reads_states_at_the_arms_pace(start_franka_server) -> None:
    server = start_franka_server()
    robot = FrankaRobot(server.host)
    robot.connect()
    robot.connect()  # idempotent
    try:
        n = 2000
        times, wall = np.zeros(n), np.zeros(n)
        for i in range(n):
            state = robot.read_unchecked()
            wall[i] = time.perf_counter()
            times[i] = state.time_s
            robot.send_wrench_unchecked((0.0,) * 6)  # the session's wrench: a tuple of floats
        in_loop = robot.timing  # the counters over the n reads above, before the reads below add theirs
        robot.read_unchecked()  # the loop's read: waits for the next state
        first = robot.read()
        robot.send_wrench_unchecked(np.zeros(6))
        timing = robot.timing
    finally:
        robot.disconnect()
    assert isinstance(first, RobotState)
    assert first.ee_position.shape == (3,) and first.ee_quat.shape == (4,) and first.jacobian.shape == (6, 7)
    assert first.q.shape == first.qd.shape == (7,) and first.ee_twist.shape == (6,)
    np.testing.assert_allclose(first.ee_position, START_POSITION_M, atol=5e-3)
    assert math.isclose(float(np.linalg.norm(first.ee_quat)), 1.0, abs_tol=1e-9)
    # the hand points down: the EE z axis is the base's −z
    w, x, y, z = first.ee_quat
    assert 1.0 - 2.0 * (x * x + y * y) == pytest.approx(-1.0, abs=1e-3)
    # the arm's clock: one state per millisecond; states the loop did not read are counted, not lost
    steps = np.round(np.diff(times) / 1e-3).astype(int)
    assert steps.min() >= 1
    assert int(steps.sum()) == n - 1 + in_loop.missed_states
    assert timing.missed_states >= in_loop.missed_states  # counted on: the reads after the loop add their own
    assert in_loop.cycles == n and timing.cycles == n + 1 and timing.errors == 0
    print(f"\nFR3 sim: {n} states over {times[-1] - times[0]:.3f} s of the arm's clock, {wall[-1] - wall[0]:.3f} s "
          f"wall; wall-clock gaps {gap_figures(wall)}; missed {timing.missed_states}; compute > 0.5 ms in "
          f"{timing.slow_cycles} of {timing.cycles} cycles "
          f"(mean {timing.total_compute_s / timing.cycles * 1e3:.3f} ms, "
          f"max {timing.max_compute_s * 1e3:.2f} ms)")


@pytest.mark.slow
def test_holds_its_pose_under_zero_wrench(start_franka_server) -> None:
    server = start_franka_server()
    with FrankaRobot(server.host) as robot:
        robot.read_unchecked()  # the loop's read: waits for the next state
        start = robot.read()
        robot.send_wrench_unchecked(np.zeros(6))
        stamps = []
        drift = 0.0
        while True:
            state = robot.read_unchecked()
            robot.send_wrench_unchecked(np.zeros(6))
            stamps.append(state.time_s)
            drift = max(drift, float(np.linalg.norm(state.ee_position - start.ee_position)))
            if state.time_s - start.time_s >= 2.0:
                break
    assert drift < 0.01  # m over 2 s of the arm's clock
    print(f"\nhold under zero wrench: drift {drift * 1e3:.2f} mm over 2 s; state gaps (robot clock) "
          f"{gap_figures(np.array(stamps))}")


@pytest.mark.slow
def test_moves_toward_a_target_under_a_damping_wrench(start_franka_server) -> None:
    server = start_franka_server()
    with FrankaRobot(server.host) as robot:
        robot.read_unchecked()  # the loop's read: waits for the next state
        start = robot.read()
        robot.send_wrench_unchecked(np.zeros(6))
        target = start.ee_position + np.array([0.0, 0.1, -0.05])  # m base frame
        quat = start.ee_quat.tolist()
        travelled = np.zeros(3)  # m: ∫ twist dt, to check the twist against the positions
        last_t = start.time_s
        while True:
            state = robot.read_unchecked()
            # damping toward a desired velocity 4/s × the error, at most 0.1 m/s; the hold keeps the orientation
            desired = 4.0 * (target - state.ee_position)
            speed = float(np.linalg.norm(desired))
            if speed > 0.1:
                desired *= 0.1 / speed
            wrench = hold_wrench(state, state.ee_position.tolist(), quat)
            wrench[:3] = 80.0 * (desired - state.ee_twist[:3])
            travelled += state.ee_twist[:3] * (state.time_s - last_t)
            last_t = state.time_s
            robot.send_wrench_unchecked(wrench)
            if state.time_s - start.time_s >= 3.0:
                end = state.ee_position.copy()
                break
        flange = robot.link_positions()[-1]  # (3,) m base frame, at the last state
        w, x, y, z = state.ee_quat.tolist()
    ee_z_axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])  # base frame
    np.testing.assert_allclose(end - flange, 0.1034 * ee_z_axis, atol=1e-3)  # the links follow the arm
    # most of the way there; the simulated joints' friction stops a damping-only law short of it
    offset = target - start.ee_position
    assert np.linalg.norm(end - target) < 0.35 * np.linalg.norm(offset)
    moved = end - start.ee_position
    assert float(moved @ offset) > 0.6 * float(offset @ offset)
    print(f"\ndamping toward a target {np.linalg.norm(offset) * 100:.1f} cm away: "
          f"{np.linalg.norm(end - target) * 100:.1f} cm short after 3 s")
    np.testing.assert_allclose(travelled, moved, atol=0.1 * np.linalg.norm(moved))


@pytest.mark.slow
def test_observer_recovers_a_scripted_push(start_franka_server) -> None:
    """The exact-model check of the observer: franky-sim's joints frictionless, the arm told so (no band)."""
    push = np.array([15.0, -10.0, 0.0])  # N base frame, on the hand, from 1 s to 3 s of the motion
    server = start_franka_server(push=push, onset_s=1.0, duration_s=2.0, joint_friction=False)
    before, during, after = [], [], []
    with FrankaRobot(server.host, FrankaConfig(friction=JointFriction.none())) as robot:
        robot.read_unchecked()  # the loop's read: waits for the next state
        start = robot.read()
        robot.send_wrench_unchecked(np.zeros(6))
        position, quat = start.ee_position.tolist(), start.ee_quat.tolist()
        while True:
            state = robot.read_unchecked()
            robot.send_wrench_unchecked(hold_wrench(state, position, quat))
            t = state.time_s - start.time_s
            if 0.5 <= t < 0.95 or 2.3 <= t < 2.95 or 3.8 <= t:
                estimate = robot.external_wrench_estimate()
                assert estimate.shape == (6,) and np.all(np.isfinite(estimate))
                (before if t < 1.0 else during if t < 3.0 else after).append(estimate)
            if t >= 4.3:
                break
        assert robot.timing.errors == 0
    before, during, after = np.array(before), np.array(during), np.array(after)
    force = during[:, :3].mean(axis=0)
    error = float(np.linalg.norm(force - push) / np.linalg.norm(push))
    assert error < 0.2
    assert np.linalg.norm(before[:, :3], axis=1).max() < 0.2 * np.linalg.norm(push)
    assert np.linalg.norm(after[:, :3].mean(axis=0)) < 0.2 * np.linalg.norm(push)
    print(f"\npush {push.tolist()} N: estimate {force.round(2).tolist()} N in steady state ({error:.1%} off); "
          f"before {before[:, :3].mean(axis=0).round(2).tolist()} N, "
          f"after {after[:, :3].mean(axis=0).round(2).tolist()} N")


@pytest.mark.slow
def test_send_wrench_reports_clipping_and_the_rate_limit(start_franka_server) -> None:
    server = start_franka_server()
    with FrankaRobot(server.host) as robot:
        robot.read_unchecked()  # the loop's read: waits for the next state
        calm = robot.send_wrench(np.zeros(6))
        assert isinstance(calm, Applied) and not calm.clipped
        robot.read_unchecked()  # the loop's read: waits for the next state
        hard = robot.send_wrench(np.array([500.0, 0.0, 0.0, 0.0, 0.0, 0.0]))  # N: saturated, then rate-limited
        assert hard.clipped
        step = np.abs(hard.joint_torques - calm.joint_torques).max()
        assert step <= MAX_TORQUE_RATE_NM_S * 1e-3 + 1e-9
        assert np.all(np.abs(hard.joint_torques) <= FR3_TORQUE_LIMITS_NM)
        robot.read()
        with pytest.raises(NudgebotError, match="wrench_world"):
            robot.send_wrench(np.array([np.nan, 0, 0, 0, 0, 0]))
        robot.send_wrench(np.zeros(6))
        assert robot.task_inertia().shape == (6, 6)


@pytest.mark.slow
def test_disconnect_is_clean(start_franka_server, stop_franka_server) -> None:
    server = start_franka_server()
    robot = FrankaRobot(server.host)
    robot.connect()
    robot.read_unchecked()  # the loop's read: waits for the next state
    robot.send_wrench_unchecked(np.zeros(6))
    robot.disconnect()
    robot.disconnect()  # idempotent
    assert not robot.connected and robot.timing.errors == 0
    with pytest.raises(NudgebotError, match="not connected"):
        robot.read()
    # the motion ended properly: the same arm takes torque control again
    again = FrankaRobot(server.host)
    again.connect()
    again.read_unchecked()  # the loop's read: waits for the next state
    again.send_wrench_unchecked(np.zeros(6))
    again.disconnect()
    assert again.timing.errors == 0
    assert stop_franka_server(server) == 0  # and the server shuts down cleanly on SIGTERM


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["prefer", "off"])
def test_only_the_loops_thread_runs_real_time_and_nothing_it_starts_inherits_it(start_franka_server, mode) -> None:
    """libfranka raises the connecting thread to SCHED_FIFO 99 where it may; a browser or worker started
    from a raised thread then spins at that priority and stalls the machine. The loop's thread runs at
    FrankaConfig.realtime_priority where the OS allows it (realtime='prefer'), ordinary with 'off'."""
    server = start_franka_server()
    own = thread_policy()
    robot = FrankaRobot(server.host, FrankaConfig(realtime=mode, realtime_priority=70))
    robot.connect()
    seen: dict = {}
    running, stop = threading.Event(), threading.Event()

    def loop() -> None:
        seen["before"] = thread_policy()
        robot.read_unchecked()   # torque control starts in this thread
        robot.send_wrench_unchecked(np.zeros(6))
        seen["loop"] = thread_policy()
        seen["child"] = subprocess.run(
            [sys.executable, "-c", "import os; print(os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK)"],
            capture_output=True, text=True, check=True).stdout.strip()
        for _ in range(200):
            robot.read_unchecked()
            robot.send_wrench_unchecked(np.zeros(6))
        seen["still"] = thread_policy()
        running.set()
        stop.wait(30)
        seen["after"] = thread_policy()

    thread = threading.Thread(target=loop)
    thread.start()
    try:
        assert running.wait(60)
        assert thread_policy() == own                     # the connecting thread has its own policy back
    finally:
        robot.disconnect()                                # from another thread than the loop's
        stop.set()
        thread.join()
    if mode == "prefer" and realtime_permitted():
        assert seen["loop"] == seen["still"] == ThreadPolicy(os.SCHED_FIFO, 70)
        assert robot.timing.loop_priority == 70
    else:
        assert not is_realtime(seen["loop"]) and not is_realtime(seen["still"])
        assert robot.timing.loop_priority == 0
    assert seen["child"] == str(own.policy)               # an ordinary child, whatever the loop runs at
    assert seen["after"] == seen["before"]                # the loop's thread is lowered again


@pytest.mark.slow
def test_the_cycle_leaves_no_allocation_behind_and_its_kinematics_are_the_arms(start_franka_server) -> None:
    """Over cycles of a moving arm the interpreter's allocated blocks do not grow (nothing kept per cycle: no
    garbage for a collector to find), and the compiled kinematics (whose Jacobian is their derivative:
    test_franka_kernels) put the EE point where the arm's O_T_EE does at every state read."""
    server = start_franka_server()
    robot = FrankaRobot(server.host)
    robot.connect()
    blocks = []
    worst_m = 0.0
    start_q = robot.read().q
    try:
        push = np.array([0.0, 8.0, 0.0, 0.0, 0.0, 0.0])  # N: the arm drifts sideways, its joints moving
        for cycle in range(3000):
            state = robot.read_unchecked()
            if cycle % 100 == 0:
                flange = fr3_frames(state.q)[7]
                kinematics = flange[:3, :3] @ np.array([0.0, 0.0, 0.1034]) + flange[:3, 3]  # the hand's F_T_EE
                worst_m = max(worst_m, float(np.abs(kinematics - state.ee_position).max()))
            robot.send_wrench_unchecked(push)
            if cycle in (1000, 2999):
                blocks.append(sys.getallocatedblocks())
        travelled = float(np.abs(state.q - start_q).max())
    finally:
        robot.disconnect()
    assert blocks[1] - blocks[0] < 50, blocks    # 2000 cycles: not one block per cycle
    assert travelled > 0.01 and worst_m < 1e-6, (travelled, worst_m)
    print(f"\nallocated blocks over 2000 cycles: {blocks[1] - blocks[0]:+d}; kinematics within {worst_m:.1e} m "
          f"of O_T_EE over {travelled:.3f} rad")


def test_refused_connection_names_the_host(unused_loopback_address) -> None:
    robot = FrankaRobot(unused_loopback_address)
    with pytest.raises(NudgebotError, match=f"{unused_loopback_address}.*refused") as info:
        robot.connect()
    assert "\n" not in str(info.value)
    with pytest.raises(NudgebotError, match="no.such.host.invalid.*Host not found"):
        FrankaRobot("no.such.host.invalid").connect()


@pytest.mark.slow
def test_the_hand_opens_and_closes(start_franka_server) -> None:
    server = start_franka_server()
    with FrankaHand(server.host) as hand:
        assert hand.open()
        assert hand.width_m == pytest.approx(hand.max_width_m, abs=0.005)
        assert hand.grasp(0.02, force_n=20.0)  # nothing between the fingers: they stop at the width asked
        assert hand.width_m == pytest.approx(0.02, abs=0.005)
        with pytest.raises(NudgebotError, match="width_m"):
            hand.open(1.0)
    with pytest.raises(NudgebotError, match="not connected"):
        hand.open()


@pytest.mark.slow
def test_a_lost_arm_ends_the_loop_with_an_error(start_franka_server, stop_franka_server) -> None:
    server = start_franka_server()
    robot = FrankaRobot(server.host)
    robot.connect()
    for _ in range(100):
        robot.read_unchecked()
        robot.send_wrench_unchecked((0.0,) * 6)
    stop_franka_server(server)
    with pytest.raises(NudgebotError, match=f"{server.host}: libfranka error while"):
        for _ in range(100_000):  # libfranka gives up on the states after its UDP timeout
            robot.read_unchecked()
            robot.send_wrench_unchecked((0.0,) * 6)
    assert not robot.connected and robot.timing.errors >= 1
    robot.disconnect()
