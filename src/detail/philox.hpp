#pragma once
// Philox4x64-10, the counter-based generator of Salmon, Moraes, Dror and Shaw ("Parallel
// random numbers: as easy as 1, 2, 3", SC 2011), implemented here so that pkmsens needs no
// Random123 installation, and Philox4x32-10 (random stream 2, docs/math.md#random-stream-2).
// Bit-identical to Random123's r123::Philox4x64 and r123::Philox4x32 (checked against its
// published known-answer vectors, and against the system Random123 when it is installed, in
// tests/cpp/test_philox.cpp). Header-only, no state: out = philox4x64(counter, key),
// philox4x32(counter, key).
// See docs/math.md#monte-carlo for how the Monte Carlo engine lays out its counters.
#include <array>
#include <cstdint>

namespace pkmsens {
namespace detail {

using Philox4x64Counter = std::array<std::uint64_t, 4>;
using Philox4x64Key = std::array<std::uint64_t, 2>;

// Multipliers and Weyl key increments of Philox4x64 (Random123's PHILOX_M4x64_*, PHILOX_W64_*).
constexpr std::uint64_t kPhiloxM0 = 0xD2E7470EE14C6C93ULL;
constexpr std::uint64_t kPhiloxM1 = 0xCA5A826395121157ULL;
constexpr std::uint64_t kPhiloxW0 = 0x9E3779B97F4A7C15ULL;  // golden ratio
constexpr std::uint64_t kPhiloxW1 = 0xBB67AE8584CAA73BULL;  // sqrt(3) - 1

// hi:lo = a * b (full 128-bit product).
inline std::uint64_t mulhilo64(std::uint64_t a, std::uint64_t b, std::uint64_t* hi) {
#if defined(__SIZEOF_INT128__)
  const unsigned __int128 p = static_cast<unsigned __int128>(a) * b;
  *hi = static_cast<std::uint64_t>(p >> 64);
  return static_cast<std::uint64_t>(p);
#else
  const std::uint64_t a0 = a & 0xffffffffULL, a1 = a >> 32, b0 = b & 0xffffffffULL, b1 = b >> 32;
  const std::uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
  const std::uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffULL) + (p10 & 0xffffffffULL);
  *hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
  return (mid << 32) | (p00 & 0xffffffffULL);
#endif
}

// One Philox4x64 round (Random123's _philox4x64round).
inline void philox4x64_round(std::uint64_t c[4], const std::uint64_t k[2]) {
  std::uint64_t hi0, hi1;
  const std::uint64_t lo0 = mulhilo64(kPhiloxM0, c[0], &hi0);
  const std::uint64_t lo1 = mulhilo64(kPhiloxM1, c[2], &hi1);
  const std::uint64_t c1 = c[1], c3 = c[3];
  c[0] = hi1 ^ c1 ^ k[0];
  c[1] = lo1;
  c[2] = hi0 ^ c3 ^ k[1];
  c[3] = lo0;
}

// Philox4x64 with R rounds (R = 10 is the standard, crush-resistant choice used everywhere in
// pkmsens): the first round with the key itself, then the key bumped by (W0, W1) before each
// further round.
template <int R = 10>
inline Philox4x64Counter philox4x64(const Philox4x64Counter& counter, const Philox4x64Key& key) {
  static_assert(R >= 0 && R <= 16, "Philox4x64 is defined for 0 to 16 rounds");
  std::uint64_t c[4] = {counter[0], counter[1], counter[2], counter[3]};
  std::uint64_t k[2] = {key[0], key[1]};
  for (int r = 0; r < R; ++r) {
    if (r > 0) {
      k[0] += kPhiloxW0;
      k[1] += kPhiloxW1;
    }
    philox4x64_round(c, k);
  }
  return {c[0], c[1], c[2], c[3]};
}

// ---- Philox4x32-10 (random stream 2) ----
using Philox4x32Counter = std::array<std::uint32_t, 4>;
using Philox4x32Key = std::array<std::uint32_t, 2>;

// Multipliers and Weyl key increments of Philox4x32 (Random123's PHILOX_M4x32_*, PHILOX_W32_*).
constexpr std::uint32_t kPhilox32M0 = 0xD2511F53U;
constexpr std::uint32_t kPhilox32M1 = 0xCD9E8D57U;
constexpr std::uint32_t kPhilox32W0 = 0x9E3779B9U;  // golden ratio
constexpr std::uint32_t kPhilox32W1 = 0xBB67AE85U;  // sqrt(3) - 1

// Philox4x32 with R rounds: the round of Philox4x64 on 32-bit words (32 x 32 -> 64-bit products).
template <int R = 10>
inline Philox4x32Counter philox4x32(const Philox4x32Counter& counter, const Philox4x32Key& key) {
  static_assert(R >= 0 && R <= 16, "Philox4x32 is defined for 0 to 16 rounds");
  std::uint32_t c0 = counter[0], c1 = counter[1], c2 = counter[2], c3 = counter[3];
  std::uint32_t k0 = key[0], k1 = key[1];
  for (int r = 0; r < R; ++r) {
    if (r > 0) {
      k0 += kPhilox32W0;
      k1 += kPhilox32W1;
    }
    const std::uint64_t p0 = static_cast<std::uint64_t>(kPhilox32M0) * c0;
    const std::uint64_t p1 = static_cast<std::uint64_t>(kPhilox32M1) * c2;
    const std::uint32_t hi0 = static_cast<std::uint32_t>(p0 >> 32), lo0 = static_cast<std::uint32_t>(p0);
    const std::uint32_t hi1 = static_cast<std::uint32_t>(p1 >> 32), lo1 = static_cast<std::uint32_t>(p1);
    c0 = hi1 ^ c1 ^ k0;
    c1 = lo1;
    c2 = hi0 ^ c3 ^ k1;
    c3 = lo0;
  }
  return {c0, c1, c2, c3};
}

}  // namespace detail
}  // namespace pkmsens
