// Every SIMD dispatch target the machine supports gives bit-identical draws: the kernels
// (Box-Muller, Philox batches) against the scalar definitions, and whole error blocks of every
// distribution, odd sizes and tails included.
#include "catch.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "detail/linear_algebra.hpp"
#include "detail/philox.hpp"
#include "detail/random.hpp"
#include "detail/simd.hpp"
#include "simd_targets.hpp"
#include <pkmsens/errors.hpp>
#include <pkmsens/random.hpp>
#include <pkmsens/sample_models.hpp>

using namespace pkmsens;
using detail::SimdTarget;
using pkmsens_test::RestoreTarget;
using pkmsens_test::supported_targets;

namespace {

bool same_bits(const double* a, const double* b, std::size_t n) { return std::memcmp(a, b, n * sizeof(double)) == 0; }

}  // namespace

TEST_CASE("SIMD targets: the baseline is always there and an unsupported target is refused", "[simd]") {
  CHECK(detail::simd_supported(SimdTarget::sse2));
  CHECK(detail::simd_supported(detail::simd_best()));
  for (SimdTarget t : {SimdTarget::avx2, SimdTarget::avx512})
    if (!detail::simd_supported(t)) CHECK_THROWS_AS(detail::set_simd_target(t), InvalidArgument);
  INFO("targets on this machine: " << supported_targets().size());
}

TEST_CASE("SIMD targets: Philox batches equal the scalar Philox4x64-10", "[simd]") {
  RestoreTarget restore;
  std::mt19937_64 gen(3);
  for (std::size_t n : {1u, 7u, 8u, 9u, 64u, 301u}) {
    std::vector<std::uint64_t> c0(n), c1(n), out(4 * n);
    for (std::size_t q = 0; q < n; ++q) {
      c0[q] = gen();
      c1[q] = q % 3 ? gen() : q;
    }
    for (SimdTarget t : supported_targets()) {
      detail::set_simd_target(t);
      detail::philox_batch(c0.data(), c1.data(), 5, 6, 77, detail::kStreamTag, n, out.data());
      for (std::size_t q = 0; q < n; ++q) {
        const auto r = detail::philox4x64<10>({c0[q], c1[q], 5, 6}, {77, detail::kStreamTag});
        for (int w = 0; w < 4; ++w) REQUIRE(out[w * n + q] == r[w]);
      }
    }
  }
}

TEST_CASE("SIMD targets: Box-Muller is bit-identical on every target", "[simd]") {
  RestoreTarget restore;
  const std::size_t n = 1021;  // not a multiple of any width: tails
  std::vector<std::uint64_t> a(n), b(n);
  std::mt19937_64 gen(9);
  for (std::size_t p = 0; p < n; ++p) {
    a[p] = gen();
    b[p] = gen();
  }
  a[0] = 0;  // u at its smallest, the largest radius
  a[1] = ~std::uint64_t(0);
  b[2] = 0;
  b[3] = ~std::uint64_t(0);
  std::vector<double> z0(n), z1(n), r0(n), r1(n);
  detail::set_simd_target(SimdTarget::sse2);
  detail::box_muller(a.data(), b.data(), r0.data(), r1.data(), n);
  for (std::size_t p = 0; p < n; ++p) {  // sanity against libm: radius and angle of the definition
    const double u =
        (static_cast<double>(a[p] >> 32) + (static_cast<double>(a[p] & 0xffffffffULL) + 0.5) * 0x1p-32) * 0x1p-32;
    REQUIRE(std::hypot(r0[p], r1[p]) == Approx(std::sqrt(-2 * std::log(u))).epsilon(1e-14));
  }
  for (SimdTarget t : supported_targets()) {
    detail::set_simd_target(t);
    detail::box_muller(a.data(), b.data(), z0.data(), z1.data(), n);
    INFO(detail::to_string(t));
    CHECK(same_bits(z0.data(), r0.data(), n));
    CHECK(same_bits(z1.data(), r1.data(), n));
  }
}

