# Catch2 v2 (Debian's package) or v3; CMakeLists.txt turns the tests off when neither is found.
find_package(Catch2 REQUIRED)
if(Catch2_VERSION VERSION_LESS 2 OR Catch2_VERSION VERSION_GREATER_EQUAL 4)
  message(FATAL_ERROR "pkmsens' tests need Catch2 v2 or v3, found ${Catch2_VERSION}")
endif()
add_executable(pkmsens_tests
  cpp/main.cpp
  cpp/test_gchisq.cpp
  cpp/test_joint_probability.cpp
  cpp/test_machine.cpp
  cpp/test_rotation.cpp
  cpp/test_monte_carlo.cpp
  cpp/test_philox.cpp
  cpp/test_simd_draw.cpp
  cpp/test_stream2.cpp
  cpp/test_exact_start.cpp
  cpp/test_exact_lanes.cpp
  cpp/test_exact_sum.cpp
  cpp/test_zonotope.cpp
  cpp/test_bounds.cpp
  cpp/test_calibration.cpp
  cpp/test_closed_form.cpp
  cpp/test_identification.cpp
  cpp/test_real_machine.cpp
  cpp/test_stiffness.cpp
  cpp/test_drawing.cpp)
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
  set_tests_properties(packaging PROPERTIES TIMEOUT 3600 COST 200 ENVIRONMENT "PKMSENS_JOBS=2")
endif()

# The pytest suite runs against the installed Python package (scripts/test.sh installs it
# into .venv first); PKMSENS_PYTHON names that interpreter. --durations: the slowest tests are
# listed in every log (the whole test command must stay under 15 minutes).
#
# Two ctest entries, so that the suite uses both cores: pytest_build, the files that derive and
# compile C++ (the regeneration recipe, the derive fuzz sample, the runtime plugins, the machine
# files), and pytest, every other file. Together they run every file of tests/python once:
# PKMSENS_PYTEST_BUILD_FILES is the one list both use.
set(PKMSENS_PYTEST_BUILD_FILES
  test_regeneration.py test_fuzz_derive.py test_plugin.py test_machine_files.py test_generated.py)
if(PKMSENS_PYTHON)
  set(_pytest_build_paths "")
  set(_pytest_ignores "")
  foreach(_f IN LISTS PKMSENS_PYTEST_BUILD_FILES)
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/${_f})
      message(FATAL_ERROR "PKMSENS_PYTEST_BUILD_FILES names ${_f}, which is not in tests/python")
    endif()
    list(APPEND _pytest_build_paths ${CMAKE_CURRENT_SOURCE_DIR}/python/${_f})
    list(APPEND _pytest_ignores --ignore=${CMAKE_CURRENT_SOURCE_DIR}/python/${_f})
  endforeach()
  add_test(NAME pytest
    COMMAND ${PKMSENS_PYTHON} -m pytest -q -W error --durations=25 ${_pytest_ignores} ${CMAKE_CURRENT_SOURCE_DIR}/python
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  add_test(NAME pytest_build
    COMMAND ${PKMSENS_PYTHON} -m pytest -q -W error --durations=15 ${_pytest_build_paths}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # COST: ctest -j starts the longest tests first (the two pytest entries, then packaging and
  # cxx_consumer), so the long poles of the run do not wait for a free slot behind the others.
  # TIMEOUT: at least 3x the idle time of each (the rule of the test command: README).
  set_tests_properties(pytest PROPERTIES TIMEOUT 3600 COST 1000)
  set_tests_properties(pytest_build PROPERTIES TIMEOUT 3600 COST 900)
endif()
