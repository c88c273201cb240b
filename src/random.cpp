// Counter-based random draws for the Monte Carlo engine: Philox4x64-10 + a vectorised
// Box-Muller transform with its own log / sin / cos kernels (fdlibm polynomials), written with
// GCC/Clang vector extensions so that it is SIMD at -O2 without -march flags.
//
// Stream layout (key = (seed, kStreamTag)); counter words (c0, c1, c2, c3):
//   (i, j, 0, 0)        main draws of sample i, call j = 0, 1, ...: 4 words per call.
//                        Normals: pair p = 2j + h uses words (2h, 2h + 1); normal 2p = r cos,
//                        normal 2p + 1 = r sin. Uniforms: parameter k uses word k % 4 of call k / 4.
//   (i, k, 1, attempt)  truncnormal redraws of parameter k (normal proposals), 2 per call.
//   (i, k, 2, attempt)  truncnormal draws of parameter k (uniform proposals), 2 per call.
//
// Random stream 2 (ErrorSpec::stream = 2; docs/math.md#random-stream-2): Philox4x32-10 with key
// (seed low word, seed high word); counter words (i_lo, i_hi, c2, c3), two 64-bit values per call
// (V0 = word 0 | word 1 << 32, V1 = word 2 | word 3 << 32):
//   (i, j, 0)                   main draws of sample i, call j: normals / uniforms 2j (V0), 2j + 1 (V1);
//   (i, r, p << 24 | attempt)   sub-stream p of value r: 1 the ziggurat's slow path, 2 truncnormal
//                               redraws (normal proposals), 3 truncnormal draws (uniform proposals).
// A normal from V: layer V mod 1024, sign bit 10, u = (V >> 12 + 1/2) 2^-52 (the ziggurat of
// generated/pkmsens/ziggurat_table.hpp); a uniform: uneg11(V).
#include <pkmsens/random.hpp>

#include "detail/philox.hpp"
#include "detail/random.hpp"
#include "detail/simd.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/ziggurat_table.hpp>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pkmsens {

Distribution parse_distribution(const std::string& name) {
  if (name == "normal") return Distribution::normal;
  if (name == "uniform") return Distribution::uniform;
  if (name == "truncnormal") return Distribution::truncnormal;
  throw InvalidArgument("distribution must be one of 'normal', 'uniform', 'truncnormal', got '" + name + "'");
}

std::string to_string(Distribution distribution) {
  switch (distribution) {
    case Distribution::normal:
      return "normal";
    case Distribution::uniform:
      return "uniform";
    case Distribution::truncnormal:
      return "truncnormal";
  }
  throw InvalidArgument("distribution: not a valid Distribution value");
}

void ErrorSpec::validate() const {
  if (tolerance.size() < 1) throw InvalidArgument("ErrorSpec.tolerance must have at least one entry");
  for (Eigen::Index k = 0; k < tolerance.size(); ++k) {
    const double t = tolerance[k];
    if (!std::isfinite(t) || t < 0)
      throw InvalidArgument("ErrorSpec.tolerance[" + std::to_string(k) + "] must be finite and >= 0, got " +
                            std::to_string(t));
  }
  if (distribution != Distribution::normal && distribution != Distribution::uniform &&
      distribution != Distribution::truncnormal)
    throw InvalidArgument("ErrorSpec.distribution must be normal, uniform or truncnormal");
  if (!std::isfinite(k_sigma) || !(k_sigma > 0))
    throw InvalidArgument("ErrorSpec.k_sigma must be finite and > 0, got " + std::to_string(k_sigma));
  check_stream(stream, "ErrorSpec.stream");
}

void check_stream(int stream, const char* what) {
  if (stream != 1 && stream != 2)
    throw InvalidArgument(std::string(what) +
                          " must be 1 (Philox4x64-10 and Box-Muller, the default that reproduces earlier results) or 2 "
                          "(Philox4x32-10 and the ziggurat, faster), got " +
                          std::to_string(stream));
}

VecX ErrorSpec::sigma() const { return tolerance / k_sigma; }

