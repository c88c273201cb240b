#pragma once
// Rotations as rotation vectors (exponential map of so(3)) and back.
#include <Eigen/Core>

namespace pkmsens {

// [v]x, the cross-product matrix: skew(v) * w == v.cross(w).
Eigen::Matrix3d skew(const Eigen::Vector3d& v);
// Rot(v) = exp([v]x) (Rodrigues), accurate also for |v| -> 0.
Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& v);
// log of a rotation matrix: the rotation vector of angle in [0, pi].
Eigen::Vector3d rotation_to_vector(const Eigen::Matrix3d& R);
// Rotation angle of R in [0, pi], computed with atan2 (well conditioned near 0 and pi);
// equals arccos((tr R - 1) / 2).
double rotation_angle(const Eigen::Matrix3d& R);

}  // namespace pkmsens
