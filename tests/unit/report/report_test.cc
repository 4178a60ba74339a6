#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "../test_util.h"
#include "quadsim/tuning_space.h"
#include <google/protobuf/util/json_util.h>
#include <unistd.h>

#include "report/export.h"
#include "report/report.h"
#include "report/plots.h"
#include "report/svg_plot.h"

namespace {

using testutil::Slurp;

std::vector<quadsim::TraceRow> CircleTrace() {
  std::vector<quadsim::TraceRow> t;
  for (int k = 0; k <= 400; ++k) {
    quadsim::TraceRow r{};
    r.t = 0.05 * k;
    r.ref[0] = 0;
    r.ref[1] = std::cos(0.3 * r.t);
    r.ref[2] = std::sin(0.3 * r.t);
    for (int a = 0; a < 3; ++a) r.state[a] = 0.9 * r.ref[a];
    r.cmd[0] = 4.6;
    r.rotor[0] = r.rotor[1] = r.rotor[2] = r.rotor[3] = 620;
    t.push_back(r);
  }
  return t;
}

TEST(EngineeringPlots, DrawEveryPanelWithLegendsAndLimits) {
  const auto trace = CircleTrace();
  const std::string path = report::PathSvg(trace, "circle");
  EXPECT_NE(path.find("y-z projection"), std::string::npos);
  EXPECT_NE(path.find("z [m]"), std::string::npos);
  EXPECT_NE(path.find("reference"), std::string::npos);
  quadsim::PlantParams plant;
  const std::string inputs = report::ControlInputsSvg(trace, plant, "circle");
  EXPECT_NE(inputs.find("Ωmax 1000 rad/s"), std::string::npos);
  EXPECT_NE(inputs.find("f_t [N]"), std::string::npos);
  const std::string err = report::TrackingErrorSvg(trace, {}, "circle");
  EXPECT_NE(err.find("±0.04 m band"), std::string::npos);  // 2 % of the 2-m range of y
}

TEST(EngineeringPlots, SettlingBandFollowsTheLargestStep) {
  quadsim::StepSegmentMetrics s;
  s.axis = 0;
  s.from = 0;
  s.to = 1;
  quadsim::StepSegmentMetrics s2 = s;
  s2.from = 1;
  s2.to = -1;
  const auto band = report::SettlingBands(CircleTrace(), {s, s2});
  EXPECT_DOUBLE_EQ(band[0], 0.04);
  EXPECT_NEAR(band[1], 0.04, 1e-5);  // 2 % of the sampled cosine's range
}

report::ExportSource Source() {
  report::ExportSource in;
  in.source = "tunectl";
  in.job_id = "j1";
  in.name = "helical-dgwoa";
  in.tuning_preset = "nlpid-gains";
  in.best_f = 61.5;
  in.evaluations = 600;
  for (int i = 0; i < quadsim::kNumParams; ++i) in.params.push_back(0.1 * i + 1.0 / 3.0);
  in.free_names = {"x.K11", "psi.K32"};
  in.metrics_json = R"([{"scenario":"helical","f":61.5,"itae":{"x":1.5}}])";
  return in;
}

TEST(Export, JsonCarriesNamedParametersAndMetrics) {
  const auto e = report::MakeExport(Source());
  const std::string json = report::ExportJson(e);
  EXPECT_NE(json.find("\"name\": \"phi.alpha2\""), std::string::npos);
  EXPECT_NE(json.find("\"scenario\": \"helical\""), std::string::npos);
  tuner::v1::ControllerExport back;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(json, &back).ok());
  EXPECT_EQ(back.parameters_size(), 72);
  EXPECT_EQ(back.parameters(43).value(), e.parameters(43).value());
  EXPECT_TRUE(back.parameters(0).free());
  EXPECT_FALSE(back.parameters(1).free());
  EXPECT_TRUE(back.parameters(65).free());  // psi.K32
  EXPECT_FALSE(back.parameters(71).free());
}

