#include <pkmsens/machine.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>

#include <pkmsens/checks.hpp>
#include <pkmsens/errors.hpp>
#include <pkmsens/gen/machines.hpp>

#include "detail/plugins.hpp"
#include <pkmsens/rotation.hpp>

namespace pkmsens {
namespace {

// Matrices whose Frobenius condition estimate exceeds this are treated as singular.
constexpr double kMaxCondition = 1e12;

std::string fmt(const Vec3& v) { return detail::show_point(v); }

template <int N>
Eigen::Matrix<double, N, N> checked_inverse(const Eigen::Matrix<double, N, N>& M, const char* what, const Vec3& p) {
  Eigen::Matrix<double, N, N> inv;
  double cond = INFINITY;
  if (M.allFinite()) {
    // Frobenius-norm condition estimate |M| |M^-1| (within a factor N of the 2-norm one).
    if constexpr (N <= 4) {
      double det;
      bool invertible;
      M.computeInverseAndDetWithCheck(inv, det, invertible, 0.0);
      if (invertible) cond = M.norm() * inv.norm();
    } else {
      inv = Eigen::PartialPivLU<Eigen::Matrix<double, N, N>>(M).inverse();
      if (inv.allFinite()) cond = M.norm() * inv.norm();
    }
  }
  if (!(cond < kMaxCondition)) {
    std::ostringstream s;
    s << "p = " << fmt(p) << " is a singular pose: " << what << " has condition number " << cond << " (limit "
      << kMaxCondition << ")";
    throw SingularPose(s.str());
  }
  return inv;
}

// The dimensions not given (NaN): plain defaults first, then derived ones (which may read the others).
void fill_defaults(const MachineCode& code, std::vector<double>* dims) {
  std::vector<double>& d = *dims;
  for (int k = 0; k < code.num_dims; ++k)
    if (std::isnan(d[k]) && !code.dims[k].has_derived_default) d[k] = code.dims[k].default_value;
  for (int k = 0; k < code.num_dims; ++k)
    if (std::isnan(d[k])) {
      d[k] = code.derived_default(k, d.data());
      if (!std::isfinite(d[k]) || d[k] <= 0)
        throw InvalidArgument(std::string("the derived default of dimension ") + code.dims[k].name +
                              " is not > 0 for these dimensions; give it explicitly");
    }
}

}  // namespace

Machine::Machine(const MachineCode& code, const std::map<std::string, double>& dims)
    : code_(&code), name_(code.name), dims_(code.num_dims, NAN) {
  for (const auto& [key, value] : dims) {
    int index = -1;
    for (int k = 0; k < code.num_dims; ++k)
      if (key == code.dims[k].name) index = k;
    if (index < 0) {
      std::string allowed;
      for (int k = 0; k < code.num_dims; ++k) allowed += std::string(k ? ", " : "") + code.dims[k].name;
      throw InvalidArgument("unknown dimension '" + key + "' for machine '" + name_ + "'; allowed: " + allowed);
    }
    if (!std::isfinite(value) || value <= 0 || value > 1e9)
      detail::fail(key, "in (0, 1e9] (a dimension in mm)", detail::show(value));
    dims_[index] = value;
  }
  fill_defaults(code, &dims_);
  set_workspace(code);
  for (int i = 0; i < 3; ++i)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R_[i](r, c) = code.leg_frames[i][r][c];
  code.leg_vectors(dims_.data(), &a0_, &c0_);
  // A machine file may give leg vectors that are not real at some dimensions (a square root of
  // a negative number, a division by zero): refused here, naming the dimensions, rather than
  // failing later as "unreachable" or "overflows".
  if (!a0_.allFinite() || !c0_.allFinite()) {
    std::string given;
    for (int k = 0; k < code.num_dims; ++k)
      given += std::string(k ? ", " : "") + code.dims[k].name + "=" + detail::show(dims_[k]);
    const bool bad_a = !a0_.allFinite();
    int leg = 0;
    for (int i = 0; i < 3; ++i)
      if (!(bad_a ? a0_.col(i) : c0_.col(i)).allFinite()) {
        leg = i;
        break;
      }
    throw InvalidArgument("machine '" + name_ + "': the leg vector " + (bad_a ? "a0" : "c0") + " of leg " +
                          std::to_string(leg + 1) + " is not finite at the dimensions " + given +
                          " (its expression in the machine file is not real there); choose dimensions inside the "
                          "machine's valid range");
  }
  L_ = dim("L");
  d_ = dim("d");
}

void Machine::set_workspace(const MachineCode& code) {
  // At the default dimensions the table's values (each machine-file number or expression rounded
  // once, exactly), elsewhere the generated expressions of the dimensions.
  std::vector<double> defaults(code.num_dims, NAN);
  fill_defaults(code, &defaults);
  workspace_ = code.workspace;
  points_.assign(code.points, code.points + code.num_points);
  if (defaults == dims_) return;
  const double* d = dims_.data();
  for (int c = 0; c < 3; ++c) {
    workspace_.lo[c] = code.workspace_value(c, d);
    workspace_.hi[c] = code.workspace_value(3 + c, d);
  }
  workspace_.radius = code.workspace_value(6, d);
  for (int k = 0; k < code.num_points; ++k)
    for (int c = 0; c < 3; ++c) points_[k].xyz[c] = code.workspace_value(7 + 3 * k + c, d);
  bool ok = std::isfinite(workspace_.radius) && (code.workspace.type == WorkspaceType::box || workspace_.radius > 0);
  for (int c = 0; c < 3; ++c)
    ok =
        ok && std::isfinite(workspace_.lo[c]) && std::isfinite(workspace_.hi[c]) && workspace_.lo[c] < workspace_.hi[c];
  for (const NamedPoint& p : points_)
    for (int c = 0; c < 3; ++c) ok = ok && std::isfinite(p.xyz[c]);
  if (!ok) {
    std::string given;
    for (int k = 0; k < code.num_dims; ++k)
      given += std::string(k ? ", " : "") + code.dims[k].name + "=" + detail::show(dims_[k]);
    throw InvalidArgument("machine '" + name_ +
                          "': the workspace (its bounds and points are expressions of the "
                          "dimensions in the machine file) is empty or not finite at the dimensions " +
                          given + "; choose dimensions inside the machine's valid range");
  }
}

Machine Machine::create(const std::string& name, const std::map<std::string, double>& dims) {
  std::string allowed;
  for (const MachineCode* c : available()) {
    if (name == c->name) return Machine(*c, dims);
    allowed += std::string(allowed.empty() ? "" : ", ") + c->name;
  }
  throw InvalidArgument("unknown machine '" + name + "'; available: " + allowed +
                        " (a machine file is loaded with pkmsens::load_machine)");
}

std::vector<const MachineCode*> Machine::available() {
  const auto& list = gen::all_machines();
  std::vector<const MachineCode*> out(list.begin(), list.end());
  for (const MachineCode* c : detail::plugin_machines()) out.push_back(c);
  return out;
}

double Machine::dim(const std::string& key) const {
  for (int k = 0; k < code_->num_dims; ++k)
    if (key == code_->dims[k].name) return dims_[k];
  throw InvalidArgument("unknown dimension '" + key + "' for machine '" + name_ + "'");
}

const Mat3& Machine::leg_frame(int leg) const {
  detail::check_index(leg, 3, "leg");
  return R_[leg];
}

Vec3 Machine::guide_direction(int leg) const { return leg_frame(leg).col(0); }

Vec3 Machine::checked_joints(const Vec3& p) const {
  if (!p.allFinite()) throw InvalidArgument("pose p = " + fmt(p) + " must be finite");
  Vec3 rho, disc;
  code_->inverse_kinematics(p, dims_.data(), &rho, &disc);
  const double L2 = L_ * L_;
  for (int i = 0; i < 3; ++i)
    if (!(disc(i) > 1e-12 * L2))
      throw UnreachablePose("pose p = " + fmt(p) + " is unreachable: leg " + std::to_string(i + 1) +
                            " cannot reach it with bars of length L = " + std::to_string(L_) +
                            " (the platform joint is too far from the guide axis)");
  return rho;
}

Vec3 Machine::inverse_kinematics(const Vec3& p) const { return checked_joints(p); }

Vec3 Machine::forward_kinematics(const Vec3& rho) const {
  if (!rho.allFinite()) throw InvalidArgument("joint coordinates rho = " + fmt(rho) + " must be finite");
  const double L = L_;
  // Sphere centres: P lies at distance L from S_i = A_i + rho_i u_i - R_i c0.
  Vec3 S[3];
  for (int i = 0; i < 3; ++i) S[i] = R_[i] * (a0_.col(i) + rho(i) * Vec3::UnitX() - c0_.col(i));
  // Subtracting sphere 1 from spheres 2, 3 gives two planes; P = P0 + t n on their line.
  Eigen::Matrix<double, 2, 3> M;
  M.row(0) = 2 * (S[1] - S[0]).transpose();
  M.row(1) = 2 * (S[2] - S[0]).transpose();
  const Eigen::Vector2d b(S[1].squaredNorm() - S[0].squaredNorm(), S[2].squaredNorm() - S[0].squaredNorm());
  const Vec3 n = (S[1] - S[0]).cross(S[2] - S[0]);
  const double scale = (S[1] - S[0]).norm() * (S[2] - S[0]).norm();
  if (!n.allFinite() || !std::isfinite(scale))
    throw InvalidArgument("forward kinematics: rho = " + fmt(rho) + " is too large (the computation overflows)");
  if (!(n.norm() > 1e-12 * scale))
    throw UnreachablePose("forward kinematics: the sphere centres for rho = " + fmt(rho) +
                          " are collinear (singular configuration)");
  const Vec3 P0 = M.transpose() * (M * M.transpose()).inverse() * b;  // minimum-norm point
  const Vec3 q = P0 - S[0];
  const double A = n.squaredNorm(), B = 2 * n.dot(q), C = q.squaredNorm() - L * L;
  const double disc = B * B - 4 * A * C;
  if (!(disc >= 0))
    throw UnreachablePose("forward kinematics: no assembly exists for rho = " + fmt(rho) +
                          " (the three spheres of radius L do not meet)");
  const double sq = std::sqrt(disc);
  const double roots[2] = {(-B + sq) / (2 * A), (-B - sq) / (2 * A)};
  // Keep the branch of the machine file: sign(w_i . u_i) = -branch_i for all legs. Far outside
  // the workspace both assemblies may satisfy it; then take the one whose bars are most
  // aligned with their working direction (largest min_i of -branch_i w_i . u_i), the one
  // continuously connected to the nominal configurations.
  double worst[2];
  for (int k = 0; k < 2; ++k) {
    const Vec3 P = P0 + roots[k] * n;
    worst[k] = INFINITY;
    for (int i = 0; i < 3; ++i)
      worst[k] = std::min(worst[k], -code_->branch[i] * (P - S[i]).dot(guide_direction(i)) / L);
  }
  // Coplanar parallel guides (the Triaglide): the two assemblies are mirror images through the
  // plane of the guides and their bars make the same angles with the guides, so the branch cannot
  // tell them apart; then take the one on the side of the workspace (nearer its centre).
  if (worst[0] > 0 && worst[1] > 0 && std::abs(worst[0] - worst[1]) <= 1e-9) {
    Vec3 centre;
    for (int c = 0; c < 3; ++c) centre(c) = (workspace_.lo[c] + workspace_.hi[c]) / 2;
    const Vec3 P[2] = {P0 + roots[0] * n, P0 + roots[1] * n};
    return (P[0] - centre).norm() <= (P[1] - centre).norm() ? P[0] : P[1];
  }
  double best = 0;
  Vec3 chosen;
  for (int k = 0; k < 2; ++k)
    if (worst[k] > best) {
      best = worst[k];
      chosen = P0 + roots[k] * n;
    }
  if (best > 0) return chosen;
  throw UnreachablePose("forward kinematics: neither assembly for rho = " + fmt(rho) +
                        " is on the machine's working branch");
}

Mat3 Machine::bar_directions(const Vec3& p, const Vec3& rho) const {
  detail::check_finite(p, "p");
  detail::check_finite(rho, "rho");
  Mat3 w;
  for (int i = 0; i < 3; ++i) w.col(i) = (p + R_[i] * c0_.col(i) - R_[i] * (a0_.col(i) + rho(i) * Vec3::UnitX())) / L_;
  return w;
}

Vec3 Machine::velocity_transmission_factors(const Vec3& p) const {
  const Vec3 rho = checked_joints(p);
  const Mat3 w = bar_directions(p, rho);
  // rho_dot_i = (w_i . P_dot) / (w_i . u_i)  =>  dP/drho = F^-1 diag(w_i . u_i).
  Mat3 F = w.transpose();
  const Mat3 Finv = checked_inverse<3>(F, "the kinematic Jacobian F = [w_1 w_2 w_3]^T", p);
  Vec3 wu;
  for (int i = 0; i < 3; ++i) wu(i) = w.col(i).dot(guide_direction(i));
  const Mat3 dP_drho = Finv * wu.asDiagonal();
  return Eigen::JacobiSVD<Mat3>(dP_drho).singularValues();
}

Mat3x18 Machine::linkage_sensitivity(const Vec3& p) const {
  const Vec3 rho = checked_joints(p);
  Mat3 A;
  Mat3x18 B;
  code_->linkage(p, rho, dims_.data(), nullptr, &A, &B);
  return -checked_inverse<3>(A, "the linkage matrix A = dF/dP", p) * B;
}

Mat6x60 Machine::raw_jacobian(const Vec3& p) const { return raw_jacobian(p, checked_joints(p)); }

Mat6x60 Machine::raw_jacobian(const Vec3& p, const Vec3& rho) const {
  if (!rho.allFinite()) throw InvalidArgument("joint coordinates rho = " + fmt(rho) + " must be finite");
  Mat6 Jx;
  Mat6x60 Je;
  code_->linearization(p, rho, dims_.data(), &Jx, &Je);
  const Mat6 Jx_inv = checked_inverse<6>(Jx, "the closure Jacobian dg/d(P, theta)", p);
  // The two bars of leg i depend only on leg i's 20 errors: dg/de is block diagonal.
  Mat6x60 X;
  for (int i = 0; i < 3; ++i)
    X.middleCols<20>(20 * i).noalias() = -Jx_inv.middleCols<2>(2 * i) * Je.block<2, 20>(2 * i, 20 * i);
  return X;
}

void Machine::closed_form(const Vec3& p, DvmResult* out) const { closed_form(p, checked_joints(p), out); }

void Machine::closed_form(const Vec3& p, const Vec3& rho, DvmResult* out) const {
  const Mat3 w = bar_directions(p, rho);
  const double d = d_;
  Mat3 D, F, H;
  Eigen::Matrix<double, 3, 24> E = Eigen::Matrix<double, 3, 24>::Zero();
  Mat3x21 G = Mat3x21::Zero();
  for (int i = 0; i < 3; ++i) {
    const Mat3& R = R_[i];
    const Vec3 wi = w.col(i);
    const Vec3 n = R.col(2).cross(wi);  // n_i = R_i e_2 x w_i
    D.row(i) = d * n.transpose();
    E(i, 8 * i) = 1;
    E(i, 8 * i + 1) = wi.dot(R.col(2));
    E.block<1, 3>(i, 8 * i + 2) = d * n.transpose() * R;
    E.block<1, 3>(i, 8 * i + 5) = d * n.transpose() * R;
    F.row(i) = wi.transpose();
    G(i, 7 * i) = 1;
    G.block<1, 3>(i, 7 * i + 1) = wi.transpose() * R;
    G.block<1, 3>(i, 7 * i + 4) = rho(i) * R.col(0).cross(wi).transpose() * R;
    H.row(i) = -(R * c0_.col(i)).cross(wi).transpose();
  }
  const Mat3 Dinv = checked_inverse<3>(D, "the orientation matrix D", p);
  const Mat3 Finv = checked_inverse<3>(F, "the kinematic Jacobian F = [w_1 w_2 w_3]^T", p);
  const Eigen::Matrix<double, 3, 24> Jtt24 = Dinv * E;
  // Drop the dthAz and dgz columns (no effect on the orientation): keep dl dm dthAx dthAy dgx dgy.
  static constexpr int keep[6] = {0, 1, 2, 3, 5, 6};
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 6; ++k) out->J_theta.col(6 * i + k) = Jtt24.col(8 * i + keep[k]);
  out->J_pp = Finv * G;
  out->J_ptheta = Finv * H * out->J_theta;
  for (int i = 0; i < 3; ++i) {
    auto Ji = out->J.middleCols<11>(11 * i);
    Ji.leftCols<7>() = out->J_pp.middleCols<7>(7 * i);  // dL, de (3), dthA (3)
    Ji.col(4) += out->J_ptheta.col(6 * i + 2);          // dthAx: both routes
    Ji.col(5) += out->J_ptheta.col(6 * i + 3);          // dthAy
    Ji.col(7) = out->J_ptheta.col(6 * i + 0);           // dl
    Ji.col(8) = out->J_ptheta.col(6 * i + 1);           // dm
    Ji.col(9) = out->J_ptheta.col(6 * i + 4);           // dgx
    Ji.col(10) = out->J_ptheta.col(6 * i + 5);          // dgy
  }
}

