// Tests of pkmsens/rotation.hpp against Eigen::AngleAxisd and closed-form series.
#include "catch.hpp"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include <pkmsens/rotation.hpp>

namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using pkmsens::rotation_angle;
using pkmsens::rotation_from_vector;
using pkmsens::rotation_to_vector;
using pkmsens::skew;

Mat3 reference_rotation(const Vec3& v) {
  const double t = v.norm();
  if (t == 0) return Mat3::Identity();
  return Eigen::AngleAxisd(t, v / t).toRotationMatrix();
}

Vec3 random_unit(std::mt19937& gen) {
  std::normal_distribution<double> n(0, 1);
  Vec3 v(n(gen), n(gen), n(gen));
  return v.normalized();
}

double orthonormality_error(const Mat3& R) { return (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff(); }

// Angles of every regime of the implementation: 0, the series branch (|v|^2 < 1e-8, i.e.
// |v| < 1e-4) and its edge, the generic branch, the quaternion branch near pi (angle >= 3).
std::vector<double> test_angles() {
  return {0.0,  1e-300, 1e-20, 1e-12, 1e-9, 1e-7,  1e-6, 5e-6,  1e-5, 9.99e-5,     1e-4,        1.0001e-4,
          1e-3, 0.1,    0.5,   1.0,   2.0,  2.999, 3.0,  3.001, 3.1,  M_PI - 1e-3, M_PI - 1e-6, M_PI - 1e-9};
}

}  // namespace

TEST_CASE("skew is the cross-product matrix", "[rotation]") {
  std::mt19937 gen(1);
  std::normal_distribution<double> n(0, 1);
  for (int k = 0; k < 20; ++k) {
    const Vec3 v(n(gen), n(gen), n(gen)), w(n(gen), n(gen), n(gen));
    CHECK((skew(v) * w - v.cross(w)).norm() < 1e-15 * (1 + v.norm() * w.norm()));
    CHECK((skew(v) + skew(v).transpose()).norm() == 0);
  }
}

TEST_CASE("rotation_from_vector equals Eigen::AngleAxisd and is orthonormal", "[rotation]") {
  std::mt19937 gen(2);
  for (double t : test_angles())
    for (int k = 0; k < 8; ++k) {
      const Vec3 v = t * random_unit(gen);
      const Mat3 R = rotation_from_vector(v);
      INFO("angle " << t << " v " << v.transpose());
      CHECK((R - reference_rotation(v)).cwiseAbs().maxCoeff() < 1e-15 * 4);
      CHECK(orthonormality_error(R) < 1e-15 * 4);
      CHECK(R.determinant() == Approx(1.0).epsilon(1e-14));
      // The axis is fixed.
      CHECK((R * v - v).norm() <= 1e-15 * 4 * (1 + v.norm()));
    }
  // Angles beyond pi (a rotation vector of any length is a valid input).
  for (double t : {4.0, 2 * M_PI, 10.0, 100.0}) {
    const Vec3 v = t * random_unit(gen);
    const Mat3 R = rotation_from_vector(v);
    CHECK((R - reference_rotation(v)).cwiseAbs().maxCoeff() < 1e-13);
    CHECK(orthonormality_error(R) < 1e-13);
  }
}

TEST_CASE("tiny angles: second-order series I + K + K^2/2", "[rotation]") {
  std::mt19937 gen(3);
  for (double t : {1e-300, 1e-20, 1e-12, 1e-8, 1e-6, 5e-5, 9.99e-5, 1.0001e-4}) {
    const Vec3 v = t * random_unit(gen);
    const Mat3 K = skew(v);
    // exp(K) = I + K + K^2/2 + K^3/6 + K^4/24 ...; K^3 = -t^2 K, K^4 = -t^2 K^2.
    const Mat3 series =
        Mat3::Identity() + (1 - t * t / 6 + t * t * t * t / 120) * K + (0.5 - t * t / 24 + t * t * t * t / 720) * K * K;
    const Mat3 R = rotation_from_vector(v);
    INFO("angle " << t);
    CHECK((R - series).cwiseAbs().maxCoeff() < 2e-16);
    // The skew part is exactly the first-order term for tiny vectors (no loss to 1 - cos).
    const Mat3 A = (R - R.transpose()) / 2;
    CHECK((A - (1 - t * t / 6) * K).cwiseAbs().maxCoeff() <= 1e-16 * t);
    CHECK(rotation_to_vector(R).isApprox(v, 1e-12));
    // (|v| below ~1e-154 underflows in the squared norm inside rotation_angle: not tested.)
    if (t > 1e-150) CHECK(rotation_angle(R) == Approx(t).epsilon(1e-12));
  }
  CHECK(rotation_from_vector(Vec3::Zero()) == Mat3::Identity());
  CHECK(rotation_to_vector(Mat3::Identity()) == Vec3::Zero());
  CHECK(rotation_angle(Mat3::Identity()) == 0);
}

