#pragma once
// Generic, machine-independent Monte Carlo engine for tolerance analysis (SPEC section 4).
//
// A sample i (0 <= i < n) is a vector e of m raw errors drawn from an ErrorSpec; a SampleModel
// maps a block of samples to 6 outputs each (position error dp in mm, orientation error vector
// in rad). run_monte_carlo() draws, maps and streams statistics of |dp| and |dtheta| in parallel.
//
// Reproducibility. Every random number of sample i comes from the counter-based generator
// Philox4x64-10 with key (seed, stream tag) and counter (i, draw number, purpose, attempt), so
// sample i is the same whichever thread draws it and wherever it sits in a block. The work is
// split into chunks of kChunkSize samples handed to the threads dynamically. Every statistic
// is accumulated order-free: integer counts (histograms, counts), min/max, and exact sums of
// the norms and of their squares (detail::ExactSum, from which mean and std are computed), so
// a given seed gives a bit-identical McResult for any thread count and for any split of the
// samples into runs (McOptions::first_sample, merge_results), and memory does not grow with n
// (unless samples are kept).
//
// All bad inputs throw pkmsens::InvalidArgument (see errors.hpp).
#include <Eigen/Dense>

#include "pkmsens/detail/exact_sum.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace pkmsens {

enum class Distribution { normal, uniform, truncnormal };

// "normal" | "uniform" | "truncnormal"; anything else throws InvalidArgument.
Distribution parse_distribution(const std::string& name);
// Inverse of parse_distribution.
std::string to_string(Distribution distribution);

// Per-parameter tolerances t_k and the distribution of the raw errors:
//   normal:      e_k = (t_k / k_sigma) z, z standard normal;
//   uniform:     e_k uniform on [-t_k, t_k];
//   truncnormal: normal with sigma_k = t_k / k_sigma, conditioned on |e_k| <= t_k (exact:
//                rejection from the sample's own Philox stream; normal proposals when
//                k_sigma >= sqrt(pi/2), uniform proposals with exp(-x^2/2) acceptance below,
//                so the acceptance rate is always >= 0.79).
struct ErrorSpec {
  Eigen::VectorXd tolerance;  // t_k >= 0, finite; size m >= 1
  Distribution distribution = Distribution::normal;
  double k_sigma = 3.0;  // > 0, finite
  void validate() const;  // throws InvalidArgument
  Eigen::Index size() const { return tolerance.size(); }
  // sigma_k = t_k / k_sigma (the standard deviation of the untruncated normal).
  Eigen::VectorXd sigma() const;
};

// Raw errors of sample `sample_index` (out: m = spec.size() values). Identical, bit for bit,
// to column j of draw_errors_block(spec, seed, sample_index - j, E).
void draw_errors(const ErrorSpec& spec, std::uint64_t seed, std::uint64_t sample_index, double* out);
// Raw errors of samples [first, first + E.cols()) into E (m x count, one column per sample).
// The hot path: Philox4x64 + a vectorised Box-Muller (own log/sin/cos kernels, < 1 ulp-ish).
void draw_errors_block(const ErrorSpec& spec, std::uint64_t seed, std::uint64_t first,
                       Eigen::Ref<Eigen::MatrixXd> E);
// k standard normals per sample (k = Z.rows() >= 1) for samples [first, first + Z.cols()).
// Row r of sample i is the same number as draw_errors() gives for parameter r of a normal spec
// with sigma = 1 (so the streams are shared: z_r(i) depends only on (seed, i, r)).
void draw_normals_block(int k, std::uint64_t seed, std::uint64_t first, Eigen::Ref<Eigen::MatrixXd> Z);

namespace detail {
// Precomputed drawer for one spec (validated at construction); the models keep one.
class ErrorDrawer {
 public:
  explicit ErrorDrawer(const ErrorSpec& spec);  // throws InvalidArgument
  int size() const { return static_cast<int>(scale_.size()); }
  // E: size() x count, column j = sample first + j.
  void draw(std::uint64_t seed, std::uint64_t first, Eigen::Ref<Eigen::MatrixXd> E) const;
  // The same numbers, value (parameter r, sample j) at base[j * sj + r * sr].
  void draw_strided(std::uint64_t seed, std::uint64_t first, Eigen::Index count, double* base, Eigen::Index sj,
                    Eigen::Index sr) const;

 private:
  Distribution dist_;
  double a_;               // k_sigma (truncation point in standard units)
  Eigen::VectorXd scale_;  // sigma_k (normal, truncnormal) or t_k (uniform)
};
}  // namespace detail

