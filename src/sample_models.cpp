// The ready-made sample models of the Monte Carlo (sample_models.hpp).
#include <pkmsens/sample_models.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "detail/linear_algebra.hpp"
#include "detail/random.hpp"
#include "detail/simd.hpp"
#include <pkmsens/errors.hpp>

namespace pkmsens {

namespace {

void check_jacobian(const Mat6X& J6, const ErrorSpec& spec, const char* who) {
  spec.validate();
  if (J6.cols() != spec.size())
    throw InvalidArgument(std::string(who) + ": J6 has " + std::to_string(J6.cols()) + " columns but the spec has " +
                          std::to_string(spec.size()) + " tolerances; they must match");
  if (!J6.allFinite()) throw InvalidArgument(std::string(who) + ": J6 must be finite");
}

// Per-thread scratch buffer for raw errors (m x count), reused across calls.
double* scratch(std::size_t size) {
  thread_local std::vector<double> buf;
  if (buf.size() < size) buf.resize(size);
  return buf.data();
}

// out = J E by the fixed-order product (detail::linear6_simd), for evaluate().
void product(const double* J, int m, const double* E, std::size_t ld, int count, Eigen::Ref<Mat6X> out) {
  const std::size_t n = static_cast<std::size_t>(count);
  if (out.outerStride() == 6) {
    detail::linear6_simd(J, m, E, ld, n, out.data());
    return;
  }
  Mat6X tmp(6, count);
  detail::linear6_simd(J, m, E, ld, n, tmp.data());
  out.leftCols(count) = tmp;
}

// evaluate_norms of a linear model: the norms of J E (and out = J E when out is not null).
bool product_norms(const double* J, int m, const double* E, std::size_t ld, int count, double* out, unsigned char* ok,
                   double* a, double* o) {
  detail::linear6_norms_simd(J, m, E, ld, static_cast<std::size_t>(count), out, a, o);
  std::fill(ok, ok + count, static_cast<unsigned char>(1));
  return true;
}

}  // namespace

// ---------------- models ----------------

LinearModel::LinearModel(const Mat6X& J6, const ErrorSpec& spec) : J6_(J6), spec_(spec), drawer_(spec) {
  check_jacobian(J6_, spec_, "LinearModel");
}

// The raw errors of samples [first, first + count), parameter-major (row stride *ld).
const double* LinearModel::draw(std::uint64_t seed, std::uint64_t first, int count, std::size_t* ld) const {
  const Eigen::Index m = J6_.cols();
  // Row stride padded off powers of two (rows 2 KB apart would share a few L1 sets).
  *ld = static_cast<std::size_t>(count) + 12;
  double* E = scratch(static_cast<std::size_t>(m) * *ld);
  drawer_.draw_strided(seed, first, count, E, 1, static_cast<Eigen::Index>(*ld));
  return E;
}

void LinearModel::evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                           unsigned char* ok) const {
  if (count <= 0) return;
  // Parameter-major draws and a fixed-order product (detail::linear6_simd): the output of a
  // sample does not depend on the block it is evaluated in (runs split anywhere merge exactly).
  std::size_t ld;
  const double* E = draw(seed, first, count, &ld);
  product(J6_.data(), static_cast<int>(J6_.cols()), E, ld, count, out);
  std::fill(ok, ok + count, static_cast<unsigned char>(1));
}

bool LinearModel::evaluate_norms(std::uint64_t seed, std::uint64_t first, int count, double* out, unsigned char* ok,
                                 double* a, double* o) const {
  if (count <= 0) return true;
  std::size_t ld;
  const double* E = draw(seed, first, count, &ld);
  return product_norms(J6_.data(), static_cast<int>(J6_.cols()), E, ld, count, out, ok, a, o);
}

