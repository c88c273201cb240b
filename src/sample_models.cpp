// The ready-made sample models of the Monte Carlo (sample_models.hpp).
#include <pkmsens/sample_models.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <pkmsens/detail/linear_algebra.hpp>
#include <pkmsens/detail/simd.hpp>
#include <pkmsens/errors.hpp>

namespace pkmsens {

namespace {

void check_jacobian(const Mat6X& J6, const ErrorSpec& spec, const char* who) {
  spec.validate();
  if (J6.cols() != spec.size())
    throw InvalidArgument(std::string(who) + ": J6 has " + std::to_string(J6.cols()) +
                          " columns but the spec has " + std::to_string(spec.size()) +
                          " tolerances; they must match");
  if (!J6.allFinite()) throw InvalidArgument(std::string(who) + ": J6 must be finite");
}

// Per-thread scratch buffer for raw errors (m x count), reused across calls.
double* scratch(std::size_t size) {
  thread_local std::vector<double> buf;
  if (buf.size() < size) buf.resize(size);
  return buf.data();
}

}  // namespace

// ---------------- models ----------------

LinearModel::LinearModel(const Mat6X& J6, const ErrorSpec& spec)
    : J6_(J6), spec_(spec), drawer_(spec) {
  check_jacobian(J6_, spec_, "LinearModel");
}

void LinearModel::evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                           unsigned char* ok) const {
  if (count <= 0) return;
  // Parameter-major draws and a fixed-order product (detail::linear6_simd): the output of a
  // sample does not depend on the block it is evaluated in (runs split anywhere merge exactly).
  const Eigen::Index m = J6_.cols();
  // Row stride padded off powers of two (rows 2 KB apart would share a few L1 sets).
  const std::size_t ld = static_cast<std::size_t>(count) + 12;
  double* E = scratch(static_cast<std::size_t>(m) * ld);
  drawer_.draw_strided(seed, first, count, E, 1, static_cast<Eigen::Index>(ld));
  if (out.outerStride() == 6) {
    detail::linear6_simd(J6_.data(), static_cast<int>(m), E, ld, static_cast<std::size_t>(count), out.data());
  } else {
    Mat6X tmp(6, count);
    detail::linear6_simd(J6_.data(), static_cast<int>(m), E, ld, static_cast<std::size_t>(count), tmp.data());
    out.leftCols(count) = tmp;
  }
  std::fill(ok, ok + count, static_cast<unsigned char>(1));
}

GaussianModel::GaussianModel(const Mat6X& J6, const ErrorSpec& spec) {
  check_jacobian(J6, spec, "GaussianModel");
  if (spec.distribution != Distribution::normal)
    throw InvalidArgument("GaussianModel: the spec distribution must be normal (got " +
                          to_string(spec.distribution) + "); use LinearModel for other distributions");
  const VecX s2 = spec.sigma().array().square();
  C_ = J6 * s2.asDiagonal() * J6.transpose();
  C_ = 0.5 * (C_ + C_.transpose()).eval();
  factorize();
}

GaussianModel GaussianModel::from_covariance(const Mat6& covariance) {
  if (!covariance.allFinite()) throw InvalidArgument("GaussianModel::from_covariance: covariance must be finite");
  const double scale = covariance.cwiseAbs().maxCoeff();
  if ((covariance - covariance.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    throw InvalidArgument("GaussianModel::from_covariance: covariance must be symmetric");
  GaussianModel g;
  g.C_ = 0.5 * (covariance + covariance.transpose());
  Mat6 V;
  Vec6 d;
  detail::jacobi_eigen6(g.C_, V, d);
  if (d.minCoeff() < -1e-12 * std::max(scale, d.maxCoeff()))
    throw InvalidArgument("GaussianModel::from_covariance: covariance must be positive semi-definite (smallest "
                          "eigenvalue " + std::to_string(d.minCoeff()) + ")");
  g.factorize();
  return g;
}

void GaussianModel::factorize() {
  Mat6 V;
  Vec6 d;
  detail::jacobi_eigen6(C_, V, d);
  L_ = V * d.cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

void GaussianModel::evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                             unsigned char* ok) const {
  if (count <= 0) return;
  draw_normals_block(6, seed, first, out.leftCols(count));
  for (int j = 0; j < count; ++j) {
    const Vec6 z = out.col(j);
    out.col(j).noalias() = L_ * z;
  }
  std::fill(ok, ok + count, static_cast<unsigned char>(1));
}

FunctionModel::FunctionModel(const ErrorSpec& spec, Function fn)
    : spec_(spec), drawer_(spec), fn_(std::move(fn)) {
  if (!fn_) throw InvalidArgument("FunctionModel: fn must not be empty");
}

void FunctionModel::evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                             unsigned char* ok) const {
  if (count <= 0) return;
  const Eigen::Index m = spec_.size();
  Eigen::Map<MatX> E(scratch(static_cast<std::size_t>(m) * count), m, count);
  drawer_.draw(seed, first, E);
  for (int j = 0; j < count; ++j) ok[j] = fn_(E.col(j).data(), out.col(j).data()) ? 1 : 0;
}

}  // namespace pkmsens
