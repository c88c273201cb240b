// Farthest vertex of a 3-D zonotope Z = { G s : s in [-1, 1]^n }.
//
// Algorithm (exact, combinatorial):
//  1. Drop zero columns and merge parallel / antiparallel columns into one generator
//     per direction: the Minkowski sum of segments [-g, g] along one line is the segment
//     [-h, h] with h = sum_k o_k g_k (o_k = +-1 orients every member like the first);
//     member k then takes the sign o_k times the sign of h. This leaves m pairwise
//     non-parallel generators h_j.
//  2. m = 1: Z is a segment and the answer is |h_1|.
//  3. Otherwise enumerate facets. The maximum of the convex function |x| over Z is at a
//     vertex, and every vertex of a full-dimensional zonotope lies on a facet. Every
//     facet normal is c = h_k x h_l for a non-parallel pair; the facet with outer normal c
//     is y + Z_S, where S = { j : c . h_j = 0 } (h_k, h_l and every generator coplanar
//     with them), y = sum_{j not in S} sign(c . h_j) h_j, and Z_S is the 2-D zonotope of
//     S. Generically S = {k, l} and Z_S is the parallelogram +-h_k +-h_l. Otherwise Z_S is
//     a centrally symmetric polygon whose 2|S| vertices are found by orienting its
//     generators into one half-plane, sorting them by angle and walking around:
//     starting at -sum h~_j, step i adds 2 h~_i in angular order. The facet with normal
//     -c is -(y + Z_S), whose vertices have the same norms, so it needs no separate pass.
//     If all generators are coplanar (rank 2), the first pair gives S = everything,
//     y = 0, and the walk enumerates the whole polygon. A degenerate set S is processed
//     once: all pairs inside it are then marked done.
//  4. Map the best vertex back to a sign per original column and apply single-flip
//     ascent (flip s_k while that increases |G s|). At the exact maximiser no flip
//     helps; this only matters for inputs degenerate to within the tolerance, and it
//     guarantees the returned s is at least locally optimal.
//
// Cost: O(n m) merging, then m^2/2 pairs with an O(m) classification each (O(m^3),
// ~0.2 ms for m = 60 in general position; a few microseconds for the Orthoglide's
// Jacobians, which have many zero and parallel columns), plus O(|S| log |S|) per
// degenerate facet.
#include <pkmsens/errors.hpp>
#include <pkmsens/zonotope.hpp>

