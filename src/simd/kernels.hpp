// Width-generic SIMD kernels of the random draws (internal; included by one translation unit
// per dispatch target: sse2.cpp, avx2.cpp, avx512.cpp, each compiled for its instruction set).
//
// Bit-identity across targets: every lane runs the same sequence of IEEE-754 operations
// (+, -, *, /, sqrt, exact integer<->double conversions, bit masks), the library is compiled
// with -ffp-contract=off (no fused multiply-add contraction, which would round differently on
// the targets that have FMA), and no operation depends on the vector width. So a draw depends
// only on its Philox words, whichever target computes it; tests/cpp/test_simd_draw.cpp forces
// every target the machine supports and compares bit for bit.
//
// The kernels are the fdlibm polynomials (log: e_log.c, sin/cos: k_sin.c, k_cos.c), < 1 ulp.
// Random stream 2 (zig_rows_n, philox32_pairs_n) is integer arithmetic, exact integer-to-double
// conversions, one table lookup and one multiplication per normal: the same bits on every target.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstring>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include <pkmsens/ziggurat_table.hpp>

namespace pkmsens {
namespace detail {
namespace PKMSENS_SIMD_NS {

template <int W>
struct Vec {
  typedef double d __attribute__((vector_size(8 * W)));
  typedef std::uint64_t u __attribute__((vector_size(8 * W)));
  typedef std::int64_t i __attribute__((vector_size(8 * W)));
};

template <int W>
struct Kern {
  typedef typename Vec<W>::d vd;
  typedef typename Vec<W>::u vu;
  typedef typename Vec<W>::i vi;

  static __attribute__((always_inline)) inline vd D(double x) { return x - vd{}; }
  static __attribute__((always_inline)) inline vu U(std::uint64_t x) { return x + vu{}; }
  static __attribute__((always_inline)) inline vd as_d(vu x) { return (vd)x; }
  static __attribute__((always_inline)) inline vu as_u(vd x) { return (vu)x; }

  // Whether any lane of a comparison mask (lanes 0 or -1) is set: one instruction or two.
  static __attribute__((always_inline)) inline bool any(vi m) {
#if defined(__x86_64__) || defined(__i386__)
    if constexpr (W == 2) {
      return _mm_movemask_pd((__m128d)m) != 0;
    } else if constexpr (W == 4) {
      return _mm256_movemask_pd((__m256d)m) != 0;
    } else {
      return _mm512_test_epi64_mask((__m512i)m, (__m512i)m) != 0;
    }
#else
    bool r = false;
    for (int k = 0; k < W; ++k) r |= m[k] != 0;
    return r;
#endif
  }

  // IEEE square root (correctly rounded on every target).
  static __attribute__((always_inline)) inline vd vsqrt(vd x) {
#if defined(__x86_64__) || defined(__i386__)
    if constexpr (W == 2) {
      return (vd)_mm_sqrt_pd((__m128d)x);
    } else if constexpr (W == 4) {
      return (vd)_mm256_sqrt_pd((__m256d)x);
    } else {
      return (vd)_mm512_sqrt_pd((__m512d)x);
    }
#else
    vd r;
    for (int k = 0; k < W; ++k) r[k] = __builtin_sqrt(x[k]);
    return r;
#endif
  }

  // Exact conversion of integers < 2^52 to double (magic-number trick).
  static __attribute__((always_inline)) inline vd u52_to_d(vu x) {
    return as_d(x | U(0x4330000000000000ULL)) - D(0x1p52);
  }

  // ln(x) for positive normal x.
  static __attribute__((always_inline)) inline vd vlog(vd x) {
    const double Lg1 = 6.666666666666735130e-01, Lg2 = 3.999999999940941908e-01, Lg3 = 2.857142874366239149e-01,
                 Lg4 = 2.222219843214978396e-01, Lg5 = 1.818357216161805012e-01, Lg6 = 1.531383769920937332e-01,
                 Lg7 = 1.479819860511658591e-01;
    const double ln2_hi = 6.93147180369123816490e-01, ln2_lo = 1.90821492927058770002e-10;
    const vu bits = as_u(x);
    const vu eb = bits >> 52;
    vd m = as_d((bits & U(0x000fffffffffffffULL)) | U(0x3ff0000000000000ULL));  // [1, 2)
    const vi big = m > D(1.41421356237309504880);
    const vu bigu = (vu)big;
    m = as_d((as_u(m * D(0.5)) & bigu) | (as_u(m) & ~bigu));  // [sqrt(1/2), sqrt(2))
    const vd k = u52_to_d(eb - bigu) - D(1023.0);
    const vd f = m - D(1.0);
    const vd s = f / (D(2.0) + f);
    const vd z = s * s;
    const vd w = z * z;
    const vd t1 = w * (D(Lg2) + w * (D(Lg4) + w * D(Lg6)));
    const vd t2 = z * (D(Lg1) + w * (D(Lg3) + w * (D(Lg5) + w * D(Lg7))));
    const vd R = t2 + t1;
    const vd hfsq = D(0.5) * f * f;
    return k * D(ln2_hi) - ((hfsq - (s * (hfsq + R) + k * D(ln2_lo))) - f);
  }

