// Tolerances and the linear error map (tolerance.hpp).
#include <pkmsens/tolerance.hpp>

#include <cmath>
#include <string>

#include <pkmsens/checks.hpp>
#include <pkmsens/errors.hpp>
#include <pkmsens/parameters.hpp>

namespace pkmsens {
namespace {

// Positions of the 6 orientation parameters (dl dm dthAx dthAy dgx dgy) among a leg's 11.
constexpr int kOrientationIn11[6] = {7, 8, 4, 5, 9, 10};

}  // namespace

ParameterSet parse_parameter_set(const std::string& name) {
  if (name == "raw") return ParameterSet::raw;
  if (name == "paper") return ParameterSet::paper;
  detail::fail("parameters", detail::one_of({"raw", "paper"}) + " (the 60 raw errors or the 33 parameters of J)",
               detail::quote(name));
}

std::string to_string(ParameterSet set) { return set == ParameterSet::raw ? "raw" : "paper"; }

int parameter_count(ParameterSet set) { return set == ParameterSet::raw ? kNumRaw : 33; }

bool parameter_is_angle(ParameterSet set, int k) {
  return set == ParameterSet::raw ? raw_parameter_is_angle(k) : position_parameter_is_angle(k);
}

Tolerances::Tolerances(ParameterSet parameters, const VecX& values, Distribution distribution, double k_sigma,
                       int stream)
    : parameters_(parameters) {
  const int m = parameter_count(parameters);
  if (values.size() != m)
    detail::fail("values", "of shape (" + std::to_string(m) + ",) for parameters='" + to_string(parameters) + "'",
                 "shape (" + std::to_string(values.size()) + ",)");
  const auto& labels = parameters == ParameterSet::raw ? raw_parameters() : position_parameters();
  for (int k = 0; k < m; ++k)
    if (!(std::isfinite(values[k]) && values[k] >= 0))  // the message is built only for a bad value
      detail::check_nonnegative(values[k], "values[" + std::to_string(k) + "] (" + labels[k] + ")",
                                parameter_is_angle(parameters, k) ? "a tolerance in rad" : "a tolerance in mm");
  detail::check_positive(k_sigma, "k_sigma");
  if (!(values / k_sigma).allFinite())
    detail::fail("k_sigma", "large enough that sigma = t / k_sigma is finite", detail::show(k_sigma));
  errors_.tolerance = values;
  errors_.distribution = distribution;
  errors_.k_sigma = k_sigma;
  check_stream(stream);
  errors_.stream = stream;
  errors_.validate();
}

Tolerances Tolerances::by_kind(double length, double angle, Distribution distribution, double k_sigma,
                               ParameterSet parameters, int stream) {
  detail::check_nonnegative(length, "length", "the tolerance of every length, mm");
  detail::check_nonnegative(angle, "angle", "the tolerance of every angle, rad");
  const int m = parameter_count(parameters);
  VecX values(m);
  for (int k = 0; k < m; ++k) values(k) = parameter_is_angle(parameters, k) ? angle : length;
  return Tolerances(parameters, values, distribution, k_sigma, stream);
}

void check_tolerance_limit(const Tolerances& tolerances, bool by_kind) {
  const ParameterSet set = tolerances.parameters();
  const auto& labels = set == ParameterSet::raw ? raw_parameters() : position_parameters();
  for (int k = 0; k < tolerances.values().size(); ++k) {
    const double t = tolerances.values()[k];
    if (t <= kMaxTolerance) continue;
    const bool angle = parameter_is_angle(set, k);
    const std::string unit = angle ? "rad" : "mm";
    if (by_kind)
      detail::fail(angle ? "angle" : "length",
                   "<= " + detail::show(kMaxTolerance) + " (the tolerance of every " + (angle ? "angle" : "length") +
                       ", " + unit + ")",
                   detail::show(t));
    detail::fail("values[" + std::to_string(k) + "] (" + labels[k] + ")",
                 "<= " + detail::show(kMaxTolerance) + " (a tolerance in " + unit + ")", detail::show(t));
  }
}

Mat6X error_map(const Machine& machine, const Vec3& p, ParameterSet set) {
  if (set == ParameterSet::raw) return machine.raw_jacobian(p);
  DvmResult r;
  machine.closed_form(p, &r);
  Mat6X X = Mat6X::Zero(6, 33);
  X.topRows<3>() = r.J;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 6; ++k) X.block<3, 1>(3, 11 * i + kOrientationIn11[k]) = r.J_theta.col(6 * i + k);
  return X;
}

}  // namespace pkmsens
