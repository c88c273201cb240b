# A tiny outside project that uses an installed pkmsens through find_package, as users do.
cmake_minimum_required(VERSION 3.18)
project(pkmsens_consumer LANGUAGES CXX)
find_package(pkmsens 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pkmsens::pkmsens)
