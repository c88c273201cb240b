cmake_minimum_required(VERSION 3.18)
# The version is defined here once; pyproject.toml reads it from this line.
project(pkmsens VERSION 0.1.0 LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(PKMSENS_TOP_LEVEL ON)
else()
  set(PKMSENS_TOP_LEVEL OFF)
endif()

option(PKMSENS_BUILD_TESTS "Build the Catch2 tests and register the pytest suite" ${PKMSENS_TOP_LEVEL})
option(PKMSENS_BUILD_PYTHON "Build the pybind11 extension pkmsens._core" OFF)
option(PKMSENS_BUILD_BENCH "Build the C++ benchmarks in bench/" ${PKMSENS_TOP_LEVEL})
option(PKMSENS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(SKBUILD)
  set(PKMSENS_BUILD_PYTHON ON)
  set(PKMSENS_BUILD_TESTS OFF)
  set(PKMSENS_BUILD_BENCH OFF)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(Boost 1.70 REQUIRED)                 # Boost.Math, header-only
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)

include(GNUInstallDirs)

set(PKMSENS_SOURCES
  src/closed_form.cpp
  src/gchisq.cpp
  src/linear_algebra.cpp
  src/machine.cpp
  src/monte_carlo.cpp
  src/monte_carlo_engine.cpp
  src/parameters.cpp
  src/random.cpp
  src/rotation.cpp
  src/sample_models.cpp
  src/simd/avx2.cpp
  src/simd/avx512.cpp
  src/simd/dispatch.cpp
  src/simd/sse2.cpp
  src/synthesis.cpp
  src/tolerance.cpp
  src/worst_case.cpp
  src/zonotope.cpp)
add_library(pkmsens ${PKMSENS_SOURCES})
add_library(pkmsens::pkmsens ALIAS pkmsens)
target_compile_features(pkmsens PUBLIC cxx_std_17)
target_include_directories(pkmsens PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(pkmsens PRIVATE ${RANDOM123_INCLUDE_DIR})
# Boost.Math and Random123 are header-only and used only inside src/: consumers need neither.
target_link_libraries(pkmsens PUBLIC Eigen3::Eigen Threads::Threads PRIVATE $<BUILD_INTERFACE:Boost::headers>)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(pkmsens PRIVATE -Wall -Wextra)
  # No fused multiply-add contraction: the SIMD dispatch targets must round alike (src/simd/).
  target_compile_options(pkmsens PRIVATE -ffp-contract=off)
endif()
if(PKMSENS_SANITIZE)
  target_compile_options(pkmsens PUBLIC -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(pkmsens PUBLIC -fsanitize=address,undefined)
endif()

# ---- install and package config (find_package(pkmsens)); not part of the Python wheel ----
if(NOT SKBUILD)
  install(TARGETS pkmsens EXPORT pkmsensTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  # include/pkmsens/detail/ holds internals and test hooks: not installed.
  install(DIRECTORY include/pkmsens DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN detail EXCLUDE)
  install(DIRECTORY generated/pkmsens DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  include(CMakePackageConfigHelpers)
  set(PKMSENS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pkmsens)
  install(EXPORT pkmsensTargets NAMESPACE pkmsens:: DESTINATION ${PKMSENS_CMAKE_DIR})
  configure_package_config_file(cmake/pkmsensConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfig.cmake INSTALL_DESTINATION ${PKMSENS_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/pkmsensConfigVersion.cmake
          DESTINATION ${PKMSENS_CMAKE_DIR})
endif()

# ---- Python extension ----
if(PKMSENS_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  if(NOT pybind11_DIR)
    execute_process(COMMAND ${Python_EXECUTABLE} -m pybind11 --cmakedir
      OUTPUT_VARIABLE pybind11_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
  endif()
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core python/src/module.cpp python/src/bind_closed_form.cpp python/src/bind_machine.cpp
    python/src/bind_monte_carlo.cpp python/src/bind_parameters.cpp python/src/bind_worst_case.cpp
    python/src/bind_synthesis.cpp)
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