namespace detail {
namespace {

inline Philox4x64Counter philox(std::uint64_t seed, std::uint64_t c0, std::uint64_t c1, std::uint64_t c2,
                                std::uint64_t c3) {
  return philox4x64<10>({c0, c1, c2, c3}, {seed, kStreamTag});
}

// ---- SIMD kernels (2 doubles per vector; lanes compute identically) ----
typedef double v2d __attribute__((vector_size(16)));
typedef std::uint64_t v2u __attribute__((vector_size(16)));
typedef std::int64_t v2i __attribute__((vector_size(16)));

// Vector casts between same-size vector types reinterpret the bits (GCC/Clang semantics).
inline v2d as_d(v2u x) { return (v2d)x; }
inline v2u as_u(v2d x) { return (v2u)x; }
#define splat(x) (v2d{(x), (x)})
#define splatu(x) (v2u{(x), (x)})

inline v2d vsqrt(v2d x) {
#if defined(__SSE2__)
  return (v2d)_mm_sqrt_pd((__m128d)x);
#else
  return v2d{std::sqrt(x[0]), std::sqrt(x[1])};
#endif
}

// Exact conversion of integers < 2^52 held in v2u to double (magic-number trick).
inline v2d u52_to_d(v2u x) { return as_d(x | splatu(0x4330000000000000ULL)) - splat(0x1p52); }

// ln(x) for positive normal x (fdlibm e_log.c polynomial, < 1 ulp).
inline v2d vlog(v2d x) {
  const double Lg1 = 6.666666666666735130e-01, Lg2 = 3.999999999940941908e-01, Lg3 = 2.857142874366239149e-01,
               Lg4 = 2.222219843214978396e-01, Lg5 = 1.818357216161805012e-01, Lg6 = 1.531383769920937332e-01,
               Lg7 = 1.479819860511658591e-01;
  const double ln2_hi = 6.93147180369123816490e-01, ln2_lo = 1.90821492927058770002e-10;
  const v2u bits = as_u(x);
  const v2u eb = bits >> 52;                                                             // biased exponent
  v2d m = as_d((bits & splatu(0x000fffffffffffffULL)) | splatu(0x3ff0000000000000ULL));  // [1, 2)
  const v2i big = m > splat(1.41421356237309504880);
  const v2u bigu = (v2u)big;
  m = as_d((as_u(m * splat(0.5)) & bigu) | (as_u(m) & ~bigu));  // [sqrt(1/2), sqrt(2))
  const v2d k = u52_to_d(eb - bigu) - splat(1023.0);            // eb + 1 where big
  const v2d f = m - splat(1.0);
  const v2d s = f / (splat(2.0) + f);
  const v2d z = s * s;
  const v2d w = z * z;
  const v2d t1 = w * (splat(Lg2) + w * (splat(Lg4) + w * splat(Lg6)));
  const v2d t2 = z * (splat(Lg1) + w * (splat(Lg3) + w * (splat(Lg5) + w * splat(Lg7))));
  const v2d R = t2 + t1;
  const v2d hfsq = splat(0.5) * f * f;
  return k * splat(ln2_hi) - ((hfsq - (s * (hfsq + R) + k * splat(ln2_lo))) - f);
}

// sin and cos of y, |y| <= pi/4 (fdlibm k_sin.c / k_cos.c, < 1 ulp).
inline void vsincos(v2d y, v2d& sn, v2d& cs) {
  const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03, S3 = -1.98412698298579493134e-04,
               S4 = 2.75573137070700676789e-06, S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03, C3 = 2.48015872894767294178e-05,
               C4 = -2.75573143513906633035e-07, C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const v2d z = y * y;
  const v2d w = z * z;
  const v2d rs = splat(S2) + z * (splat(S3) + z * splat(S4)) + z * w * (splat(S5) + z * splat(S6));
  const v2d v = z * y;
  sn = y + v * (splat(S1) + z * rs);
  const v2d rc =
      z * (splat(C1) + z * (splat(C2) + z * splat(C3))) + w * w * (splat(C4) + z * (splat(C5) + z * splat(C6)));
  const v2d hz = splat(0.5) * z;
  const v2d ww = splat(1.0) - hz;
  cs = ww + (((splat(1.0) - ww) - hz) + z * rc);
}

// ---- sample-level generators ----

constexpr int kTilePairs = 512;  // pairs per tile (buffers stay in L1)

// Standard normals z (k per sample) for samples [first, first + count); calls
// sink(column j, row r, z) for every value. Rows are filled in increasing order per column.
template <class Sink>
void normals_tiled(int k, std::uint64_t seed, std::uint64_t first, Eigen::Index count, Sink&& sink) {
  const int P = (k + 1) / 2;  // pairs per sample
  const int calls = (P + 1) / 2;
  const Eigen::Index S = std::max<Eigen::Index>(1, kTilePairs / P);  // samples per tile
  alignas(64) std::uint64_t A[kTilePairs + 4], B[kTilePairs + 4];
  alignas(64) double Z0[kTilePairs + 4], Z1[kTilePairs + 4];
  std::vector<std::uint64_t> bigA, bigB;  // only when one sample has more than kTilePairs pairs
  std::vector<double> bigZ0, bigZ1;
  std::uint64_t* pa = A;
  std::uint64_t* pb = B;
  double* pz0 = Z0;
  double* pz1 = Z1;
  if (P > kTilePairs) {
    bigA.resize(P + 4);
    bigB.resize(P + 4);
    bigZ0.resize(P + 4);
    bigZ1.resize(P + 4);
    pa = bigA.data();
    pb = bigB.data();
    pz0 = bigZ0.data();
    pz1 = bigZ1.data();
  }
  // Philox counters of a tile (sample, call), drawn in one batch (vectorised on AVX-512).
  // (S * calls <= kTilePairs + 1 unless one sample has more than kTilePairs pairs)
  const std::size_t max_nc = static_cast<std::size_t>(S * calls);
  alignas(64) std::uint64_t C0[kTilePairs + 8], C1[kTilePairs + 8], WORDS[4 * (kTilePairs + 8)];
  std::vector<std::uint64_t> bigC0, bigC1, bigW;
  std::uint64_t* c0 = C0;
  std::uint64_t* c1 = C1;
  std::uint64_t* words = WORDS;
  if (max_nc > kTilePairs + 8) {
    bigC0.resize(max_nc);
    bigC1.resize(max_nc);
    bigW.resize(4 * max_nc);
    c0 = bigC0.data();
    c1 = bigC1.data();
    words = bigW.data();
  }
  for (Eigen::Index t0 = 0; t0 < count; t0 += S) {
    const Eigen::Index ns = std::min(S, count - t0);
    const std::size_t nc = static_cast<std::size_t>(ns * calls);
    for (Eigen::Index s = 0; s < ns; ++s)
      for (int j = 0; j < calls; ++j) {
        c0[static_cast<std::size_t>(s * calls + j)] = first + static_cast<std::uint64_t>(t0 + s);
        c1[static_cast<std::size_t>(s * calls + j)] = static_cast<std::uint64_t>(j);
      }
    philox_batch(c0, c1, 0, 0, seed, kStreamTag, nc, words);
    const std::uint64_t* w0 = words;
    const std::uint64_t* w1 = w0 + nc;
    const std::uint64_t* w2 = w1 + nc;
    const std::uint64_t* w3 = w2 + nc;
    for (Eigen::Index s = 0; s < ns; ++s) {
      std::uint64_t* a = pa + s * P;
      std::uint64_t* b = pb + s * P;
      const std::size_t q0 = static_cast<std::size_t>(s * calls);
      for (int j = 0; j < calls; ++j) {
        a[2 * j] = w0[q0 + j];
        b[2 * j] = w1[q0 + j];
        if (2 * j + 1 < P) {
          a[2 * j + 1] = w2[q0 + j];
          b[2 * j + 1] = w3[q0 + j];
        }
      }
    }
    box_muller(pa, pb, pz0, pz1, static_cast<std::size_t>(ns * P));
    for (Eigen::Index s = 0; s < ns; ++s) {
      const double* z0 = pz0 + s * P;
      const double* z1 = pz1 + s * P;
      for (int p = 0; p < P; ++p) {
        sink(t0 + s, 2 * p, z0[p]);
        if (2 * p + 1 < k) sink(t0 + s, 2 * p + 1, z1[p]);
      }
    }
  }
}

// The Philox words of the main draws of samples [first, first + count), tile by tile and call by
// call: fn(t0, n, call, W) gets, for the n samples first + t0 .. first + t0 + n - 1, the four words
// of that call, word w of sample t0 + s at W[w * n + s] (drawn for the whole tile at once,
// vectorised on AVX-512; the same words as one call at a time).
template <class Fn>
void for_each_call(int calls, std::uint64_t seed, std::uint64_t first, Eigen::Index count, Fn&& fn) {
  constexpr Eigen::Index S = 256;  // samples per tile
  alignas(64) std::uint64_t C0[S], C1[S], W[4 * S];
  for (Eigen::Index t0 = 0; t0 < count; t0 += S) {
    const std::size_t n = static_cast<std::size_t>(std::min(S, count - t0));
    for (std::size_t s = 0; s < n; ++s) C0[s] = first + static_cast<std::uint64_t>(t0) + s;
    for (int c = 0; c < calls; ++c) {
      for (std::size_t s = 0; s < n; ++s) C1[s] = static_cast<std::uint64_t>(c);
      philox_batch(C0, C1, 0, 0, seed, kStreamTag, n, W);
      fn(static_cast<std::size_t>(t0), n, c, static_cast<const std::uint64_t*>(W));
    }
  }
}

// The normals of normals_tiled, written parameter-major: value (parameter r, sample j) at
// base[r * ld + j] = scale[r] * z (scale may be null: 1). The same Philox words and the same
// Box-Muller kernel, so the same bits; the words of one call are contiguous across samples, so
// there is no repacking, and the outputs of a pair are two rows.
void normals_rows(int k, std::uint64_t seed, std::uint64_t first, Eigen::Index count, double* base, std::size_t ld,
                  const double* scale) {
  const int P = (k + 1) / 2;  // pairs per sample
  alignas(64) double Z1[256];
  for_each_call((P + 1) / 2, seed, first, count, [&](std::size_t t0, std::size_t n, int j, const std::uint64_t* W) {
    for (int h = 0; h < 2; ++h) {
      const int pair = 2 * j + h;  // uses words (2h, 2h + 1); normals 2 pair and 2 pair + 1
      if (pair >= P) break;
      // Straight into the two rows (the second into scratch when k is odd), scaled in the kernel.
      double* row0 = base + static_cast<std::size_t>(2 * pair) * ld + t0;
      double* row1 = 2 * pair + 1 < k ? base + static_cast<std::size_t>(2 * pair + 1) * ld + t0 : Z1;
      if (scale == nullptr) {
        box_muller(W + 2 * h * n, W + (2 * h + 1) * n, row0, row1, n);
      } else {  // scaled in the kernel: the same product c * z
        box_muller_scaled_simd(W + 2 * h * n, W + (2 * h + 1) * n, row0, row1, n, scale[2 * pair],
                               2 * pair + 1 < k ? scale[2 * pair + 1] : 1.0);
      }
    }
  });
}

// The uniforms of the uniform distribution (parameter r = word r % 4 of call r / 4 of the
// sample), written parameter-major like normals_rows.
void uniforms_rows(int m, std::uint64_t seed, std::uint64_t first, Eigen::Index count, double* base, std::size_t ld,
                   const double* scale) {
  for_each_call((m + 3) / 4, seed, first, count, [&](std::size_t t0, std::size_t n, int c, const std::uint64_t* W) {
    for (int w = 0; w < 4 && 4 * c + w < m; ++w) {
      const int r = 4 * c + w;
      const std::uint64_t* words = W + static_cast<std::size_t>(w) * n;
      double* row = base + static_cast<std::size_t>(r) * ld + t0;
      for (std::size_t s = 0; s < n; ++s) row[s] = scale[r] * uneg11(words[s]);
    }
  });
}

// Truncated standard normal on [-a, a], a >= sqrt(pi/2): normal proposals from (i, k, 1, attempt).
double trunc_redraw_normal(std::uint64_t seed, std::uint64_t i, int k, double a) {
  for (std::uint64_t attempt = 0; attempt < 100000; ++attempt) {
    const auto r = philox(seed, i, static_cast<std::uint64_t>(k), 1, attempt);
    const std::uint64_t wa[2] = {r[0], r[2]}, wb[2] = {r[1], r[3]};
    double z0[2], z1[2];
    box_muller(wa, wb, z0, z1, 2);
    const double cand[4] = {z0[0], z1[0], z0[1], z1[1]};
    for (double z : cand)
      if (std::abs(z) <= a) return z;
  }
  throw std::runtime_error("truncnormal rejection sampling did not terminate");
}

// Truncated standard normal on [-a, a], a < sqrt(pi/2): uniform proposals x = a v, accepted
// with probability exp(-x^2 / 2), from (i, k, 2, attempt).
double trunc_draw_uniform(std::uint64_t seed, std::uint64_t i, int k, double a) {
  for (std::uint64_t attempt = 0; attempt < 100000; ++attempt) {
    const auto r = philox(seed, i, static_cast<std::uint64_t>(k), 2, attempt);
    for (int h = 0; h < 2; ++h) {
      const double x = a * uneg11(r[2 * h]);
      if (u01(r[2 * h + 1]) <= std::exp(-0.5 * x * x)) return x;
    }
  }
  throw std::runtime_error("truncnormal rejection sampling did not terminate");
}

const double kSqrtHalfPi = 1.25331413731550025121;

// ---- random stream 2 ----

// The sub-stream (seed, i, r, purpose) of stream 2: 64-bit values two per Philox4x32-10 call.
class SubStream2 {
 public:
  SubStream2(std::uint64_t seed, std::uint64_t i, std::uint32_t r, std::uint32_t purpose)
      : seed_(seed), i_(i), r_(r), purpose_(purpose) {}
  std::uint64_t next() {
    if (idx_ == 2) {
      if (attempt_ >= (1U << 24)) throw std::runtime_error("random stream 2: a sub-stream ran out of draws");
      const auto w = philox4x32<10>(
          {static_cast<std::uint32_t>(i_), static_cast<std::uint32_t>(i_ >> 32), r_, (purpose_ << 24) | attempt_},
          {static_cast<std::uint32_t>(seed_), static_cast<std::uint32_t>(seed_ >> 32)});
      ++attempt_;
      buf_[0] = w[0] | (static_cast<std::uint64_t>(w[1]) << 32);
      buf_[1] = w[2] | (static_cast<std::uint64_t>(w[3]) << 32);
      idx_ = 0;
    }
    return buf_[idx_++];
  }

