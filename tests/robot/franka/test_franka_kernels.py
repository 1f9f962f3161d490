"""The FR3 adapter's compiled kernels against their references: the EE Jacobian against the DH frames
(nudgebot.robot.franka.kinematics), the command's shaping against the plain-float functions of
nudgebot.robot.franka.safety; and the compute histogram's quantiles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nudgebot.robot.franka.command_kernel import limit_rows, shape_wrench_command
from nudgebot.robot.franka.config import (
    FR3_JOINT_LOWER_RAD,
    FR3_JOINT_SPEED_RAD_S,
    FR3_JOINT_UPPER_RAD,
    MAX_TORQUE_RATE_NM_S,
    FrankaConfig,
)
from nudgebot.robot.franka.jacobian import ee_jacobian_t, ee_state_into
from nudgebot.robot.franka.kinematics import fr3_frames
from nudgebot.robot.franka.safety import LimitBands, limit_rate, limit_torques, saturate_wrench
from nudgebot.robot.franka.timing import BIN_S, ComputeHistogram

JOINTS = st.tuples(*(st.floats(lo, hi) for lo, hi in zip(FR3_JOINT_LOWER_RAD, FR3_JOINT_UPPER_RAD)))
SPEEDS = st.tuples(*(st.floats(-1.2 * v, 1.2 * v) for v in FR3_JOINT_SPEED_RAD_S))
OFFSET = st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(0.0, 0.25))
SEVEN = st.lists(st.floats(-100.0, 100.0), min_size=7, max_size=7)
WRENCH = st.lists(st.floats(-200.0, 200.0), min_size=6, max_size=6)


def ee_point(q: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """(3,) m base frame: the flange's frame applied to the EE point ``offset`` (3,) in it."""
    flange = fr3_frames(q)[7]
    return flange[:3, :3] @ offset + flange[:3, 3]


@settings(max_examples=60, deadline=None)
@given(JOINTS, SPEEDS, OFFSET)
def test_the_jacobian_is_the_dh_frames_derivative_at_the_ee_point(q, qd, offset) -> None:
    q, qd, offset = np.array(q), np.array(qd), np.array(offset)
    jac_t, twist = np.full((7, 6), np.nan), np.full(6, np.nan)
    ee_jacobian_t(q, qd, offset, jac_t, twist)
    frames = fr3_frames(q)
    h = 1e-6
    for i in range(7):
        step = np.zeros(7)
        step[i] = h
        velocity = (ee_point(q + step, offset) - ee_point(q - step, offset)) / (2 * h)  # m/rad
        np.testing.assert_allclose(jac_t[i, :3], velocity, atol=1e-8)
        np.testing.assert_allclose(jac_t[i, 3:], frames[i, :3, 2], atol=1e-12)  # joint i's axis
    np.testing.assert_allclose(twist, jac_t.T @ qd, atol=1e-12)


def test_the_jacobian_at_the_ready_pose_matches_libfrankas_on_franky_sim() -> None:
    """zero_jacobian(state) (column-major (42,)) of franky-sim's FR3 at its start pose, F_T_EE's offset 0.1034 m
    (the Franka Hand's fingertip centre), printed by libfranka's model (docs/real-arms.md)."""
    q = np.array([-1.8744783503166218e-08, 2.067164587060688e-06, -2.268389387438674e-08, -1.5700045824050903,
                  4.996014013158856e-06, 1.5699995756149292, 0.7850000262260437])
    libfranka_columns = [  # [v; ω] per joint
        (-1.0285418490166813e-06, 0.5544338967679909, 0.0, 0.0, 0.0, 1.0),
        (0.18840241781828038, -3.5315627796948445e-09, -0.5544338967679715, 1.8744783503166218e-08, 1.0, 0.0),
        (-1.0285418561744725e-06, 0.5544335073080001, 0.0, 2.0671645870592155e-06, 0.0, 1.0),
        (0.12759741163996574, -5.286170081034302e-09, 0.4719332435441146, -4.142867737750631e-08, -1.0, 0.0),
        (7.889141129292678e-09, 0.21047004675124314, 1.0515109653507484e-06, 0.9999996882049552,
         -4.1428663979482485e-08, 0.0007896771431467431),
        (0.21040062194245224, -4.4752819505414304e-07, 0.08799851163662703, -3.7483439303973314e-08,
         -0.9999999999875191, -4.99601240895841e-06),
        (0.0, 0.0, 0.0, -7.073954551011603e-06, 4.996012674433648e-06, -0.9999999999624992),
    ]
    jac_t, twist = np.zeros((7, 6)), np.zeros(6)
    ee_jacobian_t(q, np.zeros(7), np.array([0.0, 0.0, 0.10339999943971634]), jac_t, twist)
    np.testing.assert_allclose(jac_t, np.array(libfranka_columns), atol=1e-9)
    assert not twist.any()


def reference_command(wrench, jac_t, extra, q, qd, previous, bands, config, max_step):
    applied = saturate_wrench(list(wrench), config.max_force_n, config.max_moment_nm)
    tau_wrench = [math.fsum(jac_t[j, k] * applied[k] for k in range(6)) for j in range(7)]
    tau = [t + e for t, e in zip(tau_wrench, extra)]
    clipped = limit_torques(tau, list(q), list(qd), bands)
    clipped |= limit_rate(tau, list(previous), max_step)
    return tau_wrench, tau, clipped


