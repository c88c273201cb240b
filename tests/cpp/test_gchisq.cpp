// Tests of the generalized chi-square CDF (pkmsens::gchisq_cdf) and the Gaussian ball
// probability. The references are independent of the implementation (which inverts the
// Laplace transform along a saddle-point contour with the trapezoidal rule): closed
// forms, real-space integrals with Gauss-Kronrod quadrature, and Monte Carlo.
#include "catch.hpp"

#include "detail/gchisq.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>

#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <boost/math/special_functions/erf.hpp>
#include <boost/math/special_functions/gamma.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;
using GK61 = boost::math::quadrature::gauss_kronrod<double, 61>;

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double e : v) out[i++] = e;
  return out;
}

// P(a Z1^2 + b Z2^2 <= x) and P(... > x), a >= b > 0, as 1-D integrals over Z1 (the
// chi-square(1) density times the chi-square(1) CDF), substituted Z1 = sqrt(x/a) sin(theta)
// so that the integrand is smooth on [0, pi/2]:
//   F = sqrt(2/pi) int_0^{pi/2} exp(-V^2 sin^2/2) erf(k cos) V cos dtheta,
//   V = sqrt(x/a), k = sqrt(x/(2b)); S likewise with erfc plus P(a Z1^2 > x).
double two_weight_cdf(double a, double b, double x) {
  if (a < b) std::swap(a, b);
  const double V = std::sqrt(x / a), k = std::sqrt(x / (2 * b));
  auto f = [&](double th) {
    const double s = std::sin(th), c = std::cos(th);
    return std::exp(-0.5 * V * V * s * s) * boost::math::erf(k * c) * V * c;
  };
  return std::sqrt(2 / kPi) * GK61::integrate(f, 0.0, kPi / 2, 15, 1e-13);
}
double two_weight_sf(double a, double b, double x) {
  if (a < b) std::swap(a, b);
  const double V = std::sqrt(x / a), k = std::sqrt(x / (2 * b));
  auto f = [&](double th) {
    const double s = std::sin(th), c = std::cos(th);
    return std::exp(-0.5 * V * V * s * s) * boost::math::erfc(k * c) * V * c;
  };
  return std::sqrt(2 / kPi) * GK61::integrate(f, 0.0, kPi / 2, 15, 1e-13) + boost::math::erfc(V / std::sqrt(2.0));
}

// P(a Z1^2 + b Z2^2 + c Z3^2 <= x) as a nested 2-D integral: with
// Z1 = sqrt(x/a) sin(psi) cos(phi), Z2 = sqrt(x/b) sin(psi) sin(phi) over the positive
// quadrant, the condition on Z3 is c Z3^2 <= x cos^2(psi), so
//   F = (2/pi) x/sqrt(ab) int_0^{pi/2} int_0^{pi/2}
//         exp(-x sin^2(psi) (cos^2 phi / a + sin^2 phi / b) / 2) erf(sqrt(x/(2c)) cos psi)
//         sin psi cos psi dpsi dphi.
double three_weight_cdf(double a, double b, double c, double x) {
  const double k = std::sqrt(x / (2 * c));
  auto outer = [&](double phi) {
    const double q = std::cos(phi) * std::cos(phi) / a + std::sin(phi) * std::sin(phi) / b;
    auto inner = [&](double psi) {
      const double s = std::sin(psi), co = std::cos(psi);
      return std::exp(-0.5 * x * s * s * q) * boost::math::erf(k * co) * s * co;
    };
    return GK61::integrate(inner, 0.0, kPi / 2, 15, 1e-13);
  };
  return (2 / kPi) * x / std::sqrt(a * b) * GK61::integrate(outer, 0.0, kPi / 2, 15, 1e-13);
}

}  // namespace

