// Closed-form probabilities for normal errors on the linear model (closed_form.hpp).
#include <pkmsens/closed_form.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include <pkmsens/checks.hpp>
#include "detail/closed_form.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>

namespace pkmsens {

void check_probability_arguments(const Tolerances& tolerances, double position, double orientation) {
  if (tolerances.distribution() != Distribution::normal)
    detail::fail("distribution", "'normal' for the closed-form probability (use monte_carlo for the others)",
                 detail::quote(to_string(tolerances.distribution())));
  detail::check_nonnegative(position, "position", "a threshold in mm");
  detail::check_nonnegative(orientation, "orientation", "a threshold in rad");
}

namespace detail {

ScaledCovariance covariance(const Mat3X& J, const VecX& sigma) {
  const Mat3X Js = J * sigma.asDiagonal();
  const double m = Js.cwiseAbs().maxCoeff();
  const double scale = m > 0 && std::isfinite(m) ? std::ldexp(1.0, std::ilogb(m)) : 1.0;
  const Mat3X Ju = Js / scale;
  return {Ju * Ju.transpose(), scale};
}

// |X|^2 = sum_i lambda_i Z_i^2 <= lambda_max chi^2_k (k = the rank of cov), so
// r = sqrt(lambda_max q_k) with q_k the 1 - 1e-6 quantile of chi-square(k) has P(|X| <= r) >=
// 1 - 1e-6 and is at most sqrt(q_3 / q_1) = 1.13 times the exact 1 - 1e-6 radius; no CDF
// evaluation (docs/math.md#monte-carlo).
double gaussian_radius(const ScaledCovariance& scaled) {
  const Mat3& cov = scaled.unit;
  // chi-square(k) quantiles at 1 - 1e-6 (scipy.stats.chi2.isf(1e-6, k)), rounded up
  constexpr double kQ[4] = {0.0, 23.928126976934830, 27.631021115928550, 30.664849706213600};
  const Mat3 sym = 0.5 * (cov + cov.transpose());
  const Eigen::SelfAdjointEigenSolver<Mat3> es(sym, Eigen::EigenvaluesOnly);
  const Vec3 lam = es.eigenvalues();
  const double lmax = lam.maxCoeff();
  if (!(lmax > 0)) return 0;
  int k = 0;
  for (int i = 0; i < 3; ++i) k += lam[i] > 1e-12 * lmax ? 1 : 0;
  return std::sqrt(lmax * kQ[k]) * (1 + 1e-12) * scaled.scale;
}

}  // namespace detail

std::pair<double, double> probability(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                                      double position, double orientation) {
  check_probability_arguments(tolerances, position, orientation);
  const Mat6X X = error_map(machine, p, tolerances.parameters());
  const VecX sigma = tolerances.sigma();
  const detail::ScaledCovariance cp = detail::covariance(X.topRows<3>(), sigma);
  const detail::ScaledCovariance co = detail::covariance(X.bottomRows<3>(), sigma);
  return {gaussian_ball_probability(cp.unit, position / cp.scale),
          gaussian_ball_probability(co.unit, orientation / co.scale)};
}

void check_probabilities_arguments(const Tolerances& tolerances, const Eigen::Ref<const VecX>& positions,
                                   const Eigen::Ref<const VecX>& orientations) {
  check_probability_arguments(tolerances, 0.0, 0.0);
  for (Eigen::Index j = 0; j < positions.size(); ++j)
    detail::check_nonnegative(positions[j], "position", "a threshold in mm");
  for (Eigen::Index j = 0; j < orientations.size(); ++j)
    detail::check_nonnegative(orientations[j], "orientation", "a threshold in rad");
}

Probabilities probabilities(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                            const Eigen::Ref<const VecX>& positions, const Eigen::Ref<const VecX>& orientations) {
  check_probabilities_arguments(tolerances, positions, orientations);
  const Mat6X X = error_map(machine, p, tolerances.parameters());
  const VecX sigma = tolerances.sigma();
  Probabilities out;
  if (positions.size() > 0) {
    const detail::ScaledCovariance cp = detail::covariance(X.topRows<3>(), sigma);
    out.position = gaussian_ball_probabilities(cp.unit, positions / cp.scale);
  }
  if (orientations.size() > 0) {
    const detail::ScaledCovariance co = detail::covariance(X.bottomRows<3>(), sigma);
    out.orientation = gaussian_ball_probabilities(co.unit, orientations / co.scale);
  }
  return out;
}

}  // namespace pkmsens