#include <Eigen/Geometry>  // cross products

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace pkmsens {
namespace detail {
namespace {

// Relative tolerances, applied to unit vectors: |u_a x u_b| <= kParallelTol means
// parallel; |c . u_j| <= kCoplanarTol (c unit) means coplanar with a facet pair. Exactly
// degenerate inputs (repeated, negated, planar columns) deviate by ~1e-16 after
// rounding; treating generators within the tolerance as degenerate changes the value by
// ~1e-12 relative at most.
constexpr double kParallelTol = 1e-12;
constexpr double kCoplanarTol = 1e-12;

// Merged generators, stored by coordinate (structure of arrays) so that the O(m)
// classification in the innermost loop vectorises.
struct Generators {
  std::size_t m = 0;
  std::vector<double> hx, hy, hz;  // merged generator per direction
  std::vector<double> ux, uy, uz;  // its unit direction
  std::vector<int> group;          // column -> generator index, -1 for zero columns
  std::vector<double> orient;      // column k's sign = orient[k] * its generator's sign

  Vec3 h(std::size_t j) const { return {hx[j], hy[j], hz[j]}; }
  Vec3 u(std::size_t j) const { return {ux[j], uy[j], uz[j]}; }
};

Generators merge_parallel(const MatX& G) {
  const Eigen::Index n = G.cols();
  Generators gen;
  gen.group.assign(n, -1);
  gen.orient.assign(n, 0.0);
  std::vector<Vec3> rep;  // unit direction of each group's first member
  std::vector<Vec3> h;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec3 g = G.col(k);
    const double nrm = g.norm();
    if (nrm == 0.0) continue;
    const Vec3 u = g / nrm;
    int found = -1;
    for (std::size_t j = 0; j < rep.size(); ++j) {
      if (u.cross(rep[j]).norm() <= kParallelTol) {
        found = static_cast<int>(j);
        break;
      }
    }
    if (found < 0) {
      found = static_cast<int>(rep.size());
      rep.push_back(u);
      h.push_back(Vec3::Zero());
    }
    const double o = u.dot(rep[found]) >= 0.0 ? 1.0 : -1.0;
    gen.group[k] = found;
    gen.orient[k] = o;
    h[found] += o * g;
  }
  gen.m = h.size();
  for (const Vec3& v : h) {
    const Vec3 u = v.normalized();
    gen.hx.push_back(v.x());
    gen.hy.push_back(v.y());
    gen.hz.push_back(v.z());
    gen.ux.push_back(u.x());
    gen.uy.push_back(u.y());
    gen.uz.push_back(u.z());
  }
  return gen;
}

// Facet pair (k, l): the unit normal c and, for every generator j, the side
// side[j] = +1 / -1 (c . u_j beyond the tolerance) or 0 (coplanar; always for k and l).
// Returns y = sum_j side[j] h_j and the number of coplanar generators. This is the
// innermost loop; the reconstruction of the best vertex calls it again, so it makes
// exactly the same decisions.
std::size_t classify(const Generators& gen, std::size_t k, std::size_t l, Vec3& c, std::vector<double>& side, Vec3& y) {
  c = gen.u(k).cross(gen.u(l)).normalized();
  const double cx = c.x(), cy = c.y(), cz = c.z();
  const std::size_t m = gen.m;
  double yx = 0, yy = 0, yz = 0, off = 0;
  const double *ux = gen.ux.data(), *uy = gen.uy.data(), *uz = gen.uz.data();
  const double *hx = gen.hx.data(), *hy = gen.hy.data(), *hz = gen.hz.data();
  double* sd = side.data();
  for (std::size_t j = 0; j < m; ++j) {
    const double d = cx * ux[j] + cy * uy[j] + cz * uz[j];
    // Branch-free: the signs are unpredictable, and mispredicted branches here would
    // cost more than the rest of the loop body.
    const double s = std::copysign(static_cast<double>(std::abs(d) > kCoplanarTol), d);
    sd[j] = s;
    off += std::abs(s);
    yx += s * hx[j];
    yy += s * hy[j];
    yz += s * hz[j];
  }
  std::size_t ncop = m - static_cast<std::size_t>(off);
  // k and l are coplanar by construction (c . u_k ~ 1e-16); force it regardless.
  for (std::size_t j : {k, l}) {
    if (side[j] != 0.0) {
      yx -= side[j] * gen.hx[j];
      yy -= side[j] * gen.hy[j];
      yz -= side[j] * gen.hz[j];
      side[j] = 0.0;
      ++ncop;
    }
  }
  y = {yx, yy, yz};
  return ncop;
}

// Angular order of the coplanar generators S (side == 0) in the facet plane (normal c),
// each oriented into the half-plane of angles [0, pi): order = generator indices,
// orient = +-1.
void angular_order(const Generators& gen, const Vec3& c, const std::vector<double>& side, std::size_t k,
                   std::vector<std::size_t>& order, std::vector<double>& orient) {
  const Vec3 e1 = gen.u(k);
  const Vec3 e2 = c.cross(e1).normalized();
  std::vector<std::pair<double, std::size_t>> ang;
  std::vector<double> o_of(gen.m, 0.0);
  for (std::size_t j = 0; j < gen.m; ++j) {
    if (side[j] != 0.0) continue;
    const double a = gen.u(j).dot(e1), b = gen.u(j).dot(e2);
    const double o = (b > 0.0 || (b == 0.0 && a > 0.0)) ? 1.0 : -1.0;
    o_of[j] = o;
    ang.push_back({std::atan2(o * b, o * a), j});
  }
  std::sort(ang.begin(), ang.end());
  order.clear();
  orient.clear();
  for (const auto& p : ang) {
    order.push_back(p.second);
    orient.push_back(o_of[p.second]);
  }
}

// Best vertex so far: facet pair (k, l) plus either the generic parallelogram corner
// (sk, sl) or, for a degenerate facet, the polygon walk position and negation flag.
struct Best {
  double norm2 = -1.0;
  std::size_t k = 0, l = 0;
  bool degenerate = false;
  double sk = 1, sl = 1;  // generic
  std::size_t steps = 0;  // degenerate
  bool flip = false;      // degenerate
};

// Maximising sign per merged generator.
std::vector<double> farthest_vertex(const Generators& gen) {
  const std::size_t m = gen.m;
  std::vector<double> side(m, 1.0);
  if (m == 1) return side;

  std::vector<char> done(m * m, 0);  // pairs already covered by a degenerate facet
  std::vector<std::size_t> order;
  std::vector<double> orient;
  Vec3 c, y;
  Best best;
  for (std::size_t k = 0; k + 1 < m; ++k) {
    const Vec3 hk = gen.h(k);
    for (std::size_t l = k + 1; l < m; ++l) {
      if (done[k * m + l]) continue;
      const std::size_t ncop = classify(gen, k, l, c, side, y);
      if (ncop == 2) {
        // Generic facet: the parallelogram y +- h_k +- h_l.
        const Vec3 hl = gen.h(l);
        const Vec3 p = y + hk, q = y - hk;
        const double cand[4] = {(p + hl).squaredNorm(), (p - hl).squaredNorm(), (q + hl).squaredNorm(),
                                (q - hl).squaredNorm()};
        for (int i = 0; i < 4; ++i) {
          if (cand[i] > best.norm2) {
            best = Best{};
            best.norm2 = cand[i];
            best.k = k;
            best.l = l;
            best.sk = i < 2 ? 1.0 : -1.0;
            best.sl = (i % 2 == 0) ? 1.0 : -1.0;
          }
        }
        continue;
      }
      // Degenerate facet: walk the 2|S| vertices of the polygon Z_S.
      angular_order(gen, c, side, k, order, orient);
      for (std::size_t a : order)
        for (std::size_t b : order) done[a * m + b] = 1;
      Vec3 v = Vec3::Zero();
      for (std::size_t i = 0; i < order.size(); ++i) v -= orient[i] * gen.h(order[i]);
      for (std::size_t steps = 0; steps < order.size(); ++steps) {
        for (bool flip : {false, true}) {
          const double n2 = (flip ? Vec3(y - v) : Vec3(y + v)).squaredNorm();
          if (n2 > best.norm2) {
            best = Best{};
            best.norm2 = n2;
            best.k = k;
            best.l = l;
            best.degenerate = true;
            best.steps = steps;
            best.flip = flip;
          }
        }
        v += 2.0 * orient[steps] * gen.h(order[steps]);
      }
    }
  }

  // Rebuild the signs of the best vertex: the generators off the facet plane take their
  // side; those in it the signs of the chosen polygon vertex.
  classify(gen, best.k, best.l, c, side, y);
  if (!best.degenerate) {
    side[best.k] = best.sk;
    side[best.l] = best.sl;
  } else {
    angular_order(gen, c, side, best.k, order, orient);
    // Walk position `steps`: the first `steps` generators in angular order are +1
    // (oriented), the rest -1. A flipped candidate is y - v = y + (-v), and -v is the
    // polygon vertex with all of those signs negated; the off-plane signs are unchanged.
    for (std::size_t i = 0; i < order.size(); ++i) {
      const double oriented = i < best.steps ? 1.0 : -1.0;
      side[order[i]] = (best.flip ? -1.0 : 1.0) * oriented * orient[i];
    }
  }
  return side;
}

}  // namespace
}  // namespace detail

