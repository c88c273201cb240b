// The project's own Philox4x64 against Random123: the published known-answer vectors
// (Random123 examples/kat_vectors), and, when the system Random123 headers are installed,
// r123::Philox4x64 itself on many random counters and keys, for 10 and fewer rounds.
#include "catch.hpp"

#include <random>

#include "detail/philox.hpp"

#if defined(__has_include)
#if __has_include(<Random123/philox.h>)
#include <Random123/philox.h>
#define PKMSENS_HAVE_RANDOM123 1
#endif
#endif

using pkmsens::detail::philox4x64;
using pkmsens::detail::Philox4x64Counter;
using pkmsens::detail::Philox4x64Key;

TEST_CASE("Philox4x64-10 reproduces Random123's known-answer vectors", "[philox]") {
  struct Kat {
    Philox4x64Counter ctr;
    Philox4x64Key key;
    Philox4x64Counter expected;
  };
  const std::uint64_t ones = ~std::uint64_t(0);
  const Kat kats[] = {
      {{0, 0, 0, 0},
       {0, 0},
       {0x16554d9eca36314cULL, 0xdb20fe9d672d0fdcULL, 0xd7e772cee186176bULL, 0x7e68b68aec7ba23bULL}},
      {{ones, ones, ones, ones},
       {ones, ones},
       {0x87b092c3013fe90bULL, 0x438c3c67be8d0224ULL, 0x9cc7d7c69cd777b6ULL, 0xa09caebf594f0ba0ULL}},
      {{0x243f6a8885a308d3ULL, 0x13198a2e03707344ULL, 0xa4093822299f31d0ULL, 0x082efa98ec4e6c89ULL},
       {0x452821e638d01377ULL, 0xbe5466cf34e90c6cULL},
       {0xa528f45403e61d95ULL, 0x38c72dbd566e9788ULL, 0xa5a1610e72fd18b5ULL, 0x57bd43b5e52b7fe6ULL}},
  };
  for (const Kat& k : kats) CHECK(philox4x64<10>(k.ctr, k.key) == k.expected);
}

TEST_CASE("Philox4x64 portable 64x64 multiply matches the 128-bit one", "[philox]") {
  std::mt19937_64 gen(11);
  for (int t = 0; t < 1000; ++t) {
    const std::uint64_t a = gen(), b = t < 4 ? ~std::uint64_t(0) - t : gen();
    std::uint64_t hi;
    const std::uint64_t lo = pkmsens::detail::mulhilo64(a, b, &hi);
    // the schoolbook product on 32-bit halves, written out independently
    const std::uint64_t a0 = a & 0xffffffffULL, a1 = a >> 32, b0 = b & 0xffffffffULL, b1 = b >> 32;
    const std::uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    const std::uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffULL) + (p10 & 0xffffffffULL);
    CHECK(hi == p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32));
    CHECK(lo == a * b);
  }
}

#ifdef PKMSENS_HAVE_RANDOM123
template <int R>
void compare_with_random123(std::mt19937_64& gen) {
  for (int t = 0; t < 2000; ++t) {
    const Philox4x64Counter c = {gen(), gen(), t % 3 ? gen() : 0, t % 5 ? gen() : 0};
    const Philox4x64Key k = {gen(), gen()};
    const typename r123::Philox4x64_R<R>::ctr_type rc = {{c[0], c[1], c[2], c[3]}};
    const typename r123::Philox4x64_R<R>::key_type rk = {{k[0], k[1]}};
    const auto ref = r123::Philox4x64_R<R>()(rc, rk);
    const Philox4x64Counter mine = philox4x64<R>(c, k);
    for (int w = 0; w < 4; ++w) REQUIRE(mine[w] == ref[w]);
  }
}

TEST_CASE("Philox4x64 equals the system Random123 on random counters and keys", "[philox]") {
  std::mt19937_64 gen(2024);
  compare_with_random123<10>(gen);
  compare_with_random123<7>(gen);
  compare_with_random123<1>(gen);
}
#endif
