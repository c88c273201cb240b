// Argument checks of the public C++ API: every index and count is checked and named, the
// thread count is bounded, NaN never passes silently, failed samples never leave stale values
// (regression tests of the untrusted-input review), and results hold at extreme scales.
#include "catch.hpp"

#include <cmath>
#include <limits>
#include <string>

#include <pkmsens/pkmsens.hpp>

using namespace pkmsens;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

template <class F>
std::string invalid_message(F&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  } catch (const std::exception& e) {
    FAIL("wrong exception type: " << e.what());
  }
  FAIL("no exception thrown");
  return "";
}

// Requires that f throws InvalidArgument whose message contains every word.
template <class F>
void require_invalid(F&& f, std::initializer_list<const char*> words) {
  const std::string msg = invalid_message(f);
  for (const char* w : words) CHECK_THAT(msg, Catch::Contains(w));
}

Vec3 nan3() { return Vec3(kNaN, 0, 0); }

}  // namespace

TEST_CASE("bounds: leg indices are checked and named", "[bounds]") {
  const Machine m = Machine::create("orthoglide");
  for (int leg : {-1, 3, 5, 1000000, std::numeric_limits<int>::min()}) {
    require_invalid([&] { m.leg_frame(leg); }, {"leg", "[0, 3)", std::to_string(leg).c_str()});
    require_invalid([&] { m.guide_direction(leg); }, {"leg", "[0, 3)"});
  }
  for (int leg = 0; leg < 3; ++leg) {
    // The guide direction is the first column of the leg frame, a unit vector.
    REQUIRE(m.guide_direction(leg).isApprox(m.leg_frame(leg).col(0)));
    REQUIRE(m.guide_direction(leg).norm() == Approx(1.0).epsilon(1e-15));
  }
}

TEST_CASE("bounds: parameter indices are checked and named", "[bounds]") {
  for (int k : {-1, 60, 61, 1 << 30}) require_invalid([&] { raw_parameter_is_angle(k); }, {"raw parameter index"});
  for (int k : {-1, 33}) require_invalid([&] { position_parameter_is_angle(k); }, {"position parameter index"});
  for (int k : {-1, 18}) require_invalid([&] { orientation_parameter_is_angle(k); }, {"orientation parameter index"});
  require_invalid([] { parameter_is_angle(ParameterSet::paper, 33); }, {"position parameter index"});
  require_invalid([] { parameter_is_angle(ParameterSet::raw, 60); }, {"raw parameter index"});
  // In range: the answer follows the label ("dth..." and "dg..." are angles).
  for (int k = 0; k < 60; ++k) {
    const std::string& s = raw_parameters()[k];
    REQUIRE(raw_parameter_is_angle(k) == (s.rfind("dth", 0) == 0));
  }
}

TEST_CASE("bounds: the thread count is bounded by kMaxThreads", "[bounds]") {
  const GaussianModel g = GaussianModel::from_covariance(Mat6::Identity());
  MonteCarloOptions o;
  o.n = 100;
  o.histogram_range = {1.0, 1.0};
  for (int t : {kMaxThreads + 1, 100000, std::numeric_limits<int>::max(), -1}) {
    o.threads = t;
    require_invalid([&] { run_monte_carlo(g, o); }, {"threads", std::to_string(kMaxThreads).c_str()});
  }
  o.threads = kMaxThreads;  // allowed (capped at the one chunk of 100 samples)
  const MonteCarloResult r = run_monte_carlo(g, o);
  REQUIRE(r.threads == 1);
  REQUIRE(r.n_ok == 100);
}

