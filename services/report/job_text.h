// What a client shows of the service's records (idl/service.proto): JSON from the schema, the
// status and worker tables, a finished job's result and the comparison of two, and the files
// written beside a result (parameters for quadsim, the convergence curve, the export).
#pragma once

#include <google/protobuf/message.h>
#include <google/protobuf/struct.pb.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "export.pb.h"
#include "service.pb.h"

namespace report {

// A record as JSON, from its schema: field names as there, every field shown.
std::string RecordJson(const google::protobuf::Message& m);
template <class Records>
std::string RecordsJson(const Records& records) {
  std::string out = "[";
  for (const auto& r : records) {
    if (out.size() > 1) out += ',';
    out += RecordJson(r);
  }
  return out + "]";
}

// "YYYY-MM-DD HH:MM:SS" in local time; "-" for 0 (not yet).
std::string LocalTime(int64_t unix_ms);
// "m:ss", or "h:mm:ss" from an hour on.
std::string ClockDuration(double seconds);

// A running job's progress line, most important part first (a narrow terminal drops the last
// ones): generation, evaluations (of `total_evals` when known, else 0), wall time, workers, the
// state unless running, best f and the time left once a generation is done.
struct ProgressLine {
  double fraction = 0;  // of the generations
  std::vector<std::string> parts;
};
ProgressLine ProgressLineOf(const tuner::v1::JobStatus& status, const tuner::v1::Progress* progress, double wall_s,
                            size_t workers, uint64_t total_evals);

std::string StatusTable(const std::vector<tuner::v1::JobStatus>& statuses);
std::string WorkerTable(const std::vector<tuner::v1::WorkerStatus>& workers);

// A job's result as text: how it ended, its evaluations and failures, the best free parameters
// three to a line, and the metrics table the coordinator rendered.
// Led by the verdict (VerdictLine) when the result has one.
std::string ResultText(const tuner::v1::JobRecord& r);
// One line: FEASIBLE or NOT FEASIBLE, then each limit with its value, comparison and bound (and
// where the worst value is), the violated ones first, the binding ones marked.
std::string VerdictLine(const tuner::v1::Verdict& v);
// All 72 parameters, one per line with its name, in the form `quadsim --params-file` reads.
std::string ParamsFileText(const tuner::v1::JobRecord& r);
// The best-so-far and generation-mean curves over the generations (SVG, log scale).
std::string ConvergenceSvg(const tuner::v1::JobRecord& r);
tuner::v1::ControllerExport ExportOf(const tuner::v1::JobRecord& r, const std::string& source);

// What `tunectl result` (and `run`, `submit --wait`) gives of a result besides the text: files
// (an empty path is not written) and the form of what it prints.
struct ResultOutputs {
  std::string params_out, plot;  // the parameters for quadsim --params-file; the convergence SVG
  std::string export_format;     // json, yaml or c-header: print (or write) the export instead
  std::string export_out;        // with export_format: the file instead of stdout
  bool json = false;             // the record as JSON instead of the text
};
// Writes the files asked for and returns what goes to stdout: the export (unless export_out takes
// it, which stderr then says), the record as JSON, or the text, followed (when the job has a best
// candidate) by a line naming each file written. Throws std::invalid_argument naming a file that
// cannot be written or an unknown export format.
std::string WriteResult(const tuner::v1::JobRecord& r, const ResultOutputs& o);

// One scenario of a result's metrics: f and the ITAE and RMS error per axis (NaN where absent).
struct ScenarioSummary {
  std::string name;
  double f = NAN, itae[3] = {NAN, NAN, NAN}, rms[3] = {NAN, NAN, NAN};
};
std::vector<ScenarioSummary> ScenarioSummaries(const google::protobuf::ListValue& metrics);
// Two results side by side: the run, every scenario's figures, and the parameters that differ.
std::string ComparisonText(const tuner::v1::JobRecord& a, const tuner::v1::JobRecord& b);

}  // namespace report