 private:
  std::uint64_t seed_, i_;
  std::uint32_t r_, purpose_, attempt_ = 0;
  std::uint64_t buf_[2] = {0, 0};
  int idx_ = 2;
};

inline double with_sign(double x, std::uint64_t V) { return (V >> 10) & 1 ? -x : x; }

// Marsaglia's tail beyond s: x = -ln(u1) / s, y = -ln(u2) until 2 y > x^2; s + x.
double tail2(double s, SubStream2& sub) {
  for (;;) {
    const double x = -log_kernel(u01(sub.next())) / s;
    const double y = -log_kernel(u01(sub.next()));
    if (y + y > x * x) return s + x;
  }
}

// The ziggurat on V, then on further values of sub until one is accepted.
double zig2(std::uint64_t V, SubStream2& sub) {
  for (;;) {
    const int layer = static_cast<int>(V & (kZigguratLayers - 1));
    const double u = (static_cast<double>(V >> 12) + 0.5) * 0x1p-52;
    const double x = u * kZigguratX[layer];
    if (x < kZigguratX[layer + 1]) return with_sign(x, V);
    if (layer == 0) return with_sign(tail2(kZigguratR, sub), V);
    // The wedge: a uniform height in the layer against the curve.
    const double y = kZigguratF[layer] + u01(sub.next()) * (kZigguratF[layer + 1] - kZigguratF[layer]);
    if (y < std::exp(-0.5 * x * x)) return with_sign(x, V);
    V = sub.next();
  }
}

// Per-thread scratch of stream 2 (the slow list of a tile, a spare row).
struct Scratch2 {
  std::vector<std::uint32_t> slow;
  std::vector<std::uint64_t> slow_v;
  std::vector<double> spare;
  std::vector<std::uint64_t> words;
};
Scratch2& scratch2() {
  thread_local Scratch2 s;
  return s;
}

constexpr Eigen::Index kTile2 = 1024;  // samples per kernel call (the slow list stays small)

// No fix of stream 2's normals (normals_rows2 writes the rows directly).
struct NoFix {
  double operator()(std::uint64_t, int, double z) const { return z; }
};

// Stream 2's normals, parameter-major like normals_rows: value (r, sample j) at base[r * ld + j] =
// scale[r] z (scale may be null: 1). With a Fix other than NoFix, z is first replaced by
// fix(i, r, z) (the truncnormal's redraws), then scaled.
template <class Fix = NoFix>
void normals_rows2(int k, std::uint64_t seed, std::uint64_t first, Eigen::Index count, double* base, std::size_t ld,
                   const double* scale, Fix&& fix = Fix{}) {
  constexpr bool fixing = !std::is_same_v<std::decay_t<Fix>, NoFix>;
  std::uint64_t keys[20];
  round_keys32(seed, keys);
  Scratch2& sc = scratch2();
  if (sc.slow.size() < 2 * kTile2) sc.slow.resize(2 * kTile2);
  if (sc.slow_v.size() < 2 * kTile2) sc.slow_v.resize(2 * kTile2);
  if (sc.spare.size() < static_cast<std::size_t>(kTile2)) sc.spare.resize(kTile2);
  const int calls = (k + 1) / 2;
  for (Eigen::Index t0 = 0; t0 < count; t0 += kTile2) {
    const std::size_t n = static_cast<std::size_t>(std::min(kTile2, count - t0));
    for (int j = 0; j < calls; ++j) {
      const int r0 = 2 * j, r1 = 2 * j + 1;
      double* row0 = base + static_cast<std::size_t>(r0) * ld + t0;
      double* row1 = r1 < k ? base + static_cast<std::size_t>(r1) * ld + t0 : sc.spare.data();
      // Unscaled when the values are fixed afterwards (the fix sees z itself).
      const double c0 = fixing || scale == nullptr ? 1.0 : scale[r0];
      const double c1 = fixing || scale == nullptr || r1 >= k ? 1.0 : scale[r1];
      std::size_t ns = 0;
      zig_rows_simd(first + static_cast<std::uint64_t>(t0), n, static_cast<std::uint64_t>(j), keys, row0, row1, c0, c1,
                    sc.slow.data(), sc.slow_v.data(), &ns);
      for (std::size_t e = 0; e < ns; ++e) {
        const std::size_t q = sc.slow[e] >> 1;
        const int h = static_cast<int>(sc.slow[e] & 1);
        const int r = h ? r1 : r0;
        if (r >= k) continue;
        const std::uint64_t i = first + static_cast<std::uint64_t>(t0) + q;
        SubStream2 sub(seed, i, static_cast<std::uint32_t>(r), kZigSlow);
        const double z = zig2(sc.slow_v[e], sub);
        (h ? row1 : row0)[q] = (h ? c1 : c0) * z;
      }
      if constexpr (fixing)
        for (int r = r0; r <= r1 && r < k; ++r) {
          double* row = r == r0 ? row0 : row1;
          const double c = scale == nullptr ? 1.0 : scale[r];
          for (std::size_t q = 0; q < n; ++q) row[q] = c * fix(first + static_cast<std::uint64_t>(t0) + q, r, row[q]);
        }
    }
  }
}

// Stream 2's uniforms on [-1, 1] times scale[r], parameter-major: parameter r = value r % 2 of call r / 2.
void uniforms_rows2(int m, std::uint64_t seed, std::uint64_t first, Eigen::Index count, double* base, std::size_t ld,
                    const double* scale) {
  std::uint64_t keys[20];
  round_keys32(seed, keys);
  Scratch2& sc = scratch2();
  if (sc.words.size() < 2 * static_cast<std::size_t>(kTile2)) sc.words.resize(2 * kTile2);
  for (Eigen::Index t0 = 0; t0 < count; t0 += kTile2) {
    const std::size_t n = static_cast<std::size_t>(std::min(kTile2, count - t0));
    for (int j = 0; j < (m + 1) / 2; ++j) {
      philox32_pairs_simd(first + static_cast<std::uint64_t>(t0), n, static_cast<std::uint64_t>(j), 0, keys,
                          sc.words.data());
      for (int h = 0; h < 2 && 2 * j + h < m; ++h) {
        const int r = 2 * j + h;
        const std::uint64_t* V = sc.words.data() + h * n;
        double* row = base + static_cast<std::size_t>(r) * ld + t0;
        for (std::size_t q = 0; q < n; ++q) row[q] = scale[r] * uneg11(V[q]);
      }
    }
  }
}

// Stream 2's truncated standard normal on [-a, a], a < sqrt(pi/2): uniform proposals x = a v
// accepted with probability exp(-x^2 / 2), from the sub-stream (i, r, 3).
double trunc_uniform2(std::uint64_t seed, std::uint64_t i, int r, double a) {
  SubStream2 sub(seed, i, static_cast<std::uint32_t>(r), kTruncUniform2);
  for (int attempt = 0; attempt < 200000; ++attempt) {
    const double x = a * uneg11(sub.next());
    if (u01(sub.next()) <= std::exp(-0.5 * x * x)) return x;
  }
  throw std::runtime_error("truncnormal rejection sampling did not terminate");
}

// Stream 2's truncated standard normal on [-a, a], a >= sqrt(pi/2), for a main normal z outside:
// normal proposals from the sub-stream (i, r, 2) (the first that falls inside).
double trunc_redraw2(std::uint64_t seed, std::uint64_t i, int r, double a) {
  SubStream2 sub(seed, i, static_cast<std::uint32_t>(r), kTruncNormal2);
  for (int attempt = 0; attempt < 100000; ++attempt) {
    const double z = zig2(sub.next(), sub);
    if (std::abs(z) <= a) return z;
  }
  throw std::runtime_error("truncnormal rejection sampling did not terminate");
}

// Stream 2's draws of a spec (m parameters) for samples [first, first + count), parameter-major.
void draw_rows2(Distribution dist, double a, const VecX& scale, std::uint64_t seed, std::uint64_t first,
                Eigen::Index count, double* base, std::size_t ld) {
  const int m = static_cast<int>(scale.size());
  const double* sc = scale.data();
  switch (dist) {
    case Distribution::normal:
      normals_rows2(m, seed, first, count, base, ld, sc);
      break;
    case Distribution::uniform:
      uniforms_rows2(m, seed, first, count, base, ld, sc);
      break;
    case Distribution::truncnormal:
      if (a >= kSqrtHalfPi) {
        normals_rows2(m, seed, first, count, base, ld, sc, [&](std::uint64_t i, int r, double z) {
          return std::abs(z) <= a ? z : trunc_redraw2(seed, i, r, a);
        });
      } else {
        for (int r = 0; r < m; ++r)
          for (Eigen::Index j = 0; j < count; ++j)
            base[static_cast<std::size_t>(r) * ld + j] =
                sc[r] * trunc_uniform2(seed, first + static_cast<std::uint64_t>(j), r, a);
      }
      break;
  }
}

}  // namespace

void philox_block(std::uint64_t seed, std::uint64_t c0, std::uint64_t c1, std::uint64_t c2, std::uint64_t c3,
                  std::uint64_t out[4]) {
  const auto r = philox(seed, c0, c1, c2, c3);
  for (int w = 0; w < 4; ++w) out[w] = r[w];
}

void box_muller(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n) {
  box_muller_simd(a, b, z0, z1, n);
}

void draw_normals_rows(int k, std::uint64_t seed, std::uint64_t first, std::ptrdiff_t count, double* base,
                       std::size_t ld, int stream) {
  if (stream == 2)
    normals_rows2(k, seed, first, count, base, ld, nullptr);
  else
    normals_rows(k, seed, first, count, base, ld, nullptr);
}

double zig_tail(double s, std::uint64_t seed, std::uint64_t i, std::uint32_t r, std::uint32_t purpose) {
  SubStream2 sub(seed, i, r, purpose);
  return tail2(s, sub);
}

double log_kernel(double x) {
  const v2d r = vlog(splat(x));
  return r[0];
}

void sincos_kernel(double x, double* s, double* c) {
  v2d vs, vc;
  vsincos(splat(x), vs, vc);
  *s = vs[0];
  *c = vc[0];
}

ErrorDrawer::ErrorDrawer(const ErrorSpec& spec) : dist_(spec.distribution), a_(spec.k_sigma), stream_(spec.stream) {
  spec.validate();
  scale_ = dist_ == Distribution::uniform ? spec.tolerance : spec.sigma();
}

void ErrorDrawer::draw(std::uint64_t seed, std::uint64_t first, Eigen::Ref<MatX> E) const {
  const int m = size();
  if (E.rows() != m)
    throw InvalidArgument("E must have " + std::to_string(m) + " rows (one per tolerance), got " +
                          std::to_string(E.rows()));
  draw_strided(seed, first, E.cols(), E.data(), E.outerStride(), 1);
}

void ErrorDrawer::draw_strided(std::uint64_t seed, std::uint64_t first, Eigen::Index count, double* base,
                               Eigen::Index sj, Eigen::Index sr) const {
  const int m = size();
  if (count == 0) return;
  const double* sc = scale_.data();
  if (stream_ == 2) {
    if (sj == 1 && sr >= count) {  // parameter-major rows
      draw_rows2(dist_, a_, scale_, seed, first, count, base, static_cast<std::size_t>(sr));
    } else {  // through parameter-major scratch (the same numbers)
      thread_local std::vector<double> rows;
      const std::size_t ld = static_cast<std::size_t>(count);
      if (rows.size() < ld * static_cast<std::size_t>(m)) rows.resize(ld * static_cast<std::size_t>(m));
      draw_rows2(dist_, a_, scale_, seed, first, count, rows.data(), ld);
      for (int r = 0; r < m; ++r)
        for (Eigen::Index j = 0; j < count; ++j) base[j * sj + r * sr] = rows[static_cast<std::size_t>(r) * ld + j];
    }
    return;
  }
  switch (dist_) {
    case Distribution::normal:
      if (sj == 1 && sr >= count) {  // parameter-major rows
        normals_rows(m, seed, first, count, base, static_cast<std::size_t>(sr), sc);
      } else {
        normals_tiled(m, seed, first, count,
                      [&](Eigen::Index j, int r, double z) { base[j * sj + r * sr] = sc[r] * z; });
      }
      break;
    case Distribution::truncnormal:
      if (a_ >= kSqrtHalfPi) {
        const double a = a_;
        normals_tiled(m, seed, first, count, [&](Eigen::Index j, int r, double z) {
          if (!(std::abs(z) <= a)) z = trunc_redraw_normal(seed, first + static_cast<std::uint64_t>(j), r, a);
          base[j * sj + r * sr] = sc[r] * z;
        });
      } else {
        for (Eigen::Index j = 0; j < count; ++j) {
          const std::uint64_t i = first + static_cast<std::uint64_t>(j);
          for (int r = 0; r < m; ++r) base[j * sj + r * sr] = sc[r] * trunc_draw_uniform(seed, i, r, a_);
        }
      }
      break;
    case Distribution::uniform: {
      if (sj == 1 && sr >= count) {  // parameter-major rows
        uniforms_rows(m, seed, first, count, base, static_cast<std::size_t>(sr), sc);
        break;
      }
      const int calls = (m + 3) / 4;
      for (Eigen::Index j = 0; j < count; ++j) {
        const std::uint64_t i = first + static_cast<std::uint64_t>(j);
        for (int c = 0; c < calls; ++c) {
          const auto r = philox(seed, i, static_cast<std::uint64_t>(c), 0, 0);
          for (int w = 0; w < 4 && 4 * c + w < m; ++w) base[j * sj + (4 * c + w) * sr] = sc[4 * c + w] * uneg11(r[w]);
        }
      }
      break;
    }
  }
}

}  // namespace detail