TEST_CASE("rotation_to_vector inverts rotation_from_vector", "[rotation]") {
  std::mt19937 gen(4);
  for (double t : test_angles())
    for (int k = 0; k < 8; ++k) {
      const Vec3 v = t * random_unit(gen);
      const Vec3 w = rotation_to_vector(rotation_from_vector(v));
      INFO("angle " << t << " v " << v.transpose() << " back " << w.transpose());
      // Near pi the axis is only determined to ~eps / (pi - angle); allow for that.
      const double tol = 1e-14 * (1 + t) + (t > 3.0 ? 1e-15 / (M_PI - t) : 0.0);
      CHECK((w - v).norm() <= tol * std::max(1.0, t) + 1e-300);
      CHECK(w.norm() <= M_PI + 1e-15);
    }
  // Exactly pi: v and -v are the same rotation.
  for (const Vec3& axis : {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(Vec3(1, 2, -2) / 3.0)}) {
    const Vec3 v = M_PI * axis;
    const Vec3 w = rotation_to_vector(rotation_from_vector(v));
    CHECK(std::min((w - v).norm(), (w + v).norm()) < 1e-7);
    CHECK(w.norm() == Approx(M_PI).epsilon(1e-12));
    CHECK((rotation_from_vector(w) - rotation_from_vector(v)).cwiseAbs().maxCoeff() < 1e-14);
  }
  // Beyond pi: the logarithm returns the equivalent vector of angle in [0, pi].
  for (double t : {4.0, 2 * M_PI - 0.5, 2 * M_PI + 0.25}) {
    const Vec3 u = Vec3(2, -1, 2) / 3.0;
    const Vec3 w = rotation_to_vector(rotation_from_vector(t * u));
    const double t_eq = std::remainder(t, 2 * M_PI);  // in [-pi, pi]
    CHECK((w - t_eq * u).norm() < 1e-12);
  }
  // From a matrix built by Eigen (not by rotation_from_vector).
  for (int k = 0; k < 20; ++k) {
    const Vec3 u = random_unit(gen);
    const double t = 0.15 * (k + 1);  // up to 3.0
    const Mat3 R = Eigen::AngleAxisd(t, u).toRotationMatrix();
    CHECK((rotation_to_vector(R) - t * u).norm() < 1e-13);
  }
}

TEST_CASE("rotation_angle equals acos((tr - 1) / 2)", "[rotation]") {
  std::mt19937 gen(5);
  for (double t : test_angles())
    for (int k = 0; k < 4; ++k) {
      const Mat3 R = reference_rotation(t * random_unit(gen));
      const double a = rotation_angle(R);
      const double c = std::max(-1.0, std::min(1.0, (R.trace() - 1) / 2));
      INFO("angle " << t << " rotation_angle " << a);
      // acos is exact to ~sqrt(eps) near 0 and pi, and to ~eps elsewhere.
      CHECK(a == Approx(std::acos(c)).margin(3e-8));
      if (t > 1e-3 && t < 3.1) CHECK(a == Approx(std::acos(c)).epsilon(1e-13));
      // atan2 keeps full accuracy where acos does not.
      CHECK(a == Approx(t).epsilon(1e-12).margin(1e-15));
      CHECK(a >= 0);
      CHECK(a <= M_PI);
    }
  // Composed rotations: the angle of Rz(c) Ry(b) Rx(a) (the matrix of docs/math.md#sensitivity-indices).
  for (double s : {1e-3, 0.1, 1.0}) {
    const Mat3 Q = (Eigen::AngleAxisd(0.7 * s, Vec3::UnitZ()) * Eigen::AngleAxisd(0.2 * s, Vec3::UnitY()) *
                    Eigen::AngleAxisd(0.5 * s, Vec3::UnitX()))
                       .toRotationMatrix();
    CHECK(rotation_angle(Q) == Approx(Eigen::AngleAxisd(Q).angle()).epsilon(1e-12));
    CHECK(rotation_angle(Q) == Approx(std::acos((Q.trace() - 1) / 2)).margin(3e-8));
  }
}
