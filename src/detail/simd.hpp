#pragma once
// Runtime dispatch of the random-draw kernels (internal). The library is built for the
// baseline instruction set; the kernels exist once per target (src/simd/) and the best one the
// CPU supports is chosen at the first draw (__builtin_cpu_supports), or the one named by the
// environment variable PKMSENS_SIMD ("sse2", "avx2", "avx512"; an unsupported or unknown name
// falls back to the best supported). Every target gives bit-identical draws.
#include <cstddef>
#include <cstdint>
#include <string>

namespace pkmsens {
namespace detail {

enum class SimdTarget { sse2 = 0, avx2 = 1, avx512 = 2 };

std::string to_string(SimdTarget target);
bool simd_supported(SimdTarget target);  // the CPU (and this build) can run it
SimdTarget simd_best();                  // the best supported target
SimdTarget simd_target();                // the target in use
// Forces a target (for tests and benchmarks); throws InvalidArgument if it is not supported.
void set_simd_target(SimdTarget target);

// Box-Muller on n pairs of words (see src/random.cpp) with the current target.
void box_muller_simd(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n);
// The same with z0 times c0 and z1 times c1 (the product of each normal, so the same bits as
// scaling afterwards).
void box_muller_scaled_simd(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n,
                            double c0, double c1);
// out (6 x count, column-major) = J (6 x m, column-major) E (m x count stored parameter-major,
// E[k * ldE + j]); every output summed over k in order, so independent of target and count.
void linear6_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out);
// linear6_simd, and the norms of its outputs as norms6_simd gives them (a, o: count values);
// out may be null (the norms only).
void linear6_norms_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a, double* o);
// linear6_simd with the outputs row-major, out[r * ldo + j] (the same bits).
void linear6_rows_simd(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                       std::size_t ldo);
// a[j] = norm3(X(0:3, j)), o[j] = norm3(X(3:6, j)) for the count columns of X (6 x count,
// column-major), bit-identical to detail::norm3 on every target.
void norms6_simd(const double* X, std::size_t count, double* a, double* o);
// lo = min(lo, x[j]), hi = max(hi, x[j]), count_le += #{x[j] <= threshold} over the n values
// (none for a NaN threshold); exact, so the same on every target.
void extremes_simd(const double* x, std::size_t n, double threshold, double* lo, double* hi, std::uint64_t* count_le);
// The exact sums of y = x[j] scale and y^2 for the values of biased exponent >= e1 (y), >= e2
// (y^2), as integers sums = {lo(y), hi(y), lo(y^2), hi(y^2)}: sum = (lo + 2^32 hi) 2^(e - 1)
// 2^-1074 for e = e1, e2 (>= 1, each at least the largest exponent of its stream - 11,
// n <= 2048). The indices of the other nonzero values go to slow (ascending, *nslow of them).
void exact_sums_simd(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                     std::uint32_t* slow, std::size_t* nslow);
// out[j] = the fine-histogram bin of norm x[j] (finite, >= 0): F if x[j] > range, else
// min(trunc(min(x[j] inv_w, F)), F - 1); F < 2^32.
void bins_simd(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out);
// Philox4x64-10 of the counters (c0[q], c1[q], c2, c3), q < n, key (k0, k1): word w of counter q
// into out[w * n + q], with the current target (vectorised on AVX-512; scalar elsewhere, where
// the 64 x 64 -> 128-bit multiply of the scalar unit is faster than its emulation).
void philox_batch(const std::uint64_t* c0, const std::uint64_t* c1, std::uint64_t c2, std::uint64_t c3,
                  std::uint64_t k0, std::uint64_t k1, std::size_t n, std::uint64_t* out);

// Random stream 2 (docs/math.md#random-stream-2), with the current target: normals 2 call and
// 2 call + 1 of samples first .. first + n - 1 into row0[q] = c0 z0, row1[q] = c1 z1 by the
// ziggurat's rectangle test, the indices 2 q + h of the normals it rejects into slow and their
// 64-bit values into slow_v (ascending, *nslow <= 2 n of them) for the scalar path; keys: the 10
// rounds' key words (round_keys32).
void zig_rows_simd(std::uint64_t first, std::size_t n, std::uint64_t call, const std::uint64_t* keys, double* row0,
                   double* row1, double c0, double c1, std::uint32_t* slow, std::uint64_t* slow_v, std::size_t* nslow);
// The two 64-bit values (word 0 | word 1 << 32, word 2 | word 3 << 32) of Philox4x32-10 of the
// counters (i_lo, i_hi, call, c3), i = first + q, q < n: out[h * n + q].
void philox32_pairs_simd(std::uint64_t first, std::size_t n, std::uint64_t call, std::uint64_t c3,
                         const std::uint64_t* keys, std::uint64_t* out);
// The round keys of Philox4x32-10 for the 64-bit seed: keys[2 r], keys[2 r + 1] = the key words of
// round r (seed's low and high halves plus r times the Weyl increments, mod 2^32).
void round_keys32(std::uint64_t seed, std::uint64_t keys[20]);

}  // namespace detail
}  // namespace pkmsens
