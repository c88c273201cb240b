#pragma once
// Internal (not installed): the argument checks of the library, with one vocabulary of
// messages: "<name> must be <what is allowed>, got <value>". Every check throws
// pkmsens::InvalidArgument (Python's ValueError). The phrases of <what is allowed>:
//   finite and >= 0 | finite and > 0 | in [a, b] | >= a | <= b | one of 'x', 'y'
// optionally followed by what the value is, in parentheses: "(a tolerance in mm or rad)".
// Values are written as the shortest text that reads back exactly (show()).
#include <charconv>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <sstream>
#include <string>

#include <pkmsens/errors.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens {
namespace detail {

// "name must be ALLOWED, got VALUE".
[[noreturn]] inline void fail(const std::string& name, const std::string& allowed, const std::string& got) {
  throw InvalidArgument(name + " must be " + allowed + ", got " + got);
}

// The shortest text that reads back as x: "0.1", "1e+06", "-0", "nan", "inf".
inline std::string show(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

// A point as "(x, y, z)", 10 significant digits (poses and joint coordinates in messages).
inline std::string show_point(const Vec3& v) {
  std::ostringstream s;
  s.precision(10);
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

// 'text' (quoted as Python's repr of a str would be for plain names).
inline std::string quote(const std::string& text) { return "'" + text + "'"; }

// "one of 'a', 'b', 'c'".
inline std::string one_of(std::initializer_list<const char*> allowed) {
  std::string s = "one of ";
  bool first = true;
  for (const char* a : allowed) {
    s += (first ? "" : ", ") + quote(a);
    first = false;
  }
  return s;
}

// A finite number >= 0; what says what it is, e.g. "a threshold in mm" (may be empty).
inline void check_nonnegative(double x, const std::string& name, const std::string& what = "") {
  if (!(std::isfinite(x) && x >= 0)) fail(name, "finite and >= 0" + (what.empty() ? "" : " (" + what + ")"), show(x));
}

// A finite number > 0.
inline void check_positive(double x, const std::string& name, const std::string& what = "") {
  if (!(std::isfinite(x) && x > 0)) fail(name, "finite and > 0" + (what.empty() ? "" : " (" + what + ")"), show(x));
}

// A number in [lo, hi] (NaN is not).
inline void check_in(double x, double lo, double hi, const std::string& name, const std::string& what = "") {
  if (!(x >= lo && x <= hi))
    fail(name, "in [" + show(lo) + ", " + show(hi) + "]" + (what.empty() ? "" : " (" + what + ")"), show(x));
}

// An index in [0, count).
inline void check_index(long long k, long long count, const char* name) {
  if (k < 0 || k >= count) fail(name, "an index in [0, " + std::to_string(count) + ")", std::to_string(k));
}

// A number that is not NaN.
inline void check_not_nan(double x, const char* name) {
  if (std::isnan(x)) fail(name, "a number", "NaN");
}

// A finite number.
inline void check_finite(double x, const char* name) {
  if (!std::isfinite(x)) fail(name, "finite", show(x));
}

// Every entry finite.
template <class Derived>
void check_finite(const Eigen::DenseBase<Derived>& x, const char* name) {
  if (!x.allFinite()) fail(name, "finite (no NaN or inf)", "a non-finite entry");
}

}  // namespace detail
}  // namespace pkmsens
