#include <pkmsens/rotation.hpp>

#include <cmath>

#include <Eigen/Geometry>

#include <pkmsens/checks.hpp>

namespace pkmsens {

Mat3 skew(const Vec3& v) {
  detail::check_finite(v, "v");
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Mat3 rotation_from_vector(const Vec3& v) {
  detail::check_finite(v, "v (rotation vector)");
  const double t2 = v.squaredNorm();
  const Mat3 K = skew(v);
  double a, b;  // sin(t)/t and (1 - cos t)/t^2
  if (t2 < 1e-3) {
    // Taylor series to t^6: the first omitted terms are t^8/9! and t^8/10! (< 1e-17 here).
    a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0));
    b = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0));
  } else {
    const double t = std::sqrt(t2);
    a = std::sin(t) / t;
    b = (1.0 - std::cos(t)) / t2;
  }
  return Mat3::Identity() + a * K + b * K * K;
}

Vec3 rotation_to_vector(const Mat3& R) {
  detail::check_finite(R, "R (rotation matrix)");
  const Vec3 axis_sin(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double s = 0.5 * axis_sin.norm();    // sin(angle)
  const double c = 0.5 * (R.trace() - 1.0);  // cos(angle)
  const double angle = std::atan2(s, c);
  if (angle < 1e-6) {
    // angle / sin(angle) = 1 + angle^2 / 6 + ...
    return 0.5 * (1.0 + angle * angle / 6.0) * axis_sin;
  }
  if (angle < 3.0) return (0.5 * angle / s) * axis_sin;
  // Near pi the antisymmetric part vanishes: use the quaternion route.
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

double rotation_angle(const Mat3& R) {
  detail::check_finite(R, "R (rotation matrix)");
  const Vec3 axis_sin(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(0.5 * axis_sin.norm(), 0.5 * (R.trace() - 1.0));
}

}  // namespace pkmsens
