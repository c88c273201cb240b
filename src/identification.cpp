#include <pkmsens/identification.hpp>

#include <cmath>
#include <string>

#include <Eigen/Dense>

#include <pkmsens/errors.hpp>
#include <pkmsens/rotation.hpp>

namespace pkmsens {

int measurement_rows(MeasurementKind kind) {
  switch (kind) {
    case MeasurementKind::position:
      return 3;
    case MeasurementKind::pose:
      return 6;
    case MeasurementKind::height:
      return 1;
    case MeasurementKind::distance:
      return 1;
  }
  return 0;
}

int MeasurementSet::rows() const {
  int n = 0;
  for (int k : kind) n += measurement_rows(static_cast<MeasurementKind>(k));
  return n;
}

void MeasurementSet::validate() const {
  const Eigen::Index n = static_cast<Eigen::Index>(kind.size());
  if (rho.rows() != n || rho_b.rows() != n || value.rows() != n || sigma.size() != n || sigma_angle.size() != n)
    throw InvalidArgument("measurements: rho, rho_b, value, sigma and sigma_angle must have one row per measurement");
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::string at = "measurement " + std::to_string(i) + ": ";
    if (kind[i] < 0 || kind[i] > 3) throw InvalidArgument(at + "kind must be position, pose, height or distance");
    const auto k = static_cast<MeasurementKind>(kind[i]);
    if (!rho.row(i).allFinite()) throw InvalidArgument(at + "rho must be finite");
    if (k == MeasurementKind::distance && !rho_b.row(i).allFinite()) throw InvalidArgument(at + "rho_b must be finite");
    const int used = k == MeasurementKind::position ? 3 : k == MeasurementKind::pose ? 6 : 1;
    if (!value.row(i).head(used).allFinite()) throw InvalidArgument(at + "measured values must be finite");
    if (!(sigma(i) > 0) || !std::isfinite(sigma(i)))
      throw InvalidArgument(at + "sigma must be a finite number > 0 (mm)");
    if (k == MeasurementKind::pose && (!(sigma_angle(i) > 0) || !std::isfinite(sigma_angle(i))))
      throw InvalidArgument(at + "sigma_angle must be a finite number > 0 (rad)");
    if (k == MeasurementKind::distance && !(value(i, 0) >= 0))
      throw InvalidArgument(at + "a distance must be >= 0 (mm)");
  }
}

void calibration_residuals(const RealMachine& machine, const MeasurementSet& data, const Vec9& nuisance,
                           Eigen::VectorXd* r, RowMatrix* K) {
  data.validate();
  if (!nuisance.allFinite()) throw InvalidArgument("nuisance must be 9 finite numbers");
  const int m = data.rows();
  if (r != nullptr) r->resize(m);
  if (K != nullptr) K->setZero(m, kNumRaw + kNumNuisance);
  const Vec3 t = nuisance.head<3>();
  const Vec3 phi = nuisance.segment<3>(3);
  const Mat3 Rf = rotation_from_vector(phi);
  const Mat3 Jl_phi = so3_left_jacobian(phi);
  const double z0 = nuisance(6), tx = nuisance(7), ty = nuisance(8);
  constexpr int kN = kNumRaw;  // first nuisance column
  Mat6x60 dx, dxb;
  int row = 0;
  for (int i = 0; i < data.size(); ++i) {
    const auto kind = static_cast<MeasurementKind>(data.kind[i]);
    const Vec3 rho = data.rho.row(i).transpose();
    const double w = 1.0 / data.sigma(i);
    try {
      const RealPose x = K != nullptr ? machine.jacobian_delta(rho, &dx) : machine.pose(rho);
      switch (kind) {
        case MeasurementKind::position:
        case MeasurementKind::pose: {
          const Vec3 pf = Rf * x.position + t;
          if (r != nullptr) r->segment<3>(row) = w * (pf - data.value.row(i).head<3>().transpose());
          if (K != nullptr) {
            K->block<3, 60>(row, 0) = w * Rf * dx.topRows<3>();
            K->block<3, 3>(row, kN) = w * Mat3::Identity();
            K->block<3, 3>(row, kN + 3) = -w * skew(Rf * x.position) * Jl_phi;
          }
          if (kind == MeasurementKind::pose) {
            const double wa = 1.0 / data.sigma_angle(i);
            const Vec3 th = rotation_to_vector(Rf * x.rotation);
            if (r != nullptr) r->segment<3>(row + 3) = wa * (th - data.value.row(i).segment<3>(3).transpose());
            if (K != nullptr) {
              const Mat3 Jinv = so3_left_jacobian_inverse(th);
              K->block<3, 60>(row + 3, 0) = wa * Jinv * Rf * dx.bottomRows<3>();
              K->block<3, 3>(row + 3, kN + 3) = wa * Jinv * Jl_phi;
            }
          }
          break;
        }
        case MeasurementKind::height: {
          const Vec3& P = x.position;
          const double bed = z0 + std::tan(tx) * P.y() - std::tan(ty) * P.x();
          if (r != nullptr) (*r)(row) = w * (P.z() - bed - data.value(i, 0));
          if (K != nullptr) {
            const Eigen::RowVector3d dr_dP(std::tan(ty), -std::tan(tx), 1.0);
            K->block<1, 60>(row, 0) = w * dr_dP * dx.topRows<3>();
            (*K)(row, kN + 6) = -w;
            (*K)(row, kN + 7) = -w * P.y() / (std::cos(tx) * std::cos(tx));
            (*K)(row, kN + 8) = w * P.x() / (std::cos(ty) * std::cos(ty));
          }
          break;
        }
        case MeasurementKind::distance: {
          const Vec3 rho_b = data.rho_b.row(i).transpose();
          const RealPose xb = K != nullptr ? machine.jacobian_delta(rho_b, &dxb) : machine.pose(rho_b);
          const Vec3 diff = x.position - xb.position;
          const double dist = diff.norm();
          if (r != nullptr) (*r)(row) = w * (dist - data.value(i, 0));
          if (K != nullptr) {
            if (!(dist > 0))
              throw InvalidArgument(
                  "the two commanded points of a distance coincide (the distance is not differentiable)");
            K->block<1, 60>(row, 0) = w * (diff / dist).transpose() * (dx.topRows<3>() - dxb.topRows<3>());
          }
          break;
        }
      }
    } catch (const std::exception& ex) {
      throw InvalidArgument("measurement " + std::to_string(i) + " (commanded rho = (" + std::to_string(rho(0)) + ", " +
                            std::to_string(rho(1)) + ", " + std::to_string(rho(2)) + ")): " + ex.what());
    }
    row += measurement_rows(kind);
  }
}

}  // namespace pkmsens
