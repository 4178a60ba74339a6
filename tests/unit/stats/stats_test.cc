#include "stats/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "../test_util.h"

namespace stats {
namespace {

TEST(Stats, RanksAverageTies) {
  EXPECT_EQ(Ranks({10, 20, 20, 5}), (std::vector<double>{2, 3.5, 3.5, 1}));
  EXPECT_EQ(Ranks({1, 1, 1}), (std::vector<double>{2, 2, 2}));
}

TEST(Stats, QuantilesMatchNumpysLinearRule) {
  // numpy's documented example: np.percentile([[10, 7, 4], [3, 2, 1]], 50) = 3.5; its quartiles
  // by the same rule: h = (n - 1) q on the sorted 1, 2, 3, 4, 7, 10.
  const std::vector<double> a = {10, 7, 4, 3, 2, 1};
  EXPECT_DOUBLE_EQ(Median(a), 3.5);
  const Quartiles q = QuartilesOf(a);
  EXPECT_DOUBLE_EQ(q.q1, 2.25);  // h = 1.25: 2 + 0.25 (3 - 2)
  EXPECT_DOUBLE_EQ(q.q3, 6.25);  // h = 3.75: 4 + 0.75 (7 - 4)
  EXPECT_DOUBLE_EQ(q.Iqr(), 4.0);
  EXPECT_DOUBLE_EQ(Median({5}), 5.0);
  EXPECT_DOUBLE_EQ(Median({3, 1, 2}), 2.0);
  EXPECT_DOUBLE_EQ(Quantile({1, 2}, 1.0), 2.0);
  EXPECT_DOUBLE_EQ(Quantile({1, 2}, 0.0), 1.0);
}

TEST(Stats, MannWhitneyMatchesScipysDocumentedExample) {
  // scipy.stats.mannwhitneyu documentation: males vs females, U1 = 17; with
  // method="asymptotic" p = 0.11134688653314041. By hand: mean 10, variance 5*4*10/12,
  // z = (17 - 10 - 0.5) / sqrt(50/3) = 1.59217, p = 2 P(Z > z).
  const std::vector<double> males = {19, 22, 16, 29, 24}, females = {20, 11, 17, 12};
  const TestResult r = MannWhitneyU(males, females);
  EXPECT_DOUBLE_EQ(r.statistic, 17.0);
  EXPECT_NEAR(r.z, 6.5 / std::sqrt(50.0 / 3.0), 1e-14);
  EXPECT_NEAR(r.p, 0.11134688653314041, 1e-12);
  // The test is symmetric in its samples; U of the other sample is n1 n2 - U1.
  const TestResult s = MannWhitneyU(females, males);
  EXPECT_DOUBLE_EQ(s.statistic, 3.0);
  EXPECT_NEAR(s.p, r.p, 1e-15);
}

TEST(Stats, MannWhitneyTieCorrectionByHand) {
  // x = {1, 2, 2}, y = {2, 3, 4}: ranks 1, 3, 3 | 3, 5, 6 (three values tie at 2).
  // U1 = 7 - 6 = 1; mean 4.5; var = 9/12 * (7 - (27 - 3) / 30) = 0.75 * 6.2 = 4.65;
  // max(U1, U2) = 8, z = (8 - 4.5 - 0.5) / sqrt(4.65).
  const TestResult r = MannWhitneyU({1, 2, 2}, {2, 3, 4});
  EXPECT_DOUBLE_EQ(r.statistic, 1.0);
  const double z = 3.0 / std::sqrt(4.65);
  EXPECT_NEAR(r.z, z, 1e-14);
  EXPECT_NEAR(r.p, std::erfc(z / std::sqrt(2.0)), 1e-14);
  // All values equal: no evidence.
  EXPECT_DOUBLE_EQ(MannWhitneyU({1, 1}, {1, 1, 1}).p, 1.0);
  // Completely separated samples of 30 give a tiny p.
  std::vector<double> lo, hi;
  for (int i = 0; i < 30; ++i) {
    lo.push_back(i);
    hi.push_back(100 + i);
  }
  EXPECT_LT(MannWhitneyU(lo, hi).p, 1e-9);
}

TEST(Stats, WilcoxonMatchesScipysDocumentedExample) {
  // scipy.stats.wilcoxon documentation (Fisher's 15 paired height differences): statistic 24,
  // exact two-sided p = 0.041259765625 (= 1352 / 2^15).
  const std::vector<double> d = {6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75};
  const TestResult r = WilcoxonSignedRank(d, std::vector<double>(d.size(), 0.0));
  EXPECT_DOUBLE_EQ(r.statistic, 24.0);
  EXPECT_TRUE(r.exact);
  EXPECT_DOUBLE_EQ(r.p, 0.041259765625);
}

TEST(Stats, WilcoxonSmallExactByHandAndNormalWithTies) {
  // d = {1, 2, -3}: T- = 3, T+ = 3, min 3. Of the 8 sign patterns, rank sums <= 3 are
  // {}, {1}, {2}, {3}, {1,2}: 5, so p = 2 * 5/8 > 1 -> 1.
  EXPECT_DOUBLE_EQ(WilcoxonSignedRank({1, 2, -3}, {0, 0, 0}).p, 1.0);
  // d = {1, 2, 3, 4}, all positive: T- = 0; only {} sums to 0, p = 2/16.
  const TestResult pos = WilcoxonSignedRank({1, 2, 3, 4}, {0, 0, 0, 0});
  EXPECT_DOUBLE_EQ(pos.statistic, 0.0);
  EXPECT_DOUBLE_EQ(pos.p, 0.125);
  // Zeros are dropped: adding equal pairs changes nothing.
  EXPECT_DOUBLE_EQ(WilcoxonSignedRank({1, 2, 3, 4, 7}, {0, 0, 0, 0, 7}).p, 0.125);
  // Ties among |d| force the normal approximation: d = {1, 1, -2, 3, 3, 3}.
  // Ranks of |d|: 1.5, 1.5, 3, 5, 5, 5; T- = 3, T+ = 18. mean 10.5; tie term (8-2) + (27-3) = 30;
  // var = 6*7*13/24 - 30/48 = 22.75 - 0.625 = 22.125.
  const TestResult t = WilcoxonSignedRank({1, 1, -2, 3, 3, 3}, {0, 0, 0, 0, 0, 0});
  EXPECT_FALSE(t.exact);
  EXPECT_DOUBLE_EQ(t.statistic, 3.0);
  const double z = (3.0 - 10.5) / std::sqrt(22.125);
  EXPECT_NEAR(t.z, z, 1e-14);
  EXPECT_NEAR(t.p, std::erfc(std::abs(z) / std::sqrt(2.0)), 1e-14);
  // All zero differences: p = 1.
  EXPECT_DOUBLE_EQ(WilcoxonSignedRank({1, 2}, {1, 2}).p, 1.0);
}

TEST(Stats, HolmByHand) {
  // Sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04 -> running max.
  const std::vector<double> adj = Holm({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adj.size(), 4u);
  EXPECT_DOUBLE_EQ(adj[0], 0.03);
  EXPECT_DOUBLE_EQ(adj[1], 0.06);
  EXPECT_DOUBLE_EQ(adj[2], 0.06);
  EXPECT_DOUBLE_EQ(adj[3], 0.02);
  EXPECT_EQ(Holm({0.5, 0.9}), (std::vector<double>{1.0, 1.0}));
  EXPECT_TRUE(Holm({}).empty());
}

TEST(Stats, VarghaDelaneyByHand) {
  EXPECT_DOUBLE_EQ(VarghaDelaneyA12({3, 4}, {1, 2}), 1.0);
  EXPECT_DOUBLE_EQ(VarghaDelaneyA12({1, 2}, {3, 4}), 0.0);
  // (1 vs 2, 2): 0; (2 vs 2, 2): 2 * 0.5; (3 vs 2, 2): 2 -> 3 / 6.
  EXPECT_DOUBLE_EQ(VarghaDelaneyA12({1, 2, 3}, {2, 2}), 0.5);
  // A12 = U1 / (n1 n2) (Vargha and Delaney 2000): with the scipy example, 17 / 20.
  EXPECT_DOUBLE_EQ(VarghaDelaneyA12({19, 22, 16, 29, 24}, {20, 11, 17, 12}), 17.0 / 20.0);
}

TEST(Stats, BadInputIsRefusedNamingTheValue) {
  using testutil::ErrorOf;
  EXPECT_NE(ErrorOf([] { MannWhitneyU({1, NAN}, {2}); }).find("first sample[1]"), std::string::npos);
  EXPECT_NE(ErrorOf([] { MannWhitneyU({}, {2}); }).find("empty"), std::string::npos);
  EXPECT_NE(ErrorOf([] { WilcoxonSignedRank({1, 2}, {1}); }).find("2 and 1"), std::string::npos);
  EXPECT_NE(ErrorOf([] { Holm({0.1, 1.5}); }).find("1.5"), std::string::npos);
  EXPECT_NE(ErrorOf([] { Quantile({1}, 2); }).find("2"), std::string::npos);
  EXPECT_NE(ErrorOf([] { VarghaDelaneyA12({INFINITY}, {1}); }).find("not finite"), std::string::npos);
}

}  // namespace
}  // namespace stats
