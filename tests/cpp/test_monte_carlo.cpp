// Tests of the generic Monte Carlo engine (include/pkmsens/monte_carlo.hpp).
#include "catch.hpp"

#include <algorithm>

#include "detail/linear_algebra.hpp"
#include "detail/random.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/monte_carlo.hpp>
#include <pkmsens/random.hpp>
#include <pkmsens/sample_models.hpp>
#include <pkmsens/tolerance.hpp>

#include <boost/math/special_functions/gamma.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <stdexcept>
#include <thread>

using namespace pkmsens;

namespace {

const double kPi = 3.14159265358979323846;

ErrorSpec make_spec(int m, Distribution d, double t = 0.01, double k_sigma = 3.0) {
  ErrorSpec s;
  s.tolerance = Eigen::VectorXd::Constant(m, t);
  s.distribution = d;
  s.k_sigma = k_sigma;
  return s;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> random_jacobian(int m, unsigned seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> nd;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, m);
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < m; ++k) J(i, k) = nd(g);
  return J;
}

// Bitwise equality of doubles (NaN == NaN of the same payload).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <class M>
bool same_bits(const M& a, const M& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  return a.size() == 0 || std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

void require_identical(const NormStats& a, const NormStats& b) {
  REQUIRE(same_bits(a.mean, b.mean));
  REQUIRE(same_bits(a.std, b.std));
  REQUIRE(same_bits(a.min, b.min));
  REQUIRE(same_bits(a.max, b.max));
  REQUIRE(a.count_le == b.count_le);
  REQUIRE(same_bits(a.p, b.p));
  REQUIRE(same_bits(a.se, b.se));
  REQUIRE(same_bits(a.hist_edges, b.hist_edges));
  REQUIRE(same_bits(a.hist_density, b.hist_density));
  REQUIRE(a.overflow == b.overflow);
  REQUIRE(a.n_ok == b.n_ok);
  REQUIRE(a.fine_bins == b.fine_bins);
  REQUIRE(a.fine_index == b.fine_index);
  REQUIRE(a.fine_count == b.fine_count);
  for (double q : {0.0, 0.01, 0.25, 0.5, 0.9, 0.999, 1.0}) REQUIRE(same_bits(a.quantile(q), b.quantile(q)));
}

void require_identical(const MonteCarloResult& a, const MonteCarloResult& b) {
  REQUIRE(a.n == b.n);
  REQUIRE(a.n_ok == b.n_ok);
  REQUIRE(a.n_failed == b.n_failed);
  REQUIRE(a.failed_indices == b.failed_indices);
  REQUIRE(a.cancelled == b.cancelled);
  require_identical(a.position, b.position);
  require_identical(a.orientation, b.orientation);
  REQUIRE(same_bits(a.samples, b.samples));
}

MonteCarloOptions base_options(std::uint64_t n, double range_p, double range_o) {
  MonteCarloOptions o;
  o.n = n;
  o.seed = 20240601;
  o.histogram_range[0] = range_p;
  o.histogram_range[1] = range_o;
  return o;
}

// Standard normal CDF.
double Phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }
double phi(double x) { return std::exp(-0.5 * x * x) / std::sqrt(2 * kPi); }

// Sample mean and variance of all entries of E.
void moments(const Eigen::MatrixXd& E, double& mean, double& var) {
  mean = E.mean();
  var = (E.array() - mean).square().sum() / static_cast<double>(E.size() - 1);
}

}  // namespace

TEST_CASE("mc: parse_distribution and ErrorSpec validation", "[monte_carlo]") {
  REQUIRE(parse_distribution("normal") == Distribution::normal);
  REQUIRE(parse_distribution("uniform") == Distribution::uniform);
  REQUIRE(parse_distribution("truncnormal") == Distribution::truncnormal);
  for (auto d : {Distribution::normal, Distribution::uniform, Distribution::truncnormal})
    REQUIRE(parse_distribution(to_string(d)) == d);
  REQUIRE_THROWS_AS(parse_distribution("gauss"), InvalidArgument);
  REQUIRE_THROWS_WITH(parse_distribution("Normal"), Catch::Contains("distribution"));

  ErrorSpec s = make_spec(4, Distribution::normal);
  REQUIRE_NOTHROW(s.validate());
  s.tolerance[2] = 0;  // zero tolerance is allowed
  REQUIRE_NOTHROW(s.validate());
  s.tolerance[2] = -1e-3;
  REQUIRE_THROWS_WITH(s.validate(), Catch::Contains("tolerance[2]"));
  s.tolerance[2] = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_THROWS_AS(s.validate(), InvalidArgument);
  s.tolerance[2] = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_AS(s.validate(), InvalidArgument);
  s.tolerance[2] = 1;
  s.k_sigma = 0;
  REQUIRE_THROWS_WITH(s.validate(), Catch::Contains("k_sigma"));
  s.k_sigma = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_AS(s.validate(), InvalidArgument);
  ErrorSpec empty;
  REQUIRE_THROWS_AS(empty.validate(), InvalidArgument);
  // draws validate too
  double out[4];
  REQUIRE_THROWS_AS(draw_errors(s, 0, 0, out), InvalidArgument);
  Eigen::MatrixXd E(3, 5);
  REQUIRE_THROWS_WITH(draw_errors_block(make_spec(4, Distribution::normal), 0, 0, E), Catch::Contains("rows"));
  REQUIRE_THROWS_AS(draw_normals_block(0, 0, 0, E), InvalidArgument);
  REQUIRE_THROWS_AS(draw_normals_block(4, 0, 0, E), InvalidArgument);
}

TEST_CASE("mc: log / sin / cos kernels are accurate to ~1 ulp", "[monte_carlo]") {
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> mant(0.5, 1.0), ang(-kPi / 4, kPi / 4);
  double worst_log = 0, worst_sin = 0, worst_cos = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = std::ldexp(mant(g), -static_cast<int>(g() % 70));
    const double ref = static_cast<double>(std::log(static_cast<long double>(x)));
    if (ref != 0) worst_log = std::max(worst_log, std::abs(detail::log_kernel(x) - ref) / std::abs(ref));
    const double y = ang(g);
    double s, c;
    detail::sincos_kernel(y, &s, &c);
    const double rs = static_cast<double>(std::sin(static_cast<long double>(y)));
    const double rc = static_cast<double>(std::cos(static_cast<long double>(y)));
    if (rs != 0) worst_sin = std::max(worst_sin, std::abs(s - rs) / std::abs(rs));
    worst_cos = std::max(worst_cos, std::abs(c - rc) / std::abs(rc));
  }
  REQUIRE(worst_log < 2.3e-16);
  REQUIRE(worst_sin < 2.3e-16);
  REQUIRE(worst_cos < 2.3e-16);
  REQUIRE(detail::log_kernel(1.0) == 0.0);
  REQUIRE(detail::log_kernel(std::ldexp(1.0, -65)) == Approx(-65 * std::log(2.0)).epsilon(1e-15));
  // uniforms: open, symmetric, exact
  REQUIRE(detail::u01(0) == 0x1p-53);
  REQUIRE(detail::u01(~0ULL) == 1 - 0x1p-53);
  REQUIRE(detail::uneg11(0) == -(1 - 0x1p-52));
  REQUIRE(detail::uneg11(~0ULL) == 1 - 0x1p-52);
}

