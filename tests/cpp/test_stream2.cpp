// Random stream 2 (docs/math.md#random-stream-2): Philox4x32-10 against Random123's published
// known-answer vectors (and the system Random123 when it is installed), the ziggurat's table
// against its defining equations, the SIMD kernels against the scalar definition on every target
// the machine supports, and the normals, uniforms and truncated normals against their
// distributions (moments, tail probabilities, the tail sampler beyond 8 sigma).
#include "detail/philox.hpp"  // before Random123, whose function-like macros share the names

#include "catch.hpp"

#if __has_include(<Random123/philox.h>)
#include <Random123/philox.h>
#define PKMSENS_HAVE_RANDOM123 1
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <vector>

#include "detail/random.hpp"
#include "detail/simd.hpp"
#include "simd_targets.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/monte_carlo.hpp>
#include <pkmsens/random.hpp>
#include <pkmsens/sample_models.hpp>
#include <pkmsens/tolerance.hpp>
#include <pkmsens/ziggurat_table.hpp>

using namespace pkmsens;
using detail::SimdTarget;
using pkmsens_test::RestoreTarget;
using pkmsens_test::supported_targets;

namespace {

// The scalar definition of a main value: V_h of Philox4x32-10((i_lo, i_hi, call, 0), seed).
std::uint64_t main_value(std::uint64_t seed, std::uint64_t i, std::uint32_t call, int h) {
  const auto w = detail::philox4x32<10>({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(i >> 32), call, 0},
                                        {static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)});
  return h ? w[2] | (static_cast<std::uint64_t>(w[3]) << 32) : w[0] | (static_cast<std::uint64_t>(w[1]) << 32);
}

// The rectangle test of the ziggurat, written from its definition: (accepted, +-u x_layer).
std::pair<bool, double> rectangle(std::uint64_t V) {
  const int layer = static_cast<int>(V % detail::kZigguratLayers);
  const double u = (static_cast<double>(V >> 12) + 0.5) / 4503599627370496.0;  // 2^52
  const double x = u * detail::kZigguratX[layer];
  return {x < detail::kZigguratX[layer + 1], ((V >> 10) & 1) ? -x : x};
}

double normal_sf(double t) { return 0.5 * std::erfc(t / std::sqrt(2.0)); }  // P(Z > t)

}  // namespace

TEST_CASE("Philox4x32-10 reproduces Random123's known-answer vectors", "[stream2]") {
  struct Kat {
    detail::Philox4x32Counter ctr;
    detail::Philox4x32Key key;
    detail::Philox4x32Counter expected;
  };
  const std::uint32_t ones = 0xffffffffU;
  const Kat kats[] = {
      {{0, 0, 0, 0}, {0, 0}, {0x6627e8d5U, 0xe169c58dU, 0xbc57ac4cU, 0x9b00dbd8U}},
      {{ones, ones, ones, ones}, {ones, ones}, {0x408f276dU, 0x41c83b0eU, 0xa20bc7c6U, 0x6d5451fdU}},
      {{0x243f6a88U, 0x85a308d3U, 0x13198a2eU, 0x03707344U},
       {0xa4093822U, 0x299f31d0U},
       {0xd16cfe09U, 0x94fdccebU, 0x5001e420U, 0x24126ea1U}},
  };
  for (const Kat& k : kats) CHECK(detail::philox4x32<10>(k.ctr, k.key) == k.expected);
}

#if defined(PKMSENS_HAVE_RANDOM123)
TEST_CASE("Philox4x32-10 equals the system Random123 on random counters and keys", "[stream2]") {
  std::mt19937_64 gen(5);
  r123::Philox4x32 ref;
  for (int t = 0; t < 2000; ++t) {
    r123::Philox4x32::ctr_type c = {{static_cast<std::uint32_t>(gen()), static_cast<std::uint32_t>(gen()),
                                     static_cast<std::uint32_t>(gen()), static_cast<std::uint32_t>(gen())}};
    r123::Philox4x32::key_type k = {{static_cast<std::uint32_t>(gen()), static_cast<std::uint32_t>(gen())}};
    const auto r = ref(c, k);
    const auto o = detail::philox4x32<10>({c[0], c[1], c[2], c[3]}, {k[0], k[1]});
    for (int w = 0; w < 4; ++w) REQUIRE(o[w] == r[w]);
  }
}
#endif

