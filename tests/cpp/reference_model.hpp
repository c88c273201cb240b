#pragma once
// The independent reference model of the Catch2 tests, written from the mathematical
// reference (docs/math.md#machine-model, #linkage-method, #exact-model) and not from the
// library: the Orthoglide's geometry, inverse kinematics, the linkage model F_i solved by a
// small Newton, and the exact perturbed model re-implemented with Eigen::AngleAxisd and solved
// by a Newton with a finite-difference Jacobian. Included by one test file (test_machine.cpp).
#include <cmath>
#include <functional>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include <pkmsens/machine.hpp>
#include <pkmsens/parameters.hpp>

namespace {

using pkmsens::Machine;
using pkmsens::Mat3;
using pkmsens::Mat3x18;
using pkmsens::Mat3x33;
using pkmsens::Mat3x60;
using pkmsens::Mat6;
using pkmsens::Mat6x60;
using pkmsens::Vec3;
using pkmsens::Vec6;
using pkmsens::Vec60;

constexpr double kLo = -73.21, kHi = 126.79;
const Vec3 kQ1(kLo, kLo, kLo);
const Vec3 kO(0, 0, 0);
const Vec3 kQ2(kHi, kHi, kHi);

// ----------------------------------------------------------------------------------------
// Machine data straight from docs/math.md#machine-model.
// ----------------------------------------------------------------------------------------
struct Geo {
  double L = 310.58, d = 80.0, r = 31.0, a = 414.79;
};

Geo geo_of(const Machine& m) { return Geo{m.dim("L"), m.dim("d"), m.dim("r"), m.dim("a")}; }

Mat3 spec_R(int i) {
  Mat3 R;
  if (i == 0) R.setIdentity();
  if (i == 1) R << 0, 0, -1, 1, 0, 0, 0, -1, 0;
  if (i == 2) R << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  return R;
}

// docs/math.md#machine-model inverse kinematics: q = R_i^T P, rho_i = a + q_x - r - sqrt(L^2 - q_y^2 - q_z^2).
Vec3 spec_ik(const Geo& g, const Vec3& p) {
  Vec3 rho;
  for (int i = 0; i < 3; ++i) {
    const Vec3 q = spec_R(i).transpose() * p;
    rho(i) = g.a + q.x() - g.r - std::sqrt(g.L * g.L - q.y() * q.y() - q.z() * q.z());
  }
  return rho;
}

// Velocity transmission factors from a central finite difference of spec_ik:
// singular values of dP/drho = (drho/dP)^-1, descending.
Vec3 fd_transmission_factors(const Geo& g, const Vec3& p) {
  Mat3 drho_dp;
  const double h = 1e-3;
  for (int c = 0; c < 3; ++c) {
    Vec3 dp = Vec3::Zero();
    dp(c) = h;
    drho_dp.col(c) = (spec_ik(g, p + dp) - spec_ik(g, p - dp)) / (2 * h);
  }
  Vec3 s = Eigen::JacobiSVD<Mat3>(drho_dp).singularValues();  // descending
  return Vec3(1 / s(2), 1 / s(1), 1 / s(0));
}

// ----------------------------------------------------------------------------------------
// docs/math.md#linkage-method linkage model, written out: q (18) = leg by leg (a, h, k, rho, L, r).
// B_i: guide coordinate -a_i + rho_i, h_i and k_i on the two other base axes in increasing
// order (leg 1: y, z; leg 2: x, z; leg 3: x, y); C_i = p - r_i e_(guide i).
// ----------------------------------------------------------------------------------------
using Vec18 = Eigen::Matrix<double, 18, 1>;

void hk_axes(int i, int* h, int* k) {
  static const int H[3] = {1, 0, 0}, K[3] = {2, 2, 1};
  *h = H[i];
  *k = K[i];
}

Vec18 nominal_q(const Geo& g, const Vec3& rho) {
  Vec18 q;
  for (int i = 0; i < 3; ++i) q.segment<6>(6 * i) << g.a, 0, 0, rho(i), g.L, g.r;
  return q;
}

Vec3 linkage_F(const Vec3& p, const Vec18& q, Mat3* dF_dp) {
  Vec3 F;
  for (int i = 0; i < 3; ++i) {
    const double a = q(6 * i), h = q(6 * i + 1), k = q(6 * i + 2), rho = q(6 * i + 3), L = q(6 * i + 4),
                 r = q(6 * i + 5);
    int ha, ka;
    hk_axes(i, &ha, &ka);
    Vec3 B;
    B(i) = -a + rho;
    B(ha) = h;
    B(ka) = k;
    Vec3 C = p;
    C(i) -= r;
    F(i) = (C - B).squaredNorm() - L * L;
    if (dF_dp) dF_dp->row(i) = 2 * (C - B).transpose();
  }
  return F;
}

// Solve F(p; q) = 0 for p by Newton from p0.
Vec3 linkage_solve(const Vec3& p0, const Vec18& q) {
  Vec3 p = p0;
  for (int it = 0; it < 50; ++it) {
    Mat3 A;
    const Vec3 F = linkage_F(p, q, &A);
    const Vec3 step = A.fullPivLu().solve(-F);
    p += step;
    if (step.norm() < 1e-14 * (1 + p.norm())) break;
  }
  return p;
}

Mat3x18 fd_linkage(const Geo& g, const Vec3& p) {
  const Vec18 q0 = nominal_q(g, spec_ik(g, p));
  Mat3x18 C;
  const double h = 1e-4;
  for (int k = 0; k < 18; ++k) {
    Vec18 qp = q0, qm = q0;
    qp(k) += h;
    qm(k) -= h;
    C.col(k) = (linkage_solve(p, qp) - linkage_solve(p, qm)) / (2 * h);
  }
  return C;
}

// ----------------------------------------------------------------------------------------
// docs/math.md#exact-model exact perturbed model, written out with the docs/math.md#raw-errors table order.
// ----------------------------------------------------------------------------------------
namespace rawi {
constexpr int da = 0, drho = 3, dthA = 4, db = 7, dthB = 8, dL1 = 11, dL2 = 12, dc = 13, dthC = 14, dC = 17;
}

Mat3 rot_exp(const Vec3& v) {
  const double t = v.norm();
  if (t == 0) return Mat3::Identity();
  return Eigen::AngleAxisd(t, v / t).toRotationMatrix();
}

// Six bar residuals g_ij = |C_ij - B_ij| - (L + dL_ij) for platform position P and
// rotation vector theta (Rp = exp(theta)).
Vec6 exact_residual(const Geo& g, const Vec3& rho, const Vec60& e, const Vec3& P, const Vec3& theta) {
  const Vec3 e1(1, 0, 0), e2(0, 0, 1), a0(-g.a, 0, 0), c0(-g.r, 0, 0);
  const Mat3 Rp = rot_exp(theta);
  Vec6 res;
  for (int i = 0; i < 3; ++i) {
    const Mat3 R = spec_R(i);
    const auto ei = e.segment<20>(20 * i);
    const Mat3 Ra = R * rot_exp(ei.segment<3>(rawi::dthA));
    const Vec3 A = R * (a0 + ei.segment<3>(rawi::da));
    const Vec3 B = A + Ra * ((rho(i) + ei(rawi::drho)) * e1);
    const Vec3 C = P + Rp * R * (c0 + ei.segment<3>(rawi::dC));
    for (int j = 0; j < 2; ++j) {
      const double xi = j == 0 ? 1.0 : -1.0;
      const Vec3 Bj = B + Ra * (xi * (g.d + ei(rawi::db)) / 2 * (rot_exp(ei.segment<3>(rawi::dthB)) * e2));
      const Vec3 Cj = C + Rp * R * (xi * (g.d + ei(rawi::dc)) / 2 * (rot_exp(ei.segment<3>(rawi::dthC)) * e2));
      res(2 * i + j) = (Cj - Bj).norm() - (g.L + ei(j == 0 ? rawi::dL1 : rawi::dL2));
    }
  }
  return res;
}

struct ExactPose {
  Vec3 dp, theta;
  bool ok;
};

// Newton with a central finite-difference Jacobian on (P, theta), from the nominal pose.
ExactPose exact_pose_error(const Geo& g, const Vec3& p, const Vec60& e) {
  const Vec3 rho = spec_ik(g, p);
  Vec6 x = Vec6::Zero();
  x.head<3>() = p;
  auto G = [&](const Vec6& y) { return exact_residual(g, rho, e, y.head<3>(), y.tail<3>()); };
  for (int it = 0; it < 60; ++it) {
    const Vec6 r = G(x);
    if (r.cwiseAbs().maxCoeff() < 1e-13) return {x.head<3>() - p, x.tail<3>(), true};
    Mat6 Jx;
    for (int c = 0; c < 6; ++c) {
      Vec6 xp = x, xm = x;
      const double h = c < 3 ? 1e-6 : 1e-8;
      xp(c) += h;
      xm(c) -= h;
      Jx.col(c) = (G(xp) - G(xm)) / (2 * h);
    }
    x -= Jx.fullPivLu().solve(r);
  }
  const Vec6 r = G(x);
  return {x.head<3>() - p, x.tail<3>(), r.cwiseAbs().maxCoeff() < 1e-11};
}

}  // namespace
