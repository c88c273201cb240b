// Micro-benchmark of pkmsens::monte_carlo on a machine (not a test): the exact model per sample,
// the linear paths at the same pose, and the fixed cost of a call (n = 1 and n = 1000) and of a
// batch of poses against one pose with as many samples. CPU time of the calling thread (one
// thread), interleaved rounds, min and median. Usage: bench_machine_mc [rounds = 5] [name filter]
#include <pkmsens/machine.hpp>
#include <pkmsens/monte_carlo.hpp>
#include <pkmsens/tolerance.hpp>

#include <cstdio>
#include <cstdlib>
#include <random>

#include "bench_timer.hpp"

using namespace pkmsens;

int main(int argc, char** argv) {
  const int rounds = argc > 1 ? std::atoi(argv[1]) : 5;
  const Machine m = Machine::create("orthoglide");
  const Tolerances tol = Tolerances::by_kind(0.05, 0.03 * 3.14159265358979323846 / 180);
  const Vec3 q2(0, 0, 0);
  volatile double sink = 0;
  auto opts = [](std::uint64_t n, ErrorModel model, bool shortcut) {
    MonteCarloOptions o;
    o.n = n;
    o.seed = 1;
    o.threads = 1;
    o.model = model;
    o.gaussian_shortcut = shortcut;
    o.position = 0.3;
    o.orientation = 0.004;
    return o;
  };
  std::mt19937_64 gen(3);
  std::uniform_real_distribution<double> u(-60, 60);
  std::vector<Vec3> poses(200);
  for (auto& p : poses) p = Vec3(u(gen), u(gen), u(gen));
  std::vector<bench::Case> cases;
  const std::uint64_t nex = 50000, n6 = 2000000, n60 = 500000;
  cases.push_back({"monte_carlo exact, per sample",
                   [&] { sink = sink + monte_carlo(m, q2, tol, opts(nex, ErrorModel::exact, true)).position.mean; },
                   double(nex)});
  cases.push_back({"monte_carlo linear 60 draws, per sample",
                   [&] { sink = sink + monte_carlo(m, q2, tol, opts(n60, ErrorModel::linear, false)).position.mean; },
                   double(n60)});
  cases.push_back({"monte_carlo 6-D Gaussian, per sample",
                   [&] { sink = sink + monte_carlo(m, q2, tol, opts(n6, ErrorModel::linear, true)).position.mean; },
                   double(n6)});
  cases.push_back({"monte_carlo 6-D Gaussian n=1, per call",
                   [&] {
                     for (int k = 0; k < 100; ++k)
                       sink = sink + monte_carlo(m, q2, tol, opts(1, ErrorModel::linear, true)).position.mean;
                   },
                   100.0});
  cases.push_back({"monte_carlo 6-D Gaussian n=1000, per call",
                   [&] {
                     for (int k = 0; k < 100; ++k)
                       sink = sink + monte_carlo(m, q2, tol, opts(1000, ErrorModel::linear, true)).position.mean;
                   },
                   100.0});
  cases.push_back({"200 poses x 1000 samples, per sample",
                   [&] {
                     for (const auto& p : poses)
                       sink = sink + monte_carlo(m, p, tol, opts(1000, ErrorModel::linear, true)).position.mean;
                   },
                   200.0 * 1000});
  cases.push_back({"200 poses x 1000 samples, batch API, per sample",
                   [&] {
                     const auto r = monte_carlo(m, poses, tol, opts(1000, ErrorModel::linear, true));
                     sink = sink + r.back().position.mean;
                   },
                   200.0 * 1000});
  const std::vector<Vec3> at_q2(200, q2);
  cases.push_back({"200 x Q2 x 1000 samples, batch API, per sample",
                   [&] {
                     const auto r = monte_carlo(m, at_q2, tol, opts(1000, ErrorModel::linear, true));
                     sink = sink + r.back().position.mean;
                   },
                   200.0 * 1000});
  if (argc > 2) {  // only the cases whose name contains argv[2] (e.g. for a profile)
    std::vector<bench::Case> keep;
    for (auto& c : cases)
      if (c.name.find(argv[2]) != std::string::npos) keep.push_back(c);
    bench::run_interleaved(keep, rounds);
    for (const auto& c : keep)
      std::printf("%-44s %10.2f / %10.2f ns\n", c.name.c_str(), c.min() * 1e9, c.median() * 1e9);
    return 0;
  }
  bench::run_interleaved(cases, rounds);
  std::printf("CPU time, one thread, %d interleaved rounds (min / median)\n", rounds);
  for (const auto& c : cases)
    std::printf("%-44s %10.2f / %10.2f ns\n", c.name.c_str(), c.min() * 1e9, c.median() * 1e9);
  std::printf("n=1000 call beyond its samples: %.1f us\n", (cases[4].min() - 1000 * cases[2].min()) * 1e6);
  std::printf("batch of poses / one pose per sample: x%.2f\n", cases[5].min() / cases[2].min());
  return 0;
}
