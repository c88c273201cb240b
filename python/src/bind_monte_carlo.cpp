// Monte Carlo: the result classes and monte_carlo() at one pose (the Python layer loops over
// a batch); Ctrl-C and the progress callback are served from the calling thread.
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <pkmsens/checks.hpp>
#include <pkmsens/monte_carlo.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;
using namespace pkmsens_py;

namespace {

// The exact sum as little-endian bytes of units 2^-1074 (int.from_bytes(..., "little")).
py::bytes exact_sum_bytes(const detail::ExactSum& sum) {
  const std::vector<std::uint32_t> d = sum.digits();
  std::size_t top = d.size();  // the significant digits only (the value is the same)
  while (top > 0 && d[top - 1] == 0) --top;
  std::string out(4 * top, '\0');
  for (std::size_t i = 0; i < top; ++i)
    for (int b = 0; b < 4; ++b) out[4 * i + b] = static_cast<char>((d[i] >> (8 * b)) & 0xff);
  return py::bytes(out);
}

// Everything the Python NormData keeps, in one call (a batch converts many results):
// (fine_bins, fine_index, fine_count, overflow, count_le, min, max, sum bytes, sum_squares bytes).
py::tuple norm_state(const NormStats& s) {
  py::array_t<std::uint32_t> index(static_cast<py::ssize_t>(s.fine_index.size()));
  std::copy(s.fine_index.begin(), s.fine_index.end(), index.mutable_data());
  py::array_t<std::uint64_t> count(static_cast<py::ssize_t>(s.fine_count.size()));
  std::copy(s.fine_count.begin(), s.fine_count.end(), count.mutable_data());
  return py::make_tuple(s.fine_bins, index, count, s.overflow, s.count_le, s.min, s.max, exact_sum_bytes(s.sum),
                        exact_sum_bytes(s.sum_squares));
}

// (n, 6) C-order copy of the kept samples (column i of the 6 x n matrix is row i here).
py::array_t<double> samples_array(const MonteCarloResult& r) {
  py::array_t<double> out({r.samples.cols(), r.samples.rows()});
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      out.mutable_data(), r.samples.cols(), r.samples.rows()) = r.samples.transpose();
  return out;
}

// Everything the Python MonteCarloResult keeps, in one call: (first_sample, n, n_ok, n_failed,
// failed_indices int64, threads, cancelled, working_bytes, samples (n, 6) or None,
// (position threshold, orientation threshold), (position range, orientation range),
// position state, orientation state) (norm_state).
py::tuple result_state(const MonteCarloResult& r) {
  py::array_t<std::int64_t> failed(static_cast<py::ssize_t>(r.failed_indices.size()));
  std::copy(r.failed_indices.begin(), r.failed_indices.end(), failed.mutable_data());
  py::object samples = r.samples.size() ? py::object(samples_array(r)) : py::object(py::none());
  return py::make_tuple(r.first_sample, r.n, r.n_ok, r.n_failed, failed, r.threads, r.cancelled, r.working_bytes,
                        samples, py::make_tuple(r.position.threshold, r.orientation.threshold),
                        py::make_tuple(r.position.range, r.orientation.range), norm_state(r.position),
                        norm_state(r.orientation));
}