  // sin and cos of y, |y| <= pi/4.
  static __attribute__((always_inline)) inline void vsincos(vd y, vd& sn, vd& cs) {
    const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03, S3 = -1.98412698298579493134e-04,
                 S4 = 2.75573137070700676789e-06, S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
    const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03, C3 = 2.48015872894767294178e-05,
                 C4 = -2.75573143513906633035e-07, C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
    const vd z = y * y;
    const vd w = z * z;
    const vd rs = D(S2) + z * (D(S3) + z * D(S4)) + z * w * (D(S5) + z * D(S6));
    const vd v = z * y;
    sn = y + v * (D(S1) + z * rs);
    const vd rc = z * (D(C1) + z * (D(C2) + z * D(C3))) + w * w * (D(C4) + z * (D(C5) + z * D(C6)));
    const vd hz = D(0.5) * z;
    const vd ww = D(1.0) - hz;
    cs = ww + (((D(1.0) - ww) - hz) + z * rc);
  }

  // ---- Philox4x64-10 on W counters at once (lanes independent; integer ops only) ----
  // Low 32 bits of each lane times low 32 bits of each lane, as 64-bit products (pmuludq).
  static __attribute__((always_inline)) inline vu mul32(vu a, vu b) {
#if defined(__x86_64__) || defined(__i386__)
    if constexpr (W == 2) {
      return (vu)_mm_mul_epu32((__m128i)a, (__m128i)b);
    } else if constexpr (W == 4) {
      return (vu)_mm256_mul_epu32((__m256i)a, (__m256i)b);
    } else {
      return (vu)_mm512_mul_epu32((__m512i)a, (__m512i)b);
    }
#else
    const vu m32 = U(0xffffffffULL);
    return (a & m32) * (b & m32);
#endif
  }

  // hi:lo = a * b for a constant a, from four 32 x 32 -> 64-bit products.
  static __attribute__((always_inline)) inline void mulhilo(std::uint64_t a, vu b, vu& hi, vu& lo) {
    const vu m32 = U(0xffffffffULL);
    const vu alo = U(a & 0xffffffffULL), ahi = U(a >> 32);
    const vu bhi = b >> 32;
    const vu p00 = mul32(alo, b), p01 = mul32(alo, bhi), p10 = mul32(ahi, b), p11 = mul32(ahi, bhi);
    // Schoolbook with the carries folded in order (no partial sum overflows 64 bits).
    const vu t = p10 + (p00 >> 32);
    const vu u = p01 + (t & m32);
    hi = p11 + (t >> 32) + (u >> 32);
    lo = (u << 32) | (p00 & m32);
  }

  // out[w][q] = word w of Philox4x64-10((c0[q], c1[q], c2, c3), (k0, k1)) for q < W.
  static __attribute__((always_inline)) inline void philox(vu& x0, vu& x1, vu& x2, vu& x3, std::uint64_t k0,
                                                           std::uint64_t k1) {
    for (int r = 0; r < 10; ++r) {
      if (r > 0) {
        k0 += 0x9E3779B97F4A7C15ULL;
        k1 += 0xBB67AE8584CAA73BULL;
      }
      vu hi0, lo0, hi1, lo1;
      mulhilo(0xD2E7470EE14C6C93ULL, x0, hi0, lo0);
      mulhilo(0xCA5A826395121157ULL, x2, hi1, lo1);
      const vu y0 = hi1 ^ x1 ^ U(k0), y2 = hi0 ^ x3 ^ U(k1);
      x0 = y0;
      x1 = lo1;
      x2 = y2;
      x3 = lo0;
    }
  }

  // Philox words of the counters (c0[q], c1[q], c2, c3), q < n, key (k0, k1): word w of
  // counter q into out[w * n + q].
  // G independent groups of W counters per round trip: the multiplies of one group wait for the
  // previous round, so several groups in flight keep the vector units busy.
  template <int G>
  static __attribute__((always_inline)) inline void philox_groups(vu* x0, vu* x1, vu* x2, vu* x3, std::uint64_t k0,
                                                                  std::uint64_t k1) {
    for (int r = 0; r < 10; ++r) {
      if (r > 0) {
        k0 += 0x9E3779B97F4A7C15ULL;
        k1 += 0xBB67AE8584CAA73BULL;
      }
      for (int g = 0; g < G; ++g) {
        vu hi0, lo0, hi1, lo1;
        mulhilo(0xD2E7470EE14C6C93ULL, x0[g], hi0, lo0);
        mulhilo(0xCA5A826395121157ULL, x2[g], hi1, lo1);
        const vu y0 = hi1 ^ x1[g] ^ U(k0), y2 = hi0 ^ x3[g] ^ U(k1);
        x0[g] = y0;
        x1[g] = lo1;
        x2[g] = y2;
        x3[g] = lo0;
      }
    }
  }

