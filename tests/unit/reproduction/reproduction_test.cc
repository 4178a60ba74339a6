#include "reproduction/reproduction.h"
#include "report/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "optim/benchmarks.h"
#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"
#include "quadsim/tuning_space.h"

namespace reproduction {

using report::AttitudeRiseBound;
using report::AttitudeStepRiseBound;
using report::RiseTimeBound;
using report::StepRiseBound;
namespace {

// The shipped parameter files: one value per line before an optional comment.
quadsim::Params ReadParams(const std::string& path) {
  std::ifstream in(path);
  std::vector<double> v;
  for (std::string line; std::getline(in, line);) {
    line = line.substr(0, line.find('#'));
    std::istringstream ls(line);
    for (double x; ls >> x;) v.push_back(x);
  }
  return quadsim::ParseParameterVector(quadsim::TuningSpace::Preset("nlpid-gains"), v);
}

// `n` parameter sets drawn uniformly over the whole of Table 6's box (every parameter free).
std::vector<quadsim::Params> RandomOverTheBox(int n, std::uint64_t seed) {
  const quadsim::TuningSpace full = quadsim::TuningSpace::Preset("nlpid-full");
  const auto lo = full.FreeLower(), hi = full.FreeUpper();
  std::mt19937_64 rng(seed);
  std::vector<quadsim::Params> sets;
  for (int k = 0; k < n; ++k) {
    std::vector<double> x;
    for (size_t d = 0; d < lo.size(); ++d) x.push_back(std::uniform_real_distribution<double>(lo[d], hi[d])(rng));
    sets.push_back(full.Expand(x));
  }
  return sets;
}

TEST(Reproduction, TheAbstractsPercentagesAreTable3sRiseTimeReductions) {
  EXPECT_NEAR(ImprovementPercent(0.677, 48.294e-3), 92.87, 0.005);
  EXPECT_NEAR(ImprovementPercent(1.572, 47.867e-3), 96.95, 0.01);
  EXPECT_NEAR(ImprovementPercent(1.15, 3.553e-3), 99.69, 0.005);
}

TEST(Reproduction, TheRiseBoundFollowsFromTheRotorLimit) {
  const quadsim::PlantParams p;
  const RiseTimeBound b = StepRiseBound(p);
  const double t_max = 4 * p.thrust_coeff * p.rotor_speed_max * p.rotor_speed_max;
  EXPECT_DOUBLE_EQ(b.horizontal_accel, t_max / p.mass_kg);
  EXPECT_DOUBLE_EQ(b.vertical_accel, t_max / p.mass_kg - p.gravity);
  // Under constant acceleration a from rest, x(t) = a t^2 / 2 crosses 0.1 and 0.9 at these times.
  const double a = b.horizontal_accel;
  EXPECT_NEAR(b.horizontal_rise_s, std::sqrt(2 * 0.9 / a) - std::sqrt(2 * 0.1 / a), 1e-12);
  EXPECT_NEAR(StepRiseBound(p, 4.0).vertical_rise_s, 2 * b.vertical_rise_s, 1e-12);
}

// The report's claim that no controller of this plant rises faster than the bound, tested against
// simulation: random gain sets over the whole of Table 6's box (and the shipped tuned sets) fly the
// square case, and every step that starts from rest rises no faster than the bound for its height.
TEST(Reproduction, NoSimulatedStepRisesFasterThanTheBound) {
  const quadsim::Scenario sc = quadsim::PresetScenario("square");
  const auto prepared = quadsim::Prepare(sc);
  std::vector<quadsim::Params> sets = RandomOverTheBox(12, 2023);
  for (const char* f : {"helical-engineering.txt", "helical-paper-itae.txt", "helical-nlpid-gains.txt"}) {
    sets.push_back(ReadParams(std::string(TUNER_SOURCE_DIR) + "/deploy/params/" + f));
  }
  int checked = 0;
  double closest = INFINITY;  // smallest measured rise / bound
  for (const quadsim::Params& p : sets) {
    const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*prepared, p, true);
    for (const quadsim::StepSegmentMetrics& s : r.steps) {
      if (s.rise_time_s < 0 || s.axis > 2) continue;
      // From rest: the axis' position at the step is where the segment starts and its speed ~0.
      const auto at = std::lower_bound(r.trace.begin(), r.trace.end(), s.t_start_s,
                                       [](const quadsim::TraceRow& row, double t) { return row.t < t; });
      if (at == r.trace.end()) continue;
      if (std::abs(at->state[s.axis] - s.from) > 1e-3 || std::abs(at->state[3 + s.axis]) > 1e-3) continue;
      const RiseTimeBound b = StepRiseBound(sc.plant, s.to - s.from);
      const double bound = s.axis == 2 ? b.vertical_rise_s : b.horizontal_rise_s;
      // The rise is measured on the 1 ms grid: allow one step either side.
      EXPECT_GE(s.rise_time_s, bound - 2 * sc.dt_s) << "axis " << s.axis << " at " << s.t_start_s << " s";
      closest = std::min(closest, s.rise_time_s / bound);
      ++checked;
    }
  }
  EXPECT_GE(checked, 15);  // enough steps from rest were flown for the check to mean something
  std::printf("%d steps from rest checked; the fastest rose in %.2f times the bound\n", checked, closest);
}

TEST(Reproduction, TheAttitudeBoundFollowsFromTheRotorTorques) {
  const quadsim::PlantParams p;
  const AttitudeRiseBound b = AttitudeStepRiseBound(p, 1.0);
  const double w2 = p.rotor_speed_max * p.rotor_speed_max;
  EXPECT_DOUBLE_EQ(b.roll_pitch_accel, p.arm_m * p.thrust_coeff * w2 / p.ixx);
  EXPECT_DOUBLE_EQ(b.yaw_accel, 2 * p.drag_coeff * w2 / p.izz);
  EXPECT_NEAR(b.roll_pitch_rise_s, std::sqrt(1.8 / b.roll_pitch_accel) - std::sqrt(0.2 / b.roll_pitch_accel), 1e-12);
  EXPECT_NEAR(AttitudeStepRiseBound(p, 0.25).yaw_rise_s, 0.5 * b.yaw_rise_s, 1e-12);
}

// The same claim for Table 3's attitude rows, against simulation: random gain sets over Table 6's
// box, the shipped tuned sets and deliberately aggressive linear loops that saturate the rotors
// step each angle from hover, and no step rises faster than the rotors allow.
TEST(Reproduction, NoSimulatedAttitudeStepRisesFasterThanTheBound) {
  const quadsim::PlantParams plant;
  const quadsim::ControllerOptions options;
  std::vector<quadsim::Params> sets = RandomOverTheBox(10, 7);
  const quadsim::Params shipped = ReadParams(std::string(TUNER_SOURCE_DIR) + "/deploy/params/helical-paper-itae.txt");
  sets.push_back(shipped);
  for (double kp : {1e3, 1e4, 1e5}) {
    quadsim::Params p = shipped;
    for (int c = quadsim::kChPhi; c <= quadsim::kChPsi; ++c) {
      for (int j = 0; j < 3; ++j) {
        p[quadsim::IndexK2(c, j)] = 0;
        p[quadsim::IndexAlpha(c, j)] = 1;
      }
      p[quadsim::IndexK1(c, 0)] = kp;
      p[quadsim::IndexK1(c, 1)] = 2 * std::sqrt(kp);  // critically damped while unsaturated
      p[quadsim::IndexK1(c, 2)] = 0;
    }
    sets.push_back(p);
  }
  int checked = 0;
  double closest = INFINITY;
  for (const quadsim::Params& p : sets) {
    for (int angle = 0; angle < 3; ++angle) {
      for (double h : {0.1, 0.4}) {
        const quadsim::StepSegmentMetrics s = quadsim::AttitudeStep(p, plant, options, angle, h, 3.0);
        if (s.rise_time_s < 0) continue;
        const AttitudeRiseBound b = AttitudeStepRiseBound(plant, h);
        const double bound = angle == 2 ? b.yaw_rise_s : b.roll_pitch_rise_s;
        EXPECT_GE(s.rise_time_s, bound - 2e-3) << "angle " << angle << ", step " << h;
        closest = std::min(closest, s.rise_time_s / bound);
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 30);
  // The aggressive loops come close: the bound is not loose by orders of magnitude.
  EXPECT_LT(closest, 2.0);
  std::printf("%d attitude steps checked; the fastest rose in %.2f times the bound\n", checked, closest);
}

TEST(Reproduction, ConvergenceMeasuresAndTheReportFromData) {
  EXPECT_EQ(GenerationsToWithin({100, 50, 12, 10.5, 10}, 10, 0.1), 4);
  EXPECT_EQ(GenerationsToWithin({100, 50, 12, 10.5, 10}, 10, 1.0), 3);
  EXPECT_EQ(GenerationsToWithin({100, 50}, 10, 0.1), 0);

  // Real runs on a benchmark function, kept the way deploy/reproduce.sh keeps them, and read back.
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("repro-test-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  // The same runs twice: as a benchmark experiment (problem F10) and relabelled "quad", so that the
  // quadcopter sections (which fly the kept gains) are built from them too.
  fs::create_directories(dir / "data" / "bench");
  fs::create_directories(dir / "data" / "quadlike");
  auto f = optim::MakeBenchmark("F10", 5);
  optim::SerialEvaluator ev(*f);
  for (const char* name : {"dgwoa", "gwo", "pso"}) {
    bench::Variant v{name, {}, ""};
    v.options.algorithm = name;
    v.options.population = 10;
    v.options.generations = 15;
    auto runs = bench::RunSeeds(*f, "F10", ev, v, {}, 1, 4, 0);
    std::ofstream(dir / "data" / "bench" / (std::string(name) + ".csv")) << bench::PerSeedCsv(runs);
    for (auto& r : runs) r.problem = "quad";
    std::ofstream(dir / "data" / "quadlike" / (std::string(name) + ".csv")) << bench::PerSeedCsv(runs);
    std::ofstream curves(dir / "data" / "quadlike" / (std::string(name) + ".curves.csv"));
    curves << "problem,algorithm,seed,generation,evaluations,best_f,mean_f,std_f,infeasible,elapsed_s\n";
    for (const auto& r : runs) {
      for (size_t g = 0; g < r.curve.size(); ++g) {
        curves << "F10," << name << ',' << r.seed << ',' << g + 1 << ",0," << r.curve[g] << ",0,0,0,0\n";
      }
    }
    const auto back = bench::ReadPerSeedCsv(bench::PerSeedCsv(runs), "round trip");
    ASSERT_EQ(back.size(), runs.size());
    for (size_t i = 0; i < runs.size(); ++i) {
      EXPECT_EQ(back[i].f, runs[i].f);
      EXPECT_EQ(back[i].seed, runs[i].seed);
      EXPECT_EQ(back[i].algorithm, runs[i].algorithm);
    }
  }
  // Every run's tuned gains beside it (here the same shipped set for each), flown again for Tables 3 and 4.
  for (const char* name : {"dgwoa", "gwo", "pso"}) {
    for (int seed = 1; seed <= 4; ++seed) {
      fs::copy_file(std::string(TUNER_SOURCE_DIR) + "/deploy/params/helical-paper-itae.txt",
                    dir / "data" / "quadlike" / (std::string(name) + "-seed0" + std::to_string(seed) + ".params"));
    }
  }
  const auto experiments = ReadExperiments((dir / "data").string());
  ASSERT_EQ(experiments.size(), 2u);
  EXPECT_EQ(experiments[0].name, "bench");
  EXPECT_TRUE(experiments[0].params.empty());
  ASSERT_EQ(experiments[1].params.size(), 12u);
  const quadsim::Params shipped =
      ReadParams(std::string(TUNER_SOURCE_DIR) + "/deploy/params/helical-paper-itae.txt");
  EXPECT_EQ(experiments[1].params.at({"gwo", 3}), shipped);
  EXPECT_EQ(experiments[1].runs.size(), 12u);
  ASSERT_EQ(experiments[1].curves.size(), 3u);
  EXPECT_EQ(experiments[1].curves[0].runs.size(), 4u);
  const std::string out = (dir / "results.md").string();
  WriteReproductionReport(experiments, "quick", 4, "data", out);
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("## Summary"), std::string::npos);
  EXPECT_NE(text.str().find("| DGWOA | 4 |"), std::string::npos) << text.str();
  EXPECT_EQ(text.str().find("incomplete"), std::string::npos);  // every planned run is there
  // Table 4's x column is the ITAE of those gains flown on Case 1 (every run has the same gains, so the
  // median and both quartiles are that value).
  const quadsim::Metrics m =
      quadsim::EvaluateOne(*quadsim::Prepare(quadsim::PresetScenario("helical")), shipped);
  char itae_x[64];
  std::snprintf(itae_x, sizeof itae_x, "| %.4g [%.4g, %.4g] |", m.itae[0], m.itae[0], m.itae[0]);
  EXPECT_NE(text.str().find(itae_x), std::string::npos) << itae_x << "\n" << text.str();
  EXPECT_NE(text.str().find("Table 3: the first step of each axis"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "img" / "repro-quick-quadlike-convergence.svg"));
  // The benchmark section: F10's medians, the best in bold (one row, so one of them).
  EXPECT_NE(text.str().find("| F10 |"), std::string::npos);
  EXPECT_NE(text.str().find("origin-centred"), std::string::npos);
  // Asked for more seeds than the data holds, the report says so instead of a verdict.
  WriteReproductionReport(experiments, "quick", 30, "data", out);
  std::ifstream again(out);
  std::stringstream text2;
  text2 << again.rdbuf();
  EXPECT_NE(text2.str().find("incomplete: 4 of 30"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace reproduction
