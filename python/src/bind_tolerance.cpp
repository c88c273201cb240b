// Tolerance analysis bindings: worst case, closed-form probabilities and Monte Carlo.
// The Python layer (pkmsens/_tolerance.py) validates the arguments and builds the values.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/errors.hpp>
#include <pkmsens/tolerance.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;
using pkmsens_py::Array;

namespace {

ToleranceSpec make_spec(const Eigen::VectorXd& values, const std::string& distribution, double k_sigma,
                        const std::string& parameters) {
  ToleranceSpec spec;
  spec.parameters = parse_parameter_set(parameters);
  spec.errors.tolerance = values;
  spec.errors.distribution = parse_distribution(distribution);
  spec.errors.k_sigma = k_sigma;
  spec.validate();
  return spec;
}

py::bytes exact_sum_bytes(const detail::ExactSum& sum) {
  const std::vector<std::uint32_t> d = sum.digits();
  std::string out(4 * d.size(), '\0');
  for (std::size_t i = 0; i < d.size(); ++i)
    for (int b = 0; b < 4; ++b) out[4 * i + b] = static_cast<char>((d[i] >> (8 * b)) & 0xff);
  return py::bytes(out);
}

}  // namespace

void bind_tolerance(py::module_& m) {
  py::class_<NormStats>(m, "NormStats")
      .def_readonly("mean", &NormStats::mean)
      .def_readonly("std", &NormStats::std)
      .def_readonly("min", &NormStats::min)
      .def_readonly("max", &NormStats::max)
      .def_readonly("count_le", &NormStats::count_le)
      .def_readonly("threshold", &NormStats::threshold)
      .def_readonly("p", &NormStats::p)
      .def_readonly("se", &NormStats::se)
      .def_readonly("hist_edges", &NormStats::hist_edges)
      .def_readonly("hist_density", &NormStats::hist_density)
      .def_readonly("overflow", &NormStats::overflow)
      .def_readonly("n_ok", &NormStats::n_ok)
      .def_readonly("range", &NormStats::range)
      .def_readonly("fine_counts", &NormStats::fine_counts)
      .def_property_readonly("fine_counts_array", [](const NormStats& s) {
        py::array_t<std::uint64_t> out(static_cast<py::ssize_t>(s.fine_counts.size()));
        std::copy(s.fine_counts.begin(), s.fine_counts.end(), out.mutable_data());
        return out;
      })
      // The exact sums as little-endian bytes of units 2^-1074 (int.from_bytes(..., "little")).
      .def_property_readonly("sum_bytes", [](const NormStats& s) { return exact_sum_bytes(s.sum); })
      .def_property_readonly("sum_squares_bytes", [](const NormStats& s) { return exact_sum_bytes(s.sum_squares); })
      .def("quantile", &NormStats::quantile, py::arg("q"));

  py::class_<McResult>(m, "McResult")
      .def_readonly("first_sample", &McResult::first_sample)
      .def_readonly("n", &McResult::n)
      .def_readonly("n_ok", &McResult::n_ok)
      .def_readonly("n_failed", &McResult::n_failed)
      .def_readonly("failed_indices", &McResult::failed_indices)
      .def_readonly("position", &McResult::position)
      .def_readonly("orientation", &McResult::orientation)
      .def_property_readonly("samples", [](const McResult& r) {
        // (n, 6): column i of the 6 x n matrix is row i here; a copy in C order.
        py::array_t<double> out({r.samples.cols(), r.samples.rows()});
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            out.mutable_data(), r.samples.cols(), r.samples.rows()) = r.samples.transpose();
        return out;
      })
      .def_readonly("cancelled", &McResult::cancelled)
      .def_readonly("threads", &McResult::threads)
      .def_readonly("working_bytes", &McResult::working_bytes);

  m.def("worst_case", [](const Machine& machine, const Array& p, const Eigen::VectorXd& values,
                         const std::string& distribution, double k_sigma, const std::string& parameters) {
    const ToleranceSpec spec = make_spec(values, distribution, k_sigma, parameters);
    py::ssize_t n;
    const double* in = pkmsens_py::poses_data(p, &n);
    const py::ssize_t k = values.size();
    py::array_t<double> pos(n), ori(n), pb({n, py::ssize_t(2)}), ob({n, py::ssize_t(2)}), pe({n, k}), oe({n, k});
    double *o_pos = pos.mutable_data(), *o_ori = ori.mutable_data(), *o_pb = pb.mutable_data(),
           *o_ob = ob.mutable_data(), *o_pe = pe.mutable_data(), *o_oe = oe.mutable_data();
    {
      py::gil_scoped_release release;
      for (py::ssize_t i = 0; i < n; ++i) {
        try {
          const WorstCaseResult r = worst_case(machine, Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]), spec);
          o_pos[i] = r.position;
          o_ori[i] = r.orientation;
          o_pb[2 * i] = r.position_bounds[0];
          o_pb[2 * i + 1] = r.position_bounds[1];
          o_ob[2 * i] = r.orientation_bounds[0];
          o_ob[2 * i + 1] = r.orientation_bounds[1];
          Eigen::Map<Eigen::VectorXd>(o_pe + i * k, k) = r.position_errors;
          Eigen::Map<Eigen::VectorXd>(o_oe + i * k, k) = r.orientation_errors;
        } catch (const std::exception& e) {
          pkmsens_py::rethrow_indexed(i, n, e);
        }
      }
    }
    py::dict d;
    d["position"] = pos; d["orientation"] = ori; d["position_bounds"] = pb; d["orientation_bounds"] = ob;
    d["position_errors"] = pe; d["orientation_errors"] = oe;
    return d;
  });

  m.def("probability", [](const Machine& machine, const Array& p, const Eigen::VectorXd& values,
                          const std::string& distribution, double k_sigma, const std::string& parameters,
                          double position, double orientation) {
    const ToleranceSpec spec = make_spec(values, distribution, k_sigma, parameters);
    py::ssize_t n;
    const double* in = pkmsens_py::poses_data(p, &n);
    py::array_t<double> out({n, py::ssize_t(2)});
    double* o = out.mutable_data();
    {
      py::gil_scoped_release release;
      for (py::ssize_t i = 0; i < n; ++i) {
        try {
          const auto pr = probability(machine, Vec3(in[3 * i], in[3 * i + 1], in[3 * i + 2]), spec, position,
                                      orientation);
          o[2 * i] = pr.first;
          o[2 * i + 1] = pr.second;
        } catch (const std::exception& e) {
          pkmsens_py::rethrow_indexed(i, n, e);
        }
      }
    }
    return out;
  });

  m.def("monte_carlo", [](const Machine& machine, const Eigen::Vector3d& p, const Eigen::VectorXd& values,
                          const std::string& distribution, double k_sigma, const std::string& parameters,
                          const std::string& model, std::uint64_t n, std::uint64_t seed, int threads,
                          double position, double orientation, int bins, bool keep_samples,
                          std::optional<std::function<void(std::uint64_t, std::uint64_t)>> progress,
                          bool gaussian_shortcut, double position_range, double orientation_range,
                          std::uint64_t first_sample) {
    const ToleranceSpec spec = make_spec(values, distribution, k_sigma, parameters);
    const ErrorModel em = parse_error_model(model);
    McOptions opt;
    opt.n = n;
    opt.first_sample = first_sample;
    opt.seed = seed;
    opt.threads = threads;
    opt.position_threshold = position;
    opt.orientation_threshold = orientation;
    opt.bins = bins;
    opt.keep_samples = keep_samples;
    opt.position_range = position_range;  // 0: automatic
    opt.orientation_range = orientation_range;
    bool interrupted = false;
    // Runs on the calling thread while the workers compute: checks Ctrl-C, reports progress.
    opt.progress = [&](std::uint64_t done, std::uint64_t total) {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) {
        interrupted = true;
        return false;
      }
      if (progress) {
        try {
          (*progress)(done, total);
        } catch (py::error_already_set& e) {
          e.restore();
          interrupted = true;
          return false;
        }
      }
      return true;
    };
    McResult result;
    {
      py::gil_scoped_release release;
      result = monte_carlo(machine, p, spec, em, opt, gaussian_shortcut);
    }
    if (interrupted) throw py::error_already_set();
    return result;
  },
  py::arg("machine"), py::arg("p"), py::arg("values"), py::arg("distribution"), py::arg("k_sigma"),
  py::arg("parameters"), py::arg("model"), py::arg("n"), py::arg("seed"), py::arg("threads"),
  py::arg("position"), py::arg("orientation"), py::arg("bins"), py::arg("keep_samples"),
  py::arg("progress"), py::arg("gaussian_shortcut"), py::arg("position_range") = 0.0,
  py::arg("orientation_range") = 0.0, py::arg("first_sample") = 0);
}
