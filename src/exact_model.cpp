// The exact model of the Monte Carlo (detail/exact_model.hpp): lanes first, the scalar path for
// what the lanes give back.
#include "detail/exact_model.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "detail/exact_lanes.hpp"
#include "detail/linear_algebra.hpp"
#include "detail/simd.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/rotation.hpp>

namespace pkmsens {
namespace detail {

namespace {

// Per-thread scratch (reused across calls): raw errors, starts, lane outputs and status.
struct Scratch {
  std::vector<double> E, start, lanes;
  std::vector<unsigned char> status;
};

// PKMSENS_EXACT_LANES=0 turns the lanes off (every sample on the scalar path): for benchmarks
// that compare the two, like PKMSENS_SIMD for the dispatch targets.
bool lanes_enabled() {
  static const bool on = [] {
    const char* env = std::getenv("PKMSENS_EXACT_LANES");
    return env == nullptr || std::string(env) != "0";
  }();
  return on;
}

Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

}  // namespace

ExactModel::ExactModel(const Machine& machine, const Vec3& p, const Vec3& rho, const Mat6X& X, const ErrorSpec& spec,
                       bool lanes)
    : machine_(machine), p_(p), rho_(rho), spec_(spec), drawer_(spec) {
  if (X.cols() != kNumRaw || spec.size() != kNumRaw)
    throw InvalidArgument("the exact model needs the 6 x 60 raw error map and 60 raw tolerances, got " +
                          std::to_string(X.cols()) + " columns and " + std::to_string(spec.size()) + " tolerances");
  if (!X.allFinite()) throw InvalidArgument("the exact model's raw error map must be finite");
  X_ = X;
  lane_index_ = lanes && lanes_enabled() && machine.dims().size() <= static_cast<std::size_t>(kMaxLaneDims)
                    ? lane_machine_index(&machine.code())
                    : -1;
  // The scalars of Machine::pose_error's tests, from the machine itself.
  tolerance_ = machine.newton_tolerance(p, NewtonOptions{}.tolerance);
  lever_ = machine.newton_lever(p, rho);
}

std::uint64_t ExactModel::lane_samples() const { return lane_count_.load(std::memory_order_relaxed); }

std::uint64_t ExactModel::scalar_samples() const { return scalar_count_.load(std::memory_order_relaxed); }

void ExactModel::evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                          unsigned char* ok) const {
  if (count <= 0) return;
  Scratch& s = scratch();
  if (s.lanes.size() < 6 * static_cast<std::size_t>(count)) s.lanes.resize(6 * static_cast<std::size_t>(count));
  solve(seed, first, count, s.lanes.data(), ok, nullptr, nullptr);
  for (int j = 0; j < count; ++j)
    if (ok[j]) out.col(j) = Eigen::Map<const Vec6>(s.lanes.data() + 6 * j);
}

bool ExactModel::evaluate_norms(std::uint64_t seed, std::uint64_t first, int count, double* out, unsigned char* ok,
                                double* a, double* o) const {
  if (count <= 0) return true;
  Scratch& s = scratch();
  if (out == nullptr) {
    if (s.lanes.size() < 6 * static_cast<std::size_t>(count)) s.lanes.resize(6 * static_cast<std::size_t>(count));
    out = s.lanes.data();
  }
  solve(seed, first, count, out, ok, a, o);
  return true;
}

void ExactModel::solve(std::uint64_t seed, std::uint64_t first, int count, double* lanes, unsigned char* ok, double* a,
                       double* o) const {
  const std::size_t n = static_cast<std::size_t>(count);
  const std::size_t ld = n + 12;  // row stride off powers of two (see LinearModel)
  Scratch& s = scratch();
  if (s.E.size() < kNumRaw * ld) s.E.resize(kNumRaw * ld);
  if (s.start.size() < 6 * ld) s.start.resize(6 * ld);
  if (s.status.size() < n) s.status.resize(n);
  double* E = s.E.data();
  drawer_.draw_strided(seed, first, count, E, 1, static_cast<Eigen::Index>(ld));
  // Newton starts from the linear prediction X e (docs/math.md#exact-model).
  linear6_rows_simd(X_.data(), kNumRaw, E, ld, n, s.start.data(), ld);  // parameter-major, like E
  std::fill(s.status.begin(), s.status.begin() + static_cast<std::ptrdiff_t>(n), static_cast<unsigned char>(0));
  const NewtonOptions defaults;
  if (lane_index_ >= 0) {
    ExactLaneProblem pr;
    pr.p = p_.data();
    pr.rho = rho_.data();
    pr.dims = machine_.dims().data();
    pr.num_dims = static_cast<int>(machine_.dims().size());
    pr.tolerance = tolerance_;
    pr.lever = lever_;
    pr.bar_length = machine_.bar_length();
    pr.max_iterations = defaults.max_iterations;
    pr.count = n;
    pr.E = E;
    pr.ldE = ld;
    pr.start = s.start.data();
    pr.out = lanes;
    pr.status = s.status.data();
    pr.norm_a = a;
    pr.norm_o = o;
    pr.norm3 = [](const double* x) { return norm3(x); };
    pr.nominal_chord = spec_.stream == 2;
    exact_lanes_simd(lane_index_, pr);
  }
  NewtonOptions newton;
  newton.check_conditioning = false;         // the caller's error map has checked the pose's conditioning
  newton.nominal_chord = spec_.stream == 2;  // the lanes' Newton
  std::uint64_t n_lanes = 0, n_scalar = 0;
  for (std::size_t j = 0; j < n; ++j) {
    if (s.status[j]) {
      ok[j] = 1;
      ++n_lanes;
      continue;
    }
    ++n_scalar;
    Vec60 e;
    for (int k = 0; k < kNumRaw; ++k) e[k] = E[static_cast<std::size_t>(k) * ld + j];
    for (int r = 0; r < 6; ++r) newton.start[r] = s.start[static_cast<std::size_t>(r) * ld + j];
    try {
      const PoseError r = machine_.pose_error(p_, rho_, e, newton);
      double* x = lanes + 6 * j;
      for (int i = 0; i < 3; ++i) {
        x[i] = r.dp[i];
        x[3 + i] = r.theta[i];
      }
      if (a != nullptr) {
        a[j] = norm3(x);
        o[j] = norm3(x + 3);
      }
      ok[j] = 1;
    } catch (const NotConverged&) {
      ok[j] = 0;
    } catch (const SingularPose&) {
      ok[j] = 0;
    }
  }
  lane_count_.fetch_add(n_lanes, std::memory_order_relaxed);
  scalar_count_.fetch_add(n_scalar, std::memory_order_relaxed);
}

}  // namespace detail
}  // namespace pkmsens
