// Deterministic elementary functions for the simulation kernel.
//
// Why not <cmath>: glibc selects exp/sin/cos/log implementations at load time by CPU (FMA and
// AVX2 variants), and they are not guaranteed to round identically. A candidate's result must be
// the same bits on every worker, so the kernel uses these instead: each function is a fixed
// sequence of IEEE-754 additions, multiplications and divisions (no FMA: the project builds with
// -ffp-contract=off), which round identically on every x86-64 CPU and in every lane width.
//
// Every function is a template over the lane type: `double` (one candidate), `V4` or `V8` (four
// or eight candidates in lockstep, GCC vector extensions). All instantiations perform the same
// operations lane by lane, so a candidate's result does not depend on which lane, which lane width
// or which build computed it.
// Accuracy is within a few ulp over the ranges the simulation uses (tested against <cmath>).
#pragma once

#include <cstdint>
#include <cstring>

// Everything is force-inlined so that the kernel's AVX2 and AVX-512 entry points (target(...)
// functions) get vector code for all of it, while nothing out of line is ever compiled for them.
#define QS_INLINE inline __attribute__((always_inline))

namespace quadsim::detmath {

typedef double V4 __attribute__((vector_size(32)));
typedef std::int64_t V4i __attribute__((vector_size(32)));
// Eight lanes: one AVX-512 register of doubles.
typedef double V8 __attribute__((vector_size(64)));
typedef std::int64_t V8i __attribute__((vector_size(64)));

template <class T>
struct Lane;
template <>
struct Lane<double> {
  using Int = std::int64_t;
  using Mask = bool;
  static constexpr int kWidth = 1;
};
template <>
struct Lane<V4> {
  using Int = V4i;
  using Mask = V4i;
  static constexpr int kWidth = 4;
};
template <>
struct Lane<V8> {
  using Int = V8i;
  using Mask = V8i;
  static constexpr int kWidth = 8;
};

template <class T>
QS_INLINE T Splat(double c) {
  if constexpr (Lane<T>::kWidth == 1) {
    return c;
  } else {
    return T{} + c;
  }
}

template <class T>
QS_INLINE typename Lane<T>::Int Bits(T x) {
  typename Lane<T>::Int i;
  std::memcpy(&i, &x, sizeof x);
  return i;
}

template <class T>
QS_INLINE T FromBits(typename Lane<T>::Int i) {
  T x;
  std::memcpy(&x, &i, sizeof x);
  return x;
}

// Lane masks of comparisons (a mask lane is all ones or all zeros; for one lane, a bool).
//
// Why functions rather than the operators for eight lanes: GCC 12 gives a comparison written in
// code compiled for the baseline ISA (as these templates are) a vector-of-64-bit-booleans type.
// AVX-512 compares into mask registers and has no instructions for such vectors, so once two
// of them are combined with & or | and the code is inlined into the AVX-512 kernel, GCC splits
// the combination into eight scalar compares per comparison (measured: a third of the kernel's
// time). The empty asm turns each result into an ordinary integer vector first, which & and |
// handle in one instruction. The lanes a comparison selects are the same either way.
template <class T>
QS_INLINE typename Lane<T>::Mask AsMask(typename Lane<T>::Mask m) {
#if defined(__GNUC__) && !defined(__clang__)
  // GCC only: clang has no such split, and refuses a 512-bit "v" operand outside AVX-512 code.
  if constexpr (Lane<T>::kWidth == 8) __asm__("" : "+v"(m));
#endif
  return m;
}
template <class T, class U>
QS_INLINE typename Lane<T>::Mask Lt(T a, U b) {
  return AsMask<T>(a < b);
}
template <class T, class U>
QS_INLINE typename Lane<T>::Mask Le(T a, U b) {
  return AsMask<T>(a <= b);
}
template <class T, class U>
QS_INLINE typename Lane<T>::Mask Gt(T a, U b) {
  return AsMask<T>(a > b);
}
template <class T, class U>
QS_INLINE typename Lane<T>::Mask Ge(T a, U b) {
  return AsMask<T>(a >= b);
}
template <class T, class U>
QS_INLINE typename Lane<T>::Mask Eq(T a, U b) {
  return AsMask<T>(a == b);
}
template <class T, class U>
QS_INLINE typename Lane<T>::Mask Ne(T a, U b) {
  return AsMask<T>(a != b);
}

// mask ? a : b lane by lane. For eight lanes it is spelt as bit operations (one vpternlogq), for
// the same reason as above; the chosen bits are the same either way.
template <class T, class M>
QS_INLINE T Select(M mask, T a, T b) {
  if constexpr (Lane<T>::kWidth == 8) {
    return FromBits<T>((Bits(a) & mask) | (Bits(b) & ~mask));
  } else {
    return mask ? a : b;
  }
}

template <class T>
QS_INLINE T Min(T a, T b) {
  return a < b ? a : b;
}
template <class T>
QS_INLINE T Max(T a, T b) {
  return a > b ? a : b;
}
template <class T>
QS_INLINE T Clamp(T x, T lo, T hi) {
  return Min(Max(x, lo), hi);
}

inline constexpr std::int64_t kSignBit = static_cast<std::int64_t>(0x8000000000000000ULL);
inline constexpr std::int64_t kAbsMask = 0x7fffffffffffffffLL;

template <class T>
QS_INLINE T Abs(T x) {
  return FromBits<T>(Bits(x) & kAbsMask);
}

// |mag| with the sign of `sign_of` (sign(0) contributes +0 or -0, both equal to zero).
template <class T>
QS_INLINE T CopySign(T mag, T sign_of) {
  return FromBits<T>((Bits(mag) & kAbsMask) | (Bits(sign_of) & kSignBit));
}

// Adding 1.5 * 2^52 rounds to the nearest integer (ties to even) and leaves that integer in the
// low mantissa bits, which the range reductions below read without a float-to-int conversion.
inline constexpr double kRoundShift = 6755399441055744.0;

template <class T>
QS_INLINE T Sqrt(T x) {
  if constexpr (Lane<T>::kWidth == 1) {
    return __builtin_sqrt(x);  // IEEE correctly rounded (sqrtsd), identical on every CPU
  } else {
    T out;
    for (int l = 0; l < Lane<T>::kWidth; ++l) out[l] = __builtin_sqrt(x[l]);
    return out;
  }
}

// e^x for N independent arguments at once, in place. The arguments are clamped to [-708, 709],
// so every result is finite and normal. Evaluating N together interleaves N independent
// polynomial chains (throughput- rather than latency-bound); each value's operations are the
// same as for N = 1, so the grouping never changes a result.
template <int N, class T>
QS_INLINE void ExpN(T* x) {
  constexpr double kLog2e = 1.4426950408889634;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // 32 significant bits: n * kLn2Hi is exact
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  // Taylor coefficients 1/k!, k = 12 ... 0: truncation error below 2e-16 on |r| <= ln2 / 2.
  constexpr double kC[13] = {1.0 / 479001600.0, 1.0 / 39916800.0,
                             1.0 / 3628800.0,    1.0 / 362880.0,    1.0 / 40320.0,
                             1.0 / 5040.0,       1.0 / 720.0,       1.0 / 120.0,
                             1.0 / 24.0,         1.0 / 6.0,         0.5,
                             1.0,                1.0};
  T t[N], r[N], p[N];
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) {
    const T xi = Clamp(x[i], Splat<T>(-708.0), Splat<T>(709.0));
    t[i] = xi * kLog2e + kRoundShift;
    const T n = t[i] - kRoundShift;
    r[i] = xi - n * kLn2Hi;
    r[i] = r[i] - n * kLn2Lo;
    p[i] = Splat<T>(kC[0]);
  }
#pragma GCC unroll 16
  for (int k = 1; k < 13; ++k) {
#pragma GCC unroll 32
    for (int i = 0; i < N; ++i) p[i] = p[i] * r[i] + kC[k];
  }
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) {
    // 2^n: n + 1023 sits in the low bits of t; shifting it into the exponent field drops the rest.
    x[i] = p[i] * FromBits<T>((Bits(t[i]) + 1023) << 52);
  }
}

