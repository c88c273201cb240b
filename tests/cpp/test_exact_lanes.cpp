// The exact model on SIMD lanes against the scalar path (Machine::pose_error per sample): the
// same samples fail, the others agree to 1e-12 (mm and rad, relative beyond 1); every dispatch target gives the
// same bits; samples with large rotation errors and blocks of odd sizes are covered.
#include "catch.hpp"

#include <cmath>
#include <cstring>
#include <vector>

#include "detail/exact_model.hpp"
#include "detail/linear_algebra.hpp"
#include "detail/simd.hpp"
#include "simd_targets.hpp"
#include <pkmsens/machine.hpp>
#include <pkmsens/monte_carlo.hpp>
#include <pkmsens/tolerance.hpp>
#include <pkmsens/worst_case.hpp>

using namespace pkmsens;
using detail::SimdTarget;
using pkmsens_test::RestoreTarget;
using pkmsens_test::supported_targets;

namespace {

struct Block {
  Mat6X out;
  std::vector<unsigned char> ok;
};

Block run(const detail::ExactModel& model, std::uint64_t first, int count) {
  Block b{Mat6X::Constant(6, count, 0.0), std::vector<unsigned char>(static_cast<std::size_t>(count), 7)};
  model.evaluate(11, first, count, b.out, b.ok.data());
  return b;
}

// Lanes against the scalar path on one pose: identical ok flags, outputs within 1e-12.
void compare(const Machine& m, const Vec3& p, const Tolerances& tol, int count, double min_lane_fraction,
             double bound) {
  const Vec3 rho = m.checked_joints(p);
  const Mat6X X = m.raw_jacobian(p);
  const detail::ExactModel lanes(m, p, rho, X, tol.errors(), true);
  const detail::ExactModel scalar(m, p, rho, X, tol.errors(), false);
  const Block a = run(lanes, 1000, count), b = run(scalar, 1000, count);
  int failed = 0;
  double worst = 0;
  for (int j = 0; j < count; ++j) {
    REQUIRE(a.ok[static_cast<std::size_t>(j)] == b.ok[static_cast<std::size_t>(j)]);
    if (!a.ok[static_cast<std::size_t>(j)]) {
      ++failed;
      continue;
    }
    // 1e-12 absolute, relative for outputs beyond 1 (mm or rad): both are Newton solutions to
    // a residual tolerance of 1e-12 mm.
    const Vec6 scale = b.out.col(j).cwiseAbs().cwiseMax(1.0);
    worst = std::max(worst, ((a.out.col(j) - b.out.col(j)).cwiseAbs().cwiseQuotient(scale)).maxCoeff());
  }
  INFO("machine " << m.name() << ", stream " << tol.stream() << ", failed " << failed << " of " << count
                  << ", worst difference " << worst);
  CHECK(worst <= bound);
  // Every lane solution meets the scalar Newton's residual test by itself (no step taken from it):
  // stream 2's lanes stop on the predicted error of their last step, without a residual there; a
  // pose exact to its resolution still has a residual of rounding noise near 1e-12 mm (Triaglide).
  for (int j = 0; j < count; ++j) {
    if (!a.ok[static_cast<std::size_t>(j)]) continue;
    Vec60 e;
    draw_errors(tol.errors(), 11, 1000 + static_cast<std::uint64_t>(j), e.data());
    NewtonOptions check;
    check.check_conditioning = false;
    check.max_iterations = 0;
    check.tolerance = 4e-12;
    check.start = a.out.col(j);
    REQUIRE(m.pose_error(p, rho, e, check).iterations == 0);
  }
  CHECK(scalar.lane_samples() == 0);
  CHECK(lanes.lane_samples() + lanes.scalar_samples() == static_cast<std::uint64_t>(count));
  CHECK(static_cast<double>(lanes.lane_samples()) >= min_lane_fraction * count);
}

}  // namespace

