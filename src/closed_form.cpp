// Closed-form probabilities for normal errors on the linear model (closed_form.hpp).
#include <pkmsens/closed_form.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include <pkmsens/detail/closed_form.hpp>
#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>

namespace pkmsens {
namespace {

void check_threshold(double t, const char* name) {
  if (!std::isfinite(t) || t < 0)
    throw InvalidArgument(std::string(name) + " threshold must be a finite number >= 0, got " + std::to_string(t));
}

}  // namespace

namespace detail {

ScaledCovariance covariance(const Mat3X& J, const VecX& sigma) {
  const Mat3X Js = J * sigma.asDiagonal();
  const double m = Js.cwiseAbs().maxCoeff();
  const double scale = m > 0 && std::isfinite(m) ? std::ldexp(1.0, std::ilogb(m)) : 1.0;
  const Mat3X Ju = Js / scale;
  return {Ju * Ju.transpose(), scale};
}

double gaussian_radius(const ScaledCovariance& scaled) {
  const Mat3& cov = scaled.unit;
  const double s = std::sqrt(std::max(cov.trace(), 0.0));
  if (!(s > 0)) return 0;
  double lo = 0, hi = 8 * s;
  while (gaussian_ball_probability(cov, hi) < 1 - 1e-6) hi *= 2;
  for (int it = 0; it < 60 && hi - lo > 1e-6 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (gaussian_ball_probability(cov, mid) < 1 - 1e-6 ? lo : hi) = mid;
  }
  return hi * scaled.scale;
}

}  // namespace detail

std::pair<double, double> probability(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                                      double position, double orientation) {
  if (tolerances.distribution() != Distribution::normal)
    throw InvalidArgument("the closed-form probability needs distribution='normal' (got '" +
                          to_string(tolerances.distribution()) + "'); use monte_carlo for other distributions");
  check_threshold(position, "position");
  check_threshold(orientation, "orientation");
  const Mat6X X = error_map(machine, p, tolerances.parameters());
  const VecX sigma = tolerances.sigma();
  const detail::ScaledCovariance cp = detail::covariance(X.topRows<3>(), sigma);
  const detail::ScaledCovariance co = detail::covariance(X.bottomRows<3>(), sigma);
  return {gaussian_ball_probability(cp.unit, position / cp.scale),
          gaussian_ball_probability(co.unit, orientation / co.scale)};
}

}  // namespace pkmsens
