// pybind11 module pkmsens._core: the C++ core as seen by the pure-Python package pkmsens.
// Poses arrive as C-contiguous float64 arrays of shape (N, 3) (the Python layer validates and
// converts); every batch loop runs in C++ with the GIL released.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/pkmsens.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;

namespace pkmsens_py {

std::string index_prefix(py::ssize_t i) { return "p[" + std::to_string(i) + "]: "; }

[[noreturn]] void rethrow_indexed(py::ssize_t i, py::ssize_t n, const std::exception& e) {
  if (n == 1) throw InvalidArgument(e.what());
  throw InvalidArgument(index_prefix(i) + e.what());
}

const double* poses_data(const Array& p, py::ssize_t* n) {
  if (p.ndim() != 2 || p.shape(1) != 3) throw InvalidArgument("p must have shape (N, 3)");
  *n = p.shape(0);
  return p.data();
}

}  // namespace pkmsens_py

using namespace pkmsens_py;

namespace {

// Evaluates f(pose) -> Eigen matrix (R x C) for each of N poses into an (N, R, C) array
// ((N, R) when C == 1), with the GIL released.
template <int R, int C, class F>
py::array_t<double> batch(const Array& p, F&& f) {
  py::ssize_t n;
  const double* in = poses_data(p, &n);
  std::vector<py::ssize_t> shape = {n, R};
  if (C != 1) shape.push_back(C);
  py::array_t<double> out(shape);
  double* o = out.mutable_data();
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < n; ++i) {
      try {
        const Eigen::Matrix<double, R, C> m = f(Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]));
        if (!m.allFinite())
          throw InvalidArgument("the result overflows at this pose (dimensions or pose too extreme)");
        Eigen::Map<Eigen::Matrix<double, R, C, (C == 1 ? Eigen::ColMajor : Eigen::RowMajor)>>(
            o + i * R * C) = m;
      } catch (const std::exception& e) {
        rethrow_indexed(i, n, e);
      }
    }
  }
  return out;
}

