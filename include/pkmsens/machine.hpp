#pragma once
/// \file
/// pkmsens::Machine: one Delta-linear machine (its generated code plus run-time dimensions)
/// and every kinematic and sensitivity quantity of docs/math.md at a pose.
#include <map>
#include <string>
#include <vector>

#include <pkmsens/types.hpp>

#include <pkmsens/machine_code.hpp>

namespace pkmsens {

/// Results of the differential vector method at one pose (docs/math.md#closed-forms).
struct DvmResult {
  Mat3x33 J;            ///< delta p = J eps_q (closed form)
  Mat3x18 J_theta;      ///< delta theta = J_tt eps_theta (closed form)
  Mat3x21 J_pp;         ///< F^-1 G
  Mat3x18 J_ptheta;     ///< F^-1 H J_tt
  Mat3x60 J_raw;        ///< from the generated linearisation: delta p per raw error
  Mat3x60 J_theta_raw;  ///< from the generated linearisation: delta theta per raw error
};

/// The exact pose error for given raw errors (docs/math.md#exact-model).
struct PoseError {
  Vec3 dp;          ///< P - P_target (mm)
  Vec3 theta;       ///< rotation vector of the platform (rad, base frame)
  int iterations;   ///< Newton iterations used
  double residual;  ///< final max |g_ij| (mm); its prediction when NewtonOptions::nominal_chord stopped on it
};

/// The options of the exact model's Newton solve (Machine::pose_error).
struct NewtonOptions {
  double tolerance = 1e-12;  ///< on max |g_ij| (mm); never below the rounding floor of the lengths
  int max_iterations = 30;
  /// Estimate the condition number of the closure Jacobian at the start (SingularPose above
  /// 1e12). A caller that has checked the pose already (the Monte Carlo, via raw_jacobian) may
  /// turn this off; a cheap pivot screen and the jump guard remain.
  bool check_conditioning = true;
  /// Newton's starting point (dp mm, rotation vector rad) relative to the nominal pose; the
  /// Monte Carlo starts from the linear prediction [J_raw; J_theta_raw] e (about 2 steps instead
  /// of 3.5). Zero: the nominal pose.
  Eigen::Matrix<double, 6, 1> start = Eigen::Matrix<double, 6, 1>::Zero();
  /// Random stream 2's Newton (docs/math.md#exact-model): the chord method from the Jacobian of the
  /// nominal pose (p without errors) instead of the start's, refreshed only when the residual
  /// falls by less than 10x per step, and a stop as soon as the predicted error of the last step,
  /// (contraction res_k / res_(k-1)) x |step|, is below the double's resolution of the pose (2^-52
  /// of its largest coordinate, of 1 for the rotation); PoseError::residual is then that prediction.
  bool nominal_chord = false;
};

/// A Delta-linear machine at given dimensions: its kinematics, the linkage method, the differential
/// vector method (closed forms and the exact model's linearisation), the sensitivity indices and the
/// exact perturbed model (docs/math.md#machine-model). Python: pkmsens.Machine.
class Machine {
 public:
  /// dims: by name; missing ones take the machine file's default (or derived default).
  explicit Machine(const MachineCode& code, const std::map<std::string, double>& dims = {});
  /// A machine by name ("orthoglide", ...): a built-in (generated) machine or one loaded at
  /// runtime (pkmsens::load_machine, plugin.hpp).
  static Machine create(const std::string& name, const std::map<std::string, double>& dims = {});
  /// Every built-in machine, then every machine loaded at runtime, in load order.
  static std::vector<const MachineCode*> available();

  const MachineCode& code() const { return *code_; }
  const std::string& name() const { return name_; }
  const std::vector<double>& dims() const { return dims_; }
  double dim(const std::string& name) const;

