#include "dashboard/monitor.h"

#include "job.pb.h"
#include "jobspec/jobspec.h"

namespace dashboard {
namespace {
constexpr size_t kRecentResults = 20;
}  // namespace

Monitor::Monitor(uint32_t domain_id)
    : domain_(domain_id),
      status_(domain_),
      progress_(domain_),
      result_(domain_),
      workers_(domain_),
      specs_(domain_),
      waitset_(domain_) {
  for (int32_t c : {status_.condition(), progress_.condition(), result_.condition(), workers_.condition(),
                    specs_.condition()}) {
    waitset_.Attach(c);
  }
}

void Monitor::Wait(std::chrono::milliseconds timeout) { waitset_.Wait(timeout); }

bool Monitor::Drain(Model* model) {
  bool any = false;
  for (auto& r : status_.Take()) {
    if (r.valid) model->OnStatus(r.data, r.source_time_ns);
    any = true;
  }
  for (auto& r : progress_.Take()) {
    if (r.valid) model->OnProgress(r.data);
    any = true;
  }
  for (auto& r : result_.Take()) {
    if (r.valid) model->OnResult(r.data);
    any = true;
  }
  for (auto& r : workers_.Take()) {
    model->OnWorker(r.data, r.valid && r.state == transport::InstanceState::kAlive && r.data.alive());
    any = true;
  }
  for (auto& r : specs_.Take()) {
    any = true;
    // A disposed spec means the job ended; the dashboard keeps what it learned to simulate the
    // tuned controller afterwards.
    if (!r.valid || r.state != transport::InstanceState::kAlive) continue;
    try {
      model->OnSpec(r.data.job_id(), std::make_shared<const tuning::TuningJob>(jobspec::ToTuningJob(r.data.spec())));
    } catch (const std::exception&) {
      // The coordinator validated it; a spec this build cannot read only loses the response plots.
    }
  }
  // Results of jobs that ended before the dashboard came: asked for, a few at a time, for the
  // most recent ones (every five seconds, three times at most).
  const auto now = std::chrono::steady_clock::now();
  for (const std::string& id : model->RecentWithoutResult(kRecentResults)) {
    auto& [tries, last] = asked_[id];
    if (tries >= 3 || (tries > 0 && now - last < std::chrono::seconds(5))) continue;
    try {
      if (!requests_) requests_ = std::make_unique<transport::Writer<tuner::v1::ResultRequest>>(domain_);
      tuner::v1::ResultRequest m;
      m.set_job_id(id);
      m.set_client_id("dashboard");
      requests_->WriteOnce(m);
    } catch (const std::exception&) {
      // A monitor whose credentials do not allow the request just lacks those plots.
    }
    ++tries;
    last = now;
  }
  return any;
}

}  // namespace dashboard
