// A tuned controller in the forms a flight-controller engineer takes away: JSON and YAML rendered
// from the tuner.v1.ControllerExport schema (idl/export.proto), and a C header with the 72
// parameters of the NLPID cascade named by channel and term.
#pragma once

#include <string>
#include <vector>

#include "export.pb.h"
#include "quadsim/evaluate.h"
#include "quadsim/tuning_space.h"

namespace report {

enum class ExportFormat { kJson, kYaml, kCHeader };

// "json", "yaml" or "c-header"; throws std::invalid_argument naming `field` and the value.
ExportFormat ParseExportFormat(const std::string& text, const std::string& field);

struct ExportSource {
  std::string source;  // "tunectl" or "quadsim"
  std::string job_id, name, tuning_preset;
  double best_f = 0;
  unsigned long long evaluations = 0;
  std::vector<double> params;           // all 72, channel-major
  std::vector<std::string> free_names;  // which of them were tuned ("x.K11", ...)
  std::string metrics_json;             // the result's metrics (JSON), may be empty
  // The cascade's options and model constants, when known (a scenario flown, a result that
  // recorded them); otherwise an export states the defaults.
  bool has_controller = false;
  tuner::v1::ExportedControllerOptions controller;
};

// The cascade's options and the model constants it uses, of one scenario.
tuner::v1::ExportedControllerOptions ControllerOptionsOf(const quadsim::Scenario& scenario);

// What quadsim exports of one flight: the parameters flown, the scenario's controller options and
// the flight's metrics (as one scenario of a job result's metrics).
ExportSource FlightExportSource(const quadsim::Scenario& scenario, const quadsim::TuningSpace& space,
                                const quadsim::Params& params, const quadsim::DetailedResult& r);

// Throws std::invalid_argument when `params` does not hold 72 values or metrics_json is not JSON.
tuner::v1::ControllerExport MakeExport(const ExportSource& in);

std::string ExportJson(const tuner::v1::ControllerExport& e);
std::string ExportYaml(const tuner::v1::ControllerExport& e);
// A self-contained C89 header: one #define per parameter (NLPID_X_K11 ...), a per-channel struct
// type with an initializer macro in the cascade's order, the controller options and model
// constants (the defaults, said so, when the export does not know them) with an initializer of
// the C port's nlpid_cascade_config, and the layout in a comment. It defines no object, so any
// number of files may include it.
std::string ExportCHeader(const tuner::v1::ControllerExport& e);
std::string RenderExport(const tuner::v1::ControllerExport& e, ExportFormat format);

}  // namespace report
