#include "jobspec/jobspec.h"

#include <gtest/gtest.h>

#include "../test_util.h"

#include <filesystem>
#include <set>

#include "job.pb.h"
#include "tuning/objective.h"

namespace jobspec {
namespace {

using testutil::ErrorOf;

tuning::TuningJob FromText(const std::string& text) { return ToTuningJob(ParseJobText(text, "job.textproto")); }

TEST(JobSpec, DefaultsFollowTheSpec) {
  const tuning::TuningJob job = FromText(R"(scenario { trajectory { preset: "helical" } })");
  EXPECT_EQ(job.optimizer.algorithm, "dgwoa");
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
  EXPECT_EQ(job.optimizer.algorithm, "pso");
  EXPECT_EQ(job.optimizer.pso.v_max, 2.0);
  EXPECT_EQ(*job.termination.max_evaluations, 1000u);
}

TEST(JobSpec, TheRotorsAndTheFirmwaresDynamicsAreReadAndChecked) {
  const tuning::TuningJob job = FromText(R"(
    controller { delay_periods: 1 d_cutoff_hz: 40 }
    scenario {
      trajectory { preset: "helical" }
      plant { motor_tau_up_s: 0.0125 motor_tau_down_s: 0.025 rotor_speed_min: 100 }
      controller { control_divider: 4 estimator_cutoff_hz: 30 rate_cutoff_hz: 60 }
    }
  )");
  const quadsim::Scenario& s = job.scenarios[0];
  EXPECT_EQ(s.plant.motor_tau_up_s, 0.0125);
  EXPECT_EQ(s.plant.motor_tau_down_s, 0.025);
  EXPECT_EQ(s.plant.rotor_speed_min, 100);
  EXPECT_EQ(s.controller.delay_periods, 1);
  EXPECT_EQ(s.controller.d_cutoff_hz, 40);
  EXPECT_EQ(s.controller.estimator_cutoff_hz, 30);
  EXPECT_EQ(s.controller.rate_cutoff_hz, 60);
  // 250 Hz control: a 125 Hz D-term cut-off is at Nyquist.
  const std::string e = ErrorOf([] {
    FromText(R"(scenario { trajectory { preset: "helical" } controller { control_divider: 4 d_cutoff_hz: 125 } })");
  });
  EXPECT_NE(e.find("controller.d_cutoff_hz 125 Hz"), std::string::npos) << e;
  EXPECT_NE(e.find("125 Hz (control period 0.004 s)"), std::string::npos) << e;
  const std::string d = ErrorOf([] {
    FromText(R"(scenario { trajectory { preset: "helical" } controller { delay_periods: 80 } })");
  });
  EXPECT_NE(d.find("controller.delay_periods must be at most 50, got 80"), std::string::npos) << d;
}

TEST(JobSpec, AirframesFramesAndRotorsAreReadAndAFieldOverridesItsPreset) {
  const tuning::TuningJob job = FromText(R"(
    scenario { trajectory { preset: "helical" } plant { airframe: "x500" mass_kg: 2.2 } }
    scenario { trajectory { preset: "helical" } plant { frame: "hex-x" } }
    scenario {
      trajectory { preset: "helical" }
      plant {
        rotor { x_m: 0.16 y_m: -0.16 thrust_coeff: 2.98e-6 torque_coeff: 1.14e-7 sign: -1 }
        rotor { x_m: -0.16 y_m: 0.16 thrust_coeff: 2.98e-6 torque_coeff: 1.14e-7 sign: -1 }
        rotor { x_m: 0.16 y_m: 0.16 thrust_coeff: 2.98e-6 torque_coeff: 1.14e-7 sign: 1 }
        rotor { x_m: -0.16 y_m: -0.16 thrust_coeff: 2.98e-6 torque_coeff: 1.14e-7 sign: 1 }
      }
    }
  )");
  EXPECT_EQ(job.scenarios[0].plant.airframe, "x500");
  EXPECT_EQ(job.scenarios[0].plant.frame, quadsim::Frame::kQuadX);
  EXPECT_EQ(job.scenarios[0].plant.mass_kg, 2.2);
  EXPECT_EQ(job.scenarios[0].plant.thrust_coeff, 8.54858e-06);
  EXPECT_EQ(job.scenarios[1].plant.NumRotors(), 6);
  EXPECT_EQ(job.scenarios[2].plant.rotors.size(), 4u);
  const std::string e = ErrorOf([] { FromText(R"(scenario { trajectory { preset: "helical" } plant { airframe: "f450" } })"); });
  EXPECT_NE(e.find("scenario[0].plant.airframe must be 'paper', 'x500' or 'crazyflie', got 'f450'"), std::string::npos) << e;
  const std::string f = ErrorOf([] { FromText(R"(scenario { trajectory { preset: "helical" } plant { frame: "y6" } })"); });
  EXPECT_NE(f.find("plant.frame must be '+', 'x' or 'hex-x', got 'y6'"), std::string::npos) << f;
}

// The job's controller { } is where every scenario's and holdout's controller starts; a
// scenario's own fields override it one by one.
TEST(JobSpec, TheJobsControllerOptionsReachEveryScenario) {
  const tuning::TuningJob job = FromText(R"(
    controller { feedforward: "model" anti_windup: "conditional" integral_max: 4 }
    scenario { trajectory { preset: "helical" } }
    scenario { trajectory { preset: "square" } controller { feedforward: "reference" tilt_max_rad: 0.3 } }
    holdout { trajectory { preset: "circular" } }
  )");
  EXPECT_EQ(job.scenarios[0].controller.feedforward, quadsim::Feedforward::kModel);
  EXPECT_EQ(job.scenarios[0].controller.anti_windup, quadsim::AntiWindup::kConditional);
  EXPECT_EQ(job.scenarios[0].controller.integral_max[5], 4.0);
  EXPECT_EQ(job.scenarios[1].controller.feedforward, quadsim::Feedforward::kReference);
  EXPECT_EQ(job.scenarios[1].controller.anti_windup, quadsim::AntiWindup::kConditional);
  EXPECT_EQ(job.scenarios[1].controller.tilt_max_rad, 0.3);
  EXPECT_EQ(job.holdout[0].controller.feedforward, quadsim::Feedforward::kModel);
  const tuning::TuningJob plain = FromText(R"(scenario { trajectory { preset: "helical" } })");
  EXPECT_EQ(plain.scenarios[0].controller.feedforward, quadsim::Feedforward::kReference);
  EXPECT_EQ(ErrorOf([] { FromText(R"(controller { feedforward: "ideal" } scenario { })"); }),
            "controller.feedforward must be 'reference' or 'model', got 'ideal'");
  EXPECT_EQ(ErrorOf([] { FromText(R"(scenario { controller { feedforward: "ideal" } })"); }),
            "scenario[0].controller.feedforward must be 'reference' or 'model', got 'ideal'");
  EXPECT_NE(ErrorOf([] { FromText(R"(controller { tilt_max_rad: 2 } scenario { })"); }).find("controller.tilt_max_rad"),
            std::string::npos);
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

// The controller's own model: given fields are believed, the others are the plant's; a plant that
// cannot hover with authority to spare is refused with its weight and the rotors' thrust.
TEST(JobSpec, TheControllersModelAndAPlantThatCannotHover) {
  const tuning::TuningJob job = FromText(
      "controller { model { mass_kg: 0.468 } }\n"
      "scenario { trajectory { preset: \"helical\" } plant { mass_kg: 0.5616 } }\n"
      "scenario { trajectory { preset: \"square\" } controller { model { izz: 9e-3 } } }");
  EXPECT_EQ(job.scenarios[0].controller.model.mass_kg, 0.468);
  EXPECT_FALSE(job.scenarios[0].controller.model.ixx.has_value());
  const quadsim::BelievedModel m = quadsim::BelievedModelOf(job.scenarios[0].plant, job.scenarios[0].controller);
  EXPECT_EQ(m.mass_kg, 0.468);
  EXPECT_EQ(m.inertia[0], job.scenarios[0].plant.ixx);
  EXPECT_EQ(job.scenarios[1].controller.model.izz, 9e-3);
  EXPECT_EQ(job.scenarios[1].controller.model.mass_kg, 0.468);  // the job's controller { } first
  const std::string bad = ErrorOf([] { FromText("scenario { controller { model { mass_kg: -1 } } }"); });
  EXPECT_NE(bad.find("scenario[0].controller.model.mass_kg must be > 0, got -1"), std::string::npos) << bad;
  const std::string heavy = ErrorOf([] { FromText("scenario { plant { mass_kg: 2 } }"); });
  EXPECT_NE(heavy.find("scenario[0].plant.mass_kg 2: hovering needs m g = 19.62 N"), std::string::npos) << heavy;
  EXPECT_NE(heavy.find("maximum thrust sum b_i Omega_max^2 = 11.92 N (4 rotors"), std::string::npos) << heavy;
}

// A string that is not UTF-8 reads from text but not from the binary form the workers receive
// (found by tests/fuzz, regressions/job_text/scenario-name-not-utf8): refused at parsing, with
// its field, at any depth, whether written as raw bytes or as an escape.
TEST(JobSpec, StringsThatAreNotUtf8AreRefusedWithTheirField) {
  const std::string raw = ErrorOf([] { FromText("scenario { name: \"ok\xff\" trajectory { preset: \"helical\" } }"); });
  EXPECT_NE(raw.find("scenario[0].name is not valid UTF-8"), std::string::npos) << raw;
  const std::string escaped = ErrorOf([] {
    FromText("scenario { } tuning { param { name: \"x.K11\" } param { name: \"x.K12\\xc3\" fixed: 1 } }");
  });
  EXPECT_NE(escaped.find("tuning.param[1].name is not valid UTF-8"), std::string::npos) << escaped;
  // Overlong forms and UTF-16 surrogates are not UTF-8 either.
  for (const char* bad : {"\\xc0\\xaf", "\\xed\\xa0\\x80", "\\xf4\\x90\\x80\\x80"}) {
    EXPECT_NE(ErrorOf([&] { FromText(std::string("name: \"") + bad + "\" scenario { }"); }).find("name is not valid UTF-8"),
              std::string::npos)
        << bad;
  }
  // Real UTF-8 is accepted and survives the binary form.
  const tuner::v1::JobSpec pb = ParseJobText("name: \"Überflug ✈ 𝛼\" scenario { name: \"Fall 1\" }", "job");
  tuner::v1::JobSpec wire;
  ASSERT_TRUE(wire.ParseFromString(pb.SerializeAsString()));
  EXPECT_EQ(ToTuningJob(wire).name, "Überflug ✈ 𝛼");
  EXPECT_NE(ErrorOf([] { ParseScenarioText("name: \"\\xff\"", "s.textproto"); }).find("s.textproto: name is not valid UTF-8"),
            std::string::npos);
}

TEST(JobSpec, OptimizerReadingsAreOptionsWithDefaults) {
  const auto defaults = FromText("scenario { }").optimizer;
  EXPECT_EQ(defaults.contraction.rule, optim::ContractionOptions::Rule::kGuarded);
  EXPECT_EQ(defaults.contraction.expand_below, 0.25);
  EXPECT_EQ(defaults.contraction.warmup, 0.4);
  EXPECT_EQ(defaults.dgwoa.schedule, optim::DgwoaOptions::Schedule::kLog);
  EXPECT_EQ(defaults.pso.velocity_limit, optim::PsoOptions::VelocityLimit::kAbsolute);
  EXPECT_EQ(defaults.pso.v_max_fraction, 0.5);
  const auto o = FromText(R"(scenario { } optimizer { algorithm: "pso" contraction: "literal"
      dgwoa_schedule: "log-leader-mu" pso_velocity_limit: "range" pso_v_max_fraction: 0.3 })").optimizer;
  EXPECT_EQ(o.contraction.rule, optim::ContractionOptions::Rule::kLiteral);
  EXPECT_EQ(o.dgwoa.schedule, optim::DgwoaOptions::Schedule::kLogLeaderMu);
  EXPECT_EQ(o.pso.velocity_limit, optim::PsoOptions::VelocityLimit::kRangeFraction);
  EXPECT_EQ(o.pso.v_max_fraction, 0.3);
  EXPECT_EQ(FromText(R"(scenario { } optimizer { contraction: "off" })").optimizer.contraction.rule,
            optim::ContractionOptions::Rule::kOff);
  EXPECT_EQ(FromText(R"(scenario { } optimizer { contraction_expand_below: 0.1 })").optimizer.contraction.expand_below,
            0.1);
  // The optimizer message on its own, as tunebench's --variant reads it.
  EXPECT_EQ(ToOptimizerOptions(ParseOptimizerText("contraction: \"off\"", "v")).contraction.rule,
            optim::ContractionOptions::Rule::kOff);
  EXPECT_NE(ErrorOf([] { ParseOptimizerText("contractoin: 1", "--variant x"); }).find("contractoin"),
            std::string::npos);
}

TEST(JobSpec, OptimizerReadingsRefuseUnknownOrContradictoryValues) {
  auto err = [](const std::string& fields) { return ErrorOf([&] { FromText("scenario { } optimizer { " + fields + " }"); }); };
  EXPECT_NE(err(R"(contraction: "sometimes")").find("optimizer.contraction 'sometimes'"), std::string::npos);
  EXPECT_NE(err(R"(dgwoa_schedule: "cubic")").find("optimizer.dgwoa_schedule 'cubic'"), std::string::npos);
  EXPECT_NE(err(R"(pso_velocity_limit: "relative")").find("optimizer.pso_velocity_limit 'relative'"),
            std::string::npos);
  EXPECT_NE(err(R"(pso_velocity_limit: "range" pso_v_max_fraction: 2)").find("pso_v_max_fraction must lie in (0, 1], got 2"),
            std::string::npos);
  EXPECT_NE(err("pso_v_max_fraction: 0.2").find("pso_velocity_limit"), std::string::npos);
  EXPECT_NE(err(R"(pso_velocity_limit: "range" pso_v_max: 3)").find("pso_v_max is given"), std::string::npos);
  EXPECT_NE(err(R"(contraction: "literal" contraction_expand_below: 0.1)").find("contraction_expand_below"),
            std::string::npos);
  EXPECT_NE(err("contraction_expand_below: 0.7").find("0.7"), std::string::npos);
  EXPECT_NE(err(R"(contraction: "off" contraction_warmup: 0.2)").find("contraction_warmup is given"),
            std::string::npos);
  EXPECT_NE(err("contraction_warmup: -1").find("contraction_warmup must lie in [0, 1], got -1"), std::string::npos);
  EXPECT_NE(err(R"(dgwoa_schedule: "linear" dgwoa_kappa: 2)").find("dgwoa_kappa"), std::string::npos);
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


// Every file a tool reads has a size limit: a device without end is refused, not read forever.
TEST(ReadFile, RefusesFilesAboveTheLimit) {
  EXPECT_EQ(testutil::ErrorOf([] { ReadFile("/dev/zero"); }),
            "file '/dev/zero' is larger than the limit for input files (16777216 bytes)");
  EXPECT_EQ(testutil::ErrorOf([] { ReadFile(TUNER_SOURCE_DIR "/deploy/jobs/quick.textproto", 100); }),
            std::string("file '") + TUNER_SOURCE_DIR "/deploy/jobs/quick.textproto' is larger than the limit for "
            "input files (100 bytes)");
  EXPECT_FALSE(ReadFile(TUNER_SOURCE_DIR "/deploy/jobs/quick.textproto").empty());
  EXPECT_EQ(testutil::ErrorOf([] { ReadFile("/nonexistent/job.textproto"); }),
            "cannot open file '/nonexistent/job.textproto'");
}

TEST(JobSpec, EveryStringMustBeUtf8AndShort) {
  tuner::v1::JobSpec pb = ParseJobText(R"(scenario { trajectory { preset: "helical" } })", "t");
  pb.set_name(std::string("ok\xff") + "name");
  EXPECT_EQ(ErrorOf([&] { ToTuningJob(pb); }), "name is not valid UTF-8 (byte 0xff at offset 2)");
  pb.set_name("caf\xc3\xa9 \xe2\x9c\x93");  // well-formed two- and three-byte sequences pass
  EXPECT_NO_THROW(ToTuningJob(pb));
  pb.set_name("\xed\xa0\x80");  // an encoded surrogate is not UTF-8
  EXPECT_EQ(ErrorOf([&] { ToTuningJob(pb); }), "name is not valid UTF-8 (byte 0xed at offset 0)");
  pb.set_name("x");
  pb.mutable_scenario(0)->set_name(std::string(2000, 'a'));
  EXPECT_EQ(ErrorOf([&] { ToTuningJob(pb); }), "scenario[0].name is 2000 bytes long; the limit is 1024");
}

TEST(JobSpec, CostLimitsNameTheLimitAndTheValue) {
  EXPECT_EQ(ErrorOf([] {
              FromText(R"(scenario { trajectory { preset: "helical" } } optimizer { population: 20001 })");
            }),
            "optimizer.population is above the limit of 20000, got 20001");
  EXPECT_EQ(ErrorOf([] { FromText(R"(scenario { trajectory { preset: "helical" } t_final_s: 6000 })"); }),
            "scenario steps per candidate (t_final_s / dt_s summed over the scenarios) are above the limit of "
            "5000000, got 6e+06");
  EXPECT_EQ(ErrorOf([] {
              FromText(R"(scenario { trajectory { preset: "helical" } t_final_s: 1000 }
                          optimizer { population: 10000 generations: 1000000 })");
            }),
            "job simulation steps (candidates x steps per candidate) are above the limit of 1e+12, got 1e+16");
  // max_evaluations bounds the cost: the same job within a budget is accepted.
  EXPECT_NO_THROW(FromText(R"(scenario { trajectory { preset: "helical" } t_final_s: 1000 }
                              optimizer { population: 10000 generations: 1000000 }
                              termination { max_evaluations: 100000 })"));
  JobLimits tight;
  tight.max_table_bytes = 1000;
  const tuner::v1::JobSpec pb = ParseJobText(R"(scenario { trajectory { preset: "helical" } t_final_s: 1 })", "t");
  const std::string e = ErrorOf([&] { ToTuningJob(pb, tight); });
  EXPECT_EQ(e.rfind("scenario tables a worker would prepare (bytes) are above the limit of 1000, got ", 0), 0u) << e;
  tight.max_scenarios = 0;
  EXPECT_EQ(ErrorOf([&] { ToTuningJob(pb, tight); }),
            "scenario and holdout together must number at most 0, got 1");
  // A worker checks only memory: the coordinator has admitted the cost.
  EXPECT_NO_THROW(ToTuningJob(ParseJobText(R"(scenario { trajectory { preset: "helical" } t_final_s: 6000 })", "t"),
                              JobLimits::ForWorker(uint64_t{4} << 30)));
}

TEST(JobSpec, PreparedTableBytesMatchWhatPrepareBuilds) {
  quadsim::Scenario s = quadsim::PresetScenario("helical");
  s.t_final_s = 3;
  s.noise = quadsim::PaperNoise(4);
  const auto ps = quadsim::Prepare(s);
  const uint64_t built = ps->ref.size() * sizeof(ps->ref[0]) + ps->noise.size() * sizeof(double) +
                         ps->wind_index.size() * sizeof(ps->wind_index[0]);
  EXPECT_GE(PreparedTableBytes(s), built);
  EXPECT_LE(PreparedTableBytes(s), built + built / 100);
}

}  // namespace
}  // namespace jobspec

namespace jobspec {
namespace {

// Every row of the objective's table (tuning/objective.h) reads its limit and its penalty from
// the job file by the names it gives, and validation names them; every field of tuner.v1.Objective
// is a row's or one of the hover figures', so a term added to the message without a row is caught.
TEST(JobSpec, EveryObjectiveTermIsReadAndCheckedByItsOwnFieldNames) {
  std::set<std::string> covered = {"preset", "require_stable_hover", "stability_margin_per_s", "min_damping_ratio",
                                   "min_gain_margin_db", "min_phase_margin_deg", "min_delay_margin_ms",
                                   "min_disk_margin", "max_sensitivity_peak"};
  for (const tuning::FlightTerm& t : tuning::FlightTerms()) {
    for (auto [field, member] : {std::pair{t.limit_field, t.limit}, {t.penalty_field, t.penalty}}) {
      covered.insert(field);
      const tuning::TuningJob job =
          FromText(std::string("scenario { } objective { ") + field + ": 1.25 }");
      EXPECT_EQ(job.objective.*member, 1.25) << field;
      const std::string err =
          ErrorOf([&] { FromText(std::string("scenario { } objective { ") + field + ": -2 }"); });
      EXPECT_NE(err.find(std::string("objective.") + field + " must be >= 0, got -2"), std::string::npos) << err;
    }
    EXPECT_TRUE(std::string(t.name).size() > 0);
  }
  // The margin limits (docs/model.md "Margins"), read by name and checked.
  const tuning::TuningJob m = FromText(
      "scenario { } objective { min_gain_margin_db: 6 min_phase_margin_deg: 45 min_delay_margin_ms: 50 "
      "min_disk_margin: 0.4 max_sensitivity_peak: 2 }");
  EXPECT_EQ(m.objective.min_gain_margin_db, 6);
  EXPECT_EQ(m.objective.min_phase_margin_deg, 45);
  EXPECT_EQ(m.objective.min_delay_margin_ms, 50);
  EXPECT_EQ(m.objective.min_disk_margin, 0.4);
  EXPECT_EQ(m.objective.max_sensitivity_peak, 2);
  EXPECT_NE(ErrorOf([] { FromText("scenario { } objective { min_phase_margin_deg: -5 }"); })
                .find("objective.min_phase_margin_deg must be a finite number >= 0 (0: no limit), got -5"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { FromText("scenario { } objective { max_sensitivity_peak: 0.5 }"); })
                .find("objective.max_sensitivity_peak must be >= 1 (inf: no limit), got 0.5"),
            std::string::npos);
  const google::protobuf::Descriptor* d = tuner::v1::Objective::descriptor();
  for (int i = 0; i < d->field_count(); ++i) EXPECT_TRUE(covered.count(d->field(i)->name())) << d->field(i)->name();
  EXPECT_EQ(covered.size(), static_cast<size_t>(d->field_count()));
}

}  // namespace
}  // namespace jobspec

namespace jobspec {
namespace {

// A warm start in a job file: all 72 values (a result's parameter file) give the space's free
// ones; the free values alone are taken as they are; another count, or a value outside its
// range, is refused naming it; WithStart (tunectl --start) writes them into the job's text.
TEST(JobSpec, AWarmStartTakesTheFreeValuesAndNamesWhatDoesNotFit) {
  const std::string head = "scenario { } tuning { preset: \"nlpid-gains\" } optimizer { ";
  const tuning::TuningJob base = FromText(head + "}");
  const quadsim::Params mid = base.space.Expand(std::vector<double>(base.space.NumFree(), 0.0));
  std::vector<double> all(mid.begin(), mid.end());
  const std::vector<double> lo = base.space.FreeLower(), hi = base.space.FreeUpper();
  std::vector<double> free;
  for (size_t d = 0; d < lo.size(); ++d) free.push_back(0.5 * (lo[d] + hi[d]));
  for (size_t d = 0; d < free.size(); ++d) all[static_cast<size_t>(base.space.FreeIndices()[d])] = free[d];
  auto text_of = [](const std::vector<double>& v) {
    std::string t;
    for (double x : v) t += "start: " + std::to_string(x) + " ";
    return t;
  };
  EXPECT_EQ(FromText(head + text_of(all) + "}").optimizer.start.size(), free.size());
  const tuning::TuningJob from_all = FromText(head + text_of(all) + "start_spread: 0.2 }");
  for (size_t d = 0; d < free.size(); ++d) EXPECT_NEAR(from_all.optimizer.start[d], free[d], 1e-6) << d;
  EXPECT_EQ(from_all.optimizer.start_spread, 0.2);
  EXPECT_EQ(FromText(head + text_of(free) + "}").optimizer.start.size(), free.size());
  EXPECT_NE(ErrorOf([&] { FromText(head + "start: 1 start: 2 }"); })
                .find("optimizer.start has 2 values; the tuning space has " + std::to_string(free.size())),
            std::string::npos);
  std::vector<double> out = free;
  out[0] = hi[0] + 1;
  const std::string err = ErrorOf([&] { FromText(head + text_of(out) + "}"); });
  EXPECT_NE(err.find("optimizer.start: " + base.space.FreeNames()[0]), std::string::npos) << err;
  EXPECT_NE(err.find("lies outside its range"), std::string::npos) << err;
  // tunectl --start: the values go into the job's text, which parses to the same start.
  const std::string with = WithStart(head + "population: 8 }", "job", free);
  const tuning::TuningJob back = FromText(with);
  EXPECT_EQ(back.optimizer.population, 8);
  EXPECT_EQ(back.optimizer.start, free);
}

}  // namespace
}  // namespace jobspec