TEST_CASE("mc: Box-Muller normals have the standard normal distribution", "[monte_carlo]") {
  const int k = 8, count = 100000;  // 800k normals
  Eigen::MatrixXd Z(k, count);
  draw_normals_block(k, 11, 0, Z);
  double mean, var;
  moments(Z, mean, var);
  const double N = static_cast<double>(Z.size());
  REQUIRE(std::abs(mean) < 4 / std::sqrt(N));
  REQUIRE(std::abs(var - 1) < 4 * std::sqrt(2 / N));
  const double m4 = Z.array().pow(4).mean();
  REQUIRE(std::abs(m4 - 3) < 4 * std::sqrt(96 / N));
  // CDF at a few points (binomial error) -- catches quadrant / sign mistakes in sin/cos
  for (double x : {-2.5, -1.0, -0.3, 0.0, 0.7, 1.5, 3.0}) {
    const double p = (Z.array() <= x).cast<double>().mean();
    const double pe = Phi(x);
    REQUIRE(std::abs(p - pe) < 4 * std::sqrt(pe * (1 - pe) / N) + 1e-6);
  }
  // each row (normal index) separately, and the (cos, sin) pair is uncorrelated
  for (int r = 0; r < k; ++r) {
    REQUIRE(std::abs(Z.row(r).mean()) < 4 / std::sqrt(static_cast<double>(count)));
  }
  const double corr = (Z.row(0).array() * Z.row(1).array()).mean();
  REQUIRE(std::abs(corr) < 4 / std::sqrt(static_cast<double>(count)));
  // sign symmetry of the angle quadrants: P(z0 > 0, z1 > 0) = 1/4
  const double q1 = ((Z.row(0).array() > 0) && (Z.row(1).array() > 0)).cast<double>().mean();
  REQUIRE(std::abs(q1 - 0.25) < 4 * std::sqrt(0.1875 / count));
}

TEST_CASE("mc: raw error draws have the right moments", "[monte_carlo]") {
  const int m = 6, count = 60000;
  const double t = 0.02;
  Eigen::MatrixXd E(m, count);
  const double N = static_cast<double>(m) * count;
  double mean, var;

  SECTION("normal: mean 0, variance (t/k)^2") {
    ErrorSpec s = make_spec(m, Distribution::normal, t, 3.0);
    s.tolerance[1] = 0.06;
    draw_errors_block(s, 5, 0, E);
    for (int r = 0; r < m; ++r) {
      const double sig = s.tolerance[r] / 3.0;
      const Eigen::MatrixXd row = E.row(r);
      moments(row, mean, var);
      REQUIRE(std::abs(mean) < 4 * sig / std::sqrt(static_cast<double>(count)));
      REQUIRE(std::abs(var / (sig * sig) - 1) < 4 * std::sqrt(2.0 / count));
    }
  }
  SECTION("uniform: on [-t, t], variance t^2/3") {
    draw_errors_block(make_spec(m, Distribution::uniform, t), 5, 0, E);
    REQUIRE(E.cwiseAbs().maxCoeff() < t);
    REQUIRE(E.cwiseAbs().maxCoeff() > 0.999 * t);
    moments(E, mean, var);
    REQUIRE(std::abs(mean) < 4 * t / std::sqrt(3 * N));
    // var of the sample variance of U(-t,t): (m4 - s^4)/N = (t^4/5 - t^4/9)/N
    REQUIRE(std::abs(var - t * t / 3) < 4 * t * t * std::sqrt((1.0 / 5 - 1.0 / 9) / N));
  }
  SECTION("truncnormal: within [-t, t], known variance, both proposal schemes") {
    for (double a : {3.0, 2.0, 1.3, 1.0, 0.5, 0.1}) {  // k_sigma = truncation point in sigmas
      CAPTURE(a);
      draw_errors_block(make_spec(m, Distribution::truncnormal, t, a), 9, 0, E);
      REQUIRE(E.cwiseAbs().maxCoeff() <= t);
      const double sig = t / a;
      const double Z = 2 * Phi(a) - 1;
      const double v = sig * sig * (1 - 2 * a * phi(a) / Z);                            // variance
      const double m4 = std::pow(sig, 4) * (3 - (2 * a * a * a + 6 * a) * phi(a) / Z);  // 4th moment
      moments(E, mean, var);
      REQUIRE(std::abs(mean) < 4 * std::sqrt(v / N));
      REQUIRE(std::abs(var - v) < 4 * std::sqrt((m4 - v * v) / N));
      // tail mass near the truncation point matches the truncated density
      const double b = 0.8 * a;
      const double frac = (E.array().abs() > b * sig).cast<double>().mean();
      const double pe = (2 * (Phi(a) - Phi(b))) / Z;
      REQUIRE(std::abs(frac - pe) < 4 * std::sqrt(pe * (1 - pe) / N) + 1e-9);
    }
  }
}

