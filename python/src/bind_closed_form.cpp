// Closed-form probabilities for normal errors on the linear model, for a batch of poses.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/closed_form.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;
using namespace pkmsens_py;

void bind_closed_form(py::module_& m) {
  m.def("probability", [](const Machine& machine, const Array& p, const VecX& values, const std::string& distribution,
                          double k_sigma, const std::string& parameters, double position, double orientation) {
    const Tolerances tol = make_tolerances(values, distribution, k_sigma, parameters);
    check_probability_arguments(tol, position, orientation);  // once, not per pose
    py::ssize_t n;
    poses_data(p, &n);
    py::array_t<double> out = batch_array(n, {2});
    double* o = out.mutable_data();
    for_each_pose(p, [&](py::ssize_t i, const Vec3& x) {
      const auto pr = probability(machine, x, tol, position, orientation);
      o[2 * i] = pr.first;
      o[2 * i + 1] = pr.second;
    });
    return out;
  });
  // Many thresholds in one crossing: (N, Kp) and (N, Ko) arrays, each threshold's probability
  // computed once (an empty thresholds vector: a (N, 0) array, nothing computed).
  m.def(
      "probabilities",
      [](const Machine& machine, const Array& p, const VecX& values, const std::string& distribution, double k_sigma,
         const std::string& parameters, const VecX& positions, const VecX& orientations) {
        const Tolerances tol = make_tolerances(values, distribution, k_sigma, parameters);
        check_probabilities_arguments(tol, positions, orientations);  // once, not per pose
        py::ssize_t n;
        poses_data(p, &n);
        const py::ssize_t kp = positions.size(), ko = orientations.size();
        py::array_t<double> out_p = batch_array(n, {kp});
        py::array_t<double> out_o = batch_array(n, {ko});
        double* op = out_p.mutable_data();
        double* oo = out_o.mutable_data();
        for_each_pose(p, [&](py::ssize_t i, const Vec3& x) {
          const Probabilities pr = probabilities(machine, x, tol, positions, orientations);
          for (py::ssize_t j = 0; j < kp; ++j) op[i * kp + j] = pr.position[j];
          for (py::ssize_t j = 0; j < ko; ++j) oo[i * ko + j] = pr.orientation[j];
        });
        return py::make_tuple(out_p, out_o);
      },
      py::arg("machine"), py::arg("p"), py::arg("values"), py::arg("distribution"), py::arg("k_sigma"),
      py::arg("parameters"), py::arg("positions"), py::arg("orientations"));
}
