#include "quadsim/detmath.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

namespace quadsim::detmath {
namespace {

double RelErr(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

TEST(DetMath, ExpMatchesLibmWithinFewUlp) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-700, 700);
  for (int i = 0; i < 20000; ++i) {
    const double x = i < 10000 ? u(rng) : u(rng) / 100;
    EXPECT_LT(RelErr(Exp(x), std::exp(x)), 4e-16) << x;
  }
  EXPECT_EQ(Exp(0.0), 1.0);
  EXPECT_TRUE(std::isfinite(Exp(1e6)));
  EXPECT_GT(Exp(-1e6), 0.0);
}

TEST(DetMath, SinCosMatchLibm) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-100, 100);
  for (int i = 0; i < 20000; ++i) {
    const double x = i < 10000 ? u(rng) : u(rng) / 60;
    double s, c;
    SinCos(x, &s, &c);
    EXPECT_NEAR(s, std::sin(x), 3e-16) << x;
    EXPECT_NEAR(c, std::cos(x), 3e-16) << x;
  }
}

TEST(DetMath, LogAndPowMatchLibm) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-30, 30);
  for (int i = 0; i < 20000; ++i) {
    const double x = std::exp(u(rng));
    EXPECT_LT(std::abs(Log(x) - std::log(x)), 4e-16 * std::max(1.0, std::abs(std::log(x)))) << x;
    const double a = 0.5 + (i % 101) / 100.0;
    EXPECT_LT(RelErr(PowAbs(-x, a), std::pow(x, a)), 2e-14) << x << " " << a;
  }
  EXPECT_EQ(PowAbs(0.0, 0.7), 0.0);
}

TEST(DetMath, VectorLanesEqualScalarBitForBit) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-50, 50);
  for (int i = 0; i < 5000; ++i) {
    V4 x{u(rng), u(rng), u(rng) / 10, u(rng) / 100};
    V4 e = Exp(x), s, c;
    SinCos(x, &s, &c);
    V4 p = PowAbs(x, V4{0.6, 1.3, 0.9, 1.5});
    for (int l = 0; l < 4; ++l) {
      double sl, cl;
      SinCos(x[l], &sl, &cl);
      const double el = Exp(x[l]);
      EXPECT_EQ(std::memcmp(&e[l], &el, 8), 0);
      EXPECT_EQ(s[l], sl);
      EXPECT_EQ(c[l], cl);
      const double a[4] = {0.6, 1.3, 0.9, 1.5};
      EXPECT_EQ(p[l], PowAbs(x[l], a[l]));
    }
  }
}

// Eight lanes compiled for AVX-512 (mask registers, EVEX encodings), as the kernel's AVX-512
// build compiles them.
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) void EightLanes(
    const double* x, const double* a, double* e, double* s, double* c, double* p, double* m) {
  V8 xv, av;
  std::memcpy(&xv, x, sizeof xv);
  std::memcpy(&av, a, sizeof av);
  V8 ev = Exp(xv), sv, cv;
  SinCos(xv, &sv, &cv);
  const V8 pv = PowAbs(xv, av);
  // A select whose mask combines two comparisons, around a max (the pattern GCC 12 scalarises
  // when spelt as a conditional).
  const V8 mv = Select((xv > 0.0) & (av < 1.0), Max(xv, av), Clamp(xv, Splat<V8>(-1.0), av));
  std::memcpy(e, &ev, sizeof ev);
  std::memcpy(s, &sv, sizeof sv);
  std::memcpy(c, &cv, sizeof cv);
  std::memcpy(p, &pv, sizeof pv);
  std::memcpy(m, &mv, sizeof mv);
}

TEST(DetMath, Avx512LanesEqualScalarBitForBit) {
  if (!(__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw"))) {
    GTEST_SKIP() << "this CPU has no AVX-512 (F, DQ, VL, BW)";
  }
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-50, 50), ua(0.5, 1.5);
  for (int i = 0; i < 5000; ++i) {
    double x[8], a[8], e[8], s[8], c[8], p[8], m[8];
    for (int l = 0; l < 8; ++l) {
      x[l] = u(rng) / (1 << (l % 4 * 3));
      a[l] = ua(rng);
    }
    EightLanes(x, a, e, s, c, p, m);
    for (int l = 0; l < 8; ++l) {
      double sl, cl;
      SinCos(x[l], &sl, &cl);
      const double el = Exp(x[l]), pl = PowAbs(x[l], a[l]);
      const double ml = x[l] > 0.0 && a[l] < 1.0 ? Max(x[l], a[l]) : Clamp(x[l], -1.0, a[l]);
      EXPECT_EQ(std::memcmp(&e[l], &el, 8), 0) << x[l];
      EXPECT_EQ(std::memcmp(&s[l], &sl, 8), 0) << x[l];
      EXPECT_EQ(std::memcmp(&c[l], &cl, 8), 0) << x[l];
      EXPECT_EQ(std::memcmp(&p[l], &pl, 8), 0) << x[l] << " " << a[l];
      EXPECT_EQ(std::memcmp(&m[l], &ml, 8), 0) << x[l] << " " << a[l];
    }
  }
}

}  // namespace
}  // namespace quadsim::detmath
