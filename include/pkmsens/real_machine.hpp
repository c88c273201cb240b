#pragma once
// pkmsens::RealMachine: a machine with given raw errors, as it really moves. Its forward
// kinematics is the exact model solved for the pose at commanded joint coordinates; its inverse
// kinematics is the compensation (the commands that put the real machine at a target); its pose
// Jacobian with respect to the 60 raw errors is exact at any error (forward-mode automatic
// differentiation of the generated residual plus the implicit function theorem).
// See docs/math.md#calibration and docs/math.md#compensation.
#include <memory>

#include <pkmsens/machine.hpp>

namespace pkmsens {
namespace detail {
struct DualErrors;      // the errors as seeded dual numbers (src/real_machine.cpp)
struct Differentiable;  // a machine's generated residual on dual numbers (src/real_machine.cpp)
}  // namespace detail

// The pose reached by a real machine at commanded joint coordinates.
struct RealPose {
  Vec3 position;   // P (mm, base frame)
  Vec3 theta;      // rotation vector of the platform (rad)
  Mat3 rotation;   // Rot(theta)
  int iterations;  // Newton iterations of the exact model
};

class RealMachine {
 public:
  // errors: the 60 raw errors (in the order of raw_parameters(), mm and rad).
  RealMachine(const Machine& nominal, const Vec60& errors);

  const Machine& nominal() const { return nominal_; }
  const Vec60& errors() const { return errors_; }

  // Pose reached at commanded joint coordinates rho (throws UnreachablePose / NotConverged).
  RealPose pose(const Vec3& rho) const;
  Vec3 forward_kinematics(const Vec3& rho) const { return pose(rho).position; }
  // Commanded joint coordinates that put the real machine's platform at p (Newton on rho from the
  // nominal inverse kinematics); throws UnreachablePose when p is out of reach.
  Vec3 inverse_kinematics(const Vec3& p, double tolerance = 1e-10, int max_iterations = 20) const;

  // Exact Jacobians at commanded rho: dX_de (6x60; rows dP then dtheta of the rotation vector),
  // dP_drho (3x3). Either pointer may be null. Returns the pose.
  RealPose jacobian(const Vec3& rho, Mat6x60* dX_de, Mat3* dP_drho = nullptr) const;
  // The same with the rotation rows as d delta / de for the update Rp <- Rot(delta) Rp (the form
  // the measurement residuals compose with instrument frames).
  RealPose jacobian_delta(const Vec3& rho, Mat6x60* dX_de) const;

 private:
  // dg/dX at the pose (6x6, X = (P, delta) with Rp <- Rot(delta) Rp) and dg/de (6x60).
  void closure_derivatives(const Vec3& rho, const RealPose& x, Mat6* dg_dx, Mat6x60* dg_de) const;
  // dP/drho at the pose (3x3), with a single derivative direction (cheaper than dg/de).
  Mat3 joint_jacobian(const Vec3& rho, const RealPose& x) const;

  Machine nominal_;
  Vec60 errors_;
  Mat3 rot_[9];
  // The errors, their rotations and the dimensions as dual numbers seeded for dg/de (constant for
  // this machine, so built once; shared by copies).
  std::shared_ptr<const detail::DualErrors> dual_;
  const detail::Differentiable* differentiable_ = nullptr;  // the machine's Dual instantiations
};

// Inverse of the left Jacobian of SO(3) at rotation vector theta: d log(Rot(delta) Rot(theta)) /
// d delta at delta = 0.
Mat3 so3_left_jacobian_inverse(const Vec3& theta);
// Left Jacobian of SO(3): d (Rot(theta + dtheta) Rot(theta)^T) / d dtheta, as a rotation vector.
Mat3 so3_left_jacobian(const Vec3& theta);

}  // namespace pkmsens