TEST_CASE("Stream 2: the ziggurat's table satisfies its defining equations", "[stream2]") {
  const int N = detail::kZigguratLayers;
  const double* x = detail::kZigguratX;
  const double* f = detail::kZigguratF;
  const double r = detail::kZigguratR, v = detail::kZigguratV;
  CHECK(x[1] == r);
  CHECK(x[N] == 0.0);
  CHECK(f[0] == 0.0);
  CHECK(f[N] == 1.0);
  // v: the base layer [0, r] x [0, f(r)] plus the tail beyond r.
  const double tail = std::sqrt(M_PI / 2) * std::erfc(r / std::sqrt(2.0));
  CHECK(std::abs(r * std::exp(-0.5 * r * r) + tail - v) <= 1e-14 * v);
  CHECK(std::abs(x[0] * f[1] - v) <= 1e-14 * v);  // the base layer's width x_0 = v / f(r)
  double worst = 0;
  for (int i = 1; i <= N; ++i) {
    REQUIRE(x[i] < x[i - 1]);
    // f at the exact x_i, rounded, against exp at the rounded x_i: off by x_i^2 times x_i's rounding.
    CHECK(std::abs(f[i] - std::exp(-0.5 * x[i] * x[i])) <= 3e-16 * (1 + x[i] * x[i]) * f[i]);
    if (i < N) worst = std::max(worst, std::abs(x[i] * (f[i + 1] - f[i]) - v) / v);  // every layer's area
  }
  INFO("largest relative error of a layer's area: " << worst);
  CHECK(worst < 1e-11);
}

TEST_CASE("Stream 2: the SIMD kernels equal the scalar definition on every target", "[stream2]") {
  RestoreTarget restore;
  const std::uint64_t seed = 0x0123456789abcdefULL;
  std::uint64_t keys[20];
  detail::round_keys32(seed, keys);
  for (std::uint64_t first :
       {std::uint64_t(0), std::uint64_t(0xfffffff9ULL), std::uint64_t(0xfffffff0ULL), std::uint64_t(1) << 40})
    for (std::size_t n : {1u, 5u, 12u, 13u, 1023u, 3001u})
      for (std::uint32_t call : {0u, 3u}) {
        std::vector<std::vector<double>> seen;
        for (SimdTarget t : supported_targets()) {
          detail::set_simd_target(t);
          std::vector<double> row0(n), row1(n);
          std::vector<std::uint32_t> slow(2 * n);
          std::vector<std::uint64_t> slow_v(2 * n);
          std::size_t ns = 0;
          detail::zig_rows_simd(first, n, call, keys, row0.data(), row1.data(), 0.25, 3.0, slow.data(), slow_v.data(),
                                &ns);
          std::set<std::uint32_t> expected_slow;
          for (std::size_t q = 0; q < n; ++q)
            for (int h = 0; h < 2; ++h) {
              const auto [ok, z] = rectangle(main_value(seed, first + q, call, h));
              const double got = h ? row1[q] : row0[q];
              if (ok) REQUIRE(got == (h ? 3.0 : 0.25) * z);
              if (!ok) expected_slow.insert(static_cast<std::uint32_t>(2 * q + h));
            }
          REQUIRE(std::set<std::uint32_t>(slow.begin(), slow.begin() + static_cast<std::ptrdiff_t>(ns)) ==
                  expected_slow);
          REQUIRE(std::is_sorted(slow.begin(), slow.begin() + static_cast<std::ptrdiff_t>(ns)));
          for (std::size_t e = 0; e < ns; ++e)  // the rejected candidates' own values
            REQUIRE(slow_v[e] == main_value(seed, first + (slow[e] >> 1), call, static_cast<int>(slow[e] & 1)));
          std::vector<std::uint64_t> pairs(2 * n);
          detail::philox32_pairs_simd(first, n, call, 7u << 24, keys, pairs.data());
          for (std::size_t q = 0; q < n; ++q) {
            const auto w = detail::philox4x32<10>(
                {static_cast<std::uint32_t>(first + q), static_cast<std::uint32_t>((first + q) >> 32), call, 7u << 24},
                {static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)});
            REQUIRE(pairs[q] == (w[0] | (static_cast<std::uint64_t>(w[1]) << 32)));
            REQUIRE(pairs[n + q] == (w[2] | (static_cast<std::uint64_t>(w[3]) << 32)));
          }
          row0.insert(row0.end(), row1.begin(), row1.end());
          seen.push_back(row0);
        }
        for (std::size_t k = 1; k < seen.size(); ++k)
          REQUIRE(std::memcmp(seen[k].data(), seen[0].data(), seen[0].size() * sizeof(double)) == 0);
      }
}

