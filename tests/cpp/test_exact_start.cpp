// The exact model started from the linear prediction X e (as the Monte Carlo does) converges to
// the same pose error as Newton started from the nominal pose, in fewer iterations.
#include "catch.hpp"

#include <random>

#include "pkmsens/machine.hpp"
#include "pkmsens/parameters.hpp"

using namespace pkmsens;

TEST_CASE("Exact model: Newton from the linear prediction gives the same result in fewer steps", "[exact]") {
  const Machine m = Machine::create("orthoglide");
  std::mt19937_64 gen(21);
  std::normal_distribution<double> nd;
  const Vec3 poses[2] = {Vec3(126.79, 126.79, 126.79), Vec3(-20, 40, 10)};
  for (const Vec3& p : poses) {
    const Vec3 rho = m.inverse_kinematics(p);
    const Mat6x60 X = m.raw_jacobian(p);
    int it_nominal = 0, it_linear = 0;
    for (int s = 0; s < 200; ++s) {
      Vec60 e;
      for (int k = 0; k < 60; ++k) e[k] = nd(gen) * (raw_parameter_is_angle(k) ? 1e-4 : 0.05) * (1 + s % 3);
      NewtonOptions a, b;
      b.start = X * e;
      const PoseError ra = m.pose_error(p, rho, e, a);
      const PoseError rb = m.pose_error(p, rho, e, b);
      REQUIRE((ra.dp - rb.dp).cwiseAbs().maxCoeff() < 1e-11);
      REQUIRE((ra.theta - rb.theta).cwiseAbs().maxCoeff() < 1e-13);
      it_nominal += ra.iterations;
      it_linear += rb.iterations;
    }
    INFO("iterations: nominal start " << it_nominal / 200.0 << ", linear start " << it_linear / 200.0);
    CHECK(it_linear < it_nominal);
  }
  NewtonOptions bad;
  bad.start[0] = NAN;
  Vec60 zero = Vec60::Zero();
  CHECK_THROWS(m.pose_error(poses[0], zero, bad));
}
