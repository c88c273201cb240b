// The exact model on SIMD lanes (internal; see pkmsens/detail/exact_lanes.hpp): a lane type for
// the generated residual<Scalar> and Newton on W samples at once. Included by each dispatch
// target's translation unit after kernels.hpp (and after its target pragma).
//
// Each lane runs the same IEEE operations as the scalar code would on its sample (no FMA
// contraction, correctly rounded sqrt and division), so the residual of a lane equals the
// scalar residual bit for bit; Newton itself differs from the scalar chord method (a full
// Newton step every iteration, an elimination of its own), so the converged poses agree to the
// Newton tolerance, not bit for bit (tests/cpp/test_exact_lanes.cpp).
#pragma once

namespace pkmsens {
namespace detail {
namespace PKMSENS_SIMD_NS {

#define PKMSENS_AI __attribute__((always_inline)) inline

// W doubles, one per sample, with the arithmetic of a scalar.
template <int W>
struct Lane {
  typedef typename Vec<W>::d vd;
  vd v;
  Lane() = default;
  PKMSENS_AI Lane(double x) : v(x - vd{}) {}  // NOLINT: implicit, like a double
  PKMSENS_AI explicit Lane(vd x) : v(x) {}
  friend PKMSENS_AI Lane operator+(Lane a, Lane b) { return Lane(a.v + b.v); }
  friend PKMSENS_AI Lane operator-(Lane a, Lane b) { return Lane(a.v - b.v); }
  friend PKMSENS_AI Lane operator*(Lane a, Lane b) { return Lane(a.v * b.v); }
  friend PKMSENS_AI Lane operator/(Lane a, Lane b) { return Lane(a.v / b.v); }
  friend PKMSENS_AI Lane operator-(Lane a) { return Lane(-a.v); }
  PKMSENS_AI Lane& operator+=(Lane b) {
    v += b.v;
    return *this;
  }
  PKMSENS_AI Lane& operator-=(Lane b) {
    v -= b.v;
    return *this;
  }
  PKMSENS_AI Lane& operator*=(Lane b) {
    v *= b.v;
    return *this;
  }
  friend PKMSENS_AI Lane sqrt(Lane a) { return Lane(Kern<W>::vsqrt(a.v)); }
};

}  // namespace PKMSENS_SIMD_NS
}  // namespace detail
}  // namespace pkmsens

namespace Eigen {
// The lane type as an Eigen scalar (only storage and element access are used).
template <int W>
struct NumTraits<pkmsens::detail::PKMSENS_SIMD_NS::Lane<W>> : GenericNumTraits<double> {
  typedef pkmsens::detail::PKMSENS_SIMD_NS::Lane<W> Real;
  typedef pkmsens::detail::PKMSENS_SIMD_NS::Lane<W> NonInteger;
  typedef pkmsens::detail::PKMSENS_SIMD_NS::Lane<W> Literal;
  typedef pkmsens::detail::PKMSENS_SIMD_NS::Lane<W> Nested;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 0,
    ReadCost = 1,
    AddCost = 1,
    MulCost = 1
  };
};
}  // namespace Eigen

namespace pkmsens {
namespace detail {
namespace PKMSENS_SIMD_NS {

template <int W>
struct ExactLanes {
  typedef Lane<W> L;
  typedef typename Vec<W>::d vd;
  typedef typename Vec<W>::i vi;
  typedef Eigen::Matrix<L, 3, 1> V3;
  typedef Eigen::Matrix<L, 3, 3> M3;
  typedef Eigen::Matrix<L, 6, 1> V6;
  typedef Eigen::Matrix<L, 6, 6> M6;
  typedef Eigen::Matrix<L, 60, 1> V60;
  typedef void (*Residual)(const V3&, const M3&, const V3&, const V60&, const M3*, const L*, V6*, M6*);

