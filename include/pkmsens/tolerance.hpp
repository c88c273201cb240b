#pragma once
/// \file
/// Tolerances of the error parameters (docs/math.md#tolerance-analysis): which parameter set
/// they are given on, one tolerance per parameter, their distribution; and the linear map from
/// those parameters to the pose error at a pose.
#include <string>

#include <pkmsens/machine.hpp>
#include <pkmsens/random.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens {

/// Which parameters the tolerances are given on: the 60 raw errors (docs/math.md#raw-errors)
/// or the paper's 33 position parameters of J (the 18 orientation parameters of J_theta are
/// among them, so position and orientation are driven by one consistent sample).
enum class ParameterSet { raw, paper };
ParameterSet parse_parameter_set(const std::string& name);  ///< "raw" | "paper"
/// "raw" | "paper".
std::string to_string(ParameterSet set);
int parameter_count(ParameterSet set);  ///< 60 or 33
/// Whether parameter k of the set is an angle (rad) rather than a length (mm).
bool parameter_is_angle(ParameterSet set, int k);

/// Validated, immutable tolerances (pkmsens.Tolerances in Python): one finite tolerance t_k >= 0
/// per parameter of `parameters` (mm for lengths, rad for angles), the distribution of the errors
/// and k_sigma (sigma_k = t_k / k_sigma for the normal distributions). This is the one place where
/// tolerances are validated (Python converts types and shapes only).
class Tolerances {
 public:
  /// Throws InvalidArgument unless values has parameter_count(parameters) finite entries >= 0,
  /// k_sigma is finite and > 0, every t_k / k_sigma is finite and stream is 1 or 2 (the random
  /// stream of the Monte Carlo draws, ErrorSpec::stream).
  Tolerances(ParameterSet parameters, const VecX& values, Distribution distribution = Distribution::normal,
             double k_sigma = 3.0, int stream = 1);
  /// The same tolerance for every length (mm) and every angle (rad), each finite and >= 0.
  static Tolerances by_kind(double length, double angle, Distribution distribution = Distribution::normal,
                            double k_sigma = 3.0, ParameterSet parameters = ParameterSet::raw, int stream = 1);

  ParameterSet parameters() const { return parameters_; }
  const VecX& values() const { return errors_.tolerance; }
  Distribution distribution() const { return errors_.distribution; }
  double k_sigma() const { return errors_.k_sigma; }
  int stream() const { return errors_.stream; }
  VecX sigma() const { return errors_.sigma(); }
  /// The same values as the Monte Carlo engine's error specification.
  const ErrorSpec& errors() const { return errors_; }

 private:
  ParameterSet parameters_;
  ErrorSpec errors_;
};

/// The largest tolerance of the Python package (mm or rad): far beyond any machine, and it keeps
/// the package's products of tolerances (variances, variance shares) finite. The C++ classes accept
/// any finite tolerance (the Monte Carlo statistics are exact from the smallest to the largest).
constexpr double kMaxTolerance = 1e6;
/// Throws InvalidArgument for the first tolerance above kMaxTolerance, named "values[k] (label)",
/// or "length" / "angle" when the tolerances were given by kind.
void check_tolerance_limit(const Tolerances& tolerances, bool by_kind);

/// The linear map from the parameters of `set` to (dp, dtheta) at p: 6 x 60 ([J_raw; J_theta_raw],
/// from the generated linearisation) or 6 x 33 ([J; J_theta placed in the 33 columns]).
Mat6X error_map(const Machine& machine, const Vec3& p, ParameterSet set);

}  // namespace pkmsens