// Python's arguments as MonteCarloOptions (for monte_carlo and monte_carlo_batch): the conversions
// are checked here, the values by monte_carlo() (the options' own checks, with the same vocabulary
// of messages); None thresholds and ranges become the options' NaN and 0.
MonteCarloOptions options_from_python(const std::string& model, const py::int_& n, const py::int_& seed,
                                      const py::int_& threads, std::optional<double> position,
                                      std::optional<double> orientation, const py::int_& bins, bool keep_samples,
                                      bool gaussian_shortcut, std::optional<std::array<double, 2>> histogram_range,
                                      const py::int_& first_sample, const py::int_& stream) {
  MonteCarloOptions opt;
  opt.stream = int_arg(stream, "MonteCarloOptions.stream", "1 or 2 (0: the tolerances' stream)");
  opt.model = parse_error_model(model);
  opt.gaussian_shortcut = gaussian_shortcut;
  opt.n = uint64_arg(n, "MonteCarloOptions.n", "in [1, 2^53]");
  opt.first_sample = uint64_arg(first_sample, "MonteCarloOptions.first_sample", "in [0, 2^62]");
  opt.seed = uint64_arg(seed, "MonteCarloOptions.seed", "in [0, 2^64)");
  opt.threads = int_arg(threads, "MonteCarloOptions.threads",
                        "in [0, " + std::to_string(kMaxThreads) + "] (0 = all hardware threads)");
  opt.bins = int_arg(bins, "MonteCarloOptions.bins", "in [1, 1000000]");
  // None: no probability (NaN for the options, which take NaN as "none"); so a given
  // threshold is checked here, with None among what is allowed.
  if (position) detail::check_nonnegative(*position, "MonteCarloOptions.position", "a threshold in mm, or None");
  if (orientation)
    detail::check_nonnegative(*orientation, "MonteCarloOptions.orientation", "a threshold in rad, or None");
  opt.position = position.value_or(std::numeric_limits<double>::quiet_NaN());
  opt.orientation = orientation.value_or(std::numeric_limits<double>::quiet_NaN());
  opt.keep_samples = keep_samples;
  // None: chosen automatically (0 for monte_carlo()); a given range must be representable.
  opt.histogram_range = {0.0, 0.0};
  if (histogram_range) {
    const char* names[2] = {"histogram_range[0]", "histogram_range[1]"};
    const char* units[2] = {" (mm)", " (rad)"};
    for (int k = 0; k < 2; ++k) {
      const double r = (*histogram_range)[k];
      if (!(std::isfinite(r) && r >= 1e-250))
        detail::fail(std::string("MonteCarloOptions.") + names[k], std::string("finite and >= 1e-250") + units[k],
                     detail::show(r));
    }
    opt.histogram_range = *histogram_range;
  }
  return opt;
}

// The options' progress hook for a call from Python (run on the calling thread, with the GIL):
// stops on Ctrl-C or when the Python progress callback raises (interrupted = true; the Python
// error is kept for the caller to raise), otherwise reports (done, total) to the callback.
std::function<bool(std::uint64_t, std::uint64_t)> python_progress(
    const std::optional<std::function<void(std::uint64_t, std::uint64_t)>>& progress, bool& interrupted) {
  return [&progress, &interrupted](std::uint64_t done, std::uint64_t total) {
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
}

}  // namespace

