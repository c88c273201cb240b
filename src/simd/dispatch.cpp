// Runtime dispatch of the random-draw kernels: see pkmsens/detail/simd.hpp.
#include "pkmsens/detail/simd.hpp"

#include <atomic>
#include <cstdlib>
#include <cstring>

#include "pkmsens/detail/exact_lanes.hpp"
#include "pkmsens/detail/philox.hpp"
#include "pkmsens/gen/machines.hpp"
#include "pkmsens/detail/linear_algebra.hpp"
#include "pkmsens/errors.hpp"

namespace pkmsens {
namespace detail {

void linear6_sse2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out);
void norms6_sse2(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*));
void linear6_rows_sse2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo);
void bins_sse2(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out);
void exact_sums_sse2(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow);
void linear6_norms_sse2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a, double* o, double (*norm3)(const double*));
void extremes_sse2(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le);
void exact_lanes_sse2(int index, const ExactLaneProblem& problem);
void box_muller_sse2(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n, double c0,
                     double c1);
#if defined(__x86_64__)
void linear6_avx2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out);
void norms6_avx2(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*));
void linear6_rows_avx2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo);
void bins_avx2(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out);
void exact_sums_avx2(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow);
void linear6_norms_avx2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a, double* o, double (*norm3)(const double*));
void extremes_avx2(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le);
void norms6_avx512(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*));
void linear6_rows_avx512(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                         std::size_t ldo);
void bins_avx512(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out);
void exact_sums_avx512(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                       std::uint32_t* slow, std::size_t* nslow);
void linear6_norms_avx512(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                          double* a, double* o, double (*norm3)(const double*));
void extremes_avx512(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le);
void linear6_avx512(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out);
void box_muller_avx2(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n, double c0,
                     double c1);
void box_muller_avx512(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n, double c0,
                       double c1);
void exact_lanes_avx2(int index, const ExactLaneProblem& problem);
void exact_lanes_avx512(int index, const ExactLaneProblem& problem);
void philox_n_avx512(const std::uint64_t* c0, const std::uint64_t* c1, std::uint64_t c2, std::uint64_t c3,
                     std::uint64_t k0, std::uint64_t k1, std::size_t n, std::uint64_t* out);
#endif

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

void box_muller_simd(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n) {
  box_muller_scaled_simd(a, b, z0, z1, n, 1.0, 1.0);
}

void box_muller_scaled_simd(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n,
                            double c0, double c1) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return box_muller_avx512(a, b, z0, z1, n, c0, c1);
    case SimdTarget::avx2:
      return box_muller_avx2(a, b, z0, z1, n, c0, c1);
#endif
    default:
      return box_muller_sse2(a, b, z0, z1, n, c0, c1);
  }
}

void linear6_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return linear6_avx512(J, m, E, ldE, count, out);
    case SimdTarget::avx2:
      return linear6_avx2(J, m, E, ldE, count, out);
#endif
    default:
      return linear6_sse2(J, m, E, ldE, count, out);
  }
}

namespace {
double norm3_of(const double* x) { return norm3(x); }
}  // namespace

void linear6_norms_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a, double* o) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return linear6_norms_avx512(J, m, E, ldE, count, out, a, o, &norm3_of);
    case SimdTarget::avx2:
      return linear6_norms_avx2(J, m, E, ldE, count, out, a, o, &norm3_of);
#endif
    default:
      return linear6_norms_sse2(J, m, E, ldE, count, out, a, o, &norm3_of);
  }
}

void norms6_simd(const double* X, std::size_t count, double* a, double* o) {
  double (*n3)(const double*) = &norm3_of;
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return norms6_avx512(X, count, a, o, n3);
    case SimdTarget::avx2:
      return norms6_avx2(X, count, a, o, n3);
#endif
    default:
      return norms6_sse2(X, count, a, o, n3);
  }
}

void exact_sums_simd(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return exact_sums_avx512(x, n, scale, e1, e2, sums, slow, nslow);
    case SimdTarget::avx2:
      return exact_sums_avx2(x, n, scale, e1, e2, sums, slow, nslow);
#endif
    default:
      return exact_sums_sse2(x, n, scale, e1, e2, sums, slow, nslow);
  }
}

void bins_simd(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return bins_avx512(x, n, inv_w, range, F, out);
    case SimdTarget::avx2:
      return bins_avx2(x, n, inv_w, range, F, out);
#endif
    default:
      return bins_sse2(x, n, inv_w, range, F, out);
  }
}

void linear6_rows_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return linear6_rows_avx512(J, m, E, ldE, count, out, ldo);
    case SimdTarget::avx2:
      return linear6_rows_avx2(J, m, E, ldE, count, out, ldo);
#endif
    default:
      return linear6_rows_sse2(J, m, E, ldE, count, out, ldo);
  }
}

void extremes_simd(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return extremes_avx512(x, n, threshold, lo, hi, count_le);
    case SimdTarget::avx2:
      return extremes_avx2(x, n, threshold, lo, hi, count_le);
#endif
    default:
      return extremes_sse2(x, n, threshold, lo, hi, count_le);
  }
}

void philox_batch(const std::uint64_t* c0, const std::uint64_t* c1, std::uint64_t c2, std::uint64_t c3,
                  std::uint64_t k0, std::uint64_t k1, std::size_t n, std::uint64_t* out) {
#if defined(__x86_64__)
  if (simd_target() == SimdTarget::avx512) return philox_n_avx512(c0, c1, c2, c3, k0, k1, n, out);
#endif
  for (std::size_t q = 0; q < n; ++q) {
    const Philox4x64Counter r = philox4x64<10>({c0[q], c1[q], c2, c3}, {k0, k1});
    out[q] = r[0];
    out[n + q] = r[1];
    out[2 * n + q] = r[2];
    out[3 * n + q] = r[3];
  }
}

int lane_machine_index(const void* machine_code) {
  int i = 0;
#define PKMSENS_LANE_INDEX(name, Class)                                       \
  if (machine_code == static_cast<const void*>(&gen::name::code())) return i; \
  ++i;
  PKMSENS_FOR_EACH_MACHINE(PKMSENS_LANE_INDEX)
#undef PKMSENS_LANE_INDEX
  return -1;
}

void exact_lanes_simd(int index, const ExactLaneProblem& problem) {
  switch (simd_target()) {
#if defined(__x86_64__)
    case SimdTarget::avx512:
      return exact_lanes_avx512(index, problem);
    case SimdTarget::avx2:
      return exact_lanes_avx2(index, problem);
#endif
    default:
      return exact_lanes_sse2(index, problem);
  }
}

}  // namespace detail
}  // namespace pkmsens
