#pragma once
// Internal linear algebra (not installed).
#include <pkmsens/types.hpp>

namespace pkmsens {
namespace detail {

// Cyclic Jacobi eigen-decomposition of a symmetric 6x6 matrix: A = V diag(d) V^T.
// Why not Eigen's SelfAdjointEigenSolver: its fixed-size 6x6 instantiation trips GCC 12
// -Wmaybe-uninitialized false positives, and Jacobi is accurate (to the relative precision of
// each eigenvalue) also for the tiny eigenvalues of rank-deficient covariances, which the
// Gaussian shortcut's factor L = V sqrt(max(d, 0)) needs.
void jacobi_eigen6(const Mat6& A, Mat6& V, Vec6& d);

}  // namespace detail
}  // namespace pkmsens
