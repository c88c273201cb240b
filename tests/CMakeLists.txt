# Catch2 v2 (Debian's package) or v3; CMakeLists.txt turns the tests off when neither is found.
find_package(Catch2 REQUIRED)
if(Catch2_VERSION VERSION_LESS 2 OR Catch2_VERSION VERSION_GREATER_EQUAL 4)
  message(FATAL_ERROR "pkmsens' tests need Catch2 v2 or v3, found ${Catch2_VERSION}")
endif()
add_executable(pkmsens_tests
  cpp/main.cpp
  cpp/test_gchisq.cpp
  cpp/test_machine.cpp
  cpp/test_rotation.cpp
  cpp/test_monte_carlo.cpp
  cpp/test_philox.cpp
  cpp/test_simd_draw.cpp
  cpp/test_exact_start.cpp
  cpp/test_exact_lanes.cpp
  cpp/test_exact_sum.cpp
  cpp/test_synthesis.cpp
  cpp/test_zonotope.cpp
  cpp/test_bounds.cpp)
if(Catch2_VERSION VERSION_GREATER_EQUAL 3)
  target_link_libraries(pkmsens_tests PRIVATE Catch2::Catch2WithMain)
  target_compile_definitions(pkmsens_tests PRIVATE PKMSENS_CATCH2_MAJOR=3)
else()
  target_compile_definitions(pkmsens_tests PRIVATE PKMSENS_CATCH2_MAJOR=2)
endif()
target_link_libraries(pkmsens_tests PRIVATE pkmsens::pkmsens Catch2::Catch2 Boost::headers)
# The tests also exercise the internals (src/detail/).
target_include_directories(pkmsens_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
# Random123 (optional): test_philox.cpp also compares the project's Philox with it when present.
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h)
if(RANDOM123_INCLUDE_DIR)
  target_include_directories(pkmsens_tests PRIVATE ${RANDOM123_INCLUDE_DIR})
endif()
include(Catch)
# Every TEST_CASE becomes one ctest test "cpp.<name>" (scripts/check_ctest_catch.sh checks that
# none is lost or split).
catch_discover_tests(pkmsens_tests TEST_PREFIX "cpp.")

# The installed package works for an outside CMake project (find_package), and
# add_subdirectory works too.
if(NOT PKMSENS_SANITIZE)
  add_test(NAME cxx_consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(cxx_consumer PROPERTIES TIMEOUT 900 COST 100)
endif()

# A missing dependency: CMake says which and how to get it.
if(NOT PKMSENS_SANITIZE)
  get_target_property(_pkmsens_eigen_dirs Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  list(GET _pkmsens_eigen_dirs 0 _pkmsens_eigen_dir)
  add_test(NAME public_headers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/public_headers/run.sh ${PROJECT_BINARY_DIR}
    ${_pkmsens_eigen_dir})
  set_tests_properties(public_headers PROPERTIES TIMEOUT 300 COST 50)
endif()

add_test(NAME cmake_missing_dependency COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/missing_deps/run.sh ${PROJECT_BINARY_DIR})

# The wheel as users build it (pip, build isolation, no system -dev packages: Eigen and
# Boost.Math from PyPI), repaired to a manylinux tag and smoke-tested in a fresh environment
# (scripts/package.sh). Needs the network for PyPI (or pip's cache).
if(PKMSENS_PYTHON AND NOT PKMSENS_SANITIZE)
  add_test(NAME packaging COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/package.sh ${PROJECT_BINARY_DIR}/package)
  set_tests_properties(packaging PROPERTIES TIMEOUT 1800 COST 200 ENVIRONMENT "PKMSENS_JOBS=2")
endif()

# The pytest suite runs against the installed Python package (scripts/test.sh installs it
# into .venv first); PKMSENS_PYTHON names that interpreter. --durations: the slowest tests are
# listed in every log (the whole test command must stay under 15 minutes).
if(PKMSENS_PYTHON)
  add_test(NAME pytest
    COMMAND ${PKMSENS_PYTHON} -m pytest -q -W error --durations=25 ${CMAKE_CURRENT_SOURCE_DIR}/python
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # COST: ctest -j starts the longest tests first (pytest, then packaging and cxx_consumer), so
  # the suite, the long pole of the run, does not wait for a free slot behind the others.
  set_tests_properties(pytest PROPERTIES TIMEOUT 3600 COST 1000)
endif()
