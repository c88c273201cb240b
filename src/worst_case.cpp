#include <pkmsens/worst_case.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <Eigen/Geometry>

#include <pkmsens/errors.hpp>

namespace pkmsens {
namespace {

// Directions closer than this (unit vectors, |u x v| or |c . u|) count as parallel / coplanar.
constexpr double kAngleTol = 1e-10;

struct Group {
  Eigen::Vector3d dir;       // unit direction
  double length = 0;         // sum of the member lengths
  std::vector<int> members;  // columns of G
  std::vector<double> orient;  // +1 if the member points along dir, -1 if against
};

}  // namespace

ZonotopeMax zonotope_max_norm(const Eigen::Ref<const Eigen::MatrixXd>& G) {
  if (G.rows() != 3) throw InvalidArgument("zonotope_max_norm: G must have 3 rows, got " + std::to_string(G.rows()));
  if (!G.allFinite()) throw InvalidArgument("zonotope_max_norm: G must be finite");
  const int n = static_cast<int>(G.cols());
  ZonotopeMax out;
  out.signs = Eigen::VectorXd::Zero(n);
  Eigen::Vector3d abs_sum = Eigen::Vector3d::Zero();
  double scale = 0;
  for (int k = 0; k < n; ++k) {
    out.bound_sum += G.col(k).norm();
    abs_sum += G.col(k).cwiseAbs();
    scale = std::max(scale, G.col(k).norm());
  }
  out.bound_abs = abs_sum.norm();
  if (!(scale > 0)) return out;

  // Merge parallel generators: a sum of parallel segments is one segment.
  std::vector<Group> groups;
  for (int k = 0; k < n; ++k) {
    const double len = G.col(k).norm();
    if (!(len > 1e-15 * scale)) continue;
    const Eigen::Vector3d u = G.col(k) / len;
    Group* found = nullptr;
    for (Group& g : groups)
      if (g.dir.cross(u).norm() < kAngleTol) found = &g;
    if (found == nullptr) {
      groups.push_back(Group{u, 0, {}, {}});
      found = &groups.back();
    }
    const double o = found->dir.dot(u) > 0 ? 1.0 : -1.0;
    found->length += len;
    found->members.push_back(k);
    found->orient.push_back(o);
  }
  const int m = static_cast<int>(groups.size());

  Eigen::Matrix3Xd D(3, m), H(3, m);  // unit directions and generators of the merged groups
  for (int g = 0; g < m; ++g) {
    D.col(g) = groups[g].dir;
    H.col(g) = groups[g].length * groups[g].dir;
  }
  Eigen::VectorXd sigma = Eigen::VectorXd::Ones(m), best_sigma = sigma;
  double best = -1;
  auto consider = [&](const Eigen::Vector3d& x) {
    const double v = x.squaredNorm();
    if (v > best) {
      best = v;
      out.point = x;
      best_sigma = sigma;
    }
  };

  if (m == 1) {
    consider(H.col(0));
  } else {
    std::vector<int> in_plane, order;
    std::vector<double> angle, flip;
    Eigen::RowVectorXd dots(m);
    for (int a = 0; a < m; ++a) {
      for (int b = a + 1; b < m; ++b) {
        const Eigen::Vector3d c = D.col(a).cross(D.col(b)).normalized();
        dots.noalias() = c.transpose() * D;
        // Generators in the plane of (a, b); handle each plane once, from its first pair.
        in_plane.clear();
        bool first_pair = true;
        for (int g = 0; g < m; ++g) {
          if (std::abs(dots(g)) < kAngleTol) {
            in_plane.push_back(g);
            if (g < b && g != a) first_pair = false;
            sigma(g) = 0;
          } else {
            sigma(g) = dots(g) > 0 ? 1.0 : -1.0;  // pushes towards +c
          }
        }
        if (!first_pair) continue;
        // The facet with normal -c is the mirror image of this one (central symmetry), so its
        // vertices have the same norms: one side suffices.
        const Eigen::Vector3d base = H * sigma;
        // Angular order of the in-plane generators, each flipped into the half-plane [0, pi].
        const Eigen::Vector3d e1 = D.col(a), e2 = c.cross(e1);
        const int s = static_cast<int>(in_plane.size());
        angle.assign(s, 0);
        flip.assign(s, 1.0);
        for (int j = 0; j < s; ++j) {
          const auto d = D.col(in_plane[j]);
          double th = std::atan2(d.dot(e2), d.dot(e1));
          if (th < 0) {  // flip into [0, pi]; -0 rounds to pi and then sorts last, as it must
            th += M_PI;
            flip[j] = -1;
          }
          angle[j] = th;
        }
        order.resize(s);
        std::iota(order.begin(), order.end(), 0);
        std::sort(order.begin(), order.end(), [&](int x, int y) { return angle[x] < angle[y]; });
        // Vertices of the 2-D zonotope: start from -sum f_j h_j (or its mirror) and switch the
        // generators in angular order: v_k = v_{k-1} + 2 f h; both halves of the polygon.
        for (const double mirror : {1.0, -1.0}) {
          Eigen::Vector3d v = base;
          for (int j = 0; j < s; ++j) {
            sigma(in_plane[j]) = -mirror * flip[j];
            v += sigma(in_plane[j]) * H.col(in_plane[j]);
          }
          consider(v);
          for (int k = 0; k < s; ++k) {
            const int g = in_plane[order[k]];
            sigma(g) = -sigma(g);
            v += 2 * sigma(g) * H.col(g);
            consider(v);
          }
        }
      }
    }
  }
  best = std::sqrt(best);
  out.value = best;
  for (int g = 0; g < m; ++g)
    for (std::size_t j = 0; j < groups[g].members.size(); ++j)
      out.signs(groups[g].members[j]) = best_sigma(g) * groups[g].orient[j];
  return out;
}

}  // namespace pkmsens