@settings(max_examples=300, deadline=None)
@given(WRENCH, JOINTS, SPEEDS, SEVEN, SEVEN, st.floats(0.0, 1.0), st.floats(0.05, 0.25), st.integers(0, 2**32))
def test_the_command_kernel_shapes_as_the_plain_functions(wrench, q, qd, extra, previous, keep, margin,
                                                          seed) -> None:
    config = FrankaConfig(limit_resistance=keep, limit_margin_rad=margin)
    bands = LimitBands.of(config)
    jac_t = np.random.default_rng(seed).normal(0.0, 0.5, (7, 6))
    max_step = MAX_TORQUE_RATE_NM_S * 1e-3
    want_wrench, want, want_clipped = reference_command(wrench, jac_t, extra, q, qd, previous, bands, config, max_step)
    tau_wrench, tau = np.full(7, np.nan), np.full(7, np.nan)
    read = np.concatenate([q, qd, np.zeros(16)])
    limits = limit_rows(bands, config.max_force_n, config.max_moment_nm, max_step)
    clipped = shape_wrench_command(np.array(wrench), read, jac_t, np.array(extra), np.array(previous), limits,
                                   tau_wrench, tau)
    np.testing.assert_allclose(tau_wrench, want_wrench, rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-10)
    # a command within rounding of a limit may count as held by one and not the other
    edges = [p + s * max_step for p in previous for s in (1, -1)] + [s * t for t in bands.torque_limit_nm for s in (1, -1)]
    if min(abs(t - e) for t in want for e in edges) > 1e-9:
        assert clipped == want_clipped


def test_the_command_kernel_holds_each_limit() -> None:
    config = FrankaConfig()
    bands = LimitBands.of(config)
    read = np.concatenate([[0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0], np.zeros(7 + 16)])  # q, q̇ = 0, O_T_EE unused
    jac_t = np.zeros((7, 6))
    jac_t[:, 0] = 1.0  # every joint takes the wrench's x force
    tau_wrench, tau = np.zeros(7), np.zeros(7)
    # a force far over max_force_n is bounded to it, then the rate limit holds each joint to one step
    limits = limit_rows(bands, config.max_force_n, config.max_moment_nm, 0.5)
    clipped = shape_wrench_command(np.array([1e3, 0, 0, 0, 0, 0.0]), read, jac_t, np.zeros(7), np.zeros(7), limits,
                                   tau_wrench, tau)
    assert clipped and np.allclose(tau_wrench, config.max_force_n) and np.allclose(tau, 0.5)
    # the torque limits, from a previous command already at them
    torque_limits = np.array(bands.torque_limit_nm)
    limits = limit_rows(bands, config.max_force_n, config.max_moment_nm, 1.0)
    clipped = shape_wrench_command(np.zeros(6), read, jac_t, 2 * torque_limits, torque_limits, limits, tau_wrench, tau)
    assert clipped and np.allclose(tau, torque_limits)


def test_the_histograms_quantiles_bound_the_computes_from_above_by_one_bin() -> None:
    rng = np.random.default_rng(3)
    computes = rng.gamma(4.0, 40e-6, 20_000)  # s, a compute-like spread around 0.16 ms
    histogram = ComputeHistogram()
    assert histogram.quantile(0.999) == 0.0  # before any cycle
    for c in computes:
        histogram.add(float(c))
    for fraction in (0.5, 0.9, 0.99, 0.999, 1.0):
        exact = np.quantile(computes, fraction, method="inverted_cdf")
        assert exact <= histogram.quantile(fraction) <= exact + BIN_S + 1e-12
    histogram.add(1.0)  # past the last bin
    assert histogram.quantile(1.0) == math.inf and histogram.quantile(0.5) < 1e-3
    histogram.clear()
    assert histogram.quantile(0.5) == 0.0


@pytest.mark.parametrize("field, value", [("realtime", "always"), ("realtime_priority", 0),
                                          ("realtime_priority", 100), ("realtime_priority", 50.0)])
def test_the_real_time_settings_are_checked(field, value) -> None:
    from nudgebot.errors import NudgebotError

    with pytest.raises(NudgebotError, match=f"FrankaConfig.{field}: expected"):
        FrankaConfig(**{field: value})


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda v: math.hypot(*v) > 0.1),
       st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(-math.pi, math.pi), JOINTS)
def test_the_state_kernels_pose_is_the_plain_quaternion_turned_by_the_tool(quat, position, yaw, q) -> None:
    from nudgebot.geometry import quat_from_matrix, quat_to_matrix

    rotation = quat_to_matrix(np.array(quat) / np.linalg.norm(quat))
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rotation, position
    pose = transform.T.reshape(16)  # column-major, as libfranka sends O_T_EE
    c, s = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    qd = np.linspace(-1.0, 1.0, 7)
    tool = np.array([0.01, -0.02, 0.1, c, s])
    ee, jac_t_out = np.full(13, np.nan), np.full((7, 6), np.nan)
    ee_state_into(np.concatenate([q, qd, pose]), tool, ee, jac_t_out)
    w, x, y, z = quat_from_matrix(rotation)  # the numpy reference
    np.testing.assert_allclose(ee[:3], position, atol=0.0)
    np.testing.assert_allclose(ee[3:7], [w * c - z * s, x * c + y * s, y * c - x * s, z * c + w * s], atol=1e-12)
    jac_t, twist = np.zeros((7, 6)), np.zeros(6)
    ee_jacobian_t(np.array(q), qd, tool[:3], jac_t, twist)
    np.testing.assert_array_equal(jac_t_out, jac_t)
    np.testing.assert_array_equal(ee[7:], twist)
