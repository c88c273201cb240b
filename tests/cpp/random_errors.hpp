#pragma once
// Random raw errors for the tests: normal, sigma `length` (mm) for lengths and `angle` (rad) for angles.
#include <random>

#include <pkmsens/machine_code.hpp>
#include <pkmsens/parameters.hpp>
#include <pkmsens/types.hpp>

namespace pkmsens_test {

inline pkmsens::Vec60 random_errors(unsigned seed, double length, double angle) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  pkmsens::Vec60 e;
  for (int k = 0; k < pkmsens::kNumRaw; ++k) e[k] = normal(rng) * (pkmsens::raw_parameter_is_angle(k) ? angle : length);
  return e;
}

}  // namespace pkmsens_test
