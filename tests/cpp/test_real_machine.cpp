// pkmsens/real_machine.hpp: the real machine (the exact model at given raw errors) against the
// nominal machine at zero errors, its own forward kinematics (inverse kinematics round trip), and
// central finite differences of its pose for the exact Jacobians; the SO(3) Jacobians against
// finite differences of the rotation vector.
#include "catch.hpp"
#include "random_errors.hpp"

#include <cmath>
#include <random>
#include <string>

#include <pkmsens/pkmsens.hpp>

using namespace pkmsens;
using pkmsens_test::random_errors;

TEST_CASE("real machine: zero errors is the nominal machine", "[real_machine]") {
  for (const std::string name : {"orthoglide", "linear_delta"}) {
    const Machine m = Machine::create(name);
    const RealMachine real(m, Vec60::Zero());
    for (const NamedPoint& q : m.points()) {
      INFO(name << " " << q.name);
      const Vec3 P(q.xyz[0], q.xyz[1], q.xyz[2]);
      const Vec3 rho = m.inverse_kinematics(P);
      const RealPose x = real.pose(rho);
      REQUIRE((x.position - m.forward_kinematics(rho)).norm() < 1e-9);
      REQUIRE(x.theta.norm() < 1e-12);
      REQUIRE((real.inverse_kinematics(P) - rho).norm() < 1e-9);
    }
  }
}

TEST_CASE("real machine: compensation round trip and exact Jacobians", "[real_machine]") {
  for (const std::string name : {"orthoglide", "linear_delta"}) {
    const Machine m = Machine::create(name);
    const Vec60 e = random_errors(7, 0.05, 5e-4);
    const RealMachine real(m, e);
    const NamedPoint& q = m.points().front();
    const Vec3 p = 0.5 * Vec3(q.xyz[0], q.xyz[1], q.xyz[2]);
    const Vec3 rho = real.inverse_kinematics(p);
    INFO(name);
    REQUIRE((real.forward_kinematics(rho) - p).norm() < 1e-9);
    Mat6x60 dX;
    Mat3 dP_drho;
    const RealPose x = real.jacobian(rho, &dX, &dP_drho);
    REQUIRE((x.position - real.forward_kinematics(rho)).norm() < 1e-12);
    const double h = 1e-6;
    for (int k = 0; k < kNumRaw; ++k) {
      Vec60 ep = e, em = e;
      ep[k] += h;
      em[k] -= h;
      const RealPose a = RealMachine(m, ep).pose(rho), b = RealMachine(m, em).pose(rho);
      const Vec3 dp = (a.position - b.position) / (2 * h);
      const Vec3 dth = (a.theta - b.theta) / (2 * h);
      INFO("raw error " << raw_parameters()[k]);
      REQUIRE((dX.col(k).head<3>() - dp).norm() < 1e-5 * (1 + dp.norm()));
      REQUIRE((dX.col(k).tail<3>() - dth).norm() < 1e-5 * (1 + dth.norm()));
    }
    for (int j = 0; j < 3; ++j) {
      Vec3 rp = rho, rm = rho;
      rp[j] += h;
      rm[j] -= h;
      const Vec3 d = (real.forward_kinematics(rp) - real.forward_kinematics(rm)) / (2 * h);
      REQUIRE((dP_drho.col(j) - d).norm() < 1e-6 * (1 + d.norm()));
    }
    // jacobian_delta: the rotation rows for Rp <- Rot(delta) Rp, delta = J_l(theta) dtheta.
    Mat6x60 dD;
    real.jacobian_delta(rho, &dD);
    REQUIRE((dD.topRows<3>() - dX.topRows<3>()).cwiseAbs().maxCoeff() < 1e-12);
    REQUIRE((dD.bottomRows<3>() - so3_left_jacobian(x.theta) * dX.bottomRows<3>()).cwiseAbs().maxCoeff() < 1e-9);
  }
}

TEST_CASE("real machine: SO(3) left Jacobian and its inverse", "[real_machine][rotation]") {
  for (const Vec3& theta : {Vec3(0.0, 0.0, 0.0), Vec3(1e-5, -2e-5, 3e-5), Vec3(0.3, -0.2, 0.5), Vec3(1.0, 1.5, -0.7)}) {
    const Mat3 Jl = so3_left_jacobian(theta);
    INFO("theta = " << theta.transpose());
    REQUIRE((so3_left_jacobian_inverse(theta) * Jl - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-12);
    const Mat3 R = rotation_from_vector(theta);
    const double h = 1e-7;
    for (int j = 0; j < 3; ++j) {
      Vec3 tp = theta, tm = theta;
      tp[j] += h;
      tm[j] -= h;
      const Vec3 d = (rotation_to_vector(rotation_from_vector(tp) * R.transpose()) -
                      rotation_to_vector(rotation_from_vector(tm) * R.transpose())) /
                     (2 * h);
      REQUIRE((Jl.col(j) - d).norm() < 1e-7);
    }
  }
}

TEST_CASE("real machine: bad errors are refused", "[real_machine]") {
  const Machine m = Machine::create("orthoglide");
  Vec60 e = Vec60::Zero();
  e[3] = std::nan("");
  REQUIRE_THROWS_AS(RealMachine(m, e), InvalidArgument);
  e[3] = 2e6;
  REQUIRE_THROWS_AS(RealMachine(m, e), InvalidArgument);
}
