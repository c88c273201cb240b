// Monte Carlo of a machine at a pose (monte_carlo.hpp): chooses the sample model and the
// histogram ranges, then runs the engine (monte_carlo_engine.cpp).
#include <pkmsens/monte_carlo.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "detail/closed_form.hpp"
#include "detail/exact_model.hpp"
#include "detail/threads.hpp"
#include <pkmsens/checks.hpp>
#include <pkmsens/errors.hpp>
#include <pkmsens/worst_case.hpp>

namespace pkmsens {

ErrorModel parse_error_model(const std::string& name) {
  if (name == "linear") return ErrorModel::linear;
  if (name == "exact") return ErrorModel::exact;
  throw InvalidArgument("model must be one of 'linear', 'exact', got '" + name + "'");
}

std::string to_string(ErrorModel model) { return model == ErrorModel::linear ? "linear" : "exact"; }

namespace {

// The exact model solves for the pose itself, so it resolves pose errors only down to about
// 1e-16 of the pose's coordinates: a run whose position errors are below 1e-8 of the machine's
// size would report rounding noise, and is refused (the linear model is exact there to within
// (error / size)^2). The scale of the position errors is the largest contribution |X_ij| t_j
// of one parameter j.
void check_exact_scale(const Machine& machine, const Vec3& p, const Mat6X& X, const Tolerances& tolerances) {
  const VecX& t = tolerances.values();
  double scale = 0;
  for (Eigen::Index j = 0; j < X.cols(); ++j) scale = std::max(scale, X.col(j).head<3>().cwiseAbs().maxCoeff() * t[j]);
  const double size = std::max({p.cwiseAbs().maxCoeff(), machine.bar_length(), 1.0});
  if (scale > 0 && scale < 1e-8 * size)
    throw InvalidArgument("model='exact': the tolerances move the platform by at most " + detail::show(scale) +
                          " mm, below 1e-8 of the machine's size (" + detail::show(size) +
                          " mm), where the exact model resolves only rounding noise; use model='linear', "
                          "exact there to within (error / size)^2");
}

}  // namespace

MonteCarloResult monte_carlo(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                             MonteCarloOptions options) {
  const ErrorModel model = options.model;
  if (model == ErrorModel::exact && tolerances.parameters() != ParameterSet::raw)
    throw InvalidArgument("model='exact' needs parameters='raw': the exact model is driven by the 60 raw errors");
  const Vec3 rho = machine.checked_joints(p);
  const Mat6X X = tolerances.parameters() == ParameterSet::raw ? Mat6X(machine.raw_jacobian(p, rho))
                                                               : error_map(machine, p, tolerances.parameters());
  const bool normal = tolerances.distribution() == Distribution::normal;
  if (model == ErrorModel::exact) check_exact_scale(machine, p, X, tolerances);
  const double margin = model == ErrorModel::exact ? 1.25 : 1.0;
  double& position_range = options.histogram_range[0];
  double& orientation_range = options.histogram_range[1];
  if (position_range <= 0 || orientation_range <= 0) {
    double rp, ro;
    if (normal) {
      const VecX sigma = tolerances.sigma();
      rp = detail::gaussian_radius(detail::covariance(X.topRows<3>(), sigma));
      ro = detail::gaussian_radius(detail::covariance(X.bottomRows<3>(), sigma));
    } else {
      const WorstCase wc = worst_case(machine, p, tolerances);
      rp = wc.position * (1 + 1e-9);
      ro = wc.orientation * (1 + 1e-9);
    }
    // A zero map (nothing moves) still needs a valid histogram range, and a range below
    // kMinRange would make the bin widths (and the densities) overflow.
    constexpr double kMinRange = 1e-250;
    if (position_range <= 0) position_range = std::max(margin * rp, kMinRange);
    if (orientation_range <= 0) orientation_range = std::max(margin * ro, kMinRange);
  }
  ErrorSpec spec = tolerances.errors();
  if (options.stream != 0) {
    check_stream(options.stream, "MonteCarloOptions.stream");
    spec.stream = options.stream;
  }
  std::unique_ptr<SampleModel> sampler;
  if (model == ErrorModel::linear) {
    if (normal && options.gaussian_shortcut)
      sampler = std::make_unique<GaussianModel>(X, spec);
    else
      sampler = std::make_unique<LinearModel>(X, spec);
  } else {
    // Newton from the linear prediction X e, on SIMD lanes (docs/math.md#exact-model).
    sampler = std::make_unique<detail::ExactModel>(machine, p, rho, X, spec);
  }
  return run_monte_carlo(*sampler, options);
}

}  // namespace pkmsens