TEST_CASE("gchisq_cdf: equal weights give the chi-square CDF, k = 1..6", "[gchisq]") {
  for (int k = 1; k <= 6; ++k) {
    for (double lambda : {0.3, 1.0, 7.5}) {
      const Eigen::VectorXd w = Eigen::VectorXd::Constant(k, lambda);
      for (double q : {1e-3, 0.05, 0.3, 1.0, 2.0, 5.0, 12.0, 30.0}) {
        const double x = q * k * lambda;
        const double exact = boost::math::gamma_p(0.5 * k, 0.5 * x / lambda);
        INFO("k = " << k << ", lambda = " << lambda << ", x = " << x);
        REQUIRE(pkmsens::gchisq_cdf(w, x) == Approx(exact).margin(1e-15).epsilon(1e-14));
        // Nearly equal weights (relative spread 1e-10) take the general path; they move
        // the CDF by ~1e-10 only.
        Eigen::VectorXd wn = w;
        for (int j = 0; j < k; ++j) wn[j] *= 1.0 + 1e-10 * j;
        REQUIRE(std::abs(pkmsens::gchisq_cdf(wn, x) - exact) < 1e-9);
      }
    }
  }
}

TEST_CASE("gchisq_cdf: two weights against an independent 1-D integral", "[gchisq]") {
  const std::vector<std::pair<double, double>> pairs = {{1.0, 0.5},  {2.0, 1.9},  {1.0, 0.01}, {3.0, 1e-4},
                                                        {1.0, 1e-6}, {1e-6, 1.0}, {5e3, 2e-3}};
  for (const auto& [a, b] : pairs) {
    const Eigen::VectorXd w = vec({a, b});
    const double mean = a + b;
    for (double q = 1e-4; q < 60; q *= 1.6) {
      const double x = q * mean;
      const pkmsens::detail::GchisqTails t = pkmsens::detail::gchisq_tails(w, x);
      const double F = two_weight_cdf(a, b, x), S = two_weight_sf(a, b, x);
      INFO("w = (" << a << ", " << b << "), x = " << x << ", F = " << F << ", S = " << S);
      REQUIRE(t.cdf == pkmsens::gchisq_cdf(w, x));
      REQUIRE(std::abs(t.cdf - F) < 1e-12);
      REQUIRE(t.cdf + t.sf == Approx(1.0).epsilon(1e-15));
      // The smaller tail carries a small relative error (both tails down to ~1e-20 here).
      if (F < 0.5) {
        REQUIRE(t.cdf == Approx(F).epsilon(1e-9));
      } else {
        REQUIRE(t.sf == Approx(S).epsilon(1e-9));
      }
    }
  }
}

TEST_CASE("gchisq_cdf: far tails with weights spread by 1e6", "[gchisq]") {
  // w = (1, 1e-6): P(Q <= x) ~ 1e-12 near x ~ 1.3e-18 and P(Q > x) ~ 1e-12 near x ~ 51.
  const double a = 1.0, b = 1e-6;
  const Eigen::VectorXd w = vec({a, b});
  for (double x : {1e-20, 1e-18, 1e-15, 1e-12, 1e-9}) {
    const double F = two_weight_cdf(a, b, x);
    INFO("x = " << x << ", F = " << F);
    REQUIRE(F < 1e-3);
    REQUIRE(pkmsens::gchisq_cdf(w, x) == Approx(F).epsilon(1e-9));
  }
  for (double x : {30.0, 51.0, 80.0, 150.0}) {
    const double S = two_weight_sf(a, b, x);
    INFO("x = " << x << ", S = " << S);
    REQUIRE(pkmsens::detail::gchisq_tails(w, x).sf == Approx(S).epsilon(1e-9));
    REQUIRE(std::abs(pkmsens::gchisq_cdf(w, x) - (1.0 - S)) < 1e-15);
  }
}

