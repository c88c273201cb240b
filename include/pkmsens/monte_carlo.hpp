#pragma once
/// \file
/// Monte Carlo tolerance analysis (docs/math.md#monte-carlo): options, results, the generic
/// engine run_monte_carlo() over any SampleModel, and monte_carlo() of a machine at a pose.
///
/// Work split and reproducibility. The samples are split into chunks of kChunkSize samples
/// handed to the threads dynamically. Every statistic is accumulated order-free: integer counts
/// (histograms, counts), min/max, and exact sums of the norms and of their squares
/// (detail::ExactSum, from which mean and std are computed), so a given seed gives a
/// bit-identical MonteCarloResult for any thread count and for any split of the samples into
/// runs (MonteCarloOptions::first_sample; pkmsens.MonteCarloResult.merge in Python), and memory
/// does not grow with n (unless samples are kept). Sample i's draws depend only on (seed, i) (random.hpp).
///
/// All bad inputs throw pkmsens::InvalidArgument (see errors.hpp).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <pkmsens/exact_sum.hpp>
#include <pkmsens/machine.hpp>
#include <pkmsens/sample_models.hpp>
#include <pkmsens/tolerance.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens {

/// The error model of the Monte Carlo: the linear map of the tolerance parameters
/// (docs/math.md#tolerance-analysis) or a Newton solve of the exact model per sample
/// (docs/math.md#exact-model).
enum class ErrorModel { linear, exact };
ErrorModel parse_error_model(const std::string& name);  ///< "linear" | "exact"
/// "linear" | "exact".
std::string to_string(ErrorModel model);

/// Options of a Monte Carlo run; the names are those of Machine.monte_carlo in Python.
struct MonteCarloOptions {
  std::uint64_t n = 1000000;  ///< >= 1, <= kMaxSamples
  /// The run evaluates samples [first_sample, first_sample + n) of the seed's stream (<= 2^62):
  /// runs over disjoint ranges merge to the statistics of one run over their union.
  std::uint64_t first_sample = 0;
  std::uint64_t seed = 0;
  /// >= 0, <= kMaxThreads; 0 = the environment variable PKMSENS_NUM_THREADS if set, else the CPUs
  /// in the affinity mask (sched_getaffinity); capped at the number of chunks (results never
  /// depend on it).
  int threads = 0;
  /// Used by monte_carlo() only (run_monte_carlo() takes the model it is given): the linear
  /// or the exact model, and for normal errors on the linear model the exact 6-D Gaussian
  /// shortcut (docs/math.md#gaussian-shortcut) unless gaussian_shortcut is false.
  ErrorModel model = ErrorModel::linear;
  bool gaussian_shortcut = true;
  /// The random stream (ErrorSpec::stream): 0 = the tolerances' (Tolerances::stream), else 1 or 2.
  int stream = 0;
  /// Thresholds of P(|dp| <= position) (mm) and P(|dtheta| <= orientation) (rad).
  /// NaN: no probability asked (p = se = NaN, count_le = 0); else finite and >= 0.
  double position = std::numeric_limits<double>::quiet_NaN();
  double orientation = std::numeric_limits<double>::quiet_NaN();
  int bins = 200;  ///< >= 1, histogram bins on [0, range]
  /// Histogram ranges [0, histogram_range[0]] (mm) and [0, histogram_range[1]] (rad): > 0 and
  /// finite for run_monte_carlo(); monte_carlo() chooses a range <= 0 automatically.
  std::array<double, 2> histogram_range = {0.0, 0.0};
  bool keep_samples = false;  ///< MonteCarloResult::samples = 6 x n
  /// Called about every 100 ms from the calling thread, and once more at the end with
  /// done == total, with the number of samples evaluated so far; returning false cancels:
  /// workers stop before their next block of kEvalBlock samples and MonteCarloResult::cancelled
  /// is set (statistics then cover the samples evaluated). Exceptions it throws reach the caller.
  std::function<bool(std::uint64_t done, std::uint64_t total)> progress;
};

