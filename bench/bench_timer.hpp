// Timing for the C++ benchmarks: CPU time (the calling thread's, or the process's for
// multi-threaded cases), interleaved rounds (every case once per round), min and median.
#pragma once
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace bench {

inline double cpu_seconds(bool process) {
  timespec ts;
  clock_gettime(process ? CLOCK_PROCESS_CPUTIME_ID : CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

struct Case {
  std::string name;
  std::function<void()> fn;
  double units;                  // samples (or poses) per call
  bool process = false;          // time the whole process (several threads)
  std::vector<double> per_unit;  // CPU seconds per unit, one per round
  double min() const { return *std::min_element(per_unit.begin(), per_unit.end()); }
  double median() const {
    std::vector<double> v = per_unit;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  }
};

// Runs a warm-up call of every case, then `rounds` interleaved rounds.
inline void run_interleaved(std::vector<Case>& cases, int rounds) {
  for (auto& c : cases) c.fn();
  for (int r = 0; r < rounds; ++r)
    for (auto& c : cases) {
      const double t0 = cpu_seconds(c.process);
      c.fn();
      c.per_unit.push_back((cpu_seconds(c.process) - t0) / c.units);
    }
}

}  // namespace bench
