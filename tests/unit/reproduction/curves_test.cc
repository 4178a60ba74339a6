#include "reproduction/curves.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "report/svg_plot.h"
#include "../test_util.h"
#include "stats/stats.h"

namespace reproduction {
namespace {

using testutil::Slurp;

TEST(ConvergenceBands, MedianAndQuartilesPerGeneration) {
  AlgorithmCurves a{"gwo", {1, 2, 3}, {{10, 5, 1}, {20, 10, 2}, {30, 15}}};
  const Chart c = ConvergenceBandsChart({a}, "t", "generation");
  ASSERT_EQ(c.series.size(), 1u);
  ASSERT_EQ(c.bands.size(), 1u);
  EXPECT_EQ(c.series[0].y, (std::vector<double>{20, 10, 2}));
  // The third run stopped after two generations and counts with its last value, 15; the band is
  // Hyndman-Fan type 7, as stats::Quantile.
  EXPECT_DOUBLE_EQ(c.bands[0].lo[2], stats::Quantile({1, 2, 15}, 0.25));
  EXPECT_DOUBLE_EQ(c.bands[0].hi[0], 25);
  EXPECT_TRUE(c.log_y);
  // A value that is not a number is left out; a generation with none is drawn as a gap (NaN).
  AlgorithmCurves gaps{"pso", {1, 2}, {{NAN, 4}, {NAN, 8}}};
  const Chart g = ConvergenceBandsChart({gaps}, "t", "generation");
  EXPECT_TRUE(std::isnan(g.series[0].y[0]));
  EXPECT_DOUBLE_EQ(g.series[0].y[1], 6);
}

TEST(ConvergenceBands, ReadsTunebenchCurvesAndDrawsThem) {
  const std::string path = std::string(TUNER_SOURCE_DIR) + "/docs/data/helical-curves.csv";
  const auto algs = ReadCurvesCsv(Slurp(path), path);
  ASSERT_EQ(algs.size(), 3u);
  for (const auto& a : algs) {
    EXPECT_EQ(a.runs.size(), 30u) << a.name;
    EXPECT_EQ(a.x.size(), 25u) << a.name;
  }
  const std::string svg = ConvergenceBandsSvg(algs, "helical, 30 seeds", "generation");
  EXPECT_NE(svg.find("dgwoa: 30 seeds"), std::string::npos);
  EXPECT_NE(svg.find("pso 25-75 %"), std::string::npos);
  EXPECT_EQ(std::count(svg.begin(), svg.end(), '\n') > 10, true);
  // The demo picture, left in the test's working directory.
  report::WriteTextFile("convergence-bands-demo.svg", svg);
  EXPECT_THROW(ReadCurvesCsv("a,b\n1,2\n", "bad.csv"), std::invalid_argument);
  EXPECT_THROW(ReadCurvesCsv("algorithm,seed,generation,best_f\ngwo,1,x,2\n", "bad.csv"), std::invalid_argument);
}

}  // namespace
}  // namespace reproduction
