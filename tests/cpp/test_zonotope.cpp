// Tests of the exact zonotope worst case (pkmsens::zonotope_max_norm).
#include "catch.hpp"

#include <pkmsens/errors.hpp>
#include <pkmsens/zonotope.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using Matrix3X = Eigen::MatrixXd;

// max over s in {-1, +1}^n of |G s| by enumerating all 2^n sign vectors (Gray code: one
// column changes per step).
double brute_force_max(const Matrix3X& G) {
  const int n = static_cast<int>(G.cols());
  Eigen::Vector3d x = -G.rowwise().sum();  // s = (-1, ..., -1)
  std::vector<double> s(n, -1.0);
  double best = x.norm();
  for (unsigned long i = 1; i < (1ul << n); ++i) {
    const int k = __builtin_ctzl(i);  // the bit that changes from Gray(i-1) to Gray(i)
    x += 2.0 * (-s[k]) * G.col(k);
    s[k] = -s[k];
    best = std::max(best, x.norm());
  }
  return best;
}

Eigen::Vector3d random_vector(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  return {normal(rng), normal(rng), normal(rng)};
}

Matrix3X random_generators(std::mt19937_64& rng, int n) {
  Matrix3X G(3, n);
  for (int k = 0; k < n; ++k) G.col(k) = random_vector(rng);
  return G;
}

// The named degenerate families of the brief: a fresh 3 x n matrix of the given kind.
Matrix3X degenerate_generators(std::mt19937_64& rng, int n, int kind) {
  std::normal_distribution<double> normal;
  Matrix3X G = random_generators(rng, n);
  switch (kind) {
    case 0:  // duplicated columns
      for (int k = 1; k < n; k += 2) G.col(k) = G.col(k - 1);
      break;
    case 1:  // negated and rescaled columns
      for (int k = 1; k < n; k += 2) G.col(k) = (k % 4 == 1 ? -1.0 : -3.5) * G.col(k - 1);
      break;
    case 2:  // zero columns
      for (int k = 0; k < n; k += 3) G.col(k).setZero();
      break;
    case 3:  // all columns in the plane z = 0
      G.row(2).setZero();
      break;
    case 4: {  // all columns in a random plane through the origin
      const Eigen::Vector3d a = random_vector(rng), b = random_vector(rng);
      for (int k = 0; k < n; ++k) G.col(k) = normal(rng) * a + normal(rng) * b;
      break;
    }
    case 5: {  // all columns on one line
      const Eigen::Vector3d a = random_vector(rng);
      for (int k = 0; k < n; ++k) G.col(k) = normal(rng) * a;
      break;
    }
    case 6:  // some columns scaled by 1e-9
      for (int k = 0; k < n; k += 2) G.col(k) *= 1e-9;
      break;
    case 7:  // everything scaled by 1e-9, with a column that is the sum of two others
      G *= 1e-9;
      if (n > 2) G.col(2) = G.col(0) + G.col(1);
      break;
    case 8: {  // small integer entries: many exactly coplanar triples and parallel pairs
      std::uniform_int_distribution<int> small(-2, 2);
      for (int k = 0; k < n; ++k)
        for (int i = 0; i < 3; ++i) G(i, k) = small(rng);
      break;
    }
    default: {  // a mixture: duplicates, a negated copy, a zero column, two planar columns
      if (n > 1) G.col(1) = G.col(0);
      if (n > 2) G.col(2) = -2.0 * G.col(0);
      if (n > 3) G.col(3).setZero();
      if (n > 5) G.col(5) = 0.3 * G.col(4) - 1.7 * G.col(0);
      break;
    }
  }
  return G;
}

constexpr int kDegenerateKinds = 10;

void check_consistency(const Matrix3X& G, const pkmsens::ZonotopeMax& r) {
  // signs is a vertex of the box (zero columns get +1), G signs = point, |point| = value.
  REQUIRE(r.signs.size() == G.cols());
  for (Eigen::Index k = 0; k < G.cols(); ++k) {
    if (G.col(k).isZero(0.0)) {
      REQUIRE(r.signs[k] == 1.0);
    } else {
      REQUIRE(std::abs(r.signs[k]) == 1.0);
    }
  }
  const Eigen::Vector3d x = G * r.signs;
  REQUIRE(r.value == Approx(r.point.norm()).epsilon(1e-15));
  REQUIRE((x - r.point).norm() <= 1e-14 * r.value);
  REQUIRE(r.bound_abs >= r.value * (1.0 - 1e-14));
  REQUIRE(r.bound_sum >= r.bound_abs * (1.0 - 1e-14));
}

}  // namespace