namespace pkmsens {

namespace {

// The error of pose k, of the same type, its message prefixed with "p[k]: ".
[[noreturn]] void rethrow_at_pose(std::size_t k) {
  const std::string at = "p[" + std::to_string(k) + "]: ";
  try {
    throw;
  } catch (const SingularPose& e) {
    throw SingularPose(at + e.what());
  } catch (const UnreachablePose& e) {
    throw UnreachablePose(at + e.what());
  } catch (const NotConverged& e) {
    throw NotConverged(at + e.what());
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(at + e.what());
  } catch (const Error& e) {
    throw Error(at + e.what());
  }
}

}  // namespace

std::vector<MonteCarloResult> monte_carlo(const Machine& machine, const std::vector<Vec3>& poses,
                                          const Tolerances& tolerances, MonteCarloOptions options) {
  std::vector<MonteCarloResult> results(poses.size());
  std::vector<char> ran(poses.size(), 0);
  monte_carlo(machine, poses, tolerances, std::move(options), [&](std::size_t k, MonteCarloResult&& r) {
    results[k] = std::move(r);
    ran[k] = 1;
  });
  for (std::size_t k = 0; k < poses.size(); ++k)
    if (!ran[k]) results[k].cancelled = true;  // not run: the batch was cancelled before it
  return results;
}

void monte_carlo(const Machine& machine, const std::vector<Vec3>& poses, const Tolerances& tolerances,
                 MonteCarloOptions options, const MonteCarloSink& sink) {
  if (poses.empty()) return;
  std::mutex sink_mu;  // one sink call at a time
  auto give = [&](std::size_t k, MonteCarloResult&& r) {
    std::lock_guard<std::mutex> lock(sink_mu);
    sink(k, std::move(r));
  };
  // The options are checked once, before any pose (an error there is not a pose's).
  {
    MonteCarloOptions check = options;
    for (double& r : check.histogram_range)
      if (r <= 0) r = 1;  // automatic ranges are chosen per pose
    detail::validate_monte_carlo_options(check);
  }
  int T = options.threads == 0 ? detail::default_thread_count() : options.threads;
  const std::function<bool(std::uint64_t, std::uint64_t)> progress = std::move(options.progress);
  options.progress = nullptr;
  const std::uint64_t total = options.n * static_cast<std::uint64_t>(poses.size());
  // Long runs use the threads inside each pose; short ones (one work unit) run a pose per
  // thread, each on one thread: the same results, as they never depend on the threads.
  const bool per_pose = options.n <= static_cast<std::uint64_t>(kChunkSize) && T > 1 && poses.size() > 1;
  if (!per_pose) {
    for (std::size_t k = 0; k < poses.size(); ++k) {
      if (progress) {
        const std::uint64_t offset = options.n * k;
        options.progress = [&progress, offset, total](std::uint64_t done, std::uint64_t) {
          return progress(offset + done, total);
        };
      }
      MonteCarloResult r;
      try {
        r = monte_carlo(machine, poses[k], tolerances, options);
      } catch (const Error&) {
        rethrow_at_pose(k);
      }
      const bool cancelled = r.cancelled;
      give(k, std::move(r));
      if (cancelled) break;
    }
    return;
  }
  options.threads = 1;
  T = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(T), poses.size()));
  detail::check_monte_carlo_working_memory(T, options.bins, options.keep_samples);  // a run per thread
  std::atomic<std::size_t> next{0};
  std::atomic<std::uint64_t> done{0};
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::exception_ptr error;
  std::size_t error_pose = 0;
  bool cancelled = false;
  // Runs pose k; false (and the stop flag set) if it or the sink threw: the lowest such pose is
  // reported.
  auto run_pose = [&](std::size_t k) {
    try {
      give(k, monte_carlo(machine, poses[k], tolerances, options));
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!error || k < error_pose) {
        error = std::current_exception();
        error_pose = k;
      }
      stop.store(true);
      return false;
    }
    done.fetch_add(options.n, std::memory_order_relaxed);
    return true;
  };
  auto worker = [&] {
    while (!stop.load(std::memory_order_relaxed)) {
      const std::size_t k = next.fetch_add(1);
      if (k >= poses.size() || !run_pose(k)) return;
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(T) - 1);
  try {
    for (int t = 1; t < T; ++t) pool.emplace_back(worker);
  } catch (const std::system_error& e) {
    stop.store(true);
    for (auto& th : pool) th.join();
    throw InvalidArgument("Monte Carlo batch: could not start thread " + std::to_string(pool.size() + 2) + " of " +
                          std::to_string(T) + " (" + e.what() + "); use fewer threads (MonteCarloOptions.threads)");
  } catch (...) {
    stop.store(true);
    for (auto& th : pool) th.join();
    throw;
  }
  // The calling thread works too, and reports progress between its poses.
  auto last = std::chrono::steady_clock::now();
  while (!stop.load(std::memory_order_relaxed)) {
    const std::size_t k = next.fetch_add(1);
    if (k >= poses.size() || !run_pose(k)) break;
    const auto now = std::chrono::steady_clock::now();
    if (progress && now - last >= std::chrono::milliseconds(100)) {
      last = now;
      bool go_on = true;
      try {
        go_on = progress(done.load(std::memory_order_relaxed), total);
      } catch (...) {
        stop.store(true);
        for (auto& th : pool) th.join();
        throw;
      }
      if (!go_on) {
        cancelled = true;
        stop.store(true);
      }
    }
  }
  for (auto& th : pool) th.join();
  if (error) {
    try {
      std::rethrow_exception(error);
    } catch (const Error&) {
      rethrow_at_pose(error_pose);
    }
  }
  if (progress && !cancelled) progress(done.load(), total);
}

namespace {
std::vector<Vec3> pose_list(const PoseBatch& poses) {
  std::vector<Vec3> list(static_cast<std::size_t>(poses.rows()));
  for (Eigen::Index k = 0; k < poses.rows(); ++k) list[static_cast<std::size_t>(k)] = poses.row(k).transpose();
  return list;
}
}  // namespace

std::vector<MonteCarloResult> monte_carlo(const Machine& machine, const PoseBatch& poses, const Tolerances& tolerances,
                                          MonteCarloOptions options) {
  return monte_carlo(machine, pose_list(poses), tolerances, std::move(options));
}

void monte_carlo(const Machine& machine, const PoseBatch& poses, const Tolerances& tolerances,
                 MonteCarloOptions options, const MonteCarloSink& sink) {
  monte_carlo(machine, pose_list(poses), tolerances, std::move(options), sink);
}

}  // namespace pkmsens
