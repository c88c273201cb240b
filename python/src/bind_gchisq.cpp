// Generalized chi-square bindings (pkmsens/gchisq.hpp): the batched CDF, quantile and CDF derivatives
// (pkmsens/_error_map.py and pkmsens/_synthesis.py build the weights, the eigenvalues of the covariances).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>

#include "bindings.hpp"

namespace py = pybind11;
using namespace pkmsens;
using pkmsens_py::Array;

namespace {

const double* weights_data(const Array& w, py::ssize_t* n, py::ssize_t* m) {
  if (w.ndim() != 2 || w.shape(1) < 1) throw InvalidArgument("weights must have shape (N, m), m >= 1");
  *n = w.shape(0);
  *m = w.shape(1);
  return w.data();
}

}  // namespace

void bind_gchisq(py::module_& mod) {
  mod.def(
      "gchisq_cdf_batch",
      [](const Array& weights, const Array& x) {
        py::ssize_t n, m;
        const double* w = weights_data(weights, &n, &m);
        if (x.ndim() != 1 || x.shape(0) != n) throw InvalidArgument("x must have shape (N,)");
        py::array_t<double> out(n);
        double* o = out.mutable_data();
        const double* xs = x.data();
        {
          py::gil_scoped_release release;
          pkmsens_py::InterruptCheck interrupted;
          for (py::ssize_t i = 0; i < n; ++i) {
            interrupted(i);
            try {
              o[i] = gchisq_cdf(Eigen::Map<const Eigen::VectorXd>(w + i * m, m), xs[i]);
            } catch (const std::exception& e) {
              pkmsens_py::rethrow_indexed(i, n, e);
            }
          }
        }
        return out;
      },
      py::arg("weights"), py::arg("x"), "P(sum_k w_k Z_k^2 <= x) for each row of weights (N, m) and x (N,).");

  mod.def(
      "gchisq_quantile_batch",
      [](const Array& weights, const Array& q) {
        py::ssize_t n, m;
        const double* w = weights_data(weights, &n, &m);
        if (q.ndim() != 1 || q.shape(0) != n) throw InvalidArgument("q must have shape (N,)");
        py::array_t<double> out(n);
        double* o = out.mutable_data();
        const double* qs = q.data();
        {
          py::gil_scoped_release release;
          pkmsens_py::InterruptCheck interrupted;
          for (py::ssize_t i = 0; i < n; ++i) {
            interrupted(i);
            try {
              o[i] = gchisq_quantile(Eigen::Map<const Eigen::VectorXd>(w + i * m, m), qs[i]);
            } catch (const std::exception& e) {
              pkmsens_py::rethrow_indexed(i, n, e);
            }
          }
        }
        return out;
      },
      py::arg("weights"), py::arg("q"), "x with P(sum_k w_k Z_k^2 <= x) = q, per row of weights (N, m).");

  mod.def(
      "gchisq_cdf_gradient_batch",
      [](const Array& weights, const Array& x) {
        py::ssize_t n, m;
        const double* w = weights_data(weights, &n, &m);
        if (x.ndim() != 1 || x.shape(0) != n) throw InvalidArgument("x must have shape (N,)");
        py::array_t<double> cdf(n), dw({n, m}), dx(n);
        double *oc = cdf.mutable_data(), *ow = dw.mutable_data(), *ox = dx.mutable_data();
        const double* xs = x.data();
        {
          py::gil_scoped_release release;
          pkmsens_py::InterruptCheck interrupted;
          for (py::ssize_t i = 0; i < n; ++i) {
            interrupted(i);
            try {
              const GchisqGradient g = gchisq_cdf_gradient(Eigen::Map<const Eigen::VectorXd>(w + i * m, m), xs[i]);
              oc[i] = g.cdf;
              ox[i] = g.dx;
              for (py::ssize_t k = 0; k < m; ++k) ow[i * m + k] = g.dweights[k];
            } catch (const std::exception& e) {
              pkmsens_py::rethrow_indexed(i, n, e);
            }
          }
        }
        return py::make_tuple(cdf, dw, dx);
      },
      py::arg("weights"), py::arg("x"),
      "(cdf (N,), d cdf / d weights (N, m), d cdf / d x (N,)) by central differences.");
}