TEST_CASE("SIMD targets: error blocks of every distribution are bit-identical on every target", "[simd]") {
  RestoreTarget restore;
  for (Distribution d : {Distribution::normal, Distribution::uniform, Distribution::truncnormal}) {
    for (int m : {1, 6, 7, 60}) {
      ErrorSpec spec;
      spec.tolerance = Eigen::VectorXd::LinSpaced(m, 0.01, 0.05);
      spec.distribution = d;
      spec.k_sigma = d == Distribution::truncnormal ? 1.0 : 3.0;
      Eigen::MatrixXd ref(m, 333), E(m, 333);
      detail::set_simd_target(SimdTarget::sse2);
      draw_errors_block(spec, 12, 1000, ref);
      Eigen::MatrixXd Z6(6, 333), Z6ref(6, 333);
      draw_normals_block(6, 4, 17, Z6ref);
      for (SimdTarget t : supported_targets()) {
        detail::set_simd_target(t);
        draw_errors_block(spec, 12, 1000, E);
        draw_normals_block(6, 4, 17, Z6);
        INFO(detail::to_string(t) << " distribution " << to_string(d) << " m = " << m);
        CHECK(same_bits(E.data(), ref.data(), static_cast<std::size_t>(E.size())));
        CHECK(same_bits(Z6.data(), Z6ref.data(), static_cast<std::size_t>(Z6.size())));
      }
    }
  }
}

TEST_CASE("SIMD targets: the linear model's outputs depend on neither the target nor the block", "[simd]") {
  RestoreTarget restore;
  std::mt19937_64 gen(5);
  std::normal_distribution<double> nd;
  const int m = 60;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, m);
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < m; ++k) J(r, k) = nd(gen);
  ErrorSpec spec;
  spec.tolerance = Eigen::VectorXd::Constant(m, 0.02);
  const LinearModel lin(J, spec);
  const int n = 203;
  Mat6X ref(6, n);
  std::vector<unsigned char> ok(n);
  detail::set_simd_target(SimdTarget::sse2);
  lin.evaluate(8, 1000, n, ref, ok.data());
  // independent check: the draws times J, summed in parameter order
  Eigen::MatrixXd E(m, n);
  draw_errors_block(spec, 8, 1000, E);
  for (int j = 0; j < n; ++j)
    for (int r = 0; r < 6; ++r) {
      double acc = 0;
      for (int k = 0; k < m; ++k) acc = acc + J(r, k) * E(k, j);
      REQUIRE(ref(r, j) == acc);
    }
  for (SimdTarget t : supported_targets()) {
    detail::set_simd_target(t);
    for (int split : {1, 7, 17, 100}) {  // the same samples in two blocks of other sizes
      Mat6X a(6, split), b(6, n - split);
      lin.evaluate(8, 1000, split, a, ok.data());
      lin.evaluate(8, 1000 + split, n - split, b, ok.data());
      INFO(detail::to_string(t) << " split " << split);
      CHECK(same_bits(a.data(), ref.data(), 6 * static_cast<std::size_t>(split)));
      CHECK(same_bits(b.data(), ref.data() + 6 * split, 6 * static_cast<std::size_t>(n - split)));
    }
  }
}

TEST_CASE("Draws written parameter-major are the sample-major draws, bit for bit", "[simd][random]") {
  // draw_strided with (sj = 1, sr = ld) takes the row paths (normals_rows, uniforms_rows); the
  // sample-major layout takes the tiled and per-call paths: the same stream either way.
  RestoreTarget restore;
  for (SimdTarget t : supported_targets()) {
    detail::set_simd_target(t);
    for (Distribution dist : {Distribution::normal, Distribution::uniform, Distribution::truncnormal}) {
      for (int m : {1, 6, 7, 60}) {
        ErrorSpec spec;
        spec.tolerance = Eigen::VectorXd::LinSpaced(m, 0.01, 0.5);
        spec.distribution = dist;
        const detail::ErrorDrawer drawer(spec);
        for (Eigen::Index count : {1, 7, 300, 1000}) {
          Eigen::MatrixXd sample_major(m, count);
          drawer.draw(21, 4096, sample_major);
          const Eigen::Index ld = count + 5;
          std::vector<double> rows(static_cast<std::size_t>(m * ld), -1.0);
          drawer.draw_strided(21, 4096, count, rows.data(), 1, ld);
          bool same = true;
          for (int r = 0; r < m; ++r)
            for (Eigen::Index j = 0; j < count; ++j)
              same = same &&
                     std::memcmp(&rows[static_cast<std::size_t>(r * ld + j)], &sample_major(r, j), sizeof(double)) == 0;
          INFO("target " << detail::to_string(t) << ", " << to_string(dist) << ", m " << m << ", count " << count);
          CHECK(same);
        }
      }
    }
  }
}

