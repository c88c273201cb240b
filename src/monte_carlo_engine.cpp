// Monte Carlo engine (monte_carlo.hpp): the parallel, reproducible, streaming driver.
//
// Work split: the n samples [first_sample, first_sample + n) -> chunks of kChunkSize, claimed
// dynamically by the worker threads through an atomic counter; inside a chunk the model is
// called on blocks of kEvalBlock samples. Per thread, every accumulator is order-free: integer
// counts (fine histograms, overflow, count_le), min/max, the lowest failed indices, and exact
// sums of the norms and of their squares (detail::ExactSum), merged after the join. So the
// result is bit-identical for any thread count and any split of the samples into runs, and
// memory is flat in n. With one thread the calling thread does the work (no thread start) and
// calls progress() itself; otherwise it sleeps on a condition variable and calls progress()
// about every 100 ms; cancel and worker exceptions set a stop flag checked before every block.
#include <pkmsens/monte_carlo.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <condition_variable>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <pkmsens/exact_sum.hpp>
#include "detail/threads.hpp"
#include "detail/linear_algebra.hpp"
#include "detail/simd.hpp"
#include <pkmsens/errors.hpp>

namespace pkmsens {

namespace {
const double kNaN = std::numeric_limits<double>::quiet_NaN();

// mean = S1 / n and the sample std sqrt((S2 - S1^2 / n) / (n - 1)) (NaN for n < 2) from exact
// sums S1 of n values and S2 of their squares, in quadruple (or extended) precision from the
// top 128 bits of each sum: within an ulp of the correctly rounded values (the Python layer
// computes those from the exact digits).
void mean_std_of_sums(const detail::ExactSum& s1, const detail::ExactSum& s2, std::uint64_t n, double* mean,
                      double* std_dev) {
#if defined(__SIZEOF_FLOAT128__) && !defined(__clang__)
  using Q = __float128;
#else
  using Q = long double;
#endif
  auto to_q = [](const detail::ExactSum& s) {
    const std::vector<std::uint32_t> d = s.digits();
    int top = detail::ExactSum::kLimbs - 1;
    while (top > 0 && d[top] == 0) --top;
    const int base = top >= 3 ? top - 3 : 0;
    Q v = 0;
    for (int i = top; i >= base; --i) v = v * Q(4294967296.0) + Q(d[i]);
    // times 2^(32 base - 1074), in exact power-of-two steps
    int e = 32 * base - 1074;
    while (e > 0) {
      const int k = e > 60 ? 60 : e;
      v *= Q(static_cast<double>(std::uint64_t(1) << k));
      e -= k;
    }
    while (e < 0) {
      const int k = -e > 60 ? 60 : -e;
      v /= Q(static_cast<double>(std::uint64_t(1) << k));
      e += k;
    }
    return v;
  };
  const Q S1 = to_q(s1), S2 = to_q(s2), N = Q(static_cast<double>(n));
  *mean = static_cast<double>(S1 / N);
  if (n < 2) {
    *std_dev = kNaN;
    return;
  }
  Q var = (S2 - S1 * (S1 / N)) / (N - Q(1.0));
  if (var < 0) var = 0;
  *std_dev = std::sqrt(static_cast<double>(var));
}

}  // namespace

// ---------------- statistics ----------------

std::vector<std::uint64_t> NormStats::fine_counts() const {
  std::vector<std::uint64_t> dense(fine_bins, 0);
  for (std::size_t k = 0; k < fine_index.size(); ++k) dense[fine_index[k]] = fine_count[k];
  return dense;
}

double NormStats::quantile(double q) const {
  if (!(q >= 0.0 && q <= 1.0)) throw InvalidArgument("quantile: q must be in [0, 1], got " + std::to_string(q));
  if (n_ok == 0) return kNaN;
  if (q == 0.0) return min;
  if (q == 1.0) return max;
  const double target = q * static_cast<double>(n_ok);
  const double w = range / static_cast<double>(fine_bins);
  double cum = 0;
  for (std::size_t k = 0; k < fine_index.size(); ++k) {
    const double c = static_cast<double>(fine_count[k]);
    if (cum + c >= target) {
      const double x = (static_cast<double>(fine_index[k]) + (target - cum) / c) * w;
      return std::min(std::max(x, min), max);
    }
    cum += c;
  }
  // In the overflow region: linear between range and max.
  if (overflow == 0) return max;
  const double frac = std::min(1.0, std::max(0.0, (target - cum) / static_cast<double>(overflow)));
  return std::min(std::max(range + frac * (max - range), min), max);
}

namespace {

// The number of set bits, inline (the baseline x86-64 has no popcnt instruction: the builtin is
// a library call there).
inline std::size_t popcount(std::uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ULL);
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0fULL;
  return static_cast<std::size_t>((x * 0x0101010101010101ULL) >> 56);
}

// The fine bin of a norm x <= range (the bin index is monotonic in x).
std::size_t fine_bin(double x, double inv_w, std::size_t F) {
  return std::min(static_cast<std::size_t>(std::min(x * inv_w, static_cast<double>(F))), F - 1);
}

struct NormAcc {
  std::vector<std::uint64_t> hist;  // fine histogram, F + 1 counts: the last one is the overflow
  std::uint64_t count_le = 0, n = 0;
  double min = std::numeric_limits<double>::infinity(), max = -std::numeric_limits<double>::infinity();
  detail::ExactSum sum, sum_squares;  // exact: order-free like the integer counts
  // One bit per bin with a count (the overflow F too): the sparse histogram and the clearing of
  // a short run then skip the empty bins 64 at a time. Not valid after a merge (then the range
  // [bin(min), bin(max)] is scanned instead).
  std::vector<std::uint64_t> hit;
  bool hit_valid = true;
  bool drained = false;  // finish() has zeroed the counts
  // Between runs the histogram of a cached state is kept all zero (see clear()), so a reused
  // state of the same size needs no pass over its F + 1 counts.
  void reset(std::size_t F) {
    if (hist.size() != F + 1) hist.assign(F + 1, 0);
    if (hit.size() != F / 64 + 1) hit.assign(F / 64 + 1, 0);
    hit_valid = true;
    drained = false;
    count_le = n = 0;
    min = std::numeric_limits<double>::infinity();
    max = -std::numeric_limits<double>::infinity();
    sum = detail::ExactSum();
    sum_squares = detail::ExactSum();
  }
  // Zeroes the counts this accumulator touched: the bins of the norms in [min, max] (the bin
  // index is monotonic in the norm) and the overflow.
  void clear(double inv_w) {
    const std::size_t F = hist.size() - 1;
    if (drained) {  // finish() took the counts out
    } else if (hit_valid) {
      for (std::size_t w = 0; w < hit.size(); ++w)
        for (std::uint64_t bits = hit[w]; bits != 0; bits &= bits - 1)
          hist[64 * w + static_cast<std::size_t>(__builtin_ctzll(bits))] = 0;
    } else if (n > 0) {
      const std::size_t lo = fine_bin(min, inv_w, F), hi = fine_bin(max, inv_w, F);
      std::fill(hist.begin() + static_cast<std::ptrdiff_t>(lo), hist.begin() + static_cast<std::ptrdiff_t>(hi) + 1, 0);
    }
    hist[F] = 0;
    std::fill(hit.begin(), hit.end(), 0);
  }
  void merge(const NormAcc& o) {
    hit_valid = false;
    for (std::size_t b = 0; b < hist.size(); ++b) hist[b] += o.hist[b];
    count_le += o.count_le;
    n += o.n;
    min = std::min(min, o.min);
    max = std::max(max, o.max);
    sum.merge(o.sum);
    sum_squares.merge(o.sum_squares);
  }
};

// One worker's accumulators and scratch space. The states are cached by the calling thread and
// reused by its next call (no allocation and no page faults, which were most of the fixed cost
// of a short run).
struct alignas(128) ThreadState {
  NormAcc pos, ori;
  Mat6X out;
  std::vector<unsigned char> ok;
  std::uint64_t n_eval = 0, n_failed = 0;
  std::vector<std::uint64_t> failed;  // this thread's lowest kMaxFailedIndices failures, ascending
  // Per block: the norms of the good samples, and the exact sums of the block by exponent.
  double a[kEvalBlock], o[kEvalBlock];
  detail::ExactSumBlock block_sum[4];                  // position, position^2, orientation, orientation^2
  std::uint32_t slow[kEvalBlock];                      // the indices of a block's values left to block_sum
  std::uint32_t bin_p[kEvalBlock], bin_o[kEvalBlock];  // the fine bins of a block's norms
  void reset(std::size_t F, bool keep) {
    pos.reset(F);
    ori.reset(F);
    if (!keep && out.cols() != kEvalBlock) out.resize(6, kEvalBlock);
    ok.resize(kEvalBlock);
    n_eval = n_failed = 0;
    failed.clear();
    failed.reserve(kMaxFailedIndices);
  }
};

// The states of the calling thread's runs. A run started from inside another one on the same
// thread (a progress callback that runs a Monte Carlo) gets fresh states.
struct StateCache {
  std::vector<std::unique_ptr<ThreadState>> states;
  bool in_use = false;
};

}  // namespace

