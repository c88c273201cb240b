#pragma once
// Exact worst case of a linear map over a box: max over |s_k| <= 1 of |G s|_2, the farthest
// vertex of the 3-D zonotope with generators g_k (the columns of G).
#include <Eigen/Core>

namespace pkmsens {

struct ZonotopeMax {
  double value = 0;          // exact max over s in [-1, 1]^n of |G s|_2
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // G s at the maximiser (a vertex)
  Eigen::VectorXd signs;     // the maximising s (entries +1/-1; 0 for zero columns)
  double bound_sum = 0;      // cheap bound sum_k |g_k|_2
  double bound_abs = 0;      // cheap bound | sum_k |g_k| (component-wise abs) |_2
};

// G: 3 x n generators (column k = t_k J_:k). Throws InvalidArgument if G has not 3 rows or is
// not finite. n = 0 gives value 0.
//
// Exact, no sampling: zero columns are dropped and parallel (or antiparallel) columns merged
// into one segment; every vertex of a 3-D zonotope lies on a facet, and every facet normal is
// c = g_a x g_b for a pair of non-parallel generators. For each such plane (once), the
// generators in it form a 2-D zonotope whose vertices come from an angular sort, the others
// contribute sign(c . g) g on each side; |x| is evaluated at all those vertices.
// Cost O(m^3) for m distinct directions (m = 60: well under a millisecond).
ZonotopeMax zonotope_max_norm(const Eigen::Ref<const Eigen::MatrixXd>& G);

}  // namespace pkmsens
