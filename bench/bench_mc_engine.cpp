// Micro-benchmark of the Monte Carlo engine (not a test). Prints samples/s for
//   - bare draw_errors_block (m = 60 normal raw errors), single thread,
//   - LinearModel::evaluate alone (m = 60, draws + 6 x 60 GEMM), single thread,
//   - run_monte_carlo with GaussianModel (6 normals/sample) and LinearModel (m = 60),
//     with 1 and 2 threads (full engine: norms, histograms, moments).
// CPU time (thread, or process for the engine runs), interleaved rounds, min and median.
// Usage: bench_mc_engine [n = 2e6] [rounds = 5]
#include "detail/random.hpp"
#include <pkmsens/monte_carlo.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "bench_timer.hpp"

using namespace pkmsens;

int main(int argc, char** argv) {
  const std::uint64_t n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 2000000;
  const int rounds = argc > 2 ? std::atoi(argv[2]) : 5;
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
  std::vector<bench::Case> cases;
  auto draw = [&](const ErrorSpec& s) {
    return [&, s] {
      for (std::uint64_t i = 0; i < nb; i += block) draw_errors_block(s, 1, i, E);
      sink = sink + E(0, 0);
    };
  };
  cases.push_back({"draw_errors_block normal m=60", draw(spec), double(nb)});
  cases.push_back({"draw_errors_block uniform m=60", draw(spec_u), double(nb)});
  cases.push_back({"draw_errors_block truncnormal m=60", draw(spec_t), double(nb)});
  Eigen::MatrixXd Z(6, block);
  cases.push_back({"draw_normals_block k=6",
                   [&] {
                     for (std::uint64_t i = 0; i < n; i += block) draw_normals_block(6, 1, i, Z);
                     sink = sink + Z(0, 0);
                   },
                   double(n)});
  const LinearModel lin(J, spec);
  cases.push_back({"LinearModel::evaluate m=60",
                   [&] {
                     for (std::uint64_t i = 0; i < nb; i += block) lin.evaluate(1, i, block, out, ok.data());
                     sink = sink + out(0, 0);
                   },
                   double(nb)});
  const GaussianModel gau(J, spec);
  cases.push_back({"GaussianModel::evaluate",
                   [&] {
                     for (std::uint64_t i = 0; i < n; i += block) gau.evaluate(1, i, block, out, ok.data());
                     sink = sink + out(0, 0);
                   },
                   double(n)});
  MonteCarloOptions o;
  o.n = n;
  o.seed = 3;
  o.histogram_range[0] = 5 * std::sqrt(gau.covariance().topLeftCorner<3, 3>().trace());
  o.histogram_range[1] = 5 * std::sqrt(gau.covariance().bottomRightCorner<3, 3>().trace());
  o.position = 0.5 * o.histogram_range[0];
  o.orientation = 0.5 * o.histogram_range[1];
  const FunctionModel fm(spec, [](const double* e, double* o6) {
    for (int r = 0; r < 6; ++r) o6[r] = e[r];
    return true;
  });
  for (int threads : {1, 2}) {
    MonteCarloOptions og = o, ol = o;
    og.threads = ol.threads = threads;
    ol.n = nb;
    const std::string t = ", " + std::to_string(threads) + " thread(s)";
    cases.push_back({"run_monte_carlo GaussianModel" + t,
                     [&sink, &gau, og] { sink = sink + run_monte_carlo(gau, og).position.mean; }, double(n), true});
    cases.push_back({"run_monte_carlo LinearModel m=60" + t,
                     [&sink, &lin, ol] { sink = sink + run_monte_carlo(lin, ol).position.mean; }, double(nb), true});
    cases.push_back({"run_monte_carlo FunctionModel(copy) m=60" + t,
                     [&sink, &fm, ol] { sink = sink + run_monte_carlo(fm, ol).position.mean; }, double(nb), true});
  }
  bench::run_interleaved(cases, rounds);
  std::printf("CPU time per sample, %d interleaved rounds (min / median); M samples per CPU-second from the min\n",
              rounds);
  for (const auto& c : cases)
    std::printf("%-52s %9.2f / %9.2f ns  %8.3f M samples/s\n", c.name.c_str(), c.min() * 1e9, c.median() * 1e9,
                1e-6 / c.min());
  const double bare = cases[0].min(), linear = cases[4].min();
  std::printf("run_monte_carlo GaussianModel costs %.1f ns/sample beyond GaussianModel::evaluate\n",
              (cases[6].min() - cases[5].min()) * 1e9);
  std::printf("LinearModel::evaluate costs %.2fx the bare draw of its 60 normals\n", linear / bare);
  return 0;
}