void detail::validate_monte_carlo_options(const MonteCarloOptions& o) {
  if (o.n < 1) throw InvalidArgument("MonteCarloOptions.n must be >= 1, got 0");
  if (o.n > kMaxSamples)
    throw InvalidArgument("MonteCarloOptions.n must be <= 2^53 (" + std::to_string(kMaxSamples) + "), got " +
                          std::to_string(o.n));
  if (o.first_sample > kMaxFirstSample)
    throw InvalidArgument("MonteCarloOptions.first_sample must be <= 2^62, got " + std::to_string(o.first_sample));
  if (o.threads < 0 || o.threads > kMaxThreads)
    throw InvalidArgument("MonteCarloOptions.threads must be in [0, " + std::to_string(kMaxThreads) +
                          "] (0 = all hardware threads), got " + std::to_string(o.threads));
  if (o.bins < 1 || o.bins > 1000000)
    throw InvalidArgument("MonteCarloOptions.bins must be in [1, 1000000], got " + std::to_string(o.bins));
  if (o.stream != 0) check_stream(o.stream, "MonteCarloOptions.stream");
  auto thr = [](double t, const char* name) {
    if (!std::isnan(t) && !(std::isfinite(t) && t >= 0))
      throw InvalidArgument(std::string("MonteCarloOptions.") + name +
                            " must be NaN (no probability) or finite and >= 0, got " + std::to_string(t));
  };
  thr(o.position, "position");
  thr(o.orientation, "orientation");
  auto rng = [](double r, const char* name) {
    if (!(std::isfinite(r) && r > 0))
      throw InvalidArgument(std::string("MonteCarloOptions.") + name + " must be finite and > 0 (histogram range [0, " +
                            name + "]), got " + std::to_string(r));
  };
  rng(o.histogram_range[0], "histogram_range[0]");
  rng(o.histogram_range[1], "histogram_range[1]");
}