  static void philox_n(const std::uint64_t* c0, const std::uint64_t* c1, std::uint64_t c2, std::uint64_t c3,
                       std::uint64_t k0, std::uint64_t k1, std::size_t n, std::uint64_t* out) {
    std::size_t p = 0;
    constexpr int G = 4;
    for (; p + G * W <= n; p += G * W) {
      vu x0[G], x1[G], x2[G], x3[G];
      for (int g = 0; g < G; ++g) {
        x2[g] = U(c2);
        x3[g] = U(c3);
        std::memcpy(&x0[g], c0 + p + g * W, sizeof(vu));
        std::memcpy(&x1[g], c1 + p + g * W, sizeof(vu));
      }
      philox_groups<G>(x0, x1, x2, x3, k0, k1);
      for (int g = 0; g < G; ++g) {
        std::memcpy(out + p + g * W, &x0[g], sizeof(vu));
        std::memcpy(out + n + p + g * W, &x1[g], sizeof(vu));
        std::memcpy(out + 2 * n + p + g * W, &x2[g], sizeof(vu));
        std::memcpy(out + 3 * n + p + g * W, &x3[g], sizeof(vu));
      }
    }
    for (; p + W <= n; p += W) {
      vu x0, x1, x2 = U(c2), x3 = U(c3);
      std::memcpy(&x0, c0 + p, sizeof x0);
      std::memcpy(&x1, c1 + p, sizeof x1);
      philox(x0, x1, x2, x3, k0, k1);
      std::memcpy(out + p, &x0, sizeof x0);
      std::memcpy(out + n + p, &x1, sizeof x1);
      std::memcpy(out + 2 * n + p, &x2, sizeof x2);
      std::memcpy(out + 3 * n + p, &x3, sizeof x3);
    }
    if (p < n) {
      vu x0 = U(c0[p]), x1 = U(c1[p]), x2 = U(c2), x3 = U(c3);
      for (std::size_t q = 0; p + q < n; ++q) {
        x0[q] = c0[p + q];
        x1[q] = c1[p + q];
      }
      philox(x0, x1, x2, x3, k0, k1);
      for (std::size_t q = 0; p + q < n; ++q) {
        out[p + q] = x0[q];
        out[n + p + q] = x1[q];
        out[2 * n + p + q] = x2[q];
        out[3 * n + p + q] = x3[q];
      }
    }
  }

  // out (6 x count, column j at out + 6 j) = J (6 x m, column-major) times E (m x count,
  // parameter-major: E[k * ldE + j]). Each output is sum_k J(r, k) E(k, j) added in order
  // k = 0, 1, ... (lanes are samples), so it does not depend on the target or on count.
  // With a and o not null, also a[j] = norm3(out(0:3, j)), o[j] = norm3(out(3:6, j)) from the sums
  // in the lanes (as norms6_n computes them: the same bits).
  static __attribute__((always_inline)) inline void norms_of(const vd* acc, double* a, double* o,
                                                             double (*norm3)(const double*)) {
    const vd sa = acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2];
    const vd so = acc[3] * acc[3] + acc[4] * acc[4] + acc[5] * acc[5];
    const vd na = vsqrt(sa), no = vsqrt(so);
    std::memcpy(a, &na, sizeof na);
    std::memcpy(o, &no, sizeof no);
    const vi bad = ~((sa > D(0x1p-960)) & (sa < D(0x1p960)) & (so > D(0x1p-960)) & (so < D(0x1p960)));
    if (any(bad))
      for (int q = 0; q < W; ++q) {
        double x[6];
        for (int r = 0; r < 6; ++r) x[r] = acc[r][q];
        a[q] = norm3(x);
        o[q] = norm3(x + 3);
      }
  }

  // acc[r] = sum_k J(r, k) E(k, j .. j + W - 1), added in order k = 0, 1, ...
  static __attribute__((always_inline)) inline void sums6(const double* J, int m, const double* E, std::size_t ldE,
                                                          std::size_t j, vd* acc) {
    for (int r = 0; r < 6; ++r) acc[r] = D(0.0);
    for (int k = 0; k < m; ++k) {
      vd e;
      std::memcpy(&e, E + static_cast<std::size_t>(k) * ldE + j, sizeof e);
      for (int r = 0; r < 6; ++r) acc[r] = acc[r] + D(J[6 * k + r]) * e;
    }
  }

