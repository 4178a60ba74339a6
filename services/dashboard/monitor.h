// The dashboard's view of the DDS domain: readers of the status, progress, result, worker and
// job-spec topics. Its only writer asks the coordinator to send again the results of recently
// finished jobs (tuner_result_request), which changes nothing the service does (the monitor role).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "dashboard/model.h"
#include "transport/bus.h"

namespace dashboard {

class Monitor {
 public:
  explicit Monitor(uint32_t domain_id);
  // Waits at most `timeout` for data to arrive.
  void Wait(std::chrono::milliseconds timeout);
  // Folds everything that arrived into `model`; returns whether anything did.
  bool Drain(Model* model);

 private:
  transport::Domain domain_;
  transport::Reader<tuner::v1::JobStatus> status_;
  transport::Reader<tuner::v1::Progress> progress_;
  transport::Reader<tuner::v1::JobRecord> result_;
  transport::Reader<tuner::v1::WorkerStatus> workers_;
  transport::Reader<tuner::v1::JobSpecRecord> specs_;
  transport::WaitSet waitset_;
  std::unique_ptr<transport::Writer<tuner::v1::ResultRequest>> requests_;
  std::map<std::string, std::pair<int, std::chrono::steady_clock::time_point>> asked_;  // tries, last
};

}  // namespace dashboard