TEST_CASE("mc: sample i does not depend on its block position, seed and index change it", "[monte_carlo]") {
  const int m = 13;  // odd: exercises the pair/word padding
  for (auto d : {Distribution::normal, Distribution::uniform, Distribution::truncnormal}) {
    for (double ks : {3.0, 0.7}) {
      CAPTURE(to_string(d), ks);
      const ErrorSpec s = make_spec(m, d, 0.05, ks);
      const std::uint64_t first = 1000003;
      Eigen::MatrixXd E(m, 301), E2(m, 50);
      draw_errors_block(s, 77, first, E);
      draw_errors_block(s, 77, first + 123, E2);  // overlapping block at another offset
      std::vector<double> e(m);
      for (int j : {0, 1, 2, 57, 122, 123, 124, 172, 300}) {
        draw_errors(s, 77, first + j, e.data());
        REQUIRE(std::memcmp(e.data(), E.col(j).data(), sizeof(double) * m) == 0);
      }
      REQUIRE(same_bits(Eigen::MatrixXd(E2), Eigen::MatrixXd(E.middleCols(123, 50))));
      // a different seed or sample gives different numbers
      draw_errors(s, 78, first, e.data());
      REQUIRE(std::memcmp(e.data(), E.col(0).data(), sizeof(double) * m) != 0);
      REQUIRE(std::memcmp(E.col(1).data(), E.col(0).data(), sizeof(double) * m) != 0);
    }
  }
  // more than one tile of pairs per sample (m > 1024), and a strided target (block of a bigger matrix)
  {
    const ErrorSpec big = make_spec(2101, Distribution::normal, 0.05);
    Eigen::MatrixXd host = Eigen::MatrixXd::Zero(2105, 3);
    draw_errors_block(big, 3, 40, host.middleRows(2, 2101));
    std::vector<double> e(2101);
    draw_errors(big, 3, 42, e.data());
    REQUIRE(std::memcmp(e.data(), host.col(2).data() + 2, sizeof(double) * 2101) == 0);
    REQUIRE(host.row(0).isZero());
    REQUIRE(host.row(2104).isZero());
  }
  // draw_normals_block rows = normal spec draws with sigma = 1, any block split
  Eigen::MatrixXd Z(m, 40), Z1(m, 1), En(m, 40);
  draw_normals_block(m, 5, 999, Z);
  draw_normals_block(m, 5, 999 + 17, Z1);
  REQUIRE(same_bits(Eigen::MatrixXd(Z1), Eigen::MatrixXd(Z.col(17))));
  draw_errors_block(make_spec(m, Distribution::normal, 3.0, 3.0), 5, 999, En);
  REQUIRE(same_bits(Z, En));
  // ... and with other sigmas, row r of the normal draws is sigma_r times row r of the standard
  // normals, bit for bit (the scaling is the one product sigma_r z).
  ErrorSpec scaled = make_spec(m, Distribution::normal, 3.0, 3.0);
  for (int r = 0; r < m; ++r) scaled.tolerance[r] = 0.3 * (r + 1) + 1e-3 * r * r;
  Eigen::MatrixXd Es(m, 40), expect(m, 40);
  draw_errors_block(scaled, 5, 999, Es);
  const Eigen::VectorXd sig = scaled.sigma();
  for (int r = 0; r < m; ++r)
    for (Eigen::Index j = 0; j < 40; ++j) expect(r, j) = sig[r] * Z(r, j);
  REQUIRE(same_bits(Es, expect));
  // k = 6 (the Gaussian shortcut) is a prefix-consistent stream: first 6 of k = 13
  Eigen::MatrixXd Z6(6, 40);
  draw_normals_block(6, 5, 999, Z6);
  REQUIRE(same_bits(Z6, Eigen::MatrixXd(Z.topRows(6))));
}

TEST_CASE("mc: GaussianModel factor reproduces the covariance, also when singular", "[monte_carlo]") {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = random_jacobian(2, 4);  // rank 2
  ErrorSpec s = make_spec(2, Distribution::normal, 0.03);
  const GaussianModel g(J, s);
  const Eigen::Matrix<double, 6, 6> C = J * (s.sigma().array().square().matrix().asDiagonal()) * J.transpose();
  REQUIRE((g.covariance() - C).cwiseAbs().maxCoeff() <= 1e-15 * C.cwiseAbs().maxCoeff());
  REQUIRE((g.factor() * g.factor().transpose() - C).cwiseAbs().maxCoeff() <= 1e-13 * C.cwiseAbs().maxCoeff());
  const GaussianModel g2 = GaussianModel::from_covariance(C);
  REQUIRE((g2.factor() * g2.factor().transpose() - C).cwiseAbs().maxCoeff() <= 1e-13 * C.cwiseAbs().maxCoeff());
  Eigen::Matrix<double, 6, 6> bad = C;
  bad(0, 0) = -1;
  REQUIRE_THROWS_WITH(GaussianModel::from_covariance(bad), Catch::Contains("semi-definite"));
  bad = C;
  bad(0, 1) += 1;
  REQUIRE_THROWS_WITH(GaussianModel::from_covariance(bad), Catch::Contains("symmetric"));
  REQUIRE_THROWS_WITH(GaussianModel(J, make_spec(2, Distribution::uniform)), Catch::Contains("normal"));
  REQUIRE_THROWS_WITH(GaussianModel(J, make_spec(3, Distribution::normal)), Catch::Contains("columns"));
  REQUIRE_THROWS_WITH(LinearModel(J, make_spec(3, Distribution::normal)), Catch::Contains("columns"));
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jn = J;
  Jn(0, 0) = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_THROWS_AS(LinearModel(Jn, s), InvalidArgument);
  REQUIRE_THROWS_AS(FunctionModel(s, FunctionModel::Function()), InvalidArgument);
  // a run with a singular covariance works (rank 2: orientation may be anything)
  MonteCarloOptions o = base_options(20000, 1.0, 1.0);
  o.threads = 1;
  const MonteCarloResult r = run_monte_carlo(g, o);
  REQUIRE(r.n_ok == 20000);
  REQUIRE(std::isfinite(r.position.mean));
}