  static PKMSENS_AI vd D(double x) { return x - vd{}; }
  static PKMSENS_AI vd sel(vi m, vd a, vd b) { return (vd)(((vi)a & m) | ((vi)b & ~m)); }  // m ? a : b
  static PKMSENS_AI vd vabs(vd x) { return (vd)((vi)x & ~(vi)D(-0.0)); }
  static PKMSENS_AI bool any(vi m) {
    for (int k = 0; k < W; ++k)
      if (m[k]) return true;
    return false;
  }

  // Rotation vector of the rotations R (lanes): angle / sin(angle) by its series in s = sin(angle)
  // (|s| < 1e-2, cos > 0: terms to s^8, the first omitted one < 1e-21); the other lanes get the
  // scalar rotation_to_vector. theta[i] = 0.5 (angle / s) (R - R^T)^vee.
  static void rotation_vector(const M3& R, vd* theta) {
    const vd x = R(2, 1).v - R(1, 2).v, y = R(0, 2).v - R(2, 0).v, z = R(1, 0).v - R(0, 1).v;
    const vd s2 = D(0.25) * (x * x + y * y + z * z);
    const vd c = D(0.5) * (R(0, 0).v + R(1, 1).v + R(2, 2).v - D(1.0));
    const vd f = D(1.0) + s2 * (D(1.0 / 6.0) +
                                s2 * (D(3.0 / 40.0) + s2 * (D(5.0 / 112.0) + s2 * D(35.0 / 1152.0))));  // asin(s)/s
    theta[0] = D(0.5) * f * x;
    theta[1] = D(0.5) * f * y;
    theta[2] = D(0.5) * f * z;
    const vi series = (s2 < D(1e-4)) & (c > D(0.0));
    if (!any(~series)) return;
    for (int k = 0; k < W; ++k) {
      if (series[k]) continue;
      Mat3 r;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r(i, j) = R(i, j).v[k];
      const Vec3 t = rotation_to_vector(r);
      for (int i = 0; i < 3; ++i) theta[i][k] = t[i];
    }
  }

  // Rotation of the rotation vector v (lanes), by the series of rotation_from_vector (src/rotation.cpp);
  // lanes with |v|^2 >= 1e-3 get the scalar function.
  static void rotation(const L* v, M3& R) {
    const vd t2 = v[0].v * v[0].v + v[1].v * v[1].v + v[2].v * v[2].v;
    // Products with the reciprocals instead of the scalar code's divisions (a vector division
    // costs ten multiplications): the terms differ by an ulp of t2 / 6 <= 2e-4, far below 1e-12.
    const vd a = D(1.0) - t2 * D(1.0 / 6.0) * (D(1.0) - t2 * D(1.0 / 20.0) * (D(1.0) - t2 * D(1.0 / 42.0)));
    const vd b = D(0.5) - t2 * D(1.0 / 24.0) * (D(1.0) - t2 * D(1.0 / 30.0) * (D(1.0) - t2 * D(1.0 / 56.0)));
    // R = I + a K + b K^2 with K = [v]x and K^2 = v v^T - t2 I.
    const vd d = D(1.0) - b * t2;
    const vd bx = b * v[0].v, by = b * v[1].v, bz = b * v[2].v;
    const vd ax = a * v[0].v, ay = a * v[1].v, az = a * v[2].v;
    const vd bxy = bx * v[1].v, bxz = bx * v[2].v, byz = by * v[2].v;
    R(0, 0) = L(d + bx * v[0].v);
    R(1, 1) = L(d + by * v[1].v);
    R(2, 2) = L(d + bz * v[2].v);
    R(0, 1) = L(bxy - az);
    R(1, 0) = L(bxy + az);
    R(0, 2) = L(bxz + ay);
    R(2, 0) = L(bxz - ay);
    R(1, 2) = L(byz - ax);
    R(2, 1) = L(byz + ax);
    const vi big = t2 >= D(1e-3);
    if (!any(big)) return;
    for (int k = 0; k < W; ++k) {
      if (!big[k]) continue;
      const Mat3 r = rotation_from_vector(Vec3(v[0].v[k], v[1].v[k], v[2].v[k]));
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j).v[k] = r(i, j);
    }
  }

