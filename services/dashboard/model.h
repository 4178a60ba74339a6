// What the dashboard knows about the service, built from the messages it reads; no DDS here, so
// the model is tested with plain values. Everything is rendered as JSON for the web page.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "transport/messages.h"
#include "tuning/tuning_problem.h"

namespace dashboard {

struct GenerationPoint {
  uint32_t generation = 0;
  double best_f = 0, mean_f = 0;
  uint32_t infeasible = 0;
  // The lowest f so far among feasible and infeasible candidates; NaN: none (GenerationRecord).
  double best_feasible_f = NAN, best_infeasible_f = NAN;
  static GenerationPoint Of(const tuner::v1::GenerationRecord& g);
};

struct JobView {
  tuner::v1::JobStatus status;
  int64_t first_status_ns = 0, last_status_ns = 0, end_status_ns = 0;
  transport::JobState first_state = tuner::v1::Job::QUEUED;
  double first_elapsed_s = 0;  // elapsed_s of the first status seen
  std::optional<tuner::v1::Progress> progress;
  std::map<uint32_t, GenerationPoint> history;
  std::optional<tuner::v1::JobRecord> result;
  std::shared_ptr<const tuning::TuningJob> job;  // known while the coordinator publishes the spec
};

class Model {
 public:
  void OnStatus(const tuner::v1::JobStatus& m, int64_t source_time_ns);
  void OnProgress(const tuner::v1::Progress& m);
  void OnResult(const tuner::v1::JobRecord& m);
  void OnSpec(const std::string& job_id, std::shared_ptr<const tuning::TuningJob> job);
  void OnWorker(const tuner::v1::WorkerStatus& m, bool alive);

  // Every job and worker, as the page's state object (docs/interface.md).
  std::string StateJson(int64_t now_ns) const;
  const JobView* Job(const std::string& id) const;
  // The `n` most recently finished jobs (done, cancelled or failed) whose result has not arrived:
  // the monitor asks the coordinator to send them again.
  std::vector<std::string> RecentWithoutResult(size_t n) const;
  // Bumped on every change; the server pushes a new state when it moves.
  uint64_t version() const { return version_; }

 private:
  std::map<std::string, JobView> jobs_;
  std::map<std::string, tuner::v1::WorkerStatus> workers_;
  uint64_t version_ = 0;
};

}  // namespace dashboard
