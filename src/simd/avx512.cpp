// Random-draw kernels for the avx512 dispatch target (8 doubles per vector); see kernels.hpp.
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
#pragma GCC target("avx512f,avx512dq")
#pragma GCC optimize("fp-contract=off")
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#elif defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512dq"))), apply_to = function)
#endif
#define PKMSENS_SIMD_NS avx512
#include "kernels.hpp"
// The generated machines' templates: only residual<Lane> is instantiated here, for this target.
#include <pkmsens/gen/machines.hpp>
#include "exact_kernels.hpp"

namespace pkmsens {
namespace detail {

void box_muller_avx512(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n, double c0,
                       double c1) {
  avx512::Kern<8>::box_muller_n(a, b, z0, z1, n, c0, c1);
}

void philox_n_avx512(const std::uint64_t* c0, const std::uint64_t* c1, std::uint64_t c2, std::uint64_t c3,
                     std::uint64_t k0, std::uint64_t k1, std::size_t n, std::uint64_t* out) {
  avx512::Kern<8>::philox_n(c0, c1, c2, c3, k0, k1, n, out);
}

void norms6_avx512(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*)) {
  avx512::Kern<8>::norms6_n(X, count, a, o, norm3);
}

void exact_sums_avx512(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                       std::uint32_t* slow, std::size_t* nslow) {
  avx512::Kern<8>::exact_sums_n(x, n, scale, e1, e2, sums, slow, nslow);
}

void bins_avx512(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out) {
  avx512::Kern<8>::bins_n(x, n, inv_w, range, F, out);
}

void linear6_rows_avx512(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                         std::size_t ldo) {
  avx512::Kern<8>::linear6_rows_n(J, m, E, ldE, count, out, ldo);
}

void extremes_avx512(const double* x, std::size_t n, double threshold, double* lo, double* hi,
                     std::uint64_t* count_le) {
  avx512::Kern<8>::extremes_n(x, n, threshold, lo, hi, count_le);
}

void linear6_avx512(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out) {
  avx512::Kern<8>::linear6_n(J, m, E, ldE, count, out);
}

void linear6_norms_avx512(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                          double* a, double* o, double (*norm3)(const double*)) {
  avx512::Kern<8>::linear6_n(J, m, E, ldE, count, out, a, o, norm3);
}

void exact_lanes_avx512(int index, const ExactLaneProblem& problem) { avx512::exact_lanes_run<8>(index, problem); }

}  // namespace detail
}  // namespace pkmsens
#if defined(__clang__)
#pragma clang attribute pop
#endif
#endif  // __x86_64__
