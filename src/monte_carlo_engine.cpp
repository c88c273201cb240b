// Monte Carlo engine (monte_carlo.hpp): the parallel, reproducible, streaming driver.
//
// Work split: n samples -> chunks of kChunkSize (fixed), claimed dynamically by the worker
// threads through an atomic counter; inside a chunk the model is called on blocks of
// kEvalBlock samples. Per thread: integer accumulators (fine histograms, overflow, count_le)
// and min/max, all order-free, summed after the join. Per chunk: failure list and floating
// moments (count, mean, M2; two-pass per block, Chan's merge across blocks), put into a ring
// of W = 4 T + 4 slots and merged strictly in chunk order (a worker whose chunk is W ahead of
// the merge point waits), so the result is bit-identical for any thread count and memory is
// flat in n. The calling thread sleeps on a condition variable and calls progress() about
// every 100 ms; cancel and worker exceptions set a stop flag checked before every block.
#include <pkmsens/monte_carlo.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <pkmsens/detail/linear_algebra.hpp>
#include <pkmsens/errors.hpp>

namespace pkmsens {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

// ---------------- statistics ----------------

double NormStats::quantile(double q) const {
  if (!(q >= 0.0 && q <= 1.0)) throw InvalidArgument("quantile: q must be in [0, 1], got " + std::to_string(q));
  if (n_ok == 0) return kNaN;
  if (q == 0.0) return min;
  if (q == 1.0) return max;
  const double target = q * static_cast<double>(n_ok);
  const std::size_t F = fine_counts.size();
  const double w = range / static_cast<double>(F);
  double cum = 0;
  for (std::size_t b = 0; b < F; ++b) {
    const double c = static_cast<double>(fine_counts[b]);
    if (c > 0 && cum + c >= target) {
      const double x = (static_cast<double>(b) + (target - cum) / c) * w;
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

struct Moments {
  std::uint64_t n = 0;
  double mean = 0, m2 = 0;
  // Chan et al. pairwise update; deterministic for a fixed merge order.
  void merge(const Moments& b) {
    if (b.n == 0) return;
    if (n == 0) {
      *this = b;
      return;
    }
    const double na = static_cast<double>(n), nb = static_cast<double>(b.n), nt = na + nb;
    const double delta = b.mean - mean;
    mean += delta * (nb / nt);
    m2 += b.m2 + delta * delta * (na * nb / nt);
    n += b.n;
  }
  static Moments of(const double* x, int cnt) {
    Moments r;
    if (cnt == 0) return r;
    double s = 0;
    for (int j = 0; j < cnt; ++j) s += x[j];
    r.n = static_cast<std::uint64_t>(cnt);
    r.mean = s / cnt;
    double s2 = 0;
    for (int j = 0; j < cnt; ++j) s2 += (x[j] - r.mean) * (x[j] - r.mean);
    r.m2 = s2;
    return r;
  }
};

struct ChunkPartial {
  bool ready = false;
  std::uint64_t n_eval = 0, n_failed = 0;
  Moments mp, mo;
  std::vector<std::uint64_t> failed;  // first kMaxFailedIndices failures of the chunk
  void clear() {
    ready = false;
    n_eval = n_failed = 0;
    mp = mo = Moments();
    failed.clear();
  }
};

struct NormAcc {
  std::vector<std::uint64_t> hist;  // fine histogram
  std::uint64_t overflow = 0, count_le = 0;
  double min = std::numeric_limits<double>::infinity(), max = -std::numeric_limits<double>::infinity();
};

struct alignas(128) ThreadState {
  NormAcc pos, ori;
  Mat6X out;
  std::vector<unsigned char> ok;
  std::vector<double> np, no;
  ChunkPartial part;
};

void validate_options(const MonteCarloOptions& o) {
  if (o.n < 1) throw InvalidArgument("MonteCarloOptions.n must be >= 1, got 0");
  if (o.n > kMaxSamples)
    throw InvalidArgument("MonteCarloOptions.n must be <= 2^53 (" + std::to_string(kMaxSamples) + "), got " +
                          std::to_string(o.n));
  if (o.threads < 0 || o.threads > kMaxThreads)
    throw InvalidArgument("MonteCarloOptions.threads must be in [0, " + std::to_string(kMaxThreads) +
                          "] (0 = all hardware threads), got " + std::to_string(o.threads));
  if (o.bins < 1 || o.bins > 1000000)
    throw InvalidArgument("MonteCarloOptions.bins must be in [1, 1000000], got " + std::to_string(o.bins));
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

// mom holds the moments of the norms times 2^-scale_exp (see the driver): mean and std are
// scaled back exactly.
NormStats finish(const NormAcc& acc, const Moments& mom, int scale_exp, double threshold, double range, int bins,
                 std::size_t fine_per_bin) {
  NormStats s;
  s.n_ok = mom.n;
  s.range = range;
  s.threshold = threshold;
  s.fine_counts = acc.hist;
  s.overflow = acc.overflow;
  const double n = static_cast<double>(mom.n);
  if (mom.n > 0) {
    s.mean = std::ldexp(mom.mean, scale_exp);
    s.std = mom.n > 1 ? std::ldexp(std::sqrt(mom.m2 / (n - 1)), scale_exp) : kNaN;
    s.min = acc.min;
    s.max = acc.max;
  }
  if (!std::isnan(threshold)) {
    s.count_le = acc.count_le;
    if (mom.n > 0) {
      s.p = static_cast<double>(acc.count_le) / n;
      s.se = std::sqrt(s.p * (1 - s.p) / n);
    }
  }
  s.hist_edges.resize(bins + 1);
  for (int b = 0; b <= bins; ++b) s.hist_edges[b] = range * (static_cast<double>(b) / bins);
  s.hist_edges[bins] = range;
  s.hist_density = VecX::Zero(bins);
  const double width = range / bins;
  for (int b = 0; b < bins; ++b) {
    std::uint64_t c = 0;
    for (std::size_t f = 0; f < fine_per_bin; ++f) c += acc.hist[static_cast<std::size_t>(b) * fine_per_bin + f];
    if (mom.n > 0) s.hist_density[b] = static_cast<double>(c) / (n * width);
  }
  return s;
}

}  // namespace

// ---------------- driver ----------------

MonteCarloResult run_monte_carlo(const SampleModel& model, const MonteCarloOptions& options) {
  validate_options(options);
  const std::uint64_t n = options.n;
  const std::uint64_t nchunks = (n + kChunkSize - 1) / kChunkSize;
  int T = options.threads;
  if (T == 0) T = std::max(1u, std::thread::hardware_concurrency());
  if (static_cast<std::uint64_t>(T) > nchunks) T = static_cast<int>(nchunks);
  const std::size_t W = 4 * static_cast<std::size_t>(T) + 4;

  const int bins = options.bins;
  const std::size_t fine_per_bin = (16384 + static_cast<std::size_t>(bins) - 1) / static_cast<std::size_t>(bins);
  const std::size_t F = fine_per_bin * static_cast<std::size_t>(bins);
  const double range_p = options.histogram_range[0], range_o = options.histogram_range[1];
  const double inv_wp = static_cast<double>(F) / range_p, inv_wo = static_cast<double>(F) / range_o;
  // The moments are accumulated on the norms times 2^-e, e = the binary exponent of the
  // histogram range (exact scaling by a power of two), so that squared deviations neither
  // underflow nor overflow for errors of any scale (docs/math.md#monte-carlo).
  const int exp_p = std::ilogb(range_p), exp_o = std::ilogb(range_o);
  const double scale_p = std::ldexp(1.0, -exp_p), scale_o = std::ldexp(1.0, -exp_o);
  const double thr_p = options.position, thr_o = options.orientation;
  const bool has_tp = !std::isnan(thr_p), has_to = !std::isnan(thr_o);
  const bool keep = options.keep_samples;

  MonteCarloResult res;
  res.threads = T;
  if (keep) res.samples.setConstant(6, static_cast<Eigen::Index>(n), kNaN);

  std::vector<ThreadState> ts(static_cast<std::size_t>(T));
  for (auto& t : ts) {
    t.pos.hist.assign(F, 0);
    t.ori.hist.assign(F, 0);
    if (!keep) t.out.resize(6, kEvalBlock);
    t.ok.resize(kEvalBlock);
    t.np.resize(kEvalBlock);
    t.no.resize(kEvalBlock);
    t.part.failed.reserve(kMaxFailedIndices);
  }
  std::vector<ChunkPartial> ring(W);
  for (auto& s : ring) s.failed.reserve(kMaxFailedIndices);

  // Shared state.
  std::atomic<std::uint64_t> next_chunk{0}, done{0};
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::condition_variable cv_slot, cv_main;
  std::uint64_t next_merge = 0;
  bool error = false;
  std::exception_ptr eptr;
  int active = T;
  Moments gp, go;
  std::uint64_t n_eval = 0;
  res.failed_indices.reserve(kMaxFailedIndices);

  auto merge_ready = [&]() {  // under mu
    for (;;) {
      ChunkPartial& s = ring[next_merge % W];
      if (!s.ready) break;
      n_eval += s.n_eval;
      res.n_failed += s.n_failed;
      gp.merge(s.mp);
      go.merge(s.mo);
      for (std::uint64_t idx : s.failed) {
        if (res.failed_indices.size() >= kMaxFailedIndices) break;
        res.failed_indices.push_back(idx);
      }
      s.clear();
      ++next_merge;
    }
  };

  auto worker = [&](ThreadState& st) {
    try {
      while (!stop.load(std::memory_order_relaxed)) {
        const std::uint64_t c = next_chunk.fetch_add(1);
        if (c >= nchunks) break;
        ChunkPartial& part = st.part;
        part.clear();
        const std::uint64_t first = c * kChunkSize;
        const int cnt = static_cast<int>(std::min<std::uint64_t>(kChunkSize, n - first));
        for (int b0 = 0; b0 < cnt; b0 += kEvalBlock) {
          if (stop.load(std::memory_order_relaxed)) break;
          const int bc = std::min(kEvalBlock, cnt - b0);
          const std::uint64_t bfirst = first + static_cast<std::uint64_t>(b0);
          unsigned char* ok = st.ok.data();
          std::fill(ok, ok + bc, static_cast<unsigned char>(0));
          Eigen::Ref<Mat6X> out = keep
                                      ? Eigen::Ref<Mat6X>(res.samples.middleCols(static_cast<Eigen::Index>(bfirst), bc))
                                      : Eigen::Ref<Mat6X>(st.out.leftCols(bc));
          model.evaluate(options.seed, bfirst, bc, out, ok);
          int nok = 0;
          double* np = st.np.data();
          double* no = st.no.data();
          // Local copies (registers; no false sharing between the threads' states).
          std::uint64_t* hp = st.pos.hist.data();
          std::uint64_t* ho = st.ori.hist.data();
          std::uint64_t over_p = 0, over_o = 0, le_p = 0, le_o = 0;
          double min_p = st.pos.min, max_p = st.pos.max, min_o = st.ori.min, max_o = st.ori.max;
          for (int j = 0; j < bc; ++j) {
            const double* x = out.col(j).data();
            // A failed sample's outputs are never read (they may be anything).
            const double a = ok[j] ? detail::norm3(x) : kNaN;
            const double o = ok[j] ? detail::norm3(x + 3) : kNaN;
            if (!ok[j] || !std::isfinite(a) || !std::isfinite(o)) {
              ++part.n_failed;
              if (part.failed.size() < kMaxFailedIndices) part.failed.push_back(bfirst + static_cast<std::uint64_t>(j));
              if (keep) out.col(j).setConstant(kNaN);
              continue;
            }
            np[nok] = a * scale_p;
            no[nok] = o * scale_o;
            ++nok;
            // order-free integer accumulators and min/max
            if (a > range_p) {
              ++over_p;
            } else {
              hp[std::min(static_cast<std::size_t>(a * inv_wp), F - 1)]++;
            }
            if (o > range_o) {
              ++over_o;
            } else {
              ho[std::min(static_cast<std::size_t>(o * inv_wo), F - 1)]++;
            }
            le_p += (has_tp && a <= thr_p) ? 1 : 0;
            le_o += (has_to && o <= thr_o) ? 1 : 0;
            min_p = std::min(min_p, a);
            max_p = std::max(max_p, a);
            min_o = std::min(min_o, o);
            max_o = std::max(max_o, o);
          }
          st.pos.overflow += over_p;
          st.ori.overflow += over_o;
          st.pos.count_le += le_p;
          st.ori.count_le += le_o;
          st.pos.min = min_p;
          st.pos.max = max_p;
          st.ori.min = min_o;
          st.ori.max = max_o;
          part.mp.merge(Moments::of(np, nok));
          part.mo.merge(Moments::of(no, nok));
          part.n_eval += static_cast<std::uint64_t>(bc);
          done.fetch_add(static_cast<std::uint64_t>(bc), std::memory_order_relaxed);
        }
        // Hand the chunk to the in-order merge.
        std::unique_lock<std::mutex> lk(mu);
        cv_slot.wait(lk, [&] { return c < next_merge + W || error; });
        if (error) break;
        ChunkPartial& slot = ring[c % W];
        std::swap(slot, part);
        slot.ready = true;
        merge_ready();
        lk.unlock();
        cv_slot.notify_all();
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
    cv_slot.notify_all();
    cv_main.notify_all();
  };

  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(T));
  try {
    for (int t = 0; t < T; ++t) pool.emplace_back(worker, std::ref(ts[static_cast<std::size_t>(t)]));
  } catch (...) {  // could not start a thread: stop the others, then report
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
        cv_slot.notify_all();
      }
      lk.lock();
    }
  }
  for (auto& th : pool) th.join();
  if (eptr) std::rethrow_exception(eptr);

  res.n = n_eval;
  res.n_ok = gp.n;
  if (options.progress && !res.cancelled) {
    if (!options.progress(n_eval, n)) res.cancelled = true;
  }

  // Merge the order-free per-thread accumulators.
  NormAcc ap = std::move(ts[0].pos), ao = std::move(ts[0].ori);
  for (std::size_t t = 1; t < ts.size(); ++t) {
    const NormAcc* src[2] = {&ts[t].pos, &ts[t].ori};
    NormAcc* dst[2] = {&ap, &ao};
    for (int k = 0; k < 2; ++k) {
      for (std::size_t b = 0; b < F; ++b) dst[k]->hist[b] += src[k]->hist[b];
      dst[k]->overflow += src[k]->overflow;
      dst[k]->count_le += src[k]->count_le;
      dst[k]->min = std::min(dst[k]->min, src[k]->min);
      dst[k]->max = std::max(dst[k]->max, src[k]->max);
    }
  }
  res.position = finish(ap, gp, exp_p, thr_p, range_p, bins, fine_per_bin);
  res.orientation = finish(ao, go, exp_o, thr_o, range_o, bins, fine_per_bin);

  std::size_t bytes = ring.size() * sizeof(ChunkPartial) + pool.capacity() * sizeof(std::thread);
  for (const auto& s : ring) bytes += s.failed.capacity() * sizeof(std::uint64_t);
  for (const auto& t : ts) {
    bytes += sizeof(ThreadState) + t.part.failed.capacity() * sizeof(std::uint64_t) +
             static_cast<std::size_t>(t.out.size()) * sizeof(double) + t.ok.capacity() +
             (t.np.capacity() + t.no.capacity()) * sizeof(double);
  }
  bytes += 2 * F * sizeof(std::uint64_t) * static_cast<std::size_t>(T);
  res.working_bytes = bytes;
  return res;
}

}  // namespace pkmsens
