// Exact worst case over the tolerance box, for a batch of poses.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/worst_case.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;
using namespace pkmsens_py;

void bind_worst_case(py::module_& m) {
  m.def("worst_case", [](const Machine& machine, const Array& p, const VecX& values, const std::string& distribution,
                         double k_sigma, const std::string& parameters) {
    const Tolerances tol = make_tolerances(values, distribution, k_sigma, parameters);
    py::ssize_t n;
    poses_data(p, &n);
    const py::ssize_t k = values.size();
    py::array_t<double> pos = batch_array(n, {}), ori = batch_array(n, {}), pb = batch_array(n, {2}),
                        ob = batch_array(n, {2}), pe = batch_array(n, {k}), oe = batch_array(n, {k});
    double *o_pos = pos.mutable_data(), *o_ori = ori.mutable_data(), *o_pb = pb.mutable_data(),
           *o_ob = ob.mutable_data(), *o_pe = pe.mutable_data(), *o_oe = oe.mutable_data();
    for_each_pose(p, [&](py::ssize_t i, const Vec3& x) {
      const WorstCase r = worst_case(machine, x, tol);
      o_pos[i] = r.position;
      o_ori[i] = r.orientation;
      o_pb[2 * i] = r.position_bounds[0];
      o_pb[2 * i + 1] = r.position_bounds[1];
      o_ob[2 * i] = r.orientation_bounds[0];
      o_ob[2 * i + 1] = r.orientation_bounds[1];
      Eigen::Map<VecX>(o_pe + i * k, k) = r.position_errors;
      Eigen::Map<VecX>(o_oe + i * k, k) = r.orientation_errors;
    });
    py::dict d;
    d["position"] = pos;
    d["orientation"] = ori;
    d["position_bounds"] = pb;
    d["orientation_bounds"] = ob;
    d["position_errors"] = pe;
    d["orientation_errors"] = oe;
    return d;
  });
}
