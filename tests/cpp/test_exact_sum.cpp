// Exact sums (detail/exact_sum.hpp): the bucketed block sum of the Monte Carlo engine against an
// independent 128-bit integer sum, and against one-by-one ExactSum additions on values of every
// binary exponent (subnormals, zero and the largest doubles included).
#include "catch.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <pkmsens/exact_sum.hpp>
#include "detail/linear_algebra.hpp"
#include "detail/simd.hpp"
#include <pkmsens/monte_carlo.hpp>
#include <pkmsens/sample_models.hpp>

using pkmsens::detail::ExactSum;
using pkmsens::detail::ExactSumBlock;

namespace {

// Adds xs to an ExactSum through blocks of `block` values.
ExactSum block_sum(const std::vector<double>& xs, int block) {
  ExactSum s;
  ExactSumBlock b;
  int in_block = 0;
  for (double x : xs) {
    b.add(x);
    if (++in_block == block) {
      b.flush(s);
      in_block = 0;
    }
  }
  b.flush(s);
  return s;
}

}  // namespace

TEST_CASE("ExactSumBlock: sums equal an independent 128-bit integer sum", "[exact_sum]") {
  // x = m 2^k with m < 2^53 and k in [-40, 20]: S = sum m 2^(k + 40) is an integer < 2^128,
  // and sum / 2^-1074 = S 2^1034, so the digits of the exact sum are those of S shifted by 1034.
  std::mt19937_64 gen(5);
  std::vector<double> xs;
  unsigned __int128 S = 0;
  for (int i = 0; i < 5000; ++i) {
    const std::uint64_t m = gen() >> 11;
    const int k = static_cast<int>(gen() % 61) - 40;
    xs.push_back(std::ldexp(static_cast<double>(m), k));
    S += static_cast<unsigned __int128>(m) << (k + 40);
  }
  std::vector<std::uint32_t> expect(ExactSum::kLimbs, 0);
  for (int bit = 0; bit < 128; ++bit)
    if ((S >> bit) & 1) expect[static_cast<std::size_t>((bit + 1034) / 32)] |= 1u << ((bit + 1034) % 32);
  for (int block : {1, 7, 256, ExactSumBlock::kMaxBlock}) {
    INFO("block " << block);
    CHECK(block_sum(xs, block).digits() == expect);
  }
}

TEST_CASE("ExactSumBlock: every exponent, the same sum as one-by-one ExactSum additions", "[exact_sum]") {
  std::mt19937_64 gen(8);
  std::vector<double> xs = {0.0, -0.0, std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(),
                            std::numeric_limits<double>::max()};
  for (int i = 0; i < 4000; ++i) {
    std::uint64_t bits = gen() & 0x7fffffffffffffffULL;                      // non-negative
    if (((bits >> 52) & 0x7ff) == 0x7ff) bits &= ~(std::uint64_t(1) << 62);  // no inf / NaN
    double x;
    std::memcpy(&x, &bits, sizeof x);
    xs.push_back(x);
  }
  ExactSum one;
  for (double x : xs) one.add(x);
  for (int block : {3, 256, ExactSumBlock::kMaxBlock}) {
    INFO("block " << block);
    CHECK(block_sum(xs, block) == one);
  }
}

// The engine's vectorised sums (integers relative to the largest exponent, the small values
// through buckets) against one-by-one ExactSum additions of the kept samples' scaled norms and
// their squares, on every SIMD target: norms spread over 40 binary orders of magnitude (most of
// them far below the largest: the slow path), zeros, and a run whose largest norm comes late.
TEST_CASE("Monte Carlo engine: exact sums of norms equal one-by-one ExactSum additions", "[exact_sum]") {
  using namespace pkmsens;
  ErrorSpec spec;
  spec.tolerance = Eigen::VectorXd::Constant(3, 1.0);
  spec.distribution = Distribution::uniform;
  const FunctionModel model(spec, [](const double* e, double* out) {
    const double scale = std::ldexp(1.0, static_cast<int>(std::floor(20 * e[0])));  // 2^-20 .. 2^19
    for (int r = 0; r < 3; ++r) out[r] = scale * e[r];
    const bool zero = e[1] > 0.8;  // about 10 % exact zeros
    for (int r = 3; r < 6; ++r) out[r] = zero ? 0.0 : e[2] * 1e-3 * (r - 2);
    return true;
  });
  const detail::SimdTarget saved = detail::simd_target();
  for (detail::SimdTarget t : {detail::SimdTarget::sse2, detail::SimdTarget::avx2, detail::SimdTarget::avx512}) {
    if (!detail::simd_supported(t)) continue;
    detail::set_simd_target(t);
    for (std::uint64_t n : {1ull, 5ull, 3000ull, 20000ull}) {
      MonteCarloOptions o;
      o.n = n;
      o.seed = 21;
      o.threads = 2;
      o.keep_samples = true;
      o.histogram_range[0] = 3.0;
      o.histogram_range[1] = 0.01;
      const MonteCarloResult r = run_monte_carlo(model, o);
      for (int which = 0; which < 2; ++which) {
        const NormStats& s = which == 0 ? r.position : r.orientation;
        const double scale = std::ldexp(1.0, -s.scale_exp);
        ExactSum ref, ref_sq;
        for (Eigen::Index j = 0; j < r.samples.cols(); ++j) {
          const double y = detail::norm3(r.samples.col(j).data() + 3 * which) * scale;
          ref.add(y);
          ref_sq.add(y * y);
        }
        INFO("target " << detail::to_string(t) << ", n = " << n << ", norm " << which);
        REQUIRE(s.sum == ref);
        REQUIRE(s.sum_squares == ref_sq);
      }
    }
  }
  detail::set_simd_target(saved);
}

