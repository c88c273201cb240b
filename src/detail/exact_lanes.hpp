#pragma once
// The exact model on SIMD lanes (internal; docs/math.md#exact-model). W samples at once (W = 2,
// 4 or 8 doubles per vector, the dispatch target's width): the generated residual<Scalar> of the
// machine is instantiated with a lane type, and Newton runs on all lanes together, each lane
// stopping when it converges. A lane that leaves the common path (a large rotation error, a
// pivot below the screen, a step that is not finite, a jump beyond the guard, no convergence in
// the lane iterations) is handed back to the caller, which solves that sample with the scalar
// Machine::pose_error: so the failed samples are exactly those of the scalar path.
#include <cstddef>

namespace pkmsens {
namespace detail {

// Machines with more dimensions than this have no lane kernel (the scalar path serves them).
inline constexpr int kMaxLaneDims = 64;

// One block of samples of one pose.
struct ExactLaneProblem {
  // The pose: nominal platform position p (3), joint coordinates rho (3), the machine's
  // dimensions, and the scalars of the Newton test (see Machine::pose_error).
  const double* p;
  const double* rho;
  const double* dims;
  int num_dims;
  double tolerance;  // on max |g| (mm), the rounding floor included
  double lever;      // |J| bound of the jump guard: jump limit = 1e3 (lengths + lever angles) + 1e-9 L
  double bar_length;
  int max_iterations;
  // count samples: raw errors E (60 x count, parameter-major: E[k * ldE + j]) and the Newton
  // start (6 x count, parameter-major too: start[r * ldE + j]).
  std::size_t count;
  const double* E;
  std::size_t ldE;
  const double* start;
  // Outputs: dp = P - p (mm) and the rotation vector theta (rad) of sample j at out + 6 j,
  // status[j] = 1 when lane Newton converged, 0 when the sample needs the scalar path.
  double* out;
  unsigned char* status;
  // Optional (null: not wanted): the norms of a converged sample's dp and theta at norm_a[j],
  // norm_o[j], as norm3 computes them (norm3 does the lanes outside the plain formula's range).
  double* norm_a = nullptr;
  double* norm_o = nullptr;
  double (*norm3)(const double*) = nullptr;
  // Random stream 2's Newton (docs/math.md#exact-model): the chord method with the Jacobian of the
  // nominal pose (factored once per block, not per sample), and a lane stops as soon as the
  // predicted error of its last step, (contraction) x |step|, is below the double's resolution of
  // the pose, without a residual to confirm it. False: stream 1's Newton, unchanged bit for bit.
  bool nominal_chord = false;
};

// The generated machines in the order of PKMSENS_FOR_EACH_MACHINE (gen/machines.hpp); -1 when
// the machine code is not one of them (then there is no lane kernel).
int lane_machine_index(const void* machine_code);
// Runs the lane kernel of machine `index` with the current SIMD target.
void exact_lanes_simd(int index, const ExactLaneProblem& problem);

}  // namespace detail
}  // namespace pkmsens
