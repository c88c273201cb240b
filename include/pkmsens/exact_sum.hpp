#pragma once
// Exact sums of non-negative doubles (a Kulisch-style fixed-point accumulator), so that the
// Monte Carlo statistics do not depend on the order of the additions: a run split into chunks
// anywhere, merged in any order, gives the same sums bit for bit as one run.
// See docs/math.md#monte-carlo.
//
// Every finite double x >= 0 is an integer multiple of u = 2^-1074; the accumulator holds
// sum(x) / u exactly as kLimbs base-2^32 digits (each kept in a 64-bit limb, carries propagated
// lazily every 2^31 additions, so add() costs three integer additions).
#include <cstdint>
#include <cstring>
#include <vector>

namespace pkmsens {
namespace detail {

// The biased binary exponent of a double (0 for zero and the subnormals).
inline int biased_exponent(double x) {
  std::uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  return static_cast<int>((bits >> 52) & 0x7ff);
}

class ExactSum {
 public:
  // 2^2048 * 2^53 / 2^-1074 needs 2175 bits: 68 digits of 32 bits, plus headroom.
  static constexpr int kLimbs = 70;

  ExactSum() { std::memset(limb_, 0, sizeof limb_); }

  // x must be finite and >= 0 (the caller filters failed samples; negative zero counts as 0).
  void add(double x) {
    add_unnormalized(x);
    if (++pending_ >= kMaxPending) normalize();
  }
  // add() without the carry bookkeeping: the caller calls normalize() at least every
  // kMaxPending additions (the engine does it once per block of samples).
  static constexpr std::uint64_t kMaxPending = std::uint64_t(1) << 31;
  void add_unnormalized(double x) {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const int e = static_cast<int>((bits >> 52) & 0x7ff);
    std::uint64_t m = bits & 0x000fffffffffffffULL;
    int shift = 0;
    if (e != 0) {
      m |= 0x0010000000000000ULL;
      shift = e - 1;
    }
    const int l = shift >> 5;
    const int s = shift & 31;
    // m << s spans at most 85 bits: three digits.
    const std::uint64_t lo = m << s;  // the low 64 bits
    const std::uint64_t hi = s ? (m >> (64 - s)) : 0;
    limb_[l] += lo & 0xffffffffULL;
    limb_[l + 1] += lo >> 32;
    limb_[l + 2] += hi;
  }
  // Adds m * 2^shift * u for an integer m < 2^64 and 0 <= shift <= 2045 (one ExactSumBlock
  // bucket): spans at most 96 bits, three digits. Counts as one addition for note_added().
  void add_integer_unnormalized(std::uint64_t m, int shift) {
    const int l = shift >> 5;
    const int s = shift & 31;
    const std::uint64_t lo = m << s;                   // bits 0-63 of m 2^s
    const std::uint64_t hi = s ? (m >> (64 - s)) : 0;  // bits 64-95
    limb_[l] += lo & 0xffffffffULL;
    limb_[l + 1] += lo >> 32;
    limb_[l + 2] += hi;
  }
  // Counts n additions made with add_unnormalized; normalizes when the headroom runs out.
  void note_added(std::uint64_t n) {
    pending_ += n;
    if (pending_ >= kMaxPending - 4096) normalize();
  }

  void merge(const ExactSum& other) {
    ExactSum b = other;
    b.normalize();
    normalize();
    for (int i = 0; i < kLimbs; ++i) limb_[i] += b.limb_[i];
    normalize();
  }

  // Propagates the carries: afterwards every digit is < 2^32.
  void normalize() {
    std::uint64_t carry = 0;
    for (int i = 0; i < kLimbs; ++i) {
      const std::uint64_t v = limb_[i] + carry;
      limb_[i] = v & 0xffffffffULL;
      carry = v >> 32;
    }
    pending_ = 0;
  }

  // The normalized digits, least significant first: sum = sum_i digits[i] 2^(32 i) u.
  std::vector<std::uint32_t> digits() const {
    ExactSum c = *this;
    c.normalize();
    std::vector<std::uint32_t> d(kLimbs);
    for (int i = 0; i < kLimbs; ++i) d[i] = static_cast<std::uint32_t>(c.limb_[i]);
    return d;
  }

