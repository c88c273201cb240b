// Calibration analyses on the identification Jacobian (pkmsens/calibration.hpp): identifiability
// (rank, base parameters by a QR with column pivoting, the null space in reduced row echelon form,
// the groups of parameters it couples and the combinations they show), observability, and the
// base parameters' covariance. docs/math.md#identifiability, docs/math.md#observability.
#include <pkmsens/calibration.hpp>

#include <Eigen/Householder>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include <pkmsens/errors.hpp>
#include <pkmsens/parameters.hpp>

namespace pkmsens {

namespace {

const char* const kNuisance[kNumNuisance] = {"frame_tx", "frame_ty", "frame_tz",   "frame_rx",  "frame_ry",
                                             "frame_rz", "bed_z0",   "bed_tilt_x", "bed_tilt_y"};
constexpr bool kNuisanceIsAngle[kNumNuisance] = {false, false, false, true, true, true, false, true, true};

// Which raw parameters a pivoted QR prefers as base parameters when columns tie (a firmware's own
// parameters first: endstops, arm lengths, tower positions); by type (the label without its leg).
const char* const kPreference[] = {"drho", "dL1", "dL2", "day", "daz",   "dax",   "dthAy", "dthAz", "dthAx", "dCx",
                                   "dCy",  "dCz", "db",  "dc",  "dthBx", "dthBy", "dthBz", "dthCx", "dthCy", "dthCz"};

int priority(int col) {
  if (col >= kNumRaw) return col - kNumRaw;  // nuisance parameters first: the instrument apart from e
  const std::string& label = raw_parameters()[static_cast<std::size_t>(col)];
  const std::string type = label.substr(0, label.size() - 1);
  const auto* end = std::end(kPreference);
  const auto* it = std::find(std::begin(kPreference), end, type);
  if (it == end) throw InvalidArgument("identifiability: no preference for raw parameter " + label);
  return 100 + static_cast<int>(it - std::begin(kPreference)) * 3 + col / 20;
}

MatX householder_r(const MatX& A) {
  const Eigen::HouseholderQR<MatX> qr(A);
  return qr.matrixQR().topRows(A.cols()).triangularView<Eigen::Upper>();
}

// An upper-triangular R with R^T R = A^T A for a tall A (Householder QR); A itself otherwise. A
// very tall A (many candidates) is reduced a block of rows at a time, R <- qr([R; block]): the
// same R^T R, with the blocks in cache.
MatX r_factor(const MatX& A) {
  const Eigen::Index m = A.rows(), n = A.cols();
  if (m <= n) return A;
  const Eigen::Index block = std::max<Eigen::Index>(8 * n, 512);
  if (m <= 2 * block) return householder_r(A);
  MatX R = householder_r(A.topRows(block));
  MatX stacked(n + block, n);
  for (Eigen::Index row = block; row < m; row += block) {
    const Eigen::Index k = std::min(block, m - row);
    stacked.resize(n + k, n);
    stacked.topRows(n) = R;
    stacked.bottomRows(k) = A.middleRows(row, k);
    R = householder_r(stacked);
  }
  return R;
}

// Reduced row echelon form of the rows of M (a sparse basis of the same row space).
MatX rref(MatX A, double tol = 1e-9) {
  const Eigen::Index rows = A.rows(), cols = A.cols();
  Eigen::Index r = 0;
  for (Eigen::Index c = 0; c < cols; ++c) {
    if (r == rows) break;
    Eigen::Index p = r;  // the first largest |A(i, c)|, i >= r
    for (Eigen::Index i = r + 1; i < rows; ++i)
      if (std::abs(A(i, c)) > std::abs(A(p, c))) p = i;
    if (std::abs(A(p, c)) <= tol) continue;
    A.row(r).swap(A.row(p));
    const double pivot = A(r, c);
    A.row(r) /= pivot;
    for (Eigen::Index i = 0; i < rows; ++i) {
      if (i == r) continue;
      const double f = A(i, c);
      A.row(i) -= f * A.row(r);
    }
    ++r;
  }
  MatX out = A.topRows(r);
  out = (out.array().abs() < tol).select(0.0, out);
  return out;
}

std::string format_g4(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

// "a + 0.5 b - c": the coefficients in order, a unit coefficient written as the bare label.
std::string combination_text(const std::vector<std::pair<std::string, double>>& coefs) {
  std::string out;
  for (std::size_t k = 0; k < coefs.size(); ++k) {
    const double c = coefs[k].second;
    const double mag = std::abs(c);
    const std::string term = std::abs(mag - 1) < 1e-6 ? coefs[k].first : format_g4(mag) + " " + coefs[k].first;
    if (k == 0)
      out += (c < 0 ? "- " : "") + term;
    else
      out += (c < 0 ? " - " : " + ") + term;
  }
  return out;
}

std::vector<Eigen::Index> nonzeros(const Eigen::Ref<const VecX>& row) {
  std::vector<Eigen::Index> nz;
  for (Eigen::Index j = 0; j < row.size(); ++j)
    if (row[j] != 0) nz.push_back(j);
  return nz;
}

// rank column positions of R chosen by a QR with column pivoting (largest remaining norm; near
// ties go to the preferred parameter).
std::vector<Eigen::Index> pivoted_columns(MatX A, int rank, const std::vector<int>& prio) {
  std::vector<Eigen::Index> chosen, remaining(static_cast<std::size_t>(A.cols()));
  std::iota(remaining.begin(), remaining.end(), Eigen::Index(0));
  for (int step = 0; step < rank; ++step) {
    double best = 0;
    std::vector<double> norms(remaining.size());
    for (std::size_t i = 0; i < remaining.size(); ++i) {
      norms[i] = A.col(remaining[i]).norm();
      best = std::max(best, norms[i]);
    }
    Eigen::Index j = -1;
    for (std::size_t i = 0; i < remaining.size(); ++i) {
      if (!(norms[i] >= best * (1 - 1e-6))) continue;
      if (j < 0 || prio[std::size_t(remaining[i])] < prio[std::size_t(j)]) j = remaining[i];
    }
    const VecX q = A.col(j) / A.col(j).norm();
    chosen.push_back(j);
    remaining.erase(std::find(remaining.begin(), remaining.end(), j));
    for (const Eigen::Index c : remaining) A.col(c) -= q * q.dot(A.col(c));
  }
  return chosen;
}

// (R^T R)^-1 for R of r_factor(K_B): inf everywhere when R is exactly singular.
MatX base_covariance(const MatX& KB) {
  const Eigen::Index n = KB.cols();
  const MatX R = r_factor(KB);
  if (n == 0) return MatX(0, 0);
  if (R.rows() != R.cols()) return MatX::Constant(n, n, std::numeric_limits<double>::infinity());
  const Eigen::PartialPivLU<MatX> lu(R);
  const VecX d = lu.matrixLU().diagonal();
  if ((d.array() == 0).any()) return MatX::Constant(n, n, std::numeric_limits<double>::infinity());
  const MatX Rinv = lu.inverse();
  return Rinv * Rinv.transpose();
}

int count_above(const VecX& s, double threshold) {
  int k = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) k += s[i] > threshold ? 1 : 0;
  return k;
}

}  // namespace

const std::vector<std::string>& calibration_parameters() {
  static const std::vector<std::string> labels = [] {
    std::vector<std::string> out = raw_parameters();
    out.insert(out.end(), std::begin(kNuisance), std::end(kNuisance));
    return out;
  }();
  return labels;
}

bool calibration_parameter_is_angle(int k) {
  if (k < 0 || k >= kNumCalibration)
    throw InvalidArgument("calibration parameter index " + std::to_string(k) + " is not in [0, 69)");
  return k < kNumRaw ? raw_parameter_is_angle(k) : kNuisanceIsAngle[k - kNumRaw];
}

VecX calibration_scale(const Machine& machine) {
  const double L = machine.bar_length();
  VecX s(kNumCalibration);
  for (int k = 0; k < kNumCalibration; ++k) s[k] = calibration_parameter_is_angle(k) ? 1.0 / L : 1.0;
  return s;
}

Observability observability(const Eigen::Ref<const VecX>& s, int rows) {
  Observability o;
  const Eigen::Index r = s.size();
  if (r == 0 || !(s[r - 1] > 0)) return o;
  o.O1 = std::exp(s.array().log().mean()) / std::sqrt(static_cast<double>(rows));
  o.O2 = s[r - 1] / s[0];
  o.O3 = s[r - 1];
  o.O4 = s[r - 1] * s[r - 1] / s[0];
  o.O5 = 1.0 / std::sqrt(s.array().square().inverse().sum());
  return o;
}

Identifiability identifiability(const Eigen::Ref<const RowMatrix>& K, const std::vector<int>& columns,
                                const Eigen::Ref<const VecX>& scale, double rtol) {
  if (K.cols() != kNumCalibration)
    throw InvalidArgument("identifiability: K must have 69 columns (60 raw errors, 9 nuisance parameters)");
  if (scale.size() != kNumCalibration) throw InvalidArgument("identifiability: scale must have 69 entries");
  if (!K.allFinite()) throw InvalidArgument("identifiability: K must be finite");
  if (!(rtol > 0) || !std::isfinite(rtol)) throw InvalidArgument("rtol must be a finite number > 0");
  if (columns.empty()) throw InvalidArgument("identifiability: no parameter to consider");
  std::set<int> seen;
  for (const int c : columns) {
    if (c < 0 || c >= kNumCalibration || !seen.insert(c).second)
      throw InvalidArgument("identifiability: columns must be distinct parameters in [0, 69)");
    if (!(scale[c] > 0) || !std::isfinite(scale[c])) throw InvalidArgument("identifiability: scales must be > 0");
  }
  const std::vector<std::string>& labels = calibration_parameters();
  const Eigen::Index n = static_cast<Eigen::Index>(columns.size());
  const Eigen::Index m = K.rows();
  MatX Ks(m, n);
  VecX sc(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    sc[j] = scale[columns[static_cast<std::size_t>(j)]];
    Ks.col(j) = K.col(columns[static_cast<std::size_t>(j)]) * sc[j];
  }
  const MatX R = r_factor(Ks);
  const Eigen::JacobiSVD<MatX> svd(R, Eigen::ComputeFullV);
  Identifiability out;
  const VecX s = svd.singularValues();
  out.rank = s.size() > 0 && s[0] > 0 ? count_above(s, rtol * s[0]) : 0;
  out.singular_values = s;
  out.rows = static_cast<int>(m);
  out.parameters = columns;
  const int rank = out.rank;

  std::vector<int> prio(columns.size());  // of each column considered
  for (std::size_t j = 0; j < columns.size(); ++j) prio[j] = priority(columns[j]);
  std::vector<Eigen::Index> base_pos = pivoted_columns(R, rank, prio);
  std::sort(base_pos.begin(), base_pos.end(),
            [&](Eigen::Index a, Eigen::Index b) { return columns[std::size_t(a)] < columns[std::size_t(b)]; });
  for (const Eigen::Index j : base_pos) out.base_parameters.push_back(columns[static_cast<std::size_t>(j)]);

  const MatX null_s = svd.matrixV().rightCols(n - rank);  // scaled coordinates
  if (null_s.cols() > 0) {
    const MatX E = rref(null_s.transpose());         // rows: sparse null vectors (scaled)
    std::vector<std::vector<Eigen::Index>> support;  // the nonzero positions of each row
    for (Eigen::Index i = 0; i < E.rows(); ++i) support.push_back(nonzeros(E.row(i).transpose()));
    for (Eigen::Index i = 0; i < E.rows(); ++i) {
      const std::vector<Eigen::Index>& nz = support[std::size_t(i)];
      std::vector<std::pair<int, double>> row;
      for (const Eigen::Index j : nz) row.emplace_back(columns[std::size_t(j)], E(i, j) * sc[j] / sc[nz[0]]);
      out.unidentifiable.push_back(std::move(row));
    }
    // Groups of parameters coupled through the null space (union-find over the rref rows).
    std::vector<Eigen::Index> parent(static_cast<std::size_t>(n));
    std::iota(parent.begin(), parent.end(), Eigen::Index(0));
    auto find = [&](Eigen::Index a) {
      while (parent[std::size_t(a)] != a) {
        parent[std::size_t(a)] = parent[std::size_t(parent[std::size_t(a)])];
        a = parent[std::size_t(a)];
      }
      return a;
    };
    for (const std::vector<Eigen::Index>& nz : support)
      for (std::size_t k = 1; k < nz.size(); ++k) parent[std::size_t(find(nz[k]))] = find(nz[0]);
    std::vector<Eigen::Index> order;  // the roots in order of first appearance
    std::map<Eigen::Index, std::vector<Eigen::Index>> groups;
    for (const std::vector<Eigen::Index>& nz : support)
      for (const Eigen::Index j : nz) {
        const Eigen::Index root = find(j);
        if (groups.find(root) == groups.end()) order.push_back(root);
        groups[root].push_back(j);
      }
    for (const Eigen::Index root : order) {
      std::vector<Eigen::Index> g = groups[root];
      std::sort(g.begin(), g.end());
      g.erase(std::unique(g.begin(), g.end()), g.end());
      std::sort(g.begin(), g.end(),
                [&](Eigen::Index a, Eigen::Index b) { return prio[std::size_t(a)] < prio[std::size_t(b)]; });
      const Eigen::Index ng = static_cast<Eigen::Index>(g.size());
      MatX N(ng, null_s.cols());  // the null space restricted to the group (other groups vanish there)
      for (Eigen::Index a = 0; a < ng; ++a) N.row(a) = null_s.row(g[std::size_t(a)]);
      const Eigen::JacobiSVD<MatX> gsvd(N, Eigen::ComputeFullU);
      const int k = count_above(gsvd.singularValues(), 1e-8);
      std::string names;
      for (Eigen::Index a = 0; a < ng; ++a)
        names += (a ? ", " : "") + labels[std::size_t(columns[std::size_t(g[std::size_t(a)])])];
      if (k >= ng) {
        out.combinations.push_back(
            names + (ng > 1 ? ": not seen by these measurements at all" : ": not seen by these measurements"));
        continue;
      }
      // Identifiable combinations within the group: the orthogonal complement of its null vectors
      // (scaled coordinates), written on the errors in mm and rad.
      const MatX F = rref(gsvd.matrixU().rightCols(ng - k).transpose());
      std::vector<std::string> combos;
      for (Eigen::Index i = 0; i < F.rows(); ++i) {
        const std::vector<Eigen::Index> nz = nonzeros(F.row(i).transpose());
        std::vector<std::pair<std::string, double>> coef;
        const double first = scale[columns[std::size_t(g[std::size_t(nz[0])])]];
        for (const Eigen::Index j : nz) {
          const int col = columns[std::size_t(g[std::size_t(j)])];
          coef.emplace_back(labels[std::size_t(col)], F(i, j) / scale[col] * first);
        }
        combos.push_back(combination_text(coef));
      }
      if (combos.size() == 1) {
        out.combinations.push_back(names + " cannot be separated: the measurements see only " + combos[0] +
                                   " (acts as one)");
      } else {
        std::string all;
        for (std::size_t i = 0; i < combos.size(); ++i) all += (i ? "; " : "") + combos[i];
        out.combinations.push_back(names + " cannot be separated: the measurements see only the " +
                                   std::to_string(combos.size()) + " combinations " + all);
      }
    }
  }
  // Covariance of the base parameters (K is weighted by 1/sigma): (K_B^T K_B)^-1. For a tall K,
  // K_s = Q R, so K_B = Q R_B diag(1 / scale_B) with R_B the base columns of R: its triangular
  // factor comes from those few rows (no second pass over the rows of K).
  const Eigen::Index nb = static_cast<Eigen::Index>(base_pos.size());
  MatX KB(m > n ? n : m, nb);
  for (Eigen::Index j = 0; j < nb; ++j) {
    const Eigen::Index pos = base_pos[std::size_t(j)];
    KB.col(j) = m > n ? MatX(R.col(pos) / sc[pos]) : MatX(K.col(columns[std::size_t(pos)]));
  }
  out.covariance = base_covariance(KB);
  const VecX sr = s.head(rank);
  out.condition_number = rank ? sr[0] / sr[rank - 1] : std::numeric_limits<double>::infinity();
  out.observability = observability(sr, static_cast<int>(m));
  out.null_space = null_s;
  for (Eigen::Index j = 0; j < n; ++j) out.null_space.row(j) *= sc[j];
  return out;
}

}  // namespace pkmsens
