// What tunectl prints of the service's records (services/report/job_text.h), and what quadsim
// prints of a flight.
#include <gtest/gtest.h>
#include <google/protobuf/util/json_util.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "jobspec/jobspec.h"
#include "quadsim/evaluate.h"
#include "quadsim/scenario.h"
#include "quadsim/tuning_space.h"
#include "report/export.h"
#include "report/job_metrics.h"
#include "report/job_text.h"
#include "report/report.h"
#include "report/stability_report.h"
#include "stability/stability.h"

namespace {

using tuner::v1::Job;
using tuner::v1::JobRecord;

// A finished job with four free parameters, two generations and one scenario's metrics.
JobRecord Finished(const std::string& id, double k11) {
  JobRecord r;
  r.set_job_id(id);
  r.set_name("helical");
  r.set_reason("generations");
  r.set_state(Job::DONE);
  r.set_has_best(true);
  r.set_best_f(12.5);
  r.set_tuning_preset("nlpid");
  r.set_evaluations(100);
  r.set_elapsed_s(4);
  for (int i = 0; i < 72; ++i) r.add_best_params(0.1 * i + 1.0 / 3.0);
  r.set_best_params(0, k11);
  for (const char* n : {"x.K11", "x.K21", "x.K31", "y.K11"}) r.add_free_names(n);
  for (double v : {k11, 2.0, 3.0, 4.0}) r.add_best_x(v);
  for (int g = 1; g <= 2; ++g) {
    auto* h = r.mutable_history()->add_record();
    h->set_generation(g);
    h->set_best_f(20.0 / g);
    h->set_mean_f(40.0 / g);
  }
  r.set_metrics_text("METRICS TABLE\n");
  const auto st = google::protobuf::util::JsonStringToMessage(
      R"([{"scenario": "case1", "result": {"f": 12.5, "itae": {"x": 1.5, "y": 2.5}, "rms_error_m": {"z": 0.01}}},
          "not an object"])",
      r.mutable_metrics());
  EXPECT_TRUE(st.ok()) << st.message();
  return r;
}

TEST(JobText, ScenarioSummariesReadEachScenarioAndLeaveAbsentFiguresNaN) {
  const auto s = report::ScenarioSummaries(Finished("j1", 5).metrics());
  ASSERT_EQ(s.size(), 1u);  // the entry that is not an object is skipped
  EXPECT_EQ(s[0].name, "case1");
  EXPECT_EQ(s[0].f, 12.5);
  EXPECT_EQ(s[0].itae[0], 1.5);
  EXPECT_EQ(s[0].itae[1], 2.5);
  EXPECT_TRUE(std::isnan(s[0].itae[2]));
  EXPECT_TRUE(std::isnan(s[0].rms[0]));
  EXPECT_EQ(s[0].rms[2], 0.01);
}

TEST(JobText, TheResultListsTheFreeParametersThreeToALineAndEndsWithTheMetrics) {
  JobRecord r = Finished("j1", 5);
  r.set_failed_requests(2);
  r.add_failures("2 x worker w1: simulation threw");
  const std::string t = report::ResultText(r);
  EXPECT_NE(t.find("job j1 (helical): done after its 2 generations\n"), std::string::npos) << t;
  EXPECT_NE(t.find("100 evaluations in 4.0 s (25 evals/s), 2 generations"), std::string::npos) << t;
  EXPECT_NE(t.find("2 requests could not be evaluated"), std::string::npos) << t;
  EXPECT_NE(t.find("  2 x worker w1: simulation threw\n"), std::string::npos) << t;
  EXPECT_NE(t.find("best f = 12.5\n"), std::string::npos) << t;
  // x.K31 closes the first line, y.K11 opens the second.
  const size_t k31 = t.find("x.K31"), k11y = t.find("y.K11");
  ASSERT_NE(k31, std::string::npos);
  ASSERT_NE(k11y, std::string::npos);
  EXPECT_NE(t.substr(k31, k11y - k31).find('\n'), std::string::npos);
  EXPECT_EQ(t.substr(t.size() - 14), "METRICS TABLE\n");

  JobRecord none;
  none.set_job_id("j2");
  none.set_state(Job::FAILED);
  EXPECT_NE(report::ResultText(none).find("no candidate was evaluated"), std::string::npos);
}

TEST(JobText, TheParamsFileGivesBackEveryParameterToTheLastBit) {
  const JobRecord r = Finished("j1", 1.0 / 7.0);
  const std::string text = report::ParamsFileText(r);
  const std::vector<double> back = report::ParseNumberList(text, "params");
  ASSERT_EQ(back.size(), 72u);
  for (int i = 0; i < 72; ++i) EXPECT_EQ(back[i], r.best_params(i)) << i;
  EXPECT_NE(text.find("# " + quadsim::ParamName(71)), std::string::npos);
}