  // out may be null when a and o are not (the norms only).
  static void linear6_n(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                        double* a = nullptr, double* o = nullptr, double (*norm3)(const double*) = nullptr) {
    std::size_t j = 0;
    for (; j + 2 * W <= count; j += 2 * W) {  // two vectors of samples: twelve independent sums
      vd acc[6], acc2[6];
      for (int r = 0; r < 6; ++r) acc[r] = acc2[r] = D(0.0);
      for (int k = 0; k < m; ++k) {
        vd e, e2;
        std::memcpy(&e, E + static_cast<std::size_t>(k) * ldE + j, sizeof e);
        std::memcpy(&e2, E + static_cast<std::size_t>(k) * ldE + j + W, sizeof e2);
        for (int r = 0; r < 6; ++r) {
          const vd jr = D(J[6 * k + r]);
          acc[r] = acc[r] + jr * e;
          acc2[r] = acc2[r] + jr * e2;
        }
      }
      if (out != nullptr)
        for (int q = 0; q < W; ++q)
          for (int r = 0; r < 6; ++r) {
            out[6 * (j + q) + r] = acc[r][q];
            out[6 * (j + W + q) + r] = acc2[r][q];
          }
      if (a != nullptr) {
        norms_of(acc, a + j, o + j, norm3);
        norms_of(acc2, a + j + W, o + j + W, norm3);
      }
    }
    for (; j + W <= count; j += W) {
      vd acc[6];
      sums6(J, m, E, ldE, j, acc);
      if (out != nullptr)
        for (int q = 0; q < W; ++q)
          for (int r = 0; r < 6; ++r) out[6 * (j + q) + r] = acc[r][q];
      if (a != nullptr) norms_of(acc, a + j, o + j, norm3);
    }
    for (; j < count; ++j) {  // the tail: the same operations, one sample at a time
      double acc[6] = {0, 0, 0, 0, 0, 0};
      for (int k = 0; k < m; ++k) {
        const double e = E[static_cast<std::size_t>(k) * ldE + j];
        for (int r = 0; r < 6; ++r) acc[r] = acc[r] + J[6 * k + r] * e;
      }
      if (out != nullptr)
        for (int r = 0; r < 6; ++r) out[6 * j + r] = acc[r];
      if (a != nullptr) {
        a[j] = norm3(acc);
        o[j] = norm3(acc + 3);
      }
    }
  }

  // The norms of the Monte Carlo outputs (6 x count, column-major): a[j] = |X(0:3, j)|,
  // o[j] = |X(3:6, j)| as detail::norm3 computes them (the same sum of squares in the same
  // order and a correctly rounded sqrt; a lane whose sum of squares is outside
  // (2^-960, 2^960) takes norm3's scaled formula). Then the extremes and the counts <= the
  // thresholds of the n values (min, max and counts are exact, so the lanes do not change them).
  static void norms6_n(const double* X, std::size_t count, double* a, double* o, double (*norm3)(const double*)) {
    std::size_t j = 0;
    for (; j + W <= count; j += W) {
      vd x[6];
      for (int r = 0; r < 6; ++r)
        for (int q = 0; q < W; ++q) x[r][q] = X[6 * (j + q) + r];
      norms_of(x, a + j, o + j, norm3);
    }
    for (; j < count; ++j) {
      a[j] = norm3(X + 6 * j);
      o[j] = norm3(X + 6 * j + 3);
    }
  }

  static void extremes_n(const double* x, std::size_t n, double threshold, double* lo, double* hi,
                         std::uint64_t* count_le) {
    vd vlo = D(*lo), vhi = D(*hi);
    vi le = vi{};
    const vd t = D(threshold);
    std::size_t j = 0;
    for (; j + W <= n; j += W) {
      vd v;
      std::memcpy(&v, x + j, sizeof v);
      const vu below = (vu)(v < vlo), above = (vu)(v > vhi);
      vlo = as_d((as_u(v) & below) | (as_u(vlo) & ~below));
      vhi = as_d((as_u(v) & above) | (as_u(vhi) & ~above));
      le = le - (v <= t);  // a true comparison is -1 per lane
    }
    double l = *lo, h = *hi;
    std::uint64_t c = 0;
    for (int q = 0; q < W; ++q) {
      l = vlo[q] < l ? vlo[q] : l;
      h = vhi[q] > h ? vhi[q] : h;
      c += static_cast<std::uint64_t>(le[q]);
    }
    for (; j < n; ++j) {
      l = x[j] < l ? x[j] : l;
      h = x[j] > h ? x[j] : h;
      c += x[j] <= threshold ? 1 : 0;
    }
    *lo = l;
    *hi = h;
    *count_le += c;
  }