void draw_errors(const ErrorSpec& spec, std::uint64_t seed, std::uint64_t sample_index, double* out) {
  if (out == nullptr) throw InvalidArgument("draw_errors: out must not be null");
  const detail::ErrorDrawer drawer(spec);
  drawer.draw(seed, sample_index, Eigen::Map<MatX>(out, drawer.size(), 1));
}

void draw_errors_block(const ErrorSpec& spec, std::uint64_t seed, std::uint64_t first, Eigen::Ref<MatX> E) {
  const detail::ErrorDrawer drawer(spec);
  drawer.draw(seed, first, E);
}

void draw_normals_block(int k, std::uint64_t seed, std::uint64_t first, Eigen::Ref<MatX> Z, int stream) {
  if (k < 1) throw InvalidArgument("draw_normals_block: k must be >= 1, got " + std::to_string(k));
  check_stream(stream, "draw_normals_block: stream");
  if (Z.rows() != k)
    throw InvalidArgument("draw_normals_block: Z must have k = " + std::to_string(k) + " rows, got " +
                          std::to_string(Z.rows()));
  if (Z.cols() == 0) return;
  double* base = Z.data();
  const Eigen::Index ld = Z.outerStride();
  if (stream == 2) {
    ErrorSpec spec;
    spec.tolerance = VecX::Constant(k, 3.0);  // sigma = 1
    spec.stream = 2;
    detail::ErrorDrawer(spec).draw_strided(seed, first, Z.cols(), base, ld, 1);
    return;
  }
  detail::normals_tiled(k, seed, first, Z.cols(), [&](Eigen::Index j, int r, double z) { base[j * ld + r] = z; });
}

}  // namespace pkmsens
