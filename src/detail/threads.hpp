#pragma once
// The default number of worker threads (threads = 0): the environment variable
// PKMSENS_NUM_THREADS when set (a positive integer; anything else throws InvalidArgument),
// otherwise the CPUs this process may run on (sched_getaffinity: taskset, cgroup cpusets,
// Slurm and Dask workers restrict it), falling back to std::thread::hardware_concurrency().
namespace pkmsens {
namespace detail {

int default_thread_count();

}  // namespace detail
}  // namespace pkmsens
