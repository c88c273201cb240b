# Configured by run.sh with every system prefix hidden: pkmsens' dependency search must stop with
# a message naming the missing dependency and how to get it.
cmake_minimum_required(VERSION 3.18)
project(pkmsens_missing_deps LANGUAGES CXX)
include(${CMAKE_CURRENT_LIST_DIR}/../../cmake/pkmsensDependencies.cmake)