template <class T>
QS_INLINE T Exp(T x) {
  ExpN<1>(&x);
  return x;
}

// sin and cos of N arguments by Cody-Waite reduction modulo pi/2 (accurate for |x| below about
// 1e5; larger arguments still give a deterministic, bounded value). Grouped like ExpN.
template <int N, class T>
QS_INLINE void SinCosN(const T* x, T* sin_out, T* cos_out) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;  // 33 bits
  constexpr double kPio2_2 = 6.07710050630396597660e-11;  // 33 bits
  constexpr double kPio2_3 = 2.02226624871116645580e-21;
  // sin r = r + r z S(z), cos r = 1 + z C(z), z = r^2: Taylor to r^15 and r^16, truncation error
  // below 1e-16 relative on |r| <= pi/4.
  constexpr double kS[7] = {-1.0 / 1307674368000.0, 1.0 / 6227020800.0, -1.0 / 39916800.0,
                            1.0 / 362880.0,         -1.0 / 5040.0,      1.0 / 120.0,
                            -1.0 / 6.0};
  constexpr double kC[8] = {1.0 / 20922789888000.0, -1.0 / 87178291200.0, 1.0 / 479001600.0,
                            -1.0 / 3628800.0,       1.0 / 40320.0,        -1.0 / 720.0,
                            1.0 / 24.0,             -0.5};
  T t[N], r[N], z[N], s[N], c[N];
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) {
    t[i] = x[i] * kTwoOverPi + kRoundShift;
    const T k = t[i] - kRoundShift;
    r[i] = x[i] - k * kPio2_1;
    r[i] = r[i] - k * kPio2_2;
    r[i] = r[i] - k * kPio2_3;  // |r| <= pi/4
    z[i] = r[i] * r[i];
    s[i] = Splat<T>(kS[0]);
    c[i] = Splat<T>(kC[0]);
  }
