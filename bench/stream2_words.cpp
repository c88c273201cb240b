// Development check of random stream 2 (docs/math.md#random-stream-2), not a test and not run in
// CI: writes the raw 64-bit values of the Monte Carlo's main draws (sample i = 0, 1, ..., call j,
// value h, in the order i, then j, then h) to standard output, for a statistical battery:
//
//   build/cpp/bench/stream2_words [seed = 0] [calls per sample = 3] | RNG_test stdin64   # PractRand
//   build/cpp/bench/stream2_words 0 3 | testu01_smallcrush_stdin                         # TestU01 (a stdin driver)
//
// Runs until the reader closes the pipe. The values are the stream's own (philox32_pairs_simd, the
// same kernel the draws use), so the battery sees exactly what the ziggurat and the uniforms consume.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "detail/simd.hpp"

int main(int argc, char** argv) {
  const std::uint64_t seed = argc > 1 ? std::strtoull(argv[1], nullptr, 0) : 0;
  const std::uint64_t calls = argc > 2 ? std::strtoull(argv[2], nullptr, 0) : 3;
  if (calls < 1 || calls > 1000) {
    std::fprintf(stderr, "stream2_words: calls per sample must be in [1, 1000]\n");
    return 2;
  }
  std::uint64_t keys[20];
  pkmsens::detail::round_keys32(seed, keys);
  const std::size_t n = 4096;
  std::vector<std::uint64_t> pairs(2 * n * calls), out(2 * n * calls);
  for (std::uint64_t first = 0;; first += n) {
    for (std::uint64_t j = 0; j < calls; ++j)
      pkmsens::detail::philox32_pairs_simd(first, n, j, 0, keys, pairs.data() + 2 * n * j);
    for (std::size_t q = 0; q < n; ++q)
      for (std::uint64_t j = 0; j < calls; ++j)
        for (int h = 0; h < 2; ++h) out[(q * calls + j) * 2 + h] = pairs[2 * n * j + h * n + q];
    if (std::fwrite(out.data(), sizeof(std::uint64_t), out.size(), stdout) != out.size()) return 0;
  }
}