using Output6 = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// A model evaluates a block of samples [first, first + count): writes out (6 x count; rows
// 0-2 = dp in mm, rows 3-5 = orientation error vector in rad) and ok[j] = 1 if sample first+j
// succeeded, 0 if it failed (e.g. Newton did not converge; it is then excluded from the
// statistics and counted). evaluate() is called from several threads at once and must give
// results that depend only on (seed, sample index). It may throw; the exception reaches the
// caller of run_monte_carlo().
class SampleModel {
 public:
  virtual ~SampleModel() = default;
  virtual void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Output6> out,
                        unsigned char* ok) const = 0;
};

// Linear model: draws the raw errors e from spec, out = J6 * e (block GEMM).
class LinearModel : public SampleModel {
 public:
  // J6: 6 x m, finite; spec.size() == m.
  LinearModel(const Eigen::Matrix<double, 6, Eigen::Dynamic>& J6, const ErrorSpec& spec);
  void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Output6> out,
                unsigned char* ok) const override;
  const Eigen::Matrix<double, 6, Eigen::Dynamic>& jacobian() const { return J6_; }
  const ErrorSpec& spec() const { return spec_; }

 private:
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6_;
  ErrorSpec spec_;
  detail::ErrorDrawer drawer_;
};

// 6-D Gaussian shortcut for a normal spec on the linear model: out = L z, z = 6 standard
// normals (draw_normals_block), L L^T = C = J6 S J6^T, S = diag(sigma_k^2). L = V sqrt(max(D,0))
// from the eigen-decomposition C = V D V^T, so a singular (rank-deficient) C works.
class GaussianModel : public SampleModel {
 public:
  // spec.distribution must be normal; J6: 6 x m finite, m == spec.size().
  GaussianModel(const Eigen::Matrix<double, 6, Eigen::Dynamic>& J6, const ErrorSpec& spec);
  // From a covariance directly: symmetric (to 1e-12 relative), finite, positive semi-definite
  // (eigenvalues >= -1e-12 * largest).
  static GaussianModel from_covariance(const Eigen::Matrix<double, 6, 6>& covariance);
  void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Output6> out,
                unsigned char* ok) const override;
  const Eigen::Matrix<double, 6, 6>& covariance() const { return C_; }
  const Eigen::Matrix<double, 6, 6>& factor() const { return L_; }

 private:
  GaussianModel() = default;
  void factorize();
  Eigen::Matrix<double, 6, 6> C_, L_;
};

// Draws the raw errors, then calls fn(e, out6) per sample; fn returns false for a failed
// sample. fn must be callable from several threads at once. Exceptions thrown by fn propagate.
class FunctionModel : public SampleModel {
 public:
  using Function = std::function<bool(const double* e, double* out6)>;
  FunctionModel(const ErrorSpec& spec, Function fn);
  void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Output6> out,
                unsigned char* ok) const override;
  const ErrorSpec& spec() const { return spec_; }

 private:
  ErrorSpec spec_;
  detail::ErrorDrawer drawer_;
  Function fn_;
};

struct McOptions {
  std::uint64_t n = 1000000;  // >= 1
  // The run evaluates samples [first_sample, first_sample + n) of the seed's stream (<= 2^62):
  // runs over disjoint ranges merge (merge_results) to the statistics of one run over their union.
  std::uint64_t first_sample = 0;
  std::uint64_t seed = 0;
  int threads = 0;  // >= 0; 0 = PKMSENS_NUM_THREADS if set, else the CPUs in the affinity mask; capped at the number of chunks (results never depend on it)
  // NaN: no probability asked (p = se = NaN, count_le = 0); else finite and >= 0.
  double position_threshold = std::numeric_limits<double>::quiet_NaN();
  double orientation_threshold = std::numeric_limits<double>::quiet_NaN();
  int bins = 200;                 // >= 1, histogram bins on [0, range]
  double position_range = 0;      // > 0 and finite: histogram range [0, position_range] (mm)
  double orientation_range = 0;   // > 0 and finite: histogram range [0, orientation_range] (rad)
  bool keep_samples = false;      // McResult::samples = 6 x n
  // Called about every 100 ms from the calling thread, and once more at the end with
  // done == total, with the number of samples evaluated so far; returning false cancels:
  // workers stop before their next block of kEvalBlock samples and McResult::cancelled is set
  // (statistics then cover the samples evaluated). Exceptions it throws reach the caller.
  std::function<bool(std::uint64_t done, std::uint64_t total)> progress;
};

