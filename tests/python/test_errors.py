"""The core's errors reach Python as their own classes, subclasses of ValueError (C++
pkmsens::UnreachablePose, SingularPose, NotConverged; docs/concepts.md), with the pose of a batch
named and the same class for a batch as for one pose."""

import numpy as np
import pytest

import pkmsens


@pytest.fixture(scope="module")
def og():
    return pkmsens.Orthoglide()


def test_classes_are_value_errors_exported_by_the_package():
    for cls in (pkmsens.UnreachablePoseError, pkmsens.SingularPoseError, pkmsens.NotConvergedError):
        assert issubclass(cls, ValueError)
        assert getattr(pkmsens, cls.__name__) is cls
        assert cls.__name__ in pkmsens.__all__
    assert not issubclass(pkmsens.NotConvergedError, pkmsens.UnreachablePoseError)


def test_unreachable_pose_single_and_batch(og):
    far = [1000.0, 0.0, 0.0]  # beyond the bars' reach
    with pytest.raises(pkmsens.UnreachablePoseError, match="unreachable"):
        og.inverse_kinematics(far)
    with pytest.raises(pkmsens.UnreachablePoseError, match=r"^p\[1\]: "):
        og.inverse_kinematics(np.array([[0.0, 0.0, 0.0], far]))
    # a real machine's compensation: the same class, the element named
    real = og.with_errors(np.zeros(60))
    with pytest.raises(pkmsens.UnreachablePoseError, match=r"^p\[1\]: "):
        real.inverse_kinematics(np.array([[0.0, 0.0, 0.0], far]))


def test_singular_pose(og):
    # a parallel singularity of the Orthoglide (det F ~ 1e-16, outside the workspace)
    p = [113.3187677, 286.9960314, -35.38461879]
    with pytest.raises(pkmsens.SingularPoseError, match="singular"):
        og.pose_error(p, np.zeros(60))
    with pytest.raises(pkmsens.SingularPoseError, match=r"^p\[1\]: .*singular"):
        og.pose_error(np.array([[0.0, 0.0, 0.0], p]), np.zeros(60))


def test_a_bad_argument_is_a_plain_value_error(og):
    with pytest.raises(ValueError, match="finite") as info:
        og.inverse_kinematics([np.nan, 0.0, 0.0])
    assert type(info.value) is ValueError
