// tunectl: the command-line client of the tuning service, one function per subcommand.
#include <CLI/CLI.hpp>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <random>
#include <thread>

#include "cli/dds_options.h"
#include "cli/local_system.h"
#include "cli/terminal_progress.h"
#include "common/guarded.h"
#include "common/job_state.h"
#include "jobspec/jobspec.h"
#include "report/job_text.h"
#include "report/report.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;
using tuner::v1::Job;

// Exit codes (docs/interface.md): the same meaning in every subcommand.
constexpr int kExitOk = 0;           // the command did what was asked (a job: it ended done)
constexpr int kExitJobNotDone = 1;   // the job failed, was cancelled, has no result yet, or time ran out
constexpr int kExitUsage = 2;        // bad command line, job file or job id; a rejected job
static_assert(kExitUsage == 2, "common::Guarded exits with 2 for a bad argument");
constexpr int kExitNoService = 3;    // no coordinator answered on the domain
constexpr int kExitInterrupted = 130;  // Ctrl-C

volatile std::sig_atomic_t g_interrupted = 0;
void OnInterrupt(int) { g_interrupted = 1; }

// Every option of every subcommand; each subcommand reads its own.
struct Options {
  cli::DdsOptions dds;
  bool domain_given = false;  // --domain on the command line
  std::chrono::seconds timeout{10};
  std::string file, job_id, state_filter, name_filter, resume_id, start_file;
  report::ResultOutputs result;  // the files and form of a result
  std::vector<std::string> compare_ids;
  bool wait = false, json = false, quiet = false;
  cli::LocalSystemOptions local;  // run's processes
  double wait_limit_s = 86400;
  std::string argv0;
  std::string as, role;  // --as and --role: who this client is (else service::DefaultIdentity)
};

// A live progress line until the job ends (or Ctrl-C); returns its final status. `total_evals`
// is 0 when the job's size is not known here.
std::optional<tuner::v1::JobStatus> Watch(service::Client& c, const std::string& id, bool quiet,
                                          std::chrono::milliseconds timeout, uint64_t total_evals) {
  cli::TerminalProgress bar = cli::TerminalProgress::ForStderr(10);
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<double> offset;
  auto draw = [&] {
    if (quiet) return;
    const double watched = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto st = c.Status(id);
    // The job's own running time, not the time since this watch began: the first status that
    // gives it sets the offset, and the clock runs on from there between statuses (a finished
    // job's is its final time).
    if (st && st->elapsed_s() > 0 && (!offset || common::IsTerminal(st->state()))) offset = st->elapsed_s() - watched;
    const double wall = watched + offset.value_or(0);
    auto p = c.Progress(id);
    if (!st) {
      bar.Update(0, "job " + id + ": waiting for the coordinator");
      return;
    }
    const report::ProgressLine line =
        report::ProgressLineOf(*st, p ? &*p : nullptr, wall, c.Workers().size(), total_evals);
    bar.Update(line.fraction, line.parts, common::JobStateName(st->state()));
  };
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  // Short waits so that Ctrl-C is noticed within a fraction of a second.
  while (!g_interrupted && std::chrono::steady_clock::now() < deadline) {
    const auto end = c.WaitForEnd(id, 250ms, draw);
    if (end && common::IsTerminal(end->state()) && (!common::EndsWithResult(end->state()) || c.Result(id).has_value())) {
      break;
    }
  }
  if (!quiet) {
    if (!g_interrupted) draw();
    bar.Finish();
  }
  return c.Status(id);
}

// Evaluations a job file asks for: the initial population and one population per generation.
uint64_t TotalEvaluations(const std::string& file) {
  try {
    const auto job = jobspec::ToTuningJob(jobspec::ParseJobText(jobspec::ReadFile(file), file));
    return static_cast<uint64_t>(job.optimizer.population) * static_cast<uint64_t>(job.optimizer.generations);
  } catch (const std::exception&) {
    return 0;
  }
}

