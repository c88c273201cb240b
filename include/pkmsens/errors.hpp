#pragma once
// Exceptions thrown by the pkmsens core, one base for all of them:
//
//   pkmsens::Error (std::runtime_error)      every error of the library
//     InvalidArgument                        a bad input: the message names the argument and
//       UnreachablePose                      says what is allowed; a pose out of reach
//     SingularPose                           a matrix to invert is singular at this pose
//     NotConverged                           an iteration (Newton on the exact model) did not converge
//
// Python sees them as ValueError (InvalidArgument) and its subclasses pkmsens.UnreachablePoseError,
// pkmsens.SingularPoseError and pkmsens.NotConvergedError.
#include <stdexcept>
#include <string>

namespace pkmsens {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A bad input; the message says which and what is allowed.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

// The pose cannot be reached (inverse kinematics has no real solution).
class UnreachablePose : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

// A matrix that must be inverted is singular (or too badly conditioned) at this pose.
class SingularPose : public Error {
 public:
  using Error::Error;
};

// An iteration (Newton's method on the exact model) did not converge.
class NotConverged : public Error {
 public:
  using Error::Error;
};

}  // namespace pkmsens
