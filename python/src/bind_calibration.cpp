// Calibration bindings: the real machine (exact model with given errors: forward kinematics,
// compensation, exact Jacobians) and the measurement residuals with the identification Jacobian.
// The Python layer (pkmsens/_real_machine.py, pkmsens/measurements.py, pkmsens/_calibration.py)
// converts types and shapes; the values are checked here, in C++.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/calibration.hpp>
#include <pkmsens/errors.hpp>
#include <pkmsens/identification.hpp>
#include <pkmsens/real_machine.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;
using pkmsens_py::Array;

namespace {

const double* rows3(const Array& a, const char* name, py::ssize_t* n) {
  if (a.ndim() != 2 || a.shape(1) != 3) throw InvalidArgument(std::string(name) + " must have shape (N, 3)");
  *n = a.shape(0);
  return a.data();
}

MeasurementSet make_set(const py::array_t<int, py::array::c_style | py::array::forcecast>& kind, const Array& rho,
                        const Array& rho_b, const Array& value, const Array& sigma, const Array& sigma_angle) {
  MeasurementSet s;
  const py::ssize_t n = kind.size();
  if (kind.ndim() != 1) throw InvalidArgument("kind must have shape (N,)");
  if (rho.ndim() != 2 || rho.shape(0) != n || rho.shape(1) != 3) throw InvalidArgument("rho must have shape (N, 3)");
  if (rho_b.ndim() != 2 || rho_b.shape(0) != n || rho_b.shape(1) != 3)
    throw InvalidArgument("rho_b must have shape (N, 3)");
  if (value.ndim() != 2 || value.shape(0) != n || value.shape(1) != 6)
    throw InvalidArgument("value must have shape (N, 6)");
  if (sigma.ndim() != 1 || sigma.shape(0) != n) throw InvalidArgument("sigma must have shape (N,)");
  if (sigma_angle.ndim() != 1 || sigma_angle.shape(0) != n) throw InvalidArgument("sigma_angle must have shape (N,)");
  s.kind.assign(kind.data(), kind.data() + n);
  s.rho = Eigen::Map<const RowMatrixX3>(rho.data(), n, 3);
  s.rho_b = Eigen::Map<const RowMatrixX3>(rho_b.data(), n, 3);
  s.value = Eigen::Map<const RowMatrixX6>(value.data(), n, 6);
  s.sigma = Eigen::Map<const Eigen::VectorXd>(sigma.data(), n);
  s.sigma_angle = Eigen::Map<const Eigen::VectorXd>(sigma_angle.data(), n);
  return s;
}

py::dict observability_dict(const Observability& o) {
  py::dict d;
  d["O1"] = o.O1;
  d["O2"] = o.O2;
  d["O3"] = o.O3;
  d["O4"] = o.O4;
  d["O5"] = o.O5;
  return d;
}

}  // namespace

