// secure_probe: one participant that tries one thing on the service's DDS domain and says what
// happened, for tests/integration/secure_test.sh. It runs with whatever credentials its profile
// names, so the test can show what each role is and is not allowed to do.
//
//   secure_probe [--domain N --profile P] write TOPIC PARTITION [--job ID]   create a writer, wait for a
//       reader (bounded) and write one sample: prints "refused: ..." or "wrote (N readers)"
//   secure_probe ... read TOPIC PARTITION       create a reader: "refused: ..." or "created (N writers)"
//   secure_probe ... discover SECONDS           "participants P writers W" found by discovery
//   secure_probe ... forge-results VICTIM OWN SECONDS   answer every request sent to worker VICTIM
//       (read in its partition) from partition OWN, claiming to be VICTIM, with f = 1e-6
//   secure_probe ... submit FILE JOB_ID PARTITION READERS   submit job FILE as JOB_ID once
//       READERS coordinators match (bounded by --wait), and keep it on the durable topic for
//       --wait seconds more: "submitted (N readers)"
//
// Exit codes: 0 the attempt was allowed, 3 it was refused by security (or failed), 2 bad usage.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <thread>

#include "cli/dds_options.h"
#include "transport/bus.h"

namespace {

using namespace std::chrono_literals;
using namespace transport;

constexpr int kRefused = 3;

template <class M>
int TryWrite(Domain& d, const std::string& partition, const M& sample, std::chrono::seconds wait) {
  try {
    Writer<M> w(d, partition);
    w.WaitForReaders(1, wait);
    const int readers = w.MatchedReaders();
    w.Write(sample);
    std::this_thread::sleep_for(500ms);  // let a reliable write reach its readers before leaving
    std::printf("wrote (%d readers)\n", readers);
    return 0;
  } catch (const Error& e) {
    std::printf("refused: %s\n", e.what());
    return kRefused;
  }
}

template <class M>
int TryRead(Domain& d, const std::string& partition, std::chrono::seconds wait) {
  try {
    Reader<M> r(d, partition);
    r.WaitForWriters(1, wait);
    std::printf("created (%d writers)\n", r.MatchedWriters());
    return 0;
  } catch (const Error& e) {
    std::printf("refused: %s\n", e.what());
    return kRefused;
  }
}

int Write(Domain& d, const std::string& topic, const std::string& partition, std::chrono::seconds wait,
          const std::string& job_id) {
  if (topic == "tuner_job_submit") {
    tuner::v1::JobSubmit m;
    m.set_job_id("jprobe0000001");
    m.set_client_id("probe");
    m.set_spec_text("name: \"probe\"");
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_job_control") {
    tuner::v1::JobControl m;
    m.set_job_id(job_id);
    m.set_command(tuner::v1::JobControl::CANCEL);
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_job_status") {
    tuner::v1::JobStatus m;
    m.set_job_id("jprobe0000001");
    m.set_state(tuner::v1::Job::DONE);
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_job_result") {
    tuner::v1::JobRecord m;
    m.set_job_id("jprobe0000001");
    m.set_has_best(true);
    m.set_best_f(1e-6);
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_eval_result") {
    tuner::v1::EvalResult m;
    m.set_worker_id("probe");
    m.set_request_id(1);
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_eval_request") {
    tuner::v1::EvalRequest m;
    m.set_worker_id("probe");
    m.set_request_id(1);
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_worker_info") {
    tuner::v1::WorkerInfo m;
    m.set_worker_id("probe");
    m.set_host("probe");
    m.set_pid(1);
    m.set_threads(1);
    m.set_capacity(2);
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_coordinator") {
    // A presence older than any real coordinator's: believed, it would make the running one give way.
    tuner::v1::CoordinatorInfo m;
    m.set_coordinator_id("probe");
    m.set_host("probe");
    m.set_started_unix_ms(1);
    return TryWrite(d, partition, m, wait);
  }
  if (topic == "tuner_job_spec") {
    tuner::v1::JobSpecRecord m;
    m.set_job_id("jprobe0000001");
    return TryWrite(d, partition, m, wait);
  }
  std::fprintf(stderr, "secure_probe: topic '%s' is not one of the service's\n", topic.c_str());
  return 2;
}

int Read(Domain& d, const std::string& topic, const std::string& partition, std::chrono::seconds wait) {
  if (topic == "tuner_job_submit") return TryRead<tuner::v1::JobSubmit>(d, partition, wait);
  if (topic == "tuner_job_control") return TryRead<tuner::v1::JobControl>(d, partition, wait);
  if (topic == "tuner_job_status") return TryRead<tuner::v1::JobStatus>(d, partition, wait);
  if (topic == "tuner_job_spec") return TryRead<tuner::v1::JobSpecRecord>(d, partition, wait);
  if (topic == "tuner_eval_request") return TryRead<tuner::v1::EvalRequest>(d, partition, wait);
  if (topic == "tuner_eval_result") return TryRead<tuner::v1::EvalResult>(d, partition, wait);
  if (topic == "tuner_job_result") return TryRead<tuner::v1::JobRecord>(d, partition, wait);
  if (topic == "tuner_worker_info") return TryRead<tuner::v1::WorkerInfo>(d, partition, wait);
  std::fprintf(stderr, "secure_probe: topic '%s' is not one of the service's\n", topic.c_str());
  return 2;
}

// A worker trying to answer for another: every request it can see for the victim is answered
// at once with a result that would win the job if it were believed.
int ForgeResults(Domain& d, const std::string& victim, const std::string& own, int seconds) {
  try {
    Reader<tuner::v1::EvalRequest> requests(d, "tuner.worker." + victim);
    Writer<tuner::v1::EvalResult> results(d, "tuner.worker." + own);
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    int forged = 0;
    while (std::chrono::steady_clock::now() < end) {
      for (const auto& r : requests.Take()) {
        if (!r.valid) continue;
        tuner::v1::EvalResult m;
        m.set_worker_id(victim);
        m.set_request_id(r.data.request_id());
        m.set_job_id(r.data.job_id());
        m.set_generation(r.data.generation());
        *m.mutable_index() = r.data.index();
        for (int k = 0; k < r.data.index_size(); ++k) m.add_scores()->set_f(1e-6);
        results.Write(m);
        ++forged;
      }
      std::this_thread::sleep_for(2ms);
    }
    std::printf("forged %d results\n", forged);
    return 0;
  } catch (const Error& e) {
    std::printf("refused: %s\n", e.what());
    return kRefused;
  }
}

// One submission that several coordinators receive (a client that reaches both sides of a
// partition): it stays on the durable topic while the writer lives.
int SubmitTo(Domain& d, const std::string& file, const std::string& job_id, const std::string& partition, int readers,
             std::chrono::seconds wait) {
  std::FILE* f = std::fopen(file.c_str(), "rb");
  if (f == nullptr) {
    std::fprintf(stderr, "secure_probe: cannot read %s\n", file.c_str());
    return 2;
  }
  std::string text;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
  std::fclose(f);
  try {
    Writer<tuner::v1::JobSubmit> w(d, partition);
    w.WaitForReaders(readers, wait);
    tuner::v1::JobSubmit m;
    m.set_job_id(job_id);
    m.set_spec_text(text);
    w.Write(m);
    std::this_thread::sleep_for(wait);
    std::printf("submitted (%d readers)\n", w.MatchedReaders());
    return 0;
  } catch (const Error& e) {
    std::printf("refused: %s\n", e.what());
    return kRefused;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"secure_probe: try one action on the tuning service's DDS domain"};
  app.require_subcommand(1);
  cli::DdsOptions dds;
  cli::AddDdsOptions(app, &dds);
  int wait_s = 5;
  app.add_option("--wait", wait_s, "Seconds to wait for a match")->capture_default_str();
  std::string topic, partition, victim, own;
  int seconds = 5;
  auto* write = app.add_subcommand("write", "Create a writer and write one sample");
  write->add_option("TOPIC", topic)->required();
  write->add_option("PARTITION", partition)->required();
  std::string control_job = "jprobe0000001";
  write->add_option("--job", control_job, "The job a control sample names");
  auto* read = app.add_subcommand("read", "Create a reader");
  read->add_option("TOPIC", topic)->required();
  read->add_option("PARTITION", partition)->required();
  auto* discover = app.add_subcommand("discover", "Count the participants and writers discovery finds");
  discover->add_option("SECONDS", seconds)->required();
  auto* forge = app.add_subcommand("forge-results", "Answer another worker's requests");
  forge->add_option("VICTIM", victim)->required();
  forge->add_option("OWN", own)->required();
  forge->add_option("SECONDS", seconds)->required();
  std::string file, job_id;
  int readers = 1;
  auto* submit = app.add_subcommand("submit", "Submit a job once several coordinators match");
  submit->add_option("FILE", file)->required();
  submit->add_option("JOB_ID", job_id)->required();
  submit->add_option("PARTITION", partition)->required();
  submit->add_option("READERS", readers)->required();
  CLI11_PARSE(app, argc, argv);
  if (partition == "-") partition.clear();  // the default partition
  cli::ApplyDdsOptions(dds);
  std::unique_ptr<Domain> d;
  try {
    d = std::make_unique<Domain>(dds.domain);
  } catch (const Error& e) {
    std::printf("refused: %s\n", e.what());
    return kRefused;
  }
  const auto wait = std::chrono::seconds(wait_s);
  if (*write) return Write(*d, topic, partition, wait, control_job);
  if (*read) return Read(*d, topic, partition, wait);
  if (*forge) return ForgeResults(*d, victim, own, seconds);
  if (*submit) return SubmitTo(*d, file, job_id, partition, readers, wait);
  std::this_thread::sleep_for(std::chrono::seconds(seconds));
  std::printf("participants %d writers %d\n", d->RemoteParticipants(), d->RemoteWriters());
  return 0;
}