// Connects to the coordinator of the options' domain; nullptr (and a line on stderr) when none
// answers.
std::unique_ptr<service::Client> Connect(const Options& o, std::chrono::milliseconds timeout) {
  cli::ApplyDdsOptions(o.dds);
  transport::Tenant me = service::DefaultIdentity();
  if (!o.as.empty()) me.name = o.as;
  if (!o.role.empty()) me.role = *transport::RoleFromName(o.role);  // checked by the option
  auto client = std::make_unique<service::Client>(o.dds.domain, me);
  if (!client->Connect(timeout)) {
    std::fprintf(stderr, "tunectl: no coordinator answered on DDS domain %u\n", o.dds.domain);
    return nullptr;
  }
  return client;
}

// A finished job's result. A finished one's result is published for a while after it ends;
// later (and for jobs too old to be listed) the coordinator reads it from its store when asked.
// An unfinished job has none (nullopt, with a line on stderr); an unknown one is a usage error.
std::optional<tuner::v1::JobRecord> Fetch(service::Client& client, const std::string& id) {
  auto r = client.FetchResult(id, 5s);
  if (!r) {
    auto s = client.Status(id);
    if (!s) throw std::invalid_argument("job '" + id + "' is unknown");
    // "running, generation 12/40" rather than an empty message in parentheses.
    std::string where = common::JobStateName(s->state());
    if (s->generations() > 0) where += ", generation " + std::to_string(s->generation()) + "/" + std::to_string(s->generations());
    if (!s->message().empty()) where += ": " + s->message();
    std::fprintf(stderr, "job %s has no result yet (%s)\n", id.c_str(), where.c_str());
  }
  return r;
}

