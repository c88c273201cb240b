#pragma once
// Umbrella header of the pkmsens C++ library.
#include <pkmsens/errors.hpp>
#include <pkmsens/machine.hpp>
#include <pkmsens/machine_code.hpp>
#include <pkmsens/parameters.hpp>
#include <pkmsens/rotation.hpp>