TEST(JobText, TheComparisonListsOnlyTheParametersThatDiffer) {
  const JobRecord a = Finished("ja", 5), b = Finished("jb", 7);
  const std::string t = report::ComparisonText(a, b);
  EXPECT_NE(t.find("[case1] ITAE x"), std::string::npos) << t;
  EXPECT_NE(t.find(quadsim::ParamName(0)), std::string::npos) << t;
  EXPECT_EQ(t.find(quadsim::ParamName(1) + " "), std::string::npos) << t;  // equal in both
  char row[160];
  std::snprintf(row, sizeof row, "\n%-22s %24.9g %24.9g %12.4g\n", quadsim::ParamName(0).c_str(), 5.0, 7.0, 2.0);
  EXPECT_NE(t.find(row), std::string::npos) << t;  // both values and b - a
  // A scenario's missing figure is a dash, not "nan".
  std::snprintf(row, sizeof row, "\n%-22s %24s %24s\n", "[case1] ITAE z", "-", "-");
  EXPECT_NE(t.find(row), std::string::npos) << t;
  EXPECT_EQ(t.find("nan"), std::string::npos) << t;
}

TEST(JobText, TheProgressLineSaysWhereTheJobIsAndWhenItShouldEnd) {
  tuner::v1::JobStatus st;
  st.set_state(Job::RUNNING);
  st.set_generation(9);  // older than the progress sample
  st.set_generations(40);
  tuner::v1::Progress p;
  p.mutable_latest()->set_generation(10);
  p.mutable_latest()->set_evaluations(500);
  p.mutable_latest()->set_best_f(12.3456789);
  p.mutable_latest()->set_elapsed_s(20);  // 2 s a generation: 30 left take 60 s
  const report::ProgressLine line = report::ProgressLineOf(st, &p, 61, 3, 2000);
  EXPECT_EQ(line.fraction, 0.25);
  EXPECT_EQ(line.parts, (std::vector<std::string>{"gen 10/40", "evals 500/2000", "1:01", "3 workers", "best f 12.3457",
                                                  "ETA 1:00"}));
  // With the feasible and infeasible bests apart: the feasible one, and the feasible share of the
  // latest generation (10 of its 50 infeasible); before any feasible one, the infeasible best, said so.
  p.mutable_latest()->set_best_feasible_f(12.5);
  p.mutable_latest()->set_best_infeasible_f(3);
  p.mutable_latest()->set_infeasible(10);
  EXPECT_EQ(report::ProgressLineOf(st, &p, 61, 3, 2000).parts,
            (std::vector<std::string>{"gen 10/40", "evals 500/2000", "1:01", "3 workers", "best feasible f 12.5",
                                      "feasible 80 %", "ETA 1:00"}));
  p.mutable_latest()->clear_best_feasible_f();
  EXPECT_EQ(report::ProgressLineOf(st, &p, 61, 3, 2000).parts[4], "no feasible yet (best infeasible f 3)");
  // Before the first progress sample, and not running: no best, no ETA, the state named.
  st.set_state(Job::WAITING_FOR_WORKERS);
  st.set_generation(0);
  const report::ProgressLine waiting = report::ProgressLineOf(st, nullptr, 5, 0, 0);
  EXPECT_EQ(waiting.fraction, 0);
  EXPECT_EQ(waiting.parts,
            (std::vector<std::string>{"gen 0/40", "evals 0", "0:05", "0 workers", "[waiting for workers]"}));
}

TEST(JobText, TablesAndTimesAreForPeopleAndJsonKeepsTheSchemasNames) {
  tuner::v1::JobStatus s;
  s.set_job_id("j9");
  s.set_state(Job::WAITING_FOR_WORKERS);
  const std::string table = report::StatusTable({s});
  EXPECT_NE(table.find("waiting for workers"), std::string::npos) << table;
  EXPECT_EQ(report::LocalTime(0), "-");
  EXPECT_EQ(report::ClockDuration(59.9), "0:59");
  EXPECT_EQ(report::ClockDuration(3725), "1:02:05");

  tuner::v1::WorkerStatus w;
  w.set_worker_id("w1");
  w.set_compatible(false);
  EXPECT_NE(report::WorkerTable({w}).find("another build: gets no work"), std::string::npos);

  const std::string json = report::RecordsJson(std::vector<tuner::v1::JobStatus>{s, s});
  EXPECT_EQ(json.front(), '[');
  EXPECT_NE(json.find("\"job_id\":\"j9\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"evaluations\":"), std::string::npos) << json;  // defaults are shown
  EXPECT_EQ(report::RecordsJson(std::vector<tuner::v1::JobStatus>{}), "[]");
}