void CatchInterrupts() {
  struct sigaction sa {};
  sa.sa_handler = OnInterrupt;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// Submits the job file (or finds --resume's job), shows its progress until it ends and prints its
// result. `sys` is the local system of `run`, or nullptr for `submit --wait`.
int SubmitAndFollow(service::Client& client, const Options& o, cli::LocalSystem* sys) {
  std::string id = o.resume_id;
  if (id.empty()) {
    std::string text = jobspec::ReadFile(o.file);
    if (!o.start_file.empty()) {
      text = jobspec::WithStart(text, o.file,
                                report::ParseNumberList(jobspec::ReadFile(o.start_file), o.start_file));
    }
    // Catch what a local check can: the coordinator validates again and decides, with its own
    // limits on cost (which it may have raised), so only the structure is checked here.
    jobspec::ToTuningJob(jobspec::ParseJobText(text, o.file), jobspec::JobLimits::ForWorker(UINT64_MAX));
    id = client.Submit(text);
  }
  if (!client.WaitUntil([&] { return client.Status(id).has_value(); }, o.timeout)) {
    throw std::runtime_error(o.resume_id.empty() ? "the coordinator did not acknowledge job " + id
                                                 : "job '" + id + "' is not in " + sys->store_path());
  }
  if (sys == nullptr && !o.wait) {
    std::printf("%s\n", id.c_str());
    return kExitOk;
  }
  std::fprintf(stderr, "job %s %s\n", id.c_str(), o.resume_id.empty() ? "submitted" : "found in the store");
  const uint64_t total = o.file.empty() ? 0 : TotalEvaluations(o.file);
  const auto end =
      Watch(client, id, o.quiet, std::chrono::milliseconds(static_cast<long long>(o.wait_limit_s * 1000)), total);
  if (g_interrupted && !(end && common::IsTerminal(end->state()))) {
    if (sys != nullptr) {
      sys->Stop();
      std::fprintf(stderr,
                   "\ninterrupted: job %s (generation %u of %u) is stored in %s\n"
                   "resume it with:\n  %s run --resume %s --store %s --workers %d\n",
                   id.c_str(), end ? end->generation() : 0, end ? end->generations() : 0, sys->store_path().c_str(),
                   o.argv0.c_str(), id.c_str(), sys->store_path().c_str(), std::max(1, o.local.workers));
    } else {
      std::fprintf(stderr, "\ninterrupted: job %s goes on; follow it with:\n  %s watch %s --domain %u\n", id.c_str(),
                   o.argv0.c_str(), id.c_str(), o.dds.domain);
    }
    return kExitInterrupted;
  }
  int rc = kExitOk;
  if (!end || !common::IsTerminal(end->state())) {
    std::fprintf(stderr, "job %s did not finish in time\n", id.c_str());
    rc = kExitJobNotDone;
  } else if (end->state() == Job::REJECTED) {
    std::fprintf(stderr, "job %s rejected: %s\n", id.c_str(), end->message().c_str());
    rc = kExitUsage;
  } else if (end->state() == Job::ABANDONED) {
    std::fprintf(stderr, "job %s abandoned: %s\n", id.c_str(), end->message().c_str());
    rc = kExitJobNotDone;
  } else if (auto r = client.Result(id)) {
    std::cout << report::WriteResult(*r, o.result);
    rc = end->state() == Job::DONE ? kExitOk : kExitJobNotDone;
  }
  if (sys == nullptr) return rc;
  if (o.local.dashboard && isatty(0) == 1 && !g_interrupted) {
    // Someone at a terminal wants to look at the finished job's page.
    std::fprintf(stderr, "the dashboard stays at http://127.0.0.1:%d/ until Ctrl-C\n", o.local.dashboard_port);
    while (!g_interrupted) std::this_thread::sleep_for(200ms);
  }
  if (sys->Tidy(end && end->state() == Job::DONE)) {
    const bool with_store = !std::filesystem::exists(sys->store_path());
    std::fprintf(stderr, "removed %s%s (keep %s)\n", sys->log_dir().c_str(), with_store ? " and the store in it" : "",
                 with_store ? "them with --logs DIR and --store FILE" : "the logs with --logs DIR");
  }
  if (std::filesystem::exists(sys->store_path())) {
    std::fprintf(stderr, "job %s is stored in %s; show it again with:\n  %s run --resume %s --store %s --workers 0\n",
                 id.c_str(), sys->store_path().c_str(), o.argv0.c_str(), id.c_str(), sys->store_path().c_str());
  }
  return rc;
}

// ---- the subcommands ---------------------------------------------------------------------------

int RunCommand(Options& o) {
  if (o.file.empty() == o.resume_id.empty()) throw std::invalid_argument("run: give exactly one of FILE and --resume JOB");
  if (!o.resume_id.empty() && o.local.store_path.empty()) {
    throw std::invalid_argument("run --resume " + o.resume_id + ": --store is needed (the file the job is in)");
  }
  if (!o.resume_id.empty() && !std::filesystem::exists(o.local.store_path)) {
    throw std::invalid_argument("--store: '" + o.local.store_path + "' does not exist");
  }
  // Its own world: its own discovery tag (cli::LocalSystem), and its own domain unless one is given.
  std::random_device rd;
  if (!o.domain_given && std::getenv("TUNER_DOMAIN") == nullptr) o.dds.domain = 100 + rd() % 120;
  o.local.domain = o.dds.domain;
  o.local.profile = o.dds.profile;
  cli::LocalSystem sys(o.local);
  std::fprintf(stderr, "started a coordinator and %d worker(s) on DDS domain %u, discovery tag %s (logs in %s)\n",
               o.local.workers, o.dds.domain, sys.discovery_tag().c_str(), sys.log_dir().c_str());
  if (o.local.dashboard) {
    std::fprintf(stderr, "dashboard at http://127.0.0.1:%d/ (log in %s/dashboard.log)\n", o.local.dashboard_port,
                 sys.log_dir().c_str());
  }
  // Ctrl-C ends the wait, stops the local processes and says how to continue.
  CatchInterrupts();
  auto client = Connect(o, 30s);
  if (!client) return kExitNoService;
  return SubmitAndFollow(*client, o, &sys);
}

int SubmitCommand(const Options& o) {
  if (o.wait) CatchInterrupts();  // Ctrl-C ends the wait, not the job, and says how to follow it
  auto client = Connect(o, o.timeout);
  if (!client) return kExitNoService;
  return SubmitAndFollow(*client, o, nullptr);
}

int WatchCommand(const Options& o) {
  auto client = Connect(o, o.timeout);
  if (!client) return kExitNoService;
  client->WaitUntil([&] { return client->Status(o.job_id).has_value(); }, o.timeout);
  if (!client->Status(o.job_id)) throw std::invalid_argument("job '" + o.job_id + "' is unknown");
  signal(SIGINT, OnInterrupt);
  const auto end = Watch(*client, o.job_id, o.quiet, std::chrono::hours(24 * 365), 0);
  if (g_interrupted && !common::IsTerminal(end->state())) return kExitInterrupted;
  std::printf("job %s: %s %s\n", o.job_id.c_str(), common::JobStateName(end->state()), end->message().c_str());
  return end->state() == Job::DONE ? kExitOk : kExitJobNotDone;
}

// `status` (one job, or all) and `list` (all, filtered).
int StatusCommand(const Options& o) {
  if (!o.state_filter.empty()) {
    bool known = false;
    for (int v = tuner::v1::Job::State_MIN; v <= tuner::v1::Job::State_MAX; ++v) {
      const std::string name = common::JobStateName(static_cast<tuner::v1::Job::State>(v));
      known = known || name.rfind(o.state_filter, 0) == 0;
    }
    if (!known) throw std::invalid_argument("--state: '" + o.state_filter + "' is not a job state");
  }
  auto client = Connect(o, o.timeout);
  if (!client) return kExitNoService;
  std::vector<tuner::v1::JobStatus> st;
  if (!o.job_id.empty()) {
    client->WaitUntil([&] { return client->Status(o.job_id).has_value(); }, 2s);
    auto s = client->Status(o.job_id);
    if (!s) throw std::invalid_argument("job '" + o.job_id + "' is unknown");
    st = {*s};
  } else {
    for (const auto& [id, s] : client->statuses()) {
      const std::string state = common::JobStateName(s.state());
      if (!o.state_filter.empty() && state.rfind(o.state_filter, 0) != 0) continue;
      if (!o.name_filter.empty() && s.name().find(o.name_filter) == std::string::npos) continue;
      st.push_back(s);
    }
    // Oldest first; the id breaks ties so that the order is stable.
    std::stable_sort(st.begin(), st.end(), [](const auto& a, const auto& b) {
      return a.submitted_unix_ms() != b.submitted_unix_ms() ? a.submitted_unix_ms() < b.submitted_unix_ms()
                                                            : a.job_id() < b.job_id();
    });
  }
  std::cout << (o.json ? report::RecordsJson(st) + "\n" : report::StatusTable(st));
  return kExitOk;
}

int ResultCommand(const Options& o) {
  auto client = Connect(o, o.timeout);
  if (!client) return kExitNoService;
  auto r = Fetch(*client, o.job_id);
  if (!r) return kExitJobNotDone;
  std::cout << report::WriteResult(*r, o.result);
  return kExitOk;
}

int CompareCommand(const Options& o) {
  auto client = Connect(o, o.timeout);
  if (!client) return kExitNoService;
  auto a = Fetch(*client, o.compare_ids[0]);
  auto b = Fetch(*client, o.compare_ids[1]);
  if (!a || !b) return kExitJobNotDone;
  std::cout << report::ComparisonText(*a, *b);
  return kExitOk;
}

int CancelCommand(const Options& o) {
  auto client = Connect(o, o.timeout);
  if (!client) return kExitNoService;
  // A client sees only its own jobs (an admin every job): one it cannot see is not its to cancel.
  if (!client->Status(o.job_id)) {
    throw std::invalid_argument("job '" + o.job_id + "' is unknown" +
                                (client->identity().role == transport::Role::kClient
                                     ? " among the jobs of client " + client->identity().name
                                     : std::string()));
  }
  client->Cancel(o.job_id);
  const bool ended = client->WaitUntil(
      [&] {
        auto s = client->Status(o.job_id);
        return s && common::IsTerminal(s->state());
      },
      o.timeout);
  auto s = client->Status(o.job_id);
  std::printf("job %s: %s\n", o.job_id.c_str(), s ? common::JobStateName(s->state()) : "unknown");
  return ended ? kExitOk : kExitJobNotDone;
}

int WorkersCommand(const Options& o) {
  auto client = Connect(o, o.timeout);
  if (!client) return kExitNoService;
  std::vector<tuner::v1::WorkerStatus> workers;
  for (const auto& [id, w] : client->Workers()) workers.push_back(w);
  std::cout << (o.json ? report::RecordsJson(workers) + "\n" : report::WorkerTable(workers));
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  cli::DieWithParent();
  CLI::App app{"tunectl: submit controller-tuning jobs, watch them, fetch their results."};
  app.require_subcommand(1);
  // --domain, --profile and --timeout may also follow the subcommand.
  app.fallthrough();
  Options o;
  o.argv0 = argv[0];
  // The services' settings on an installed machine (/etc/tuner/tuner.env): its domain and profile.
  // Not for `run`, whose system of its own is on the loopback profile.
  if (argc < 2 || std::string(argv[1]) != "run") cli::LoadEnvironmentFile();
  cli::AddDdsOptions(app, &o.dds);
  int timeout_s = 10;
  app.add_option("--timeout", timeout_s, "Seconds to wait for the coordinator to answer")->capture_default_str();
  app.add_option("--as", o.as, "Who this client is (default: TUNER_IDENTITY, else the login name); with DDS Security "
                               "the name of its credentials");
  app.add_option("--role", o.role, "client (its own jobs), admin (every job) or monitor (reads every job); default: "
                                   "TUNER_ROLE, else the credentials' role file, else client")
      ->check(CLI::IsMember({"client", "admin", "monitor"}));

  auto* submit = app.add_subcommand("submit", "Submit a job file (protobuf text format); prints the job id");
  submit->add_option("FILE", o.file, "Job file")->required()->check(CLI::ExistingFile);
  submit->add_flag("--wait", o.wait, "Show progress until the job ends, then print the result");
  submit->add_option("--max-wait", o.wait_limit_s, "With --wait: give up after this many seconds");
  auto* watch = app.add_subcommand("watch", "Show a job's progress until it ends");
  watch->add_option("JOB", o.job_id, "Job id")->required();
  auto* status = app.add_subcommand("status", "Show the status of one job, or of all jobs");
  status->add_option("JOB", o.job_id, "Job id");
  auto* list = app.add_subcommand("list", "List the jobs, oldest first, with times, algorithm and evaluations");
  list->add_option("--state", o.state_filter, "Only jobs in this state (queued, waiting, running, done, rejected, "
                                              "cancelled, failed, abandoned, coordinator lost; a prefix is enough)");
  list->add_option("--name", o.name_filter, "Only jobs whose name contains this text");
  auto* result = app.add_subcommand("result", "Print a finished job's best parameters, metrics and history");
  result->add_option("JOB", o.job_id, "Job id")->required();
  result->add_option("--export", o.result.export_format, "Print the tuned controller as json, yaml or c-header")
      ->check(CLI::IsMember({"json", "yaml", "c-header"}));
  result->add_option("--export-out", o.result.export_out, "With --export: write to this file instead of stdout");
  auto* compare = app.add_subcommand("compare", "Two finished jobs side by side: f, metrics, parameters");
  compare->add_option("JOB", o.compare_ids, "Two job ids")->required()->expected(2);
  auto* cancel = app.add_subcommand("cancel", "Cancel a job");
  cancel->add_option("JOB", o.job_id, "Job id")->required();
  auto* workers = app.add_subcommand("workers", "List live workers, their capacity and how busy they are");
  auto* run = app.add_subcommand("run", "Start a coordinator and local workers, run one job, print its result");
  run->add_option("FILE", o.file, "Job file")->check(CLI::ExistingFile);
  run->add_option("--resume", o.resume_id, "Continue (or show) job JOB of --store instead of submitting a file");
  cli::LocalSystemOptions& lo = o.local;
  run->add_option("--workers", lo.workers, "Local workers to start")->capture_default_str()->check(CLI::Range(0, 64));
  run->add_option("--threads", lo.threads, "Threads per worker")->capture_default_str()->check(CLI::PositiveNumber);
  run->add_option("--store", lo.store_path, "Job store (default: a fresh file under the log directory)");
  run->add_option("--logs", lo.log_dir, "Directory for the processes' logs (default: a temporary one)");
  run->add_flag("--dashboard", lo.dashboard, "Also start the web dashboard (see --dashboard-port)");
  run->add_option("--dashboard-port", lo.dashboard_port, "Port of the dashboard")->capture_default_str();
  submit->add_flag("--json", o.json, "With --wait: print the result as JSON");
  for (auto* sc : {submit, run}) {
    sc->add_option("--start", o.start_file,
                   "Warm start: a parameter file (as --params-out writes) whose values the search starts from")
        ->check(CLI::ExistingFile);
  }
  submit->add_option("--params-out", o.result.params_out, "With --wait: write the best parameters for quadsim");
  submit->add_option("--plot", o.result.plot, "With --wait: write the convergence curve as SVG");
  for (auto* sc : {status, list, result, workers, run}) sc->add_flag("--json", o.json, "As JSON");
  for (auto* sc : {result, run}) {
    sc->add_option("--params-out", o.result.params_out, "Write the best parameters in the form quadsim reads");
    sc->add_option("--plot", o.result.plot, "Write the convergence curve as SVG");
  }
  for (auto* sc : {submit, watch, run}) sc->add_flag("--quiet", o.quiet, "No progress bar");
  // A subcommand's --help names the options every subcommand takes (CLI11 lists only its own).
  for (CLI::App* sc : app.get_subcommands({})) {
    sc->footer("Global options (before or after the subcommand): --domain, --profile, --timeout, --as, --role; "
               "see tunectl --help. On an installed machine /etc/tuner/tuner.env gives the domain and profile "
               "(not to run).");
  }
  // An unknown word where the subcommand goes is named, with the subcommands there are (CLI11 would
  // only say that one is required).
  std::string names;
  bool known = false;
  for (const CLI::App* sc : app.get_subcommands({})) {
    names += (names.empty() ? "" : ", ") + sc->get_name();
    known = known || (argc > 1 && sc->get_name() == argv[1]);
  }
  if (argc > 1 && argv[1][0] != '-' && !known) {
    std::fprintf(stderr, "tunectl: '%s' is not a subcommand; expected one of %s\n", argv[1], names.c_str());
    return kExitUsage;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }
  o.timeout = std::chrono::seconds(timeout_s);
  o.result.json = o.json;
  o.domain_given = app.get_option("--domain")->count() > 0;

  // A bad argument is a usage error (kExitUsage); anything else thrown, kExitJobNotDone.
  return common::Guarded("tunectl", [&] {
    if (*run) return RunCommand(o);
    if (*submit) return SubmitCommand(o);
    if (*watch) return WatchCommand(o);
    if (*status || *list) return StatusCommand(o);
    if (*result) return ResultCommand(o);
    if (*compare) return CompareCommand(o);
    if (*cancel) return CancelCommand(o);
    return WorkersCommand(o);
  }, kExitJobNotDone);
}
