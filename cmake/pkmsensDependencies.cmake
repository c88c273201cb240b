# Finds the dependencies of the pkmsens library: Eigen (>= 3.3), Boost.Math (header-only,
# inside src/ only) and Threads. The system's packages (or any given through
# CMAKE_PREFIX_PATH, Eigen3_DIR, Boost_DIR) come first; when one is missing, the cmeel
# packages of PyPI installed in the Python environment are used instead (`pip install
# cmeel-eigen cmeel-boost`: pip install . does this by itself, they are build requirements).
# A dependency found nowhere stops CMake with a message that says how to get it.
#
# Sets PKMSENS_EIGEN_FROM and PKMSENS_BOOST_FROM to "system" or "cmeel" (reported below, and
# read by the packaging test).

include_guard(GLOBAL)

# The cmeel prefixes (site-packages/cmeel.prefix) visible to a Python interpreter: the one
# scikit-build-core builds for, else PKMSENS_PYTHON, else python3 on PATH.
function(pkmsens_cmeel_prefixes out)
  set(py "")
  if(Python_EXECUTABLE)
    set(py "${Python_EXECUTABLE}")
  elseif(PKMSENS_PYTHON)
    set(py "${PKMSENS_PYTHON}")
  else()
    find_program(PKMSENS_PYTHON3_FOR_CMEEL NAMES python3 python)
    if(PKMSENS_PYTHON3_FOR_CMEEL)
      set(py "${PKMSENS_PYTHON3_FOR_CMEEL}")
    endif()
  endif()
  set(prefixes "")
  if(py)
    execute_process(
      COMMAND "${py}" -c "import os, sys; print(';'.join(p for p in (os.path.join(d, 'cmeel.prefix') for d in sys.path if d) if os.path.isdir(p)))"
      OUTPUT_VARIABLE prefixes OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      set(prefixes "")
    endif()
  endif()
  set(${out} "${prefixes}" PARENT_SCOPE)
endfunction()

set(_pkmsens_how_eigen "Install it with your system's package manager (Debian/Ubuntu: apt install libeigen3-dev; Fedora: dnf install eigen3-devel; macOS: brew install eigen), or from PyPI into the Python environment that builds pkmsens (pip install cmeel-eigen), or point CMake at an Eigen install with -DEigen3_DIR=<prefix>/share/eigen3/cmake.")
set(_pkmsens_how_boost "Only the header-only Boost.Math is needed. Install it with your system's package manager (Debian/Ubuntu: apt install libboost-dev; Fedora: dnf install boost-devel; macOS: brew install boost), or from PyPI into the Python environment that builds pkmsens (pip install cmeel-boost), or point CMake at a Boost install with -DBoost_DIR=<prefix>/lib/cmake/Boost-<version>.")

# ---- Eigen ----
find_package(Eigen3 3.3 QUIET NO_MODULE)
if(Eigen3_FOUND)
  set(PKMSENS_EIGEN_FROM system)
else()
  pkmsens_cmeel_prefixes(_pkmsens_cmeel)
  if(_pkmsens_cmeel)
    find_package(Eigen3 3.3 QUIET NO_MODULE PATHS ${_pkmsens_cmeel} NO_DEFAULT_PATH)
  endif()
  if(NOT Eigen3_FOUND)
    message(FATAL_ERROR "pkmsens needs Eigen 3.3 or newer, which CMake did not find (no Eigen3Config.cmake). ${_pkmsens_how_eigen}")
  endif()
  set(PKMSENS_EIGEN_FROM cmeel)
endif()
message(STATUS "pkmsens: Eigen ${Eigen3_VERSION} from ${PKMSENS_EIGEN_FROM} (${Eigen3_DIR})")

# ---- Boost.Math (header-only) ----
if(NOT TARGET Boost::headers)
  if(POLICY CMP0167)
    cmake_policy(SET CMP0167 NEW)  # BoostConfig.cmake, not the old FindBoost module
  endif()
  find_package(Boost 1.70 QUIET CONFIG)
  if(Boost_FOUND)
    set(PKMSENS_BOOST_FROM system)
  else()
    if(NOT DEFINED _pkmsens_cmeel)
      pkmsens_cmeel_prefixes(_pkmsens_cmeel)
    endif()
    if(_pkmsens_cmeel)
      find_package(Boost 1.70 QUIET CONFIG PATHS ${_pkmsens_cmeel} NO_DEFAULT_PATH)
    endif()
    if(NOT Boost_FOUND)
      message(FATAL_ERROR "pkmsens needs the Boost.Math headers (Boost 1.70 or newer), which CMake did not find (no BoostConfig.cmake). ${_pkmsens_how_boost}")
    endif()
    set(PKMSENS_BOOST_FROM cmeel)
  endif()
else()
  set(PKMSENS_BOOST_FROM "the parent project")
endif()
message(STATUS "pkmsens: Boost.Math ${Boost_VERSION} from ${PKMSENS_BOOST_FROM} (${Boost_DIR})")

find_package(Threads REQUIRED)