TEST_CASE("gchisq_cdf: three weights against a nested integration", "[gchisq]") {
  const std::vector<std::array<double, 3>> sets = {
      {{1.0, 0.5, 0.2}}, {{3.0, 0.3, 0.05}}, {{1.0, 1.0, 0.25}}, {{0.7, 0.7, 0.7}}, {{2.0, 0.01, 0.6}}};
  for (const auto& s : sets) {
    // The erf factor is smoothest with the largest weight as c.
    std::array<double, 3> w3 = s;
    std::sort(w3.begin(), w3.end());
    const Eigen::VectorXd w = vec({s[0], s[1], s[2]});
    const double mean = s[0] + s[1] + s[2];
    for (double q : {0.01, 0.1, 0.4, 1.0, 2.0, 4.0}) {
      const double x = q * mean;
      const double ref = three_weight_cdf(w3[0], w3[1], w3[2], x);
      INFO("w = (" << s[0] << ", " << s[1] << ", " << s[2] << "), x = " << x << ", ref = " << ref);
      REQUIRE(std::abs(pkmsens::gchisq_cdf(w, x) - ref) < 1e-11);
    }
  }
}

TEST_CASE("gchisq_cdf: three weights against Monte Carlo", "[gchisq]") {
  const double a = 2.0, b = 0.5, c = 0.05;
  const Eigen::VectorXd w = vec({a, b, c});
  const std::vector<double> xs = {0.05, 0.3, 1.0, 2.5, 6.0, 12.0};
  std::vector<long> below(xs.size(), 0);
  const long N = 1000000;
  std::mt19937_64 rng(123456789);
  std::normal_distribution<double> normal;
  for (long i = 0; i < N; ++i) {
    const double z1 = normal(rng), z2 = normal(rng), z3 = normal(rng);
    const double q = a * z1 * z1 + b * z2 * z2 + c * z3 * z3;
    for (std::size_t j = 0; j < xs.size(); ++j) below[j] += q <= xs[j];
  }
  for (std::size_t j = 0; j < xs.size(); ++j) {
    const double p = static_cast<double>(below[j]) / N;
    const double F = pkmsens::gchisq_cdf(w, xs[j]);
    const double se = std::sqrt(std::max(F * (1 - F), 1e-12) / N);
    INFO("x = " << xs[j] << ", F = " << F << ", MC = " << p << ", se = " << se);
    REQUIRE(std::abs(p - F) < 5 * se);
  }
}

TEST_CASE("gchisq_cdf: zero weights, limits and monotonicity", "[gchisq]") {
  SECTION("zero weights drop out") {
    for (double x : {0.01, 0.7, 3.0, 20.0}) {
      REQUIRE(pkmsens::gchisq_cdf(vec({0.0, 1.0, 0.0, 0.5, 0.0}), x) == pkmsens::gchisq_cdf(vec({1.0, 0.5}), x));
      REQUIRE(pkmsens::gchisq_cdf(vec({0.0, 2.0, 0.0}), x) == pkmsens::gchisq_cdf(vec({2.0}), x));
    }
  }
  SECTION("all weights zero: Q == 0") {
    const Eigen::VectorXd z = Eigen::VectorXd::Zero(4);
    REQUIRE(pkmsens::gchisq_cdf(z, 0.0) == 1.0);
    REQUIRE(pkmsens::gchisq_cdf(z, 1.0) == 1.0);
    REQUIRE(pkmsens::gchisq_cdf(z, -1.0) == 0.0);
  }
  SECTION("x <= 0 and x = inf") {
    const Eigen::VectorXd w = vec({1.0, 0.3, 0.01});
    REQUIRE(pkmsens::gchisq_cdf(w, 0.0) == 0.0);
    REQUIRE(pkmsens::gchisq_cdf(w, -5.0) == 0.0);
    REQUIRE(pkmsens::gchisq_cdf(w, -std::numeric_limits<double>::infinity()) == 0.0);
    REQUIRE(pkmsens::gchisq_cdf(w, std::numeric_limits<double>::infinity()) == 1.0);
  }
  SECTION("monotone in x from 0 to 1") {
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> expo(-6.0, 1.0);
    for (int t = 0; t < 12; ++t) {
      Eigen::VectorXd w(2 + t % 5);
      for (Eigen::Index j = 0; j < w.size(); ++j) w[j] = std::pow(10.0, expo(rng));
      double prev = 0.0;
      for (double x = 1e-9 * w.maxCoeff(); x < 300 * w.sum(); x *= 1.25) {
        const double F = pkmsens::gchisq_cdf(w, x);
        INFO("w = " << w.transpose() << ", x = " << x);
        REQUIRE(F >= 0.0);
        REQUIRE(F <= 1.0);
        REQUIRE(F >= prev - 1e-15);
        prev = F;
      }
      REQUIRE(prev == Approx(1.0).margin(1e-14));
      REQUIRE(pkmsens::gchisq_cdf(w, 1e-12 * w.minCoeff()) < 1e-10);
    }
  }
  SECTION("scale invariance") {
    const Eigen::VectorXd w = vec({1.0, 0.4, 0.1, 0.02});
    for (double x : {0.05, 0.5, 1.5, 6.0}) {
      const double F = pkmsens::gchisq_cdf(w, x);
      for (double s : {1e-150, 1e-6, 1e6, 1e150})
        REQUIRE(pkmsens::gchisq_cdf(s * w, s * x) == Approx(F).epsilon(1e-12));
    }
  }
}

