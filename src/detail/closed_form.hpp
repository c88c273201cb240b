#pragma once
// Internal (not installed): Gaussian helpers shared by the closed form and the Monte Carlo.
#include <pkmsens/types.hpp>

namespace pkmsens {
namespace detail {

// cov(J e) = J diag(sigma^2) J^T for independent e_k with standard deviations sigma_k, as
// scale^2 * unit with unit of order 1 (scale a power of two): neither underflows nor overflows
// for errors of any size.
struct ScaledCovariance {
  Mat3 unit;
  double scale;
};
ScaledCovariance covariance(const Mat3X& J, const VecX& sigma);
// A radius r with P(|X| <= r) >= 1 - 1e-6 for X ~ N(0, cov), at most 13 % above the exact
// 1 - 1e-6 radius: sqrt(lambda_max q_k) (no CDF evaluation).
double gaussian_radius(const ScaledCovariance& cov);

}  // namespace detail
}  // namespace pkmsens