TEST_CASE("bounds: NaN inputs throw in every public function", "[bounds]") {
  const Machine m = Machine::create("orthoglide");
  const Vec3 p(10, -20, 30);
  const Vec3 rho = m.inverse_kinematics(p);
  require_invalid([&] { m.inverse_kinematics(nan3()); }, {"p"});
  require_invalid([&] { m.forward_kinematics(nan3()); }, {"rho"});
  require_invalid([&] { m.bar_directions(nan3(), rho); }, {"p", "finite"});
  require_invalid([&] { m.bar_directions(p, nan3()); }, {"rho", "finite"});
  require_invalid([&] { m.velocity_transmission_factors(nan3()); }, {"p"});
  require_invalid([&] { m.linkage_sensitivity(nan3()); }, {"p"});
  require_invalid([&] { m.dvm(nan3()); }, {"p"});
  require_invalid([&] { m.raw_jacobian(nan3()); }, {"p"});
  require_invalid([&] { m.mu(nan3()); }, {"p"});
  require_invalid([&] { m.nu(nan3()); }, {"p"});
  require_invalid([&] { m.nu_small_angle(nan3()); }, {"p"});
  Vec60 e = Vec60::Zero();
  e(7) = kNaN;
  require_invalid([&] { m.pose_error(p, e); }, {"errors", "finite"});
  require_invalid([&] { m.pose_error(nan3(), Vec60::Zero()); }, {"p"});
  Mat3x33 J = Mat3x33::Zero();
  J(1, 2) = kNaN;
  require_invalid([&] { Machine::mu_from(J); }, {"J", "finite"});
  Mat3x18 Jt = Mat3x18::Zero();
  Jt(2, 5) = kNaN;
  require_invalid([&] { Machine::nu_from(Jt); }, {"J_theta", "finite"});
  require_invalid([&] { Machine::nu_small_angle_from(Jt); }, {"J_theta", "finite"});
  require_invalid([&] { Machine::create("orthoglide", {{"L", kNaN}}); }, {"L"});

  require_invalid([] { rotation_from_vector(nan3()); }, {"rotation vector", "finite"});
  require_invalid([] { skew(nan3()); }, {"v", "finite"});
  Mat3 R = Mat3::Identity();
  R(0, 1) = kNaN;
  require_invalid([&] { rotation_to_vector(R); }, {"rotation matrix", "finite"});
  require_invalid([&] { rotation_angle(R); }, {"rotation matrix", "finite"});

  VecX w(2);
  w << 1.0, kNaN;
  require_invalid([&] { gchisq_cdf(w, 1.0); }, {"weights"});
  require_invalid([] { gchisq_cdf(VecX::Ones(2), kNaN); }, {"x"});
  require_invalid([] { gaussian_ball_probability(Mat3::Identity(), kNaN); }, {"t"});
  MatX G = MatX::Ones(3, 4);
  G(2, 3) = kNaN;
  require_invalid([&] { zonotope_max_norm(G); }, {"finite"});

  VecX t = VecX::Constant(60, 0.01);
  t(3) = kNaN;
  require_invalid([&] { Tolerances(ParameterSet::raw, t); }, {"tolerance"});
  require_invalid([] { Tolerances(ParameterSet::raw, VecX::Constant(60, 0.01), Distribution::normal, kNaN); },
                  {"k_sigma"});
  require_invalid([] { Tolerances::by_kind(kNaN, 0.001); }, {"length"});
  require_invalid([] { Tolerances::by_kind(0.01, kNaN); }, {"angle"});
  const Tolerances tol = Tolerances::by_kind(0.01, 0.001);
  require_invalid([&] { worst_case(m, nan3(), tol); }, {"p"});
  require_invalid([&] { probability(m, nan3(), tol, 0.1, 0.01); }, {"p"});
  require_invalid([&] { probability(m, p, tol, kNaN, 0.01); }, {"position"});
  require_invalid([&] { probability(m, p, tol, 0.1, kNaN); }, {"orientation"});
  MonteCarloOptions o;
  o.n = 100;
  require_invalid([&] { monte_carlo(m, nan3(), tol, o); }, {"p"});
  o.histogram_range = {kNaN, 1.0};
  o.histogram_range = {1.0, 1.0};
  o.position = -1;
  require_invalid([&] { monte_carlo(m, p, tol, o); }, {"position"});

  require_invalid([] { GaussianModel::from_covariance(Mat6::Constant(kNaN)); }, {"covariance", "finite"});
  ErrorSpec spec;
  spec.tolerance = VecX::Constant(3, kNaN);
  double out[3];
  require_invalid([&] { draw_errors(spec, 0, 0, out); }, {"tolerance"});
}

