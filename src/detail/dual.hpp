#pragma once
// pkmsens::detail::Dual<N>: forward-mode automatic differentiation with N directional
// derivatives carried beside the value. The generated residual of every machine is a template
// on its scalar type, so instantiating it with Dual<N> gives exact derivatives of the exact model
// (no finite differences, no change to the generated code). See docs/math.md#identification.
#include <cmath>

#include <Eigen/Core>

namespace pkmsens {
namespace detail {

template <int N>
struct Dual {
  double v = 0;      // value
  double d[N] = {};  // derivatives along the N seeded directions

  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: constants such as Scalar(2) in generated code

  Dual& operator+=(const Dual& o) {
    v += o.v;
    for (int k = 0; k < N; ++k) d[k] += o.d[k];
    return *this;
  }
  Dual& operator-=(const Dual& o) {
    v -= o.v;
    for (int k = 0; k < N; ++k) d[k] -= o.d[k];
    return *this;
  }
  Dual& operator*=(const Dual& o) {
    for (int k = 0; k < N; ++k) d[k] = d[k] * o.v + v * o.d[k];
    v *= o.v;
    return *this;
  }
  Dual& operator/=(const Dual& o) {
    const double inv = 1.0 / o.v;
    v *= inv;
    for (int k = 0; k < N; ++k) d[k] = (d[k] - v * o.d[k]) * inv;
    return *this;
  }
};

template <int N>
inline Dual<N> operator+(Dual<N> a, const Dual<N>& b) {
  return a += b;
}
template <int N>
inline Dual<N> operator-(Dual<N> a, const Dual<N>& b) {
  return a -= b;
}
template <int N>
inline Dual<N> operator*(Dual<N> a, const Dual<N>& b) {
  return a *= b;
}
template <int N>
inline Dual<N> operator/(Dual<N> a, const Dual<N>& b) {
  return a /= b;
}
template <int N>
inline Dual<N> operator+(Dual<N> a, double b) {
  a.v += b;
  return a;
}
template <int N>
inline Dual<N> operator+(double b, Dual<N> a) {
  a.v += b;
  return a;
}
template <int N>
inline Dual<N> operator-(Dual<N> a, double b) {
  a.v -= b;
  return a;
}
template <int N>
inline Dual<N> operator-(double b, const Dual<N>& a) {
  Dual<N> r;
  r.v = b - a.v;
  for (int k = 0; k < N; ++k) r.d[k] = -a.d[k];
  return r;
}
template <int N>
inline Dual<N> operator*(Dual<N> a, double b) {
  a.v *= b;
  for (int k = 0; k < N; ++k) a.d[k] *= b;
  return a;
}
template <int N>
inline Dual<N> operator*(double b, Dual<N> a) {
  return a * b;
}
template <int N>
inline Dual<N> operator/(Dual<N> a, double b) {
  return a * (1.0 / b);
}
template <int N>
inline Dual<N> operator/(double b, const Dual<N>& a) {
  Dual<N> r;
  r.v = b / a.v;
  const double f = -r.v / a.v;
  for (int k = 0; k < N; ++k) r.d[k] = f * a.d[k];
  return r;
}
template <int N>
inline Dual<N> operator-(Dual<N> a) {
  a.v = -a.v;
  for (int k = 0; k < N; ++k) a.d[k] = -a.d[k];
  return a;
}
template <int N>
inline Dual<N> operator+(const Dual<N>& a) {
  return a;
}
template <int N>
inline bool operator<(const Dual<N>& a, const Dual<N>& b) {
  return a.v < b.v;
}
template <int N>
inline bool operator>(const Dual<N>& a, const Dual<N>& b) {
  return a.v > b.v;
}
template <int N>
inline bool operator==(const Dual<N>& a, const Dual<N>& b) {
  return a.v == b.v;
}
template <int N>
inline bool operator!=(const Dual<N>& a, const Dual<N>& b) {
  return a.v != b.v;
}

// f(a) with f' = df, applied to the derivative part.
template <int N>
inline Dual<N> chain(const Dual<N>& a, double f, double df) {
  Dual<N> r;
  r.v = f;
  for (int k = 0; k < N; ++k) r.d[k] = df * a.d[k];
  return r;
}
template <int N>
inline Dual<N> sqrt(const Dual<N>& a) {
  const double s = std::sqrt(a.v);
  return chain(a, s, 0.5 / s);
}
template <int N>
inline Dual<N> sin(const Dual<N>& a) {
  return chain(a, std::sin(a.v), std::cos(a.v));
}
template <int N>
inline Dual<N> cos(const Dual<N>& a) {
  return chain(a, std::cos(a.v), -std::sin(a.v));
}

// Rot(v) = exp([v]x) for any scalar type (Rodrigues; Taylor series for small angles, where the
// derivative of the series is exact too).
template <class S>
Eigen::Matrix<S, 3, 3> rotation_from_vector_t(const Eigen::Matrix<S, 3, 1>& v) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const S t2 = v(0) * v(0) + v(1) * v(1) + v(2) * v(2);
  Eigen::Matrix<S, 3, 3> K;
  K << S(0), -v(2), v(1), v(2), S(0), -v(0), -v(1), v(0), S(0);
  S a, b;
  double t2v;
  if constexpr (std::is_same_v<S, double>)
    t2v = t2;
  else
    t2v = t2.v;
  if (t2v < 1e-3) {
    a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0));
    b = 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0));
  } else {
    const S t = sqrt(t2);
    a = sin(t) / t;
    b = (1.0 - cos(t)) / t2;
  }
  Eigen::Matrix<S, 3, 3> R = K * K;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = (r == c ? S(1) : S(0)) + a * K(r, c) + b * R(r, c);
  return R;
}

}  // namespace detail
}  // namespace pkmsens

namespace Eigen {
template <int N>
struct NumTraits<pkmsens::detail::Dual<N>> : NumTraits<double> {
  using Real = pkmsens::detail::Dual<N>;
  using NonInteger = pkmsens::detail::Dual<N>;
  using Nested = pkmsens::detail::Dual<N>;
  using Literal = pkmsens::detail::Dual<N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = N + 1,
    AddCost = N + 1,
    MulCost = 2 * N + 1
  };
};
}  // namespace Eigen