  // The sum as a double-double hi + lo (about 96 significant bits).
  void to_double_double(double* hi, double* lo) const {
    const std::vector<std::uint32_t> d = digits();
    int top = kLimbs - 1;
    while (top > 0 && d[top] == 0) --top;
    // the top three digits as one integer V (< 2^96), the rest dropped (relative 2^-64)
    const int base = top >= 2 ? top - 2 : 0;
    // V = vh 2^64 + vl (vh < 2^32), rounded to nearest even to h = q 2^k, and l = V - h exactly
    // (|l| <= 2^(k-1) < 2^43), in 64-bit integers only (no 128-bit type: portable C++17).
    std::uint64_t vh = 0, vl = 0;
    for (int i = top; i >= base; --i) {
      vh = (vh << 32) | (vl >> 32);
      vl = (vl << 32) | d[i];
    }
    const int n = vh != 0 ? 64 + bit_length(vh) : bit_length(vl);
    double h = 0, l = 0;
    if (n <= 53) {
      h = static_cast<double>(vl);  // exact (vh = 0)
    } else {
      const int k = n - 53;  // in [1, 43]
      std::uint64_t q = (vl >> k) | (vh << (64 - k));
      const std::uint64_t r = vl & ((std::uint64_t(1) << k) - 1), half = std::uint64_t(1) << (k - 1);
      const bool up = r > half || (r == half && (q & 1) != 0);
      q += up ? 1 : 0;                        // q <= 2^53: exact as a double
      h = ldexp_(static_cast<double>(q), k);  // exact
      l = up ? -static_cast<double>((std::uint64_t(1) << k) - r) : static_cast<double>(r);
    }
    const int scale = 32 * base - 1074;
    *hi = ldexp_(h, scale);
    *lo = ldexp_(l, scale);
  }

  double to_double() const {
    double h, l;
    to_double_double(&h, &l);
    return h + l;
  }

  bool operator==(const ExactSum& o) const { return digits() == o.digits(); }

 private:
  static int bit_length(std::uint64_t x) {
    int n = 0;
    while (x != 0) {
      x >>= 1;
      ++n;
    }
    return n;
  }
  static double ldexp_(double x, int e) {
    // exact scaling by 2^e in steps that stay in range (e in [-1074, 1200])
    while (e > 1000) {
      x *= 0x1p1000;
      e -= 1000;
    }
    while (e < -1000) {
      x *= 0x1p-1000;
      e += 1000;
    }
    std::uint64_t b = static_cast<std::uint64_t>(1023 + e) << 52;
    double p;
    std::memcpy(&p, &b, sizeof p);
    return x * p;
  }
  std::uint64_t limb_[kLimbs];
  std::uint64_t pending_ = 0;
};

// Exact sums of blocks of at most kMaxBlock non-negative doubles, added to an ExactSum in one
// go: within a block each value costs one integer addition (its 53-bit significand into the
// bucket of its binary exponent) instead of three; flush() adds every touched bucket, an
// integer < 2^64 times a power of two, to the ExactSum. Exact, so the sums stay order-free.
class ExactSumBlock {
 public:
  static constexpr int kMaxBlock = 2048;  // 2048 significands < 2^53 sum to < 2^64
  ExactSumBlock() { std::memset(bucket_, 0, sizeof bucket_); }
  // x must be finite and >= 0 (negative zero counts as 0); at most kMaxBlock adds per flush.
  void add(double x) {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    const int e = static_cast<int>((bits >> 52) & 0x7ff);
    const std::uint64_t m = (bits & 0x000fffffffffffffULL) | (e != 0 ? 0x0010000000000000ULL : 0);
    bucket_[e] += m;
    lo_ = e < lo_ ? e : lo_;
    hi_ = e > hi_ ? e : hi_;
  }
  // Adds the block to `sum` and empties the buckets.
  void flush(ExactSum& sum) {
    std::uint64_t added = 0;
    for (int e = lo_; e <= hi_; ++e) {
      if (bucket_[e] == 0) continue;
      sum.add_integer_unnormalized(bucket_[e], e > 0 ? e - 1 : 0);  // x = m 2^(e-1) u (e = 0: m u)
      bucket_[e] = 0;
      ++added;
    }
    sum.note_added(added);
    lo_ = kExponents;
    hi_ = -1;
  }

 private:
  static constexpr int kExponents = 2047;  // biased exponents of the finite doubles
  std::uint64_t bucket_[kExponents];
  int lo_ = kExponents, hi_ = -1;  // the touched range of buckets
};

}  // namespace detail
}  // namespace pkmsens
