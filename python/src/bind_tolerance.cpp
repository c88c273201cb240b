// The validated tolerances (pkmsens/tolerance.hpp): pkmsens.Tolerances keeps the values this C++
// class has checked.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/random.hpp>
#include <pkmsens/tolerance.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;

void bind_tolerance(py::module_& m) {
  py::class_<Tolerances>(m, "Tolerances")
      .def(py::init([](const std::string& parameters, const VecX& values, const std::string& distribution,
                       double k_sigma, int stream) {
             const ParameterSet set = parse_parameter_set(parameters);
             Tolerances tolerances(set, values, parse_distribution(distribution), k_sigma, stream);
             check_tolerance_limit(tolerances, false);  // the package's limit, kMaxTolerance
             return tolerances;
           }),
           py::arg("parameters"), py::arg("values"), py::arg("distribution"), py::arg("k_sigma"), py::arg("stream") = 1)
      .def_static(
          "by_kind",
          [](double length, double angle, const std::string& distribution, double k_sigma,
             const std::string& parameters, int stream) {
            const ParameterSet set = parse_parameter_set(parameters);
            Tolerances tolerances =
                Tolerances::by_kind(length, angle, parse_distribution(distribution), k_sigma, set, stream);
            check_tolerance_limit(tolerances, true);
            return tolerances;
          },
          py::arg("length"), py::arg("angle"), py::arg("distribution"), py::arg("k_sigma"), py::arg("parameters"),
          py::arg("stream") = 1)
      .def_property_readonly("values", [](const Tolerances& t) { return VecX(t.values()); })
      .def_property_readonly("parameters", [](const Tolerances& t) { return to_string(t.parameters()); })
      .def_property_readonly("distribution", [](const Tolerances& t) { return to_string(t.distribution()); })
      .def_property_readonly("k_sigma", &Tolerances::k_sigma)
      .def_property_readonly("stream", &Tolerances::stream);
}
