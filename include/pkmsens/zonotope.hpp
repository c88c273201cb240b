#pragma once
/// \file
/// Farthest point of a zonotope from the origin: the exact worst case of a linear error model
/// over a tolerance box (docs/math.md#worst-case):
///     max over |e_k| <= t_k of |J e|_2  =  max over s in [-1, 1]^n of |G s|_2,
/// with G = J diag(t) (column k = t_k J_:k). The image of the box is the zonotope
/// Z = { G s }, a centrally symmetric convex polytope; |.|_2 is convex, so the maximum is
/// attained at a vertex of Z, i.e. at a sign vector s in {-1, +1}^n.
#include <pkmsens/types.hpp>

namespace pkmsens {

/// The maximum of |G s| over the box s in [-1, 1]^n (zonotope_max_norm) and cheap bounds on it.
struct ZonotopeMax {
  double value = 0;           ///< exact max over s in [-1,1]^n of |G s|_2
  Vec3 point = Vec3::Zero();  ///< G s at the maximiser (a vertex of Z)
  VecX signs;                 ///< the maximising s, entries +1/-1 (+1 for zero columns, which
                              /// do not move G s: signs .* t is always a vertex of the box)
  double bound_sum = 0;       ///< cheap bound sum_k |g_k|_2
  double bound_abs = 0;       ///< cheap bound | sum_k |g_k| (component-wise abs) |_2
};

/// G: 3 x n generators (any n >= 0; n = 0 or G = 0 give value 0). value, point and signs
/// are consistent by construction: point = G * signs and value = |point|. Both bounds are
/// >= value, and bound_abs <= bound_sum.
///
/// Exact (no sampling): zero columns are dropped, parallel and antiparallel columns merged
/// (their segments add), and every facet of Z is enumerated from the pairs of
/// non-parallel generators; see src/worst_case.cpp. Parallel/coplanar decisions use a
/// relative tolerance of 1e-12 (on unit vectors), so inputs that are degenerate up to
/// round-off are handled as exactly degenerate. Cost O(n m + m^3) for m distinct
/// directions: ~0.2 ms for 60 generators in general position, 2-8 us for the Orthoglide's
/// 3 x 60 raw-error Jacobians (many zero and parallel columns).
///
/// Throws pkmsens::InvalidArgument if G does not have 3 rows or contains NaN/inf.
ZonotopeMax zonotope_max_norm(const Eigen::Ref<const MatX>& G);

}  // namespace pkmsens
