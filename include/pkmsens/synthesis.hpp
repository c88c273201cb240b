#pragma once
/// \file
/// Primitives of the tolerance synthesis (docs/math.md#synthesis): the quantile of a
/// generalized chi-square distribution and the derivatives of its CDF with respect to the
/// weights and to the threshold. The allocation itself (an optimisation over the tolerances
/// with the workspace's worst poses as constraints) is in the Python package, which uses these
/// through pkmsens._core; they are here because they are called thousands of times per run.
#include <Eigen/Core>

namespace pkmsens {

/// The q-quantile of Q = sum_k w_k Z_k^2 (Z_k iid standard normal): the x with
/// P(Q <= x) = q (see gchisq_cdf for the weights).
///
/// weights: w_k >= 0, finite, at least one > 0. q: 0 < q < 1.
/// Solved on log x with a bracketing root finder (TOMS 748) on the smaller tail (so that
/// q near 1 is as accurate as q near 0): relative accuracy about 1e-12.
/// Throws pkmsens::InvalidArgument on bad input.
double gchisq_quantile(const Eigen::Ref<const Eigen::VectorXd>& weights, double q);

/// The generalised chi-square CDF at x and its derivatives (gchisq_cdf_gradient).
struct GchisqGradient {
  double cdf = 0;            ///< P(Q <= x)
  Eigen::VectorXd dweights;  ///< d cdf / d w_k (<= 0)
  double dx = 0;             ///< d cdf / d x (the density of Q at x, >= 0)
};

/// P(Q <= x) and its derivatives, by central differences of gchisq_cdf with relative steps
/// 1e-4 (forward differences for weights below 1e-6 of their sum). Relative accuracy of the
/// derivatives about 1e-7. weights as gchisq_cdf, x > 0 finite.
GchisqGradient gchisq_cdf_gradient(const Eigen::Ref<const Eigen::VectorXd>& weights, double x);

}  // namespace pkmsens
