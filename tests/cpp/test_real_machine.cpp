// Tests of pkmsens::RealMachine and the calibration residuals against independent computations:
// central finite differences of the exact model (the real machine's pose), the compensation
// round trip, the left Jacobian of SO(3) by finite differences of Rodrigues' formula.
#include <catch2/catch.hpp>

#include <random>

#include <pkmsens/errors.hpp>
#include <pkmsens/identification.hpp>
#include <pkmsens/real_machine.hpp>
#include <pkmsens/rotation.hpp>

namespace {

using namespace pkmsens;

Vec60 random_errors(std::mt19937& gen, double length, double angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec60 e;
  for (int k = 0; k < kNumRaw; ++k) {
    const int j = k % kRawPerLeg;
    const bool is_angle = (j >= raw::dthA && j < raw::dthA + 3) || (j >= raw::dthB && j < raw::dthB + 3) ||
                          (j >= raw::dthC && j < raw::dthC + 3);
    e(k) = n(gen) * (is_angle ? angle : length);
  }
  return e;
}

}  // namespace

TEST_CASE("RealMachine: exact Jacobian equals finite differences away from zero error", "[calibration]") {
  std::mt19937 gen(7);
  for (const char* name : {"orthoglide", "linear_delta"}) {
    const Machine m = Machine::create(name);
    const Vec60 e = random_errors(gen, 0.3, 0.005);
    const RealMachine real(m, e);
    const Vec3 p = std::string(name) == "orthoglide" ? Vec3(30, -20, 50) : Vec3(40, -30, 60);
    const Vec3 rho = m.inverse_kinematics(p);
    Mat6x60 J;
    Mat3 Jr;
    real.jacobian(rho, &J, &Jr);
    const double h = 1e-6;
    for (int k = 0; k < kNumRaw; ++k) {
      Vec60 ep = e, em = e;
      ep(k) += h;
      em(k) -= h;
      const RealPose a = RealMachine(m, ep).pose(rho), b = RealMachine(m, em).pose(rho);
      Vec6 fd;
      fd << (a.position - b.position) / (2 * h), (a.theta - b.theta) / (2 * h);
      CHECK((J.col(k) - fd).cwiseAbs().maxCoeff() < 1e-5 * std::max(1.0, fd.cwiseAbs().maxCoeff()));
    }
    for (int i = 0; i < 3; ++i) {
      Vec3 rp = rho, rm = rho;
      rp(i) += h;
      rm(i) -= h;
      const Vec3 fd = (real.forward_kinematics(rp) - real.forward_kinematics(rm)) / (2 * h);
      CHECK((Jr.col(i) - fd).cwiseAbs().maxCoeff() < 1e-6);
    }
  }
}

TEST_CASE("RealMachine: compensation round trip and bad input", "[calibration]") {
  std::mt19937 gen(8);
  const Machine m = Machine::create("orthoglide");
  const RealMachine real(m, random_errors(gen, 0.2, 0.003));
  for (const Vec3& p : {Vec3(0, 0, 0), Vec3(-60, 100, 20), Vec3(120, 120, 120)}) {
    const Vec3 rho = real.inverse_kinematics(p);
    CHECK((real.forward_kinematics(rho) - p).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((rho - m.inverse_kinematics(p)).cwiseAbs().maxCoeff() > 1e-3);
  }
  CHECK_THROWS_AS(real.inverse_kinematics(Vec3(1000, 0, 0)), InvalidArgument);
  Vec60 bad = Vec60::Zero();
  bad(3) = NAN;
  CHECK_THROWS_AS(RealMachine(m, bad), InvalidArgument);
}

TEST_CASE("SO(3) left Jacobian and its inverse", "[calibration]") {
  const Vec3 theta(0.3, -0.2, 0.5);
  const Mat3 R = rotation_from_vector(theta);
  const double h = 1e-7;
  Mat3 fd;
  for (int k = 0; k < 3; ++k) {
    const Vec3 d = Vec3::Unit(k) * h;
    fd.col(k) = rotation_to_vector(rotation_from_vector(theta + d) * R.transpose()) / h;
  }
  CHECK((so3_left_jacobian(theta) - fd).cwiseAbs().maxCoeff() < 1e-6);
  CHECK((so3_left_jacobian_inverse(theta) * so3_left_jacobian(theta) - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((so3_left_jacobian_inverse(Vec3(1e-4, 0, 0)) * so3_left_jacobian(Vec3(1e-4, 0, 0)) - Mat3::Identity())
            .cwiseAbs().maxCoeff() < 1e-14);
}

TEST_CASE("calibration_residuals: validated measurements", "[calibration]") {
  const Machine m = Machine::create("orthoglide");
  const RealMachine real(m, Vec60::Zero());
  MeasurementSet s;
  s.kind = {0};
  s.rho = RowMatrixX3::Constant(1, 3, 100.0);
  s.rho_b = RowMatrixX3::Zero(1, 3);
  s.value = RowMatrixX6::Zero(1, 6);
  s.sigma = VecX::Constant(1, -1.0);
  s.sigma_angle = VecX::Constant(1, 1.0);
  VecX r;
  CHECK_THROWS_AS(calibration_residuals(real, s, Vec9::Zero(), &r, nullptr), InvalidArgument);
  s.sigma(0) = 0.01;
  calibration_residuals(real, s, Vec9::Zero(), &r, nullptr);
  CHECK((r * 0.01 - (m.forward_kinematics(Vec3::Constant(100.0)))).cwiseAbs().maxCoeff() < 1e-9);
}
