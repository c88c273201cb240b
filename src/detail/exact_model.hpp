#pragma once
// The exact model as a Monte Carlo sample model (internal; docs/math.md#exact-model): draws the
// 60 raw errors of a block, predicts each pose error linearly (the Newton start), solves the
// closure on SIMD lanes (detail/exact_lanes.hpp) and hands the samples the lanes give back to the
// scalar Machine::pose_error, so the failed samples are those of the scalar path.
#include <atomic>
#include <cstdint>

#include <pkmsens/machine.hpp>
#include <pkmsens/random.hpp>
#include <pkmsens/sample_models.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens {
namespace detail {

class ExactModel : public SampleModel {
 public:
  // X: the 6 x 60 raw error map at p (rows dp, theta); rho = the joints of p; spec: 60 raw
  // tolerances. lanes = false, or the environment variable PKMSENS_EXACT_LANES=0: every sample on
  // the scalar path (for tests and benchmarks).
  ExactModel(const Machine& machine, const Vec3& p, const Vec3& rho, const Mat6X& X, const ErrorSpec& spec,
             bool lanes = true);
  void evaluate(std::uint64_t seed, std::uint64_t first, int count, Eigen::Ref<Mat6X> out,
                unsigned char* ok) const override;
  bool evaluate_norms(std::uint64_t seed, std::uint64_t first, int count, double* out, unsigned char* ok, double* a,
                      double* o) const override;
  // Samples solved on the lanes and on the scalar path so far (all threads).
  std::uint64_t lane_samples() const;
  std::uint64_t scalar_samples() const;

 private:
  const Machine& machine_;
  Vec3 p_, rho_;
  Eigen::Matrix<double, 6, 60> X_;
  ErrorSpec spec_;
  ErrorDrawer drawer_;
  int lane_index_;  // -1: no lane kernel for this machine (or lanes off)
  double tolerance_, lever_;
  mutable std::atomic<std::uint64_t> lane_count_{0}, scalar_count_{0};
  // Solves the block: sample j (ok[j] = 1) at lanes + 6 j (6 x count, column-major), with its
  // norms at a[j], o[j] when a is not null.
  void solve(std::uint64_t seed, std::uint64_t first, int count, double* lanes, unsigned char* ok, double* a,
             double* o) const;
};

}  // namespace detail
}  // namespace pkmsens