#if defined(__SIZEOF_INT128__)
// The public header is portable C++17 (no 128-bit type): its conversion to a double-double and
// its bucket additions against the same computations on the compiler's unsigned __int128.
TEST_CASE("ExactSum: portable to_double_double equals the 128-bit integer reference", "[exact_sum]") {
  __extension__ typedef unsigned __int128 u128;
  std::mt19937_64 rng(7);
  auto reference = [](const ExactSum& s, double* hi, double* lo) {
    const std::vector<std::uint32_t> d = s.digits();
    int top = ExactSum::kLimbs - 1;
    while (top > 0 && d[top] == 0) --top;
    const int base = top >= 2 ? top - 2 : 0;
    u128 V = 0;
    for (int i = top; i >= base; --i) V = (V << 32) | d[i];
    const double h = static_cast<double>(V);
    const u128 H = static_cast<u128>(h);
    const double l = V >= H ? static_cast<double>(V - H) : -static_cast<double>(H - V);
    // the header's exact power-of-two scaling in steps (what is compared is the rounding above)
    auto scale = [](double x, int e) {
      while (e > 1000) {
        x *= 0x1p1000;
        e -= 1000;
      }
      while (e < -1000) {
        x *= 0x1p-1000;
        e += 1000;
      }
      std::uint64_t b = static_cast<std::uint64_t>(1023 + e) << 52;
      double p;
      std::memcpy(&p, &b, sizeof p);
      return x * p;
    };
    *hi = scale(h, 32 * base - 1074);
    *lo = scale(l, 32 * base - 1074);
  };
  int checked = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    ExactSum s;
    const int terms = 1 + static_cast<int>(rng() % 5);
    for (int k = 0; k < terms; ++k) {
      // random significand bits at a random exponent (ties and carries into a new digit included)
      const int kind = static_cast<int>(rng() % 4);
      std::uint64_t bits = rng() & 0x7fefffffffffffffULL;
      if (kind == 0) bits &= 0x7fe0000000000000ULL | 0x1ULL;                         // a significand of one bit
      if (kind == 1) bits = (bits & 0x7ff0000000000000ULL) | 0x000fffffffffffffULL;  // all ones
      double x;
      std::memcpy(&x, &bits, sizeof x);
      if (!std::isfinite(x)) continue;
      s.add(x);
      if (kind == 2) s.add(x);  // a sum of two equal values: an exact power-of-two shift
    }
    double h, l, rh, rl;
    s.to_double_double(&h, &l);
    reference(s, &rh, &rl);
    REQUIRE(std::memcmp(&h, &rh, sizeof h) == 0);
    REQUIRE(std::memcmp(&l, &rl, sizeof l) == 0);
    ++checked;
  }
  CHECK(checked > 3000);
  // add_integer_unnormalized against a 128-bit shift, for every shift within a digit.
  for (int shift = 0; shift < 64; ++shift) {
    const std::uint64_t m = rng();
    ExactSum a;
    a.add_integer_unnormalized(m, shift);
    a.normalize();
    const u128 v = static_cast<u128>(m) << (shift & 31);
    std::vector<std::uint32_t> want(ExactSum::kLimbs, 0);
    want[shift >> 5] = static_cast<std::uint32_t>(v);
    want[(shift >> 5) + 1] = static_cast<std::uint32_t>(v >> 32);
    want[(shift >> 5) + 2] = static_cast<std::uint32_t>(v >> 64);
    REQUIRE(a.digits() == want);
  }
}
#endif