TEST_CASE("exact model lanes: the scalar path's results and failures, every machine", "[exact][simd]") {
  for (const MachineCode* code : Machine::available()) {
    const Machine m(*code);
    const Vec3 c = m.forward_kinematics(m.inverse_kinematics(Vec3::Zero()));
    for (int stream : {1, 2}) {
      // Paper-like tolerances: every sample on the lanes; 203 = several vectors and a partial one.
      // Stream 1's lanes stop on the residual test as the scalar path does (1e-12 apart); stream 2's
      // on the predicted error of the last step, from the nominal Jacobian's chord: a few 1e-12.
      const auto paper =
          Tolerances::by_kind(0.05, 0.03 * M_PI / 180, Distribution::normal, 3.0, ParameterSet::raw, stream);
      compare(m, c, paper, 203, 1.0, stream == 1 ? 1e-12 : 1e-11);
      // Rotation errors beyond the lanes' series (|v|^2 >= 1e-3 for about half the angles):
      // those rotations come from the scalar function, the samples stay on the lanes. Both
      // solutions meet the residual tolerance max(1e-12, 8 eps (L + |p|)) mm, which for rotations of
      // 0.1 rad leaves them a few 1e-12 apart.
      const auto large = Tolerances::by_kind(0.05, 0.1, Distribution::normal, 3.0, ParameterSet::raw, stream);
      compare(m, c, large, 77, 0.5, stream == 1 ? 3e-12 : 3e-11);
    }
  }
}

TEST_CASE("exact model lanes: samples the lanes give back fail exactly as on the scalar path", "[exact][simd]") {
  const Machine m = Machine::create("orthoglide");
  // Errors of tens of mm: Newton leaves the neighbourhood or does not converge for some samples.
  const int stream = GENERATE(1, 2);
  const Tolerances tol = Tolerances::by_kind(60.0, 0.5, Distribution::normal, 3.0, ParameterSet::raw, stream);
  const Vec3 p(0, 0, 0);
  const Vec3 rho = m.checked_joints(p);
  const Mat6X X = m.raw_jacobian(p);
  const detail::ExactModel lanes(m, p, rho, X, tol.errors(), true);
  const detail::ExactModel scalar(m, p, rho, X, tol.errors(), false);
  const Block a = run(lanes, 0, 256), b = run(scalar, 0, 256);
  int failed = 0;
  for (int j = 0; j < 256; ++j) {
    REQUIRE(a.ok[static_cast<std::size_t>(j)] == b.ok[static_cast<std::size_t>(j)]);
    failed += a.ok[static_cast<std::size_t>(j)] ? 0 : 1;
  }
  CHECK(failed > 0);
  CHECK(lanes.scalar_samples() > 0);
}

TEST_CASE("exact model lanes: every SIMD target gives the same bits", "[exact][simd]") {
  RestoreTarget restore;
  const Machine m = Machine::create("orthoglide");
  const int stream = GENERATE(1, 2);
  const Tolerances tol = Tolerances::by_kind(0.2, 0.003, Distribution::normal, 3.0, ParameterSet::raw, stream);
  const Vec3 p(20, -10, 5);
  const Vec3 rho = m.checked_joints(p);
  const detail::ExactModel model(m, p, rho, m.raw_jacobian(p), tol.errors());
  detail::set_simd_target(SimdTarget::sse2);
  const Block ref = run(model, 5, 101);
  for (SimdTarget t : {SimdTarget::avx2, SimdTarget::avx512}) {
    if (!detail::simd_supported(t)) continue;
    detail::set_simd_target(t);
    const Block b = run(model, 5, 101);
    INFO("target " << detail::to_string(t));
    CHECK(b.ok == ref.ok);
    CHECK(std::memcmp(b.out.data(), ref.out.data(), sizeof(double) * 6 * 101) == 0);
  }
}

