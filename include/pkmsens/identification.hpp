#pragma once
/// \file
/// Calibration measurements and their residuals: r_k(e, nuisance) = (model - measured) / sigma for
/// the four measurement kinds, and the exact identification Jacobian K = dr/d(e, nuisance).
/// See docs/math.md#measurements and docs/math.md#identification.
#include <vector>

#include <Eigen/Core>

#include <pkmsens/real_machine.hpp>

namespace pkmsens {

enum class MeasurementKind : int { position = 0, pose = 1, height = 2, distance = 3 };

/// Nuisance parameters, always 9 in this order: instrument frame (translation tx ty tz in mm,
/// rotation vector rx ry rz in rad; used by position and pose measurements) and bed plane (height
/// z0 in mm and tilts about x and y in rad; used by height measurements: the bed is the plane
/// z = z0 + tan(tilt_x) y - tan(tilt_y) x).
inline constexpr int kNumNuisance = 9;
using Vec9 = Eigen::Matrix<double, kNumNuisance, 1>;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX6 = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;

/// Measurements, one entry per measurement (flat arrays; the Python class pkmsens.Measurements).
struct MeasurementSet {
  std::vector<int> kind;        ///< MeasurementKind
  RowMatrixX3 rho;              ///< commanded joint coordinates (mm)
  RowMatrixX3 rho_b;            ///< second commanded point of a distance (unused otherwise)
  RowMatrixX6 value;            ///< position: p (3); pose: p (3), theta (3); height: z; distance: d
  Eigen::VectorXd sigma;        ///< standard deviation of the lengths (mm)
  Eigen::VectorXd sigma_angle;  ///< standard deviation of the angles of a pose (rad)

  int size() const { return static_cast<int>(kind.size()); }
  /// Number of residual rows (3, 6, 1, 1 per kind).
  int rows() const;
  /// Throws InvalidArgument naming the bad entry.
  void validate() const;
};

/// The number of residual rows a measurement of this kind contributes (3 for a position, 6 for a pose, 1 for a
/// height or a distance).
int measurement_rows(MeasurementKind kind);

/// Weighted residuals r (rows()) and the exact Jacobian K (rows() x (60 + 9)) of the real machine
/// `machine` (its errors are the current estimate) for the nuisance values `nuisance`. Either
/// output may be null. Throws InvalidArgument (naming the measurement) when a commanded point is
/// out of reach.
void calibration_residuals(const RealMachine& machine, const MeasurementSet& data, const Vec9& nuisance,
                           Eigen::VectorXd* r, RowMatrix* K);

}  // namespace pkmsens
