// The exact model on SIMD lanes (internal; see src/detail/exact_lanes.hpp): a lane type for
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
  // Plain doubles, not the vector type: Eigen aligns its fixed-size storage to 16 bytes at most,
  // and a 32- or 64-byte aligned element type inside it is an error for Clang. Every operation
  // is inlined, so the values stay in vector registers all the same.
  double a[W];
  Lane() = default;
  PKMSENS_AI Lane(double x) {  // NOLINT: implicit, like a double
    const vd t = x - vd{};
    std::memcpy(a, &t, sizeof a);
  }
  PKMSENS_AI explicit Lane(vd x) { std::memcpy(a, &x, sizeof a); }
  PKMSENS_AI vd v() const {
    vd t;
    std::memcpy(&t, a, sizeof t);
    return t;
  }
  friend PKMSENS_AI Lane operator+(Lane x, Lane y) { return Lane(x.v() + y.v()); }
  friend PKMSENS_AI Lane operator-(Lane x, Lane y) { return Lane(x.v() - y.v()); }
  friend PKMSENS_AI Lane operator*(Lane x, Lane y) { return Lane(x.v() * y.v()); }
  friend PKMSENS_AI Lane operator/(Lane x, Lane y) { return Lane(x.v() / y.v()); }
  friend PKMSENS_AI Lane operator-(Lane x) { return Lane(-x.v()); }
  PKMSENS_AI Lane& operator+=(Lane y) { return *this = *this + y; }
  PKMSENS_AI Lane& operator-=(Lane y) { return *this = *this - y; }
  PKMSENS_AI Lane& operator*=(Lane y) { return *this = *this * y; }
  friend PKMSENS_AI Lane sqrt(Lane x) { return Lane(Kern<W>::vsqrt(x.v())); }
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
  static PKMSENS_AI bool any(vi m) { return Kern<W>::any(m); }

  // Rotation vector of the rotations R (lanes): angle / sin(angle) by its series in s = sin(angle)
  // (|s| < 1e-2, cos > 0: terms to s^8, the first omitted one < 1e-21); the other lanes get the
  // scalar rotation_to_vector. theta[i] = 0.5 (angle / s) (R - R^T)^vee.
  static void rotation_vector(const M3& R, vd* theta) {
    const vd x = R(2, 1).v() - R(1, 2).v(), y = R(0, 2).v() - R(2, 0).v(), z = R(1, 0).v() - R(0, 1).v();
    const vd s2 = D(0.25) * (x * x + y * y + z * z);
    const vd c = D(0.5) * (R(0, 0).v() + R(1, 1).v() + R(2, 2).v() - D(1.0));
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
        for (int j = 0; j < 3; ++j) r(i, j) = R(i, j).a[k];
      const Vec3 t = rotation_to_vector(r);
      for (int i = 0; i < 3; ++i) theta[i][k] = t[i];
    }
  }

  // Rotation of the rotation vector v (lanes), by the series of rotation_from_vector (src/rotation.cpp);
  // lanes with |v|^2 >= 1e-3 get the scalar function.
  static void rotation(const L* v, M3& R) {
    const vd t2 = v[0].v() * v[0].v() + v[1].v() * v[1].v() + v[2].v() * v[2].v();
    // Products with the reciprocals instead of the scalar code's divisions (a vector division
    // costs ten multiplications): the terms differ by an ulp of t2 / 6 <= 2e-4, far below 1e-12.
    const vd a = D(1.0) - t2 * D(1.0 / 6.0) * (D(1.0) - t2 * D(1.0 / 20.0) * (D(1.0) - t2 * D(1.0 / 42.0)));
    const vd b = D(0.5) - t2 * D(1.0 / 24.0) * (D(1.0) - t2 * D(1.0 / 30.0) * (D(1.0) - t2 * D(1.0 / 56.0)));
    // R = I + a K + b K^2 with K = [v]x and K^2 = v v^T - t2 I.
    const vd d = D(1.0) - b * t2;
    const vd bx = b * v[0].v(), by = b * v[1].v(), bz = b * v[2].v();
    const vd ax = a * v[0].v(), ay = a * v[1].v(), az = a * v[2].v();
    const vd bxy = bx * v[1].v(), bxz = bx * v[2].v(), byz = by * v[2].v();
    R(0, 0) = L(d + bx * v[0].v());
    R(1, 1) = L(d + by * v[1].v());
    R(2, 2) = L(d + bz * v[2].v());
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
      const Mat3 r = rotation_from_vector(Vec3(v[0].a[k], v[1].a[k], v[2].a[k]));
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j).a[k] = r(i, j);
    }
  }

  // The factorisation of a 6x6 matrix by elimination with partial pivoting, lane by lane (rows
  // swapped with selects): pivot row and multipliers of each step, and U with its reciprocal
  // pivots. piv_ok: the pivots pass the screen of the scalar path (min > 1e-6 max).
  struct Factors {
    vd u[6][6], mult[6][6], row[6], inv[6];
    vi piv_ok;
  };

  static void factor(const M6& A, Factors& f) {
    vd(&a)[6][6] = f.u;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) a[r][c] = A(r, c).v();
    vd pmin = D(0.0), pmax = D(0.0);
    for (int k = 0; k < 6; ++k) {
      vd best = vabs(a[k][k]), row = D(k);
      for (int r = k + 1; r < 6; ++r) {
        const vd m = vabs(a[r][k]);
        const vi larger = m > best;
        best = sel(larger, m, best);
        row = sel(larger, D(r), row);
      }
      f.row[k] = row;
      for (int r = k + 1; r < 6; ++r) {
        const vi swap = row == D(r);
        if (!any(swap)) continue;
        for (int c = k; c < 6; ++c) {
          const vd t = a[k][c];
          a[k][c] = sel(swap, a[r][c], t);
          a[r][c] = sel(swap, t, a[r][c]);
        }
      }
      pmin = k == 0 ? best : sel(best < pmin, best, pmin);
      pmax = k == 0 ? best : sel(best > pmax, best, pmax);
      f.inv[k] = D(1.0) / a[k][k];
      for (int r = k + 1; r < 6; ++r) {
        const vd m = a[r][k] * f.inv[k];
        f.mult[k][r] = m;
        for (int c = k + 1; c < 6; ++c) a[r][c] = a[r][c] - m * a[k][c];
      }
    }
    f.piv_ok = pmin > D(1e-6) * pmax;
  }

  // x = A^-1 g from the factors: the swaps and eliminations replayed on g, then U^-1.
  static void solve(const Factors& f, const V6& g, vd* x) {
    vd b[6];
    for (int r = 0; r < 6; ++r) b[r] = g(r).v();
    for (int k = 0; k < 6; ++k) {
      for (int r = k + 1; r < 6; ++r) {
        const vi swap = f.row[k] == D(r);
        const vd t = b[k];
        b[k] = sel(swap, b[r], t);
        b[r] = sel(swap, t, b[r]);
      }
      for (int r = k + 1; r < 6; ++r) b[r] = b[r] - f.mult[k][r] * b[k];
    }
    for (int k = 5; k >= 0; --k) {
      vd s = b[k];
      for (int c = k + 1; c < 6; ++c) s = s - f.u[k][c] * x[c];
      x[k] = s * f.inv[k];
    }
  }

  // max |g_i| per lane, and whether g (and J, if given) are finite.
  static void measure(const V6& g, const M6* J, vd& res, vi& finite) {
    res = vabs(g(0).v());
    for (int r = 1; r < 6; ++r) res = sel(vabs(g(r).v()) > res, vabs(g(r).v()), res);
    vd sum = g(0).v() + g(1).v() + g(2).v() + g(3).v() + g(4).v() + g(5).v();
    if (J != nullptr)
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 6; ++c) sum = sum + (*J)(r, c).v();
    finite = (sum - sum) == D(0.0);
  }

  // residual: the generated residual with its Jacobian; residual_g: the same function with the
  // Jacobian compiled out (dg_dx is null).
  static void run(const ExactLaneProblem& pr, Residual residual, Residual residual_g) {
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
    // Stream 2: the Jacobian of the nominal pose (no errors, platform at p), factored once.
    Factors nominal;
    if (pr.nominal_chord) {
      V60 e0;
      for (int k = 0; k < 60; ++k) e0(k) = L(D(0.0));
      M3 rot0[9];
      for (int r = 0; r < 9; ++r) rotation(&e0(kAngle[r]), rot0[r]);
      M3 I;
      const L zero3[3] = {L(D(0.0)), L(D(0.0)), L(D(0.0))};
      rotation(zero3, I);
      V6 g0;
      M6 J0;
      residual(p, I, rho, e0, rot0, dims, &g0, &J0);
      factor(J0, nominal);
    }
    for (std::size_t j0 = 0; j0 < pr.count; j0 += W) {
      const int nl = pr.count - j0 < static_cast<std::size_t>(W) ? static_cast<int>(pr.count - j0) : W;
      V60 e;
      vd lengths = D(0.0), angles = D(0.0);
      // dthA, dthB, dthC (entries 4-6, 8-10, 14-16 of a leg) are angles, the rest lengths; the
      // sums of their magnitudes in the order of k.
      static constexpr bool kIsAngle[20] = {0, 0, 0, 0, 1, 1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 1, 1, 0, 0, 0};
      const double* E0 = pr.E + j0;
      for (int k = 0; k < 60; ++k) {
        vd x = D(0.0);
        const double* row = E0 + static_cast<std::size_t>(k) * pr.ldE;
        if (nl == W) {
          std::memcpy(&x, row, sizeof x);
        } else {
          for (int l = 0; l < nl; ++l) x[l] = row[l];
        }
        e(k) = L(x);
        const vd ax = vabs(x);
        if (kIsAngle[k % 20]) {
          angles = angles + ax;
        } else {
          lengths = lengths + ax;
        }
      }
      const vd jump_limit = D(1e3) * (lengths + D(pr.lever) * angles) + D(1e-9 * pr.bar_length);
      M3 rot[9];
      for (int r = 0; r < 9; ++r) rotation(&e(kAngle[r]), rot[r]);
      L s[6];
      for (int r = 0; r < 6; ++r) {
        vd x = D(0.0);
        const double* row = pr.start + static_cast<std::size_t>(r) * pr.ldE + j0;
        if (nl == W) {
          std::memcpy(&x, row, sizeof x);
        } else {
          for (int l = 0; l < nl; ++l) x[l] = row[l];
        }
        s[r] = L(x);
      }
      V3 P;
      for (int i = 0; i < 3; ++i) P(i) = p(i) + s[i];
      M3 Rp;
      rotation(s + 3, Rp);
      vi done = D(0.0) != D(0.0), fail = done;  // all false
      vi live = done;
      for (int l = 0; l < nl; ++l) live[l] = -1;
      // Newton with a frozen Jacobian (chord method), as the scalar path: the Jacobian of the
      // start, refreshed for all lanes when a lane's residual stops falling fast; the
      // iterations between refreshes evaluate the residual alone.
      V6 g;
      M6 J;
      Factors f;
      vd previous = D(0.0);
      // Writes the outputs of the lanes in mask (the pose P, Rp as it stands).
      auto emit = [&](vi mask) {
        vd theta[3];
        rotation_vector(Rp, theta);
        for (int l = 0; l < W; ++l) {
          if (!mask[l]) continue;
          double* o = pr.out + 6 * (j0 + l);
          for (int i = 0; i < 3; ++i) o[i] = P(i).a[l] - pr.p[i];
          for (int i = 0; i < 3; ++i) o[3 + i] = theta[i][l];
        }
        if (pr.norm_a != nullptr) {  // the norms in the lanes, as the engine's kernels give them
          const vd x[6] = {P(0).v() - p(0).v(), P(1).v() - p(1).v(), P(2).v() - p(2).v(), theta[0], theta[1], theta[2]};
          double na[W], no[W];
          Kern<W>::norms_of(x, na, no, pr.norm3);
          for (int l = 0; l < W; ++l) {
            if (!mask[l]) continue;
            pr.norm_a[j0 + l] = na[l];
            pr.norm_o[j0 + l] = no[l];
          }
        }
      };
      const Factors* fp = pr.nominal_chord ? &nominal : &f;  // the factors in use (never copied)
      for (int it = 0; it <= max_it; ++it) {
        vd res;
        vi finite;
        const vi open = live & ~done & ~fail;
        bool refreshed = false;
        if (it == 0 && !pr.nominal_chord) {
          residual(P, Rp, rho, e, rot, dims, &g, &J);
          measure(g, &J, res, finite);
          factor(J, f);
          fp = &f;
          refreshed = true;
        } else {
          residual_g(P, Rp, rho, e, rot, dims, &g, nullptr);
          measure(g, nullptr, res, finite);
        }
        fail |= open & ~finite;
        // Converged: after the first step, or at the start once the pivots pass the screen.
        const vi conv = open & finite & (res <= D(pr.tolerance)) & (it > 0 ? ~vi{} : fp->piv_ok);
        if (any(conv)) emit(conv);
        done |= conv;
        vi go = live & ~done & ~fail;
        // Refreshed when a lane's residual stops falling fast: by 1e-3 per step from the start's own
        // Jacobian (stream 1), by 1e-1 from the nominal one (stream 2, whose contraction is the
        // errors' relative size, about 1e-4 to 1e-3 for the paper's tolerances).
        if (!refreshed && it > 0 && any(go & ~(res < D(pr.nominal_chord ? 1e-1 : 1e-3) * previous))) {
          residual(P, Rp, rho, e, rot, dims, &g, &J);
          vd res2;
          measure(g, &J, res2, finite);
          fail |= go & ~finite;
          factor(J, f);
          fp = &f;
          refreshed = true;
        }
        // Pivots below the screen: the scalar path estimates the condition number; so does
        // the fallback.
        if (refreshed) fail |= go & ~fp->piv_ok;
        go = live & ~done & ~fail;
        if (!any(go) || it == max_it) break;
        const vd before = previous;
        previous = res;
        vd x[6];
        solve(*fp, g, x);
        vd step[6];
        for (int r = 0; r < 6; ++r) step[r] = -x[r];
        vd ssum = step[0] + step[1] + step[2] + step[3] + step[4] + step[5];
        const vi step_ok = (ssum - ssum) == D(0.0);
        fail |= go & ~step_ok;
        go = go & step_ok;
        for (int r = 0; r < 6; ++r) step[r] = sel(go, step[r], D(0.0));
        for (int i = 0; i < 3; ++i) P(i) = L(P(i).v() + step[i]);
        M3 dR;
        const L dv[3] = {L(step[3]), L(step[4]), L(step[5])};
        rotation(dv, dR);
        M3 Rn;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            Rn(i, j) = L(dR(i, 0).v() * Rp(0, j).v() + dR(i, 1).v() * Rp(1, j).v() + dR(i, 2).v() * Rp(2, j).v());
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) Rp(i, j) = L(sel(go, Rn(i, j).v(), Rp(i, j).v()));
        const vd d0 = P(0).v() - p(0).v(), d1 = P(1).v() - p(1).v(), d2 = P(2).v() - p(2).v();
        const vd jump = Kern<W>::vsqrt(d0 * d0 + d1 * d1 + d2 * d2);
        fail |= go & ~(jump <= jump_limit);
        if (pr.nominal_chord && it > 0) {
          // The chord method contracts the error by about C = res / before per step, so the new
          // iterate is off by about C |step|: when that is below the double's resolution of the
          // pose (2^-52 of its largest coordinate, of 1 for the rotation) the next step could not
          // change it, and the lane stops here (one residual fewer).
          go = go & ~fail;
          const vd C = res / before;
          vd sp = vabs(step[0]), sr = vabs(step[3]), pm = vabs(P(0).v());
          for (int r = 1; r < 3; ++r) {
            sp = sel(vabs(step[r]) > sp, vabs(step[r]), sp);
            sr = sel(vabs(step[3 + r]) > sr, vabs(step[3 + r]), sr);
            pm = sel(vabs(P(r).v()) > pm, vabs(P(r).v()), pm);
          }
          const vd resolution = D(0x1p-52);
          const vi final = go & (C < D(1e-2)) & (C * sp <= resolution * pm) & (C * sr <= resolution);
          if (any(final)) {
            emit(final);
            done |= final;
          }
        }
      }
      for (int l = 0; l < nl; ++l) pr.status[j0 + l] = done[l] ? 1 : 0;
    }
  }
};

