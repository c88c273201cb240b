// The table of one dispatch target's kernels (internal): src/simd/sse2.cpp, avx2.cpp and
// avx512.cpp each define theirs (table_of<W>() in kernels.hpp's namespace, compiled for that
// target), and dispatch.cpp calls through the table of the target in use. See
// src/detail/simd.hpp for what each kernel computes.
#pragma once
#include <cstddef>
#include <cstdint>

namespace pkmsens {
namespace detail {

struct ExactLaneProblem;

struct KernelTable {
  void (*box_muller)(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n, double c0,
                     double c1);
  void (*linear6)(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out, double* a,
                  double* o, double (*norm3)(const double*));
  void (*linear6_rows)(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo);
  void (*norms6)(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*));
  void (*extremes)(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le);
  void (*exact_sums)(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow);
  void (*bins)(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out);
  // Philox batches; null where the scalar unit's 64 x 64 -> 128-bit multiply is faster.
  void (*philox)(const std::uint64_t* c0, const std::uint64_t* c1, std::uint64_t c2, std::uint64_t c3, std::uint64_t k0,
                 std::uint64_t k1, std::size_t n, std::uint64_t* out);
  void (*exact_lanes)(int index, const ExactLaneProblem& problem);
  // Random stream 2 (docs/math.md#random-stream-2).
  void (*zig_rows)(std::uint64_t first, std::size_t n, std::uint64_t call, const std::uint64_t* keys, double* row0,
                   double* row1, double c0, double c1, std::uint32_t* slow, std::uint64_t* slow_v, std::size_t* nslow);
  void (*philox32_pairs)(std::uint64_t first, std::size_t n, std::uint64_t call, std::uint64_t c3,
                         const std::uint64_t* keys, std::uint64_t* out);
};

extern const KernelTable kKernelsSse2;
#if defined(__x86_64__)
extern const KernelTable kKernelsAvx2;
extern const KernelTable kKernelsAvx512;
#endif

}  // namespace detail
}  // namespace pkmsens
