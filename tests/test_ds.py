import numpy as np
import pytest

from nudgebot.ds import DSAction, ds_velocity
from nudgebot.errors import NudgebotError
from nudgebot.geometry import integrate_quat, orientation_error, quat_angle


def random_quat(rng):
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def test_velocity_points_to_the_attractor_and_vanishes_there():
    action = DSAction.from_scalar_gains([0.5, 0.1, 0.3], [0, 1, 0, 0], -0.5, -0.75)
    np.testing.assert_array_equal(action.velocity([0.5, 0.1, 0.3], [0, 1, 0, 0]), np.zeros(6))
    v = action.velocity([0.7, 0.1, 0.3], [0, 1, 0, 0])
    np.testing.assert_allclose(v[:3], [-0.1, 0, 0])


# three seeds in the quick run, all ten in the full one (each integrates for about a second)
@pytest.mark.parametrize("seed", [*range(3), *(pytest.param(seed, marks=pytest.mark.slow) for seed in range(3, 10))])
def test_euler_integration_converges_from_random_starts(seed):
    rng = np.random.default_rng(seed)
    action = DSAction.from_scalar_gains(rng.uniform(-0.5, 0.5, 3), random_quat(rng),
                                        rng.uniform(-0.6, -0.4), rng.uniform(-0.9, -0.6))
    p, q = rng.uniform(-1, 1, 3), random_quat(rng)
    dt = 0.01
    start_distance = np.linalg.norm(p - action.position)
    for _ in range(4000):  # 40 s ≫ 1/|A|
        twist = action.velocity(p, q)
        p = p + dt * twist[:3]
        q = integrate_quat(q, twist[3:], dt)
    assert np.linalg.norm(p - action.position) < 1e-6 * max(start_distance, 1)
    assert quat_angle(q, action.orientation) < 1e-5


def test_batched_field_matches_single_actions():
    rng = np.random.default_rng(0)
    actions = [DSAction.from_scalar_gains(rng.standard_normal(3), random_quat(rng), -0.5, -0.7) for _ in range(5)]
    p, q = rng.standard_normal(3), random_quat(rng)
    batch = ds_velocity(p, q, np.array([a.position for a in actions]), np.array([a.orientation for a in actions]),
                        np.array([a.a_pos for a in actions]), np.array([a.a_rot for a in actions]))
    for i, a in enumerate(actions):
        np.testing.assert_allclose(batch[i], a.velocity(p, q), atol=1e-12)
    # the rotational part is A_o times the world-frame orientation error
    np.testing.assert_allclose(batch[0, 3:], -0.7 * orientation_error(q, actions[0].orientation), atol=1e-12)


def test_validation():
    with pytest.raises(NudgebotError, match="negative definite"):
        DSAction([0, 0, 0], [1, 0, 0, 0], [-1, -1, -1, -1, -1, 0])
    with pytest.raises(NudgebotError, match="shape"):
        DSAction([0, 0], [1, 0, 0, 0])
    with pytest.raises(NudgebotError, match="finite"):
        DSAction([0, np.nan, 0], [1, 0, 0, 0])
    with pytest.raises(NudgebotError, match="unit quaternion"):
        DSAction([0, 0, 0], [2, 0, 0, 0])
    action = DSAction([0, 0, 0], [1.0004, 0, 0, 0])  # normalised, not rejected
    assert np.linalg.norm(action.orientation) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        action.position[0] = 1.0  # frozen arrays
    with pytest.raises(NudgebotError):
        action.velocity([0, 0, np.inf], [1, 0, 0, 0])


def test_packed_holds_the_attractor_and_gains_read_only():
    rng = np.random.default_rng(11)
    ds = DSAction(rng.uniform(-1, 1, 3), random_quat(rng), -rng.uniform(0.1, 2.0, 6))
    np.testing.assert_array_equal(ds.packed, np.concatenate((ds.position, ds.orientation, ds.gains)))
    assert not ds.packed.flags.writeable
    trusted = DSAction._trusted(ds.position.copy(), ds.orientation.copy(), ds.gains.copy())
    np.testing.assert_array_equal(trusted.packed, ds.packed)


def test_an_action_owns_its_arrays():
    """The action freezes copies: the caller's arrays stay writable and later writes do not move it."""
    position, orientation = np.array([0.4, 0.1, 0.3]), np.array([0.0, 1.0, 0.0, 0.0])
    action = DSAction(position, orientation)
    position[0] = 9.0
    orientation[:] = (1.0, 0.0, 0.0, 0.0)
    assert action.position[0] == 0.4 and action.orientation[1] == 1.0
    assert position.flags.writeable and orientation.flags.writeable
