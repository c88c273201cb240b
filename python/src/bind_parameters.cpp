// Parameter labels, the maps from the raw errors to the paper's parameters, and which parameters
// are angles (pkmsens/parameters.hpp).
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
}