/// The statistics of one norm (|dp| or |dtheta|) over a Monte Carlo run (Python: NormData).
struct NormStats {
  double mean = std::numeric_limits<double>::quiet_NaN();
  double std = std::numeric_limits<double>::quiet_NaN();  ///< sample std (n_ok - 1 denominator)
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t count_le = 0;  ///< samples with norm <= threshold
  double threshold = std::numeric_limits<double>::quiet_NaN();
  double p = std::numeric_limits<double>::quiet_NaN();   ///< P(norm <= threshold) = count_le / n_ok
  double se = std::numeric_limits<double>::quiet_NaN();  ///< sqrt(p (1 - p) / n_ok)
  VecX hist_edges;                                       ///< bins + 1 edges on [0, range]
  VecX hist_density;           ///< bins values: count / (n_ok * width); integrates to the in-range fraction
  std::uint64_t overflow = 0;  ///< samples with norm > range
  std::uint64_t n_ok = 0;      ///< samples in these statistics

  /// Quantile q in [0, 1] (throws otherwise; NaN if n_ok == 0). q = 0 and q = 1 give the exact
  /// min and max. Otherwise from a fine histogram of fine_bins = bins * ceil(16384 / bins) >= 16384
  /// bins on [0, range] with linear interpolation inside a bin, clamped to [min, max]: resolution
  /// range / fine_bins (0.006 % of the range for the default 200 bins). In the overflow region
  /// (norm > range) it interpolates linearly between range and max, which is only coarse: choose
  /// range to cover the quantiles you need.
  double quantile(double q) const;
  /// The fine histogram (the coarse bins are unions of it), stored sparse: the bins with a count,
  /// ascending, and their counts. A run of n samples holds at most n of them, so a result stays
  /// small for short runs (a batch of many poses) and merges exactly.
  std::size_t fine_bins = 0;
  std::vector<std::uint32_t> fine_index;
  std::vector<std::uint64_t> fine_count;
  /// The fine histogram as fine_bins counts.
  std::vector<std::uint64_t> fine_counts() const;
  double range = 0;
  /// Exact sums of the norms and of their squares (each square rounded to double first); mean
  /// and std are computed from them (to within an ulp; the Python layer rounds them correctly).
  detail::ExactSum sum, sum_squares;
  /// The sums are of the norms times 2^-scale_exp (scale_exp = the binary exponent of range: an exact
  /// scaling), so that the squares neither underflow nor overflow at any error scale.
  int scale_exp = 0;
};

/// Statistics of a Monte Carlo run. position / orientation hold the statistics of |dp| and
/// |dtheta|; p_position() etc. are the names of pkmsens.MonteCarloResult in Python.
struct MonteCarloResult {
  std::uint64_t first_sample = 0;             ///< options.first_sample: column j of samples is sample first_sample + j
  std::uint64_t n = 0;                        ///< samples evaluated (= options.n unless cancelled)
  std::uint64_t n_ok = 0;                     ///< samples in the statistics
  std::uint64_t n_failed = 0;                 ///< ok = 0, or an output that is not finite
  std::vector<std::uint64_t> failed_indices;  ///< the lowest 1000 failed (absolute) sample indices, ascending
  NormStats position, orientation;
  /// 6 x options.n if keep_samples (column i = sample i; columns of failed or, after a cancel,
  /// unevaluated samples are NaN), else 0 x 0.
  Mat6X samples;
  bool cancelled = false;
  int threads = 0;  ///< threads actually used
  /// Bytes of working buffers the engine allocated (excluding samples and the result): depends
  /// on threads and bins, never on n.
  std::size_t working_bytes = 0;

  double p_position() const { return position.p; }
  double p_orientation() const { return orientation.p; }
  double se_position() const { return position.se; }
  double se_orientation() const { return orientation.se; }
};

namespace detail {
/// Throws InvalidArgument unless the options are valid (run_monte_carlo calls it).
void validate_monte_carlo_options(const MonteCarloOptions& options);
/// The working memory, in bytes, of `threads` workers with `bins` histogram bins (each worker
/// holds two fine histograms of bins * ceil(16384 / bins) counts, its failure list and, unless
/// keep_samples, a block of outputs): the figure MonteCarloResult::working_bytes reports.
std::size_t monte_carlo_working_bytes(int threads, int bins, bool keep_samples);
/// Throws InvalidArgument when monte_carlo_working_bytes(threads, bins, keep_samples) exceeds
/// kMaxWorkingBytes, saying how much the run needs and what to lower.
void check_monte_carlo_working_memory(int threads, int bins, bool keep_samples);
}  // namespace detail

/// Validates options (and that the model is usable), runs, and returns the statistics.
/// Exceptions thrown inside a worker are rethrown here after all threads stopped.
MonteCarloResult run_monte_carlo(const SampleModel& model, const MonteCarloOptions& options);

