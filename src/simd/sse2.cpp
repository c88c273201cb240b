// Random-draw kernels for the sse2 dispatch target (2 doubles per vector); see kernels.hpp.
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
#define PKMSENS_SIMD_NS sse2
#include "kernels.hpp"
// The generated machines' templates: only residual<Lane> is instantiated here, for this target.
#include <pkmsens/gen/machines.hpp>
#include "exact_kernels.hpp"

namespace pkmsens {
namespace detail {

void box_muller_sse2(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n, double c0,
                     double c1) {
  sse2::Kern<2>::box_muller_n(a, b, z0, z1, n, c0, c1);
}

void norms6_sse2(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*)) {
  sse2::Kern<2>::norms6_n(X, count, a, o, norm3);
}

void exact_sums_sse2(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow) {
  sse2::Kern<2>::exact_sums_n(x, n, scale, e1, e2, sums, slow, nslow);
}

void bins_sse2(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out) {
  sse2::Kern<2>::bins_n(x, n, inv_w, range, F, out);
}

void linear6_rows_sse2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo) {
  sse2::Kern<2>::linear6_rows_n(J, m, E, ldE, count, out, ldo);
}

void extremes_sse2(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le) {
  sse2::Kern<2>::extremes_n(x, n, threshold, lo, hi, count_le);
}

void linear6_sse2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out) {
  sse2::Kern<2>::linear6_n(J, m, E, ldE, count, out);
}

void linear6_norms_sse2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a, double* o, double (*norm3)(const double*)) {
  sse2::Kern<2>::linear6_n(J, m, E, ldE, count, out, a, o, norm3);
}

void exact_lanes_sse2(int index, const ExactLaneProblem& problem) { sse2::exact_lanes_run<2>(index, problem); }

}  // namespace detail
}  // namespace pkmsens
