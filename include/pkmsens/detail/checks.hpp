#pragma once
// Internal (not installed): the argument checks of the library, with one vocabulary of
// messages: "<name> must be <what is allowed>, got <value>". Every check throws
// pkmsens::InvalidArgument (Python's ValueError).
#include <cmath>
#include <cstdint>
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

inline std::string show(double x) {
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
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
