// Tests of the tolerance-synthesis primitives (pkmsens/synthesis.hpp): the generalized
// chi-square quantile against the CDF it inverts and against the chi-square closed form
// (Boost's gamma_p_inv), and the CDF derivatives against closed forms of the scaled
// chi-square(1) and chi-square(2) laws.
#include "catch.hpp"

#include "detail/gchisq.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>
#include <pkmsens/synthesis.hpp>

#include <boost/math/special_functions/gamma.hpp>

#include <cmath>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double e : v) out[i++] = e;
  return out;
}

}  // namespace

TEST_CASE("gchisq_quantile inverts gchisq_cdf", "[synthesis]") {
  const std::vector<Eigen::VectorXd> weights = {vec({1.0}), vec({2.0, 2.0, 2.0}), vec({0.3, 1.0, 4.0}),
                                                vec({1e-6, 0.0, 3.0}), vec({5e-3, 2e-3, 1e-4})};
  for (const auto& w : weights) {
    for (double q : {1e-6, 0.01, 0.5, 0.9, 0.99, 0.999999}) {
      const double x = pkmsens::gchisq_quantile(w, q);
      const pkmsens::detail::GchisqTails t = pkmsens::detail::gchisq_tails(w, x);
      if (q > 0.5)
        CHECK(t.sf == Approx(1 - q).epsilon(1e-9));
      else
        CHECK(t.cdf == Approx(q).epsilon(1e-9));
    }
  }
}

TEST_CASE("gchisq_quantile of equal weights is the chi-square quantile", "[synthesis]") {
  for (int m = 1; m <= 3; ++m) {
    Eigen::VectorXd w = Eigen::VectorXd::Constant(m, 0.7);
    for (double q : {0.05, 0.5, 0.99}) {
      const double ref = 0.7 * 2.0 * boost::math::gamma_p_inv(0.5 * m, q);
      CHECK(pkmsens::gchisq_quantile(w, q) == Approx(ref).epsilon(1e-10));
    }
  }
}

TEST_CASE("gchisq_cdf_gradient matches closed forms", "[synthesis]") {
  // One weight w: F = P(w Z^2 <= x), density f(x) = exp(-x / (2 w)) / sqrt(2 pi w x), and
  // F(w, x) = G(x / w) gives dF/dw = -(x / w) f(x).
  for (double w : {0.5, 2.0}) {
    for (double x : {0.1, 1.0, 6.0}) {
      const pkmsens::GchisqGradient g = pkmsens::gchisq_cdf_gradient(vec({w}), x);
      const double f = std::exp(-x / (2 * w)) / std::sqrt(2 * kPi * w * x);
      CHECK(g.cdf == Approx(std::erf(std::sqrt(x / (2 * w)))).epsilon(1e-10));
      CHECK(g.dx == Approx(f).epsilon(1e-6));
      CHECK(g.dweights[0] == Approx(-x / w * f).epsilon(1e-6));
    }
  }
  // Two weights a, b: the homogeneity F(c w, c x) = F(w, x) gives sum_k w_k dF/dw_k = -x dF/dx,
  // and for a = b the exponential law F = 1 - exp(-x / (2a)) gives dF/dw_k = -(x / (4 a^2)) exp(-x / (2a)).
  const pkmsens::GchisqGradient e = pkmsens::gchisq_cdf_gradient(vec({1.5, 1.5}), 2.0);
  CHECK(e.dweights[0] == Approx(-(2.0 / (4 * 1.5 * 1.5)) * std::exp(-2.0 / 3.0)).epsilon(1e-6));
  CHECK(e.dweights[1] == Approx(e.dweights[0]).epsilon(1e-6));
  const Eigen::VectorXd w = vec({0.2, 1.0, 3.0});
  const pkmsens::GchisqGradient h = pkmsens::gchisq_cdf_gradient(w, 2.5);
  CHECK(w.dot(h.dweights) == Approx(-2.5 * h.dx).epsilon(1e-6));
  CHECK(h.dweights.maxCoeff() < 0);
}

TEST_CASE("synthesis primitives reject bad input", "[synthesis]") {
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({1.0}), 0.0), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({1.0}), 1.0), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({0.0, 0.0}), 0.5), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({-1.0}), 0.5), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(Eigen::VectorXd(), 0.5), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_cdf_gradient(vec({1.0}), 0.0), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_cdf_gradient(vec({1.0}), std::nan("")), pkmsens::InvalidArgument);
}
