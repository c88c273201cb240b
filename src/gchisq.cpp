// Generalized chi-square CDF by numerical inversion of the Laplace transform along a
// saddle-point contour.
//
// Q = sum_j lambda_j Z_j^2 (Z_j iid N(0,1), lambda_j > 0) has the Laplace transform
//     L(p) = E exp(-p Q) = prod_j (1 + 2 lambda_j p)^(-m_j/2)
// (m_j = multiplicity of the distinct value lambda_j), analytic except on the cut
// (-inf, -1/(2 lambda_max)] of the negative real axis. The Bromwich / Gil-Pelaez
// inversion integral gives
//     F(x) = P(Q <= x) =  1/(2 pi i) int_{c-i inf}^{c+i inf} exp(p x) L(p) / p dp,  c > 0,
//     S(x) = P(Q >  x) = -1/(2 pi i) int_{c-i inf}^{c+i inf} exp(p x) L(p) / p dp,
//                                                     -1/(2 lambda_max) < c < 0,
// the second because moving the line across the pole at p = 0 (residue 1) turns F into
// F - 1. Imhof's formula is the c -> 0 principal-value form of the same integral. On a
// vertical line the integrand decays only like |p|^(-1 - r/2) while oscillating, so a
// truncated Imhof integral reaches 1e-9 only slowly, and not at all in relative terms
// in the tails (where it computes 1 - (1 - tail)).
//
// Here, as in S. O. Rice, SIAM J. Sci. Stat. Comput. 1 (1980) 438-448:
//   * c is the saddle point of phi(p) = p x - sum_j (m_j/2) log(1 + 2 lambda_j p) - log|p|
//     on the side (c > 0 for F, c < 0 for S) whose saddle-point estimate is smaller, so
//     that the smaller of F and S is obtained with a small relative error and the other
//     as 1 minus it: no cancellation in either tail;
//   * the vertical line is bent into the parabola p(y) = c + i y - a y^2, which follows
//     the direction of steepest descent at c and makes the integrand decay like
//     exp(-a x y^2). The parabola meets the real axis only at c, so it never touches the
//     cut or the pole and the deformation is exact.
// By conjugate symmetry the integral equals (1/pi) int_0^inf Im[f(p(y)) p'(y)] dy, a
// smooth, even, essentially non-oscillating integrand with Gaussian decay, which the
// trapezoidal rule (after a sinh change of variable) integrates with geometric
// convergence; Boost's adaptive trapezoidal rule needs 20 to 500 nodes (mean ~70).

// GCC 12 reports false -Wmaybe-uninitialized positives inside Eigen 3.4's tridiagonalisation
// (SelfAdjointEigenSolver) when Eigen is not included as a system header. The diagnostic
// is attributed to Eigen's own lines, so it is silenced where those headers are parsed.
// (GCC only: Clang has no such warning and would warn about the unknown option.)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#include "detail/gchisq.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>