GaussianModel::GaussianModel(const Mat6X& J6, const ErrorSpec& spec) : stream_(spec.stream) {
  check_jacobian(J6, spec, "GaussianModel");
  if (spec.distribution != Distribution::normal)
    throw InvalidArgument("GaussianModel: the spec distribution must be normal (got " + to_string(spec.distribution) +
                          "); use LinearModel for other distributions");
  // C = J6 S J6^T = 4^k C1 with C1 = (Js 2^-k)(Js 2^-k)^T, Js = J6 diag(sigma) and 2^k the
  // binary magnitude of Js: C1 neither underflows nor overflows for errors of any scale, and
  // the power-of-two scaling is exact.
  const Mat6X Js = J6 * spec.sigma().asDiagonal();
  const double m = Js.cwiseAbs().maxCoeff();
  const int k = m > 0 ? std::ilogb(m) : 0;
  const Mat6X Ju = Js * std::ldexp(1.0, -k);
  Mat6 C1 = Ju * Ju.transpose();
  C1 = 0.5 * (C1 + C1.transpose()).eval();
  C_ = std::ldexp(1.0, 2 * k) * C1;
  factorize(C1, k);
}

GaussianModel GaussianModel::from_covariance(const Mat6& covariance, int stream) {
  check_stream(stream, "GaussianModel::from_covariance: stream");
  if (!covariance.allFinite()) throw InvalidArgument("GaussianModel::from_covariance: covariance must be finite");
  const double scale = covariance.cwiseAbs().maxCoeff();
  if ((covariance - covariance.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    throw InvalidArgument("GaussianModel::from_covariance: covariance must be symmetric");
  GaussianModel g;
  g.stream_ = stream;
  g.C_ = 0.5 * (covariance + covariance.transpose());
  const int k = scale > 0 ? std::ilogb(scale) / 2 : 0;  // C = 4^k C1, C1 of order 1
  const Mat6 C1 = std::ldexp(1.0, -2 * k) * g.C_;
  Mat6 V;
  Vec6 d;
  detail::jacobi_eigen6(C1, V, d);
  if (d.minCoeff() < -1e-12 * std::max(C1.cwiseAbs().maxCoeff(), d.maxCoeff()))
    throw InvalidArgument(
        "GaussianModel::from_covariance: covariance must be positive semi-definite (smallest "
        "eigenvalue " +
        std::to_string(std::ldexp(d.minCoeff(), 2 * k)) + ")");
  g.factorize(C1, k);
  return g;
}

void GaussianModel::factorize(const Mat6& C1, int k) {
  Mat6 V;
  Vec6 d;
  detail::jacobi_eigen6(C1, V, d);
  L_ = std::ldexp(1.0, k) * (V * d.cwiseMax(0.0).cwiseSqrt().asDiagonal());
}

// The 6 standard normals of samples [first, first + count), parameter-major (row stride *ld).
const double* GaussianModel::draw(std::uint64_t seed, std::uint64_t first, int count, std::size_t* ld) const {
  *ld = static_cast<std::size_t>(count) + 12;
  double* Z = scratch(6 * *ld);
  detail::draw_normals_rows(6, seed, first, count, Z, *ld, stream_);
  return Z;
}

void GaussianModel::evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                             unsigned char* ok) const {
  if (count <= 0) return;
  // The 6 normals of each sample parameter-major, then out = L z by the fixed-order product.
  std::size_t ld;
  const double* Z = draw(seed, first, count, &ld);
  product(L_.data(), 6, Z, ld, count, out);
  std::fill(ok, ok + count, static_cast<unsigned char>(1));
}

bool GaussianModel::evaluate_norms(std::uint64_t seed, std::uint64_t first, int count, double* out, unsigned char* ok,
                                   double* a, double* o) const {
  if (count <= 0) return true;
  std::size_t ld;
  const double* Z = draw(seed, first, count, &ld);
  return product_norms(L_.data(), 6, Z, ld, count, out, ok, a, o);
}

FunctionModel::FunctionModel(const ErrorSpec& spec, Function fn) : spec_(spec), drawer_(spec), fn_(std::move(fn)) {
  if (!fn_) throw InvalidArgument("FunctionModel: fn must not be empty");
}

void FunctionModel::evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                             unsigned char* ok) const {
  if (count <= 0) return;
  const Eigen::Index m = spec_.size();
  Eigen::Map<MatX> E(scratch(static_cast<std::size_t>(m) * count), m, count);
  drawer_.draw(seed, first, E);
  // The outputs start as NaN: a failed (or partly written) sample never leaves stale values.
  out.leftCols(count).setConstant(std::numeric_limits<double>::quiet_NaN());
  for (int j = 0; j < count; ++j) ok[j] = fn_(E.col(j).data(), out.col(j).data()) ? 1 : 0;
}

}  // namespace pkmsens
