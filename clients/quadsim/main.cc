// quadsim: evaluate one controller parameter vector on a scenario and print its metrics.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "common/guarded.h"
#include "jobspec/jobspec.h"
#include "quadsim/evaluate.h"
#include "report/export.h"
#include "report/plots.h"
#include "report/report.h"
#include "report/stability_report.h"
#include "stability/stability.h"
#include "report/svg_plot.h"

int main(int argc, char** argv) {
  CLI::App app{"Simulate the quadcopter under the cascaded NLPID controller and score it (ITAE, "
               "energy, Table 3 metrics, stability certificate)."};
  std::string preset = "helical", scenario_file, tuning = "nlpid-gains", params_text, params_file;
  std::string trace_file, plot_file, wind, noise, feedforward;
  bool json = false;
  int trace_every = 10, reference_points = 21;
  double t_final = 0, dt = 0;
  long long noise_seed = -1;
  app.add_option("--preset", preset, "Scenario preset: helical, circular, square")
      ->capture_default_str();
  app.add_option("--scenario", scenario_file, "Scenario file (protobuf text format, tuner.v1.Scenario)");
  app.add_option("--tuning", tuning, "Tuning space whose free vector --params gives: nlpid-gains, "
                                     "nlpid-full, pid (72 values are always accepted)")
      ->capture_default_str();
  app.add_option("--params", params_text, "Parameter values, comma or space separated");
  app.add_option("--params-file", params_file, "File of parameter values ('#' starts a comment)");
  app.add_option("--wind", wind, "Add a wind preset: paper (1 N pulses at 30 s and 80 s)");
  app.add_option("--noise", noise, "Add a noise preset: paper");
  app.add_option("--noise-seed", noise_seed, "Seed of the measurement noise");
  app.add_option("--feedforward", feedforward,
                 "Controller feed-forward: reference (eq. 31, the default) or model (also drag, tilt and yaw rates)");
  // The rotors' and the firmware's dynamics (docs/model.md "Sensors and firmware"); a scenario file
  // gives them too.
  double motor_tau_up = 0, motor_tau_down = 0, estimator_cutoff = 0, rate_cutoff = 0, d_cutoff = 0;
  unsigned delay_periods = 0, control_divider = 1;
  app.add_option("--motor-tau-up", motor_tau_up, "Rotor time constant while speeding up [s]");
  app.add_option("--motor-tau-down", motor_tau_down, "Rotor time constant while slowing down [s]");
  app.add_option("--control-divider", control_divider, "Run the controller every N integration steps");
  app.add_option("--delay-periods", delay_periods, "Measurement delay in control periods");
  app.add_option("--estimator-cutoff", estimator_cutoff, "Estimator low-pass cut-off on position, velocity, attitude [Hz]");
  app.add_option("--rate-cutoff", rate_cutoff, "Gyro low-pass cut-off on the body rates [Hz]");
  app.add_option("--d-cutoff", d_cutoff, "D-term low-pass cut-off [Hz]");
  app.add_option("--t-final", t_final, "Override t_f [s]");
  app.add_option("--dt", dt, "Override the integration step [s]");
  app.add_flag("--json", json, "Print the result as JSON");
  app.add_option("--trace", trace_file, "Write the time series to this CSV file");
  app.add_option("--plot", plot_file, "Write reference and response over time as an SVG picture");
  app.add_option("--trace-every", trace_every, "Keep every N-th step in the trace")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--stability-points", reference_points,
                 "Frozen points along the reference at which the closed loop is linearised, besides hover")
      ->capture_default_str()->check(CLI::Range(0, 10000));
  // Exports and engineering plots.
  std::string export_format, export_out, plot_path, plot_errors, plot_inputs;
  app.add_option("--export", export_format, "Print the parameters and metrics as json, yaml or c-header")
      ->check(CLI::IsMember({"json", "yaml", "c-header"}));
  app.add_option("--export-out", export_out, "With --export: write to this file instead of stdout");
  app.add_option("--plot-path", plot_path, "Write the 3-D path and its projections against the reference (SVG)");
  app.add_option("--plot-errors", plot_errors, "Write the per-axis tracking error with the settling band (SVG)");
  app.add_option("--plot-inputs", plot_inputs, "Write thrust, torques and rotor speeds with their limits (SVG)");
  app.set_version_flag("--version", "nlpid-tuner " TUNER_VERSION);
  CLI11_PARSE(app, argc, argv);
  const bool extra_plots = !plot_path.empty() || !plot_errors.empty() || !plot_inputs.empty();

  return common::Guarded("quadsim", [&] {
    tuner::v1::Scenario pb;
    if (!scenario_file.empty()) {
      pb = jobspec::ParseScenarioText(jobspec::ReadFile(scenario_file), scenario_file);
    } else {
      pb.mutable_trajectory()->set_preset(preset);
    }
    if (!wind.empty()) pb.set_wind_preset(wind);
    if (!noise.empty()) pb.mutable_noise()->set_preset(noise);
    if (noise_seed >= 0) pb.mutable_noise()->set_seed(static_cast<uint64_t>(noise_seed));
    // Given is given: --dt 0 is refused by the scenario's validation, not ignored.
    if (app.count("--t-final") > 0) pb.set_t_final_s(t_final);
    if (app.count("--dt") > 0) pb.set_dt_s(dt);
    if (!feedforward.empty()) pb.mutable_controller()->set_feedforward(feedforward);
    if (app.count("--motor-tau-up") > 0) pb.mutable_plant()->set_motor_tau_up_s(motor_tau_up);
    if (app.count("--motor-tau-down") > 0) pb.mutable_plant()->set_motor_tau_down_s(motor_tau_down);
    auto* ctl = pb.mutable_controller();
    if (app.count("--control-divider") > 0) ctl->set_control_divider(control_divider);
    if (app.count("--delay-periods") > 0) ctl->set_delay_periods(delay_periods);
    if (app.count("--estimator-cutoff") > 0) ctl->set_estimator_cutoff_hz(estimator_cutoff);
    if (app.count("--rate-cutoff") > 0) ctl->set_rate_cutoff_hz(rate_cutoff);
    if (app.count("--d-cutoff") > 0) ctl->set_d_cutoff_hz(d_cutoff);
    const quadsim::Scenario scenario = jobspec::ToScenario(pb, "scenario");

    if (params_text.empty() == params_file.empty()) {
      throw std::invalid_argument("give the parameters with exactly one of --params and --params-file");
    }
    const std::vector<double> values =
        params_file.empty() ? report::ParseNumberList(params_text, "--params")
                            : report::ParseNumberList(jobspec::ReadFile(params_file), params_file);
    const quadsim::TuningSpace space = quadsim::TuningSpace::Preset(tuning);
    const quadsim::Params params = quadsim::ParseParameterVector(space, values);

    const auto prepared = quadsim::Prepare(scenario);
    const auto t0 = std::chrono::steady_clock::now();
    const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*prepared, params, !trace_file.empty() || !plot_file.empty() || extra_plots);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    stability::LinearOptions lin;
    lin.reference_points = reference_points;
    lin.margins = true;
    const stability::StabilityReport stab = stability::Analyze(scenario, params, lin);
    if (!trace_file.empty()) report::WriteTraceCsv(trace_file, r.trace, trace_every, scenario.plant.NumRotors());
    if (!plot_file.empty()) report::WriteTextFile(plot_file, report::TrajectorySvg(r.trace, scenario.name));
    if (extra_plots) {
      std::vector<quadsim::TraceRow> thin;
      for (size_t k = 0; k < r.trace.size(); k += static_cast<size_t>(trace_every)) thin.push_back(r.trace[k]);
      if (!plot_path.empty()) report::WriteTextFile(plot_path, report::PathSvg(thin, scenario.name));
      if (!plot_errors.empty()) report::WriteTextFile(plot_errors, report::TrackingErrorSvg(thin, r.steps, scenario.name));
      if (!plot_inputs.empty()) {
        report::WriteTextFile(plot_inputs, report::ControlInputsSvg(thin, scenario.plant, scenario.name));
      }
    }
    if (!export_format.empty()) {
      const report::ExportSource in = report::FlightExportSource(scenario, space, params, r);
      const auto format = report::ParseExportFormat(export_format, "--export");
      report::PrintOrWrite(report::RenderExport(report::MakeExport(in), format), export_out, export_format + " export");
      return r.metrics.status == quadsim::SimStatus::kOk ? 0 : 3;
    }
    if (json) {
      std::cout << report::FlightJson(scenario, r, stab) << "\n";
    } else {
      std::printf("scenario %s: t_f = %g s, dt = %g s, %d steps (%.1f ms)\n\n", scenario.name.c_str(),
                  scenario.t_final_s, scenario.dt_s, scenario.NumSteps(), ms);
      std::cout << report::FlownText(scenario) << report::DetailedTable(r) << "\n" << report::StabilityTable(stab);
      if (!trace_file.empty()) std::printf("\ntrace written to %s\n", trace_file.c_str());
      if (!plot_file.empty()) std::printf("plot written to %s\n", plot_file.c_str());
    }
    return r.metrics.status == quadsim::SimStatus::kOk ? 0 : 3;
  });
}
