// Uses the installed library: the linkage sensitivity at Q2 and a Monte Carlo table at one pose,
// checked against independent facts (docs/math.md#linkage-method values at Q2; the closed-form probability).
#include <cmath>
#include <cstdio>
#include <cstring>

#include <pkmsens/pkmsens.hpp>
#include <pkmsens/version.hpp>

int main() {
  // The headers' version is the linked library's, and matches the version macros.
  char expected[32];
  std::snprintf(expected, sizeof expected, "%d.%d.%d", PKMSENS_VERSION_MAJOR, PKMSENS_VERSION_MINOR,
                PKMSENS_VERSION_PATCH);
  std::printf("pkmsens %s (headers %s)\n", pkmsens::version(), PKMSENS_VERSION_STRING);
  if (std::strcmp(pkmsens::version(), PKMSENS_VERSION_STRING) != 0 ||
      std::strcmp(expected, PKMSENS_VERSION_STRING) != 0) {
    std::printf("consumer: FAILED (version mismatch)\n");
    return 1;
  }
  const pkmsens::Machine m = pkmsens::Machine::create("orthoglide");
  const pkmsens::Vec3 q2(126.79, 126.79, 126.79);
  const pkmsens::Mat3x18 C = m.linkage_sensitivity(q2);
  const double px_L1 = C(0, 4), norm_L1 = C.col(4).norm();
  std::printf("Q2: dp_x/dL1 = %.4f, |dp/dL1| = %.4f\n", px_L1, norm_L1);
  bool ok = std::round(px_L1 * 1000) == 1837 && std::round(norm_L1 * 1000) == 2031;

  const auto spec = pkmsens::Tolerances::by_kind(0.05, 0.03 * M_PI / 180, pkmsens::Distribution::normal, 1.0);
  const double tp = 0.3, to = 0.25 * M_PI / 180;
  std::printf("%-4s %-28s %-28s\n", "pose", "P(|dp| <= 0.3 mm) MC / closed", "P(dtheta <= 0.25 deg) MC / closed");
  const pkmsens::Vec3 poses[3] = {pkmsens::Vec3::Constant(-73.21), pkmsens::Vec3::Zero(), q2};
  const char* names[3] = {"Q1", "O", "Q2"};
  for (int i = 0; i < 3; ++i) {
    pkmsens::MonteCarloOptions opt;
    opt.n = 400000;
    opt.seed = 1;
    opt.model = pkmsens::ErrorModel::linear;
    opt.position = tp;
    opt.orientation = to;
    const pkmsens::MonteCarloResult r = pkmsens::monte_carlo(m, poses[i], spec, opt);
    const auto closed = pkmsens::probability(m, poses[i], spec, tp, to);
    std::printf("%-4s %.4f +- %.4f / %.4f   %.4f +- %.4f / %.4f\n", names[i], r.p_position(), r.se_position(),
                closed.first, r.p_orientation(), r.se_orientation(), closed.second);
    ok = ok && std::abs(r.p_position() - closed.first) <= 4 * r.se_position() + 1e-6 &&
         std::abs(r.p_orientation() - closed.second) <= 4 * r.se_orientation() + 1e-6;
  }
  std::printf(ok ? "consumer: OK\n" : "consumer: FAILED\n");
  return ok ? 0 : 1;
}
