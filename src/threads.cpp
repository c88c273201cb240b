// Default thread count: see src/detail/threads.hpp.
#include "detail/threads.hpp"

#include <cerrno>
#include <cstdlib>
#include <string>
#include <thread>

#if defined(__linux__)
#include <sched.h>
#endif

#include "pkmsens/errors.hpp"

namespace pkmsens {
namespace detail {

int default_thread_count() {
  if (const char* env = std::getenv("PKMSENS_NUM_THREADS")) {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(env, &end, 10);
    if (end == env || *end != '\0' || errno != 0 || v < 1 || v > 4096)
      throw InvalidArgument(std::string("PKMSENS_NUM_THREADS must be an integer in [1, 4096], got '") + env + "'");
    return static_cast<int>(v);
  }
#if defined(__linux__)
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return n;
  }
#endif
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

}  // namespace detail
}  // namespace pkmsens
