// Parameter labels and the maps from the raw errors to the paper's parameters.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/parameters.hpp>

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
}