  // Exact sums of y = x[j] * scale and of y * y over the n values (x >= 0, finite, y * y finite),
  // for the values whose biased binary exponent is >= e1 (y) or >= e2 (y * y), e1, e2 >= 1 and
  // each at least the largest exponent - 11: such a value is m 2^(e - 1) 2^-1074 with m < 2^53,
  // so m 2^(e - e0) < 2^64 and the sum is (lo + 2^32 hi) 2^(e0 - 1) 2^-1074, lo and hi the sums
  // of its 32-bit halves (< 2^43 for n <= 2048). sums = {lo(y), hi(y), lo(y^2), hi(y^2)}. Zeros
  // add nothing; the indices of the values with a smaller exponent in either stream (or a
  // subnormal) go to slow[0 .. *nslow), ascending, for the caller to add otherwise. Integer
  // sums: the lanes and their order do not change them.
  static __attribute__((always_inline)) inline void exact_part(vd y, vi e0, vu& lo, vu& hi, vi& bad) {
    const vu bits = as_u(y) & U(0x7fffffffffffffffULL);
    const vi e = (vi)(bits >> 52);
    const vi fast = e >= e0;
    const vi zero = (vi)bits == (vi)U(0);
    const vu m = (bits & U(0x000fffffffffffffULL)) | U(0x0010000000000000ULL);
    const vu sh = (vu)((e - e0) & fast);
    const vu v = (m << sh) & (vu)fast;
    lo += v & U(0xffffffffULL);
    hi += v >> 32;
    bad |= ~fast & ~zero;
  }

  static void exact_sums_n(const double* x, std::size_t n, double scale, int e1, int e2, std::uint64_t* sums,
                           std::uint32_t* slow, std::size_t* nslow) {
    vu lo1 = U(0), hi1 = U(0), lo2 = U(0), hi2 = U(0);
    const vi E1 = (vi)U(static_cast<std::uint64_t>(e1)), E2 = (vi)U(static_cast<std::uint64_t>(e2));
    std::size_t ns = 0;
    std::size_t j = 0;
    for (; j + W <= n; j += W) {
      vd v;
      std::memcpy(&v, x + j, sizeof v);
      const vd y = v * D(scale);
      vi bad = (vi)U(0);
      exact_part(y, E1, lo1, hi1, bad);
      exact_part(y * y, E2, lo2, hi2, bad);
      if (any(bad))
        for (int q = 0; q < W; ++q)
          if (bad[q] != 0) slow[ns++] = static_cast<std::uint32_t>(j + q);
    }
    if (j < n) {  // the tail, padded with zeros (which add nothing)
      vd v = D(0.0);
      for (std::size_t q = 0; j + q < n; ++q) v[q] = x[j + q];
      const vd y = v * D(scale);
      vi bad = (vi)U(0);
      exact_part(y, E1, lo1, hi1, bad);
      exact_part(y * y, E2, lo2, hi2, bad);
      for (std::size_t q = 0; j + q < n; ++q)
        if (bad[q] != 0) slow[ns++] = static_cast<std::uint32_t>(j + q);
    }
    std::uint64_t s[4] = {0, 0, 0, 0};
    for (int q = 0; q < W; ++q) {
      s[0] += lo1[q];
      s[1] += hi1[q];
      s[2] += lo2[q];
      s[3] += hi2[q];
    }
    for (int k = 0; k < 4; ++k) sums[k] = s[k];
    *nslow = ns;
  }

  // The fine-histogram bins of the n norms x >= 0 (finite): F for x > range (the overflow),
  // else min(trunc(min(x inv_w, F)), F - 1), as the scalar code computes them.
  static void bins_n(const double* x, std::size_t n, double inv_w, double range, std::uint32_t F, std::uint32_t* out) {
    const vd Fd = D(static_cast<double>(F)), r = D(range), iw = D(inv_w);
    const vi last = (vi)U(F - 1), over = (vi)U(F);
    std::size_t j = 0;
    for (; j + W <= n; j += W) {
      vd v;
      std::memcpy(&v, x + j, sizeof v);
      const vd t = v * iw;
      const vu lt = (vu)(t < Fd);
      const vd tc = as_d((as_u(t) & lt) | (as_u(Fd) & ~lt));
      vi b = __builtin_convertvector(tc, vi);  // truncation toward zero (tc >= 0)
      const vi small = b < last;
      b = (b & small) | (last & ~small);
      const vi big = (vi)(v > r);
      b = (over & big) | (b & ~big);
      for (int q = 0; q < W; ++q) out[j + q] = static_cast<std::uint32_t>(b[q]);
    }
    for (; j < n; ++j) {
      const double t = x[j] * inv_w;
      const std::uint64_t b = static_cast<std::uint64_t>(t < static_cast<double>(F) ? t : static_cast<double>(F));
      out[j] = x[j] > range ? F : static_cast<std::uint32_t>(b < F - 1 ? b : F - 1);
    }
  }

