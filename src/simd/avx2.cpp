// Random-draw kernels for the avx2 dispatch target (4 doubles per vector); see kernels.hpp.
#if defined(__x86_64__)
// Standard headers come before the target pragma: nothing they define is compiled for this target.
#include <cstddef>
#include <cstdint>
#include <cstring>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif
// Headers of the exact-model lanes, also before the pragma (Eigen and the library types are
// compiled for the baseline; only the lane code below is compiled for this target).
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include <pkmsens/detail/exact_lanes.hpp>
#include <pkmsens/machine_code.hpp>
#include <pkmsens/rotation.hpp>
#include <pkmsens/types.hpp>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC target("avx2")
#pragma GCC optimize("fp-contract=off")
#elif defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2"))), apply_to = function)
#endif
#define PKMSENS_SIMD_NS avx2
#include "kernels.hpp"
// The generated machines' templates: only residual<Lane> is instantiated here, for this target.
#include <pkmsens/gen/machines.hpp>
#include "exact_kernels.hpp"

namespace pkmsens {
namespace detail {

void box_muller_avx2(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n, double c0,
                     double c1) {
  avx2::Kern<4>::box_muller_n(a, b, z0, z1, n, c0, c1);
}

void norms6_avx2(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*)) {
  avx2::Kern<4>::norms6_n(X, count, a, o, norm3);
}

void exact_sums_avx2(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow) {
  avx2::Kern<4>::exact_sums_n(x, n, scale, e1, e2, sums, slow, nslow);
}

void bins_avx2(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out) {
  avx2::Kern<4>::bins_n(x, n, inv_w, range, F, out);
}

void linear6_rows_avx2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo) {
  avx2::Kern<4>::linear6_rows_n(J, m, E, ldE, count, out, ldo);
}

void extremes_avx2(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le) {
  avx2::Kern<4>::extremes_n(x, n, threshold, lo, hi, count_le);
}

void linear6_avx2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out) {
  avx2::Kern<4>::linear6_n(J, m, E, ldE, count, out);
}

void linear6_norms_avx2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a, double* o, double (*norm3)(const double*)) {
  avx2::Kern<4>::linear6_n(J, m, E, ldE, count, out, a, o, norm3);
}

void exact_lanes_avx2(int index, const ExactLaneProblem& problem) { avx2::exact_lanes_run<4>(index, problem); }

}  // namespace detail
}  // namespace pkmsens
#if defined(__clang__)
#pragma clang attribute pop
#endif
#endif  // __x86_64__
