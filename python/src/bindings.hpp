#pragma once
// Shared helpers of the pybind11 module pkmsens._core (one bind_<concept>.cpp per concept).
// Poses arrive as C-contiguous float64 arrays of shape (N, 3) (the Python layer converts
// types and shapes); every batch loop runs in C++ with the GIL released (for_each_pose).
#include <chrono>
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <pkmsens/errors.hpp>
#include <pkmsens/tolerance.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens_py {
namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The data of an (N, 3) array of poses and N; InvalidArgument for any other shape.
const double* poses_data(const Array& p, py::ssize_t* n);
// Rethrows e as the same kind of pkmsens error (InvalidArgument for any other exception), its
// message prefixed with the element "name[i]: " when the batch has n > 1 elements.
[[noreturn]] void rethrow_at(const char* name, py::ssize_t i, py::ssize_t n, const std::exception& e);
// rethrow_at("p", i, n, e): an error at pose i of a batch of poses.
[[noreturn]] void rethrow_indexed(py::ssize_t i, py::ssize_t n, const std::exception& e);

// Ctrl-C in a batched loop that runs with the GIL released: call it with the loop index; every
// 16 iterations it reads the clock, and every 50 ms it takes the GIL to run Python's signal
// handlers, throwing py::error_already_set (KeyboardInterrupt) when one raised. A batch stops
// within about 50 ms plus one iteration.
class InterruptCheck {
 public:
  void operator()(py::ssize_t i) {
    if ((i & 15) != 15) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(50)) return;
    last_ = now;
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

// The one batched pose loop: calls f(i, pose) for each pose i of p (shape (N, 3)) with the GIL
// released; an exception at pose i is rethrown by rethrow_indexed. Returns N.
// Ctrl-C is honoured (InterruptCheck).
template <class F>
py::ssize_t for_each_pose(const Array& p, F&& f) {
  py::ssize_t n;
  const double* in = poses_data(p, &n);
  py::gil_scoped_release release;
  InterruptCheck interrupted;
  for (py::ssize_t i = 0; i < n; ++i) {
    interrupted(i);
    try {
      f(i, pkmsens::Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]));
    } catch (const std::exception& e) {
      rethrow_indexed(i, n, e);
    }
  }
  return n;
}

// An uninitialised float64 array of shape (n, dims...) (dims may be empty: shape (n,)).
py::array_t<double> batch_array(py::ssize_t n, std::vector<py::ssize_t> dims);

// Copies the R x C matrix m into row i of an (N, R, C) array (row-major), or of (N, R) for C == 1.
template <class M>
void store(double* out, py::ssize_t i, const M& m) {
  constexpr int R = M::RowsAtCompileTime, C = M::ColsAtCompileTime;
  Eigen::Map<Eigen::Matrix<double, R, C, (C == 1 ? Eigen::ColMajor : Eigen::RowMajor)>>(out + i * R * C) = m;
}

// Evaluates f(pose) -> Eigen matrix (R x C) for each of N poses into an (N, R, C) array
// ((N, R) when C == 1); a result that is not finite throws InvalidArgument.
template <int R, int C, class F>
py::array_t<double> batch(const Array& p, F&& f) {
  py::ssize_t n;
  poses_data(p, &n);
  py::array_t<double> out = C == 1 ? batch_array(n, {R}) : batch_array(n, {R, C});
  double* o = out.mutable_data();
  for_each_pose(p, [&](py::ssize_t i, const pkmsens::Vec3& x) {
    const Eigen::Matrix<double, R, C> m = f(x);
    if (!m.allFinite())
      throw pkmsens::InvalidArgument("the result overflows at this pose (dimensions or pose too extreme)");
    store(o, i, m);
  });
  return out;
}

// A Python int as the integer type of an option; InvalidArgument "NAME must be ALLOWED, got V"
// when it does not fit (the option's own checks in C++ then check its range).
std::uint64_t uint64_arg(const py::int_& value, const std::string& name, const std::string& allowed);
int int_arg(const py::int_& value, const std::string& name, const std::string& allowed);

// Validated tolerances from the arguments of the Python wrappers (pkmsens/_tolerance.py).
pkmsens::Tolerances make_tolerances(const pkmsens::VecX& values, const std::string& distribution, double k_sigma,
                                    const std::string& parameters);

}  // namespace pkmsens_py

// One function per concept, called by module.cpp.
void bind_parameters(pybind11::module_& m);   // parameter labels and maps (bind_parameters.cpp)
void bind_tolerance(pybind11::module_& m);    // Tolerances (bind_tolerance.cpp)
void bind_machine(pybind11::module_& m);      // machines, kinematics, sensitivity (bind_machine.cpp)
void bind_plugin(pybind11::module_& m);       // machines loaded at runtime (bind_plugin.cpp)
void bind_worst_case(pybind11::module_& m);   // worst case (bind_worst_case.cpp)
void bind_closed_form(pybind11::module_& m);  // closed-form probabilities (bind_closed_form.cpp)
void bind_monte_carlo(pybind11::module_& m);  // Monte Carlo (bind_monte_carlo.cpp)
void bind_gchisq(pybind11::module_& m);       // gchisq: batched CDF, quantile, CDF derivatives (bind_gchisq.cpp)
void bind_calibration(
    pybind11::module_& m);  // calibration: real machine, residuals, identification Jacobian (bind_calibration.cpp)
void bind_stiffness(
    pybind11::module_& m);  // stiffness: elastic data, Cartesian stiffness, deflection (bind_stiffness.cpp)
void bind_drawing(pybind11::module_& m);  // drawing names of the raw errors (bind_drawing.cpp)
void bind_joint_probability(
    pybind11::module_& m);  // joint position-orientation probability (bind_joint_probability.cpp)