TEST_CASE("Stream 2: error blocks are the same on every target, in any block, in any layout", "[stream2]") {
  RestoreTarget restore;
  for (Distribution d : {Distribution::normal, Distribution::uniform, Distribution::truncnormal})
    for (double k_sigma : {3.0, 1.0})
      for (int m : {1, 6, 7, 60}) {
        ErrorSpec spec;
        spec.tolerance = VecX::LinSpaced(m, 0.01, 0.2);
        spec.distribution = d;
        spec.k_sigma = k_sigma;
        spec.stream = 2;
        const Eigen::Index count = 1500;
        const std::uint64_t first = 0xfffffe00ULL;  // across the counter's high word
        std::vector<MatX> per_target;
        for (SimdTarget t : supported_targets()) {
          detail::set_simd_target(t);
          MatX E(m, count);
          draw_errors_block(spec, 42, first, E);
          per_target.push_back(E);
        }
        for (std::size_t k = 1; k < per_target.size(); ++k)
          REQUIRE(std::memcmp(per_target[k].data(), per_target[0].data(), per_target[0].size() * sizeof(double)) == 0);
        const MatX& E = per_target[0];
        // Sample i alone, and a block starting elsewhere, give the same column.
        for (Eigen::Index j : {Eigen::Index(0), Eigen::Index(511), count - 1}) {
          VecX e(m);
          draw_errors(spec, 42, first + static_cast<std::uint64_t>(j), e.data());
          REQUIRE(std::memcmp(e.data(), E.col(j).data(), m * sizeof(double)) == 0);
        }
        MatX part(m, 300);
        draw_errors_block(spec, 42, first + 1000, part);
        REQUIRE(std::memcmp(part.data(), E.middleCols(1000, 300).eval().data(), part.size() * sizeof(double)) == 0);
        // Parameter-major rows (the engine's layout) hold the same numbers.
        const detail::ErrorDrawer drawer(spec);
        std::vector<double> rows(static_cast<std::size_t>(m) * (count + 3));
        drawer.draw_strided(42, first, count, rows.data(), 1, count + 3);
        for (int r = 0; r < m; ++r)
          for (Eigen::Index j = 0; j < count; ++j)
            REQUIRE(rows[static_cast<std::size_t>(r * (count + 3) + j)] == E(r, j));
        // Within the support.
        if (d != Distribution::normal)
          REQUIRE((E.cwiseAbs().array() <= spec.tolerance.replicate(1, count).array()).all());
        // Other numbers than stream 1 for the same seed.
        spec.stream = 1;
        MatX E1(m, count);
        draw_errors_block(spec, 42, first, E1);
        REQUIRE((E1 - E).cwiseAbs().maxCoeff() > 0);
      }
}

TEST_CASE("Stream 2: the normals have the moments and tails of N(0, 1)", "[stream2]") {
  const Eigen::Index block = 1 << 16;
  const int blocks = 320;  // 2.1e7 samples of 6 normals (1.26e8 normals)
  MatX Z(6, block);
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  const double ts[] = {1, 2, 3, 4, 5, detail::kZigguratR};
  std::uint64_t beyond[6] = {0, 0, 0, 0, 0, 0};
  for (int b = 0; b < blocks; ++b) {
    draw_normals_block(6, 2024, static_cast<std::uint64_t>(b) * block, Z, 2);
    for (Eigen::Index k = 0; k < Z.size(); ++k) {
      const double z = Z.data()[k], z2 = z * z;
      s1 += z;
      s2 += z2;
      s3 += z2 * z;
      s4 += z2 * z2;
      for (int t = 0; t < 6; ++t) beyond[t] += std::abs(z) > ts[t];
    }
  }
  const double N = static_cast<double>(Z.size()) * blocks;
  INFO("N = " << N << ", mean " << s1 / N << ", variance " << s2 / N << ", third " << s3 / N << ", fourth " << s4 / N);
  // Each within 5 standard errors of the normal's moments (0, 1, 0, 3; variances 1, 2, 15, 96).
  CHECK(std::abs(s1 / N) < 5 * std::sqrt(1 / N));
  CHECK(std::abs(s2 / N - 1) < 5 * std::sqrt(2 / N));
  CHECK(std::abs(s3 / N) < 5 * std::sqrt(15 / N));
  CHECK(std::abs(s4 / N - 3) < 5 * std::sqrt(96 / N));
  for (int t = 0; t < 6; ++t) {
    const double p = 2 * normal_sf(ts[t]);
    INFO("P(|z| > " << ts[t] << "): " << beyond[t] / N << " against " << p);
    CHECK(std::abs(beyond[t] / N - p) < 5 * std::sqrt(p * (1 - p) / N));
  }
  // Kolmogorov-Smirnov on the first 10^5 against the normal CDF (critical value 1.95 / sqrt(n): p = 0.001).
  draw_normals_block(6, 77, 0, Z, 2);
  std::vector<double> x(Z.data(), Z.data() + 100000);
  std::sort(x.begin(), x.end());
  double D = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double F = 1 - normal_sf(x[k]);
    D = std::max(
        {D, std::abs(F - static_cast<double>(k) / x.size()), std::abs(F - static_cast<double>(k + 1) / x.size())});
  }
  CHECK(D < 1.95 / std::sqrt(static_cast<double>(x.size())));
}

