#include "service/client.h"

#include <pwd.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <random>
#include <stdexcept>

#include "common/job_state.h"
#include "common/strings.h"

namespace service {

using Clock = std::chrono::steady_clock;
using transport::Role;

namespace {
std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

std::string LoginName() {
  if (const passwd* pw = getpwuid(getuid()); pw != nullptr && pw->pw_name != nullptr) return pw->pw_name;
  const std::string user = Env("USER");
  return user.empty() ? "user" : user;
}

// A client reads its own jobs in its partition; admins and monitors read every job in the
// default partition.
std::string ReadPartition(const transport::Tenant& t) {
  return t.role == Role::kClient ? transport::TenantPartition(t) : "";
}
// Where its submissions, cancels and result requests go (a monitor only asks for results).
std::string WritePartition(const transport::Tenant& t) {
  return t.role == Role::kMonitor ? "" : transport::TenantPartition(t);
}
}  // namespace

transport::Tenant DefaultIdentity() {
  transport::Tenant t;
  t.name = Env("TUNER_IDENTITY");
  std::string role = Env("TUNER_ROLE"), from = "TUNER_ROLE";
  if (role.empty() && (!t.name.empty() || !Env("TUNER_OWN_DIR").empty())) {
    // The same folder as the secure profile's (deploy/cyclonedds-secure.xml).
    std::string dir = Env("TUNER_OWN_DIR");
    if (dir.empty()) {
      const std::string secure = Env("TUNER_SECURE_DIR");
      dir = (secure.empty() ? std::string("/etc/tuner/secure") : secure) + "/" + t.name;
    }
    std::ifstream in(dir + "/role");
    if (in >> role) from = dir + "/role";
  }
  if (t.name.empty()) t.name = LoginName();
  common::RequirePlainName("TUNER_IDENTITY", t.name);
  if (!role.empty()) {
    const std::optional<Role> r = transport::RoleFromName(role);
    if (!r) {
      throw std::invalid_argument(from + " '" + role + "': tunectl runs as client, admin or monitor (identity " +
                                  t.name + ")");
    }
    t.role = *r;
  }
  return t;
}

Client::Client(uint32_t domain_id, transport::Tenant identity)
    : identity_(std::move(identity)),
      domain_(domain_id),
      status_(domain_, ReadPartition(identity_)),
      progress_(domain_, ReadPartition(identity_)),
      result_(domain_, ReadPartition(identity_)),
      worker_status_(domain_),
      waitset_(domain_) {
  if (identity_.name.empty()) throw std::invalid_argument("client identity: the name is empty");
  common::RequirePlainName("client identity", identity_.name);
  waitset_.Attach(status_.condition());
  waitset_.Attach(progress_.condition());
  waitset_.Attach(result_.condition());
  waitset_.Attach(worker_status_.condition());
}

std::string Client::Submit(const std::string& spec_text) {
  if (identity_.role == Role::kMonitor) {
    throw std::invalid_argument("identity " + identity_.name + " is a monitor, which cannot submit jobs");
  }
  std::random_device rd;
  char buf[64];
  std::snprintf(buf, sizeof buf, "j%08x%04x", static_cast<unsigned>(rd()), (++counter_) & 0xffff);
  tuner::v1::JobSubmit m;
  m.set_job_id(buf);
  m.set_client_id(identity_.name);
  m.set_spec_text(spec_text);
  // The submission is durable for as long as this client lives; wait for the coordinator to
  // match so the first write is not lost in discovery (with DDS Security a new writer matches
  // only after its keys have been exchanged).
  if (!submit_) submit_ = std::make_unique<transport::Writer<tuner::v1::JobSubmit>>(domain_, WritePartition(identity_));
  submit_->WaitForReaders(1, std::chrono::seconds(10));
  submit_->Write(m);
  submitted_.insert(m.job_id());
  return m.job_id();
}

void Client::Cancel(const std::string& job_id) {
  if (identity_.role == Role::kMonitor) {
    throw std::invalid_argument("identity " + identity_.name + " is a monitor, which cannot cancel jobs");
  }
  if (!control_) control_ = std::make_unique<transport::Writer<tuner::v1::JobControl>>(domain_, WritePartition(identity_));
  control_->WaitForReaders(1, std::chrono::seconds(10));
  tuner::v1::JobControl m;
  m.set_job_id(job_id);
  m.set_command(tuner::v1::JobControl::CANCEL);
  control_->Write(m);
}

void Client::RequestResult(const std::string& job_id) {
  const auto now = Clock::now();
  auto [it, fresh] = requested_.try_emplace(job_id, now);
  if (!fresh && now - it->second < std::chrono::seconds(2)) return;
  it->second = now;
  MakeResultRequestWriter();
  tuner::v1::ResultRequest m;
  m.set_job_id(job_id);
  m.set_client_id(identity_.name);
  result_request_->WriteOnce(m);
}

void Client::MakeResultRequestWriter() {
  if (result_request_) return;
  result_request_ = std::make_unique<transport::Writer<tuner::v1::ResultRequest>>(domain_, WritePartition(identity_));
  // The topic is volatile: a request written before the coordinator's reader matched is lost
  // (and asked again two seconds later).
  result_request_->WaitForReaders(1, std::chrono::seconds(5));
}

std::optional<tuner::v1::JobRecord> Client::FetchResult(const std::string& job_id,
                                                           std::chrono::milliseconds timeout) {
  WaitUntil(
      [&] {
        auto s = Status(job_id);
        if (Result(job_id) || (s && !common::EndsWithResult(s->state()))) {
          return true;
        }
        RequestResult(job_id);
        return false;
      },
      timeout);
  return Result(job_id);
}

bool Client::Connect(std::chrono::milliseconds timeout) {
  // The worker statuses' writer, in the default partition every role reads, is the coordinator.
  if (!worker_status_.WaitForWriters(1, timeout)) return false;
  const auto end = Clock::now() + timeout;
  auto left = [&] { return std::max(std::chrono::milliseconds(1), std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now())); };
  if (identity_.role == Role::kClient) {
    // A client's partition has the coordinator's writers once the coordinator knows the client
    // (from its store, or now, from this request for no job). The request is volatile: it is sent
    // again every half second until the three writers have matched.
    MakeResultRequestWriter();
    tuner::v1::ResultRequest hello;
    hello.set_client_id(identity_.name);
    while (Clock::now() < end) {
      result_request_->WriteOnce(hello);
      if (status_.WaitForWriters(1, std::min(left(), std::chrono::milliseconds(500))) &&
          result_.WaitForWriters(1, std::min(left(), std::chrono::milliseconds(500))) &&
          progress_.WaitForWriters(1, std::min(left(), std::chrono::milliseconds(500)))) {
        break;
      }
    }
  }
  status_.WaitForWriters(1, left());
  result_.WaitForWriters(1, left());
  progress_.WaitForWriters(1, left());
  status_.WaitForHistory(left());
  // Matching precedes the delivery of the durable history by a reliable-protocol round or two;
  // collect until nothing new has arrived for a while.
  const auto settle = std::chrono::milliseconds(300);
  auto quiet_since = Clock::now();
  size_t seen = 0;
  while (Clock::now() < end) {
    Poll(std::chrono::milliseconds(50));
    const size_t now_seen = statuses_.size() + results_.size() + workers_.size() + progress_map_.size();
    if (now_seen != seen) {
      seen = now_seen;
      quiet_since = Clock::now();
    } else if (Clock::now() - quiet_since >= settle) {
      break;
    }
  }
  return true;
}

