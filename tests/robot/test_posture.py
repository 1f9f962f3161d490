"""The null-space posture torque: no wrench at the end effector, the posture spring's part along n."""

import numpy as np

from nudgebot.robot.posture import null_space_torque


def test_the_posture_torque_lies_in_the_null_space_and_is_the_spring_projected_onto_it():
    rng = np.random.default_rng(3)
    for _ in range(20):
        jac = rng.normal(size=(6, 7))
        q, qd, home = rng.normal(size=7), rng.normal(size=7), rng.normal(size=7)
        tau = np.array(null_space_torque(jac, q.tolist(), qd.tolist(), home.tolist(), 10.0, 2.0))
        np.testing.assert_allclose(jac @ tau, 0.0, atol=1e-9 * np.abs(jac).sum())  # J τ = 0: a wrench J⁺ᵀτ of 0
        null = np.linalg.svd(jac)[2][-1]  # unit null vector, from the SVD
        spring = -10.0 * (q - home) - 2.0 * qd
        np.testing.assert_allclose(tau, null * (null @ spring), atol=1e-9)


def test_near_a_singularity_there_is_no_posture_torque():
    jac = np.zeros((6, 7))
    jac[:5, :5] = np.eye(5)  # rank 5: every 6×6 minor vanishes
    assert null_space_torque(jac, [0.0] * 7, [0.0] * 7, [1.0] * 7, 10.0, 2.0) is None
