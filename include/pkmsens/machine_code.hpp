#pragma once
// The interface between the generated code of one machine (generated/pkmsens/gen/<name>.hpp,
// written by `python -m derive`) and the machine-independent core. A generated header defines
// templated functions and one MachineCode table that points at their double instantiations.
#include <pkmsens/types.hpp>

namespace pkmsens {

// Number of raw error parameters per leg and in all (SPEC 3.1).
inline constexpr int kRawPerLeg = 20;
inline constexpr int kNumRaw = 60;

// Positions of the raw parameters inside one leg's block of 20 (SPEC 3.1 order).
namespace raw {
inline constexpr int da = 0, drho = 3, dthA = 4, db = 7, dthB = 8, dL1 = 11, dL2 = 12, dc = 13,
                     dthC = 14, dC = 17;
}

struct DimensionInfo {
  const char* name;
  double default_value;
  const char* doc;
  bool has_derived_default;  // a default computed from the other dimensions
};

struct NamedPoint {
  const char* name;
  double xyz[3];
};

enum class WorkspaceType { box, cylinder };

struct WorkspaceInfo {
  WorkspaceType type;
  double lo[3];     // bounding box
  double hi[3];
  double radius;    // cylinder about the z axis (0 for a box); its z range is [lo[2], hi[2]]
};

struct MachineCode {
  const char* name;         // e.g. "orthoglide"
  const char* class_name;   // e.g. "Orthoglide"
  const char* description;
  const char* source;       // the machine file it was generated from
  int num_dims;
  const DimensionInfo* dims;
  int linkage_a;            // index of the dimension that is the linkage parameter a_i
  int linkage_r;            // index of the dimension that is the linkage parameter r_i
  WorkspaceInfo workspace;
  int num_points;
  const NamedPoint* points;
  double leg_frames[3][3][3];  // R_i(row, col): leg frame -> base frame
  int branch[3];               // -1: slider behind the platform joint (w.u > 0), +1: ahead

  // Default of dimension `index` from the others (only when has_derived_default).
  double (*derived_default)(int index, const double* dims);
  // Columns: a0_i and c0_i of leg i, in the leg frame.
  void (*leg_vectors)(const double* dims, Mat3* a0, Mat3* c0);
  // rho_i and the discriminant L^2 - |perpendicular part|^2 (reachable iff > 0).
  void (*inverse_kinematics)(const Vec3& p, const double* dims, Vec3* rho, Vec3* discriminant);
  // Linkage model (SPEC 2) at zero offsets: F_i, A = dF/dP, B = dF/dq.
  void (*linkage)(const Vec3& p, const Vec3& rho, const double* dims, Vec3* F, Mat3* A, Mat3x18* B);
  // Exact perturbed closure (SPEC 3.2): six bar residuals and their derivative with respect to
  // (P, delta), Rp <- Rot(delta) Rp. rot: 9 matrices, leg by leg Rot(dthA), Rot(dthB), Rot(dthC).
  void (*residual)(const Vec3& p, const Mat3& Rp, const Vec3& rho, const Vec60& e, const Mat3* rot,
                   const double* dims, Vec6* g, Mat6* dg_dx);
  // Linearisation of the closure at zero error: dg/d(P, theta) and dg/d(errors).
  void (*linearization)(const Vec3& p, const Vec3& rho, const double* dims, Mat6* dg_dx,
                        Mat6x60* dg_de);
};

}  // namespace pkmsens