TEST_CASE("mc: bit-identical results for 1, 2, 4, 8 threads (all three models)", "[monte_carlo]") {
  const int m = 60;
  const auto J = random_jacobian(m, 1);
  const ErrorSpec s = make_spec(m, Distribution::normal, 0.01);
  const LinearModel lin(J, s);
  const GaussianModel gau(J, s);
  const ErrorSpec su = make_spec(m, Distribution::truncnormal, 0.01, 2.0);
  // FunctionModel: a nonlinear map that fails for some samples
  const FunctionModel fun(su, [&](const double* e, double* out6) {
    Eigen::Map<const Eigen::VectorXd> ev(e, m);
    Eigen::Map<Eigen::Matrix<double, 6, 1>> o(out6);
    o = J * ev;
    o.head<3>() += 0.5 * o.tail<3>().cwiseAbs2();
    return e[0] < 0.8 * 0.01 / 2.0;  // fails when e_0 > 0.8 sigma (~ 21 %)
  });
  const double sd = std::sqrt(gau.covariance().topLeftCorner<3, 3>().trace());
  const double sdo = std::sqrt(gau.covariance().bottomRightCorner<3, 3>().trace());
  MonteCarloOptions o = base_options(8 * kChunkSize + 1234, 3 * sd, 3 * sdo);  // 9 chunks, last one partial
  o.position = sd;
  o.orientation = sdo;
  o.bins = 37;
  o.keep_samples = true;
  const SampleModel* models[3] = {&lin, &gau, &fun};
  for (int mi = 0; mi < 3; ++mi) {
    CAPTURE(mi);
    o.threads = 1;
    const MonteCarloResult r1 = run_monte_carlo(*models[mi], o);
    REQUIRE(r1.n == o.n);
    REQUIRE(r1.n_ok + r1.n_failed == o.n);
    REQUIRE(r1.samples.cols() == static_cast<Eigen::Index>(o.n));
    if (mi == 2) {
      REQUIRE(r1.n_failed > o.n / 10);
      REQUIRE(r1.failed_indices.size() == kMaxFailedIndices);
    } else {
      REQUIRE(r1.n_failed == 0);
    }
    for (int threads : {2, 4, 8}) {
      CAPTURE(threads);
      o.threads = threads;
      const MonteCarloResult rt = run_monte_carlo(*models[mi], o);
      REQUIRE(rt.threads == threads);
      require_identical(r1, rt);
    }
    // and without keeping samples, the statistics are the same bits again
    MonteCarloOptions o2 = o;
    o2.keep_samples = false;
    o2.threads = 2;
    const MonteCarloResult r2 = run_monte_carlo(*models[mi], o2);
    REQUIRE(r2.samples.size() == 0);
    require_identical(r1.position, r2.position);
    require_identical(r1.orientation, r2.orientation);
    REQUIRE(r1.failed_indices == r2.failed_indices);
  }
}

TEST_CASE("mc: LinearModel and GaussianModel agree in distribution", "[monte_carlo]") {
  const int m = 60;
  const auto J = random_jacobian(m, 99);
  ErrorSpec s = make_spec(m, Distribution::normal, 0.01);
  for (int k = 0; k < m; k += 3) s.tolerance[k] = 0.03;  // unequal tolerances
  const LinearModel lin(J, s);
  const GaussianModel gau(J, s);
  const double sd = std::sqrt(gau.covariance().topLeftCorner<3, 3>().trace());
  const double sdo = std::sqrt(gau.covariance().bottomRightCorner<3, 3>().trace());
  MonteCarloOptions o = base_options(200000, 4 * sd, 4 * sdo);
  o.threads = 2;
  o.position = 0.8 * sd;
  o.orientation = 1.1 * sdo;
  const MonteCarloResult a = run_monte_carlo(lin, o);
  o.seed += 1;
  o.n = 400000;
  const MonteCarloResult b = run_monte_carlo(gau, o);
  for (auto pr : {std::make_pair(&a.position, &b.position), std::make_pair(&a.orientation, &b.orientation)}) {
    const NormStats& x = *pr.first;
    const NormStats& y = *pr.second;
    REQUIRE(x.p > 0.1);
    REQUIRE(x.p < 0.9);
    REQUIRE(std::abs(x.p - y.p) < 4 * std::hypot(x.se, y.se));
    REQUIRE(std::abs(x.mean - y.mean) < 4 * std::hypot(x.std / std::sqrt(200000.0), y.std / std::sqrt(400000.0)));
    REQUIRE(x.std == Approx(y.std).epsilon(0.01));
  }
  // E|dp|^2 = trace of the position covariance
  REQUIRE(a.position.mean * a.position.mean + a.position.std * a.position.std == Approx(sd * sd).epsilon(0.01));
}

TEST_CASE("mc: p, se, quantiles and histogram against the chi(3) distribution", "[monte_carlo]") {
  // |dp| = |z| with z ~ N(0, I_3): |dp|^2 ~ chi-square(3). Orientation: sigma 0.01 rad.
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Zero();
  C.diagonal() << 1, 1, 1, 1e-4, 1e-4, 1e-4;
  const GaussianModel g = GaussianModel::from_covariance(C);
  const std::uint64_t n = 1000000;
  MonteCarloOptions o = base_options(n, 3.0, 0.05);  // P(|z| > 3) ~ 2.9 %: overflow exists
  o.position = 1.5;
  o.orientation = 0.02;
  const MonteCarloResult r = run_monte_carlo(g, o);
  REQUIRE(r.n_ok == n);
  const double N = static_cast<double>(n);

  const double pe = boost::math::gamma_p(1.5, 1.5 * 1.5 / 2);
  REQUIRE(r.position.count_le == static_cast<std::uint64_t>(std::llround(r.position.p * N)));
  REQUIRE(r.position.se == Approx(std::sqrt(r.position.p * (1 - r.position.p) / N)).epsilon(1e-12));
  REQUIRE(std::abs(r.position.p - pe) < 4 * r.position.se);
  const double peo = boost::math::gamma_p(1.5, 2.0 * 2.0 / 2);  // 0.02 / 0.01 = 2 sigma
  REQUIRE(std::abs(r.orientation.p - peo) < 4 * r.orientation.se);

  // mean and std of chi(3)
  const double mu = 2 * std::sqrt(2 / kPi), sd = std::sqrt(3 - mu * mu);
  REQUIRE(std::abs(r.position.mean - mu) < 4 * sd / std::sqrt(N));
  REQUIRE(r.position.std == Approx(sd).epsilon(4 * std::sqrt(2.0 / N) * 2));
  REQUIRE(std::abs(r.orientation.mean - 0.01 * mu) < 4 * 0.01 * sd / std::sqrt(N));

  // quantiles: median and 90 %; error = sampling (sqrt(q(1-q)/N) / pdf) + histogram resolution
  auto chi3_pdf = [](double x) { return std::sqrt(2 / kPi) * x * x * std::exp(-x * x / 2); };
  for (double q : {0.5, 0.9}) {
    const double xq = std::sqrt(2 * boost::math::gamma_p_inv(1.5, q));
    const double tol = 4 * std::sqrt(q * (1 - q) / N) / chi3_pdf(xq) + 3.0 / 16384;
    REQUIRE(std::abs(r.position.quantile(q) - xq) < tol);
  }
  REQUIRE(r.position.quantile(0) == r.position.min);
  REQUIRE(r.position.quantile(1) == r.position.max);
  REQUIRE(r.position.min >= 0);
  REQUIRE(r.position.max > 3.0);
  // a quantile in the overflow region lies in (range, max]
  const double q999 = r.position.quantile(0.9999);
  REQUIRE(q999 > 3.0);
  REQUIRE(q999 <= r.position.max);
  REQUIRE_THROWS_AS(r.position.quantile(1.5), InvalidArgument);
  REQUIRE_THROWS_AS(r.position.quantile(std::numeric_limits<double>::quiet_NaN()), InvalidArgument);
  REQUIRE(r.position.fine_bins >= 16384);

  // histogram: integrates to the in-range fraction; density ~ chi(3) pdf
  const NormStats& h = r.position;
  REQUIRE(h.hist_edges.size() == o.bins + 1);
  REQUIRE(h.hist_density.size() == o.bins);
  REQUIRE(h.hist_edges[0] == 0);
  REQUIRE(h.hist_edges[o.bins] == 3.0);
  double integral = 0;
  for (int b = 0; b < o.bins; ++b) integral += h.hist_density[b] * (h.hist_edges[b + 1] - h.hist_edges[b]);
  const double inrange = static_cast<double>(n - h.overflow) / N;
  REQUIRE(integral == Approx(inrange).epsilon(1e-12));
  REQUIRE(static_cast<double>(h.overflow) / N == Approx(1 - boost::math::gamma_p(1.5, 4.5)).margin(4e-4));
  const double w = 3.0 / o.bins;
  for (int b : {10, 50, 100, 150}) {
    const double lo = h.hist_edges[b], hi = h.hist_edges[b + 1];
    const double pb = boost::math::gamma_p(1.5, hi * hi / 2) - boost::math::gamma_p(1.5, lo * lo / 2);
    REQUIRE(std::abs(h.hist_density[b] * w - pb) < 4 * std::sqrt(pb / N));
  }
}

