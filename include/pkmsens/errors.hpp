#pragma once
// Exceptions thrown by the pkmsens core. Every bad input throws pkmsens::InvalidArgument
// (a std::invalid_argument, which pybind11 turns into Python's ValueError) with a message
// that names the argument and says what is allowed.
#include <stdexcept>
#include <string>

namespace pkmsens {

class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The pose cannot be reached (inverse kinematics has no real solution).
class UnreachablePose : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

// A matrix that must be inverted is singular (or too badly conditioned) at this pose.
class SingularPose : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

// Newton's method on the exact model did not converge.
class NotConverged : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

}  // namespace pkmsens