DvmResult Machine::dvm(const Vec3& p) const {
  DvmResult r;
  const Vec3 rho = checked_joints(p);  // once for both routes
  closed_form(p, rho, &r);
  const Mat6x60 X = raw_jacobian(p, rho);
  r.J_raw = X.topRows<3>();
  r.J_theta_raw = X.bottomRows<3>();
  return r;
}

Vec11 Machine::mu_from(const Mat3x33& J) {
  detail::check_finite(J, "J");
  Vec11 mu;
  for (int k = 0; k < 11; ++k)
    mu(k) = std::sqrt(J.col(k).squaredNorm() + J.col(11 + k).squaredNorm() + J.col(22 + k).squaredNorm());
  return mu;
}

Vec6 Machine::nu_from(const Mat3x18& Jt) {
  detail::check_finite(Jt, "J_theta");
  Vec6 nu;
  for (int r = 0; r < 6; ++r) {
    Vec3 v;  // nu_xr, nu_yr, nu_zr
    for (int row = 0; row < 3; ++row)
      v(row) = std::sqrt(Jt(row, r) * Jt(row, r) + Jt(row, 6 + r) * Jt(row, 6 + r) + Jt(row, 12 + r) * Jt(row, 12 + r));
    // Q_r = Rz(nu_z) Ry(nu_y) Rx(nu_x), the paper's matrix; nu_r = its rotation angle.
    const Mat3 Q = (Eigen::AngleAxisd(v.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(v.y(), Vec3::UnitY()) *
                    Eigen::AngleAxisd(v.x(), Vec3::UnitX()))
                       .toRotationMatrix();
    nu(r) = rotation_angle(Q);
  }
  return nu;
}

Vec6 Machine::nu_small_angle_from(const Mat3x18& Jt) {
  detail::check_finite(Jt, "J_theta");
  Vec6 nu;
  for (int r = 0; r < 6; ++r)
    nu(r) = std::sqrt(Jt.col(r).squaredNorm() + Jt.col(6 + r).squaredNorm() + Jt.col(12 + r).squaredNorm());
  return nu;
}

Vec11 Machine::mu(const Vec3& p) const {
  DvmResult r;
  closed_form(p, &r);
  return mu_from(r.J);
}

Vec6 Machine::nu(const Vec3& p) const {
  DvmResult r;
  closed_form(p, &r);
  return nu_from(r.J_theta);
}

Vec6 Machine::nu_small_angle(const Vec3& p) const {
  DvmResult r;
  closed_form(p, &r);
  return nu_small_angle_from(r.J_theta);
}

double Machine::newton_tolerance(const Vec3& p, double tolerance) const {
  return std::max(tolerance, 8 * std::numeric_limits<double>::epsilon() * (L_ + p.norm()));
}

double Machine::newton_lever(const Vec3& p, const Vec3& rho) const {
  return L_ + a0_.colwise().norm().maxCoeff() + c0_.colwise().norm().maxCoeff() + rho.cwiseAbs().maxCoeff() + p.norm();
}

PoseError Machine::pose_error(const Vec3& p, const Vec60& errors, const NewtonOptions& options) const {
  return pose_error(p, checked_joints(p), errors, options);
}

PoseError Machine::pose_error(const Vec3& p, const Vec3& rho, const Vec60& errors, const NewtonOptions& options) const {
  if (!errors.allFinite()) throw InvalidArgument("errors must be 60 finite numbers (docs/math.md#raw-errors order)");
  if (!p.allFinite()) throw InvalidArgument("pose p = " + fmt(p) + " must be finite");
  if (!rho.allFinite()) throw InvalidArgument("joint coordinates rho = " + fmt(rho) + " must be finite");
  if (!(options.tolerance > 0) || !std::isfinite(options.tolerance) || options.max_iterations < 0)
    throw InvalidArgument("Newton options need a finite tolerance > 0 and max_iterations >= 0");
  Mat3 rot[9];
  for (int i = 0; i < 3; ++i) {
    rot[3 * i + 0] = rotation_from_vector(errors.segment<3>(20 * i + raw::dthA));
    rot[3 * i + 1] = rotation_from_vector(errors.segment<3>(20 * i + raw::dthB));
    rot[3 * i + 2] = rotation_from_vector(errors.segment<3>(20 * i + raw::dthC));
  }
  if (!options.start.allFinite()) throw InvalidArgument("Newton options: start must be finite");
  Vec3 P = p + options.start.head<3>();
  Mat3 Rp = rotation_from_vector(options.start.tail<3>());
  Vec6 g;
  Mat6 J;
  Eigen::PartialPivLU<Mat6> lu;
  // The residual cannot be computed more accurately than a few ulps of the lengths involved:
  // the tolerance is never set below that floor (it matters only for very large machines).
  const double tolerance = newton_tolerance(p, options.tolerance);
  double res = INFINITY, previous = INFINITY;
  bool refresh = !options.nominal_chord;  // evaluate and factorise the Jacobian at this iterate
  bool factor_pending = false;            // factorise J (the nominal pose's) before the first step
  if (options.nominal_chord) {
    Mat3 rot0[9];
    for (Mat3& r : rot0) r = Mat3::Identity();
    code_->residual(p, Mat3::Identity(), rho, Vec60::Zero(), rot0, dims_.data(), nullptr, &J);
    if (!J.allFinite()) throw SingularPose("pose error at p = " + fmt(p) + ": the closure Jacobian is not finite");
    factor_pending = true;
  }
  double lengths = 0, angles = 0;
  for (int i = 0; i < 3; ++i) {
    const auto leg = errors.segment<kRawPerLeg>(kRawPerLeg * i).cwiseAbs();
    const double a =
        leg.segment<3>(raw::dthA).sum() + leg.segment<3>(raw::dthB).sum() + leg.segment<3>(raw::dthC).sum();
    angles += a;
    lengths += leg.sum() - a;
  }
  const double lever = newton_lever(p, rho);
  const double jump_limit = 1e3 * (lengths + lever * angles) + 1e-9 * L_;
  // Newton with a frozen Jacobian (chord method): for small errors the Jacobian barely changes,
  // so each step still gains several digits at a fraction of the cost; it is refreshed whenever
  // the residual stops falling fast (or fails to fall).
  for (int it = 0; it <= options.max_iterations; ++it) {
    code_->residual(P, Rp, rho, errors, rot, dims_.data(), &g, refresh ? &J : nullptr);
    if (!g.allFinite() || (refresh && !J.allFinite())) {
      res = NAN;
      break;
    }
    res = g.cwiseAbs().maxCoeff();
    if (res <= tolerance && it > 0) return PoseError{P - p, rotation_to_vector(Rp), it, res};
    if (!refresh && !factor_pending && !(res < (options.nominal_chord ? 1e-1 : 1e-3) * previous)) {
      code_->residual(P, Rp, rho, errors, rot, dims_.data(), nullptr, &J);
      refresh = true;
    }
    if (refresh || factor_pending) {
      lu.compute(J);
      // Condition estimate at the start (where the pose is judged); on later refreshes a cheap
      // screen on the LU pivots decides whether the estimate is needed.
      const auto piv = lu.matrixLU().diagonal().cwiseAbs();
      if (((it == 0 && options.check_conditioning) || !(piv.minCoeff() > 1e-6 * piv.maxCoeff())) &&
          !(1.0 / lu.rcond() < kMaxCondition)) {
        std::ostringstream msg;
        msg << "pose error at p = " << fmt(p) << ": the closure Jacobian dg/d(P, theta) is singular "
            << "(condition number " << 1.0 / lu.rcond() << ", limit " << kMaxCondition << ")";
        throw SingularPose(msg.str());
      }
      refresh = factor_pending = false;
    }
    // The Jacobian has been checked at the starting pose; zero errors stop here.
    if (res <= tolerance) return PoseError{P - p, rotation_to_vector(Rp), it, res};
    if (it == options.max_iterations) break;
    const Vec6 step = -lu.solve(g);
    if (!step.allFinite()) {
      res = NAN;
      break;
    }
    P += step.head<3>();
    Rp = rotation_from_vector(step.tail<3>()) * Rp;
    const double before = previous;
    previous = res;
    // The errors move the platform by at most about |J| |e|: a jump far beyond that (1000 times
    // a generous bound on |J| |e|) means Newton is heading for another assembly of the machine.
    if (!((P - p).norm() <= jump_limit)) {
      std::ostringstream msg;
      msg << "pose error at p = " << fmt(p)
          << ": Newton left the neighbourhood of the nominal pose (|dp| = " << (P - p).norm()
          << " mm); the errors are too large, or the pose is close to a singularity";
      throw NotConverged(msg.str());
    }
    if (options.nominal_chord && it > 0) {
      // The chord method contracts the error by about C per step: the new iterate is off by about
      // C |step|, below the pose's resolution here, so a further step could not change it.
      const double C = res / before;
      if (C < 1e-2 && C * step.head<3>().cwiseAbs().maxCoeff() <= 0x1p-52 * P.cwiseAbs().maxCoeff() &&
          C * step.tail<3>().cwiseAbs().maxCoeff() <= 0x1p-52)
        return PoseError{P - p, rotation_to_vector(Rp), it + 1, C * res};
    }
  }
  std::ostringstream s;
  s << "pose error at p = " << fmt(p) << ": Newton did not converge in " << options.max_iterations
    << " iterations (max |g| = " << res << " mm, tolerance " << options.tolerance
    << "); are the errors too large for this pose?";
  throw NotConverged(s.str());
}

}  // namespace pkmsens
