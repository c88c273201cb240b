#pragma once
// Internal (not installed): both tails of the generalized chi-square distribution.
#include <pkmsens/types.hpp>

namespace pkmsens {

namespace detail {

// Both tails of the same distribution, {P(Q <= x), P(Q > x)}: the smaller one is computed
// directly (small relative error) and the other as 1 minus it. Same arguments and
// exceptions as gchisq_cdf, which returns .cdf.
struct GchisqTails {
  double cdf;
  double sf;
};
GchisqTails gchisq_tails(const Eigen::Ref<const VecX>& weights, double x);

}  // namespace detail

}  // namespace pkmsens