ZonotopeMax zonotope_max_norm(const Eigen::Ref<const MatX>& G) {
  if (G.rows() != 3) {
    throw InvalidArgument("zonotope_max_norm: G has " + std::to_string(G.rows()) +
                          " rows; it must be 3 x n (one column per generator)");
  }
  if (!G.allFinite()) throw InvalidArgument("zonotope_max_norm: G must be finite (no NaN/inf)");

  const Eigen::Index n = G.cols();
  ZonotopeMax out;
  // Zero columns do not move G s; they get +1 so that signs (times the tolerances) is
  // always a vertex of the box.
  out.signs = VecX::Ones(n);
  if (n == 0) return out;
  const double scale = G.cwiseAbs().maxCoeff();
  if (scale == 0.0) return out;

  // Work on G / scale: the decisions are scale-free, and this avoids overflow or
  // underflow in norms and cross products for extreme units (the bounds likewise).
  const MatX Gs = G / scale;
  out.bound_sum = scale * Gs.colwise().norm().sum();
  out.bound_abs = scale * Gs.cwiseAbs().rowwise().sum().norm();
  const detail::Generators gen = detail::merge_parallel(Gs);
  const std::vector<double> sigma = detail::farthest_vertex(gen);
  for (Eigen::Index k = 0; k < n; ++k) {
    if (gen.group[k] >= 0) out.signs[k] = gen.orient[k] * sigma[gen.group[k]];
  }

  // Single-flip ascent: flipping s_k changes |x|^2 by 4 (|g_k|^2 - s_k g_k . x), so
  // flip while that is clearly positive. The margin makes every flip a strict increase
  // (no cycling on round-off); the pass count is bounded because |x| increases.
  Vec3 x = Gs * out.signs;
  for (int pass = 0; pass < 8; ++pass) {
    bool flipped = false;
    for (Eigen::Index k = 0; k < n; ++k) {
      if (out.signs[k] == 0.0) continue;
      const double gg = Gs.col(k).squaredNorm();
      if (gg - out.signs[k] * Gs.col(k).dot(x) > 1e-12 * (gg + x.squaredNorm())) {
        x -= 2.0 * out.signs[k] * Gs.col(k);
        out.signs[k] = -out.signs[k];
        flipped = true;
      }
    }
    if (!flipped) break;
  }

  out.point = G * out.signs;
  out.value = out.point.norm();
  // |point|^2 under- or overflows for extreme units: use the scaled norm there.
  if (!(out.value > 1e-150 && out.value < 1e150)) out.value = out.point.stableNorm();
  return out;
}

}  // namespace pkmsens