py::dict machine_info(const MachineCode& c) {
  py::dict info;
  info["name"] = c.name;
  info["class_name"] = c.class_name;
  info["description"] = c.description;
  info["source"] = c.source;
  py::list dims;
  for (int k = 0; k < c.num_dims; ++k) {
    py::dict d;
    d["name"] = c.dims[k].name;
    d["default"] = c.dims[k].default_value;
    d["doc"] = c.dims[k].doc;
    d["derived"] = c.dims[k].has_derived_default;
    dims.append(d);
  }
  info["dimensions"] = dims;
  py::dict ws;
  ws["type"] = c.workspace.type == WorkspaceType::box ? "box" : "cylinder";
  ws["lo"] = py::make_tuple(c.workspace.lo[0], c.workspace.lo[1], c.workspace.lo[2]);
  ws["hi"] = py::make_tuple(c.workspace.hi[0], c.workspace.hi[1], c.workspace.hi[2]);
  ws["radius"] = c.workspace.radius;
  info["workspace"] = ws;
  py::dict pts;
  for (int k = 0; k < c.num_points; ++k)
    pts[c.points[k].name] = py::make_tuple(c.points[k].xyz[0], c.points[k].xyz[1], c.points[k].xyz[2]);
  info["points"] = pts;
  return info;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "pkmsens C++ core (private; use the pkmsens package)";
  m.attr("__version__") = PKMSENS_VERSION;

  m.attr("LINKAGE_PARAMETERS") = py::cast(linkage_parameters());
  m.attr("RAW_PARAMETERS") = py::cast(raw_parameters());
  m.attr("POSITION_PARAMETERS") = py::cast(position_parameters());
  m.attr("ORIENTATION_PARAMETERS") = py::cast(orientation_parameters());
  m.attr("M33") = py::cast(Eigen::MatrixXd(M33()));
  m.attr("M18") = py::cast(Eigen::MatrixXd(M18()));

  m.def("machines", [] {
    py::list out;
    for (const MachineCode* c : Machine::available()) out.append(machine_info(*c));
    return out;
  }, "Information on every generated machine.");

  py::class_<Machine>(m, "Machine")
      .def(py::init([](const std::string& name, const std::map<std::string, double>& dims) {
             return Machine::create(name, dims);
           }),
           py::arg("name"), py::arg("dims"))
      .def_property_readonly("name", &Machine::name)
      .def_property_readonly("info", [](const Machine& self) { return machine_info(self.code()); })
      .def_property_readonly("dims", [](const Machine& self) {
        py::dict d;
        for (int k = 0; k < self.code().num_dims; ++k) d[self.code().dims[k].name] = self.dims()[k];
        return d;
      })
      .def_property_readonly("leg_frames", [](const Machine& self) {
        std::vector<Mat3> v = {self.leg_frame(0), self.leg_frame(1), self.leg_frame(2)};
        return v;
      })
      .def("inverse_kinematics", [](const Machine& self, const Array& p) {
        return batch<3, 1>(p, [&](const Vec3& x) { return self.inverse_kinematics(x); });
      })
      .def("forward_kinematics", [](const Machine& self, const Array& rho) {
        return batch<3, 1>(rho, [&](const Vec3& x) { return self.forward_kinematics(x); });
      })
      .def("velocity_transmission_factors", [](const Machine& self, const Array& p) {
        return batch<3, 1>(p, [&](const Vec3& x) { return self.velocity_transmission_factors(x); });
      })
      .def("linkage_sensitivity", [](const Machine& self, const Array& p) {
        return batch<3, 18>(p, [&](const Vec3& x) { return self.linkage_sensitivity(x); });
      })
      .def("raw_jacobian", [](const Machine& self, const Array& p) {
        return batch<6, 60>(p, [&](const Vec3& x) { return self.raw_jacobian(x); });
      })
      .def("dvm", [](const Machine& self, const Array& p) {
        py::ssize_t n;
        const double* in = poses_data(p, &n);
        py::array_t<double> J({n, py::ssize_t(3), py::ssize_t(33)}), Jt({n, py::ssize_t(3), py::ssize_t(18)}),
            Jpp({n, py::ssize_t(3), py::ssize_t(21)}), Jpt({n, py::ssize_t(3), py::ssize_t(18)}),
            Jr({n, py::ssize_t(3), py::ssize_t(60)}), Jtr({n, py::ssize_t(3), py::ssize_t(60)});
        double *oJ = J.mutable_data(), *oJt = Jt.mutable_data(), *oJpp = Jpp.mutable_data(),
               *oJpt = Jpt.mutable_data(), *oJr = Jr.mutable_data(), *oJtr = Jtr.mutable_data();
        {
          py::gil_scoped_release release;
          constexpr int RM = Eigen::RowMajor;
          for (py::ssize_t i = 0; i < n; ++i) {
            try {
              const DvmResult r = self.dvm(Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]));
              if (!r.J.allFinite() || !r.J_theta.allFinite() || !r.J_raw.allFinite() || !r.J_theta_raw.allFinite())
                throw InvalidArgument("the result overflows at this pose (dimensions or pose too extreme)");
              Eigen::Map<Eigen::Matrix<double, 3, 33, RM>>(oJ + i * 99) = r.J;
              Eigen::Map<Eigen::Matrix<double, 3, 18, RM>>(oJt + i * 54) = r.J_theta;
              Eigen::Map<Eigen::Matrix<double, 3, 21, RM>>(oJpp + i * 63) = r.J_pp;
              Eigen::Map<Eigen::Matrix<double, 3, 18, RM>>(oJpt + i * 54) = r.J_ptheta;
              Eigen::Map<Eigen::Matrix<double, 3, 60, RM>>(oJr + i * 180) = r.J_raw;
              Eigen::Map<Eigen::Matrix<double, 3, 60, RM>>(oJtr + i * 180) = r.J_theta_raw;
            } catch (const std::exception& e) {
              rethrow_indexed(i, n, e);
            }
          }
        }
        py::dict d;
        d["J"] = J; d["J_theta"] = Jt; d["J_pp"] = Jpp; d["J_ptheta"] = Jpt;
        d["J_raw"] = Jr; d["J_theta_raw"] = Jtr;
        return d;
      })
      .def("mu", [](const Machine& self, const Array& p) {
        return batch<11, 1>(p, [&](const Vec3& x) { return self.mu(x); });
      })
      .def("nu", [](const Machine& self, const Array& p) {
        return batch<6, 1>(p, [&](const Vec3& x) { return self.nu(x); });
      })
      .def("nu_small_angle", [](const Machine& self, const Array& p) {
        return batch<6, 1>(p, [&](const Vec3& x) { return self.nu_small_angle(x); });
      })
      .def("pose_error", [](const Machine& self, const Array& p, const Array& errors) {
        py::ssize_t n;
        const double* in = poses_data(p, &n);
        if (errors.ndim() != 2 || errors.shape(1) != kNumRaw || (errors.shape(0) != n && errors.shape(0) != 1))
          throw InvalidArgument("errors must have shape (60,) or (N, 60)");
        const double* e = errors.data();
        const bool shared = errors.shape(0) == 1;
        py::array_t<double> dp({n, py::ssize_t(3)}), th({n, py::ssize_t(3)});
        double *odp = dp.mutable_data(), *oth = th.mutable_data();
        {
          py::gil_scoped_release release;
          for (py::ssize_t i = 0; i < n; ++i) {
            try {
              const PoseError r = self.pose_error(Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]),
                                                  Eigen::Map<const Vec60>(e + (shared ? 0 : 60 * i)));
              Eigen::Map<Vec3>(odp + 3 * i) = r.dp;
              Eigen::Map<Vec3>(oth + 3 * i) = r.theta;
            } catch (const std::exception& ex) {
              rethrow_indexed(i, n, ex);
            }
          }
        }
        return py::make_tuple(dp, th);
      });

  bind_tolerance(m);
  bind_synthesis(m);
}
