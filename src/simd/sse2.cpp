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

#include "detail/exact_lanes.hpp"
#include <pkmsens/machine_code.hpp>
#include <pkmsens/rotation.hpp>
#include <pkmsens/types.hpp>
#define PKMSENS_SIMD_NS sse2
#include "kernels.hpp"
#include "table.hpp"
// The generated machines' templates: only residual<Lane> is instantiated here, for this target.
#include <pkmsens/gen/machines.hpp>
#include "exact_kernels.hpp"

namespace pkmsens {
namespace detail {

// Constant-initialised (no code runs before the target is chosen).
const KernelTable kKernelsSse2 = {
    &sse2::Kern<2>::box_muller_n,     &sse2::Kern<2>::linear6_n,
    &sse2::Kern<2>::linear6_rows_n,   &sse2::Kern<2>::norms6_n,
    &sse2::Kern<2>::extremes_n,       &sse2::Kern<2>::exact_sums_n,
    &sse2::Kern<2>::bins_n,           nullptr,
    &sse2::exact_lanes_run<2>,        &sse2::Kern<2>::zig_rows_n,
    &sse2::Kern<2>::philox32_pairs_n,
};

}  // namespace detail
}  // namespace pkmsens
