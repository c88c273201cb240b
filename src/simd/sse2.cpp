// Random-draw kernels for the sse2 dispatch target (2 doubles per vector); see kernels.hpp.
// Standard headers come before the target pragma: nothing they define is compiled for this target.
#include <cstddef>
#include <cstdint>
#include <cstring>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif
#define PKMSENS_SIMD_NS sse2
#include "kernels.hpp"

namespace pkmsens {
namespace detail {

void box_muller_sse2(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n) {
  sse2::Kern<2>::box_muller_n(a, b, z0, z1, n);
}

void linear6_sse2(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out) {
  sse2::Kern<2>::linear6_n(J, m, E, ldE, count, out);
}

}  // namespace detail
}  // namespace pkmsens