TEST(Export, YamlListsEveryParameter) {
  const std::string y = report::ExportYaml(report::MakeExport(Source()));
  EXPECT_NE(y.find("name: \"helical-dgwoa\"\n"), std::string::npos);
  EXPECT_NE(y.find("  - index: 0\n    name: \"x.K11\"\n"), std::string::npos);
  EXPECT_NE(y.find("evaluations: 600\n"), std::string::npos);
  EXPECT_NE(y.find("metrics:\n  - f: 61.5\n    itae:\n      x: 1.5\n"), std::string::npos);
}

TEST(Export, CHeaderCompilesAndHoldsTheExactValues) {
  const auto in = Source();
  const std::string h = report::ExportCHeader(report::MakeExport(in));
  std::smatch m;
  ASSERT_TRUE(std::regex_search(h, m, std::regex("#define NLPID_PHI_ALPHA2 \\(([^)]*)\\)")));
  EXPECT_EQ(std::strtod(m[1].str().c_str(), nullptr), in.params[quadsim::IndexAlpha(quadsim::kChPhi, 1)]);
  // A C compiler accepts it, and the struct array agrees with the #defines.
  const auto dir = std::filesystem::temp_directory_path() / ("export_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  report::WriteTextFile((dir / "gains.h").string(), h);
  report::WriteTextFile((dir / "main.c").string(),
                        "#include \"gains.h\"\nstatic const nlpid_channel_params p[NLPID_NUM_CHANNELS] = "
                        "NLPID_PARAMS_INITIALIZER;\nint main(void) { return p[NLPID_CH_PHI].alpha2 == "
                        "NLPID_PHI_ALPHA2 && p[NLPID_CH_X].k11 == NLPID_X_K11 ? 0 : 1; }\n");
  // A second file includes it without using it: no unused-object warning.
  report::WriteTextFile((dir / "other.c").string(), "#include \"gains.h\"\nint other(void) { return 0; }\n");
  const std::string cmd = "cc -std=c89 -pedantic -Wall -Wextra -Werror -o " + (dir / "a.out").string() + " " +
                          (dir / "main.c").string() + " " + (dir / "other.c").string() + " && " +
                          (dir / "a.out").string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << h;
  std::filesystem::remove_all(dir);
}

TEST(Export, CarriesTheControllerOptionsAndModelConstants) {
  quadsim::Scenario sc;
  sc.controller.tilt_max_rad = 0.4;
  sc.controller.integral_max = {1, 2, 3, 4, 5, HUGE_VAL};
  sc.controller.control_divider = 2;
  sc.controller.feedforward = quadsim::Feedforward::kModel;
  sc.dt_s = 0.001;
  sc.plant.mass_kg = 0.5;
  auto in = Source();
  in.has_controller = true;
  in.controller = report::ControllerOptionsOf(sc);
  const std::string h = report::ExportCHeader(report::MakeExport(in));
  EXPECT_NE(h.find("#define NLPID_TILT_MAX_RAD (0.4)\n"), std::string::npos) << h;
  EXPECT_NE(h.find("#define NLPID_INTEGRAL_MAX_THETA (5.0)\n"), std::string::npos) << h;
  EXPECT_NE(h.find("#define NLPID_INTEGRAL_MAX_PSI (HUGE_VAL)\n"), std::string::npos) << h;
  EXPECT_NE(h.find("#define NLPID_CONTROL_PERIOD_S (0.002)\n"), std::string::npos) << h;
  EXPECT_NE(h.find("#define NLPID_MASS_KG (0.5)\n"), std::string::npos) << h;
  EXPECT_NE(h.find("#define NLPID_DRAG_PER_MASS_X (0.5)\n"), std::string::npos) << h;  // 0.25 kg/s / 0.5 kg
  EXPECT_NE(h.find("#define NLPID_FEEDFORWARD NLPID_FEEDFORWARD_MODEL\n"), std::string::npos) << h;
  EXPECT_NE(h.find("scored on"), std::string::npos) << h;
  EXPECT_NE(report::ExportYaml(report::MakeExport(in)).find("  integral_max: [1.0, 2.0, 3.0, 4.0, 5.0, .inf]\n"),
            std::string::npos);
  // Not known: the defaults, said so.
  const std::string d = report::ExportCHeader(report::MakeExport(Source()));
  EXPECT_NE(d.find("#define NLPID_TILT_MAX_RAD (0.5)\n"), std::string::npos) << d;
  EXPECT_NE(d.find("Not recorded with these values"), std::string::npos) << d;
}

// docs/interface.md's C example, as printed there, compiles and links at -std=c99 -pedantic -Wall
// -Wextra -Werror with the C port against the header of a flight (quadsim --export c-header) and of
// a job's result (tunectl result --export c-header), and runs one control step.
TEST(Export, TheDocumentedCExampleCompilesAgainstBothExports) {
  const std::string doc = testutil::Slurp(std::string(TUNER_SOURCE_DIR) + "/docs/interface.md");
  const size_t at = doc.find("```c\n#include <string.h>");
  ASSERT_NE(at, std::string::npos);
  const std::string example = doc.substr(at + 5, doc.find("```", at + 5) - at - 5);
  const std::string cport = std::string(TUNER_SOURCE_DIR) + "/deploy/controller-c";
  const auto dir = std::filesystem::temp_directory_path() / ("cexample_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  report::WriteTextFile((dir / "example.c").string(), example);
  report::WriteTextFile((dir / "main.c").string(),
                        "#include \"nlpid_cascade.h\"\n"
                        "void controller_init(void);\n"
                        "void controller_update(const nlpid_setpoint *sp, const double measured[12], int sat,"
                        " nlpid_command *cmd);\n"
                        "int main(void) {\n  nlpid_setpoint sp = {{1, 0, -1}, {0, 0, 0}, {0, 0, 0}, 0, {0, 0, 0},"
                        " {0, 0, 0}, 0, 0};\n  double measured[12] = {0};\n  nlpid_command cmd;\n"
                        "  controller_init();\n  controller_update(&sp, measured, 0, &cmd);\n"
                        "  return cmd.thrust_N == cmd.thrust_N ? 0 : 1; /* a number */\n}\n");
  quadsim::Scenario sc;
  sc.controller.feedforward = quadsim::Feedforward::kModel;
  auto flight = Source();
  flight.source = "quadsim";
  flight.has_controller = true;
  flight.controller = report::ControllerOptionsOf(sc);
  for (const auto& [what, in] : {std::pair<const char*, report::ExportSource>{"flight", flight}, {"result", Source()}}) {
    report::WriteTextFile((dir / "gains.h").string(), report::ExportCHeader(report::MakeExport(in)));
    const std::string cmd = "cc -std=c99 -pedantic -Wall -Wextra -Werror -I" + dir.string() + " -I" + cport + " -o " +
                            (dir / "a.out").string() + " " + (dir / "example.c").string() + " " +
                            (dir / "main.c").string() + " " + cport + "/nlpid_cascade.c -lm && " +
                            (dir / "a.out").string();
    EXPECT_EQ(std::system(cmd.c_str()), 0) << what << ":\n" << example;
  }
  std::filesystem::remove_all(dir);
}

TEST(Export, RejectsBadInput) {
  auto in = Source();
  in.params.pop_back();
  EXPECT_THROW(report::MakeExport(in), std::invalid_argument);
  in = Source();
  in.metrics_json = "{not json";
  EXPECT_THROW(report::MakeExport(in), std::invalid_argument);
  EXPECT_THROW(report::ParseExportFormat("xml", "--export"), std::invalid_argument);
  EXPECT_EQ(report::ParseExportFormat("c-header", "--export"), report::ExportFormat::kCHeader);
}

}  // namespace

namespace report {
namespace {

// A span just over three steps that straddles zero (a tuned y response from -1.2 to 1.9) once got
// a single tick at 0; every axis gets at least two labelled ticks.
TEST(NiceTicks, AtLeastTwoTicksInTheRange) {
  EXPECT_EQ(NiceTicks(-1.2, 1.9, 3), (std::vector<double>{-1, 0, 1}));
  for (double hi : {0.3, 1.0, 1.9, 3.1, 7.7, 42.0}) {
    const std::vector<double> t = NiceTicks(-hi * 0.6, hi, 3);
    EXPECT_GE(t.size(), 2u) << hi;
    for (double v : t) EXPECT_TRUE(v >= -hi * 0.6 - 1e-12 && v <= hi + 1e-12) << v;
  }
  EXPECT_EQ(NiceTicks(0, 100, 5), (std::vector<double>{0, 20, 40, 60, 80, 100}));
}

}  // namespace
}  // namespace report

namespace report {
namespace {

TEST(ParseNumberList, SubnormalsAreNumbersAndOverflowIsNamed) {
  const std::vector<double> v = ParseNumberList("1e-320, 2.5\n-0", "p.txt");
  ASSERT_EQ(v.size(), 3u);
  EXPECT_GT(v[0], 0.0);
  EXPECT_LT(v[0], 1e-300);
  EXPECT_EQ(v[1], 2.5);
  try {
    ParseNumberList("1\n1e400", "p.txt");
    FAIL() << "1e400 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "p.txt:2: '1e400' is out of the range of a double");
  }
  try {
    ParseNumberList("1 x2", "p.txt");
    FAIL() << "x2 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "p.txt:1: 'x2' is not a number");
  }
}

TEST(ParameterFile, APresetsFreeVectorIsWrittenAsItIsAndOneWithOverridesAsAll72) {
  const quadsim::TuningSpace preset = quadsim::TuningSpace::Preset("nlpid-gains");
  std::vector<double> free(preset.NumFree());
  for (size_t i = 0; i < free.size(); ++i) free[i] = 0.1 * static_cast<double>(i) + 1.0 / 3.0;
  const std::string plain = ParameterFile(preset, free);
  EXPECT_EQ(plain.substr(0, plain.find('\n')), "# tuning space nlpid-gains, 36 free parameters");
  EXPECT_EQ(ParseNumberList(plain, "plain"), free);

  // Fixing x.K31 (index 4) at zero leaves 35 free values, which the preset's name cannot place.
  quadsim::TuningSpace fixed = preset;
  fixed.Fix(4, 0.0);
  std::vector<double> fewer = free;
  fewer.erase(fewer.begin() + 4);
  const std::string text = ParameterFile(fixed, fewer);
  EXPECT_EQ(text.substr(0, text.find('\n')),
            "# tuning space nlpid-gains with the job's overrides (35 free parameters): all 72 values");
  const std::vector<double> back = ParseNumberList(text, "fixed");
  ASSERT_EQ(back.size(), 72u);
  const std::array<double, quadsim::kNumParams> full = fixed.Expand(fewer);
  for (int i = 0; i < quadsim::kNumParams; ++i) EXPECT_EQ(back[i], full[i]) << quadsim::ParamName(i);
  EXPECT_NE(text.find("0  # x.K31\n"), std::string::npos) << text;
  // The 35 free values alone would not read back through the preset's name, as quadsim reads them.
  EXPECT_THROW(quadsim::ParseParameterVector(preset, fewer), std::invalid_argument);

  // Re-fixing a fixed parameter at another value keeps the free set, yet the preset's vector would
  // fly alpha = 1: the file holds all 72 values then too, and so it does for a freed parameter.
  quadsim::TuningSpace refixed = preset;
  refixed.Fix(quadsim::ParamIndex("x.alpha1"), 1.2);
  ASSERT_EQ(refixed.FreeIndices(), preset.FreeIndices());
  const std::vector<double> alpha = ParseNumberList(ParameterFile(refixed, free), "refixed");
  ASSERT_EQ(alpha.size(), 72u);
  EXPECT_EQ(alpha[quadsim::ParamIndex("x.alpha1")], 1.2);
  quadsim::TuningSpace freed = preset;
  freed.Free(quadsim::ParamIndex("x.mu1"));
  std::vector<double> more = free;
  more.insert(more.begin() + 6, 2.5);  // x.mu1 comes after x's six gains
  const std::vector<double> mu = ParseNumberList(ParameterFile(freed, more), "freed");
  ASSERT_EQ(mu.size(), 72u);
  const std::array<double, quadsim::kNumParams> expanded = freed.Expand(more);
  EXPECT_EQ(mu, std::vector<double>(expanded.begin(), expanded.end()));
}

}  // namespace
}  // namespace report