TEST_CASE("gchisq_cdf rejects bad input", "[gchisq]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_AS(pkmsens::gchisq_cdf(vec({1.0, -0.1}), 1.0), pkmsens::InvalidArgument);
  REQUIRE_THROWS_AS(pkmsens::gchisq_cdf(vec({1.0, nan}), 1.0), pkmsens::InvalidArgument);
  REQUIRE_THROWS_AS(pkmsens::gchisq_cdf(vec({inf, 1.0}), 1.0), pkmsens::InvalidArgument);
  REQUIRE_THROWS_AS(pkmsens::gchisq_cdf(vec({1.0, 0.5}), nan), pkmsens::InvalidArgument);
  REQUIRE_THROWS_AS(pkmsens::gchisq_cdf(Eigen::VectorXd(0), 1.0), pkmsens::InvalidArgument);
  REQUIRE_THROWS_WITH(pkmsens::gchisq_cdf(vec({1.0, -0.1}), 1.0), Catch::Contains("weights"));
}

TEST_CASE("gaussian_ball_probability", "[gchisq]") {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal;
  auto random_rotation = [&](int n) {  // Gram-Schmidt on a Gaussian matrix
    Eigen::MatrixXd A(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) A(i, j) = normal(rng);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < j; ++i) A.col(j) -= A.col(i).dot(A.col(j)) * A.col(i);
      A.col(j).normalize();
    }
    return A;
  };
  SECTION("equals gchisq_cdf of the eigenvalues, sizes 1..6") {
    for (int n = 1; n <= 6; ++n) {
      Eigen::VectorXd lam(n);
      for (int j = 0; j < n; ++j) lam[j] = std::pow(10.0, -j);  // spread 1e5
      const Eigen::MatrixXd R = random_rotation(n);
      const Eigen::MatrixXd cov = R * lam.asDiagonal() * R.transpose();
      for (double t : {0.05, 0.5, 1.0, 2.0, 4.0}) {
        INFO("n = " << n << ", t = " << t);
        REQUIRE(pkmsens::gaussian_ball_probability(cov, t) ==
                Approx(pkmsens::gchisq_cdf(lam, t * t)).margin(1e-12).epsilon(1e-10));
      }
    }
  }
  SECTION("1-D and isotropic closed forms") {
    const double sigma = 0.2;
    Eigen::MatrixXd c1(1, 1);
    c1(0, 0) = sigma * sigma;
    for (double t : {0.01, 0.2, 0.5})
      REQUIRE(pkmsens::gaussian_ball_probability(c1, t) ==
              Approx(std::erf(t / (sigma * std::sqrt(2.0)))).epsilon(1e-13));
    const Eigen::MatrixXd c3 = sigma * sigma * Eigen::MatrixXd::Identity(3, 3);
    for (double t : {0.1, 0.3, 0.6})
      REQUIRE(pkmsens::gaussian_ball_probability(c3, t) ==
              Approx(boost::math::gamma_p(1.5, 0.5 * t * t / (sigma * sigma))).epsilon(1e-13));
  }
  SECTION("rank-deficient and round-off negative eigenvalues") {
    // A planar error: rank 2 out of 3, with the zero eigenvalue perturbed to -1e-18.
    const Eigen::MatrixXd R = random_rotation(3);
    const Eigen::Vector3d lam(1e-2, 4e-3, -1e-18);
    const Eigen::MatrixXd cov = R * lam.asDiagonal() * R.transpose();
    for (double t : {0.05, 0.1, 0.3})
      REQUIRE(pkmsens::gaussian_ball_probability(cov, t) ==
              Approx(pkmsens::gchisq_cdf(Eigen::Vector2d(1e-2, 4e-3), t * t)).epsilon(1e-10));
    REQUIRE(pkmsens::gaussian_ball_probability(Eigen::MatrixXd::Zero(3, 3), 0.0) == 1.0);
  }
  SECTION("bad input throws") {
    const Eigen::MatrixXd good = Eigen::MatrixXd::Identity(3, 3);
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(Eigen::MatrixXd(0, 0), 1.0), pkmsens::InvalidArgument);
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(Eigen::MatrixXd::Identity(7, 7), 1.0),
                      pkmsens::InvalidArgument);
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(Eigen::MatrixXd::Ones(3, 2), 1.0), pkmsens::InvalidArgument);
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(good, -1.0), pkmsens::InvalidArgument);
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(good, std::numeric_limits<double>::quiet_NaN()),
                      pkmsens::InvalidArgument);
    Eigen::MatrixXd bad = good;
    bad(0, 1) = 0.5;  // not symmetric
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(bad, 1.0), pkmsens::InvalidArgument);
    bad = good;
    bad(2, 2) = -0.5;  // clearly negative eigenvalue
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(bad, 1.0), pkmsens::InvalidArgument);
    bad = good;
    bad(1, 1) = std::numeric_limits<double>::infinity();
    REQUIRE_THROWS_AS(pkmsens::gaussian_ball_probability(bad, 1.0), pkmsens::InvalidArgument);
  }
}