TEST_CASE("mc: memory does not depend on n", "[monte_carlo]") {
  const GaussianModel g = GaussianModel::from_covariance(Eigen::Matrix<double, 6, 6>::Identity());
  MonteCarloOptions o = base_options(10000, 4.0, 4.0);
  o.threads = 2;
  o.position = 1.0;
  const MonteCarloResult small = run_monte_carlo(g, o);
  o.n = 1500000;  // 150x more samples, 184 chunks for 2 threads and a 12-slot ring
  const MonteCarloResult big = run_monte_carlo(g, o);
  REQUIRE(big.n == o.n);
  REQUIRE(small.samples.size() == 0);
  REQUIRE(big.samples.size() == 0);
  REQUIRE(big.working_bytes == small.working_bytes);
  REQUIRE(big.working_bytes < 2u << 20);
  REQUIRE(big.failed_indices.capacity() <= kMaxFailedIndices);
  REQUIRE(big.position.fine_bins == small.position.fine_bins);
  REQUIRE(big.position.fine_index.size() <= big.position.fine_bins);  // sparse, bounded by the bins
  REQUIRE(big.position.hist_density.size() == small.position.hist_density.size());
}

TEST_CASE("mc: failures are counted, reported and excluded", "[monte_carlo]") {
  const int m = 5;
  const ErrorSpec s = make_spec(m, Distribution::uniform, 1.0);
  // fail when e_0 > 0.9 (5 %), NaN output when e_1 > 0.95 (2.5 %); else out = (e_0..e_2, e_3, e_4, 0)
  const FunctionModel f(s, [](const double* e, double* out6) {
    for (int r = 0; r < 5; ++r) out6[r] = e[r];
    out6[5] = 0;
    if (e[1] > 0.95) out6[2] = std::numeric_limits<double>::quiet_NaN();
    return !(e[0] > 0.9);
  });
  const std::uint64_t n = 30000;
  MonteCarloOptions o = base_options(n, 2.0, 2.0);
  o.threads = 2;
  o.keep_samples = true;
  const MonteCarloResult r = run_monte_carlo(f, o);
  // reference by direct draws
  std::vector<std::uint64_t> expected;
  double e[m];
  double sum = 0, mx = 0;
  for (std::uint64_t i = 0; i < n; ++i) {
    draw_errors(s, o.seed, i, e);
    if (e[0] > 0.9 || e[1] > 0.95) {
      expected.push_back(i);
    } else {
      const double a = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
      sum += a;
      mx = std::max(mx, a);
    }
  }
  REQUIRE(r.n_failed == expected.size());
  REQUIRE(r.n_ok == n - expected.size());
  REQUIRE(r.position.n_ok == r.n_ok);
  REQUIRE(r.failed_indices.size() == std::min<std::size_t>(kMaxFailedIndices, expected.size()));
  REQUIRE(std::equal(r.failed_indices.begin(), r.failed_indices.end(), expected.begin()));
  for (std::uint64_t i : r.failed_indices) REQUIRE(std::isnan(r.samples(0, static_cast<Eigen::Index>(i))));
  REQUIRE(r.samples.col(1).allFinite() == (expected[0] != 1 && expected[1] != 1));
  REQUIRE(std::isfinite(r.position.mean));
  REQUIRE(r.position.max == mx);
  REQUIRE(r.position.mean == Approx(sum / static_cast<double>(r.n_ok)).epsilon(1e-12));

  // every sample failing: statistics NaN, counts right
  const FunctionModel all_fail(s, [](const double*, double*) { return false; });
  o.keep_samples = false;
  o.n = 5000;
  o.position = 0.1;
  const MonteCarloResult z = run_monte_carlo(all_fail, o);
  REQUIRE(z.n_ok == 0);
  REQUIRE(z.n_failed == 5000);
  REQUIRE(z.failed_indices.size() == 1000);
  REQUIRE(z.failed_indices.back() == 999);
  REQUIRE(std::isnan(z.position.mean));
  REQUIRE(std::isnan(z.position.p));
  REQUIRE(std::isnan(z.position.quantile(0.5)));
  REQUIRE(z.position.hist_density.isZero());
}

