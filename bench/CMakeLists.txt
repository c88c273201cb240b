# Benchmarks: never run as tests; each prints timings and ratios measured in the same run.
add_executable(bench_kinematics bench_kinematics.cpp)
target_link_libraries(bench_kinematics PRIVATE pkmsens::pkmsens)
add_executable(bench_mc_engine bench_mc_engine.cpp)
target_link_libraries(bench_mc_engine PRIVATE pkmsens::pkmsens)
target_include_directories(bench_mc_engine PRIVATE ${PROJECT_SOURCE_DIR}/src)  # src/detail/random.hpp
add_executable(bench_machine_mc bench_machine_mc.cpp)
target_link_libraries(bench_machine_mc PRIVATE pkmsens::pkmsens)
add_executable(bench_stiffness bench_stiffness.cpp)
target_link_libraries(bench_stiffness PRIVATE pkmsens::pkmsens)
add_executable(bench_joint bench_joint.cpp)
target_link_libraries(bench_joint PRIVATE pkmsens::pkmsens)
# Development check of random stream 2's raw values for PractRand / TestU01 (docs/math.md#random-stream-2).
add_executable(stream2_words stream2_words.cpp)
target_link_libraries(stream2_words PRIVATE pkmsens::pkmsens)
target_include_directories(stream2_words PRIVATE ${PROJECT_SOURCE_DIR}/src)
