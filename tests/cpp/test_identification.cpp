// pkmsens/identification.hpp: the calibration residuals of the four measurement kinds against
// their definitions evaluated here from the real machine's poses (zero when the data are the
// machine's own measurements; the stated formulas otherwise), the identification Jacobian
// against central finite differences over the 60 raw errors and the 9 nuisance parameters, and
// the refusals of bad measurements.
#include "catch.hpp"
#include "random_errors.hpp"

#include <cmath>
#include <random>
#include <string>

#include <pkmsens/pkmsens.hpp>

using namespace pkmsens;
using pkmsens_test::random_errors;

namespace {

// Two of each kind, measured on `truth` (frame and bed at zero), at commands near the workspace centre.
MeasurementSet measure(const RealMachine& truth, const Machine& m) {
  const NamedPoint& q = m.points().front();
  const Vec3 c = 0.4 * Vec3(q.xyz[0], q.xyz[1], q.xyz[2]);
  const Vec3 offsets[4] = {Vec3(10, 0, 0), Vec3(0, -15, 5), Vec3(-8, 6, -10), Vec3(5, 5, 12)};
  MeasurementSet d;
  const int n = 8;
  d.rho.resize(n, 3);
  d.rho_b.resize(n, 3);
  d.value.setZero(n, 6);
  d.sigma.resize(n);
  d.sigma_angle.resize(n);
  for (int i = 0; i < n; ++i) {
    const int kind = i % 4;
    d.kind.push_back(kind);
    const Vec3 rho = m.inverse_kinematics(c + offsets[i % 4] * (1 + i / 4));
    const Vec3 rho_b = m.inverse_kinematics(c - offsets[(i + 1) % 4]);
    d.rho.row(i) = rho.transpose();
    d.rho_b.row(i) = rho_b.transpose();
    const RealPose x = truth.pose(rho);
    if (kind == 0 || kind == 1) d.value.row(i).head<3>() = x.position.transpose();
    if (kind == 1) d.value.row(i).segment<3>(3) = x.theta.transpose();
    if (kind == 2) d.value(i, 0) = x.position.z();
    if (kind == 3) d.value(i, 0) = (x.position - truth.pose(rho_b).position).norm();
    d.sigma(i) = 0.01 * (1 + i);
    d.sigma_angle(i) = 1e-4;
  }
  return d;
}

}  // namespace

TEST_CASE("identification: residuals of the four measurement kinds", "[identification]") {
  const Machine m = Machine::create("linear_delta");
  const RealMachine truth(m, random_errors(3, 0.1, 1e-3));
  const MeasurementSet d = measure(truth, m);
  REQUIRE(d.rows() == 2 * (3 + 6 + 1 + 1));
  REQUIRE(measurement_rows(MeasurementKind::position) == 3);
  REQUIRE(measurement_rows(MeasurementKind::pose) == 6);
  REQUIRE(measurement_rows(MeasurementKind::height) == 1);
  REQUIRE(measurement_rows(MeasurementKind::distance) == 1);
  Eigen::VectorXd r;
  calibration_residuals(truth, d, Vec9::Zero(), &r, nullptr);
  REQUIRE(r.size() == d.rows());
  REQUIRE(r.cwiseAbs().maxCoeff() < 1e-8);  // the machine's own measurements
  // Another estimate and a frame and bed: the residuals as defined (model - measured) / sigma.
  const RealMachine est(m, Vec60::Zero());
  Vec9 nu;
  nu << 0.3, -0.2, 0.1, 1e-3, -2e-3, 5e-4, 0.05, 1e-3, -2e-3;
  calibration_residuals(est, d, nu, &r, nullptr);
  const Mat3 Rf = rotation_from_vector(nu.segment<3>(3));
  int row = 0;
  for (int i = 0; i < d.size(); ++i) {
    const RealPose x = est.pose(d.rho.row(i).transpose());
    const double w = 1 / d.sigma(i);
    INFO("measurement " << i << " kind " << d.kind[i]);
    if (d.kind[i] <= 1) {
      const Vec3 want = w * (Rf * x.position + nu.head<3>() - d.value.row(i).head<3>().transpose());
      REQUIRE((r.segment<3>(row) - want).norm() < 1e-9 * (1 + want.norm()));
      if (d.kind[i] == 1) {
        const Vec3 th = rotation_to_vector(Rf * x.rotation);
        const Vec3 wa = (th - d.value.row(i).segment<3>(3).transpose()) / d.sigma_angle(i);
        REQUIRE((r.segment<3>(row + 3) - wa).norm() < 1e-9 * (1 + wa.norm()));
      }
    } else if (d.kind[i] == 2) {
      const Vec3& P = x.position;
      const double bed = nu(6) + std::tan(nu(7)) * P.y() - std::tan(nu(8)) * P.x();
      REQUIRE(r(row) == Approx(w * (P.z() - bed - d.value(i, 0))).margin(1e-9));
    } else {
      const double dist = (x.position - est.pose(d.rho_b.row(i).transpose()).position).norm();
      REQUIRE(r(row) == Approx(w * (dist - d.value(i, 0))).margin(1e-9));
    }
    row += measurement_rows(static_cast<MeasurementKind>(d.kind[i]));
  }
}