struct NormStats {
  double mean = std::numeric_limits<double>::quiet_NaN();
  double std = std::numeric_limits<double>::quiet_NaN();  // sample std (n_ok - 1 denominator)
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t count_le = 0;  // samples with norm <= threshold
  double threshold = std::numeric_limits<double>::quiet_NaN();
  double p = std::numeric_limits<double>::quiet_NaN();   // P(norm <= threshold) = count_le / n_ok
  double se = std::numeric_limits<double>::quiet_NaN();  // sqrt(p (1 - p) / n_ok)
  Eigen::VectorXd hist_edges;    // bins + 1 edges on [0, range]
  Eigen::VectorXd hist_density;  // bins values: count / (n_ok * width); integrates to the in-range fraction
  std::uint64_t overflow = 0;    // samples with norm > range
  std::uint64_t n_ok = 0;        // samples in these statistics

  // Quantile q in [0, 1] (throws otherwise; NaN if n_ok == 0). q = 0 and q = 1 give the exact
  // min and max. Otherwise from a fine histogram of fine_counts.size() = bins * ceil(16384 /
  // bins) >= 16384 bins on [0, range] with linear interpolation inside a bin, clamped to
  // [min, max]: resolution range / fine_counts.size() (0.006 % of the range for the default
  // 200 bins). In the overflow region (norm > range) it interpolates linearly between range and
  // max, which is only coarse: choose range to cover the quantiles you need.
  double quantile(double q) const;
  std::vector<std::uint64_t> fine_counts;  // the fine histogram (the coarse bins are unions of it)
  double range = 0;
  // Exact sums of the norms and of their squares (each square rounded to double first); mean
  // and std are computed from them (to within an ulp; the Python layer rounds them correctly).
  detail::ExactSum sum, sum_squares;
};

struct McResult {
  std::uint64_t first_sample = 0;  // options.first_sample: column j of samples is sample first_sample + j
  std::uint64_t n = 0;         // samples evaluated (= options.n unless cancelled)
  std::uint64_t n_ok = 0;      // samples in the statistics
  std::uint64_t n_failed = 0;  // ok = 0, or an output that is not finite
  std::vector<std::uint64_t> failed_indices;  // the lowest 1000 failed (absolute) sample indices, ascending
  NormStats position, orientation;
  // 6 x options.n if keep_samples (column i = sample i; columns of failed or, after a cancel,
  // unevaluated samples are NaN), else 0 x 0.
  Eigen::Matrix<double, 6, Eigen::Dynamic> samples;
  bool cancelled = false;
  int threads = 0;  // threads actually used
  // Bytes of working buffers the engine allocated (excluding samples and the result): depends
  // on threads and bins, never on n.
  std::size_t working_bytes = 0;
};

// Validates options (and that the model is usable), runs, and returns the statistics.
// Exceptions thrown inside a worker are rethrown here after all threads stopped.
McResult run_monte_carlo(const SampleModel& model, const McOptions& options);

constexpr int kChunkSize = 8192;        // samples per work unit (fixed, independent of threads)
constexpr int kEvalBlock = 256;         // samples per model.evaluate() call inside a chunk
constexpr std::size_t kMaxFailedIndices = 1000;
constexpr std::uint64_t kMaxSamples = std::uint64_t(1) << 53;  // n is exact as a double up to here
constexpr std::uint64_t kMaxFirstSample = std::uint64_t(1) << 62;

namespace detail {
// Philox4x64-10 key words and counter layout used by all draws.
constexpr std::uint64_t kStreamTag = 0x706b6d73656e7331ULL;  // "pkmsens1"
void philox_block(std::uint64_t seed, std::uint64_t c0, std::uint64_t c1, std::uint64_t c2, std::uint64_t c3,
                std::uint64_t out[4]);
// Box-Muller on n pairs of 64-bit words: z0[p] = r cos(theta), z1[p] = r sin(theta), with
// r = sqrt(-2 ln u(a[p])), u in (0, 1] with ~64-bit resolution near 0, theta from b[p].
// Vectorised (SIMD lanes compute identically, so the result of pair p depends only on a[p], b[p]).
void box_muller(const std::uint64_t* a, const std::uint64_t* b, double* z0, double* z1, std::size_t n);
// The scalar kernels used above (exposed for tests): natural log of x in (0, inf) normal
// numbers; sin and cos of x in [-pi/4, pi/4].
double log_kernel(double x);
void sincos_kernel(double x, double* s, double* c);
// Uniforms from the top 52 bits of one 64-bit word, exact, open at both ends, symmetric:
// u01 = (k + 1/2) 2^-52 in (0, 1); uneg11 = (2k + 1 - 2^52) 2^-52 in (-1, 1).
inline double u01(std::uint64_t w) { return (static_cast<double>(w >> 12) + 0.5) * 0x1p-52; }
inline double uneg11(std::uint64_t w) {
  return (static_cast<double>(w >> 12) * 2.0 + 1.0 - 0x1p52) * 0x1p-52;
}
}  // namespace detail

}  // namespace pkmsens
