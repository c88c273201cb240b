#include <pkmsens/tolerance.hpp>

#include <algorithm>
#include <cmath>
#include <memory>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>
#include <pkmsens/parameters.hpp>
#include <pkmsens/worst_case.hpp>

namespace pkmsens {
namespace {

// Positions of the 6 orientation parameters (dl dm dthAx dthAy dgx dgy) among a leg's 11.
constexpr int kOrientationIn11[6] = {7, 8, 4, 5, 9, 10};

void check_threshold(double t, const char* name) {
  if (!std::isfinite(t) || t < 0)
    throw InvalidArgument(std::string(name) + " threshold must be a finite number >= 0, got " + std::to_string(t));
}

Eigen::Matrix3d covariance(const Eigen::Matrix<double, 3, Eigen::Dynamic>& J, const Eigen::VectorXd& sigma) {
  const Eigen::Matrix<double, 3, Eigen::Dynamic> Js = J * sigma.asDiagonal();
  return Js * Js.transpose();
}

// A radius r with P(|X| <= r) >= 1 - 1e-6 for X ~ N(0, cov), without any CDF evaluation:
// |X|^2 = sum_i lambda_i Z_i^2 <= lambda_max chi^2_k (k = the rank of cov), so
// r = sqrt(lambda_max q_k) with q_k the 1 - 1e-6 quantile of chi-square(k); at most
// sqrt(q_3 / q_1) = 1.13 times the exact 1 - 1e-6 radius (docs/math.md#monte-carlo).
double gaussian_radius(const Eigen::Matrix3d& cov) {
  // chi-square(k) quantiles at 1 - 1e-6 (scipy.stats.chi2.isf(1e-6, k)), rounded up
  constexpr double kQ[4] = {0.0, 23.928126976934830, 27.631021115928550, 30.664849706213600};
  const Eigen::Matrix3d sym = 0.5 * (cov + cov.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(sym, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d lam = es.eigenvalues();
  const double lmax = lam.maxCoeff();
  if (!(lmax > 0)) return 0;
  int k = 0;
  for (int i = 0; i < 3; ++i) k += lam[i] > 1e-12 * lmax ? 1 : 0;
  return std::sqrt(lmax * kQ[k]) * (1 + 1e-12);
}

}  // namespace

ParameterSet parse_parameter_set(const std::string& name) {
  if (name == "raw") return ParameterSet::raw;
  if (name == "paper") return ParameterSet::paper;
  throw InvalidArgument("parameters must be 'raw' (the 60 raw errors) or 'paper' (the 33 parameters of J), got '" +
                        name + "'");
}

std::string to_string(ParameterSet set) { return set == ParameterSet::raw ? "raw" : "paper"; }

int parameter_count(ParameterSet set) { return set == ParameterSet::raw ? kNumRaw : 33; }

bool parameter_is_angle(ParameterSet set, int k) {
  return set == ParameterSet::raw ? raw_parameter_is_angle(k) : position_parameter_is_angle(k);
}

ToleranceSpec ToleranceSpec::by_kind(double length, double angle, Distribution distribution, double k_sigma,
                                     ParameterSet parameters) {
  if (!std::isfinite(length) || length < 0)
    throw InvalidArgument("length tolerance must be a finite number >= 0 (mm), got " + std::to_string(length));
  if (!std::isfinite(angle) || angle < 0)
    throw InvalidArgument("angle tolerance must be a finite number >= 0 (rad), got " + std::to_string(angle));
  ToleranceSpec spec;
  spec.parameters = parameters;
  const int m = parameter_count(parameters);
  spec.errors.tolerance.resize(m);
  for (int k = 0; k < m; ++k) spec.errors.tolerance(k) = parameter_is_angle(parameters, k) ? angle : length;
  spec.errors.distribution = distribution;
  spec.errors.k_sigma = k_sigma;
  spec.validate();
  return spec;
}

void ToleranceSpec::validate() const {
  const int m = parameter_count(parameters);
  if (errors.tolerance.size() != m)
    throw InvalidArgument("tolerance values must have " + std::to_string(m) + " entries for parameters='" +
                          to_string(parameters) + "', got " + std::to_string(errors.tolerance.size()));
  errors.validate();
}

Eigen::Matrix<double, 6, Eigen::Dynamic> error_map(const Machine& machine, const Vec3& p, ParameterSet set) {
  if (set == ParameterSet::raw) return machine.raw_jacobian(p);
  DvmResult r;
  machine.closed_form(p, &r);
  Eigen::Matrix<double, 6, Eigen::Dynamic> X = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, 33);
  X.topRows<3>() = r.J;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 6; ++k) X.block<3, 1>(3, 11 * i + kOrientationIn11[k]) = r.J_theta.col(6 * i + k);
  return X;
}

WorstCaseResult worst_case(const Machine& machine, const Vec3& p, const ToleranceSpec& spec) {
  spec.validate();
  const Eigen::Matrix<double, 6, Eigen::Dynamic> X = error_map(machine, p, spec.parameters);
  const Eigen::VectorXd& t = spec.errors.tolerance;
  WorstCaseResult out;
  const ZonotopeMax zp = zonotope_max_norm(X.topRows<3>() * t.asDiagonal());
  const ZonotopeMax zo = zonotope_max_norm(X.bottomRows<3>() * t.asDiagonal());
  out.position = zp.value;
  out.orientation = zo.value;
  out.position_bounds[0] = zp.bound_sum;
  out.position_bounds[1] = zp.bound_abs;
  out.orientation_bounds[0] = zo.bound_sum;
  out.orientation_bounds[1] = zo.bound_abs;
  out.position_errors = zp.signs.cwiseProduct(t);
  out.orientation_errors = zo.signs.cwiseProduct(t);
  return out;
}

std::pair<double, double> probability(const Machine& machine, const Vec3& p, const ToleranceSpec& spec,
                                      double position_threshold, double orientation_threshold) {
  spec.validate();
  if (spec.errors.distribution != Distribution::normal)
    throw InvalidArgument("the closed-form probability needs distribution='normal' (got '" +
                          to_string(spec.errors.distribution) + "'); use monte_carlo for other distributions");
  check_threshold(position_threshold, "position");
  check_threshold(orientation_threshold, "orientation");
  const Eigen::Matrix<double, 6, Eigen::Dynamic> X = error_map(machine, p, spec.parameters);
  const Eigen::VectorXd sigma = spec.errors.sigma();
  return {gaussian_ball_probability(covariance(X.topRows<3>(), sigma), position_threshold),
          gaussian_ball_probability(covariance(X.bottomRows<3>(), sigma), orientation_threshold)};
}

ErrorModel parse_error_model(const std::string& name) {
  if (name == "linear") return ErrorModel::linear;
  if (name == "exact") return ErrorModel::exact;
  throw InvalidArgument("model must be 'linear' or 'exact', got '" + name + "'");
}

McResult monte_carlo(const Machine& machine, const Vec3& p, const ToleranceSpec& spec, ErrorModel model,
                     McOptions options, bool gaussian_shortcut) {
  spec.validate();
  if (model == ErrorModel::exact && spec.parameters != ParameterSet::raw)
    throw InvalidArgument("model='exact' needs parameters='raw': the exact model is driven by the 60 raw errors");
  const Vec3 rho = machine.checked_joints(p);
  const Eigen::Matrix<double, 6, Eigen::Dynamic> X = error_map(machine, p, spec.parameters);
  const bool normal = spec.errors.distribution == Distribution::normal;
  const double margin = model == ErrorModel::exact ? 1.25 : 1.0;
  if (options.position_range <= 0 || options.orientation_range <= 0) {
    double rp, ro;
    if (normal) {
      const Eigen::VectorXd sigma = spec.errors.sigma();
      rp = gaussian_radius(covariance(X.topRows<3>(), sigma));
      ro = gaussian_radius(covariance(X.bottomRows<3>(), sigma));
    } else {
      const WorstCaseResult wc = worst_case(machine, p, spec);
      rp = wc.position * (1 + 1e-9);
      ro = wc.orientation * (1 + 1e-9);
    }
    // A zero map (nothing moves) still needs a valid histogram range, and a range below
    // kMinRange would make the bin widths (and the densities) overflow.
    constexpr double kMinRange = 1e-250;
    if (options.position_range <= 0) options.position_range = std::max(margin * rp, kMinRange);
    if (options.orientation_range <= 0) options.orientation_range = std::max(margin * ro, kMinRange);
  }
  std::unique_ptr<SampleModel> sampler;
  if (model == ErrorModel::linear) {
    if (normal && gaussian_shortcut)
      sampler = std::make_unique<GaussianModel>(X, spec.errors);
    else
      sampler = std::make_unique<LinearModel>(X, spec.errors);
  } else {
    NewtonOptions newton;
    newton.check_conditioning = false;  // error_map above has checked the pose's conditioning
    // Newton starts from the linear prediction X e (docs/math.md#exact-model).
    const Eigen::Matrix<double, 6, 60> X60 = X;
    sampler = std::make_unique<FunctionModel>(spec.errors, [&machine, p, rho, newton, X60](const double* e, double* out) {
      try {
        NewtonOptions start = newton;
        start.start.noalias() = X60 * Eigen::Map<const Vec60>(e);
        const PoseError r = machine.pose_error(p, rho, Eigen::Map<const Vec60>(e), start);
        Eigen::Map<Vec3> dp(out), theta(out + 3);
        dp = r.dp;
        theta = r.theta;
        return true;
      } catch (const NotConverged&) {
        return false;
      } catch (const SingularPose&) {
        return false;
      }
    });
  }
  return run_monte_carlo(*sampler, options);
}

}  // namespace pkmsens
