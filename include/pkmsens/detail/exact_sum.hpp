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
    const unsigned __int128 v = static_cast<unsigned __int128>(m) << (shift & 31);
    const int l = shift >> 5;
    limb_[l] += static_cast<std::uint64_t>(v) & 0xffffffffULL;
    limb_[l + 1] += static_cast<std::uint64_t>(v >> 32) & 0xffffffffULL;
    limb_[l + 2] += static_cast<std::uint64_t>(v >> 64);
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
    unsigned __int128 V = 0;
    for (int i = top; i >= base; --i) V = (V << 32) | d[i];
    const double h = static_cast<double>(V);
    const unsigned __int128 H = static_cast<unsigned __int128>(h);  // h <= 2^96 is an exact integer
    const double l = V >= H ? static_cast<double>(V - H) : -static_cast<double>(H - V);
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

// mean = S1 / n and the sample std sqrt((S2 - S1^2 / n) / (n - 1)) (NaN for n < 2) from exact
// sums S1 of n values and S2 of their squares, in quadruple (or extended) precision from the
// top 128 bits of each sum: within an ulp of the correctly rounded values (the Python layer
// computes those from the exact digits).
inline void mean_std_of_sums(const ExactSum& s1, const ExactSum& s2, std::uint64_t n, double* mean, double* std_dev) {
#if defined(__SIZEOF_FLOAT128__) && !defined(__clang__)
  using Q = __float128;
#else
  using Q = long double;
#endif
  auto to_q = [](const ExactSum& s) {
    const std::vector<std::uint32_t> d = s.digits();
    int top = ExactSum::kLimbs - 1;
    while (top > 0 && d[top] == 0) --top;
    const int base = top >= 3 ? top - 3 : 0;
    Q v = 0;
    for (int i = top; i >= base; --i) v = v * Q(4294967296.0) + Q(d[i]);
    // times 2^(32 base - 1074), in exact power-of-two steps
    int e = 32 * base - 1074;
    while (e > 0) {
      const int k = e > 60 ? 60 : e;
      v *= Q(static_cast<double>(std::uint64_t(1) << k));
      e -= k;
    }
    while (e < 0) {
      const int k = -e > 60 ? 60 : -e;
      v /= Q(static_cast<double>(std::uint64_t(1) << k));
      e += k;
    }
    return v;
  };
  const Q S1 = to_q(s1), S2 = to_q(s2), N = Q(static_cast<double>(n));
  *mean = static_cast<double>(S1 / N);
  if (n < 2) {
    *std_dev = __builtin_nan("");
    return;
  }
  Q var = (S2 - S1 * (S1 / N)) / (N - Q(1.0));
  if (var < 0) var = 0;
  *std_dev = __builtin_sqrt(static_cast<double>(var));
}

}  // namespace detail
}  // namespace pkmsens
