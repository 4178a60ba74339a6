#include "jobspec/jobspec.h"

#include <gtest/gtest.h>

#include "../test_util.h"

#include <filesystem>

namespace jobspec {
namespace {

using testutil::ErrorOf;

tuning::TuningJob FromText(const std::string& text) { return ToTuningJob(ParseJobText(text, "job.textproto")); }

TEST(JobSpec, DefaultsFollowTheSpec) {
  const tuning::TuningJob job = FromText(R"(scenario { trajectory { preset: "helical" } })");
  EXPECT_EQ(job.optimizer.algorithm, optim::Algorithm::kDgwoa);
  EXPECT_EQ(job.optimizer.population, 50);
  EXPECT_EQ(job.optimizer.generations, 200);
  EXPECT_EQ(job.space.NumFree(), 36);
  ASSERT_EQ(job.scenarios.size(), 1u);
  EXPECT_EQ(job.scenarios[0].t_final_s, 100.0);
  EXPECT_EQ(job.scenarios[0].dt_s, 1e-3);
  EXPECT_FALSE(job.require_certificate);
}

TEST(JobSpec, OverridesAreApplied) {
  const tuning::TuningJob job = FromText(R"(
    name: "robust"
    scenario { trajectory { preset: "square" } wind_preset: "paper" noise { preset: "paper" seed: 9 } }
    scenario {
      trajectory { x { term { sine { amplitude: 2 omega_rad_s: 0.5 } } } yaw { waypoint { t_s: 0 value: 0 } waypoint { t_s: 10 value: 1 } } }
      t_final_s: 30 dt_s: 0.002 plant { mass_kg: 0.6 }
      controller { integral_max: 5 control_divider: 2 }
      weights { energy: 0.5 }
      weight: 2
    }
    aggregate: "max"
    tuning { preset: "pid" param { name: "z.K11" lower: 1 upper: 3 } param { name: "phi.K31" fixed: 0 } require_certificate: true }
    optimizer { algorithm: "pso" population: 12 generations: 7 seed: 5 pso_v_max: 2 }
    termination { max_evaluations: 1000 stall_generations: 4 }
  )");
  EXPECT_EQ(job.name, "robust");
  EXPECT_EQ(job.scenarios[0].wind.size(), 2u);
  EXPECT_EQ(job.scenarios[0].noise.seed, 9u);
  EXPECT_EQ(job.scenarios[1].plant.mass_kg, 0.6);
  EXPECT_EQ(job.scenarios[1].controller.integral_max[4], 5.0);
  EXPECT_EQ(job.scenarios[1].controller.control_divider, 2);
  EXPECT_EQ(job.scenarios[1].trajectory.axis[quadsim::kAxisYaw].waypoints.size(), 2u);
  EXPECT_EQ(job.scenario_weights[1], 2.0);
  EXPECT_EQ(job.aggregate, tuning::Aggregate::kMax);
  EXPECT_EQ(job.space.NumFree(), 17);
  EXPECT_EQ(job.space.Spec(quadsim::ParamIndex("z.K11")).upper, 3.0);
  EXPECT_TRUE(job.require_certificate);
  EXPECT_EQ(job.optimizer.algorithm, optim::Algorithm::kPso);
  EXPECT_EQ(job.optimizer.pso_v_max, 2.0);
  EXPECT_EQ(*job.termination.max_evaluations, 1000u);
}

TEST(JobSpec, ErrorsNameTheFieldAndTheValue) {
  EXPECT_NE(ErrorOf([] { FromText("scenario { trajectory { preset: \"helical\" } } colour: 3"); })
                .find("colour"),
            std::string::npos);
  const std::string syntax = ErrorOf([] { FromText("scenario {\n  dt_s: \"fast\"\n}"); });
  EXPECT_NE(syntax.find("job.textproto:2:"), std::string::npos) << syntax;
  EXPECT_NE(syntax.find("dt_s"), std::string::npos) << syntax;
  const std::string dt = ErrorOf([] { FromText("scenario { trajectory { preset: \"helical\" } dt_s: -0.5 }"); });
  EXPECT_NE(dt.find("scenario[0].dt_s"), std::string::npos) << dt;
  EXPECT_NE(dt.find("-0.5"), std::string::npos) << dt;
  const std::string preset = ErrorOf([] { FromText("scenario { trajectory { preset: \"spiral\" } }"); });
  EXPECT_NE(preset.find("spiral"), std::string::npos) << preset;
  const std::string pop = ErrorOf([] {
    FromText("scenario { trajectory { preset: \"helical\" } } optimizer { algorithm: \"gwo\" population: 3 }");
  });
  EXPECT_NE(pop.find("population"), std::string::npos) << pop;
  EXPECT_NE(pop.find("3"), std::string::npos) << pop;
  const std::string bounds = ErrorOf([] {
    FromText("scenario { trajectory { preset: \"helical\" } } tuning { param { name: \"x.K21\" lower: 4 upper: 1 } }");
  });
  EXPECT_NE(bounds.find("x.K21"), std::string::npos) << bounds;
  const std::string name = ErrorOf([] {
    FromText("scenario { trajectory { preset: \"helical\" } } tuning { param { name: \"x.K99\" fixed: 1 } }");
  });
  EXPECT_NE(name.find("x.K99"), std::string::npos) << name;
  EXPECT_NE(ErrorOf([] { FromText("name: \"empty\""); }).find("scenario"), std::string::npos);
  const std::string mass = ErrorOf([] { FromText("scenario { plant { mass_kg: 0 } }"); });
  EXPECT_NE(mass.find("scenario[0].plant.mass_kg"), std::string::npos) << mass;
  const std::string budget = ErrorOf([] { FromText("scenario { } termination { max_evaluations: 0 }"); });
  EXPECT_NE(budget.find("max_evaluations"), std::string::npos) << budget;
}

TEST(JobSpec, EveryExampleJobIsValid) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(TUNER_SOURCE_DIR "/deploy/jobs")) {
    if (entry.path().extension() != ".textproto") continue;
    const std::string path = entry.path().string();
    EXPECT_NO_THROW(ToTuningJob(ParseJobText(ReadFile(path), path))) << path;
    ++n;
  }
  EXPECT_GE(n, 10);
  int scenarios = 0;
  for (const auto& entry : std::filesystem::directory_iterator(TUNER_SOURCE_DIR "/deploy/scenarios")) {
    const std::string path = entry.path().string();
    EXPECT_NO_THROW(ToScenario(ParseScenarioText(ReadFile(path), path), "scenario")) << path;
    ++scenarios;
  }
  EXPECT_GE(scenarios, 2);
}

}  // namespace
}  // namespace jobspec