#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <boost/math/quadrature/trapezoidal.hpp>
#include <boost/math/special_functions/gamma.hpp>
#include <boost/math/tools/toms748_solve.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace pkmsens {
namespace detail {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kHalfPi = 1.57079632679489661923;

// Tail probabilities below this are returned as exactly 0 (the other tail as 1). Since
// F(x) >= 1e-60 implies x / lambda_max >~ 1e-120, it keeps the saddle point below
// c ~ 1e121 and phi'' above 1e-250 (no underflow); it is far below any accuracy that
// matters.
constexpr double kNegligibleTail = 1e-60;

// Weights below this fraction of the largest are dropped: whenever the result is not
// already negligible (x / lambda_max >~ 1e-120), they change Q by a relative 1e-80.
constexpr double kNegligibleWeight = 1e-200;

// A distinct nonzero weight, normalised by the largest one (so lambda is in (0, 1]),
// with its multiplicity m (degrees of freedom of that chi-square term).
struct WeightGroup {
  double lambda;
  double m;
};

// The saddle point and the local shape of phi there.
struct Saddle {
  double c = 0;           // the point on the real axis
  double phi = 0;         // phi(c) (real: uses log|c|)
  double phi2 = 0;        // phi''(c) > 0
  double phi3 = 0;        // phi'''(c)
  std::vector<double> b;  // b_j = 1 + 2 lambda_j c, formed without cancellation
};

// phi, phi'', phi''' at s.c, given the b_j (passed in because for c close to -1/2 they
// must be formed as (1 - lambda_j) + lambda_j delta, not as 1 + 2 lambda_j c).
void saddle_shape(const std::vector<WeightGroup>& g, double x, Saddle& s) {
  double logsum = 0, d2 = 0, d3 = 0;
  for (std::size_t j = 0; j < g.size(); ++j) {
    const double q = g[j].lambda / s.b[j];
    logsum += 0.5 * g[j].m * std::log(s.b[j]);
    d2 += 2.0 * g[j].m * q * q;
    d3 += 8.0 * g[j].m * q * q * q;
  }
  const double ic = 1.0 / s.c;
  s.phi = s.c * x - logsum - std::log(std::abs(s.c));
  s.phi2 = d2 + ic * ic;
  s.phi3 = -d3 - 2.0 * ic * ic * ic;
}

// Saddle point of phi on (0, inf): root of phi'(c) = x - sum m lambda/(1+2 lambda c) - 1/c,
// which is increasing (phi is convex). phi' < 0 for c <= 1/x (the sum is positive) and
// phi' > 0 for c >= (2 + r)/x (the sum is at most r/(2c)), so [1/(2x), (2+r)/x] brackets
// the root. The saddle need not be exact: any nearby c gives the same integral.
Saddle saddle_positive(const std::vector<WeightGroup>& g, double x, double r) {
  auto dphi = [&](double c) {
    double sum = 0;
    for (const auto& w : g) sum += w.m * w.lambda / (1.0 + 2.0 * w.lambda * c);
    return x - sum - 1.0 / c;
  };
  const double lo = 0.5 / x, hi = (2.0 + r) / x;
  std::uintmax_t iters = 200;
  const auto root = boost::math::tools::toms748_solve(dphi, lo, hi, dphi(lo), dphi(hi),
                                                      boost::math::tools::eps_tolerance<double>(30), iters);
  Saddle s;
  s.c = 0.5 * (root.first + root.second);
  s.b.resize(g.size());
  for (std::size_t j = 0; j < g.size(); ++j) s.b[j] = 1.0 + 2.0 * g[j].lambda * s.c;
  saddle_shape(g, x, s);
  return s;
}

// Saddle point of phi on (-1/2, 0) (lambda_max = 1), parametrised by delta in (0, 1) with
// c = -(1 - delta)/2, so that b_j = (1 - lambda_j) + lambda_j delta keeps full relative
// accuracy next to the branch point (far upper tail: delta ~ 1/x). With u = 1 - delta,
// phi'(c) = x - sum m lambda/(1 - lambda u) + 2/u, increasing in delta; it is < 0 for
// delta <= min(1/2, m_max/(2(x+4))) (m_max = multiplicity of lambda = 1) and > 0 for
// u <= 1/(2 + M), M = sum m lambda, which gives the bracket.
Saddle saddle_negative(const std::vector<WeightGroup>& g, double x) {
  double msum = 0;
  for (const auto& w : g) msum += w.m * w.lambda;
  const double mmax = g.front().m;  // g is sorted, g.front().lambda == 1
  auto dphi = [&](double delta) {
    double sum = 0;
    for (const auto& w : g) sum += w.m * w.lambda / ((1.0 - w.lambda) + w.lambda * delta);
    return x - sum + 2.0 / (1.0 - delta);
  };
  const double lo = std::min(0.5, 0.5 * mmax / (x + 4.0));
  const double hi = 1.0 - 1.0 / (2.0 + msum);
  std::uintmax_t iters = 200;
  const auto root = boost::math::tools::toms748_solve(dphi, lo, hi, dphi(lo), dphi(hi),
                                                      boost::math::tools::eps_tolerance<double>(30), iters);
  const double delta = 0.5 * (root.first + root.second);
  Saddle s;
  s.c = -0.5 * (1.0 - delta);
  s.b.resize(g.size());
  for (std::size_t j = 0; j < g.size(); ++j) s.b[j] = (1.0 - g[j].lambda) + g[j].lambda * delta;
  saddle_shape(g, x, s);
  return s;
}

// log of the saddle-point approximation exp(phi(c)) / sqrt(2 pi phi''(c)) of the
// probability represented by the contour through s; used to choose the side.
double log_saddle_estimate(const Saddle& s) { return s.phi - 0.5 * std::log(2.0 * kPi * s.phi2); }

// The contour integral through saddle s: F(x) if s.c > 0, S(x) if s.c < 0.
double contour_probability(const std::vector<WeightGroup>& g, double x, const Saddle& s) {
  // Parabola curvature: a = -phi'''/(6 phi'') makes Im phi stationary to third order
  // along the path (local steepest descent). It is clamped to [0.2, 1] / dist, dist the
  // distance from c to the nearest singularity on its left (c > 0: the pole at 0;
  // c < 0: the branch point at -1/2): below, the Gaussian decay exp(-a x y^2) would set
  // in late; above, the path would bend back close to that singularity, where the
  // integrand peaks.
  const double w = 1.0 / std::sqrt(s.phi2);  // width of the saddle in y
  const double dist = s.c > 0 ? s.c : s.c + 0.5;
  const double a = std::min(std::max(-s.phi3 / (6.0 * s.phi2), 0.2 / dist), 1.0 / dist);
  const double logabsc = std::log(std::abs(s.c));

  // Integrand in the scaled variable sv = y / w:
  //   Im[ exp(Phi(p) - phi(c)) p'(y) ],  Phi(p) = p x - sum (m/2) log(1 + 2 lambda p) - log p,
  // with principal logs: 1 + 2 lambda p stays off the negative real axis along the path
  // (its imaginary part is 2 lambda y > 0), and exp(-log p) = 1/p for any branch.
  // 1 + 2 lambda p is formed as b (1 + z) with b = 1 + 2 lambda c accurate (see Saddle).
  auto integrand = [&](double sv) -> double {
    const double y = w * sv;
    const double ay2 = a * y * y;
    const std::complex<double> dp(-ay2, y);  // p - c
    std::complex<double> e = x * dp;
    for (std::size_t j = 0; j < g.size(); ++j) {
      // log(1 + z) = log1p(2 Re z + |z|^2)/2 + i arg(1 + z), accurate for small z; since
      // Im z >= 0 the argument is pi/2 - atan(Re(1 + z)/Im z) in [0, pi) (atan(+-inf) at
      // y = 0), which is much cheaper than the general complex log or atan2.
      const double k = 2.0 * g[j].lambda / s.b[j];
      const double zr = -k * ay2, zi = k * y;
      e -= 0.5 * g[j].m *
           std::complex<double>(0.5 * std::log1p(zr * (2.0 + zr) + zi * zi), kHalfPi - std::atan((1.0 + zr) / zi));
    }
    const double pr = s.c - ay2;  // p = pr + i y, y >= 0, pr != 0 at y = 0
    e -= std::complex<double>(0.5 * std::log(pr * pr + y * y) - logabsc, kHalfPi - std::atan(pr / y));
    const double mag = std::exp(e.real());
    return mag * (std::cos(e.imag()) - 2.0 * a * y * std::sin(e.imag()));
  };

  // |integrand| is exp(-a x y^2) times factors of order one at most, so it is below
  // ~1e-26 of its peak beyond a x y^2 = 60: integrate over sv in [0, smax].
  const double smax = std::sqrt(60.0 / (a * x)) / w;

  // Primary rule: trapezoidal in u with sv = sinh(u). The integrand is analytic and even
  // in sv (hence in u), so the trapezoidal rule on [0, U] converges geometrically, and
  // the sinh map covers both the O(1) saddle width and the longer algebraic-then-Gaussian
  // tail. Boost's adaptive version halves the step until successive levels agree to
  // 1e-11 of the L1 norm; in testing the true error then stayed below 1e-12 relative.
  const double umax = std::asinh(smax);
  auto mapped = [&](double u) {
    const double eu = std::exp(u), emu = 1.0 / eu;  // sinh and cosh from one exp
    return integrand(0.5 * (eu - emu)) * 0.5 * (eu + emu);
  };
  double err = 0, l1 = 0;
  double integral = boost::math::quadrature::trapezoidal(mapped, 0.0, umax, 1e-11, 14, &err, &l1);
  // Accept when the level-to-level change is below 1e-9 of the result and the L1 norm
  // shows no significant cancellation; otherwise retry with adaptive Gauss-Kronrod.
  auto acceptable = [](double i, double e, double l) {
    return std::isfinite(i) && e <= 1e-9 * std::abs(i) && l <= 1e3 * std::abs(i);
  };
  if (!acceptable(integral, err, l1)) {
    integral =
        boost::math::quadrature::gauss_kronrod<double, 31>::integrate(integrand, 0.0, smax, 20, 1e-13, &err, &l1);
    if (!acceptable(integral, err, l1)) {
      throw std::runtime_error("pkmsens::gchisq_cdf: contour quadrature did not converge (integral " +
                               std::to_string(integral) + ", error estimate " + std::to_string(err) + ", L1 norm " +
                               std::to_string(l1) + ")");
    }
  }
  const double sign = s.c > 0 ? 1.0 : -1.0;
  return sign * (w / kPi) * std::exp(s.phi) * integral;
}

}  // namespace

