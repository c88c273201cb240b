// Runtime dispatch of the random-draw kernels: see src/detail/simd.hpp.
#include "detail/simd.hpp"

#include <atomic>
#include <cstdlib>
#include <cstring>

#include "detail/exact_lanes.hpp"
#include "detail/philox.hpp"
#include "detail/plugins.hpp"
#include "pkmsens/gen/machines.hpp"
#include "detail/linear_algebra.hpp"
#include "pkmsens/errors.hpp"
#include "table.hpp"

namespace pkmsens {
namespace detail {

namespace {

std::atomic<int> g_target{-1};

SimdTarget from_env_or_best() {
  const SimdTarget best = simd_best();
  const char* env = std::getenv("PKMSENS_SIMD");
  if (env == nullptr) return best;
  for (SimdTarget t : {SimdTarget::sse2, SimdTarget::avx2, SimdTarget::avx512})
    if (to_string(t) == env && simd_supported(t)) return t;
  return best;
}

}  // namespace

std::string to_string(SimdTarget target) {
  switch (target) {
    case SimdTarget::sse2:
      return "sse2";
    case SimdTarget::avx2:
      return "avx2";
    case SimdTarget::avx512:
      return "avx512";
  }
  return "unknown";
}

bool simd_supported(SimdTarget target) {
  switch (target) {
    case SimdTarget::sse2:
      return true;  // the baseline (generic vectors off x86)
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    case SimdTarget::avx2:
      return __builtin_cpu_supports("avx2");
    case SimdTarget::avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
#else
    default:
      return false;
#endif
  }
  return false;
}

SimdTarget simd_best() {
  if (simd_supported(SimdTarget::avx512)) return SimdTarget::avx512;
  if (simd_supported(SimdTarget::avx2)) return SimdTarget::avx2;
  return SimdTarget::sse2;
}

SimdTarget simd_target() {
  int t = g_target.load(std::memory_order_relaxed);
  if (t < 0) {
    t = static_cast<int>(from_env_or_best());
    g_target.store(t, std::memory_order_relaxed);
  }
  return static_cast<SimdTarget>(t);
}

void set_simd_target(SimdTarget target) {
  if (!simd_supported(target))
    throw InvalidArgument("SIMD target " + to_string(target) + " is not supported by this CPU or build");
  g_target.store(static_cast<int>(target), std::memory_order_relaxed);
}

namespace {

const KernelTable& table() {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return kKernelsAvx512;
    case SimdTarget::avx2:
      return kKernelsAvx2;
#endif
    default:
      return kKernelsSse2;
  }
}

double norm3_of(const double* x) { return norm3(x); }

}  // namespace

void box_muller_simd(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n) {
  table().box_muller(a, b, z0, z1, n, 1.0, 1.0);
}

void box_muller_scaled_simd(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n,
                            double c0, double c1) {
  table().box_muller(a, b, z0, z1, n, c0, c1);
}

void linear6_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out) {
  table().linear6(J, m, E, ldE, count, out, nullptr, nullptr, nullptr);
}

void linear6_norms_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a, double* o) {
  table().linear6(J, m, E, ldE, count, out, a, o, &norm3_of);
}

void linear6_rows_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo) {
  table().linear6_rows(J, m, E, ldE, count, out, ldo);
}

void norms6_simd(const double* X, std::size_t count, double* a, double* o) {
  table().norms6(X, count, a, o, &norm3_of);
}

void extremes_simd(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le) {
  table().extremes(x, n, threshold, lo, hi, count_le);
}

void exact_sums_simd(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow) {
  table().exact_sums(x, n, scale, e1, e2, sums, slow, nslow);
}

void bins_simd(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out) {
  table().bins(x, n, inv_w, range, F, out);
}

void philox_batch(const std::uint64_t* c0, const std::uint64_t* c1, std::uint64_t c2, std::uint64_t c3,
                  std::uint64_t k0, std::uint64_t k1, std::size_t n, std::uint64_t* out) {
  if (const auto fn = table().philox) return fn(c0, c1, c2, c3, k0, k1, n, out);
  for (std::size_t q = 0; q < n; ++q) {
    const Philox4x64Counter r = philox4x64<10>({c0[q], c1[q], c2, c3}, {k0, k1});
    out[q] = r[0];
    out[n + q] = r[1];
    out[2 * n + q] = r[2];
    out[3 * n + q] = r[3];
  }
}

void zig_rows_simd(std::uint64_t first, std::size_t n, std::uint64_t call, const std::uint64_t* keys, double* row0,
                   double* row1, double c0, double c1, std::uint32_t* slow, std::uint64_t* slow_v, std::size_t* nslow) {
  table().zig_rows(first, n, call, keys, row0, row1, c0, c1, slow, slow_v, nslow);
}

void philox32_pairs_simd(std::uint64_t first, std::size_t n, std::uint64_t call, std::uint64_t c3,
                         const std::uint64_t* keys, std::uint64_t* out) {
  table().philox32_pairs(first, n, call, c3, keys, out);
}

void round_keys32(std::uint64_t seed, std::uint64_t keys[20]) {
  std::uint32_t k0 = static_cast<std::uint32_t>(seed), k1 = static_cast<std::uint32_t>(seed >> 32);
  for (int r = 0; r < 10; ++r) {
    if (r > 0) {
      k0 += kPhilox32W0;
      k1 += kPhilox32W1;
    }
    keys[2 * r] = k0;
    keys[2 * r + 1] = k1;
  }
}

int lane_machine_index(const void* machine_code) {
  int i = 0;
#define PKMSENS_LANE_INDEX(name, Class)                                       \
  if (machine_code == static_cast<const void*>(&gen::name::code())) return i; \
  ++i;
  PKMSENS_FOR_EACH_MACHINE(PKMSENS_LANE_INDEX)
#undef PKMSENS_LANE_INDEX
  return plugin_lane_index(static_cast<const MachineCode*>(machine_code));
}

void exact_lanes_simd(int index, const ExactLaneProblem& problem) {
  if (index >= kPluginLaneBase) return plugin_lanes(index, simd_target(), problem);
  table().exact_lanes(index, problem);
}

}  // namespace detail
}  // namespace pkmsens
