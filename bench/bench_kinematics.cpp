// C + J_raw + J_theta_raw per pose in C++: at one pose (repeated) and over a batch of 1e5
// random poses of C_u. Prints nanoseconds per pose; bench/bench_foundation.py compares them
// with the numpy baseline in the same run.
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <pkmsens/pkmsens.hpp>

#include "bench_timer.hpp"

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 100000;
  const pkmsens::Machine m = pkmsens::Machine::create("orthoglide");
  std::mt19937_64 gen(1);
  std::uniform_real_distribution<double> U(-73.21, 126.79);
  std::vector<pkmsens::Vec3> poses(n);
  for (auto& p : poses) p = pkmsens::Vec3(U(gen), U(gen), U(gen));

  double sink = 0;
  auto eval = [&](const pkmsens::Vec3& p) {
    const pkmsens::Mat3x18 C = m.linkage_sensitivity(p);
    const pkmsens::Mat6x60 X = m.raw_jacobian(p);  // rows: J_raw, J_theta_raw
    sink += C(0, 4) + X(0, 0) + X(5, 59);
  };
  // Thread CPU time, interleaved rounds (one pose repeated, then the batch), min and median.
  std::vector<bench::Case> cases;
  cases.push_back({"one",
                   [&] {
                     for (int i = 0; i < n; ++i) eval(poses[0]);
                   },
                   double(n)});
  cases.push_back({"batch",
                   [&] {
                     for (int i = 0; i < n; ++i) eval(poses[i]);
                   },
                   double(n)});
  bench::run_interleaved(cases, 5);
  std::printf(
      "{\"one_pose_ns\": %.1f, \"batch_ns_per_pose\": %.1f, \"one_pose_ns_median\": %.1f, "
      "\"batch_ns_per_pose_median\": %.1f, \"n\": %d, \"checksum\": %.6g}\n",
      cases[0].min() * 1e9, cases[1].min() * 1e9, cases[0].median() * 1e9, cases[1].median() * 1e9, n, sink);
  return 0;
}
