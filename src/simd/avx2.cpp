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

#include "detail/exact_lanes.hpp"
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
#include "table.hpp"
// The generated machines' templates: only residual<Lane> is instantiated here, for this target.
#include <pkmsens/gen/machines.hpp>
#include "exact_kernels.hpp"

namespace pkmsens {
namespace detail {

// Constant-initialised (no code runs before the target is chosen).
const KernelTable kKernelsAvx2 = {
    &avx2::Kern<4>::box_muller_n,     &avx2::Kern<4>::linear6_n,
    &avx2::Kern<4>::linear6_rows_n,   &avx2::Kern<4>::norms6_n,
    &avx2::Kern<4>::extremes_n,       &avx2::Kern<4>::exact_sums_n,
    &avx2::Kern<4>::bins_n,           nullptr,
    &avx2::exact_lanes_run<4>,        &avx2::Kern<4>::zig_rows_n,
    &avx2::Kern<4>::philox32_pairs_n,
};

}  // namespace detail
}  // namespace pkmsens
#if defined(__clang__)
#pragma clang attribute pop
#endif
#endif  // __x86_64__
