"""The C++ core against the independent numpy implementation of the formulas of docs/math.md
(tests/python/reference.py) and its scipy-solved exact model."""

import numpy as np
import pytest
import reference as ref
from conftest import random_poses

import pkmsens


@pytest.fixture(scope="module")
def poses():
    rng = np.random.default_rng(7)
    return np.vstack([random_poses(rng, 30), [[-73.21] * 3, [0, 0, 0], [126.79] * 3]])


def test_labels_match():
    assert pkmsens.RAW_PARAMETERS == tuple(ref.RAW_PARAMETERS)
    assert pkmsens.POSITION_PARAMETERS == tuple(ref.POSITION_PARAMETERS)
    assert pkmsens.ORIENTATION_PARAMETERS == tuple(ref.ORIENTATION_PARAMETERS)
    assert pkmsens.LINKAGE_PARAMETERS == tuple(ref.LINKAGE_PARAMETERS)
    np.testing.assert_array_equal(pkmsens.M33, ref.M33)
    np.testing.assert_array_equal(pkmsens.M18, ref.M18)


def test_core_matches_reference(og, poses):
    s = og.dvm(poses)
    np.testing.assert_allclose(og.inverse_kinematics(poses), ref.inverse_kinematics(poses), rtol=1e-12)
    np.testing.assert_allclose(og.linkage_sensitivity(poses), ref.linkage_C(poses), atol=1e-11)
    np.testing.assert_allclose(s.J, ref.J(poses), atol=1e-9)
    np.testing.assert_allclose(s.J_theta, ref.J_tt(poses), atol=1e-12)
    np.testing.assert_allclose(s.J_raw, ref.J_raw(poses), atol=1e-9)
    np.testing.assert_allclose(s.J_theta_raw, ref.J_theta_raw(poses), atol=1e-12)
    np.testing.assert_allclose(og.mu(poses), ref.mu(poses), rtol=1e-10)
    np.testing.assert_allclose(og.nu(poses), ref.nu(poses), rtol=1e-9)
    np.testing.assert_allclose(og.nu_small_angle(poses), ref.nu_small_angle(poses), rtol=1e-10)
    np.testing.assert_allclose(
        og.velocity_transmission_factors(poses), ref.velocity_transmission_factors(poses), rtol=1e-10
    )


def test_exact_pose_error_matches_scipy(og):
    rng = np.random.default_rng(3)
    for p in ([126.79] * 3, [-73.21] * 3, [10.0, -40.0, 90.0]):
        e = rng.normal(size=60) * np.where(ref.RAW_IS_ANGLE, np.deg2rad(0.03), 0.05)
        dp, th = og.pose_error(p, e)
        dp_ref, th_ref = ref.pose_error(np.array(p), e)
        np.testing.assert_allclose(dp, dp_ref, atol=1e-9)
        np.testing.assert_allclose(th, th_ref, atol=1e-11)