TEST_CASE("mc: progress, cancellation and exceptions from workers", "[monte_carlo]") {
  const ErrorSpec s = make_spec(3, Distribution::normal, 1.0);
  // a slow model: ~20 us per sample -> a full run would take ~10 s on 2 threads
  const FunctionModel slow(s, [](const double* e, double* out6) {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::microseconds(20)) {
    }
    for (int r = 0; r < 6; ++r) out6[r] = e[r % 3];
    return true;
  });
  MonteCarloOptions o = base_options(1000000, 5.0, 5.0);
  o.threads = 2;

  SECTION("cancel") {
    int calls = 0;
    o.progress = [&](std::uint64_t done, std::uint64_t total) {
      REQUIRE(total == 1000000);
      REQUIRE(done <= total);
      return ++calls < 2;  // cancel at the second call (~200 ms)
    };
    const auto t0 = std::chrono::steady_clock::now();
    const MonteCarloResult r = run_monte_carlo(slow, o);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE(r.cancelled);
    REQUIRE(calls == 2);
    REQUIRE(r.n > 0);
    REQUIRE(r.n < o.n);
    REQUIRE(r.n == r.n_ok + r.n_failed);
    REQUIRE(r.position.n_ok == r.n_ok);
    REQUIRE(elapsed < 1.5);  // 2 calls at ~100 ms + at most one 256-sample block (~5 ms) per thread
  }
  SECTION("progress is monotone and ends with done == total") {
    const FunctionModel fast(s, [](const double* e, double* out6) {
      for (int r = 0; r < 6; ++r) out6[r] = e[r % 3];
      return true;
    });
    std::vector<std::uint64_t> seen;
    o.n = 300000;
    o.progress = [&](std::uint64_t done, std::uint64_t) {
      seen.push_back(done);
      return true;
    };
    const MonteCarloResult r = run_monte_carlo(fast, o);
    REQUIRE_FALSE(r.cancelled);
    REQUIRE(!seen.empty());
    REQUIRE(seen.back() == o.n);
    REQUIRE(std::is_sorted(seen.begin(), seen.end()));
  }
  SECTION("an exception in a worker reaches the caller") {
    const FunctionModel thrower(s, [](const double* e, double* out6) {
      if (e[0] > 3.5 / 3) throw std::runtime_error("model blew up");  // z > 3.5: p ~ 2.3e-4 per sample
      for (int r = 0; r < 6; ++r) out6[r] = e[r % 3];
      return true;
    });
    o.n = 200000;
    for (int threads : {1, 2, 3}) {
      o.threads = threads;
      REQUIRE_THROWS_WITH(run_monte_carlo(thrower, o), "model blew up");
    }
  }
  SECTION("an exception in the progress callback reaches the caller") {
    o.progress = [](std::uint64_t, std::uint64_t) -> bool { throw std::logic_error("progress failed"); };
    const auto t0 = std::chrono::steady_clock::now();
    REQUIRE_THROWS_AS(run_monte_carlo(slow, o), std::logic_error);
    REQUIRE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 1.5);
  }
}

TEST_CASE("mc: bad options throw InvalidArgument naming the option", "[monte_carlo]") {
  const GaussianModel g = GaussianModel::from_covariance(Eigen::Matrix<double, 6, 6>::Identity());
  const MonteCarloOptions good = base_options(100, 1.0, 1.0);
  REQUIRE_NOTHROW(run_monte_carlo(g, good));
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  auto bad = [&](auto&& edit, const char* word) {
    MonteCarloOptions o = good;
    edit(o);
    REQUIRE_THROWS_AS(run_monte_carlo(g, o), InvalidArgument);
    REQUIRE_THROWS_WITH(run_monte_carlo(g, o), Catch::Contains(word));
  };
  bad([](MonteCarloOptions& o) { o.n = 0; }, "n");
  bad([](MonteCarloOptions& o) { o.threads = -1; }, "threads");
  bad([](MonteCarloOptions& o) { o.bins = 0; }, "bins");
  bad([](MonteCarloOptions& o) { o.position = -0.1; }, "position");
  bad([&](MonteCarloOptions& o) { o.orientation = inf; }, "orientation");
  bad([](MonteCarloOptions& o) { o.histogram_range[0] = 0; }, "histogram_range[0]");
  bad([&](MonteCarloOptions& o) { o.histogram_range[0] = nan; }, "histogram_range[0]");
  bad([&](MonteCarloOptions& o) { o.histogram_range[1] = inf; }, "histogram_range[1]");
  bad([](MonteCarloOptions& o) { o.histogram_range[1] = -1; }, "histogram_range[1]");
  MonteCarloOptions o = good;
  o.threads = 0;   // all hardware threads
  o.position = 0;  // threshold 0 is allowed
  const MonteCarloResult r = run_monte_carlo(g, o);
  REQUIRE(r.threads >= 1);
  REQUIRE(r.position.count_le == 0);
  REQUIRE(r.position.p == 0);
  REQUIRE(std::isnan(r.orientation.p));  // no orientation threshold asked
}

namespace {

// A 6-D Gaussian model with a different scale per axis, for the histogram tests.
GaussianModel histogram_model() {
  Mat6X J = Mat6X::Zero(6, 6);
  J.diagonal() << 1.0, 0.5, 0.25, 2.0, 1.0, 0.5;
  ErrorSpec spec;
  spec.tolerance = Eigen::VectorXd::Constant(6, 0.3);
  return GaussianModel(J, spec);
}

// The fine histogram of norm `which` (0: position, 1: orientation) recounted from the kept
// samples into s.fine_bins bins on [0, s.range]; *over counts the norms beyond the range.
std::vector<std::uint64_t> recount_fine(const MonteCarloResult& r, int which, const NormStats& s, std::uint64_t* over) {
  std::vector<std::uint64_t> counts(s.fine_bins, 0);
  for (Eigen::Index j = 0; j < r.samples.cols(); ++j) {
    const double x = r.samples.col(j).segment<3>(3 * which).norm();
    if (x > s.range) {
      ++*over;
      continue;
    }
    const double f = x * (static_cast<double>(s.fine_bins) / s.range);
    ++counts[std::min(static_cast<std::size_t>(f), s.fine_bins - 1)];
  }
  return counts;
}

}  // namespace

TEST_CASE("Monte Carlo: the sparse fine histogram is the histogram of the kept samples' norms", "[mc]") {
  // Recount the kept samples' norms into fine_bins bins on [0, range] and compare bin by bin.
  const GaussianModel g = histogram_model();
  for (std::uint64_t n : {1ull, 7ull, 1000ull, 20000ull}) {
    MonteCarloOptions o;
    o.n = n;
    o.seed = 9;
    o.threads = 2;
    o.keep_samples = true;
    o.histogram_range[0] = 0.35;  // some samples overflow
    o.histogram_range[1] = 0.8;
    const MonteCarloResult r = run_monte_carlo(g, o);
    for (int which = 0; which < 2; ++which) {
      const NormStats& s = which == 0 ? r.position : r.orientation;
      std::uint64_t over = 0;
      const std::vector<std::uint64_t> expect = recount_fine(r, which, s, &over);
      INFO("n = " << n << ", norm " << which);
      REQUIRE(s.fine_counts() == expect);
      REQUIRE(s.overflow == over);
      REQUIRE(std::is_sorted(s.fine_index.begin(), s.fine_index.end()));
      REQUIRE(s.fine_index.size() == s.fine_count.size());
      REQUIRE(s.fine_index.size() <= n);
      for (std::uint64_t c : s.fine_count) REQUIRE(c > 0);
    }
  }
}

