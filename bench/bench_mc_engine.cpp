// Micro-benchmark of the Monte Carlo engine (not a test). Prints samples/s for
//   - bare draw_errors_block (m = 60 normal raw errors), single thread,
//   - LinearModel::evaluate alone (m = 60, draws + 6 x 60 GEMM), single thread,
//   - run_monte_carlo with GaussianModel (6 normals/sample) and LinearModel (m = 60),
//     with 1 and 2 threads (full engine: norms, histograms, moments).
// Build: g++ -std=c++17 -O2 -pthread -I include -I /usr/include/eigen3 src/monte_carlo*.cpp
//        bench/bench_mc_engine.cpp -o build-h2/bench_mc && build-h2/bench_mc [n]
#include <pkmsens/detail/random.hpp>
#include <pkmsens/monte_carlo.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <time.h>

using namespace pkmsens;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double process_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// Best wall time of reps runs; cpu = process CPU time of that run. On a shared (loaded)
// machine, n / cpu is the rate per busy core, which the wall time hides.
double last_cpu = 0;
template <class F>
double best_of(int reps, F&& f) {
  double best = 1e300;
  for (int r = 0; r < reps; ++r) {
    const double c0 = process_cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const double w = seconds_since(t0);
    if (w < best) {
      best = w;
      last_cpu = process_cpu_seconds() - c0;
    }
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  const std::uint64_t n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 4000000;
  const int m = 60;
  std::mt19937_64 gen(7);
  std::normal_distribution<double> nd;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, m);
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < m; ++k) J(i, k) = nd(gen);
  ErrorSpec spec;
  spec.tolerance = Eigen::VectorXd::Constant(m, 0.01);
  ErrorSpec spec_u = spec;
  spec_u.distribution = Distribution::uniform;
  ErrorSpec spec_t = spec;
  spec_t.distribution = Distribution::truncnormal;

  const int block = kEvalBlock;
  Eigen::MatrixXd E(m, block);
  pkmsens::Mat6X out(6, block);
  std::vector<unsigned char> ok(block);
  volatile double sink = 0;
  const std::uint64_t nb = n / 4;

  auto bench_draw = [&](const ErrorSpec& s, const char* name) {
    const double t = best_of(3, [&] {
      for (std::uint64_t i = 0; i < nb; i += block) draw_errors_block(s, 1, i, E);
      sink = sink + E(0, 0);
    });
    std::printf("draw_errors_block %-12s m=%d, 1 thread: %8.3f M samples/s (%.3f per CPU-s)\n", name, m, nb / t / 1e6,
                nb / last_cpu / 1e6);
    return nb / t;
  };
  const double draw_rate = bench_draw(spec, "normal");
  bench_draw(spec_u, "uniform");
  bench_draw(spec_t, "truncnormal");
  {
    Eigen::MatrixXd Z(6, block);
    const double t = best_of(3, [&] {
      for (std::uint64_t i = 0; i < nb; i += block) draw_normals_block(6, 1, i, Z);
      sink = sink + Z(0, 0);
    });
    std::printf("draw_normals_block k=6, 1 thread:            %8.3f M samples/s (%.3f per CPU-s)\n", nb / t / 1e6,
                nb / last_cpu / 1e6);
  }
  const LinearModel lin(J, spec);
  {
    const double t = best_of(3, [&] {
      for (std::uint64_t i = 0; i < nb; i += block) lin.evaluate(1, i, block, out, ok.data());
      sink = sink + out(0, 0);
    });
    std::printf("LinearModel::evaluate m=%d, 1 thread:        %8.3f M samples/s (%.3f per CPU-s; %.2fx the bare draw time)\n",
                m, nb / t / 1e6, nb / last_cpu / 1e6, draw_rate / (nb / t));
  }
  const GaussianModel gau(J, spec);
  MonteCarloOptions o;
  o.n = n;
  o.seed = 3;
  o.histogram_range[0] = 5 * std::sqrt(gau.covariance().topLeftCorner<3, 3>().trace());
  o.histogram_range[1] = 5 * std::sqrt(gau.covariance().bottomRightCorner<3, 3>().trace());
  o.position = 0.5 * o.histogram_range[0];
  o.orientation = 0.5 * o.histogram_range[1];
  for (int threads : {1, 2}) {
    o.threads = threads;
    const double tg = best_of(3, [&] { sink = sink + run_monte_carlo(gau, o).position.mean; });
    std::printf("run_monte_carlo GaussianModel, %d thread(s):  %8.3f M samples/s (%.3f per CPU-s)\n", threads,
                n / tg / 1e6, n / last_cpu / 1e6);
    const std::uint64_t nl = n / 4;
    MonteCarloOptions ol = o;
    ol.n = nl;
    const double tl = best_of(3, [&] { sink = sink + run_monte_carlo(lin, ol).position.mean; });
    std::printf("run_monte_carlo LinearModel m=%d, %d thread(s): %8.3f M samples/s (%.3f per CPU-s)\n", m, threads,
                nl / tl / 1e6, nl / last_cpu / 1e6);
  }
  {
    MonteCarloOptions ob = o;
    ob.n = nb;
    for (int threads : {1, 2}) {
      ob.threads = threads;
      // the bare draw through the engine (FunctionModel that only copies 6 raw errors)
      const FunctionModel fm(spec, [](const double* e, double* o6) {
        for (int r = 0; r < 6; ++r) o6[r] = e[r];
        return true;
      });
      const double tf = best_of(3, [&] { sink = sink + run_monte_carlo(fm, ob).position.mean; });
      std::printf("run_monte_carlo FunctionModel(copy) m=%d, %d thread(s): %8.3f M samples/s (%.3f per CPU-s)\n", m,
                  threads, nb / tf / 1e6, nb / last_cpu / 1e6);
    }
  }
  return 0;
}