std::size_t detail::monte_carlo_working_bytes(int threads, int bins, bool keep_samples) {
  const std::size_t fine_per_bin = (16384 + static_cast<std::size_t>(bins) - 1) / static_cast<std::size_t>(bins);
  const std::size_t F = fine_per_bin * static_cast<std::size_t>(bins);
  const std::size_t per_thread = sizeof(ThreadState) + kMaxFailedIndices * sizeof(std::uint64_t) +
                                 (keep_samples ? 0 : 6 * kEvalBlock * sizeof(double)) + kEvalBlock +
                                 2 * (F + 1) * sizeof(std::uint64_t);
  return static_cast<std::size_t>(threads) * (per_thread + sizeof(std::thread));
}

void detail::check_monte_carlo_working_memory(int threads, int bins, bool keep_samples) {
  const std::size_t bytes = monte_carlo_working_bytes(threads, bins, keep_samples);
  if (bytes <= kMaxWorkingBytes) return;
  const double gib = static_cast<double>(bytes) / static_cast<double>(std::size_t(1) << 30);
  char need[32];
  std::snprintf(need, sizeof need, "%.1f", gib);
  throw InvalidArgument("Monte Carlo working memory: " + std::to_string(threads) + " threads x " +
                        std::to_string(bins) + " histogram bins need " + need +
                        " GiB (each thread keeps two fine histograms of at least 16384 counts); the cap "
                        "(kMaxWorkingBytes) is 4 GiB: use fewer threads or bins");
}

