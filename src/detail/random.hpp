#pragma once
// Internal test hooks of the random draws (not installed): the Philox block, the Box-Muller
// transform and its scalar kernels, and the exact uniforms. Used by src/random.cpp and the
// Catch2 tests only.
#include <cstddef>
#include <cstdint>

namespace pkmsens {

namespace detail {
// Philox4x64-10 key words and counter layout used by all draws.
constexpr std::uint64_t kStreamTag = 0x706b6d73656e7331ULL;  // "pkmsens1"
void philox_block(std::uint64_t seed, std::uint64_t c0, std::uint64_t c1, std::uint64_t c2, std::uint64_t c3,
                  std::uint64_t out[4]);
// Box-Muller on n pairs of 64-bit words: z0[p] = r cos(theta), z1[p] = r sin(theta), with
// r = sqrt(-2 ln u(a[p])), u in (0, 1] with ~64-bit resolution near 0, theta from b[p].
// Vectorised (SIMD lanes compute identically, so the result of pair p depends only on a[p], b[p]).
// The standard normals of draw_normals_block (same bits), parameter-major: normal r of sample
// first + j at base[r * ld + j], ld >= count.
void draw_normals_rows(int k, std::uint64_t seed, std::uint64_t first, std::ptrdiff_t count, double* base,
                       std::size_t ld, int stream = 1);
// Random stream 2's tail sampler (docs/math.md#random-stream-2), Marsaglia's exact one beyond s > 0
// (the ziggurat's base layer uses s = kZigguratR): a draw of Z conditioned on Z > s, from the
// sub-stream (seed, sample i, index r, purpose): Philox4x32-10((i_lo, i_hi, r, purpose << 24 |
// attempt), seed), attempt = 0, 1, ...
double zig_tail(double s, std::uint64_t seed, std::uint64_t i, std::uint32_t r, std::uint32_t purpose);
// Purposes of stream 2's sub-streams (counter word 3 = purpose << 24 | attempt; 0 = the main draws).
constexpr std::uint32_t kZigSlow = 1, kTruncNormal2 = 2, kTruncUniform2 = 3, kTestPurpose2 = 255;
void box_muller(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n);
// The scalar kernels used above (exposed for tests): natural log of x in (0, inf) normal
// numbers; sin and cos of x in [-pi/4, pi/4].
double log_kernel(double x);
void sincos_kernel(double x, double* s, double* c);
// Uniforms from the top 52 bits of one 64-bit word, exact, open at both ends, symmetric:
// u01 = (k + 1/2) 2^-52 in (0, 1); uneg11 = (2k + 1 - 2^52) 2^-52 in (-1, 1).
inline double u01(std::uint64_t w) { return (static_cast<double>(w >> 12) + 0.5) * 0x1p-52; }
inline double uneg11(std::uint64_t w) { return (static_cast<double>(w >> 12) * 2.0 + 1.0 - 0x1p52) * 0x1p-52; }
}  // namespace detail

}  // namespace pkmsens
