// pkmsens/calibration.hpp: identifiability of a Jacobian built here with a known null space
// (every reported null vector is checked to be one, the rank and singular values against the
// eigenvalues of K^T K, the covariance against (K_B^T K_B)^-1 by LDLT, the base parameters'
// preference on a tie), observability against its formulas, the scales, and the refusals.
#include "catch.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include <pkmsens/pkmsens.hpp>

using namespace pkmsens;

namespace {

int index_of(const std::string& label) {
  const auto& labels = calibration_parameters();
  return static_cast<int>(std::find(labels.begin(), labels.end(), label) - labels.begin());
}

}  // namespace

TEST_CASE("calibration: labels, angles and scales", "[calibration]") {
  REQUIRE(calibration_parameters().size() == std::size_t(kNumCalibration));
  REQUIRE(calibration_parameters()[60] == "frame_tx");
  REQUIRE(calibration_parameters()[68] == "bed_tilt_y");
  const Machine m = Machine::create("orthoglide");
  const VecX s = calibration_scale(m);
  for (int k = 0; k < kNumCalibration; ++k) {
    const std::string& label = calibration_parameters()[std::size_t(k)];
    const bool angle = label.rfind("dth", 0) == 0 || label == "frame_rx" || label == "frame_ry" ||
                       label == "frame_rz" || label == "bed_tilt_x" || label == "bed_tilt_y";
    INFO(label);
    REQUIRE(calibration_parameter_is_angle(k) == angle);
    REQUIRE(s[k] == (angle ? 1.0 / m.dim("L") : 1.0));
  }
  REQUIRE_THROWS_AS(calibration_parameter_is_angle(69), InvalidArgument);
}

TEST_CASE("calibration: observability indices", "[calibration]") {
  VecX s(3);
  s << 4.0, 2.0, 0.5;
  const Observability o = observability(s, 16);
  REQUIRE(o.O1 == Approx(std::cbrt(4.0 * 2.0 * 0.5) / 4.0).epsilon(1e-14));
  REQUIRE(o.O2 == Approx(0.125));
  REQUIRE(o.O3 == Approx(0.5));
  REQUIRE(o.O4 == Approx(0.0625));
  REQUIRE(o.O5 == Approx(1.0 / std::sqrt(1 / 16.0 + 1 / 4.0 + 4.0)).epsilon(1e-14));
  REQUIRE(observability(VecX(0), 5).O1 == 0.0);
  s[2] = 0.0;
  REQUIRE(observability(s, 5).O5 == 0.0);
}

TEST_CASE("calibration: identifiability of a Jacobian with a known null space", "[calibration]") {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> normal;
  const int rows = 40;
  RowMatrix K = RowMatrix::Zero(rows, kNumCalibration);
  const std::vector<std::string> considered = {"dax1", "day1",   "daz1", "drho1", "dthAx1",  "dthAy1",
                                               "db1",  "dthBx1", "dL11", "dL21",  "frame_tx"};
  std::vector<int> cols;
  for (const auto& l : considered) cols.push_back(index_of(l));
  for (const int c : cols)
    for (int i = 0; i < rows; ++i) K(i, c) = normal(rng);
  VecX scale = VecX::Ones(kNumCalibration);
  const double L = 300.0;
  for (int k = 0; k < kNumCalibration; ++k)
    if (calibration_parameter_is_angle(k)) scale[k] = 1.0 / L;
  // Structure: daz1 = day1 - 2 dthAx1 (dthAx1 in rad: its column acts per rad), db1 not seen,
  // dax1 identical to drho1 (a tie: the preferred drho1 must be the base parameter).
  K.col(index_of("daz1")) = K.col(index_of("day1")) - 2.0 * K.col(index_of("dthAx1"));
  K.col(index_of("db1")).setZero();
  K.col(index_of("dax1")) = K.col(index_of("drho1"));
  const Identifiability id = identifiability(K, cols, scale, 1e-8);
  REQUIRE(id.rows == rows);
  REQUIRE(id.rank == int(cols.size()) - 3);
  REQUIRE(id.parameters == cols);
  const auto base_has = [&](const std::string& l) {
    return std::find(id.base_parameters.begin(), id.base_parameters.end(), index_of(l)) != id.base_parameters.end();
  };
  REQUIRE(base_has("drho1"));
  REQUIRE_FALSE(base_has("dax1"));
  REQUIRE_FALSE(base_has("db1"));
  REQUIRE(std::is_sorted(id.base_parameters.begin(), id.base_parameters.end()));
  // Singular values: the square roots of the eigenvalues of Ks^T Ks (Ks scaled), descending.
  MatX Ks(rows, cols.size());
  for (std::size_t j = 0; j < cols.size(); ++j) Ks.col(Eigen::Index(j)) = K.col(cols[j]) * scale[cols[j]];
  const Eigen::SelfAdjointEigenSolver<MatX> es(Ks.transpose() * Ks);
  for (int i = 0; i < id.rank; ++i)
    REQUIRE(id.singular_values[i] ==
            Approx(std::sqrt(es.eigenvalues()[Eigen::Index(cols.size()) - 1 - i])).epsilon(1e-10));
  REQUIRE(id.condition_number == Approx(id.singular_values[0] / id.singular_values[id.rank - 1]));
  // Every sparse null vector is one: K_cols * c = 0 (coefficients in mm and rad), first entry 1.
  REQUIRE(id.unidentifiable.size() == 3);
  for (const auto& row : id.unidentifiable) {
    REQUIRE(row.front().second == 1.0);
    VecX r = VecX::Zero(rows);
    for (const auto& [c, coef] : row) r += coef * K.col(c);
    REQUIRE(r.norm() < 1e-10 * K.norm());
  }
  REQUIRE(id.null_space.rows() == Eigen::Index(cols.size()));
  REQUIRE(id.null_space.cols() == 3);
  MatX Kc(rows, cols.size());
  for (std::size_t j = 0; j < cols.size(); ++j) Kc.col(Eigen::Index(j)) = K.col(cols[j]);
  REQUIRE((Kc * id.null_space).norm() < 1e-10 * K.norm());
  // The sentences: what cannot be separated and what is not seen.
  std::string all;
  for (const auto& s : id.combinations) all += s + "\n";
  INFO(all);
  REQUIRE(all.find("db1: not seen by these measurements\n") != std::string::npos);
  REQUIRE(all.find("drho1, dax1 cannot be separated: the measurements see only drho1 + dax1 (acts as one)") !=
          std::string::npos);
  REQUIRE(all.find("cannot be separated") != std::string::npos);
  REQUIRE(all.find("daz1") != std::string::npos);
  // Covariance of the base parameters: (K_B^T K_B)^-1 by LDLT.
  MatX KB(rows, id.base_parameters.size());
  for (std::size_t j = 0; j < id.base_parameters.size(); ++j) KB.col(Eigen::Index(j)) = K.col(id.base_parameters[j]);
  const MatX ref = (KB.transpose() * KB).ldlt().solve(MatX::Identity(KB.cols(), KB.cols()));
  REQUIRE((id.covariance - ref).cwiseAbs().maxCoeff() < 1e-10 * ref.cwiseAbs().maxCoeff());
  const Observability o = observability(id.singular_values.head(id.rank), rows);
  REQUIRE(id.observability.O1 == o.O1);
  REQUIRE(id.observability.O5 == o.O5);
}