void Client::Poll(std::chrono::milliseconds timeout) {
  if (timeout.count() > 0) waitset_.Wait(timeout);
  bool status_writer_gone = false;
  for (auto& r : status_.Take()) {
    if (r.valid) {
      // The coordinator has stored a job it publishes a status of: its submission is no longer
      // needed on the durable topic (which would otherwise hold every job this client submitted).
      if (submit_ && submitted_.erase(r.data.job_id()) > 0) {
        try {
          tuner::v1::JobSubmit key;
          key.set_job_id(r.data.job_id());
          submit_->Unregister(key);
        } catch (const std::exception&) {
          // Kept on the topic: the coordinator drops a repeat by id.
        }
      }
      statuses_[r.data.job_id()] = r.data;
      had_coordinator_ = true;
      coordinator_lost_ = false;
    } else if (r.state == transport::InstanceState::kNoWriters) {
      // The coordinator lets go of the statuses of old finished jobs; only the loss of an
      // unfinished job's writer says that the coordinator is gone.
      auto it = statuses_.find(r.data.job_id());
      if (it == statuses_.end() || !common::IsTerminal(it->second.state())) status_writer_gone = true;
    }
  }
  // The statuses' writer is the coordinator: once it had been seen, losing it (its lease ran out
  // in Discovery/LeaseDuration, or it stopped) is what a watching user must be told.
  if (had_coordinator_ && !coordinator_lost_ && (status_writer_gone || status_.MatchedWriters() == 0)) {
    coordinator_lost_ = true;
    for (auto& [id, st] : statuses_) {
      if (common::IsTerminal(st.state())) continue;
      st.set_state(tuner::v1::Job::COORDINATOR_LOST);
      st.set_message("no contact with the coordinator; waiting for it to come back");
    }
  }
  for (auto& r : progress_.Take()) {
    if (r.valid) progress_map_[r.data.job_id()] = r.data;
  }
  for (auto& r : result_.Take()) {
    if (r.valid) results_[r.data.job_id()] = r.data;
  }
  for (auto& r : worker_status_.Take()) {
    if (r.valid && r.state == transport::InstanceState::kAlive && r.data.alive()) {
      workers_[r.data.worker_id()] = r.data;
    } else {
      workers_.erase(r.data.worker_id());
    }
  }
}

