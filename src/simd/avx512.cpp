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

#include "detail/exact_lanes.hpp"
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
#include "table.hpp"
// The generated machines' templates: only residual<Lane> is instantiated here, for this target.
#include <pkmsens/gen/machines.hpp>
#include "exact_kernels.hpp"

namespace pkmsens {
namespace detail {

// Constant-initialised (no code runs before the target is chosen).
const KernelTable kKernelsAvx512 = {
    &avx512::Kern<8>::box_muller_n, &avx512::Kern<8>::linear6_n,        &avx512::Kern<8>::linear6_rows_n,
    &avx512::Kern<8>::norms6_n,     &avx512::Kern<8>::extremes_n,       &avx512::Kern<8>::exact_sums_n,
    &avx512::Kern<8>::bins_n,       &avx512::Kern<8>::philox_n,         &avx512::exact_lanes_run<8>,
    &avx512::Kern<8>::zig_rows_n,   &avx512::Kern<8>::philox32_pairs_n,
};

}  // namespace detail
}  // namespace pkmsens
#if defined(__clang__)
#pragma clang attribute pop
#endif
#endif  // __x86_64__