TEST_CASE("zonotope_max_norm equals brute force on random generators, n = 1..14", "[worst_case]") {
  std::mt19937_64 rng(20240601);
  for (int n = 1; n <= 14; ++n) {
    const int trials = n <= 10 ? 30 : 6;
    for (int t = 0; t < trials; ++t) {
      const Matrix3X G = random_generators(rng, n);
      const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(G);
      INFO("n = " << n << ", trial " << t);
      check_consistency(G, r);
      REQUIRE(r.value == Approx(brute_force_max(G)).epsilon(1e-13));
    }
  }
}

TEST_CASE("zonotope_max_norm equals brute force on degenerate generator sets", "[worst_case]") {
  std::mt19937_64 rng(77);
  for (int kind = 0; kind < kDegenerateKinds; ++kind) {
    for (int n = 1; n <= 14; ++n) {
      const int trials = n <= 10 ? 6 : 2;
      for (int t = 0; t < trials; ++t) {
        const Matrix3X G = degenerate_generators(rng, n, kind);
        const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(G);
        const double exact = brute_force_max(G);
        INFO("kind " << kind << ", n = " << n << ", trial " << t << ", exact " << exact);
        check_consistency(G, r);
        if (exact == 0.0) {
          REQUIRE(r.value == 0.0);
        } else {
          REQUIRE(r.value == Approx(exact).epsilon(1e-12));
        }
      }
    }
  }
}

TEST_CASE("zonotope_max_norm is exact on near-degenerate sets (perturbations 1e-8 .. 1e-16)", "[worst_case]") {
  // Columns parallel or coplanar up to a perturbation eps: whatever the tolerance decides,
  // the result must stay within round-off of the true maximum.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  for (int e = 8; e <= 16; ++e) {
    const double eps = std::pow(10.0, -e);
    for (int n : {4, 7, 11}) {
      Matrix3X line(3, n), plane(3, n);
      const Eigen::Vector3d a = random_vector(rng), b = random_vector(rng);
      for (int k = 0; k < n; ++k) {
        line.col(k) = normal(rng) * a + eps * random_vector(rng);
        plane.col(k) = normal(rng) * a + normal(rng) * b + eps * random_vector(rng);
      }
      for (const Matrix3X* G : {&line, &plane}) {
        const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(*G);
        INFO("eps = " << eps << ", n = " << n);
        check_consistency(*G, r);
        REQUIRE(r.value == Approx(brute_force_max(*G)).epsilon(1e-12));
      }
    }
  }
}

TEST_CASE("zonotope_max_norm: realistic n = 60 with parallel and zero columns vs brute force on the merged set",
          "[worst_case]") {
  // 60 columns built from 12 directions (each column a signed multiple of one of them) plus
  // zero columns, as for several parameters with identical or negated Jacobian columns.
  // Merging each direction's columns gives 12 segments of length sum |alpha|, and the exact
  // answer is the brute-force maximum over those 12.
  std::mt19937_64 rng(60);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 5; ++trial) {
    const Matrix3X base = random_generators(rng, 12);
    Matrix3X G = Matrix3X::Zero(3, 60);
    Matrix3X merged = Matrix3X::Zero(3, 12);
    for (int k = 0; k < 60; ++k) {
      if (k % 7 == 3) continue;  // zero column
      const int d = (k * 5) % 12;
      const double alpha = (k % 3 == 0 ? -1.0 : 1.0) * (k % 4 == 0 ? 1.0 : std::abs(normal(rng)));
      G.col(k) = alpha * base.col(d);
      merged.col(d) += std::abs(alpha) * base.col(d);
    }
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(G);
    check_consistency(G, r);
    REQUIRE(r.value == Approx(brute_force_max(merged)).epsilon(1e-12));
  }
}

TEST_CASE("zonotope_max_norm: n = 60 in general position is a certified maximum", "[worst_case]") {
  // max_s |G s| = max over unit d of sum_k |d . g_k| (support function). At the returned
  // point, d* = point / value must reproduce value exactly (the signs are sign(d* . g_k)),
  // and no other direction or sign vector may exceed it.
  std::mt19937_64 rng(33);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int n : {33, 60}) {
    const Matrix3X G = random_generators(rng, n);
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(G);
    check_consistency(G, r);
    const Eigen::Vector3d dstar = r.point / r.value;
    REQUIRE((G.transpose() * dstar).cwiseAbs().sum() == Approx(r.value).epsilon(1e-13));
    for (Eigen::Index k = 0; k < G.cols(); ++k) REQUIRE(r.signs[k] * G.col(k).dot(dstar) >= 0.0);
    for (int i = 0; i < 20000; ++i) {
      const Eigen::Vector3d d = random_vector(rng).normalized();
      REQUIRE((G.transpose() * d).cwiseAbs().sum() <= r.value * (1 + 1e-14));
    }
    // Random vertices improved by single flips (a local search) never beat it.
    for (int start = 0; start < 200; ++start) {
      Eigen::VectorXd s(n);
      for (int k = 0; k < n; ++k) s[k] = uniform(rng) < 0 ? -1.0 : 1.0;
      Eigen::Vector3d x = G * s;
      for (bool improved = true; improved;) {
        improved = false;
        for (int k = 0; k < n; ++k) {
          if (G.col(k).squaredNorm() > s[k] * G.col(k).dot(x) * (1 + 1e-12)) {
            x -= 2.0 * s[k] * G.col(k);
            s[k] = -s[k];
            improved = true;
          }
        }
      }
      REQUIRE(x.norm() <= r.value * (1 + 1e-14));
    }
  }
}

