// Fingerprints of the scoring build and of a resolved job (tuning/fingerprint.h).
#include "tuning/fingerprint.h"

#include <gtest/gtest.h>

#include <functional>
#include <set>

#include "jobspec/jobspec.h"

namespace {

tuning::TuningJob Resolve(const std::string& text) {
  return jobspec::ToTuningJob(jobspec::ParseJobText(text, "test"));
}

const char* kJob = "name: \"fp\"\nscenario { trajectory { preset: \"helical\" } t_final_s: 5 }\noptimizer { population: 8 seed: 3 }\n";

TEST(Fingerprint, BuildFingerprintIsTheCanaryOfThisScoringCode) {
  const std::string& fp = tuning::BuildFingerprint();
  EXPECT_EQ(fp, tuning::BuildFingerprint());
  ASSERT_EQ(fp.size(), 3u + 16u) << fp;
  EXPECT_EQ(fp.substr(0, 3), "s1-");
  // Golden: the canary's bits under today's kernel, defaults and objective. A change of scoring
  // that is meant must raise kScoringRevision (and this value); one that is not is a defect.
  EXPECT_EQ(fp, "s1-7117e35bb2ca30cd");
}

TEST(Fingerprint, JobFingerprintFollowsWhatScoresNotHowItIsSearched) {
  const std::string base = tuning::JobFingerprint(Resolve(kJob));
  EXPECT_EQ(base.size(), 16u);
  EXPECT_EQ(base, tuning::JobFingerprint(Resolve(kJob)));
  // The optimiser's settings do not change how a candidate scores.
  EXPECT_EQ(base, tuning::JobFingerprint(Resolve(
                      "name: \"fp\"\nscenario { trajectory { preset: \"helical\" } t_final_s: 5 }\noptimizer { population: 30 seed: 9 }\n")));
  // Everything that scores does.
  tuning::TuningJob j = Resolve(kJob);
  j.scenarios[0].plant.mass_kg += 1e-12;
  EXPECT_NE(base, tuning::JobFingerprint(j));
  j = Resolve(kJob);
  j.scenarios[0].controller.integral_max[4] = 9;
  EXPECT_NE(base, tuning::JobFingerprint(j));
  j = Resolve(kJob);
  j.scenarios[0].controller.model.mass_kg = j.scenarios[0].plant.mass_kg;  // believed, even if equal
  EXPECT_NE(base, tuning::JobFingerprint(j));
  j = Resolve(kJob);
  j.objective.max_overshoot_pct = 11;
  EXPECT_NE(base, tuning::JobFingerprint(j));
  j = Resolve(kJob);
  j.scenarios[0].trajectory.axis[2].terms.push_back({});
  EXPECT_NE(base, tuning::JobFingerprint(j));
  j = Resolve(kJob);
  j.space.Fix(j.space.FreeIndices().front(), 1.5);
  EXPECT_NE(base, tuning::JobFingerprint(j));
  j = Resolve(kJob);
  j.aggregate = tuning::Aggregate::kMax;
  EXPECT_NE(base, tuning::JobFingerprint(j));
  j = Resolve(kJob);
  j.scenarios[0].controller.feedforward = quadsim::Feedforward::kModel;
  EXPECT_NE(base, tuning::JobFingerprint(j));
  // The benchmark kind scores by another function, and its cost is part of the job.
  j = Resolve(kJob);
  j.bench_sleep_ms = 10;
  const std::string bench = tuning::JobFingerprint(j);
  EXPECT_NE(base, bench);
  j.bench_sleep_ms = 0;
  EXPECT_NE(base, tuning::JobFingerprint(j));
  EXPECT_NE(bench, tuning::JobFingerprint(j));
}

// Golden, like the build's: a job's fingerprint is what a worker must agree on with the
// coordinator, so it changes only on purpose. This value was computed by the build before the
// benchmark kind (bench_sleep_ms) existed: the kind is hashed only when set, and every other job
// keeps its fingerprint (workers of that build still serve them).
TEST(Fingerprint, JobFingerprintIsStableForJobsWithoutTheBenchmarkKind) {
  tuning::TuningJob job;
  job.name = "golden";
  quadsim::Scenario s = quadsim::PresetScenario("helical");
  s.t_final_s = 5;
  job.scenarios = {s};
  job.scenario_weights = {1.0};
  EXPECT_EQ(tuning::JobFingerprint(job), "23283daab4a5e964");
}

// The rotors' and the firmware's dynamics score differently, so each changes the fingerprint when
// set; at its default (0) it is not hashed, and the golden value above holds.
TEST(Fingerprint, EachRotorAndFirmwareDynamicChangesTheJobFingerprintOnlyWhenSet) {
  tuning::TuningJob job;
  job.name = "golden";
  quadsim::Scenario s = quadsim::PresetScenario("helical");
  s.t_final_s = 5;
  job.scenarios = {s};
  job.scenario_weights = {1.0};
  const std::string base = tuning::JobFingerprint(job);
  std::set<std::string> seen{base};
  const std::function<void(quadsim::Scenario&)> changes[] = {
      [](quadsim::Scenario& x) { x.plant.motor_tau_up_s = 0.01; },
      [](quadsim::Scenario& x) { x.plant.motor_tau_down_s = 0.01; },
      [](quadsim::Scenario& x) { x.plant.rotor_speed_min = 50; },
      [](quadsim::Scenario& x) { x.controller.delay_periods = 1; },
      [](quadsim::Scenario& x) { x.controller.estimator_cutoff_hz = 30; },
      [](quadsim::Scenario& x) { x.controller.rate_cutoff_hz = 30; },
      [](quadsim::Scenario& x) { x.controller.d_cutoff_hz = 30; }};
  for (const auto& change : changes) {
    tuning::TuningJob j = job;
    change(j.scenarios[0]);
    EXPECT_TRUE(seen.insert(tuning::JobFingerprint(j)).second);
  }
  // The layout, a controller slower than the integration step and groups of draws too.
  const std::function<void(tuning::TuningJob&)> more[] = {
      [](tuning::TuningJob& j) { j.scenarios[0].plant.frame = quadsim::Frame::kQuadX; },
      [](tuning::TuningJob& j) { j.scenarios[0].plant.rotors = {{0.2, 0, 3e-6, 1e-7, 1}, {0, 0.2, 3e-6, 1e-7, -1},
                                                                 {-0.2, 0, 3e-6, 1e-7, 1}, {0, -0.2, 3e-6, 1e-7, -1}}; },
      [](tuning::TuningJob& j) { j.scenarios[0].controller.control_divider = 2; },
      [](tuning::TuningJob& j) { j.scenarios[0].controller.model.thrust_coeff = 3e-6; },
      [](tuning::TuningJob& j) { j.groups.push_back({"helical", 0, 1, tuning::DrawAggregate::kMean, 0.25}); }};
  for (const auto& change : more) {
    tuning::TuningJob j = job;
    change(j);
    EXPECT_TRUE(seen.insert(tuning::JobFingerprint(j)).second);
  }
}

}  // namespace