constexpr int kChunkSize = 8192;  ///< samples per work unit (fixed, independent of threads)
constexpr int kEvalBlock = 256;   ///< samples per model.evaluate() call inside a chunk
constexpr std::size_t kMaxFailedIndices = 1000;
constexpr std::uint64_t kMaxSamples = std::uint64_t(1) << 53;  ///< n is exact as a double up to here
constexpr std::uint64_t kMaxFirstSample = std::uint64_t(1) << 62;
constexpr int kMaxThreads = 4096;  ///< the largest MonteCarloOptions::threads
/// The cap on a run's working memory (threads x per-thread histograms, not counting kept samples,
/// whose size n x 48 bytes the caller chooses): 4 GiB. A run (or a batch of runs on its threads)
/// that would need more is refused with InvalidArgument before anything is allocated.
constexpr std::size_t kMaxWorkingBytes = std::size_t(1) << 32;

/// Monte Carlo at p. options.histogram_range entries <= 0 choose the histogram range
/// automatically (the exact worst case for bounded distributions; for normal ones a closed-form
/// bound sqrt(lambda_max q_k) on the 1 - 1e-6 quantile of the linear model, at most 13 % above it;
/// 25 % more for the exact model). The exact model's Newton starts from the linear prediction. Linear + normal uses the
/// exact 6-D Gaussian shortcut unless options.gaussian_shortcut is false. The exact model needs raw parameters; samples
/// whose Newton solve fails are counted in n_failed and listed in failed_indices.
MonteCarloResult monte_carlo(const Machine& machine, const Vec3& p, const Tolerances& tolerances,
                             MonteCarloOptions options);

/// The Monte Carlo at every pose of a batch, result k for poses[k], each the same as
/// monte_carlo(machine, poses[k], tolerances, options) (same seed, same samples, same bits). The
/// set-up is shared (the options and tolerances are checked once) and, for short runs (n <=
/// kChunkSize: one work unit each), the poses rather than the samples are spread over the
/// threads. options.progress, if set, is called from the calling thread with the samples done
/// over the whole batch (n * poses.size() in all); on cancel the poses not run are returned with
/// n = 0 and cancelled = true. An exception at a pose (unreachable, singular) is rethrown, as
/// InvalidArgument-derived errors with the index of the pose ("p[k]: ...").
std::vector<MonteCarloResult> monte_carlo(const Machine& machine, const std::vector<Vec3>& poses,
                                          const Tolerances& tolerances, MonteCarloOptions options);

/// The same batch, each result handed over as soon as its pose is done: sink(k, result) for
/// poses[k], one call at a time (never concurrently, from whichever thread ran the pose), in no
/// particular order; a pose not run (cancelled) is not passed. A batch whose results are
/// consumed as they come (converted, reduced to a map) then needs no memory for all of them.
/// An exception thrown by sink stops the batch and is rethrown.
using MonteCarloSink = std::function<void(std::size_t k, MonteCarloResult&& result)>;
/// The batch with each result handed to sink as its pose is done (see MonteCarloSink).
void monte_carlo(const Machine& machine, const std::vector<Vec3>& poses, const Tolerances& tolerances,
                 MonteCarloOptions options, const MonteCarloSink& sink);

/// The same two batches with the poses as the rows of an N x 3 matrix (result k for row k): a
/// PoseRows, or any other N x 3 matrix (row-major, a block, a map of a buffer) as PoseBatch(m).
std::vector<MonteCarloResult> monte_carlo(const Machine& machine, const PoseBatch& poses, const Tolerances& tolerances,
                                          MonteCarloOptions options);
/// The batch of the rows of an N x 3 matrix, each result handed to sink as its pose is done.
void monte_carlo(const Machine& machine, const PoseBatch& poses, const Tolerances& tolerances,
                 MonteCarloOptions options, const MonteCarloSink& sink);
/// The batch of the rows of a PoseRows matrix (result k for row k).
inline std::vector<MonteCarloResult> monte_carlo(const Machine& machine, const PoseRows& poses,
                                                 const Tolerances& tolerances, MonteCarloOptions options) {
  return monte_carlo(machine, PoseBatch(poses), tolerances, std::move(options));
}
/// The batch of the rows of a PoseRows matrix, each result handed to sink as its pose is done.
inline void monte_carlo(const Machine& machine, const PoseRows& poses, const Tolerances& tolerances,
                        MonteCarloOptions options, const MonteCarloSink& sink) {
  monte_carlo(machine, PoseBatch(poses), tolerances, std::move(options), sink);
}

}  // namespace pkmsens
