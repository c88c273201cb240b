// Monte Carlo of a machine at a pose (monte_carlo.hpp): chooses the sample model and the
// histogram ranges, then runs the engine (monte_carlo_engine.cpp).
#include <pkmsens/monte_carlo.hpp>

#include <algorithm>
#include <memory>
#include <string>

#include <pkmsens/detail/closed_form.hpp>
#include <pkmsens/detail/exact_model.hpp>
#include <pkmsens/errors.hpp>
#include <pkmsens/worst_case.hpp>

namespace pkmsens {

ErrorModel parse_error_model(const std::string& name) {
  if (name == "linear") return ErrorModel::linear;
  if (name == "exact") return ErrorModel::exact;
  throw InvalidArgument("model must be 'linear' or 'exact', got '" + name + "'");
}

std::string to_string(ErrorModel model) { return model == ErrorModel::linear ? "linear" : "exact"; }

MonteCarloResult monte_carlo(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                             MonteCarloOptions options) {
  const ErrorModel model = options.model;
  if (model == ErrorModel::exact && tolerances.parameters() != ParameterSet::raw)
    throw InvalidArgument("model='exact' needs parameters='raw': the exact model is driven by the 60 raw errors");
  const Vec3 rho = machine.checked_joints(p);
  const Mat6X X = error_map(machine, p, tolerances.parameters());
  const bool normal = tolerances.distribution() == Distribution::normal;
  const double margin = model == ErrorModel::exact ? 1.25 : 1.0;
  double& position_range = options.histogram_range[0];
  double& orientation_range = options.histogram_range[1];
  if (position_range <= 0 || orientation_range <= 0) {
    double rp, ro;
    if (normal) {
      const VecX sigma = tolerances.sigma();
      rp = detail::gaussian_radius(detail::covariance(X.topRows<3>(), sigma));
      ro = detail::gaussian_radius(detail::covariance(X.bottomRows<3>(), sigma));
    } else {
      const WorstCase wc = worst_case(machine, p, tolerances);
      rp = wc.position * (1 + 1e-9);
      ro = wc.orientation * (1 + 1e-9);
    }
    // A zero map (nothing moves) still needs a valid histogram range, and a range below
    // kMinRange would make the bin widths (and the densities) overflow.
    constexpr double kMinRange = 1e-250;
    if (position_range <= 0) position_range = std::max(margin * rp, kMinRange);
    if (orientation_range <= 0) orientation_range = std::max(margin * ro, kMinRange);
  }
  std::unique_ptr<SampleModel> sampler;
  if (model == ErrorModel::linear) {
    if (normal && options.gaussian_shortcut)
      sampler = std::make_unique<GaussianModel>(X, tolerances.errors());
    else
      sampler = std::make_unique<LinearModel>(X, tolerances.errors());
  } else {
    // Newton from the linear prediction X e, on SIMD lanes (docs/math.md#exact-model).
    sampler = std::make_unique<detail::ExactModel>(machine, p, rho, X, tolerances.errors());
  }
  return run_monte_carlo(*sampler, options);
}

}  // namespace pkmsens