GchisqTails gchisq_tails(const Eigen::Ref<const VecX>& weights, double x) {
  if (weights.size() == 0) throw InvalidArgument("gchisq_cdf: weights must have at least one entry");
  for (Eigen::Index k = 0; k < weights.size(); ++k) {
    const double v = weights[k];
    if (!std::isfinite(v) || v < 0.0) {
      throw InvalidArgument("gchisq_cdf: weights[" + std::to_string(k) + "] = " + std::to_string(v) +
                            "; weights must be finite and >= 0");
    }
  }
  if (std::isnan(x)) throw InvalidArgument("gchisq_cdf: x is NaN; x must be a number");

  std::vector<double> w;
  for (Eigen::Index k = 0; k < weights.size(); ++k)
    if (weights[k] > 0.0) w.push_back(weights[k]);
  if (w.empty()) return x >= 0.0 ? GchisqTails{1.0, 0.0} : GchisqTails{0.0, 1.0};  // Q == 0
  if (x <= 0.0) return {0.0, 1.0};
  if (x == std::numeric_limits<double>::infinity()) return {1.0, 0.0};

  // Distinct values with multiplicities, normalised by the largest: Q / lambda_max has
  // weights in (0, 1], which removes the overall scale from every formula below.
  std::sort(w.begin(), w.end(), [](double u, double v) { return u > v; });
  const double wmax = w.front();
  std::vector<WeightGroup> g;
  for (double v : w) {
    if (!g.empty() && v == g.back().lambda) {
      g.back().m += 1.0;
    } else {
      g.push_back({v, 1.0});
    }
  }
  for (auto& gr : g) gr.lambda /= wmax;
  g.front().lambda = 1.0;
  while (g.back().lambda < kNegligibleWeight) g.pop_back();
  double r = 0;  // degrees of freedom
  for (const auto& gr : g) r += gr.m;
  const double xs = x / wmax;
  if (xs == std::numeric_limits<double>::infinity()) return {1.0, 0.0};
  if (xs == 0.0) return {0.0, 1.0};

  // A single distinct weight: Q / lambda ~ chi-square(m), F = P(m/2, x/(2 lambda)).
  if (g.size() == 1) {
    return {boost::math::gamma_p(0.5 * r, 0.5 * xs), boost::math::gamma_q(0.5 * r, 0.5 * xs)};
  }

  // Far tails. Q <= x requires lambda_j Z_j^2 <= x for every j, so
  // F(x) <= prod_j P(chi2_1 <= x/lambda_j)^m_j; and Q <= chi2_r (lambda_max = 1), so
  // S(x) <= P(chi2_r > x).
  double log_fbound = 0;
  for (const auto& gr : g) log_fbound += gr.m * std::log(boost::math::gamma_p(0.5, 0.5 * xs / gr.lambda));
  if (log_fbound < std::log(kNegligibleTail)) return {0.0, 1.0};
  if (boost::math::gamma_q(0.5 * r, 0.5 * xs) < kNegligibleTail) return {1.0, 0.0};

  const Saddle sp = saddle_positive(g, xs, r);
  const Saddle sn = saddle_negative(g, xs);
  if (log_saddle_estimate(sp) <= log_saddle_estimate(sn)) {
    const double lower = std::min(1.0, std::max(0.0, contour_probability(g, xs, sp)));
    return {lower, 1.0 - lower};
  }
  const double upper = std::min(1.0, std::max(0.0, contour_probability(g, xs, sn)));
  return {1.0 - upper, upper};
}

}  // namespace detail

