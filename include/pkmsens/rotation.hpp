#pragma once
/// \file
/// Rotations as rotation vectors (exponential map of so(3)) and back.
#include <pkmsens/types.hpp>

namespace pkmsens {

/// [v]x, the cross-product matrix: skew(v) * w == v.cross(w).
Mat3 skew(const Vec3& v);
/// Rot(v) = exp([v]x) (Rodrigues), accurate also for |v| -> 0.
Mat3 rotation_from_vector(const Vec3& v);
/// log of a rotation matrix: the rotation vector of angle in [0, pi].
Vec3 rotation_to_vector(const Mat3& R);
/// Rotation angle of R in [0, pi], computed with atan2 (well conditioned near 0 and pi);
/// equals arccos((tr R - 1) / 2).
double rotation_angle(const Mat3& R);

}  // namespace pkmsens