  /// Leg frame R_i (leg frame -> base frame) and guide direction u_i = R_i e_1 of leg i in
  /// {0, 1, 2}; InvalidArgument for any other leg.
  const Mat3& leg_frame(int leg) const;
  Vec3 guide_direction(int leg) const;
  /// Leg vectors in the leg frame (column i = leg i).
  const Mat3& a0() const { return a0_; }
  const Mat3& c0() const { return c0_; }
  /// The prescribed workspace and its named points at these dimensions (machine-file expressions of
  /// the dimensions; at the default dimensions exactly the table's code().workspace and points).
  const WorkspaceInfo& workspace() const { return workspace_; }
  const std::vector<NamedPoint>& points() const { return points_; }
  /// Bar length L (mm) of the parallelograms.
  double bar_length() const { return L_; }

  /// Kinematics (docs/math.md#machine-model).
  Vec3 inverse_kinematics(const Vec3& p) const;             ///< throws UnreachablePose
  Vec3 forward_kinematics(const Vec3& rho) const;           ///< throws UnreachablePose
  Vec3 velocity_transmission_factors(const Vec3& p) const;  ///< singular values of dP/drho, descending
  /// w_i (columns): unit bar directions (C_i - B_i)/L at the nominal pose (p, rho finite).
  Mat3 bar_directions(const Vec3& p, const Vec3& rho) const;

  /// Linkage method (docs/math.md#linkage-method): C = -A^-1 B (3x18).
  Mat3x18 linkage_sensitivity(const Vec3& p) const;

  /// Differential vector method (docs/math.md#closed-forms) in both routes.
  DvmResult dvm(const Vec3& p) const;
  /// Generated route only: rows 0-2 J_raw, rows 3-5 J_theta_raw (6x60).
  Mat6x60 raw_jacobian(const Vec3& p) const;
  /// The same with the joint coordinates of p already known (rho = inverse_kinematics(p)).
  Mat6x60 raw_jacobian(const Vec3& p, const Vec3& rho) const;
  /// Closed-form route only (fills J, J_theta, J_pp, J_ptheta; leaves the raw ones untouched).
  void closed_form(const Vec3& p, DvmResult* out) const;
  /// The same with the joint coordinates of p already known (rho = inverse_kinematics(p)).
  void closed_form(const Vec3& p, const Vec3& rho, DvmResult* out) const;

  /// Sensitivity indices (docs/math.md#sensitivity-indices).
  Vec11 mu(const Vec3& p) const;
  Vec6 nu(const Vec3& p) const;
  Vec6 nu_small_angle(const Vec3& p) const;
  static Vec11 mu_from(const Mat3x33& J);
  static Vec6 nu_from(const Mat3x18& J_theta);
  static Vec6 nu_small_angle_from(const Mat3x18& J_theta);

  /// Exact pose error for raw errors (60, docs/math.md#raw-errors order): Newton on the generated residual.
  /// Throws SingularPose (with the condition number) or NotConverged.
  PoseError pose_error(const Vec3& p, const Vec60& errors, const NewtonOptions& options = {}) const;
  /// The same with the nominal joint coordinates already known (rho = inverse_kinematics(p)).
  PoseError pose_error(const Vec3& p, const Vec3& rho, const Vec60& errors, const NewtonOptions& options) const;

  /// The two scales of pose_error's tests at p (rho = its joints), for solvers that must decide
  /// alike: the residual tolerance actually used (never below the rounding floor 8 eps (L + |p|)),
  /// and the lever arm of the jump guard (L + max|a0| + max|c0| + max|rho| + |p|).
  double newton_tolerance(const Vec3& p, double tolerance) const;
  double newton_lever(const Vec3& p, const Vec3& rho) const;

  /// Checks that p is finite, reachable and not singular; returns rho. Used by every method.
  Vec3 checked_joints(const Vec3& p) const;

 private:
  void set_workspace(const MachineCode& code);

  const MachineCode* code_;
  std::string name_;
  std::vector<double> dims_;
  Mat3 R_[3];
  Mat3 a0_, c0_;
  WorkspaceInfo workspace_{};
  std::vector<NamedPoint> points_;
  double L_ = 0, d_ = 0;  ///< bar length and parallelogram width (every machine has them)
};

}  // namespace pkmsens