void bind_calibration(py::module_& m) {
  m.attr("NUM_NUISANCE") = kNumNuisance;
  m.attr("CALIBRATION_PARAMETERS") = py::cast(calibration_parameters());
  m.def(
      "calibration_scale", [](const Machine& machine) { return calibration_scale(machine); }, py::arg("machine"),
      "The scale of each of the 69 calibration parameters: 1 for a length (mm), 1 / L for an angle (rad).");
  m.def(
      "observability",
      [](const VecX& singular_values, int rows) { return observability_dict(observability(singular_values, rows)); },
      py::arg("singular_values"), py::arg("rows"),
      "The observability indices O1-O5 of the nonzero singular values (descending) of a Jacobian with `rows` rows.");
  m.def(
      "identifiability",
      [](const RowMatrix& K, const std::vector<int>& columns, const VecX& scale, double rtol) {
        Identifiability r;
        {
          py::gil_scoped_release release;
          r = identifiability(K, columns, scale, rtol);
        }
        py::dict d;
        d["rank"] = r.rank;
        d["singular_values"] = r.singular_values;
        d["condition_number"] = r.condition_number;
        d["observability"] = observability_dict(r.observability);
        d["parameters"] = r.parameters;
        d["base_parameters"] = r.base_parameters;
        d["unidentifiable"] = r.unidentifiable;
        d["combinations"] = r.combinations;
        d["covariance"] = r.covariance;
        d["rows"] = r.rows;
        d["null_space"] = r.null_space;
        return d;
      },
      py::arg("K"), py::arg("columns"), py::arg("scale"), py::arg("rtol") = 1e-8,
      "What the measurements behind the identification Jacobian K (rows x 69) can tell apart "
      "(pkmsens/calibration.hpp): rank, singular values, base parameters, the null space, the "
      "combinations in words, the base parameters' covariance.");

  py::class_<RealMachine>(m, "RealMachine")
      .def(py::init([](const Machine& nominal, const Eigen::VectorXd& errors) {
             if (errors.size() != kNumRaw) throw InvalidArgument("errors must have shape (60,)");
             return RealMachine(nominal, errors);
           }),
           py::arg("nominal"), py::arg("errors"))
      .def_property_readonly("errors", [](const RealMachine& self) { return Eigen::VectorXd(self.errors()); })
      .def("pose",
           [](const RealMachine& self, const Array& rho) {
             py::ssize_t n;
             const double* in = rows3(rho, "rho", &n);
             py::array_t<double> P({n, py::ssize_t(3)}), th({n, py::ssize_t(3)});
             double *oP = P.mutable_data(), *oth = th.mutable_data();
             {
               py::gil_scoped_release release;
               pkmsens_py::InterruptCheck interrupted;
               for (py::ssize_t i = 0; i < n; ++i) {
                 interrupted(i);
                 try {
                   const RealPose x = self.pose(Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]));
                   Eigen::Map<Vec3>(oP + 3 * i) = x.position;
                   Eigen::Map<Vec3>(oth + 3 * i) = x.theta;
                 } catch (const std::exception& e) {
                   pkmsens_py::rethrow_at("rho", i, n, e);
                 }
               }
             }
             return py::make_tuple(P, th);
           })
      .def(
          "inverse_kinematics",
          [](const RealMachine& self, const Array& p, double tolerance, int max_iterations) {
            py::ssize_t n;
            const double* in = rows3(p, "p", &n);
            py::array_t<double> out({n, py::ssize_t(3)});
            double* o = out.mutable_data();
            {
              py::gil_scoped_release release;
              pkmsens_py::InterruptCheck interrupted;
              for (py::ssize_t i = 0; i < n; ++i) {
                interrupted(i);
                try {
                  Eigen::Map<Vec3>(o + 3 * i) =
                      self.inverse_kinematics(Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]), tolerance, max_iterations);
                } catch (const std::exception& e) {
                  pkmsens_py::rethrow_at("p", i, n, e);
                }
              }
            }
            return out;
          },
          py::arg("p"), py::arg("tolerance") = 1e-10, py::arg("max_iterations") = 20)
      .def("jacobian", [](const RealMachine& self, const Array& rho) {
        py::ssize_t n;
        const double* in = rows3(rho, "rho", &n);
        py::array_t<double> J({n, py::ssize_t(6), py::ssize_t(60)}), Jr({n, py::ssize_t(3), py::ssize_t(3)});
        double *oJ = J.mutable_data(), *oJr = Jr.mutable_data();
        {
          py::gil_scoped_release release;
          pkmsens_py::InterruptCheck interrupted;
          for (py::ssize_t i = 0; i < n; ++i) {
            interrupted(i);
            try {
              Mat6x60 X;
              Mat3 R;
              self.jacobian(Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]), &X, &R);
              Eigen::Map<Eigen::Matrix<double, 6, 60, Eigen::RowMajor>>(oJ + 360 * i) = X;
              Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(oJr + 9 * i) = R;
            } catch (const std::exception& e) {
              pkmsens_py::rethrow_at("rho", i, n, e);
            }
          }
        }
        return py::make_tuple(J, Jr);
      });

  m.def(
      "calibration_residuals",
      [](const RealMachine& machine, const py::array_t<int, py::array::c_style | py::array::forcecast>& kind,
         const Array& rho, const Array& rho_b, const Array& value, const Array& sigma, const Array& sigma_angle,
         const Eigen::VectorXd& nuisance, bool jacobian) -> py::tuple {
        if (nuisance.size() != kNumNuisance) throw InvalidArgument("nuisance must have shape (9,)");
        const MeasurementSet s = make_set(kind, rho, rho_b, value, sigma, sigma_angle);
        Eigen::VectorXd r;
        RowMatrix K;
        {
          py::gil_scoped_release release;
          calibration_residuals(machine, s, Vec9(nuisance), &r, jacobian ? &K : nullptr);
        }
        if (!jacobian) return py::tuple(py::make_tuple(r, py::none()));
        return py::tuple(py::make_tuple(r, K));
      },
      py::arg("machine"), py::arg("kind"), py::arg("rho"), py::arg("rho_b"), py::arg("value"), py::arg("sigma"),
      py::arg("sigma_angle"), py::arg("nuisance"), py::arg("jacobian"));
}