// ---- gchisq_quantile and gchisq_cdf_gradient: the quantile against the CDF it inverts and the
// chi-square closed form (Boost's gamma_p_inv), the derivatives against the closed forms of the
// scaled chi-square(1) and chi-square(2) laws.

TEST_CASE("gchisq_quantile inverts gchisq_cdf", "[gchisq]") {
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

TEST_CASE("gchisq_quantile of equal weights is the chi-square quantile", "[gchisq]") {
  for (int m = 1; m <= 3; ++m) {
    Eigen::VectorXd w = Eigen::VectorXd::Constant(m, 0.7);
    for (double q : {0.05, 0.5, 0.99}) {
      const double ref = 0.7 * 2.0 * boost::math::gamma_p_inv(0.5 * m, q);
      CHECK(pkmsens::gchisq_quantile(w, q) == Approx(ref).epsilon(1e-10));
    }
  }
}

TEST_CASE("gchisq_cdf_gradient matches closed forms", "[gchisq]") {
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

TEST_CASE("synthesis primitives reject bad input", "[gchisq]") {
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({1.0}), 0.0), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({1.0}), 1.0), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({0.0, 0.0}), 0.5), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(vec({-1.0}), 0.5), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_quantile(Eigen::VectorXd(), 0.5), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_cdf_gradient(vec({1.0}), 0.0), pkmsens::InvalidArgument);
  CHECK_THROWS_AS(pkmsens::gchisq_cdf_gradient(vec({1.0}), std::nan("")), pkmsens::InvalidArgument);
}