namespace {

// Adds y = x[j] scale and y^2 (j < n <= kEvalBlock, x >= 0 and every y^2 finite, x <= max) to
// the exact sums: the values within 2^11 of the largest exponent (of max scale, of its square)
// as integers by detail::exact_sums_simd, the others (rare: a norm below 2^-11 of the largest
// one, or 2^-5.5 for the squares) through the exponent buckets. All exact: the same sums as
// adding every value alone.
void exact_sum_block(const double* x, int n, double scale, double max, detail::ExactSum& sum,
                     detail::ExactSum& sum_squares, detail::ExactSumBlock& b1, detail::ExactSumBlock& b2,
                     std::uint32_t* slow) {
  if (n <= 0) return;
  const double ym = max * scale;
  const int e1 = std::max(detail::biased_exponent(ym) - 11, 1), e2 = std::max(detail::biased_exponent(ym * ym) - 11, 1);
  if (e2 > 2000 || e1 > 2000) {  // values near the top of the double range: buckets only
    for (int k = 0; k < n; ++k) {
      const double y = x[k] * scale;
      b1.add(y);
      b2.add(y * y);
    }
  } else {
    std::uint64_t sums[4];
    std::size_t nslow = 0;
    detail::exact_sums_simd(x, static_cast<std::size_t>(n), scale, e1, e2, sums, slow, &nslow);
    sum.add_integer_unnormalized(sums[0], e1 - 1);
    sum.add_integer_unnormalized(sums[1], e1 - 1 + 32);
    sum.note_added(2);
    sum_squares.add_integer_unnormalized(sums[2], e2 - 1);
    sum_squares.add_integer_unnormalized(sums[3], e2 - 1 + 32);
    sum_squares.note_added(2);
    for (std::size_t k = 0; k < nslow; ++k) {  // what the kernel left: the same test per stream
      const double y = x[slow[k]] * scale, y2 = y * y;
      if (y != 0 && detail::biased_exponent(y) < e1) b1.add(y);
      if (y2 != 0 && detail::biased_exponent(y2) < e2) b2.add(y2);
    }
  }
  b1.flush(sum);
  b2.flush(sum_squares);
}

// The statistics of an accumulator, whose counts it takes out (the histogram is left all zero, so
// the cached state needs no clearing pass).
NormStats finish(NormAcc& acc, double threshold, double range, int bins, std::size_t fine_per_bin, double inv_w) {
  NormStats s;
  s.scale_exp = std::ilogb(range);
  s.n_ok = acc.n;
  s.range = range;
  s.threshold = threshold;
  const std::size_t F = acc.hist.size() - 1;
  s.fine_bins = F;
  s.overflow = acc.hist[F];
  acc.hist[F] = 0;
  acc.drained = true;
  // The sparse fine histogram: only the bins between those of min and max can have counts.
  if (acc.hit_valid) {
    // The bins of the bit set, ascending (the overflow bit F excluded).
    std::size_t nnz = 0;
    for (std::uint64_t w : acc.hit) nnz += popcount(w);
    const std::uint64_t* hit = acc.hit.data();
    const std::size_t last = F / 64;  // the word of the overflow bit F, which is not a fine bin
    const std::uint64_t over = std::uint64_t(1) << (F & 63);
    if (hit[last] & over) --nnz;
    s.fine_index.resize(nnz);
    s.fine_count.resize(nnz);
    std::uint32_t* fi = s.fine_index.data();
    std::uint64_t* fc = s.fine_count.data();
    std::uint64_t* hist = acc.hist.data();
    std::size_t k = 0;
    for (std::size_t w = 0; w < acc.hit.size(); ++w)
      for (std::uint64_t bits = w == last ? hit[w] & ~over : hit[w]; bits != 0; bits &= bits - 1) {
        const std::size_t b = 64 * w + static_cast<std::size_t>(__builtin_ctzll(bits));
        fi[k] = static_cast<std::uint32_t>(b);
        fc[k] = hist[b];
        hist[b] = 0;
        ++k;
      }
  } else if (acc.n > s.overflow) {
    // Merged accumulators: a branch-free scan of the bins between those of min and max.
    const std::size_t lo = fine_bin(acc.min, inv_w, F), hi = fine_bin(acc.max, inv_w, F);
    s.fine_index.resize(hi - lo + 1);
    s.fine_count.resize(hi - lo + 1);
    std::size_t k = 0;
    for (std::size_t b = lo; b <= hi; ++b) {
      const std::uint64_t c = acc.hist[b];
      s.fine_index[k] = static_cast<std::uint32_t>(b);
      s.fine_count[k] = c;
      acc.hist[b] = 0;
      k += c != 0 ? 1 : 0;
    }
    s.fine_index.resize(k);
    s.fine_count.resize(k);
    s.fine_index.shrink_to_fit();
    s.fine_count.shrink_to_fit();
  }
  s.sum = acc.sum;
  s.sum_squares = acc.sum_squares;
  const double n = static_cast<double>(acc.n);
  if (acc.n > 0) {
    mean_std_of_sums(acc.sum, acc.sum_squares, acc.n, &s.mean, &s.std);
    s.mean = std::ldexp(s.mean, s.scale_exp);
    s.std = std::ldexp(s.std, s.scale_exp);
    s.min = acc.min;
    s.max = acc.max;
  }
  if (!std::isnan(threshold)) {
    s.count_le = acc.count_le;
    if (acc.n > 0) {
      s.p = static_cast<double>(acc.count_le) / n;
      s.se = std::sqrt(s.p * (1 - s.p) / n);
    }
  }
  // The edges' fractions b / bins are the same for every run of a batch: computed once per
  // thread and bins (the same correctly rounded quotients, so the same edges).
  thread_local std::vector<double> fractions;
  thread_local int fractions_bins = -1;
  if (fractions_bins != bins) {
    fractions.resize(static_cast<std::size_t>(bins) + 1);
    for (int b = 0; b <= bins; ++b) fractions[static_cast<std::size_t>(b)] = static_cast<double>(b) / bins;
    fractions_bins = bins;
  }
  s.hist_edges.resize(bins + 1);
  for (int b = 0; b <= bins; ++b) s.hist_edges[b] = range * fractions[static_cast<std::size_t>(b)];
  s.hist_edges[bins] = range;
  s.hist_density = Eigen::VectorXd::Zero(bins);
  const double width = range / bins;
  // The coarse counts from the sparse fine histogram without a branch per entry: fine_index is
  // ascending, so the running total after the last entry of coarse bin cb (the last store to
  // end[cb] wins) is the cumulative count through cb; empty bins inherit their predecessor's.
  // cb = fine_index / fine_per_bin by a multiply: exact for fine_index < 2^20 and
  // fine_per_bin <= 2^14 (F <= 16384 + bins <= 1016384), as (i e) < 2^40 with e <= fine_per_bin.
  const std::uint64_t magic = (std::uint64_t(1) << 40) / fine_per_bin + 1;
  thread_local std::vector<std::uint64_t> coarse;  // coarse[cb + 1]: through cb (kept between runs)
  coarse.assign(static_cast<std::size_t>(bins) + 1, 0);
  std::uint64_t* end = coarse.data() + 1;
  const std::size_t nnz = s.fine_index.size();
  const std::uint32_t* fi = s.fine_index.data();
  const std::uint64_t* fc = s.fine_count.data();
  std::uint64_t total = 0;
  for (std::size_t k = 0; k < nnz; ++k) {
    total += fc[k];
    end[(static_cast<std::uint64_t>(fi[k]) * magic) >> 40] = total;
  }
  for (int b = 0; b < bins; ++b) end[b] = std::max(end[b], end[b - 1]);
  for (int b = bins - 1; b >= 0; --b) end[b] -= end[b - 1];  // now the counts of the bins
  if (acc.n > 0)
    for (int b = 0; b < bins; ++b) s.hist_density[b] = static_cast<double>(end[b]) / (n * width);
  return s;
}

}  // namespace