#undef PKMSENS_AI

// The residual alone: Fn inlined with dg_dx = nullptr, so the Jacobian's terms are compiled out.
template <int W, auto Fn>
__attribute__((flatten)) void residual_only(const typename ExactLanes<W>::V3& p, const typename ExactLanes<W>::M3& Rp,
                                            const typename ExactLanes<W>::V3& rho, const typename ExactLanes<W>::V60& e,
                                            const typename ExactLanes<W>::M3* rot, const Lane<W>* dims,
                                            typename ExactLanes<W>::V6* g, typename ExactLanes<W>::M6*) {
  Fn(p, Rp, rho, e, rot, dims, g, nullptr);
}

// Runs machine `index` of PKMSENS_FOR_EACH_MACHINE (gen/machines.hpp, included before this
// header) on lanes of W samples.
template <int W>
void exact_lanes_run(int index, const ExactLaneProblem& problem) {
  int i = 0;
#define PKMSENS_LANE_KERNEL(name, Class) \
  if (index == i++)                      \
    return ExactLanes<W>::run(problem, &gen::name::residual<Lane<W>>, &residual_only<W, &gen::name::residual<Lane<W>>>);
  PKMSENS_FOR_EACH_MACHINE(PKMSENS_LANE_KERNEL)
#undef PKMSENS_LANE_KERNEL
}

}  // namespace PKMSENS_SIMD_NS
}  // namespace detail
}  // namespace pkmsens