  // x = A^-1 g by elimination with partial pivoting, lane by lane (rows swapped with selects);
  // piv_ok: the pivots pass the screen of the scalar path (min > 1e-6 max).
  static void solve(const M6& A, const V6& g, vd* x, vi& piv_ok) {
    vd a[6][6], b[6], inv[6];
    for (int r = 0; r < 6; ++r) {
      b[r] = g(r).v;
      for (int c = 0; c < 6; ++c) a[r][c] = A(r, c).v;
    }
    vd pmin = D(0.0), pmax = D(0.0);
    for (int k = 0; k < 6; ++k) {
      vd best = vabs(a[k][k]), row = D(k);
      for (int r = k + 1; r < 6; ++r) {
        const vd m = vabs(a[r][k]);
        const vi larger = m > best;
        best = sel(larger, m, best);
        row = sel(larger, D(r), row);
      }
      for (int r = k + 1; r < 6; ++r) {
        const vi swap = row == D(r);
        if (!any(swap)) continue;
        for (int c = k; c < 6; ++c) {
          const vd t = a[k][c];
          a[k][c] = sel(swap, a[r][c], t);
          a[r][c] = sel(swap, t, a[r][c]);
        }
        const vd t = b[k];
        b[k] = sel(swap, b[r], t);
        b[r] = sel(swap, t, b[r]);
      }
      pmin = k == 0 ? best : sel(best < pmin, best, pmin);
      pmax = k == 0 ? best : sel(best > pmax, best, pmax);
      inv[k] = D(1.0) / a[k][k];
      for (int r = k + 1; r < 6; ++r) {
        const vd f = a[r][k] * inv[k];
        for (int c = k + 1; c < 6; ++c) a[r][c] = a[r][c] - f * a[k][c];
        b[r] = b[r] - f * b[k];
      }
    }
    piv_ok = pmin > D(1e-6) * pmax;
    for (int k = 5; k >= 0; --k) {
      vd s = b[k];
      for (int c = k + 1; c < 6; ++c) s = s - a[k][c] * x[c];
      x[k] = s * inv[k];
    }
  }

