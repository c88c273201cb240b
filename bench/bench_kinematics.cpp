// C + J_raw + J_theta_raw per pose in C++: at one pose (repeated) and over a batch of 1e5
// random poses of C_u. Prints nanoseconds per pose; bench/bench_foundation.py compares them
// with the numpy baseline in the same run.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <pkmsens/pkmsens.hpp>

using Clock = std::chrono::steady_clock;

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
  double best_one = 1e300, best_batch = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    const pkmsens::Vec3 q = poses[0];
    auto t0 = Clock::now();
    for (int i = 0; i < n; ++i) eval(q);
    auto t1 = Clock::now();
    for (int i = 0; i < n; ++i) eval(poses[i]);
    auto t2 = Clock::now();
    best_one = std::min(best_one, std::chrono::duration<double, std::nano>(t1 - t0).count() / n);
    best_batch = std::min(best_batch, std::chrono::duration<double, std::nano>(t2 - t1).count() / n);
  }
  std::printf("{\"one_pose_ns\": %.1f, \"batch_ns_per_pose\": %.1f, \"n\": %d, \"checksum\": %.6g}\n",
              best_one, best_batch, n, sink);
  return 0;
}
