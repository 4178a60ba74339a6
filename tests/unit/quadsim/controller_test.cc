#include "quadsim/controller.h"

#include <gtest/gtest.h>

#include <cmath>

namespace quadsim {
namespace {

TEST(Nlpid, ZeroInZeroOut) {
  EXPECT_EQ(NlpidTerm(0.0, 3, 4, 1.0, 1.0), 0.0);
  EXPECT_EQ(NlpidTerm(0.0, 3, 4, 0.7, 2.0), 0.0);
}

TEST(Nlpid, MuZeroIsLinearWithHalfK2) {
  for (double b : {-2.0, -0.1, 0.3, 5.0}) {
    EXPECT_NEAR(NlpidTerm(b, 3, 4, 1.0, 0.0), (3 + 2) * b, 1e-15 * std::abs(b) * 5);
  }
}

TEST(Nlpid, LargeMuLeavesK1) {
  for (double b : {-2.0, -0.1, 0.3, 5.0}) EXPECT_NEAR(NlpidTerm(b, 3, 4, 1.0, 1e6), 3 * b, 1e-12);
}

TEST(Nlpid, ExponentShapesTheMagnitudeAndKeepsTheSign) {
  EXPECT_NEAR(NlpidTerm(4.0, 1, 0, 0.5, 0), 2.0, 1e-14);
  EXPECT_NEAR(NlpidTerm(-4.0, 1, 0, 0.5, 0), -2.0, 1e-14);
  EXPECT_NEAR(NlpidTerm(2.0, 1, 0, 1.5, 0), std::pow(2.0, 1.5), 1e-14);
}

std::array<double, kNumParams> Gains(double kp, double kd, double ki) {
  std::array<double, kNumParams> p{};
  for (int c = 0; c < kNumChannels; ++c) {
    p[IndexK1(c, 0)] = kp;
    p[IndexK1(c, 1)] = kd;
    p[IndexK1(c, 2)] = ki;
    for (int j = 0; j < 3; ++j) {
      p[IndexAlpha(c, j)] = 1.0;
      p[IndexMu(c, j)] = 1.0;
    }
  }
  return p;
}

TEST(Certificate, HurwitzBoxConditions) {
  EXPECT_EQ(CertifyChannel(Gains(2, 3, 1), kChX).verdict, Certificate::kCertified);
  EXPECT_EQ(CertifyChannel(Gains(1, 1, 2), kChX).verdict, Certificate::kNotCertified);  // Kp Kd < Ki
  EXPECT_EQ(CertifyChannel(Gains(1, 0, 0.1), kChX).verdict, Certificate::kNotCertified);  // Kd = 0
  auto p = Gains(2, 3, 1);
  p[IndexK2(kChX, 2)] = 20;  // Ki,max = 1 + 10 = 11 > Kp Kd = 6
  EXPECT_EQ(CertifyChannel(p, kChX).verdict, Certificate::kNotCertified);
  EXPECT_GT(CertifyChannel(p, kChX).violation, 4.9);
  p = Gains(2, 3, 1);
  p[IndexAlpha(kChY, 1)] = 1.2;
  EXPECT_EQ(CertifyChannel(p, kChY).verdict, Certificate::kNotApplicable);
  EXPECT_EQ(CertifyChannel(p, kChX).verdict, Certificate::kCertified);
  EXPECT_EQ(CertificateViolation(Certify(Gains(2, 3, 1))), 0.0);
}

}  // namespace
}  // namespace quadsim