TEST_CASE("bounds: a failed sample's outputs are NaN before any use", "[bounds]") {
  ErrorSpec spec;
  spec.tolerance = VecX::Constant(4, 0.1);
  // Fails without writing (even samples) or after writing half of its outputs (odd ones).
  const FunctionModel f(spec, [](const double* e, double* out6) {
    const bool odd = e[0] > 0;
    if (odd)
      for (int r = 0; r < 3; ++r) out6[r] = 1.0;
    return false;
  });
  Mat6X out = Mat6X::Constant(6, 32, 7.0);  // stale values of an earlier block
  unsigned char ok[32];
  f.evaluate(0, 0, 32, out, ok);
  for (int j = 0; j < 32; ++j) {
    REQUIRE(ok[j] == 0);
    for (int r = 3; r < 6; ++r) REQUIRE(std::isnan(out(r, j)));
  }
  // The engine counts them all as failed; kept samples are NaN.
  MonteCarloOptions o;
  o.n = 500;
  o.histogram_range = {1.0, 1.0};
  o.keep_samples = true;
  const MonteCarloResult r = run_monte_carlo(f, o);
  REQUIRE(r.n_failed == 500);
  REQUIRE(r.n_ok == 0);
  REQUIRE(r.samples.array().isNaN().all());
}

TEST_CASE("scales: the pose-error norm neither underflows nor overflows", "[bounds][scales]") {
  const Machine m = Machine::create("orthoglide");
  const Vec3 p(40, -25, 60);  // no symmetry: distinct eigenvalues, a well-defined Gaussian factor
  MonteCarloOptions o;
  o.n = 20000;
  o.seed = 3;
  for (bool shortcut : {true, false}) {
    o.gaussian_shortcut = shortcut;
    const Tolerances unit = Tolerances::by_kind(0.05, 0.001);
    const MonteCarloResult r1 = monte_carlo(m, p, unit, o);
    // The linear model is linear: errors s times smaller give norms s times smaller, sample by
    // sample (the same Philox draws), also where |dp|^2 underflows (s = 1e-200) or where the
    // plain sums of squares would overflow (s = 1e150).
    for (double s : {1e-200, 1e-250, 1e150}) {
      const Tolerances tiny = Tolerances::by_kind(0.05 * s, 0.001 * s);
      const MonteCarloResult rs = monte_carlo(m, p, tiny, o);
      INFO("scale " << s << " shortcut " << shortcut);
      REQUIRE(rs.n_ok == o.n);
      const double eps = shortcut ? 1e-7 : 1e-12;
      REQUIRE(rs.position.mean / s == Approx(r1.position.mean).epsilon(eps));
      REQUIRE(rs.position.std / s == Approx(r1.position.std).epsilon(eps));
      REQUIRE(rs.orientation.mean / s == Approx(r1.orientation.mean).epsilon(eps));
      REQUIRE(rs.orientation.std / s == Approx(r1.orientation.std).epsilon(eps));
      REQUIRE(rs.position.max / s == Approx(r1.position.max).epsilon(eps));
      // The automatic histogram range follows the scale down to its floor of 1e-250.
      if (s >= 1e-200) REQUIRE(rs.position.range / s == Approx(r1.position.range).epsilon(1e-6));
    }
  }
}

