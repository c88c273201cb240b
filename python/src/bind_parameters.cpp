// Parameter labels, the maps from the raw errors to the paper's parameters, and the validated
// tolerances (pkmsens.Tolerances keeps the values this C++ class has checked).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/parameters.hpp>
#include <pkmsens/random.hpp>
#include <pkmsens/tolerance.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;

void bind_parameters(py::module_& m) {
  m.attr("LINKAGE_PARAMETERS") = py::cast(linkage_parameters());
  m.attr("RAW_PARAMETERS") = py::cast(raw_parameters());
  m.attr("POSITION_PARAMETERS") = py::cast(position_parameters());
  m.attr("ORIENTATION_PARAMETERS") = py::cast(orientation_parameters());
  m.attr("M33") = py::cast(MatX(M33()));
  m.attr("M18") = py::cast(MatX(M18()));
  m.attr("MAX_TOLERANCE") = kMaxTolerance;
  m.def(
      "parameter_count", [](const std::string& parameters) { return parameter_count(parse_parameter_set(parameters)); },
      py::arg("parameters"));
  m.def(
      "parameter_is_angle",
      [](const std::string& parameters) {
        const ParameterSet set = parse_parameter_set(parameters);
        std::vector<bool> out(static_cast<std::size_t>(parameter_count(set)));
        for (int k = 0; k < parameter_count(set); ++k) out[static_cast<std::size_t>(k)] = parameter_is_angle(set, k);
        return out;
      },
      py::arg("parameters"),
      "Per parameter of the set ('raw': RAW_PARAMETERS, 'paper': POSITION_PARAMETERS): whether it is an angle "
      "(rad) rather than a length (mm).");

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