void bind_monte_carlo(py::module_& m) {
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
      .def_readonly("scale_exp", &NormStats::scale_exp)
      .def_readonly("fine_bins", &NormStats::fine_bins)
      .def("quantile", &NormStats::quantile, py::arg("q"));

  py::class_<MonteCarloResult>(m, "MonteCarloResult")
      .def_readonly("first_sample", &MonteCarloResult::first_sample)
      .def_readonly("n", &MonteCarloResult::n)
      .def_readonly("n_ok", &MonteCarloResult::n_ok)
      .def_readonly("n_failed", &MonteCarloResult::n_failed)
      .def_readonly("failed_indices", &MonteCarloResult::failed_indices)
      .def_readonly("position", &MonteCarloResult::position)
      .def_readonly("orientation", &MonteCarloResult::orientation)
      .def_property_readonly("samples", &samples_array)
      .def_property_readonly("state", &result_state)
      .def_readonly("cancelled", &MonteCarloResult::cancelled)
      .def_readonly("threads", &MonteCarloResult::threads)
      .def_readonly("working_bytes", &MonteCarloResult::working_bytes)
      .def_property_readonly("p_position", &MonteCarloResult::p_position)
      .def_property_readonly("p_orientation", &MonteCarloResult::p_orientation)
      .def_property_readonly("se_position", &MonteCarloResult::se_position)
      .def_property_readonly("se_orientation", &MonteCarloResult::se_orientation);

  m.def(
      "monte_carlo",
      [](const Machine& machine, const Vec3& p, const VecX& values, const std::string& distribution, double k_sigma,
         const std::string& parameters, const std::string& model, const py::int_& n, const py::int_& seed,
         const py::int_& threads, std::optional<double> position, std::optional<double> orientation,
         const py::int_& bins, bool keep_samples,
         std::optional<std::function<void(std::uint64_t, std::uint64_t)>> progress, bool gaussian_shortcut,
         std::optional<std::array<double, 2>> histogram_range, const py::int_& first_sample, const py::int_& stream) {
        const Tolerances tol = make_tolerances(values, distribution, k_sigma, parameters);
        MonteCarloOptions opt = options_from_python(model, n, seed, threads, position, orientation, bins, keep_samples,
                                                    gaussian_shortcut, histogram_range, first_sample, stream);
        bool interrupted = false;
        // Runs on the calling thread while the workers compute: checks Ctrl-C, reports progress.
        opt.progress = python_progress(progress, interrupted);
        MonteCarloResult result;
        {
          py::gil_scoped_release release;
          result = monte_carlo(machine, p, tol, opt);
        }
        if (interrupted) throw py::error_already_set();
        return result;
      },
      py::arg("machine"), py::arg("p"), py::arg("values"), py::arg("distribution"), py::arg("k_sigma"),
      py::arg("parameters"), py::arg("model"), py::arg("n"), py::arg("seed"), py::arg("threads"), py::arg("position"),
      py::arg("orientation"), py::arg("bins"), py::arg("keep_samples"), py::arg("progress"),
      py::arg("gaussian_shortcut"), py::arg("histogram_range") = py::none(), py::arg("first_sample") = 0,
      py::arg("stream") = 0);

  m.def(
      "monte_carlo_batch",
      [](const Machine& machine, const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& P,
         const VecX& values, const std::string& distribution, double k_sigma, const std::string& parameters,
         const std::string& model, const py::int_& n, const py::int_& seed, const py::int_& threads,
         std::optional<double> position, std::optional<double> orientation, const py::int_& bins, bool keep_samples,
         std::optional<std::function<void(std::uint64_t, std::uint64_t)>> progress, bool gaussian_shortcut,
         std::optional<std::array<double, 2>> histogram_range, const py::int_& first_sample, const py::int_& stream) {
        const Tolerances tol = make_tolerances(values, distribution, k_sigma, parameters);
        MonteCarloOptions opt = options_from_python(model, n, seed, threads, position, orientation, bins, keep_samples,
                                                    gaussian_shortcut, histogram_range, first_sample, stream);
        std::vector<Vec3> poses(static_cast<std::size_t>(P.rows()));
        for (Eigen::Index k = 0; k < P.rows(); ++k) poses[static_cast<std::size_t>(k)] = P.row(k).transpose();
        bool interrupted = false;
        // From the calling thread, with the samples done over the whole batch.
        opt.progress = python_progress(progress, interrupted);
        // Each result becomes its state tuple as soon as it is done, so the C++ results are
        // never all held at once (their memory is reused from pose to pose).
        py::list states(poses.size());
        for (std::size_t k = 0; k < poses.size(); ++k) states[k] = py::none();
        {
          py::gil_scoped_release release;
          monte_carlo(machine, poses, tol, opt, [&states](std::size_t k, MonteCarloResult&& r) {
            py::gil_scoped_acquire gil;
            states[k] = result_state(r);
          });
        }
        if (interrupted) throw py::error_already_set();
        return states;
      },
      "The Monte Carlo at every row of P (N x 3) in one call: [k] is the state of P[k] (MonteCarloResult.state).",
      py::arg("machine"), py::arg("P"), py::arg("values"), py::arg("distribution"), py::arg("k_sigma"),
      py::arg("parameters"), py::arg("model"), py::arg("n"), py::arg("seed"), py::arg("threads"), py::arg("position"),
      py::arg("orientation"), py::arg("bins"), py::arg("keep_samples"), py::arg("progress"),
      py::arg("gaussian_shortcut"), py::arg("histogram_range") = py::none(), py::arg("first_sample") = 0,
      py::arg("stream") = 0);
}
