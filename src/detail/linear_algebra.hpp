#pragma once
// Internal linear algebra (not installed).
#include <algorithm>
#include <cmath>

#include <pkmsens/types.hpp>

namespace pkmsens {
namespace detail {

// Cyclic Jacobi eigen-decomposition of a symmetric 6x6 matrix: A = V diag(d) V^T.
// Why not Eigen's SelfAdjointEigenSolver: its fixed-size 6x6 instantiation trips GCC 12
// -Wmaybe-uninitialized false positives, and Jacobi is accurate (to the relative precision of
// each eigenvalue) also for the tiny eigenvalues of rank-deficient covariances, which the
// Gaussian shortcut's factor L = V sqrt(max(d, 0)) needs.
void jacobi_eigen6(const Mat6& A, Mat6& V, Vec6& d);

// |(x[0], x[1], x[2])|_2 without underflow or overflow: the plain formula when the sum of
// squares is safely inside the normal range, else scaled by the largest magnitude.
inline double norm3(const double* x) {
  const double s2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
  if (s2 > 0x1p-960 && s2 < 0x1p960) return std::sqrt(s2);
  const double m = std::max({std::abs(x[0]), std::abs(x[1]), std::abs(x[2])});
  if (!(m > 0) || !std::isfinite(m)) return std::isnan(s2) ? s2 : m;  // 0, inf or NaN
  const double a = x[0] / m, b = x[1] / m, c = x[2] / m;
  return m * std::sqrt(a * a + b * b + c * c);
}

}  // namespace detail
}  // namespace pkmsens
