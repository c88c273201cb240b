// Generalized chi-square quantile and CDF derivatives for the tolerance synthesis.
#include <pkmsens/errors.hpp>
#include "detail/gchisq.hpp"
#include <pkmsens/gchisq.hpp>
#include "detail/gchisq.hpp"
#include <pkmsens/synthesis.hpp>

#include <boost/math/tools/toms748_solve.hpp>

#include <cmath>
#include <cstdint>
#include <string>

namespace pkmsens {
namespace {

void check_weights(const Eigen::Ref<const Eigen::VectorXd>& w) {
  if (w.size() == 0) throw InvalidArgument("weights must have at least one entry");
  for (Eigen::Index k = 0; k < w.size(); ++k)
    if (!std::isfinite(w[k]) || w[k] < 0)
      throw InvalidArgument("weights must be finite and >= 0, got " + std::to_string(w[k]));
  if (!(w.maxCoeff() > 0))
    throw InvalidArgument("at least one weight must be > 0 (the quadratic form is identically 0)");
}

}  // namespace

double gchisq_quantile(const Eigen::Ref<const Eigen::VectorXd>& weights, double q) {
  check_weights(weights);
  if (!(q > 0 && q < 1)) throw InvalidArgument("q must be in (0, 1), got " + std::to_string(q));
  const bool upper = q > 0.5;
  const double target = std::log(upper ? 1 - q : q);
  // g(u) increasing in u = log x: log P(Q <= x) - log q, or log q' - log P(Q > x) with q' = 1 - q.
  auto g = [&](double u) {
    const detail::GchisqTails t = detail::gchisq_tails(weights, std::exp(u));
    if (upper) return target - std::log(std::max(t.sf, 1e-300));
    return std::log(std::max(t.cdf, 1e-300)) - target;
  };
  double hi = std::log(weights.sum()), lo = hi;
  double ghi = g(hi), glo = ghi;
  for (int i = 0; ghi < 0 && i < 200; ++i) {
    lo = hi;
    glo = ghi;
    hi += std::log(2.0);
    ghi = g(hi);
  }
  for (int i = 0; glo > 0 && i < 400; ++i) {
    hi = lo;
    ghi = glo;
    lo -= std::log(2.0);
    glo = g(lo);
  }
  if (ghi < 0 || glo > 0) throw InvalidArgument("q = " + std::to_string(q) + " is too close to 0 or 1 for a quantile");
  if (ghi == 0) return std::exp(hi);
  if (glo == 0) return std::exp(lo);
  std::uintmax_t iterations = 100;
  const auto root = boost::math::tools::toms748_solve(
      g, lo, hi, glo, ghi, [](double a, double b) { return std::abs(b - a) <= 1e-13; }, iterations);
  return std::exp(0.5 * (root.first + root.second));
}

GchisqGradient gchisq_cdf_gradient(const Eigen::Ref<const Eigen::VectorXd>& weights, double x) {
  check_weights(weights);
  if (!(x > 0) || !std::isfinite(x)) throw InvalidArgument("x must be finite and > 0, got " + std::to_string(x));
  GchisqGradient out;
  out.cdf = gchisq_cdf(weights, x);
  out.dweights.resize(weights.size());
  const double total = weights.sum();
  Eigen::VectorXd w = weights;
  for (Eigen::Index k = 0; k < w.size(); ++k) {
    const double wk = weights[k];
    if (wk > 1e-6 * total) {
      const double h = 1e-4 * wk;
      w[k] = wk + h;
      const double fp = gchisq_cdf(w, x);
      w[k] = wk - h;
      const double fm = gchisq_cdf(w, x);
      out.dweights[k] = (fp - fm) / (2 * h);
    } else {
      const double h = 1e-6 * total;
      w[k] = wk + h;
      out.dweights[k] = (gchisq_cdf(w, x) - out.cdf) / h;
    }
    w[k] = wk;
  }
  const double h = 1e-4 * x;
  out.dx = (gchisq_cdf(weights, x + h) - gchisq_cdf(weights, x - h)) / (2 * h);
  return out;
}

}  // namespace pkmsens