double gchisq_cdf(const Eigen::Ref<const VecX>& weights, double x) { return detail::gchisq_tails(weights, x).cdf; }

namespace {

void check_radius(double t) {
  if (std::isnan(t) || t < 0.0) {
    throw InvalidArgument("gaussian_ball_probability: t = " + std::to_string(t) + "; the radius t must be >= 0");
  }
}

// The eigenvalues of cov / 4^e (clamped >= 0) and e, for P(|X| <= t) = gchisq_cdf(lam, (t / 2^e)^2);
// zero when cov == 0 (X == 0).
struct UnitEigen {
  VecX lam;
  int e = 0;
  bool zero = false;
};

void check_cov(const Eigen::Ref<const MatX>& cov) {
  if (cov.rows() != cov.cols() || cov.rows() < 1 || cov.rows() > 6) {
    throw InvalidArgument("gaussian_ball_probability: cov is " + std::to_string(cov.rows()) + "x" +
                          std::to_string(cov.cols()) + "; it must be square, 1x1 to 6x6");
  }
  if (!cov.allFinite()) throw InvalidArgument("gaussian_ball_probability: cov must be finite (no NaN/inf)");
}

// After check_cov and the radii's checks (the order of the messages).
UnitEigen unit_eigen(const Eigen::Ref<const MatX>& cov) {
  const Eigen::Index n = cov.rows();
  UnitEigen out;
  const double scale = cov.cwiseAbs().maxCoeff();
  if (scale == 0.0) {  // X == 0
    out.zero = true;
    return out;
  }
  const double asym = (cov - cov.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-8 * scale) {
    throw InvalidArgument(
        "gaussian_ball_probability: cov is not symmetric (max |cov - cov^T| = " + std::to_string(asym) + ")");
  }
  // P(|X| <= t) = P(|X / s| <= t / s): work on cov / s^2 (s a power of two near sqrt(scale))
  // so that neither the eigenvalues nor t^2 underflow or overflow.
  const int e = std::ilogb(scale) / 2;
  const MatX unit = std::ldexp(1.0, -2 * e) * cov;
  const MatX sym = 0.5 * (unit + unit.transpose());
  const Eigen::SelfAdjointEigenSolver<MatX> es(sym, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) {
    throw InvalidArgument("gaussian_ball_probability: the eigen-decomposition of cov failed");
  }
  VecX lam = es.eigenvalues();
  const double lmax = lam.cwiseAbs().maxCoeff();
  for (Eigen::Index k = 0; k < n; ++k) {
    // Round-off in forming cov = J S J^T and in the eigen-solver is ~1e-16 of lmax.
    if (lam[k] < -1e-10 * lmax) {
      throw InvalidArgument("gaussian_ball_probability: cov is not positive semi-definite (eigenvalue " +
                            std::to_string(std::ldexp(lam[k], 2 * e)) + ", largest magnitude " +
                            std::to_string(std::ldexp(lmax, 2 * e)) + ")");
    }
    lam[k] = std::max(lam[k], 0.0);
  }
  out.lam = std::move(lam);
  out.e = e;
  return out;
}

}  // namespace

