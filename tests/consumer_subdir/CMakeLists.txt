# pkmsens consumed with add_subdirectory: its tests, benchmarks and Python module stay off, and
# the parent's build type (none here) is left alone. run.sh configures this project with
# BUILD_SHARED_LIBS=ON, so it also builds the shared library whose exports it checks.
cmake_minimum_required(VERSION 3.18)
project(pkmsens_subdir_consumer LANGUAGES CXX)
set(build_type_before "${CMAKE_BUILD_TYPE}")
add_subdirectory(../.. pkmsens)
if(NOT "${CMAKE_BUILD_TYPE}" STREQUAL "${build_type_before}")
  message(FATAL_ERROR "add_subdirectory(pkmsens) changed the parent's CMAKE_BUILD_TYPE from '${build_type_before}' to '${CMAKE_BUILD_TYPE}'")
endif()
foreach(t pkmsens_tests bench_kinematics _core)
  if(TARGET ${t})
    message(FATAL_ERROR "add_subdirectory(pkmsens) must not build ${t} by default")
  endif()
endforeach()
add_executable(subdir_consumer ../consumer/main.cpp)
target_link_libraries(subdir_consumer PRIVATE pkmsens::pkmsens)