TEST_CASE("exact model lanes: monte_carlo's exact statistics match the scalar model's", "[exact][simd]") {
  // The whole Monte Carlo on the lanes against a FunctionModel around Machine::pose_error.
  const Machine m = Machine::create("linear_delta");
  const Tolerances tol = Tolerances::by_kind(0.05, 0.0005);
  const Vec3 p(10, 20, -30);
  MonteCarloOptions o;
  o.n = 3000;
  o.seed = 4;
  o.threads = 2;
  o.model = ErrorModel::exact;
  o.position = 0.05;
  o.orientation = 1e-3;
  const MonteCarloResult a = monte_carlo(m, p, tol, o);
  const Vec3 rho = m.checked_joints(p);
  const Eigen::Matrix<double, 6, 60> X = m.raw_jacobian(p);
  const FunctionModel scalar(tol.errors(), [&](const double* e, double* out) {
    NewtonOptions n;
    n.check_conditioning = false;
    n.start = X * Eigen::Map<const Vec60>(e);
    const PoseError r = m.pose_error(p, rho, Eigen::Map<const Vec60>(e), n);
    Eigen::Map<Vec3> dp(out), theta(out + 3);
    dp = r.dp;
    theta = r.theta;
    return true;
  });
  MonteCarloOptions os = o;
  os.histogram_range[0] = a.position.range;
  os.histogram_range[1] = a.orientation.range;
  const MonteCarloResult b = run_monte_carlo(scalar, os);
  CHECK(a.n_ok == b.n_ok);
  CHECK(a.position.count_le == b.position.count_le);
  CHECK(a.orientation.count_le == b.orientation.count_le);
  CHECK(a.position.mean == Approx(b.position.mean).epsilon(1e-12));
  CHECK(a.orientation.std == Approx(b.orientation.std).epsilon(1e-10));
  CHECK(a.position.max == Approx(b.position.max).epsilon(1e-12));
}

TEST_CASE("exact model: evaluate_norms gives evaluate's samples and their norm3, lanes or not", "[exact][simd]") {
  // At a pose where some samples go back from the lanes (large tolerances), with and without the
  // outputs, on the lanes and on the scalar path: the same ok flags, the same outputs, and norms
  // equal to norm3 of the outputs.
  const Machine m = Machine::create("orthoglide");
  const Vec3 p(20, -10, 35);
  const Vec3 rho = m.inverse_kinematics(p);
  const Mat6X X = m.raw_jacobian(p);
  const Tolerances tol = Tolerances::by_kind(0.8, 0.02);
  const int count = 203;
  for (bool lanes : {true, false}) {
    const detail::ExactModel model(m, p, rho, X, tol.errors(), lanes);
    const Block ref = run(model, 40, count);
    Mat6X out = Mat6X::Constant(6, count, 0.0);
    std::vector<unsigned char> ok(static_cast<std::size_t>(count), 7), ok2(ok);
    std::vector<double> a(static_cast<std::size_t>(count)), o(a), a2(a), o2(a);
    REQUIRE(model.evaluate_norms(11, 40, count, out.data(), ok.data(), a.data(), o.data()));
    REQUIRE(model.evaluate_norms(11, 40, count, nullptr, ok2.data(), a2.data(), o2.data()));
    INFO("lanes " << lanes);
    REQUIRE(ok == ref.ok);
    REQUIRE(ok2 == ref.ok);
    int good = 0;
    for (int j = 0; j < count; ++j) {
      if (!ref.ok[static_cast<std::size_t>(j)]) continue;
      ++good;
      REQUIRE(std::memcmp(out.col(j).data(), ref.out.col(j).data(), 6 * sizeof(double)) == 0);
      REQUIRE(a[static_cast<std::size_t>(j)] == detail::norm3(ref.out.col(j).data()));
      REQUIRE(o[static_cast<std::size_t>(j)] == detail::norm3(ref.out.col(j).data() + 3));
      REQUIRE(a2[static_cast<std::size_t>(j)] == a[static_cast<std::size_t>(j)]);
      REQUIRE(o2[static_cast<std::size_t>(j)] == o[static_cast<std::size_t>(j)]);
    }
    REQUIRE(good > count / 2);
  }
}
