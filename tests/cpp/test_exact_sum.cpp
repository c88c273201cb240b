// Exact sums (detail/exact_sum.hpp): the bucketed block sum of the Monte Carlo engine against an
// independent 128-bit integer sum, and against one-by-one ExactSum additions on values of every
// binary exponent (subnormals, zero and the largest doubles included).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <pkmsens/detail/exact_sum.hpp>
#include <pkmsens/detail/linear_algebra.hpp>
#include <pkmsens/detail/simd.hpp>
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