TEST_CASE("SIMD targets: the norms and extremes of the engine equal the scalar norm3 and loops", "[simd]") {
  RestoreTarget restore;
  const std::size_t n = 203;  // tails on every width
  std::mt19937_64 gen(11);
  std::normal_distribution<double> z;
  std::vector<double> X(6 * n);
  for (double& x : X) x = z(gen);
  // Lanes outside the plain formula's range (norm3 then scales): tiny, huge, zero, subnormal.
  X[6 * 5 + 0] = 1e-300;
  X[6 * 5 + 1] = 0;
  X[6 * 5 + 2] = 0;
  X[6 * 9 + 3] = 1e200;
  X[6 * 9 + 4] = -3e200;
  X[6 * 17 + 0] = X[6 * 17 + 1] = X[6 * 17 + 2] = 0;
  X[6 * 40 + 5] = 4e-320;
  X[6 * 40 + 3] = X[6 * 40 + 4] = 0;
  std::vector<double> ra(n), ro(n);
  for (std::size_t j = 0; j < n; ++j) {
    ra[j] = detail::norm3(&X[6 * j]);
    ro[j] = detail::norm3(&X[6 * j + 3]);
  }
  // The product with norms: E (m x n, parameter-major) and J (6 x m) at random.
  const int m = 7;
  const std::size_t ld = n + 5;
  std::vector<double> E(m * ld), J(6 * m), out_plain(6 * n), out_norms(6 * n);
  for (double& e : E) e = z(gen);
  for (double& j : J) j = z(gen);
  E[0 * ld + 3] = 1e200;  // a huge output (scaled norm) in sample 3
  for (SimdTarget t : supported_targets()) {
    detail::set_simd_target(t);
    INFO("target " << detail::to_string(t));
    std::vector<double> a(n), o(n);
    detail::norms6_simd(X.data(), n, a.data(), o.data());
    CHECK(same_bits(a.data(), ra.data(), n));
    CHECK(same_bits(o.data(), ro.data(), n));
    // Extremes and counts against the plain loop (threshold NaN: no count).
    for (double thr : {0.0, 1.0, 2.5, std::numeric_limits<double>::quiet_NaN()}) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo, elo = lo, ehi = hi;
      std::uint64_t le = 3, ele = 3;
      detail::extremes_simd(ra.data(), n, thr, &lo, &hi, &le);
      for (double v : ra) {
        elo = std::min(elo, v);
        ehi = std::max(ehi, v);
        ele += v <= thr ? 1 : 0;
      }
      CHECK(lo == elo);
      CHECK(hi == ehi);
      CHECK(le == ele);
    }
    detail::linear6_simd(J.data(), m, E.data(), ld, n, out_plain.data());
    detail::linear6_norms_simd(J.data(), m, E.data(), ld, n, out_norms.data(), a.data(), o.data());
    CHECK(same_bits(out_plain.data(), out_norms.data(), 6 * n));
    std::vector<double> rows(6 * (n + 3));  // the row-major product: the same bits
    detail::linear6_rows_simd(J.data(), m, E.data(), ld, n, rows.data(), n + 3);
    for (std::size_t j = 0; j < n; ++j)
      for (int r = 0; r < 6; ++r) REQUIRE(rows[static_cast<std::size_t>(r) * (n + 3) + j] == out_plain[6 * j + r]);
    for (std::size_t j = 0; j < n; ++j) {
      REQUIRE(a[j] == detail::norm3(&out_plain[6 * j]));
      REQUIRE(o[j] == detail::norm3(&out_plain[6 * j + 3]));
    }
  }
}

TEST_CASE("SIMD targets: the fine-histogram bins equal the scalar binning", "[simd]") {
  RestoreTarget restore;
  const std::uint32_t F = 16400;
  const double range = 0.37;
  const double inv_w = F / range;
  std::mt19937_64 gen(5);
  std::uniform_real_distribution<double> u(0.0, 1.2 * range);
  std::vector<double> x(301);
  for (double& v : x) v = u(gen);
  // The edges: 0, the range itself and its neighbours, a bin edge, far beyond.
  const double edges[] = {0.0,
                          range,
                          std::nextafter(range, 0.0),
                          std::nextafter(range, 1.0),
                          range / F * 7,
                          std::nextafter(range / F * 7, 0.0),
                          1e300};
  for (std::size_t k = 0; k < sizeof edges / sizeof edges[0]; ++k) x[3 * k + 1] = edges[k];
  std::vector<std::uint32_t> ref(x.size()), out(x.size());
  for (std::size_t j = 0; j < x.size(); ++j) {  // the engine's scalar formula
    const std::size_t i = static_cast<std::size_t>(std::min(x[j] * inv_w, static_cast<double>(F)));
    ref[j] = static_cast<std::uint32_t>(x[j] > range ? F : std::min<std::size_t>(i, F - 1));
  }
  for (SimdTarget t : supported_targets()) {
    detail::set_simd_target(t);
    INFO("target " << detail::to_string(t));
    detail::bins_simd(x.data(), x.size(), inv_w, range, F, out.data());
    CHECK(out == ref);
  }
}