TEST_CASE("identification: the Jacobian against finite differences", "[identification]") {
  for (const std::string name : {"orthoglide", "linear_delta"}) {
    const Machine m = Machine::create(name);
    const MeasurementSet d = measure(RealMachine(m, random_errors(4, 0.1, 1e-3)), m);
    const Vec60 e = random_errors(5, 0.05, 5e-4);
    Vec9 nu;
    nu << 0.3, -0.2, 0.1, 1e-3, -2e-3, 5e-4, 0.05, 1e-3, -2e-3;
    Eigen::VectorXd r;
    RowMatrix K;
    calibration_residuals(RealMachine(m, e), d, nu, &r, &K);
    REQUIRE(K.rows() == d.rows());
    REQUIRE(K.cols() == kNumRaw + kNumNuisance);
    const double h = 1e-6;
    for (int k = 0; k < kNumRaw + kNumNuisance; ++k) {
      Vec60 ep = e, em = e;
      Vec9 np = nu, nm = nu;
      if (k < kNumRaw) {
        ep[k] += h;
        em[k] -= h;
      } else {
        np[k - kNumRaw] += h;
        nm[k - kNumRaw] -= h;
      }
      Eigen::VectorXd rp, rm;
      calibration_residuals(RealMachine(m, ep), d, np, &rp, nullptr);
      calibration_residuals(RealMachine(m, em), d, nm, &rm, nullptr);
      const Eigen::VectorXd fd = (rp - rm) / (2 * h);
      INFO(name << " column " << k);
      REQUIRE((K.col(k) - fd).cwiseAbs().maxCoeff() < 1e-4 * (1 + fd.cwiseAbs().maxCoeff()));
    }
  }
}

TEST_CASE("identification: bad measurements are refused, naming the entry", "[identification]") {
  const Machine m = Machine::create("linear_delta");
  const RealMachine real(m, Vec60::Zero());
  const MeasurementSet good = measure(real, m);
  auto refused = [&](MeasurementSet d, const std::string& what) {
    try {
      calibration_residuals(real, d, Vec9::Zero(), nullptr, nullptr);
    } catch (const InvalidArgument& e) {
      INFO(e.what());
      REQUIRE(std::string(e.what()).find(what) != std::string::npos);
      return;
    }
    FAIL("accepted: " << what);
  };
  MeasurementSet d = good;
  d.kind[2] = 7;
  refused(d, "measurement 2: kind");
  d = good;
  d.sigma(1) = 0;
  refused(d, "measurement 1: sigma");
  d = good;
  d.sigma_angle(1) = -1;
  refused(d, "sigma_angle");
  d = good;
  d.value(3, 0) = -1;
  refused(d, "a distance must be >= 0");
  d = good;
  d.rho(0, 0) = std::nan("");
  refused(d, "rho must be finite");
  d = good;
  d.rho(0, 0) = 1e6;
  refused(d, "measurement 0 (commanded rho");
  d = good;
  d.sigma.resize(3);
  refused(d, "one row per measurement");
  Vec9 bad = Vec9::Zero();
  bad(4) = std::nan("");
  REQUIRE_THROWS_AS(calibration_residuals(real, good, bad, nullptr, nullptr), InvalidArgument);
}
