// pybind11 module pkmsens._core: the C++ core as seen by the pure-Python package pkmsens.
// The bindings are split by concept (bind_<concept>.cpp); shared helpers in bindings.hpp.
#include <pybind11/pybind11.h>

#include <limits>

#include <pkmsens/checks.hpp>
#include <pkmsens/pkmsens.hpp>

#include "bindings.hpp"

namespace py = pybind11;

namespace pkmsens_py {

[[noreturn]] void rethrow_at(const char* name, py::ssize_t i, py::ssize_t n, const std::exception& e) {
  const std::string what =
      n == 1 ? std::string(e.what()) : std::string(name) + "[" + std::to_string(i) + "]: " + e.what();
  // The same kind of error, so that Python sees the same exception class (any other exception
  // of a batch element, e.g. std::bad_alloc, is reported as a bad input at that element).
  if (dynamic_cast<const pkmsens::UnreachablePose*>(&e)) throw pkmsens::UnreachablePose(what);
  if (dynamic_cast<const pkmsens::SingularPose*>(&e)) throw pkmsens::SingularPose(what);
  if (dynamic_cast<const pkmsens::NotConverged*>(&e)) throw pkmsens::NotConverged(what);
  throw pkmsens::InvalidArgument(what);
}

[[noreturn]] void rethrow_indexed(py::ssize_t i, py::ssize_t n, const std::exception& e) { rethrow_at("p", i, n, e); }

const double* poses_data(const Array& p, py::ssize_t* n) {
  if (p.ndim() != 2 || p.shape(1) != 3) throw pkmsens::InvalidArgument("p must have shape (N, 3)");
  *n = p.shape(0);
  return p.data();
}

py::array_t<double> batch_array(py::ssize_t n, std::vector<py::ssize_t> dims) {
  dims.insert(dims.begin(), n);
  return py::array_t<double>(dims);
}

std::uint64_t uint64_arg(const py::int_& value, const std::string& name, const std::string& allowed) {
  int overflow = 0;
  const long long s = PyLong_AsLongLongAndOverflow(value.ptr(), &overflow);
  if (overflow == 0 && s >= 0) return static_cast<std::uint64_t>(s);
  if (overflow > 0) {
    const unsigned long long u = PyLong_AsUnsignedLongLong(value.ptr());
    if (!PyErr_Occurred()) return u;
    PyErr_Clear();
  }
  PyErr_Clear();
  pkmsens::detail::fail(name, allowed, py::str(value));
}

int int_arg(const py::int_& value, const std::string& name, const std::string& allowed) {
  int overflow = 0;
  const long long s = PyLong_AsLongLongAndOverflow(value.ptr(), &overflow);
  if (overflow == 0 && s >= std::numeric_limits<int>::min() && s <= std::numeric_limits<int>::max())
    return static_cast<int>(s);
  PyErr_Clear();
  pkmsens::detail::fail(name, allowed, py::str(value));
}

pkmsens::Tolerances make_tolerances(const pkmsens::VecX& values, const std::string& distribution, double k_sigma,
                                    const std::string& parameters) {
  return pkmsens::Tolerances(pkmsens::parse_parameter_set(parameters), values,
                             pkmsens::parse_distribution(distribution), k_sigma);
}

}  // namespace pkmsens_py

namespace {

// The core's exceptions as Python classes: InvalidArgument is ValueError; UnreachablePose,
// SingularPose and NotConverged are subclasses of ValueError (so `except ValueError` still
// catches every error of a bad input or pose), exported as pkmsens.UnreachablePoseError etc.
void bind_errors(py::module_& m) {
  static py::exception<pkmsens::UnreachablePose> unreachable(m, "UnreachablePoseError", PyExc_ValueError);
  static py::exception<pkmsens::SingularPose> singular(m, "SingularPoseError", PyExc_ValueError);
  static py::exception<pkmsens::NotConverged> not_converged(m, "NotConvergedError", PyExc_ValueError);
  unreachable.doc() = "A pose out of reach of the machine (inverse kinematics has no real solution).";
  singular.doc() = "A matrix that must be inverted is singular (or too badly conditioned) at this pose.";
  not_converged.doc() = "An iteration (Newton's method on the exact model) did not converge.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const pkmsens::UnreachablePose& e) {
      PyErr_SetString(unreachable.ptr(), e.what());
    } catch (const pkmsens::InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const pkmsens::SingularPose& e) {
      PyErr_SetString(singular.ptr(), e.what());
    } catch (const pkmsens::NotConverged& e) {
      PyErr_SetString(not_converged.ptr(), e.what());
    } catch (const pkmsens::Error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "pkmsens C++ core (private; use the pkmsens package)";
  m.attr("__version__") = PKMSENS_VERSION;
  bind_errors(m);
  bind_parameters(m);
  bind_tolerance(m);
  bind_machine(m);
  bind_plugin(m);
  bind_worst_case(m);
  bind_closed_form(m);
  bind_monte_carlo(m);
  bind_gchisq(m);
  bind_calibration(m);
  bind_stiffness(m);
  bind_joint_probability(m);
  bind_drawing(m);
}
