#pragma once
// Tolerance analysis of a machine at a pose (SPEC 4): exact worst case, closed-form
// probabilities for normal errors on the linear model, and Monte Carlo on the linear or the
// exact model.
#include <string>
#include <utility>

#include <Eigen/Core>

#include <pkmsens/machine.hpp>
#include <pkmsens/monte_carlo.hpp>

namespace pkmsens {

// Which parameters the tolerances are given on: the 60 raw errors (SPEC 3.1) or the paper's
// 33 position parameters of J (the 18 orientation parameters of J_theta are among them, so
// position and orientation are driven by one consistent sample).
enum class ParameterSet { raw, paper };
ParameterSet parse_parameter_set(const std::string& name);  // "raw" | "paper"
std::string to_string(ParameterSet set);
int parameter_count(ParameterSet set);  // 60 or 33
bool parameter_is_angle(ParameterSet set, int k);

struct ToleranceSpec {
  ParameterSet parameters = ParameterSet::raw;
  ErrorSpec errors;  // one tolerance per parameter (mm or rad), distribution, k_sigma

  // The same tolerance for every length (mm) and every angle (rad).
  static ToleranceSpec by_kind(double length, double angle, Distribution distribution = Distribution::normal,
                               double k_sigma = 3.0, ParameterSet parameters = ParameterSet::raw);
  void validate() const;  // throws InvalidArgument
};

// The linear map from the spec's parameters to (dp, dtheta) at p: 6 x 60 ([J_raw; J_theta_raw],
// from the generated linearisation) or 6 x 33 ([J; J_theta placed in the 33 columns]).
Eigen::Matrix<double, 6, Eigen::Dynamic> error_map(const Machine& machine, const Vec3& p, ParameterSet set);

struct WorstCaseResult {
  double position = 0;                 // exact max |dp| over the tolerance box (mm)
  double orientation = 0;              // exact max |dtheta| (rad)
  double position_bounds[2] = {0, 0};  // cheap bounds: sum_k t_k |J_:k| and |sum_k t_k |J_:k||
  double orientation_bounds[2] = {0, 0};
  Eigen::VectorXd position_errors;     // the maximising error vector (a vertex of the box)
  Eigen::VectorXd orientation_errors;
};
WorstCaseResult worst_case(const Machine& machine, const Vec3& p, const ToleranceSpec& spec);

// P(|dp| <= position_threshold), P(|dtheta| <= orientation_threshold) for normal errors on the
// linear model: generalized chi-square CDFs with the eigenvalues of J S J^T as weights.
// Throws InvalidArgument for a non-normal distribution or negative/non-finite thresholds.
std::pair<double, double> probability(const Machine& machine, const Vec3& p, const ToleranceSpec& spec,
                                      double position_threshold, double orientation_threshold);

enum class ErrorModel { linear, exact };
ErrorModel parse_error_model(const std::string& name);  // "linear" | "exact"

// Monte Carlo at p. options.position_range / orientation_range <= 0 choose the histogram range
// automatically (the exact worst case for bounded distributions, the 1 - 1e-6 quantile of the
// linear model for normal ones; 25 % more for the exact model). Linear + normal uses the exact
// 6-D Gaussian shortcut (SPEC 4) unless keep_raw is set. The exact model needs raw parameters;
// samples whose Newton solve fails are counted in n_failed and listed in failed_indices.
McResult monte_carlo(const Machine& machine, const Vec3& p, const ToleranceSpec& spec, ErrorModel model,
                     McOptions options, bool gaussian_shortcut = true);

}  // namespace pkmsens