  static void run(const ExactLaneProblem& pr, Residual residual) {
    constexpr int kLaneIterations = 8;  // then the sample goes to the scalar path
    const int max_it = pr.max_iterations < kLaneIterations ? pr.max_iterations : kLaneIterations;
    V3 p, rho;
    for (int i = 0; i < 3; ++i) {
      p(i) = L(pr.p[i]);
      rho(i) = L(pr.rho[i]);
    }
    L dims[kMaxLaneDims];  // on the stack: aligned for the vector type
    for (int i = 0; i < pr.num_dims && i < kMaxLaneDims; ++i) dims[i] = L(pr.dims[i]);
    static constexpr int kAngle[9] = {4, 8, 14, 24, 28, 34, 44, 48, 54};  // dthA, dthB, dthC of each leg
    for (std::size_t j0 = 0; j0 < pr.count; j0 += W) {
      const int nl = pr.count - j0 < static_cast<std::size_t>(W) ? static_cast<int>(pr.count - j0) : W;
      V60 e;
      vd lengths = D(0.0), angles = D(0.0);
      for (int k = 0; k < 60; ++k) {
        vd x = D(0.0);
        if (nl == W) {
          std::memcpy(&x, pr.E + static_cast<std::size_t>(k) * pr.ldE + j0, sizeof x);
        } else {
          for (int l = 0; l < nl; ++l) x[l] = pr.E[static_cast<std::size_t>(k) * pr.ldE + j0 + l];
        }
        e(k) = L(x);
        const int q = k % 20;
        const bool angle = (q >= 4 && q < 7) || (q >= 8 && q < 11) || (q >= 14 && q < 17);
        if (angle) {
          angles = angles + vabs(x);
        } else {
          lengths = lengths + vabs(x);
        }
      }
      const vd jump_limit = D(1e3) * (lengths + D(pr.lever) * angles) + D(1e-9 * pr.bar_length);
      M3 rot[9];
      for (int r = 0; r < 9; ++r) rotation(&e(kAngle[r]), rot[r]);
      L s[6];
      for (int r = 0; r < 6; ++r) {
        vd x = D(0.0);
        for (int l = 0; l < nl; ++l) x[l] = pr.start[6 * (j0 + l) + r];
        s[r] = L(x);
      }
      V3 P;
      for (int i = 0; i < 3; ++i) P(i) = p(i) + s[i];
      M3 Rp;
      rotation(s + 3, Rp);
      vi done = D(0.0) != D(0.0), fail = done;  // all false
      vi live = done;
      for (int l = 0; l < nl; ++l) live[l] = -1;
      V6 g;
      M6 J;
      for (int it = 0; it <= max_it; ++it) {
        residual(P, Rp, rho, e, rot, dims, &g, &J);
        vd res = vabs(g(0).v), jsum = D(0.0);
        for (int r = 1; r < 6; ++r) res = sel(vabs(g(r).v) > res, vabs(g(r).v), res);
        for (int r = 0; r < 6; ++r)
          for (int c = 0; c < 6; ++c) jsum = jsum + J(r, c).v;
        const vd gsum = g(0).v + g(1).v + g(2).v + g(3).v + g(4).v + g(5).v;
        const vi finite = ((gsum - gsum) == D(0.0)) & ((jsum - jsum) == D(0.0));
        const vi open = live & ~done & ~fail;
        fail |= open & ~finite;
        vd x[6];
        vi piv_ok;
        solve(J, g, x, piv_ok);
        // Converged: after the first step, or at the start once the pivots pass the screen.
        const vi conv = open & finite & (res <= D(pr.tolerance)) & (it > 0 ? ~vi{} : piv_ok);
        if (any(conv)) {
          vd theta[3];
          rotation_vector(Rp, theta);
          for (int l = 0; l < W; ++l) {
            if (!conv[l]) continue;
            double* o = pr.out + 6 * (j0 + l);
            for (int i = 0; i < 3; ++i) o[i] = P(i).v[l] - pr.p[i];
            for (int i = 0; i < 3; ++i) o[3 + i] = theta[i][l];
          }
        }
        done |= conv;
        // Pivots below the screen: the scalar path estimates the condition number; so does
        // the fallback.
        vi go = live & ~done & ~fail;
        fail |= go & ~piv_ok;
        go = live & ~done & ~fail;
        if (!any(go) || it == max_it) break;
        vd step[6];
        for (int r = 0; r < 6; ++r) step[r] = -x[r];
        vd ssum = step[0] + step[1] + step[2] + step[3] + step[4] + step[5];
        const vi step_ok = (ssum - ssum) == D(0.0);
        fail |= go & ~step_ok;
        go = go & step_ok;
        for (int r = 0; r < 6; ++r) step[r] = sel(go, step[r], D(0.0));
        for (int i = 0; i < 3; ++i) P(i) = L(P(i).v + step[i]);
        M3 dR;
        const L dv[3] = {L(step[3]), L(step[4]), L(step[5])};
        rotation(dv, dR);
        M3 Rn;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            Rn(i, j) = L(dR(i, 0).v * Rp(0, j).v + dR(i, 1).v * Rp(1, j).v + dR(i, 2).v * Rp(2, j).v);
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) Rp(i, j) = L(sel(go, Rn(i, j).v, Rp(i, j).v));
        const vd d0 = P(0).v - p(0).v, d1 = P(1).v - p(1).v, d2 = P(2).v - p(2).v;
        const vd jump = Kern<W>::vsqrt(d0 * d0 + d1 * d1 + d2 * d2);
        fail |= go & ~(jump <= jump_limit);
      }
      for (int l = 0; l < nl; ++l) pr.status[j0 + l] = done[l] ? 1 : 0;
    }
  }
};

#undef PKMSENS_AI

}  // namespace PKMSENS_SIMD_NS
}  // namespace detail
}  // namespace pkmsens
