// The SIMD dispatch targets in tests (header of the Catch2 tests only): the targets this machine
// supports, and a guard that restores the target in use when a test has forced others.
#pragma once
#include <vector>

#include "detail/simd.hpp"

namespace pkmsens_test {

inline std::vector<pkmsens::detail::SimdTarget> supported_targets() {
  using pkmsens::detail::SimdTarget;
  std::vector<SimdTarget> out;
  for (SimdTarget t : {SimdTarget::sse2, SimdTarget::avx2, SimdTarget::avx512})
    if (pkmsens::detail::simd_supported(t)) out.push_back(t);
  return out;
}

struct RestoreTarget {
  pkmsens::detail::SimdTarget saved = pkmsens::detail::simd_target();
  ~RestoreTarget() { pkmsens::detail::set_simd_target(saved); }
};

}  // namespace pkmsens_test