TEST_CASE("Stream 2: the tail sampler draws Z conditioned beyond s, to 8 sigma and beyond", "[stream2]") {
  // The base layer's tail uses s = r (4.04); the same sampler from s = 7 reaches past 8 sigma.
  for (double s : {detail::kZigguratR, 7.0}) {
    const int n = 400000;
    double sum = 0, lo = 1e300;
    std::vector<double> ts = s < 5 ? std::vector<double>{4.5, 5.0, 5.5} : std::vector<double>{7.5, 8.0, 8.5};
    std::vector<int> beyond(ts.size(), 0);
    for (int k = 0; k < n; ++k) {
      const double x = detail::zig_tail(s, 9, static_cast<std::uint64_t>(k), 0, detail::kTestPurpose2);
      sum += x;
      lo = std::min(lo, x);
      for (std::size_t t = 0; t < ts.size(); ++t) beyond[t] += x > ts[t];
    }
    CHECK(lo > s);
    // E[Z | Z > s] = phi(s) / Q(s); its standard error from Var[Z | Z > s] = 1 + s m - m^2.
    const double m = std::exp(-0.5 * s * s) / std::sqrt(2 * M_PI) / normal_sf(s);
    const double var = 1 + s * m - m * m;
    INFO("s = " << s << ": mean " << sum / n << " against " << m);
    CHECK(std::abs(sum / n - m) < 5 * std::sqrt(var / n));
    for (std::size_t t = 0; t < ts.size(); ++t) {
      const double p = normal_sf(ts[t]) / normal_sf(s);
      INFO("P(Z > " << ts[t] << " | Z > " << s << "): " << double(beyond[t]) / n << " against " << p);
      CHECK(std::abs(double(beyond[t]) / n - p) < 5 * std::sqrt(p * (1 - p) / n));
    }
  }
}

TEST_CASE("Stream 2: uniforms and truncated normals have their distributions", "[stream2]") {
  const int m = 6;
  const Eigen::Index count = 400000;
  for (Distribution d : {Distribution::uniform, Distribution::truncnormal})
    for (double k_sigma : {3.0, 1.0}) {
      ErrorSpec spec;
      spec.tolerance = VecX::Constant(m, 2.0);
      spec.distribution = d;
      spec.k_sigma = k_sigma;
      spec.stream = 2;
      MatX E(m, count);
      draw_errors_block(spec, 5, 0, E);
      const double n = static_cast<double>(E.size());
      const double mean = E.sum() / n, second = E.array().square().sum() / n;
      REQUIRE(E.cwiseAbs().maxCoeff() <= 2.0);
      // The variance: t^2 / 3 (uniform); sigma^2 (1 - 2 a phi(a) / (2 Phi(a) - 1)), a = k_sigma (truncated).
      double v = 4.0 / 3.0;
      if (d == Distribution::truncnormal) {
        const double a = k_sigma, sigma = 2.0 / k_sigma;
        const double phi = std::exp(-0.5 * a * a) / std::sqrt(2 * M_PI);
        v = sigma * sigma * (1 - 2 * a * phi / (1 - 2 * normal_sf(a)));
      }
      INFO(to_string(d) << " k_sigma " << k_sigma << ": mean " << mean << ", variance " << second << " against " << v);
      CHECK(std::abs(mean) < 5 * std::sqrt(v / n));
      CHECK(std::abs(second - v) < 5 * std::sqrt(2 * v * v / n));
    }
}

TEST_CASE("Stream 2: bad streams are refused everywhere", "[stream2]") {
  ErrorSpec spec;
  spec.tolerance = VecX::Constant(3, 0.1);
  for (int s : {0, 3, -1}) {
    spec.stream = s;
    CHECK_THROWS_AS(spec.validate(), InvalidArgument);
    CHECK_THROWS_AS(Tolerances::by_kind(0.01, 0.001, Distribution::normal, 3.0, ParameterSet::raw, s), InvalidArgument);
    MatX Z(2, 4);
    CHECK_THROWS_AS(draw_normals_block(2, 1, 0, Z, s), InvalidArgument);
  }
  MonteCarloOptions o;
  o.stream = 3;
  o.histogram_range = {1.0, 1.0};
  CHECK_THROWS_AS(detail::validate_monte_carlo_options(o), InvalidArgument);
  CHECK(Tolerances::by_kind(0.01, 0.001, Distribution::normal, 3.0, ParameterSet::raw, 2).stream() == 2);
  CHECK(Tolerances::by_kind(0.01, 0.001).stream() == 1);
}
