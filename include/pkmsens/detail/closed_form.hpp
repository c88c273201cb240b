#pragma once
// Internal (not installed): Gaussian helpers shared by the closed form and the Monte Carlo.
#include <pkmsens/types.hpp>

namespace pkmsens {
namespace detail {

// cov(J e) = J diag(sigma^2) J^T for independent e_k with standard deviations sigma_k.
Mat3 covariance(const Mat3X& J, const VecX& sigma);
// The radius r with P(|X| <= r) = 1 - 1e-6 for X ~ N(0, cov) (bisection on the closed form).
double gaussian_radius(const Mat3& cov);

}  // namespace detail
}  // namespace pkmsens
