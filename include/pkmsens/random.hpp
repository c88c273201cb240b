#pragma once
/// \file
/// Random draws of raw errors for the Monte Carlo (docs/math.md#monte-carlo): the distributions,
/// the per-parameter error specification and the counter-based draws.
///
/// Reproducibility. Every random number of sample i comes from a counter-based generator whose
/// counter holds i, so sample i is the same whichever thread draws it and wherever it sits in a
/// block. Two streams (ErrorSpec::stream):
///   1 (the default, kept bit for bit so that every seed reproduces its old results): Philox4x64-10
///     with key (seed, stream tag), counter (i, draw number, purpose, attempt), normals by
///     Box-Muller (docs/math.md#monte-carlo);
///   2 (faster): Philox4x32-10 with key seed, counter (i, draw number, purpose | attempt), every
///     64 bits of its output one normal by a 1024-layer ziggurat, or one uniform
///     (docs/math.md#random-stream-2).
///
/// All bad inputs throw pkmsens::InvalidArgument (see errors.hpp).
#include <cstdint>
#include <string>

#include <pkmsens/types.hpp>

namespace pkmsens {

enum class Distribution { normal, uniform, truncnormal };

/// "normal" | "uniform" | "truncnormal"; anything else throws InvalidArgument.
Distribution parse_distribution(const std::string& name);
/// Inverse of parse_distribution.
std::string to_string(Distribution distribution);

/// Per-parameter tolerances t_k and the distribution of the raw errors:
///   normal:      e_k = (t_k / k_sigma) z, z standard normal;
///   uniform:     e_k uniform on [-t_k, t_k];
///   truncnormal: normal with sigma_k = t_k / k_sigma, conditioned on |e_k| <= t_k (exact:
///                rejection from the sample's own Philox stream; normal proposals when
///                k_sigma >= sqrt(pi/2), uniform proposals with exp(-x^2/2) acceptance below,
///                so the acceptance rate is always >= 0.79).
struct ErrorSpec {
  VecX tolerance;  ///< t_k >= 0, finite; size m >= 1
  Distribution distribution = Distribution::normal;
  double k_sigma = 3.0;   ///< > 0, finite
  int stream = 1;         ///< the random stream: 1 or 2 (see above)
  void validate() const;  ///< throws InvalidArgument
  Eigen::Index size() const { return tolerance.size(); }
  /// sigma_k = t_k / k_sigma (the standard deviation of the untruncated normal).
  VecX sigma() const;
};

/// Raw errors of sample `sample_index` (out: m = spec.size() values). Identical, bit for bit,
/// to column j of draw_errors_block(spec, seed, sample_index - j, E).
void draw_errors(const ErrorSpec& spec, std::uint64_t seed, std::uint64_t sample_index, double* out);
/// Raw errors of samples [first, first + E.cols()) into E (m x count, one column per sample).
/// The hot path: vectorised Philox and normals (stream 1: Box-Muller with its own log/sin/cos
/// kernels; stream 2: the ziggurat).
void draw_errors_block(const ErrorSpec& spec, std::uint64_t seed, std::uint64_t first, Eigen::Ref<MatX> E);
/// k standard normals per sample (k = Z.rows() >= 1) for samples [first, first + Z.cols()).
/// Row r of sample i is the same number as draw_errors() gives for parameter r of a normal spec
/// with sigma = 1 (so the streams are shared: z_r(i) depends only on (seed, i, r)).
/// stream: 1 or 2 (as ErrorSpec::stream).
void draw_normals_block(int k, std::uint64_t seed, std::uint64_t first, Eigen::Ref<MatX> Z, int stream = 1);

/// Throws InvalidArgument unless stream is 1 or 2 (`what` names the argument).
void check_stream(int stream, const char* what = "stream");

namespace detail {
/// Precomputed drawer for one spec (validated at construction); the models keep one.
class ErrorDrawer {
 public:
  explicit ErrorDrawer(const ErrorSpec& spec);  ///< throws InvalidArgument
  int size() const { return static_cast<int>(scale_.size()); }
  /// E: size() x count, column j = sample first + j.
  void draw(std::uint64_t seed, std::uint64_t first, Eigen::Ref<MatX> E) const;
  /// The same numbers, value (parameter r, sample j) at base[j * sj + r * sr].
  void draw_strided(std::uint64_t seed, std::uint64_t first, Eigen::Index count, double* base, Eigen::Index sj,
                    Eigen::Index sr) const;

 private:
  Distribution dist_;
  double a_;    ///< k_sigma (truncation point in standard units)
  int stream_;  ///< 1 or 2
  VecX scale_;  ///< sigma_k (normal, truncnormal) or t_k (uniform)
};
}  // namespace detail

}  // namespace pkmsens