TEST_CASE("mc: a batch of poses gives each pose's own run, bit for bit", "[monte_carlo]") {
  const Machine m = Machine::create("orthoglide");
  const Tolerances tol = Tolerances::by_kind(0.05, 0.0005);
  const std::vector<Vec3> poses = {Vec3(0, 0, 0), Vec3(20, -10, 5), Vec3(-30, 15, 40), Vec3(5, 5, -25)};
  for (std::uint64_t n : {700ull, 9000ull}) {  // one work unit per pose (poses spread), and two
    for (ErrorModel model : {ErrorModel::linear, ErrorModel::exact}) {
      for (int threads : {1, 2}) {
        MonteCarloOptions o;
        o.n = n;
        o.seed = 12;
        o.threads = threads;
        o.model = model;
        o.position = 0.05;
        o.orientation = 5e-4;
        std::uint64_t last_done = 0;
        int calls = 0;
        o.progress = [&](std::uint64_t done, std::uint64_t total) {
          REQUIRE(total == n * poses.size());
          REQUIRE(done >= last_done);
          last_done = done;
          ++calls;
          return true;
        };
        const std::vector<MonteCarloResult> batch = monte_carlo(m, poses, tol, o);
        REQUIRE(batch.size() == poses.size());
        CHECK(calls >= 1);
        CHECK(last_done == n * poses.size());
        MonteCarloOptions single = o;
        single.progress = nullptr;
        for (std::size_t k = 0; k < poses.size(); ++k) {
          INFO("n " << n << ", pose " << k << ", threads " << threads);
          require_identical(batch[k], monte_carlo(m, poses[k], tol, single));
        }
      }
    }
  }
}

TEST_CASE("mc: a batch reports the pose of an error, and stops on cancel", "[monte_carlo]") {
  const Machine m = Machine::create("orthoglide");
  const Tolerances tol = Tolerances::by_kind(0.05, 0.0005);
  MonteCarloOptions o;
  o.n = 100;
  o.threads = 2;
  const std::vector<Vec3> bad = {Vec3(0, 0, 0), Vec3(1e4, 0, 0), Vec3(1, 1, 1)};
  try {
    monte_carlo(m, bad, tol, o);
    FAIL("an unreachable pose must throw");
  } catch (const UnreachablePose& e) {
    CHECK(std::string(e.what()).rfind("p[1]: ", 0) == 0);
  }
  o.n = 0;
  CHECK_THROWS_WITH(monte_carlo(m, bad, tol, o), Catch::Contains("MonteCarloOptions.n must be >= 1"));
  // Cancel from the progress callback (called after the first poses): the rest is not run.
  o.n = 4000;
  o.threads = 1;
  o.progress = [](std::uint64_t done, std::uint64_t) { return done == 0; };
  const std::vector<Vec3> many(50, Vec3(3, 4, 5));
  const std::vector<MonteCarloResult> r = monte_carlo(m, many, tol, o);
  std::size_t not_run = 0;
  for (const auto& x : r) not_run += (x.cancelled && x.n == 0) ? 1 : 0;
  CHECK(not_run >= 40);
}

TEST_CASE("Monte Carlo: the coarse histogram is the recount of the kept samples' norms", "[mc]") {
  // For bin counts whose fine bins per coarse bin differ (16384 / bins rounded up, down to 1),
  // on one thread (the sparse histogram from the bit set) and two (from the merged counts).
  const GaussianModel g = histogram_model();
  // A long run (more samples than fine bins: the bins scanned between min and max) then a short
  // one (the bit set) on the same cached worker states: a count left over would show.
  for (int bins : {1, 7, 200, 999, 16384, 16385, 1000000})
    for (int threads : {1, 2})
      for (std::uint64_t n : {30000ull, 700ull}) {
        MonteCarloOptions o;
        o.n = n;
        o.seed = 4;
        o.threads = threads;
        o.bins = bins;
        o.keep_samples = true;
        o.histogram_range[0] = 0.35;  // some samples overflow
        o.histogram_range[1] = 0.8;
        const MonteCarloResult r = run_monte_carlo(g, o);
        for (int which = 0; which < 2; ++which) {
          const NormStats& s = which == 0 ? r.position : r.orientation;
          // The coarse bin of a norm: its fine bin (as the engine bins it) divided by the fine
          // bins per coarse bin, by integer division.
          const std::size_t per = s.fine_bins / static_cast<std::size_t>(bins);
          REQUIRE(per * static_cast<std::size_t>(bins) == s.fine_bins);
          std::vector<std::uint64_t> expect(static_cast<std::size_t>(bins), 0);
          for (Eigen::Index j = 0; j < r.samples.cols(); ++j) {
            const double x = r.samples.col(j).segment<3>(3 * which).norm();
            if (x > s.range) continue;
            const double f = x * (static_cast<double>(s.fine_bins) / s.range);
            ++expect[std::min(static_cast<std::size_t>(f), s.fine_bins - 1) / per];
          }
          INFO("bins = " << bins << ", threads = " << threads << ", norm " << which);
          REQUIRE(s.hist_density.size() == bins);
          const double width = s.range / bins;
          Eigen::VectorXd density(bins);
          for (int b = 0; b < bins; ++b)
            density[b] =
                static_cast<double>(expect[static_cast<std::size_t>(b)]) / (static_cast<double>(s.n_ok) * width);
          REQUIRE((s.hist_density.array() == density.array()).all());
          // and the fine counts themselves
          std::uint64_t over = 0;
          REQUIRE(s.fine_counts() == recount_fine(r, which, s, &over));
        }
      }
}

