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

/// probability() at many thresholds (mm and rad): position[j] = P(|dp| <= positions[j]) and
/// orientation[j] = P(|dtheta| <= orientations[j]).
struct Probabilities {
  VecX position;
  VecX orientation;
};
/// The error map and each covariance's eigen-decomposition once per pose, then one generalized
/// chi-square CDF per threshold; each entry is bit-identical to probability()'s. An empty vector
/// asks for no probability of its kind. Throws InvalidArgument as probability() does (any
/// threshold that is negative or not finite).
Probabilities probabilities(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                            const Eigen::Ref<const VecX>& positions, const Eigen::Ref<const VecX>& orientations);
/// The argument checks of probabilities() without the computation.
void check_probabilities_arguments(const Tolerances& tolerances, const Eigen::Ref<const VecX>& positions,
                                   const Eigen::Ref<const VecX>& orientations);

}  // namespace pkmsens
