#pragma once
/// \file
/// Exact worst case of the pose error over the tolerance box (docs/math.md#worst-case).
#include <array>

#include <pkmsens/machine.hpp>
#include <pkmsens/tolerance.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens {

/// pkmsens.WorstCase in Python.
struct WorstCase {
  double position = 0;                             ///< exact max |dp| over the tolerance box (mm)
  double orientation = 0;                          ///< exact max |dtheta| (rad)
  std::array<double, 2> position_bounds = {0, 0};  ///< cheap bounds: sum_k t_k |J_:k| and |sum_k t_k |J_:k||
  std::array<double, 2> orientation_bounds = {0, 0};
  VecX position_errors;  ///< the maximising error vector (a vertex of the box)
  VecX orientation_errors;
};

/// max |J e| over |e_k| <= t_k for the linear map J = error_map(machine, p, tolerances.parameters())
/// (the farthest vertex of a zonotope, zonotope.hpp). Throws InvalidArgument for a bad pose.
WorstCase worst_case(const Machine& machine, const Vec3& p, const Tolerances& tolerances);

}  // namespace pkmsens