TEST_CASE("mc: a linear model whose outputs overflow fails those samples, kept or not", "[monte_carlo]") {
  // out = J e with an entry near the top of the double range: the samples whose norm has a
  // square that is not finite fail. The linear models hand the engine their norms and skip the
  // outputs it does not keep; the failures and statistics must not depend on keep_samples.
  const int m = 4;
  const ErrorSpec s = make_spec(m, Distribution::uniform, 1.0);
  Mat6X J = Mat6X::Zero(6, m);
  J(0, 0) = 2e154;  // |dp| ~ 2e154 |e_0|: its square overflows for |e_0| > ~0.67 (about a third)
  J(1, 1) = 1.0;
  J(3, 2) = 1.0;
  J(4, 3) = 1.0;
  const LinearModel lin(J, s);
  const std::uint64_t n = 20000;
  MonteCarloOptions o = base_options(n, 1.0, 2.0);  // range 1: the norms are not scaled
  o.threads = 2;
  // Reference: the outputs of evaluate() and the plain norms.
  Mat6X X(6, static_cast<Eigen::Index>(n));
  std::vector<unsigned char> ok(n);
  lin.evaluate(o.seed, 0, static_cast<int>(n), X, ok.data());
  std::uint64_t failed = 0;
  for (Eigen::Index j = 0; j < X.cols(); ++j) {
    const double a = detail::norm3(X.col(j).data());
    failed += !(a * a < std::numeric_limits<double>::infinity()) ? 1 : 0;
  }
  REQUIRE(failed > 1000);
  REQUIRE(failed < n - 1000);
  o.keep_samples = false;
  const MonteCarloResult r = run_monte_carlo(lin, o);
  o.keep_samples = true;
  const MonteCarloResult k = run_monte_carlo(lin, o);
  for (const MonteCarloResult* x : {&r, &k}) {
    REQUIRE(x->n_failed == failed);
    REQUIRE(x->n_ok == n - failed);
  }
  for (std::uint64_t i : k.failed_indices) REQUIRE(std::isnan(k.samples(0, static_cast<Eigen::Index>(i))));
  REQUIRE(k.failed_indices == r.failed_indices);
  REQUIRE(k.position.sum == r.position.sum);
  REQUIRE(k.position.sum_squares == r.position.sum_squares);
  REQUIRE(k.position.fine_count == r.position.fine_count);
  REQUIRE(k.orientation.fine_count == r.orientation.fine_count);
}

TEST_CASE("mc: working memory is capped, refused before anything is allocated", "[monte_carlo]") {
  const GaussianModel g = GaussianModel::from_covariance(Eigen::Matrix<double, 6, 6>::Identity());
  // 1024 threads x 10^6 bins: two fine histograms of 10^6 counts (8 B) per thread, 16 GB in all.
  MonteCarloOptions o = base_options(std::uint64_t(1024) * kChunkSize, 4.0, 4.0);
  o.threads = 1024;
  o.bins = 1000000;
  const std::size_t need = detail::monte_carlo_working_bytes(1024, 1000000, false);
  REQUIRE(need > 1024ull * 2 * 1000000 * 8);  // at least the histograms themselves
  REQUIRE(need > kMaxWorkingBytes);
  const auto t0 = std::chrono::steady_clock::now();
  std::string msg;
  try {
    run_monte_carlo(g, o);
  } catch (const InvalidArgument& e) {
    msg = e.what();
  }
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(1));  // refused, not attempted
  CHECK_THAT(msg, Catch::Contains("working memory"));
  CHECK_THAT(msg, Catch::Contains("fewer threads or bins"));
  // The batch path spreads short runs a pose per thread: the same cap over its threads.
  const Machine m = Machine::create("orthoglide");
  const std::vector<Vec3> poses(8, Vec3(0, 0, 0));
  MonteCarloOptions b;
  b.n = 100;
  b.threads = 4096;
  b.bins = 1000000;
  b.position = 0.05;
  CHECK(detail::monte_carlo_working_bytes(8, 1000000, false) < kMaxWorkingBytes);  // 8 poses: 8 threads, allowed
  b.bins = 200;
  CHECK_NOTHROW(monte_carlo(m, poses, Tolerances::by_kind(0.05, 0.0005), b));
  // A run within the cap reports what the cap checks.
  MonteCarloOptions ok = base_options(20000, 4.0, 4.0);
  ok.threads = 2;
  ok.bins = 200;
  REQUIRE(run_monte_carlo(g, ok).working_bytes == detail::monte_carlo_working_bytes(2, 200, false));
}

TEST_CASE("mc: a batch given as the rows of an N x 3 matrix equals the batch of the same poses", "[monte_carlo]") {
  const Machine m = Machine::create("orthoglide");
  const Tolerances tol = Tolerances::by_kind(0.05, 0.0005);
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> rows(3, 3);  // row-major, as numpy's buffers
  rows << 0, 0, 0, 20, -10, 5, -30, 15, 40;
  const std::vector<Vec3> list = {rows.row(0).transpose(), rows.row(1).transpose(), rows.row(2).transpose()};
  MonteCarloOptions o;
  o.n = 2000;
  o.seed = 3;
  o.position = 0.05;
  o.orientation = 5e-4;
  const std::vector<MonteCarloResult> a = monte_carlo(m, list, tol, o);
  const std::vector<MonteCarloResult> b = monte_carlo(m, PoseBatch(rows), tol, o);
  const PoseRows col = rows;  // column-major: taken without a copy
  const std::vector<MonteCarloResult> c = monte_carlo(m, col, tol, o);
  REQUIRE(a.size() == 3);
  REQUIRE(b.size() == 3);
  REQUIRE(c.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(a[k].position.mean == b[k].position.mean);
    CHECK(a[k].position.sum == b[k].position.sum);
    CHECK(a[k].orientation.sum == c[k].orientation.sum);
    CHECK(a[k].position.count_le == c[k].position.count_le);
  }
}

TEST_CASE("mc: the exact model refuses tolerances below its resolution, the linear model takes them", "[monte_carlo]") {
  const Machine m = Machine::create("orthoglide");
  const Vec3 q2(126.79, 126.79, 126.79);
  MonteCarloOptions o;
  o.n = 500;
  o.seed = 1;
  o.model = ErrorModel::exact;
  // 1e-12 mm and rad: the platform moves by ~1e-12 mm, far below 1e-8 of L = 310.58 mm
  const Tolerances tiny = Tolerances::by_kind(1e-12, 1e-12);
  std::string msg;
  try {
    monte_carlo(m, q2, tiny, o);
  } catch (const InvalidArgument& e) {
    msg = e.what();
  }
  CHECK_THAT(msg, Catch::Contains("model='exact'"));
  CHECK_THAT(msg, Catch::Contains("model='linear'"));
  o.model = ErrorModel::linear;
  const MonteCarloResult lin = monte_carlo(m, q2, tiny, o);
  CHECK(lin.position.mean > 0);
  // at ordinary tolerances the exact model runs
  o.model = ErrorModel::exact;
  CHECK_NOTHROW(monte_carlo(m, q2, Tolerances::by_kind(0.01, 1e-4), o));
}
