#pragma once
// Umbrella header of the pkmsens C++ library: every installed public header.
#include <pkmsens/closed_form.hpp>
#include <pkmsens/errors.hpp>
#include <pkmsens/gchisq.hpp>
#include <pkmsens/machine.hpp>
#include <pkmsens/machine_code.hpp>
#include <pkmsens/monte_carlo.hpp>
#include <pkmsens/parameters.hpp>
#include <pkmsens/random.hpp>
#include <pkmsens/rotation.hpp>
#include <pkmsens/sample_models.hpp>
#include <pkmsens/synthesis.hpp>
#include <pkmsens/tolerance.hpp>
#include <pkmsens/types.hpp>
#include <pkmsens/worst_case.hpp>
#include <pkmsens/zonotope.hpp>