double gaussian_ball_probability(const Eigen::Ref<const MatX>& cov, double t) {
  check_cov(cov);
  check_radius(t);
  const UnitEigen u = unit_eigen(cov);
  if (u.zero) return 1.0;
  const double tu = std::ldexp(t, -u.e);
  return gchisq_cdf(u.lam, tu * tu);
}

VecX gaussian_ball_probabilities(const Eigen::Ref<const MatX>& cov, const Eigen::Ref<const VecX>& t) {
  check_cov(cov);
  for (Eigen::Index j = 0; j < t.size(); ++j) check_radius(t[j]);
  const UnitEigen u = unit_eigen(cov);
  VecX out(t.size());
  for (Eigen::Index j = 0; j < t.size(); ++j) {
    if (u.zero) {
      out[j] = 1.0;
      continue;
    }
    const double tu = std::ldexp(t[j], -u.e);
    out[j] = gchisq_cdf(u.lam, tu * tu);
  }
  return out;
}

// ---- the quantile and the CDF's derivatives (the tolerance synthesis' primitives) ----------------
namespace {

void check_quantile_weights(const Eigen::Ref<const Eigen::VectorXd>& w) {
  if (w.size() == 0) throw InvalidArgument("weights must have at least one entry");
  for (Eigen::Index k = 0; k < w.size(); ++k)
    if (!std::isfinite(w[k]) || w[k] < 0)
      throw InvalidArgument("weights must be finite and >= 0, got " + std::to_string(w[k]));
  if (!(w.maxCoeff() > 0))
    throw InvalidArgument("at least one weight must be > 0 (the quadratic form is identically 0)");
}

}  // namespace

double gchisq_quantile(const Eigen::Ref<const Eigen::VectorXd>& weights, double q) {
  check_quantile_weights(weights);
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
  check_quantile_weights(weights);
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