TEST_CASE("calibration: identifiability of real measurements, full rank with a prior-free design", "[calibration]") {
  const Machine m = Machine::create("linear_delta");
  const RealMachine real(m, Vec60::Zero());
  MeasurementSet d;
  std::vector<Vec3> targets;
  for (double x : {-60.0, 0.0, 60.0})
    for (double y : {-60.0, 0.0, 60.0})
      for (double z : {-50.0, 0.0, 50.0}) targets.emplace_back(x, y, z);
  const int n = int(targets.size());
  d.rho.resize(n, 3);
  d.rho_b.setZero(n, 3);
  d.value.setZero(n, 6);
  d.sigma = VecX::Constant(n, 0.01);
  d.sigma_angle = VecX::Constant(n, 1e-4);
  for (int i = 0; i < n; ++i) {
    d.kind.push_back(int(MeasurementKind::position));
    d.rho.row(i) = m.inverse_kinematics(targets[std::size_t(i)]).transpose();
    d.value.row(i).head<3>() = targets[std::size_t(i)].transpose();
  }
  RowMatrix K;
  calibration_residuals(real, d, Vec9::Zero(), nullptr, &K);
  std::vector<int> cols(60);
  std::iota(cols.begin(), cols.end(), 0);
  const Identifiability id = identifiability(K, cols, calibration_scale(m));
  // A rank above 0 and below 60 (position measurements cannot see every raw error), every reported
  // null vector is one, and rank + nullity = 60.
  REQUIRE(id.rank > 20);
  REQUIRE(id.rank < 60);
  REQUIRE(int(id.unidentifiable.size()) == 60 - id.rank);
  for (const auto& row : id.unidentifiable) {
    VecX r = VecX::Zero(K.rows());
    for (const auto& [c, coef] : row) r += coef * K.col(c);
    REQUIRE(r.norm() < 1e-8 * K.norm());
  }
}

TEST_CASE("calibration: identifiability refuses bad input", "[calibration]") {
  const RowMatrix K = RowMatrix::Ones(5, kNumCalibration);
  const VecX scale = VecX::Ones(kNumCalibration);
  REQUIRE_THROWS_AS(identifiability(RowMatrix::Ones(5, 60), {0, 1}, scale), InvalidArgument);
  REQUIRE_THROWS_AS(identifiability(K, {0, 0}, scale), InvalidArgument);
  REQUIRE_THROWS_AS(identifiability(K, {0, 69}, scale), InvalidArgument);
  REQUIRE_THROWS_AS(identifiability(K, {}, scale), InvalidArgument);
  REQUIRE_THROWS_AS(identifiability(K, {0, 1}, scale, 0.0), InvalidArgument);
  RowMatrix bad = K;
  bad(2, 1) = std::nan("");
  REQUIRE_THROWS_AS(identifiability(bad, {0, 1}, scale), InvalidArgument);
  REQUIRE_THROWS_AS(identifiability(K, {0, 1}, VecX::Ones(60)), InvalidArgument);
}
