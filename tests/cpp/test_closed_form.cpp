// pkmsens/closed_form.hpp: the closed-form probabilities at many thresholds (probabilities)
// against the one-threshold function (probability) and the generalized chi-square CDF of the
// covariances' eigenvalues computed here with Eigen; gaussian_ball_probabilities against
// gaussian_ball_probability (pkmsens/gchisq.hpp).
#include "catch.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <pkmsens/pkmsens.hpp>

using namespace pkmsens;

namespace {

template <class F>
void require_invalid(F&& f, const std::string& name) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    REQUIRE(std::string(e.what()).find(name) != std::string::npos);
    return;
  }
  FAIL("no InvalidArgument naming " << name);
}

}  // namespace

TEST_CASE("gaussian_ball_probabilities: each radius as gaussian_ball_probability", "[closed_form][gchisq]") {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  for (int n = 1; n <= 6; ++n) {
    MatX A(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) A(i, j) = normal(rng);
    const MatX cov = A * A.transpose() * 1e-4;
    VecX t(7);
    t << 0.0, 0.001, 0.01, 0.02, 0.05, 0.2, std::numeric_limits<double>::infinity();
    const VecX all = gaussian_ball_probabilities(cov, t);
    REQUIRE(all.size() == t.size());
    for (Eigen::Index j = 0; j < t.size(); ++j) {
      INFO("n = " << n << ", t = " << t[j]);
      REQUIRE(all[j] == gaussian_ball_probability(cov, t[j]));  // bit for bit
    }
    REQUIRE(gaussian_ball_probabilities(cov, VecX(0)).size() == 0);
  }
  const VecX t = VecX::Constant(3, 0.5);
  REQUIRE(gaussian_ball_probabilities(MatX::Zero(3, 3), t) == VecX::Ones(3));  // X == 0
  VecX bad = t;
  bad[1] = -1.0;
  require_invalid([&] { gaussian_ball_probabilities(MatX::Identity(3, 3), bad); }, "radius");
  bad[1] = std::numeric_limits<double>::quiet_NaN();
  require_invalid([&] { gaussian_ball_probabilities(MatX::Identity(3, 3), bad); }, "radius");
  require_invalid([&] { gaussian_ball_probabilities(MatX::Identity(7, 7), t); }, "6x6");
}

TEST_CASE("probabilities: every threshold as probability, and as the CDF of the eigenvalues", "[closed_form]") {
  for (const std::string name : {"orthoglide", "linear_delta"}) {
    const Machine m = Machine::create(name);
    for (const ParameterSet set : {ParameterSet::raw, ParameterSet::paper}) {
      const Tolerances tol = Tolerances::by_kind(0.05, 5e-4, Distribution::normal, 3.0, set);
      VecX pos(5), ori(4);
      pos << 0.0, 0.05, 0.1, 0.3, 1.0;
      ori << 1e-4, 5e-4, 2e-3, 0.01;
      for (const Vec3& p : {Vec3(0.0, 0.0, 0.0), Vec3(10.0, -20.0, 5.0)}) {
        INFO(name << " " << to_string(set) << " p = " << p.transpose());
        const Probabilities pr = probabilities(m, p, tol, pos, ori);
        REQUIRE(pr.position.size() == pos.size());
        REQUIRE(pr.orientation.size() == ori.size());
        for (Eigen::Index j = 0; j < pos.size(); ++j)
          REQUIRE(pr.position[j] == probability(m, p, tol, pos[j], 0.0).first);
        for (Eigen::Index j = 0; j < ori.size(); ++j)
          REQUIRE(pr.orientation[j] == probability(m, p, tol, 0.0, ori[j]).second);
        // Independently: the eigenvalues of J S J^T (Eigen, unscaled) in gchisq_cdf.
        const Mat6X X = error_map(m, p, set);
        const VecX s2 = tol.sigma().array().square();
        const Mat3 cov = X.topRows<3>() * s2.asDiagonal() * X.topRows<3>().transpose();
        const Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
        const VecX lam = es.eigenvalues().cwiseMax(0.0);
        for (Eigen::Index j = 1; j < pos.size(); ++j)
          REQUIRE(pr.position[j] == Approx(gchisq_cdf(lam, pos[j] * pos[j])).margin(1e-12).epsilon(1e-9));
        // Only what is asked is computed: an empty vector gives an empty result.
        const Probabilities only = probabilities(m, p, tol, pos, VecX(0));
        REQUIRE(only.orientation.size() == 0);
        REQUIRE(only.position == pr.position);
      }
    }
  }
  const Machine m = Machine::create("orthoglide");
  const Vec3 p(0.0, 0.0, 0.0);
  VecX good = VecX::Constant(2, 0.1), bad = good;
  bad[1] = -0.1;
  require_invalid([&] { probabilities(m, p, Tolerances::by_kind(0.05, 5e-4), bad, good); }, "position");
  require_invalid([&] { probabilities(m, p, Tolerances::by_kind(0.05, 5e-4), good, bad); }, "orientation");
  const Tolerances uniform = Tolerances::by_kind(0.05, 5e-4, Distribution::uniform);
  require_invalid([&] { probabilities(m, p, uniform, good, good); }, "distribution");
}
