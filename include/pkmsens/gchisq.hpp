#pragma once
/// \file
/// Distribution of a positive semi-definite quadratic form in Gaussian variables
/// ("generalized chi-square", central case), used for the closed-form tolerance
/// probabilities (docs/math.md#closed-form-probability): for normal errors on the linear model the pose
/// error X = J e is Gaussian, and |X|_2^2 = sum_k lambda_k Z_k^2 with lambda_k the
/// eigenvalues of cov(X) and Z_k iid standard normal.
#include <Eigen/Core>

#include <pkmsens/types.hpp>

namespace pkmsens {

/// P(sum_k w_k Z_k^2 <= x), Z_k iid standard normal.
///
/// weights: w_k >= 0 and finite; zeros are allowed in any number (they drop out). At least
///   one entry is required.
/// x: any value but NaN. x <= 0 gives 0, except that when every weight is 0 the form is
///   identically 0 and the result is 1 for x >= 0. x = +inf gives 1.
///
/// Accuracy: better than 1e-9 absolute over the whole range (in testing < 3e-13), and
/// the smaller of P(Q <= x) and P(Q > x) is obtained with a small relative error (~1e-12;
/// see detail::gchisq_tails); a tail below 1e-60 is returned as exactly 0.
///
/// Method: a single distinct nonzero weight (possibly repeated m times) is a scaled
/// chi-square(m): regularized incomplete gamma function. Otherwise the Laplace
/// (Gil-Pelaez) inversion integral is evaluated along a contour through the saddle point
/// (see src/gchisq.cpp): 5-25 us per call for 2-6 weights (under 1 us for the
/// chi-square case). Throws pkmsens::InvalidArgument for an empty
/// weight vector, a negative, infinite or NaN weight, or NaN x; std::runtime_error if the
/// quadrature fails its error check (not observed in testing).
double gchisq_cdf(const Eigen::Ref<const VecX>& weights, double x);

/// P(|X|_2 <= t) for X ~ N(0, cov).
///
/// cov: square, 1x1 to 6x6, finite, symmetric (to a relative 1e-8) and positive
///   semi-definite. Eigenvalues above -1e-10 * max|eigenvalue| are round-off and are
///   clamped to 0; anything more negative throws.
/// t: radius, t >= 0 (t = +inf gives 1).
/// Returns gchisq_cdf(eigenvalues(cov), t^2). Throws pkmsens::InvalidArgument on bad input.
double gaussian_ball_probability(const Eigen::Ref<const MatX>& cov, double t);

/// P(|X|_2 <= t_j) for X ~ N(0, cov) at every radius t_j: the checks and the eigen-decomposition
/// of cov once, then one gchisq_cdf per radius; each entry is bit-identical to
/// gaussian_ball_probability(cov, t_j). An empty t gives an empty result (cov still checked).
VecX gaussian_ball_probabilities(const Eigen::Ref<const MatX>& cov, const Eigen::Ref<const VecX>& t);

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