TEST_CASE("scales: closed-form probabilities are scale-invariant", "[bounds][scales]") {
  const Machine m = Machine::create("orthoglide");
  const Vec3 p(-73.21, -73.21, -73.21);
  const Tolerances unit = Tolerances::by_kind(0.05, 0.001);
  const auto [pp, po] = probability(m, p, unit, 0.1, 0.002);
  REQUIRE(pp > 0.01);
  REQUIRE(pp < 0.99);
  for (double s : {1e-300, 1e-200, 1e-100, 1e100, 1e200}) {
    const Tolerances scaled = Tolerances::by_kind(0.05 * s, 0.001 * s);
    const auto [qp, qo] = probability(m, p, scaled, 0.1 * s, 0.002 * s);
    INFO("scale " << s);
    REQUIRE(qp == Approx(pp).epsilon(1e-9));
    REQUIRE(qo == Approx(po).epsilon(1e-9));
  }
  // A threshold far below the error scale: P ~ (4/3) pi t^3 / ((2 pi)^(3/2) sqrt(det C)) is far
  // below the smallest double, never 1.
  const auto [tp, to] = probability(m, p, unit, 1e-301, 1e-301);
  REQUIRE(tp == 0.0);
  REQUIRE(to == 0.0);
  // The Gaussian ball probability directly: cov and t scaled together.
  Mat3 cov;
  cov << 2, 0.3, 0.1, 0.3, 1, 0.2, 0.1, 0.2, 0.5;
  const double ref = gaussian_ball_probability(cov, 1.1);
  for (double s : {1e-300, 1e-160, 1e150, 1e300})
    REQUIRE(gaussian_ball_probability(cov * s, 1.1 * std::sqrt(s)) == Approx(ref).epsilon(1e-10));
}

TEST_CASE("validation: tolerances are checked in C++ with one vocabulary of messages", "[bounds][validation]") {
  // "<name> must be <what is allowed>, got <value>" (docs/api/python.md#error-messages).
  VecX t = VecX::Constant(60, 0.01);
  t(3) = -1;
  CHECK(invalid_message([&] { Tolerances(ParameterSet::raw, t); }) ==
        "values[3] (drho1) must be finite and >= 0 (a tolerance in mm), got -1");
  t(3) = 0.01;
  t(4) = 2 * kMaxTolerance;  // allowed by the C++ class, refused by the package's limit
  CHECK(Tolerances(ParameterSet::raw, t).values()[4] == 2 * kMaxTolerance);
  CHECK(invalid_message([&] { check_tolerance_limit(Tolerances(ParameterSet::raw, t), false); }) ==
        "values[4] (dthAx1) must be <= 1e+06 (a tolerance in rad), got 2e+06");
  CHECK(invalid_message([] { check_tolerance_limit(Tolerances::by_kind(2e6, 0.001), true); }) ==
        "length must be <= 1e+06 (the tolerance of every length, mm), got 2e+06");
  CHECK(invalid_message([] { Tolerances(ParameterSet::paper, VecX::Constant(60, 0.01)); }) ==
        "values must be of shape (33,) for parameters='paper', got shape (60,)");
  CHECK(invalid_message([] { Tolerances::by_kind(-0.1, 0.001); }) ==
        "length must be finite and >= 0 (the tolerance of every length, mm), got -0.1");
  CHECK(invalid_message([] { Tolerances::by_kind(0.01, 0.001, Distribution::normal, 0.0); }) ==
        "k_sigma must be finite and > 0, got 0");
  CHECK(invalid_message([] { Tolerances::by_kind(1e6, 0.0, Distribution::normal, 1e-310); }) ==
        "k_sigma must be large enough that sigma = t / k_sigma is finite, got 1e-310");
  CHECK(invalid_message([] { parse_parameter_set("mine"); }) ==
        "parameters must be one of 'raw', 'paper' (the 60 raw errors or the 33 parameters of J), got 'mine'");
  CHECK(invalid_message([] { parse_distribution("cauchy"); }) ==
        "distribution must be one of 'normal', 'uniform', 'truncnormal', got 'cauchy'");
  const Tolerances uniform = Tolerances::by_kind(0.01, 0.001, Distribution::uniform);
  CHECK(invalid_message([&] { check_probability_arguments(uniform, 0.1, 0.1); }) ==
        "distribution must be 'normal' for the closed-form probability (use monte_carlo for the others), got "
        "'uniform'");
  const Tolerances tol = Tolerances::by_kind(0.01, 0.001);
  CHECK(invalid_message([&] { check_probability_arguments(tol, -1, 0.1); }) ==
        "position must be finite and >= 0 (a threshold in mm), got -1");
  // The bounds themselves are allowed.
  check_tolerance_limit(Tolerances::by_kind(kMaxTolerance, 0.0), true);
  CHECK(Tolerances::by_kind(kMaxTolerance, 0.0).values().maxCoeff() == kMaxTolerance);
}
