#pragma once
/// \file
/// Calibration analyses on the identification Jacobian (docs/math.md#identifiability,
/// docs/math.md#observability): what a set of measurements can tell apart (rank, base parameters,
/// the null space in sparse form and the combinations the measurements see), the observability
/// indices, and the covariance of the base parameters. Python: pkmsens.Machine.identifiability.
///
/// Parameters are the 69 columns of the identification Jacobian (identification.hpp): the 60 raw
/// errors, then the 9 nuisance parameters. Every rank decision is made on the scaled Jacobian:
/// lengths in mm, angles in units of 1/L rad (L the machine's bar length), so that length and
/// angle columns are comparable.
#include <string>
#include <utility>
#include <vector>

#include <pkmsens/identification.hpp>

namespace pkmsens {

/// Number of calibration parameters: 60 raw errors then 9 nuisance parameters.
inline constexpr int kNumCalibration = kNumRaw + kNumNuisance;

/// The labels of the 69 calibration parameters: raw_parameters(), then frame_tx, frame_ty,
/// frame_tz, frame_rx, frame_ry, frame_rz, bed_z0, bed_tilt_x, bed_tilt_y.
const std::vector<std::string>& calibration_parameters();
/// Whether calibration parameter k (0..68) is an angle (rad).
bool calibration_parameter_is_angle(int k);
/// The scale of each calibration parameter: 1 for a length, 1 / L for an angle (L the bar length).
VecX calibration_scale(const Machine& machine);

/// The observability indices O1-O5 of a Jacobian (docs/math.md#observability).
struct Observability {
  double O1 = 0, O2 = 0, O3 = 0, O4 = 0, O5 = 0;
};
/// O1-O5 of the nonzero singular values s (descending) of a Jacobian with `rows` rows:
/// O1 = (prod s)^(1/r) / sqrt(rows), O2 = s_r / s_1, O3 = s_r, O4 = s_r^2 / s_1,
/// O5 = 1 / sqrt(sum 1 / s^2); all 0 when s is empty or s_r <= 0.
Observability observability(const Eigen::Ref<const VecX>& singular_values, int rows);

/// What a set of measurements can tell apart.
struct Identifiability {
  int rank = 0;
  VecX singular_values;     ///< of the scaled Jacobian, descending (one per parameter considered)
  double condition_number;  ///< s_1 / s_rank (inf at rank 0)
  Observability observability;
  std::vector<int> parameters;       ///< the columns considered (calibration parameter indices)
  std::vector<int> base_parameters;  ///< an identifiable subset of rank columns, ascending
  /// The null space in sparse form (reduced row echelon rows): per row, (parameter, coefficient)
  /// in mm and rad, the first coefficient 1.
  std::vector<std::vector<std::pair<int, double>>> unidentifiable;
  /// Plain-words sentences: which parameters the measurements cannot separate, and what they see.
  std::vector<std::string> combinations;
  MatX covariance;  ///< of the base parameters (mm and rad squared; the rows weighted by 1 / sigma)
  int rows = 0;     ///< rows of the Jacobian
  MatX null_space;  ///< (parameters, n - rank), mm and rad
};

/// From the identification Jacobian K (weighted rows x 69; calibration_residuals), the columns
/// considered (distinct, in 0..68) and the scale of every calibration parameter: the rank counts
/// the singular values above rtol times the largest; the base parameters come from a QR with
/// column pivoting (near ties, within 1e-6, go to the parameters a firmware has: endstops, arm
/// lengths, tower positions; nuisance parameters first). Throws InvalidArgument on bad input.
Identifiability identifiability(const Eigen::Ref<const RowMatrix>& K, const std::vector<int>& columns,
                                const Eigen::Ref<const VecX>& scale, double rtol = 1e-8);

}  // namespace pkmsens