  // linear6_n with the outputs row-major: out[r * ldo + j] (the same sums, so the same bits).
  static void linear6_rows_n(const double* J, int m, const double* E, std::size_t ldE, std::size_t count, double* out,
                             std::size_t ldo) {
    std::size_t j = 0;
    for (; j + W <= count; j += W) {
      vd acc[6];
      sums6(J, m, E, ldE, j, acc);
      for (int r = 0; r < 6; ++r) std::memcpy(out + static_cast<std::size_t>(r) * ldo + j, &acc[r], sizeof acc[r]);
    }
    for (; j < count; ++j) {
      double acc[6] = {0, 0, 0, 0, 0, 0};
      for (int k = 0; k < m; ++k) {
        const double e = E[static_cast<std::size_t>(k) * ldE + j];
        for (int r = 0; r < 6; ++r) acc[r] = acc[r] + J[6 * k + r] * e;
      }
      for (int r = 0; r < 6; ++r) out[static_cast<std::size_t>(r) * ldo + j] = acc[r];
    }
  }

  // Box-Muller on one vector of pairs (see src/random.cpp for the word layout).
  static __attribute__((always_inline)) inline void box_muller(vu a, vu b, vd& z0, vd& z1) {
    const vd hi = u52_to_d(a >> 32);
    const vd lo = u52_to_d(a & U(0xffffffffULL));
    const vd u = (hi + (lo + D(0.5)) * D(0x1p-32)) * D(0x1p-32);
    const vd r = vsqrt(D(-2.0) * vlog(u));
    const vu q = b >> 62;
    const vd f = as_d(((b >> 10) & U(0x000fffffffffffffULL)) | U(0x3ff0000000000000ULL));
    const vd y = (f - D(1.5)) * D(1.57079632679489661923);
    vd s, c;
    vsincos(y, s, c);
    const vu swap = U(0) - (q & U(1));
    vu x_bits = (as_u(c) & ~swap) | (as_u(s) & swap);
    vu y_bits = (as_u(s) & ~swap) | (as_u(c) & swap);
    x_bits ^= (((q + U(1)) >> 1) & U(1)) << 63;
    y_bits ^= (q >> 1) << 63;
    z0 = r * as_d(x_bits);
    z1 = r * as_d(y_bits);
  }

  // z0[p], z1[p] for the n pairs (a[p], b[p]), times c0 and c1 (a multiplication by 1 is exact);
  // the tail is padded (lanes are independent).
  static void box_muller_n(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n,
                           double c0 = 1.0, double c1 = 1.0) {
    const vd k0 = D(c0), k1 = D(c1);
    std::size_t p = 0;
    for (; p + W <= n; p += W) {
      vu va, vb;
      std::memcpy(&va, a + p, sizeof va);
      std::memcpy(&vb, b + p, sizeof vb);
      vd x, y;
      box_muller(va, vb, x, y);
      x = k0 * x;
      y = k1 * y;
      std::memcpy(z0 + p, &x, sizeof x);
      std::memcpy(z1 + p, &y, sizeof y);
    }
    if (p < n) {
      vu va = U(a[p]), vb = U(b[p]);
      for (std::size_t q = 0; p + q < n; ++q) {
        va[q] = a[p + q];
        vb[q] = b[p + q];
      }
      vd x, y;
      box_muller(va, vb, x, y);
      x = k0 * x;
      y = k1 * y;
      for (std::size_t q = 0; p + q < n; ++q) {
        z0[p + q] = x[q];
        z1[p + q] = y[q];
      }
    }
  }

  // ---- random stream 2: Philox4x32-10 and the ziggurat (docs/math.md#random-stream-2) ----
  // Philox4x32-10 on W counters per vector, each 32-bit word in a 64-bit lane. Only the low 32
  // bits of a multiplied word matter (pmuludq reads them alone), so the high halves are never
  // cleared inside the rounds: x1 and x3 are whole products (lo word + garbage above), x0 and x2
  // inherit that garbage through the xors; the words are the low halves at the end. keys: the
  // 10 rounds' (k0, k1), bumped by the Weyl increments mod 2^32.
  template <int G>
  static __attribute__((always_inline)) inline void philox32_groups(vu* x0, vu* x1, vu* x2, vu* x3,
                                                                    const std::uint64_t* keys, int first_round = 0) {
    for (int r = first_round; r < 10; ++r) {
      const vu k0 = U(keys[2 * r]), k1 = U(keys[2 * r + 1]);
      for (int g = 0; g < G; ++g) {
        const vu p0 = mul32(U(0xD2511F53ULL), x0[g]);
        const vu p1 = mul32(U(0xCD9E8D57ULL), x2[g]);
        x0[g] = (p1 >> 32) ^ x1[g] ^ k0;
        x2[g] = (p0 >> 32) ^ x3[g] ^ k1;
        x1[g] = p1;
        x3[g] = p0;
      }
    }
  }

