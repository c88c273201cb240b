cmake_minimum_required(VERSION 3.18)
# The version is defined here once; pyproject.toml reads it from this line.
project(pkmsens VERSION 0.1.0 LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(PKMSENS_TOP_LEVEL ON)
else()
  set(PKMSENS_TOP_LEVEL OFF)
endif()

# The tests are on by default for a top-level build that finds Catch2 (v2 or v3): an install
# build on a machine without Catch2 (or a parent project's add_subdirectory) builds none.
set(_pkmsens_tests_default OFF)
if(PKMSENS_TOP_LEVEL AND NOT SKBUILD AND NOT DEFINED PKMSENS_BUILD_TESTS)
  find_package(Catch2 QUIET)
  if(Catch2_FOUND)
    set(_pkmsens_tests_default ON)
  else()
    message(STATUS "pkmsens: Catch2 not found, the tests are not built (install catch2, or set PKMSENS_BUILD_TESTS=ON to require them)")
  endif()
endif()
option(PKMSENS_BUILD_TESTS "Build the Catch2 tests and register the pytest suite" ${_pkmsens_tests_default})
option(PKMSENS_BUILD_PYTHON "Build the pybind11 extension pkmsens._core" OFF)
option(PKMSENS_BUILD_BENCH "Build the C++ benchmarks in bench/" ${PKMSENS_TOP_LEVEL})
option(PKMSENS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(SKBUILD)
  set(PKMSENS_BUILD_PYTHON ON)
  set(PKMSENS_BUILD_TESTS OFF)
  set(PKMSENS_BUILD_BENCH OFF)
endif()

# Release by default, but only for a top-level build: a parent project that uses
# add_subdirectory(pkmsens) keeps its own build type.
if(PKMSENS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Eigen, Boost.Math and Threads: the system's packages, else PyPI's cmeel-eigen / cmeel-boost
# (see cmake/pkmsensDependencies.cmake).
include(${PROJECT_SOURCE_DIR}/cmake/pkmsensDependencies.cmake)
include(GNUInstallDirs)

# pkmsens/version.hpp, from project(VERSION) above.
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/pkmsens/version.hpp @ONLY)

set(PKMSENS_SOURCES
  src/calibration.cpp
  src/closed_form.cpp
  src/drawing.cpp
  src/exact_model.cpp
  src/gchisq.cpp
  src/identification.cpp
  src/joint_probability.cpp
  src/linear_algebra.cpp
  src/machine.cpp
  src/monte_carlo.cpp
  src/monte_carlo_engine.cpp
  src/parameters.cpp
  src/plugin.cpp
  src/random.cpp
  src/real_machine.cpp
  src/rotation.cpp
  src/sample_models.cpp
  src/stiffness.cpp
  src/simd/avx2.cpp
  src/simd/avx512.cpp
  src/simd/dispatch.cpp
  src/simd/sse2.cpp
  src/threads.cpp
  src/tolerance.cpp
  src/version.cpp
  src/worst_case.cpp
  src/zonotope.cpp)
# The dual-number residuals (RealMachine's derivatives) of each built-in machine, one translation
# unit per machine (cmake/differentiable.cpp.in; the list is generated/pkmsens/gen/machines.hpp's):
# the library's longest compiles, built in parallel. In a Release build the catalogue machines'
# are compiled at -O2 (a quarter of -O3's compile time, as a runtime machine's are: derive/plugin.py;
# the same operations and values: no reassociation, -ffp-contract=off), the paper's machine at -O3.
set(PKMSENS_DUAL_O3_MACHINES orthoglide CACHE STRING "Built-in machines whose dual-number residual is compiled at -O3 in Release (the others at -O2)")
file(READ ${PROJECT_SOURCE_DIR}/generated/pkmsens/gen/machines.hpp _pkmsens_registry)
string(REGEX MATCHALL "\n  X\\([a-z0-9_]+, " _pkmsens_machine_entries "${_pkmsens_registry}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/generated/pkmsens/gen/machines.hpp ${PROJECT_SOURCE_DIR}/cmake/differentiable.cpp.in)
set(PKMSENS_MACHINES "")
foreach(_entry IN LISTS _pkmsens_machine_entries)
  string(REGEX REPLACE "^\n  X\\(([a-z0-9_]+), $" "\\1" PKMSENS_DUAL_NAME "${_entry}")
  list(APPEND PKMSENS_MACHINES ${PKMSENS_DUAL_NAME})
  set(_src ${PROJECT_BINARY_DIR}/private/differentiable/${PKMSENS_DUAL_NAME}.cpp)
  configure_file(cmake/differentiable.cpp.in ${_src} @ONLY)
  list(APPEND PKMSENS_SOURCES ${_src})
  # (only over the default Release flags: a build that sets its own, e.g. -O1, keeps them)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang" AND CMAKE_CXX_FLAGS_RELEASE MATCHES "-O3"
     AND NOT PKMSENS_DUAL_NAME IN_LIST PKMSENS_DUAL_O3_MACHINES)
    set_source_files_properties(${_src} PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Release>:-O2>")
  endif()
endforeach()
if(NOT PKMSENS_MACHINES)
  message(FATAL_ERROR "pkmsens: no machine found in generated/pkmsens/gen/machines.hpp (run python -m derive)")
endif()
add_library(pkmsens ${PKMSENS_SOURCES})
add_library(pkmsens::pkmsens ALIAS pkmsens)
# A shared build (-DBUILD_SHARED_LIBS=ON) gets an ABI version (SOVERSION: major.minor while the
# major is 0, since every 0.x release may break the ABI) and exports only the pkmsens
# namespace (cmake/pkmsens.map): Eigen, Boost and standard-library instantiations stay local.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(PKMSENS_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(PKMSENS_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()
set_target_properties(pkmsens PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PKMSENS_SOVERSION})
get_target_property(_pkmsens_type pkmsens TYPE)
if(_pkmsens_type STREQUAL "SHARED_LIBRARY" AND CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(pkmsens PRIVATE "LINKER:--version-script=${PROJECT_SOURCE_DIR}/cmake/pkmsens.map")
  set_property(TARGET pkmsens APPEND PROPERTY LINK_DEPENDS ${PROJECT_SOURCE_DIR}/cmake/pkmsens.map)
endif()
target_compile_features(pkmsens PUBLIC cxx_std_17)
# The private headers (src/detail/): the library's sources, its tests and benchmarks only.
target_include_directories(pkmsens PRIVATE ${PROJECT_SOURCE_DIR}/src)
# The C++ install: at the prefix, or inside a wheel under pkmsens/cpp/ (pkmsens.get_cmake_dir():
# `pip install pkmsens` serves C++ users too, as cmeel packages do).
if(SKBUILD)
  set(PKMSENS_INSTALL_ROOT "pkmsens/cpp/")
else()
  set(PKMSENS_INSTALL_ROOT "")
endif()
set(PKMSENS_INSTALL_LIBDIR "${PKMSENS_INSTALL_ROOT}${CMAKE_INSTALL_LIBDIR}")
set(PKMSENS_INSTALL_INCLUDEDIR "${PKMSENS_INSTALL_ROOT}${CMAKE_INSTALL_INCLUDEDIR}")
set(PKMSENS_INSTALL_BINDIR "${PKMSENS_INSTALL_ROOT}${CMAKE_INSTALL_BINDIR}")
target_include_directories(pkmsens PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/generated>
  $<INSTALL_INTERFACE:${PKMSENS_INSTALL_INCLUDEDIR}>)
# Boost.Math is header-only and used only inside src/: consumers do not need it.
target_link_libraries(pkmsens PUBLIC Eigen3::Eigen Threads::Threads PRIVATE $<BUILD_INTERFACE:Boost::headers>)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(pkmsens PRIVATE -Wall -Wextra)
  # No fused multiply-add contraction: the SIMD dispatch targets must round alike (src/simd/).
  target_compile_options(pkmsens PRIVATE -ffp-contract=off)
  # The joint probability's inner loop (src/joint_probability.cpp) vectorizes only without errno
  # from sqrt and without the trapping assumption on speculated divisions (neither changes a value).
  set_source_files_properties(src/joint_probability.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
endif()
if(PKMSENS_SANITIZE)
  target_compile_options(pkmsens PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(pkmsens PUBLIC -fsanitize=address,undefined)
endif()

# ---- the plugin kit: what a machine plugin compiles against (python -m derive --plugin) ----
# The private headers a plugin shares with the core, the one source it compiles in too
# (rotation.cpp: the lanes' scalar rotations), and the public headers its code includes; their
# SHA-256 (of "path:sha256-of-file" lines in this order, derive/plugin.py computes the same) is
# compiled into the core and into each plugin, and a plugin of another kit is refused. Installed
# under share/pkmsens/plugin-kit; a wheel adds the Eigen headers it was built with (its build
# environment's Eigen does not stay).
set(PKMSENS_KIT_FILES
  src/detail/plugin_abi.hpp src/detail/dual.hpp src/detail/exact_lanes.hpp
  src/simd/kernels.hpp src/simd/exact_kernels.hpp src/rotation.cpp
  generated/pkmsens/machine_code.hpp include/pkmsens/types.hpp include/pkmsens/rotation.hpp
  include/pkmsens/checks.hpp include/pkmsens/errors.hpp)
set(_pkmsens_kit_lines "")
foreach(_f IN LISTS PKMSENS_KIT_FILES)
  file(SHA256 ${PROJECT_SOURCE_DIR}/${_f} _h)
  string(REGEX REPLACE "^(src|include|generated)/" "" _rel "${_f}")
  string(APPEND _pkmsens_kit_lines "${_rel}:${_h}\n")
endforeach()
string(SHA256 PKMSENS_KIT_HASH "${_pkmsens_kit_lines}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PKMSENS_KIT_FILES})
file(WRITE ${PROJECT_BINARY_DIR}/private/pkmsens_kit_hash.hpp.tmp
  "#pragma once\n// Written by CMake: the plugin kit's SHA-256 (CMakeLists.txt, PKMSENS_KIT_FILES).\n#define PKMSENS_KIT_HASH \"${PKMSENS_KIT_HASH}\"\n")
configure_file(${PROJECT_BINARY_DIR}/private/pkmsens_kit_hash.hpp.tmp ${PROJECT_BINARY_DIR}/private/pkmsens_kit_hash.hpp COPYONLY)
target_include_directories(pkmsens PRIVATE ${PROJECT_BINARY_DIR}/private)
target_link_libraries(pkmsens PRIVATE ${CMAKE_DL_LIBS})
set(PKMSENS_KIT_DIR "${PKMSENS_INSTALL_ROOT}${CMAKE_INSTALL_DATADIR}/pkmsens/plugin-kit")
foreach(_f IN LISTS PKMSENS_KIT_FILES)
  if(_f MATCHES "^src/")
    string(REGEX REPLACE "^src/" "" _rel "${_f}")
    get_filename_component(_dir "${_rel}" DIRECTORY)
    install(FILES ${_f} DESTINATION ${PKMSENS_KIT_DIR}/${_dir})
  endif()
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/private/pkmsens_kit_hash.hpp DESTINATION ${PKMSENS_KIT_DIR})
if(SKBUILD)
  get_target_property(_pkmsens_kit_eigen Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  foreach(dir IN LISTS _pkmsens_kit_eigen)
    if(EXISTS "${dir}/Eigen/Core")
      install(DIRECTORY "${dir}/Eigen" DESTINATION ${PKMSENS_KIT_DIR}/eigen3)
      break()
    endif()
  endforeach()
endif()

# ---- install and package config (find_package(pkmsens), pkg-config); in a wheel under pkmsens/cpp/ ----
install(TARGETS pkmsens EXPORT pkmsensTargets
  ARCHIVE DESTINATION ${PKMSENS_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${PKMSENS_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${PKMSENS_INSTALL_BINDIR})
# include/pkmsens/ holds the public headers only and is installed whole; the internals and
# test hooks are private headers under src/detail/ (tests/public_headers checks the split).
install(DIRECTORY include/pkmsens DESTINATION ${PKMSENS_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/include/pkmsens/version.hpp DESTINATION ${PKMSENS_INSTALL_INCLUDEDIR}/pkmsens)
install(DIRECTORY generated/pkmsens DESTINATION ${PKMSENS_INSTALL_INCLUDEDIR})
include(CMakePackageConfigHelpers)
set(PKMSENS_CMAKE_DIR ${PKMSENS_INSTALL_LIBDIR}/cmake/pkmsens)
install(EXPORT pkmsensTargets NAMESPACE pkmsens:: DESTINATION ${PKMSENS_CMAKE_DIR})
configure_package_config_file(cmake/pkmsensConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfig.cmake INSTALL_DESTINATION ${PKMSENS_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfigVersion.cmake
        DESTINATION ${PKMSENS_CMAKE_DIR})
# pkg-config: pkg-config --cflags --libs pkmsens. Eigen as `Requires: eigen3` when the Eigen
# found has an eigen3.pc (Debian's does); otherwise (cmeel-eigen from PyPI) its include folder
# is written in.
get_target_property(_pkmsens_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
set(PKMSENS_PC_EIGEN_CFLAGS "")
set(PKMSENS_PC_REQUIRES "")
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(_pkmsens_pc_eigen QUIET eigen3)
endif()
# (the same Eigen: eigen3.pc names the include folder of the Eigen3::Eigen target)
if(SKBUILD)
  # A wheel is built against an Eigen that does not stay (cmeel-eigen in the build environment):
  # its users' Eigen is found by pkg-config.
  set(PKMSENS_PC_REQUIRES "Requires: eigen3")
elseif(_pkmsens_pc_eigen_FOUND AND _pkmsens_pc_eigen_INCLUDE_DIRS AND _pkmsens_eigen_inc STREQUAL _pkmsens_pc_eigen_INCLUDE_DIRS)
  set(PKMSENS_PC_REQUIRES "Requires: eigen3")
else()
  foreach(dir IN LISTS _pkmsens_eigen_inc)
    string(APPEND PKMSENS_PC_EIGEN_CFLAGS " -I${dir}")
  endforeach()
  string(STRIP "${PKMSENS_PC_EIGEN_CFLAGS}" PKMSENS_PC_EIGEN_CFLAGS)
endif()
# The prefix relative to the .pc file's folder, so the installed tree can be moved.
set(PKMSENS_PC_PREFIX "\${pcfiledir}")
string(REPLACE "/" ";" _pkmsens_pc_parts "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
foreach(_part IN LISTS _pkmsens_pc_parts)
  string(APPEND PKMSENS_PC_PREFIX "/..")
endforeach()
if(IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
  set(PKMSENS_PC_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
else()
  set(PKMSENS_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
endif()
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(PKMSENS_PC_LIBDIR "${CMAKE_INSTALL_LIBDIR}")
else()
  set(PKMSENS_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
endif()
configure_file(cmake/pkmsens.pc.in ${PROJECT_BINARY_DIR}/pkmsens.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/pkmsens.pc DESTINATION ${PKMSENS_INSTALL_LIBDIR}/pkgconfig)

# ---- Python extension ----
if(PKMSENS_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  if(NOT pybind11_DIR)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
      OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
  endif()
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core python/src/module.cpp python/src/bind_closed_form.cpp python/src/bind_machine.cpp python/src/bind_plugin.cpp
    python/src/bind_monte_carlo.cpp python/src/bind_parameters.cpp python/src/bind_tolerance.cpp python/src/bind_worst_case.cpp
    python/src/bind_gchisq.cpp python/src/bind_calibration.cpp python/src/bind_stiffness.cpp
    python/src/bind_joint_probability.cpp python/src/bind_drawing.cpp)
  target_link_libraries(_core PRIVATE pkmsens)
  target_compile_definitions(_core PRIVATE PKMSENS_VERSION="${PROJECT_VERSION}")
  install(TARGETS _core LIBRARY DESTINATION pkmsens)
endif()

# ---- tests ----
if(PKMSENS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PKMSENS_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