bool Client::WaitUntil(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  for (;;) {
    if (done()) return true;
    const auto now = Clock::now();
    if (now >= end) return false;
    Poll(std::min(std::chrono::duration_cast<std::chrono::milliseconds>(end - now), std::chrono::milliseconds(100)));
  }
}

namespace {
template <class M>
std::optional<M> Find(const std::map<std::string, M>& m, const std::string& job_id) {
  auto it = m.find(job_id);
  return it == m.end() ? std::nullopt : std::optional<M>(it->second);
}
}  // namespace

std::optional<tuner::v1::JobStatus> Client::Status(const std::string& id) const { return Find(statuses_, id); }
std::optional<tuner::v1::Progress> Client::Progress(const std::string& id) const { return Find(progress_map_, id); }
std::optional<tuner::v1::JobRecord> Client::Result(const std::string& id) const { return Find(results_, id); }

std::optional<tuner::v1::JobStatus> Client::WaitForEnd(const std::string& job_id, std::chrono::milliseconds timeout,
                                                          const std::function<void()>& on_poll) {
  WaitUntil(
      [&] {
        if (on_poll) on_poll();
        auto s = Status(job_id);
        if (!s || !common::IsTerminal(s->state())) return false;
        // A finished job's result follows its final status; a rejected or abandoned one has none. A job that
        // ended before this client came has its result sent again on request.
        if (!common::EndsWithResult(s->state()) || Result(job_id)) return true;
        const auto seen = ended_without_result_.try_emplace(job_id, Clock::now()).first->second;
        if (Clock::now() - seen >= std::chrono::seconds(1)) RequestResult(job_id);
        return false;
      },
      timeout);
  return Status(job_id);
}

}  // namespace service