TEST(JobText, TheConvergencePlotHasBothCurvesAndAnExportNeedsACandidate) {
  const std::string svg = report::ConvergenceSvg(Finished("j1", 5));
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("best so far"), std::string::npos);
  EXPECT_NE(svg.find("generation mean"), std::string::npos);

  EXPECT_EQ(report::ExportOf(Finished("j1", 5), "tunectl").job_id(), "j1");
  JobRecord none;
  none.set_job_id("j2");
  try {
    report::ExportOf(none, "tunectl");
    FAIL() << "a job without a candidate was exported";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("j2"), std::string::npos) << e.what();
  }
}

TEST(JobText, AResultWritesTheFilesAskedForAndPrintsTheTextJsonOrExport) {
  const auto dir = std::filesystem::temp_directory_path() / ("write-result-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const JobRecord r = Finished("j1", 5);
  report::ResultOutputs o;
  EXPECT_EQ(report::WriteResult(r, o), report::ResultText(r));
  o.params_out = (dir / "best.txt").string();
  o.plot = (dir / "conv.svg").string();
  const std::string text = report::WriteResult(r, o);
  EXPECT_EQ(text.rfind(report::ResultText(r), 0), 0u);
  EXPECT_NE(text.find("parameters written to " + o.params_out), std::string::npos);
  EXPECT_NE(text.find("convergence plot written to " + o.plot), std::string::npos);
  std::ifstream params(o.params_out);
  std::stringstream ps;
  ps << params.rdbuf();
  EXPECT_EQ(ps.str(), report::ParamsFileText(r));
  EXPECT_TRUE(std::filesystem::exists(o.plot));

  o.json = true;
  EXPECT_EQ(report::WriteResult(r, o), report::RecordJson(r) + "\n");
  o.export_format = "yaml";  // the export wins over JSON
  const std::string yaml = report::WriteResult(r, o);
  EXPECT_EQ(yaml, report::RenderExport(report::ExportOf(r, "tunectl"), report::ExportFormat::kYaml));
  o.export_out = (dir / "ctl.yaml").string();
  EXPECT_EQ(report::WriteResult(r, o), "");
  std::ifstream exported(o.export_out);
  std::stringstream es;
  es << exported.rdbuf();
  EXPECT_EQ(es.str(), yaml);
  o.export_format = "toml";
  EXPECT_THROW(report::WriteResult(r, o), std::invalid_argument);
  o.export_format.clear();
  o.json = false;
  o.plot = (dir / "missing" / "conv.svg").string();
  EXPECT_THROW(report::WriteResult(r, o), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

}  // namespace

namespace {

// quadsim's renderings of one flight: its export and its JSON.
quadsim::Params FlownParams() {
  const quadsim::TuningSpace space = quadsim::TuningSpace::Preset("nlpid-gains");
  return quadsim::ParseParameterVector(
      space, report::ParseNumberList(jobspec::ReadFile(TUNER_SOURCE_DIR "/deploy/params/helical-engineering.txt"),
                                     "helical-engineering.txt"));
}

// A job's result records the controller options and model constants of its first scenario when
// its metrics are added, so that its export carries them: a job tuned with the model
// feed-forward exports it (its header once said "feedforward (default reference)").
TEST(JobText, AResultsExportCarriesTheJobsControllerOptions) {
  tuning::TuningJob job;
  quadsim::Scenario sc = quadsim::PresetScenario("helical");
  sc.t_final_s = 1;
  sc.controller.feedforward = quadsim::Feedforward::kModel;
  sc.controller.tilt_max_rad = 0.35;
  job.scenarios = {sc};
  tuner::v1::JobRecord r;
  r.set_job_id("jff");
  r.set_has_best(true);
  r.set_best_f(1);
  const quadsim::Params p = FlownParams();
  for (double v : p) r.add_best_params(v);
  for (int i = 0; i < 36; ++i) r.add_best_x(0);
  report::AddJobMetrics(job, r);
  EXPECT_EQ(r.controller().feedforward(), "model");
  const std::string h = report::ExportCHeader(report::ExportOf(r, "tunectl"));
  EXPECT_NE(h.find("#define NLPID_FEEDFORWARD NLPID_FEEDFORWARD_MODEL\n"), std::string::npos) << h;
  EXPECT_NE(h.find("#define NLPID_TILT_MAX_RAD (0.35)\n"), std::string::npos) << h;
  EXPECT_NE(h.find("#define NLPID_MASS_KG (0.468)\n"), std::string::npos) << h;
}

// The verdict is the objective's own feasibility: feasible exactly when tuning::CheckQuality finds
// no violation and no flight diverged, for a set that meets the engineering limits and one that
// does not (the documented gains with the derivative terms zeroed: they overshoot).
TEST(JobText, TheVerdictIsTheObjectivesOwnFeasibility) {
  tuning::TuningJob job;
  quadsim::Scenario sc = quadsim::PresetScenario("square");
  sc.t_final_s = 12;
  job.scenarios = {sc};
  quadsim::Params soft = FlownParams();
  for (int c = 0; c < quadsim::kNumChannels; ++c) {
    soft[c * quadsim::kParamsPerChannel + 2] = 0;  // K21
    soft[c * quadsim::kParamsPerChannel + 3] = 0;  // K22
  }
  int feasible = 0;
  for (const quadsim::Params& p : {FlownParams(), soft}) {
    std::string text;
    std::vector<quadsim::Metrics> tuned;
    report::JobMetrics(job, p, &text, &tuned);
    const tuner::v1::Verdict v = report::VerdictOf(job, p, tuned);
    const tuning::QualityCheck q = tuning::CheckQuality(job, p, tuned);
    EXPECT_EQ(v.feasible(), q.violation == 0 && v.diverged_size() == 0) << report::VerdictLine(v);
    feasible += v.feasible() ? 1 : 0;
    ASSERT_EQ(v.limits_size(), 3);  // overshoot; hover abscissa and damping
    EXPECT_EQ(v.limits(0).name(), "worst step overshoot");
    EXPECT_EQ(v.limits(0).value(), tuned[0].max_overshoot_pct);
    EXPECT_EQ(v.limits(1).value(), q.spectral_abscissa);
    const std::string line = report::VerdictLine(v);
    EXPECT_EQ(line.rfind(v.feasible() ? "FEASIBLE" : "NOT FEASIBLE", 0), 0u) << line;
    if (!v.feasible()) {
      EXPECT_NE(line.find("VIOLATED"), std::string::npos) << line;
    }
  }
  EXPECT_EQ(feasible, 1) << "one of the two sets meets the limits, the other does not";
}

TEST(JobText, TheVerdictLineListsTheViolatedFirstAndMarksTheBinding) {
  tuner::v1::Verdict v;
  auto add = [&](const char* name, double value, const char* cmp, double bound, bool met, bool binding) {
    auto* c = v.add_limits();
    c->set_name(name);
    c->set_unit("%");
    c->set_value(value);
    c->set_comparison(cmp);
    c->set_bound(bound);
    c->set_met(met);
    c->set_binding(binding);
  };
  add("a", 9.5, "<=", 10, true, true);
  add("b", 38, "<=", 10, false, true);
  add("c", 1, "<=", 10, true, false);
  EXPECT_EQ(report::VerdictLine(v),
            "NOT FEASIBLE; b 38 % > 10 % VIOLATED; a 9.5 % <= 10 % [binding]; c 1 % <= 10 %");
  tuner::v1::JobRecord r;
  r.set_job_id("j");
  *r.mutable_verdict() = v;
  EXPECT_EQ(report::ResultText(r).find("verdict: NOT FEASIBLE; b 38 %"), 0u) << report::ResultText(r);
}

TEST(FlightText, TheExportCarriesTheScenariosControllerAndTheFlightsMetrics) {
  quadsim::Scenario sc = quadsim::PresetScenario("helical");
  sc.t_final_s = 2;
  sc.controller.feedforward = quadsim::Feedforward::kModel;
  const quadsim::TuningSpace space = quadsim::TuningSpace::Preset("nlpid-gains");
  const quadsim::Params p = FlownParams();
  const auto r = quadsim::EvaluateDetailed(*quadsim::Prepare(sc), p, false);
  const report::ExportSource in = report::FlightExportSource(sc, space, p, r);
  EXPECT_EQ(in.source, "quadsim");
  EXPECT_EQ(in.name, "helical");
  EXPECT_EQ(in.best_f, r.metrics.f);
  EXPECT_TRUE(in.has_controller);
  EXPECT_EQ(in.controller.dt_s(), sc.dt_s);
  EXPECT_EQ(in.controller.feedforward(), "model");
  EXPECT_EQ(in.controller.mass_kg(), sc.plant.mass_kg);
  EXPECT_EQ(in.free_names.size(), 36u);
  const tuner::v1::ControllerExport e = report::MakeExport(in);  // the metrics parse as JSON
  EXPECT_EQ(e.parameters_size(), 72);
  EXPECT_NE(in.metrics_json.find("\"scenario\":\"helical\""), std::string::npos) << in.metrics_json.substr(0, 200);

  const std::string json = report::FlightJson(sc, r, stability::Analyze(sc, p));
  google::protobuf::Struct back;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(json, &back).ok()) << json.substr(0, 200);
  EXPECT_EQ(back.fields().at("t_final_s").number_value(), 2);
  EXPECT_TRUE(back.fields().at("result").has_struct_value());
  EXPECT_TRUE(back.fields().at("stability").has_struct_value());
}

}  // namespace
