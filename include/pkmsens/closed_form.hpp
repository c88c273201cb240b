#pragma once
/// \file
/// Closed-form probabilities of the pose error for normal errors on the linear model
/// (docs/math.md#closed-form-probability).
#include <utility>

#include <pkmsens/machine.hpp>
#include <pkmsens/tolerance.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens {

/// (P(|dp| <= position), P(|dtheta| <= orientation)) for normal errors on the linear model:
/// generalized chi-square CDFs with the eigenvalues of J S J^T as weights (gchisq.hpp).
/// Thresholds in mm and rad. Throws InvalidArgument for a non-normal distribution or
/// negative/non-finite thresholds.
std::pair<double, double> probability(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                                      double position, double orientation);
/// The argument checks of probability() without the computation (for a batch: once, before
/// the poses): throws InvalidArgument for a non-normal distribution or thresholds that are
/// not finite and >= 0.
void check_probability_arguments(const Tolerances& tolerances, double position, double orientation);

}  // namespace pkmsens
