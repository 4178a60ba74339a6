// The dashboard's view of the DDS domain: readers of the status, progress, result, worker and
// job-spec topics, and no writer. It never publishes, so it cannot change what the service does
// (the monitor role).
#pragma once

#include <chrono>
#include <cstdint>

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
  transport::Reader<transport::JobStatusMsg> status_;
  transport::Reader<transport::ProgressMsg> progress_;
  transport::Reader<transport::JobResultMsg> result_;
  transport::Reader<transport::WorkerStatusMsg> workers_;
  transport::Reader<transport::JobSpecMsg> specs_;
  transport::WaitSet waitset_;
};

}  // namespace dashboard