#pragma GCC unroll 16
  for (int k = 1; k < 8; ++k) {
#pragma GCC unroll 32
    for (int i = 0; i < N; ++i) {
      if (k < 7) s[i] = s[i] * z[i] + kS[k];
      c[i] = c[i] * z[i] + kC[k];
    }
  }
#pragma GCC unroll 32
  for (int i = 0; i < N; ++i) {
    const T sr = r[i] + r[i] * z[i] * s[i];
    const T cr = 1.0 + z[i] * c[i];
    // Quadrant q = k mod 4: sin x = (s, c, -s, -c)[q], cos x = (c, -s, -c, s)[q].
    const auto q = Bits(t[i]);
    const auto odd = (q & 1) != 0;
    const T sin_base = Select(odd, cr, sr);
    const T cos_base = Select(odd, sr, cr);
    sin_out[i] = FromBits<T>(Bits(sin_base) ^ ((q & 2) << 62));
    cos_out[i] = FromBits<T>(Bits(cos_base) ^ (((q + 1) & 2) << 62));
  }
}

template <class T>
QS_INLINE void SinCos(T x, T* sin_out, T* cos_out) {
  SinCosN<1>(&x, sin_out, cos_out);
}

// Natural logarithm for positive, normal x (the only use is |beta|^alpha with |beta| > 1e-300).
template <class T>
QS_INLINE T Log(T x) {
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kSqrt2 = 1.4142135623730951;
  const auto b = Bits(x);
  auto e = ((b >> 52) & 0x7ff) - 1023;
  T m = FromBits<T>((b & 0x000fffffffffffffLL) | 0x3ff0000000000000LL);  // m in [1, 2)
  const auto big = Gt(m, kSqrt2);
  m = Select(big, m * 0.5, m);
  if constexpr (Lane<T>::kWidth == 1) {
    e += big ? 1 : 0;
  } else {
    e -= big;  // a true vector comparison is -1
  }
  const T ed = FromBits<T>(e + Bits(Splat<T>(kRoundShift))) - kRoundShift;
  const T s = (m - 1.0) / (m + 1.0);  // |s| <= 0.1716
  const T z = s * s;
  // log m = 2 atanh s = 2 (s + s^3/3 + ...); terms to z^11 leave an error below 1e-17.
  T p = Splat<T>(1.0 / 23.0);
  p = p * z + 1.0 / 21.0;
  p = p * z + 1.0 / 19.0;
  p = p * z + 1.0 / 17.0;
  p = p * z + 1.0 / 15.0;
  p = p * z + 1.0 / 13.0;
  p = p * z + 1.0 / 11.0;
  p = p * z + 1.0 / 9.0;
  p = p * z + 1.0 / 7.0;
  p = p * z + 1.0 / 5.0;
  p = p * z + 1.0 / 3.0;
  const T log_m = 2.0 * s + 2.0 * s * z * p;
  return ed * kLn2Hi + (log_m + ed * kLn2Lo);
}

// |x|^a for a > 0; exactly 0 for |x| <= 1e-300 (where the result is below any gain's resolution).
template <class T>
QS_INLINE T PowAbs(T x, T a) {
  const T ax = Abs(x);
  const auto tiny = Le(ax, 1e-300);
  const T safe = Select(tiny, Splat<T>(1.0), ax);
  return Select(tiny, Splat<T>(0.0), Exp(a * Log(safe)));
}

}  // namespace quadsim::detmath
