// Tolerance analysis bindings (filled in by the tolerance-analysis work).
#include "bindings.hpp"

void bind_tolerance(pybind11::module_& m) { (void)m; }