TEST_CASE("zonotope_max_norm: random points of the box never exceed the value, and the bounds hold", "[worst_case]") {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 1 + trial % 14;
    const Matrix3X G =
        trial % 2 == 0 ? random_generators(rng, n) : degenerate_generators(rng, n, trial % kDegenerateKinds);
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(G);
    check_consistency(G, r);
    // bound_sum and bound_abs as defined.
    double sum = 0;
    for (Eigen::Index k = 0; k < G.cols(); ++k) sum += G.col(k).norm();
    REQUIRE(r.bound_sum == Approx(sum).epsilon(1e-14));
    REQUIRE(r.bound_abs == Approx(G.cwiseAbs().rowwise().sum().norm()).epsilon(1e-14));
    for (int i = 0; i < 2000; ++i) {
      Eigen::VectorXd s(n);
      for (int k = 0; k < n; ++k) s[k] = uniform(rng);
      REQUIRE((G * s).norm() <= r.value * (1 + 1e-14));
    }
  }
}

TEST_CASE("zonotope_max_norm: scale invariance and trivial inputs", "[worst_case]") {
  std::mt19937_64 rng(3);
  const Matrix3X G = random_generators(rng, 9);
  const double v = pkmsens::zonotope_max_norm(G).value;
  for (double a : {1e-200, 1e-9, 1e9, 1e200}) {
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(a * G);
    INFO("scale " << a);
    REQUIRE(r.value / a == Approx(v).epsilon(1e-14));
    REQUIRE(r.bound_sum >= r.bound_abs * (1 - 1e-14));
    REQUIRE(r.bound_abs >= r.value * (1 - 1e-14));
  }
  SECTION("n = 0") {
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(Matrix3X(3, 0));
    REQUIRE(r.value == 0.0);
    REQUIRE(r.signs.size() == 0);
    REQUIRE(r.point.isZero(0.0));
    REQUIRE(r.bound_sum == 0.0);
    REQUIRE(r.bound_abs == 0.0);
  }
  SECTION("all columns zero") {
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(Matrix3X::Zero(3, 5));
    REQUIRE(r.value == 0.0);
    REQUIRE(r.signs == Eigen::VectorXd::Ones(5));
    REQUIRE(r.bound_sum == 0.0);
  }
  SECTION("a single column") {
    const Eigen::Vector3d g(1.0, -2.0, 2.0);
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(g);
    REQUIRE(r.value == Approx(3.0).epsilon(1e-15));
    REQUIRE(r.bound_sum == Approx(3.0).epsilon(1e-15));
    REQUIRE(r.bound_abs == Approx(3.0).epsilon(1e-15));
  }
  SECTION("axis-aligned box: the value is the box diagonal") {
    const Eigen::Matrix3d D = Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal();
    REQUIRE(pkmsens::zonotope_max_norm(D).value == Approx(std::sqrt(14.0)).epsilon(1e-15));
  }
  SECTION("a row-major block view is accepted") {
    const Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor> J = Eigen::MatrixXd::Random(6, 8);
    const pkmsens::ZonotopeMax r = pkmsens::zonotope_max_norm(J.topRows<3>());
    REQUIRE(r.value == Approx(brute_force_max(J.topRows<3>())).epsilon(1e-13));
  }
}

TEST_CASE("zonotope_max_norm rejects bad input", "[worst_case]") {
  REQUIRE_THROWS_AS(pkmsens::zonotope_max_norm(Eigen::MatrixXd::Ones(2, 4)), pkmsens::InvalidArgument);
  REQUIRE_THROWS_AS(pkmsens::zonotope_max_norm(Eigen::MatrixXd::Ones(4, 4)), pkmsens::InvalidArgument);
  REQUIRE_THROWS_AS(pkmsens::zonotope_max_norm(Eigen::MatrixXd(0, 0)), pkmsens::InvalidArgument);
  Eigen::MatrixXd G = Eigen::MatrixXd::Ones(3, 4);
  G(1, 2) = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_THROWS_AS(pkmsens::zonotope_max_norm(G), pkmsens::InvalidArgument);
  G(1, 2) = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_AS(pkmsens::zonotope_max_norm(G), pkmsens::InvalidArgument);
  G(1, 2) = -std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_WITH(pkmsens::zonotope_max_norm(G), Catch::Contains("G"));
}
