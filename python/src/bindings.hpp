#pragma once
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

namespace pkmsens_py {
namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

const double* poses_data(const Array& p, py::ssize_t* n);
// Rethrows e as InvalidArgument, prefixed with the pose index when the batch has n > 1 poses.
[[noreturn]] void rethrow_indexed(py::ssize_t i, py::ssize_t n, const std::exception& e);
}  // namespace pkmsens_py

// Tolerance analysis: worst case, probabilities, Monte Carlo (bind_tolerance.cpp).
void bind_tolerance(pybind11::module_& m);

// Tolerance synthesis: generalized chi-square quantile and CDF derivatives (bind_synthesis.cpp).
void bind_synthesis(pybind11::module_& m);