  // The counters (i, call, c3) of samples i = first + q .. + W - 1 (i's low word in x0 may keep
  // its high bits: only its low half is multiplied).
  static __attribute__((always_inline)) inline void counters32(std::uint64_t first, std::size_t q, std::uint64_t call,
                                                               std::uint64_t c3, vu& x0, vu& x1, vu& x2, vu& x3) {
    vu i;
    for (int l = 0; l < W; ++l) i[l] = first + q + static_cast<std::uint64_t>(l);
    x0 = i;
    x1 = i >> 32;
    x2 = U(call);
    x3 = U(c3);
  }

  // table[index] per lane (a gather on AVX-512; layer_pair does SSE2 and AVX2 with loads).
  static __attribute__((always_inline)) inline vd gather(const double* table, vu index) {
#if defined(__x86_64__) || defined(__i386__)
    if constexpr (W == 8) return (vd)_mm512_i64gather_pd((__m512i)index, table, 8);
#endif
    vd r;
    for (int l = 0; l < W; ++l) r[l] = table[index[l]];
    return r;
  }

  // (x_layer, x_(layer + 1)) per lane: two neighbours of the table, so on SSE2 and AVX2 one
  // unaligned 16-byte load per lane and two unpacks (cheaper there than two gathers); AVX-512
  // gathers.
  static __attribute__((always_inline)) inline void layer_pair(vu layer, vd& xi, vd& xn) {
#if defined(__x86_64__) || defined(__i386__)
    if constexpr (W == 2) {
      const __m128d a = _mm_loadu_pd(kZigguratX + layer[0]), b = _mm_loadu_pd(kZigguratX + layer[1]);
      xi = (vd)_mm_unpacklo_pd(a, b);
      xn = (vd)_mm_unpackhi_pd(a, b);
      return;
    } else if constexpr (W == 4) {
      const __m256d a = _mm256_set_m128d(_mm_loadu_pd(kZigguratX + layer[2]), _mm_loadu_pd(kZigguratX + layer[0]));
      const __m256d b = _mm256_set_m128d(_mm_loadu_pd(kZigguratX + layer[3]), _mm_loadu_pd(kZigguratX + layer[1]));
      xi = (vd)_mm256_unpacklo_pd(a, b);
      xn = (vd)_mm256_unpackhi_pd(a, b);
      return;
    }
#endif
    xi = gather(kZigguratX, layer);
    xn = gather(kZigguratX + 1, layer);
  }

  // The ziggurat's rectangle test on the 64-bit values V = lo | hi << 32 (value64: lo's garbage
  // above 32 bits is masked; hi's is shifted out): layer V mod 1024, sign bit 10, u = (V >> 12 + 1/2) 2^-52;
  // z = +-u x_layer, accepted (ok lane) when u x_layer < x_(layer + 1).
  static __attribute__((always_inline)) inline vu value64(vu lo, vu hi) { return (lo & U(0xffffffffULL)) | (hi << 32); }
  static __attribute__((always_inline)) inline vd zig_fast(vu V, vi& ok) {
    const vu layer = V & U(static_cast<std::uint64_t>(kZigguratLayers - 1));
    const vu sign = (V << 53) & U(0x8000000000000000ULL);
    const vd u = (u52_to_d(V >> 12) + D(0.5)) * D(0x1p-52);
    vd xi, xn;
    layer_pair(layer, xi, xn);
    const vd x = u * xi;
    ok = x < xn;
    return as_d(as_u(x) | sign);
  }

  // The first two rounds of Philox4x32-10 for counters (i_lo lanes, i_hi, call, 0) whose i_hi and
  // call are the same in every lane: half of their products are then the same in every lane and
  // are computed once (the same words as philox32_groups from round 0).
  template <int G>
  static __attribute__((always_inline)) inline void philox32_two_rounds(vu* x0, vu* x1, vu* x2, vu* x3,
                                                                        std::uint64_t i_hi, std::uint64_t call,
                                                                        const std::uint64_t* keys) {
    const std::uint64_t p1 = 0xCD9E8D57ULL * (call & 0xffffffffULL);  // round 0, from the counter's word 2
    const std::uint64_t s0 = ((p1 >> 32) ^ i_hi ^ keys[0]) & 0xffffffffULL, l1 = p1 & 0xffffffffULL;
    const std::uint64_t q0 = 0xD2511F53ULL * s0;  // round 1, from round 0's word 0
    const vu k1_0 = U(keys[1]), c_x0 = U(l1 ^ keys[2]), c_x2 = U((q0 >> 32) ^ keys[3]), l0 = U(q0 & 0xffffffffULL);
    for (int g = 0; g < G; ++g) {
      const vu p0 = mul32(U(0xD2511F53ULL), x0[g]);  // round 0, word 0 = i_lo
      const vu y2 = (p0 >> 32) ^ k1_0;               // round 0's word 2 (its word 3 = p0)
      const vu p1v = mul32(U(0xCD9E8D57ULL), y2);    // round 1
      x0[g] = (p1v >> 32) ^ c_x0;
      x1[g] = p1v;
      x2[g] = p0 ^ c_x2;
      x3[g] = l0;
    }
  }

