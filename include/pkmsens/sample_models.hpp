#pragma once
/// \file
/// Sample models of the Monte Carlo (docs/math.md#monte-carlo): a model maps a block of samples
/// (drawn from their indices, see random.hpp) to 6 outputs each, position error dp (mm) and
/// orientation error vector (rad). Ready-made: the linear model, the 6-D Gaussian shortcut
/// (docs/math.md#gaussian-shortcut) and a model around any function (e.g. the exact model).
///
/// All bad inputs throw pkmsens::InvalidArgument (see errors.hpp).
#include <cstddef>
#include <cstdint>
#include <functional>

#include <pkmsens/random.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens {

/// A model evaluates a block of samples [first, first + count): writes out (6 x count; rows
/// 0-2 = dp in mm, rows 3-5 = orientation error vector in rad) and ok[j] = 1 if sample first+j
/// succeeded, 0 if it failed (e.g. Newton did not converge; it is then excluded from the
/// statistics and counted). evaluate() is called from several threads at once and must give
/// results that depend only on (seed, sample index). It may throw; the exception reaches the
/// caller of run_monte_carlo().
class SampleModel {
 public:
  virtual ~SampleModel() = default;
  virtual void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                        unsigned char* ok) const = 0;
  /// Optional, for speed: the samples' norms a[j] = |dp| and o[j] = |dtheta| (count each, as the
  /// engine computes them: detail::norm3) and ok, and the outputs too when out is not null
  /// (6 x count, column-major, contiguous). Returns false, without doing anything, when the model
  /// does not provide it (the default); the linear models do, and skip the outputs the engine
  /// does not keep.
  virtual bool evaluate_norms(std::uint64_t seed, std::uint64_t first, int count, double* out, unsigned char* ok,
                              double* a, double* o) const {
    (void)seed, (void)first, (void)count, (void)out, (void)ok, (void)a, (void)o;
    return false;
  }
};

/// Linear model: draws the raw errors e from spec, out = J6 * e (block GEMM).
class LinearModel : public SampleModel {
 public:
  /// J6: 6 x m, finite; spec.size() == m.
  LinearModel(const Mat6X& J6, const ErrorSpec& spec);
  void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                unsigned char* ok) const override;
  bool evaluate_norms(std::uint64_t seed, std::uint64_t first, int count, double* out, unsigned char* ok, double* a,
                      double* o) const override;
  const Mat6X& jacobian() const { return J6_; }
  const ErrorSpec& spec() const { return spec_; }

 private:
  const double* draw(std::uint64_t seed, std::uint64_t first, int count, std::size_t* ld) const;
  Mat6X J6_;
  ErrorSpec spec_;
  detail::ErrorDrawer drawer_;
};

/// 6-D Gaussian shortcut for a normal spec on the linear model: out = L z, z = 6 standard
/// normals (draw_normals_block), L L^T = C = J6 S J6^T, S = diag(sigma_k^2). L = V sqrt(max(D,0))
/// from the eigen-decomposition C = V D V^T, so a singular (rank-deficient) C works.
class GaussianModel : public SampleModel {
 public:
  /// spec.distribution must be normal; J6: 6 x m finite, m == spec.size().
  GaussianModel(const Mat6X& J6, const ErrorSpec& spec);
  /// From a covariance directly: symmetric (to 1e-12 relative), finite, positive semi-definite
  /// (eigenvalues >= -1e-12 * largest); stream: the random stream, 1 or 2 (ErrorSpec::stream).
  static GaussianModel from_covariance(const Mat6& covariance, int stream = 1);
  void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                unsigned char* ok) const override;
  bool evaluate_norms(std::uint64_t seed, std::uint64_t first, int count, double* out, unsigned char* ok, double* a,
                      double* o) const override;
  const Mat6& covariance() const { return C_; }
  const Mat6& factor() const { return L_; }
  int stream() const { return stream_; }

 private:
  GaussianModel() = default;
  const double* draw(std::uint64_t seed, std::uint64_t first, int count, std::size_t* ld) const;
  /// L_ = 2^k V sqrt(max(D, 0)) from C1 = V D V^T, where the covariance is 4^k C1.
  void factorize(const Mat6& C1, int k);
  Mat6 C_, L_;
  int stream_ = 1;
};

/// Draws the raw errors, then calls fn(e, out6) per sample; fn returns false for a failed
/// sample. fn must be callable from several threads at once. Exceptions thrown by fn propagate.
class FunctionModel : public SampleModel {
 public:
  using Function = std::function<bool(const double* e, double* out6)>;
  FunctionModel(const ErrorSpec& spec, Function fn);
  void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                unsigned char* ok) const override;
  const ErrorSpec& spec() const { return spec_; }

 private:
  ErrorSpec spec_;
  detail::ErrorDrawer drawer_;
  Function fn_;
};

}  // namespace pkmsens