// ---------------- driver ----------------

MonteCarloResult run_monte_carlo(const SampleModel& model, const MonteCarloOptions& options) {
  detail::validate_monte_carlo_options(options);
  const std::uint64_t n = options.n, first_sample = options.first_sample;
  const std::uint64_t nchunks = (n + kChunkSize - 1) / kChunkSize;
  int T = options.threads;
  if (T == 0) T = detail::default_thread_count();
  if (static_cast<std::uint64_t>(T) > nchunks) T = static_cast<int>(nchunks);

  const int bins = options.bins;
  const bool keep = options.keep_samples;
  detail::check_monte_carlo_working_memory(T, bins, keep);
  const std::size_t fine_per_bin = (16384 + static_cast<std::size_t>(bins) - 1) / static_cast<std::size_t>(bins);
  const std::size_t F = fine_per_bin * static_cast<std::size_t>(bins);
  const double range_p = options.histogram_range[0], range_o = options.histogram_range[1];
  const double inv_wp = static_cast<double>(F) / range_p, inv_wo = static_cast<double>(F) / range_o;
  // The sums are accumulated on the norms times 2^-e, e = the binary exponent of the histogram
  // range (see NormStats::scale_exp, docs/math.md#monte-carlo).
  const double scale_p = std::ldexp(1.0, -std::ilogb(range_p)), scale_o = std::ldexp(1.0, -std::ilogb(range_o));
  const double thr_p = options.position, thr_o = options.orientation;
  constexpr double kInf = std::numeric_limits<double>::infinity();

  MonteCarloResult res;
  res.threads = T;
  res.first_sample = first_sample;
  if (keep) res.samples.setConstant(6, static_cast<Eigen::Index>(n), kNaN);

  // The worker states: the calling thread's cached ones, unless they are in use by an
  // enclosing run on this thread.
  thread_local StateCache cache;
  StateCache fresh;
  StateCache& states = cache.in_use ? fresh : cache;
  states.in_use = true;
  bool clean = false;  // the run finished and its states can be cleared cheaply
  std::vector<ThreadState*> ts(static_cast<std::size_t>(T));
  struct Release {  // on every exit: zero what the run touched, or drop the states (exception)
    StateCache& c;
    std::vector<ThreadState*>& ts;
    const bool& clean;
    double inv_wp, inv_wo;
    ~Release() {
      c.in_use = false;
      for (ThreadState* t : ts) {
        if (t == nullptr) continue;
        if (clean) {
          t->pos.clear(inv_wp);
          t->ori.clear(inv_wo);
        } else {
          t->pos.hist.clear();  // the next reset() zeroes them all
          t->ori.hist.clear();
        }
      }
    }
  } release{states, ts, clean, inv_wp, inv_wo};
  while (states.states.size() < static_cast<std::size_t>(T)) states.states.push_back(std::make_unique<ThreadState>());
  for (int t = 0; t < T; ++t) {
    ts[static_cast<std::size_t>(t)] = states.states[static_cast<std::size_t>(t)].get();
    ts[static_cast<std::size_t>(t)]->reset(F, keep);
  }

  // Shared state. Every accumulator is order-free (integers, min/max, exact sums), so the
  // threads never wait for each other and the result does not depend on who did which chunk.
  std::atomic<std::uint64_t> next_chunk{0}, done{0};
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::condition_variable cv_main;
  bool error = false;
  std::exception_ptr eptr;
  int active = T;
  const bool inline_run = T == 1;  // no thread to start: the calling thread works and reports progress
  auto last_report = std::chrono::steady_clock::now();
  bool cancelled_inline = false;

  auto worker = [&](ThreadState& st) {
    try {
      while (!stop.load(std::memory_order_relaxed)) {
        const std::uint64_t c = next_chunk.fetch_add(1);
        if (c >= nchunks) break;
        const std::uint64_t first = c * kChunkSize;  // relative to first_sample
        const int cnt = static_cast<int>(std::min<std::uint64_t>(kChunkSize, n - first));
        for (int b0 = 0; b0 < cnt; b0 += kEvalBlock) {
          if (stop.load(std::memory_order_relaxed)) break;
          const int bc = std::min(kEvalBlock, cnt - b0);
          const std::uint64_t brel = first + static_cast<std::uint64_t>(b0);
          const std::uint64_t bfirst = first_sample + brel;  // absolute sample index
          unsigned char* ok = st.ok.data();
          std::fill(ok, ok + bc, static_cast<unsigned char>(0));
          Eigen::Ref<Mat6X> out = keep ? Eigen::Ref<Mat6X>(res.samples.middleCols(static_cast<Eigen::Index>(brel), bc))
                                       : Eigen::Ref<Mat6X>(st.out.leftCols(bc));
          double* A = st.a;
          double* O = st.o;
          // The outputs are written only when kept (or when the model has no norms of its own).
          const bool have_norms = model.evaluate_norms(options.seed, bfirst, bc, keep ? out.data() : nullptr, ok, A, O);
          if (!have_norms) model.evaluate(options.seed, bfirst, bc, out, ok);
          // Pass 1: the norms of the good samples (a failed sample's outputs are never read:
          // they may be anything); a sample whose norm or its square is not finite fails too.
          // The norms vectorised (from the model, or detail::norms6_simd on the outputs, which are
          // contiguous 6 x bc columns: the same bits as norm3). When every sample is good they are
          // in place; otherwise the filter below compacts the good ones.
          if (!have_norms) detail::norms6_simd(out.data(), static_cast<std::size_t>(bc), A, O);
          unsigned bad = 0;
          for (int j = 0; j < bc; ++j) {
            const double as = A[j] * scale_p, os = O[j] * scale_o;
            bad |= static_cast<unsigned>(ok[j] == 0) | static_cast<unsigned>(!(as * as < kInf)) |
                   static_cast<unsigned>(!(os * os < kInf));
          }
          int nv = bad == 0 ? bc : 0;
          for (int j = 0; j < bc && bad != 0; ++j) {
            if (ok[j]) {  // compacted in place (nv <= j)
              const double a = A[j], o = O[j];
              const double as = a * scale_p, os = o * scale_o;  // exact: powers of two
              if (as * as < kInf && os * os < kInf) {
                A[nv] = a;
                O[nv] = o;
                ++nv;
                continue;
              }
            }
            ++st.n_failed;
            if (st.failed.size() < kMaxFailedIndices) st.failed.push_back(bfirst + static_cast<std::uint64_t>(j));
            if (keep) out.col(j).setConstant(kNaN);
          }
          // Pass 2: counts below the thresholds (none for a NaN threshold) and extremes.
          detail::extremes_simd(A, static_cast<std::size_t>(nv), thr_p, &st.pos.min, &st.pos.max, &st.pos.count_le);
          detail::extremes_simd(O, static_cast<std::size_t>(nv), thr_o, &st.ori.min, &st.ori.max, &st.ori.count_le);
          // Pass 3: exact sums of the norms and their squares (scaled by powers of two, exact),
          // vectorised as integers relative to the largest exponent so far (exact_sum_block),
          // the rare small values one integer addition each in buckets by exponent.
          exact_sum_block(A, nv, scale_p, st.pos.max, st.pos.sum, st.pos.sum_squares, st.block_sum[0], st.block_sum[1],
                          st.slow);
          exact_sum_block(O, nv, scale_o, st.ori.max, st.ori.sum, st.ori.sum_squares, st.block_sum[2], st.block_sum[3],
                          st.slow);
          // Pass 4: the fine histograms, their last count being the overflow (norm > range).
          // While a thread has had at most F samples, a count also records its bin in the bit
          // set (the sparse histogram of a short run is then built without a pass over all F
          // bins); beyond that, the bins between those of min and max are scanned instead.
          std::uint64_t* hp = st.pos.hist.data();
          std::uint64_t* ho = st.ori.hist.data();
          std::uint64_t* tp = st.pos.hit.data();
          std::uint64_t* to = st.ori.hit.data();
          std::uint32_t* BP = st.bin_p;
          std::uint32_t* BO = st.bin_o;
          detail::bins_simd(A, static_cast<std::size_t>(nv), inv_wp, range_p, static_cast<std::uint32_t>(F), BP);
          detail::bins_simd(O, static_cast<std::size_t>(nv), inv_wo, range_o, static_cast<std::uint32_t>(F), BO);
          if (st.pos.hit_valid && st.pos.n + static_cast<std::uint64_t>(nv) <= F) {
            for (int k = 0; k < nv; ++k) {
              const std::size_t bp = BP[k], bo = BO[k];
              ++hp[bp];
              ++ho[bo];
              tp[bp >> 6] |= std::uint64_t(1) << (bp & 63);
              to[bo >> 6] |= std::uint64_t(1) << (bo & 63);
            }
          } else {
            st.pos.hit_valid = st.ori.hit_valid = false;
            for (int k = 0; k < nv; ++k) {
              ++hp[BP[k]];
              ++ho[BO[k]];
            }
          }
          const std::uint64_t nok = static_cast<std::uint64_t>(nv);
          st.pos.n += nok;
          st.ori.n += nok;
          st.n_eval += static_cast<std::uint64_t>(bc);
          done.fetch_add(static_cast<std::uint64_t>(bc), std::memory_order_relaxed);
          if (inline_run && options.progress) {
            const auto now = std::chrono::steady_clock::now();
            if (now - last_report >= std::chrono::milliseconds(100)) {
              last_report = now;
              if (!options.progress(done.load(std::memory_order_relaxed), n)) {
                cancelled_inline = true;
                stop.store(true);
              }
            }
          }
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lk(mu);
      if (!eptr) eptr = std::current_exception();
      error = true;
      stop.store(true);
    }
    {
      std::lock_guard<std::mutex> lk(mu);
      --active;
    }
    cv_main.notify_all();
  };

  std::vector<std::thread> pool;
  if (inline_run) {
    worker(*ts[0]);
    if (eptr) std::rethrow_exception(eptr);
    res.cancelled = cancelled_inline;
  } else {
    pool.reserve(static_cast<std::size_t>(T));
    try {
      for (int t = 0; t < T; ++t) pool.emplace_back(worker, std::ref(*ts[static_cast<std::size_t>(t)]));
    } catch (const std::system_error& e) {  // could not start a thread: stop the others, then report
      stop.store(true);
      for (auto& th : pool) th.join();
      throw InvalidArgument("Monte Carlo: could not start thread " + std::to_string(pool.size() + 1) + " of " +
                            std::to_string(T) + " (" + e.what() + "); use fewer threads (MonteCarloOptions.threads)");
    } catch (...) {
      stop.store(true);
      for (auto& th : pool) th.join();
      throw;
    }
    if (options.progress) {
      std::unique_lock<std::mutex> lk(mu);
      while (active > 0) {
        cv_main.wait_for(lk, std::chrono::milliseconds(100), [&] { return active == 0; });
        if (active == 0 || stop.load()) continue;
        lk.unlock();
        bool go_on = true;
        try {
          go_on = options.progress(done.load(std::memory_order_relaxed), n);
        } catch (...) {
          std::lock_guard<std::mutex> lk2(mu);
          if (!eptr) eptr = std::current_exception();
          error = true;
          go_on = false;
        }
        if (!go_on) {
          if (!error) res.cancelled = true;
          stop.store(true);
        }
        lk.lock();
      }
    }
    for (auto& th : pool) th.join();
    if (eptr) std::rethrow_exception(eptr);
  }

  // Merge the order-free per-thread accumulators.
  std::uint64_t n_eval = 0;
  std::vector<std::uint64_t> failed;
  for (const ThreadState* t : ts) {
    n_eval += t->n_eval;
    res.n_failed += t->n_failed;
    failed.insert(failed.end(), t->failed.begin(), t->failed.end());
  }
  std::sort(failed.begin(), failed.end());
  if (failed.size() > kMaxFailedIndices) failed.resize(kMaxFailedIndices);
  res.failed_indices = std::move(failed);
  NormAcc& ap = ts[0]->pos;
  NormAcc& ao = ts[0]->ori;
  for (std::size_t t = 1; t < ts.size(); ++t) {
    ap.merge(ts[t]->pos);
    ao.merge(ts[t]->ori);
  }
  res.n = n_eval;
  res.n_ok = ap.n;
  if (options.progress && !res.cancelled) {
    if (!options.progress(n_eval, n)) res.cancelled = true;
  }
  res.position = finish(ap, thr_p, range_p, bins, fine_per_bin, inv_wp);
  res.orientation = finish(ao, thr_o, range_o, bins, fine_per_bin, inv_wo);
  clean = true;

  // The working memory of the run: independent of n (and of what earlier runs cached).
  res.working_bytes = detail::monte_carlo_working_bytes(T, bins, keep);
  return res;
}

}  // namespace pkmsens