  // Normals 2 call and 2 call + 1 of samples first .. first + n - 1: row0[q] = c0 z0, row1[q] = c1 z1
  // (z from words (0, 1) and (2, 3) of Philox4x32-10((i_lo, i_hi, call, 0), keys)). A normal the
  // rectangle test rejects is written anyway; its index 2 q + h goes to slow and its 64-bit value to
  // slow_v (ascending, *nslow of them, at most 2 n) for the caller's scalar path.
  static void zig_rows_n(std::uint64_t first, std::size_t n, std::uint64_t call, const std::uint64_t* keys,
                         double* row0, double* row1, double c0, double c1, std::uint32_t* slow, std::uint64_t* slow_v,
                         std::size_t* nslow) {
    const vd k0 = D(c0), k1 = D(c1);
    std::size_t ns = 0;
    std::size_t q = 0;
    constexpr int G = 3;  // groups in flight (3 keeps the rounds in the 16 AVX2 registers; measured)
    auto finish = [&](std::size_t at, const vu& x0, const vu& x1, const vu& x2, const vu& x3, std::size_t valid) {
      vi ok0, ok1;
      const vu V0 = value64(x0, x1), V1 = value64(x2, x3);
      const vd z0 = k0 * zig_fast(V0, ok0);
      const vd z1 = k1 * zig_fast(V1, ok1);
      if (valid == W) {
        std::memcpy(row0 + at, &z0, sizeof z0);
        std::memcpy(row1 + at, &z1, sizeof z1);
      } else {
        for (std::size_t l = 0; l < valid; ++l) {
          row0[at + l] = z0[l];
          row1[at + l] = z1[l];
        }
      }
      if (any(~(ok0 & ok1)))
        for (std::size_t l = 0; l < valid; ++l) {
          if (ok0[l] == 0) {
            slow_v[ns] = V0[l];
            slow[ns++] = static_cast<std::uint32_t>(2 * (at + l));
          }
          if (ok1[l] == 0) {
            slow_v[ns] = V1[l];
            slow[ns++] = static_cast<std::uint32_t>(2 * (at + l) + 1);
          }
        }
    };
    for (; q + G * W <= n; q += G * W) {
      vu x0[G], x1[G], x2[G], x3[G];
      for (int g = 0; g < G; ++g) counters32(first, q + g * W, call, 0, x0[g], x1[g], x2[g], x3[g]);
      const std::uint64_t lo_i = first + q, hi_i = first + q + G * W - 1;
      if ((lo_i >> 32) == (hi_i >> 32) && call <= 0xffffffffULL) {
        philox32_two_rounds<G>(x0, x1, x2, x3, lo_i >> 32, call, keys);
        philox32_groups<G>(x0, x1, x2, x3, keys, 2);
      } else {
        philox32_groups<G>(x0, x1, x2, x3, keys);
      }
      for (int g = 0; g < G; ++g) finish(q + g * W, x0[g], x1[g], x2[g], x3[g], W);
    }
    for (; q < n; q += W) {
      vu x0[1], x1[1], x2[1], x3[1];
      counters32(first, q, call, 0, x0[0], x1[0], x2[0], x3[0]);
      philox32_groups<1>(x0, x1, x2, x3, keys);
      finish(q, x0[0], x1[0], x2[0], x3[0], n - q < W ? n - q : W);
    }
    *nslow = ns;
  }

  // The two 64-bit values (words 0 | 1 << 32, 2 | 3 << 32) of Philox4x32-10((i_lo, i_hi, call, c3),
  // keys) for samples i = first + q, q < n: out[h * n + q].
  static void philox32_pairs_n(std::uint64_t first, std::size_t n, std::uint64_t call, std::uint64_t c3,
                               const std::uint64_t* keys, std::uint64_t* out) {
    const vu m32 = U(0xffffffffULL);
    for (std::size_t q = 0; q < n; q += W) {
      vu x0[1], x1[1], x2[1], x3[1];
      counters32(first, q, call, c3, x0[0], x1[0], x2[0], x3[0]);
      philox32_groups<1>(x0, x1, x2, x3, keys);
      const vu v0 = (x0[0] & m32) | (x1[0] << 32), v1 = (x2[0] & m32) | (x3[0] << 32);
      for (std::size_t l = 0; l < W && q + l < n; ++l) {
        out[q + l] = v0[l];
        out[n + q + l] = v1[l];
      }
    }
  }
};

}  // namespace PKMSENS_SIMD_NS
}  // namespace detail
}  // namespace pkmsens
