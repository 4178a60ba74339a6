// tunectl: the command-line client of the tuning service.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <cstring>
#include <cerrno>
#include <sys/stat.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <ctime>

#include "cli/dds_options.h"
#include "cli/process.h"
#include "cli/terminal_progress.h"
#include "common/json_writer.h"
#include "jobspec/jobspec.h"
#include "quadsim/tuning_space.h"
#include "report/export.h"
#include "report/svg_plot.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;
using transport::JobState;

// Exit codes (docs/interface.md): the same meaning in every subcommand.
constexpr int kExitOk = 0;           // the command did what was asked (a job: it ended done)
constexpr int kExitJobNotDone = 1;   // the job failed, was cancelled, has no result yet, or time ran out
constexpr int kExitUsage = 2;        // bad command line, job file or job id; a rejected job
constexpr int kExitNoService = 3;    // no coordinator answered on the domain
constexpr int kExitInterrupted = 130;  // Ctrl-C

volatile std::sig_atomic_t g_interrupted = 0;
void OnInterrupt(int) { g_interrupted = 1; }

std::string Clock(int64_t ms) {
  if (ms <= 0) return "-";
  const std::time_t t = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

std::string Duration(double s) {
  char buf[32];
  const long long t = static_cast<long long>(s);
  if (t >= 3600) {
    std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", t / 3600, t / 60 % 60, t % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lld:%02lld", t / 60, t % 60);
  }
  return buf;
}

// Submission and end of a job in wall-clock milliseconds: the coordinator's own record when the
// status carries it (it is kept in the store); from a coordinator that does not send it, the write
// times of the statuses this client saw (a job seen queued was seen at its submission; otherwise
// it started elapsed_s before its latest status was written).
struct JobTimes {
  int64_t started_ms = 0, finished_ms = 0;
};
JobTimes TimesOf(const service::Client& c, const transport::JobStatusMsg& s) {
  JobTimes t;
  const int64_t last = c.LastStatusTimeNs(s.job_id) / 1000000;
  if (s.state == JobState::kQueued || s.state == JobState::kWaitingForWorkers) {
    t.started_ms = c.FirstStatusTimeNs(s.job_id) / 1000000;
  } else {
    t.started_ms = last - static_cast<int64_t>(s.elapsed_s * 1000);
  }
  if (transport::IsTerminal(s.state)) t.finished_ms = last;
  if (s.submitted_unix_ms > 0) t.started_ms = s.submitted_unix_ms;
  if (s.finished_unix_ms > 0) t.finished_ms = s.finished_unix_ms;
  return t;
}

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

void PrintStatusTable(const service::Client& c, const std::vector<transport::JobStatusMsg>& st) {
  std::printf("%-14s %-22s %-11s %-6s %11s %13s %11s %-19s %-19s  %s\n", "job", "name", "state", "algo",
              "generation", "best f", "evaluations", "started", "finished", "message");
  for (const auto& s : st) {
    const JobTimes t = TimesOf(c, s);
    std::printf("%-14s %-22s %-11s %-6s %5u/%-5u %13.6g %11llu %-19s %-19s  %s\n", s.job_id.c_str(), s.name.c_str(),
                transport::JobStateName(s.state), s.algorithm.c_str(), s.generation, s.generations, s.best_f,
                static_cast<unsigned long long>(s.evaluations), Clock(t.started_ms).c_str(),
                Clock(t.finished_ms).c_str(), s.message.c_str());
  }
}

// A live progress line until the job ends (or Ctrl-C); returns its final status. `total_evals`
// is 0 when the job's size is not known here.
std::optional<transport::JobStatusMsg> Watch(service::Client& c, const std::string& id, bool quiet,
                                             std::chrono::milliseconds timeout, uint64_t total_evals) {
  cli::TerminalProgress bar = cli::TerminalProgress::ForStderr(10);
  const auto t0 = std::chrono::steady_clock::now();
  auto draw = [&] {
    if (quiet) return;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto st = c.Status(id);
    auto p = c.Progress(id);
    if (!st) {
      bar.Update(0, "job " + id + ": waiting for the coordinator");
      return;
    }
    const uint32_t gen = std::max(p ? p->generation : 0u, st->generation);
    const uint32_t total = std::max<uint32_t>(1, st->generations);
    const uint64_t evals = std::max(p ? p->evaluations : 0ull, static_cast<unsigned long long>(st->evaluations));
    // Most important first: a narrow terminal drops the last parts.
    std::vector<std::string> parts = {"gen " + std::to_string(gen) + "/" + std::to_string(total),
                                      "evals " + std::to_string(evals) +
                                          (total_evals ? "/" + std::to_string(total_evals) : ""),
                                      Duration(wall), std::to_string(c.Workers().size()) + " workers"};
    if (st->state != JobState::kRunning) parts.push_back("[" + std::string(transport::JobStateName(st->state)) + "]");
    if (p) parts.push_back("best f " + Fmt("%.6g", p->best_f));
    if (p && gen > 0 && gen < total) parts.push_back("ETA " + Duration(p->elapsed_s / gen * (total - gen)));
    bar.Update(static_cast<double>(gen) / total, parts, transport::JobStateName(st->state));
  };
  std::optional<transport::JobStatusMsg> end;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  // Short waits so that Ctrl-C is noticed within a fraction of a second.
  while (!g_interrupted && std::chrono::steady_clock::now() < deadline) {
    end = c.WaitForEnd(id, 250ms, draw);
    if (end && transport::IsTerminal(end->state) &&
        (end->state == JobState::kRejected || c.Result(id).has_value())) {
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

void WriteParams(const transport::JobResultMsg& r, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::invalid_argument("cannot write '" + path + "'");
  out << "# job " << r.job_id << " (" << r.name << "), best f = " << Fmt("%.9g", r.best_f)
      << "; all 72 parameters, for quadsim --params-file\n";
  for (size_t i = 0; i < r.best_params.size(); ++i) {
    out << Fmt("%.17g", r.best_params[i]) << "  # " << quadsim::ParamName(static_cast<int>(i)) << "\n";
  }
}

void WriteConvergencePlot(const transport::JobResultMsg& r, const std::string& path) {
  report::Series best, mean;
  best.name = "best so far";
  mean.name = "generation mean";
  mean.dashed = true;
  for (const auto& h : r.history) {
    best.x.push_back(h.generation);
    best.y.push_back(h.best_f);
    mean.x.push_back(h.generation);
    mean.y.push_back(h.mean_f);
  }
  report::Chart c;
  c.title = "job " + r.job_id + " (" + r.name + "): convergence";
  c.x_label = "generation";
  c.y_label = "objective f";
  c.log_y = true;
  c.series = {best, mean};
  report::WriteTextFile(path, report::RenderSvg({c}));
}

tuner::v1::ControllerExport ExportOf(const transport::JobResultMsg& r) {
  report::ExportSource in;
  in.source = "tunectl";
  in.job_id = r.job_id;
  in.name = r.name;
  in.tuning_preset = r.tuning_preset;
  in.best_f = r.best_f;
  in.evaluations = r.evaluations;
  in.params = r.best_params;
  in.free_names = r.free_names;
  in.metrics_json = r.metrics_json;
  return report::MakeExport(in);
}

int PrintResult(const transport::JobResultMsg& r, bool json, const std::string& params_out,
                const std::string& plot, const std::string& export_format = "", const std::string& export_out = "") {
  if (!params_out.empty()) WriteParams(r, params_out);
  if (!plot.empty()) WriteConvergencePlot(r, plot);
  if (!export_format.empty()) {
    const auto format = report::ParseExportFormat(export_format, "--export");
    if (!r.has_best) throw std::invalid_argument("job " + r.job_id + " has no evaluated candidate to export");
    const std::string text = report::RenderExport(ExportOf(r), format);
    if (export_out.empty()) {
      std::cout << text;
    } else {
      report::WriteTextFile(export_out, text);
      std::fprintf(stderr, "%s export written to %s\n", export_format.c_str(), export_out.c_str());
    }
    return 0;
  }
  if (json) {
    common::JsonWriter w;
    w.BeginObject();
    w.Field("job_id", r.job_id).Field("name", r.name).Field("state", transport::JobStateName(r.state));
    w.Field("termination", r.reason).Field("has_best", r.has_best).Field("best_f", r.best_f);
    w.Field("evaluations", r.evaluations).Field("elapsed_s", r.elapsed_s);
    w.Field("tuning_preset", r.tuning_preset);
    w.Field("failed_requests", r.failed_requests).Field("lost_requests", r.lost_requests);
    w.Key("failures").BeginArray();
    for (const auto& f : r.failures) w.Value(f);
    w.EndArray();
    w.Key("best_parameters").BeginObject();
    for (size_t i = 0; i < r.best_x.size() && i < r.free_names.size(); ++i) w.Field(r.free_names[i], r.best_x[i]);
    w.EndObject();
    w.ArrayField("best_params_72", r.best_params);
    w.Key("history").BeginArray();
    for (const auto& h : r.history) {
      w.BeginObject();
      w.Field("generation", h.generation).Field("best_f", h.best_f).Field("mean_f", h.mean_f);
      w.Field("std_f", h.std_f).Field("evaluations", h.evaluations).Field("elapsed_s", h.elapsed_s);
      w.Field("infeasible", h.infeasible);
      w.EndObject();
    }
    w.EndArray();
    w.RawField("metrics", r.metrics_json);
    w.EndObject();
    std::cout << w.str() << "\n";
    return 0;
  }
  std::printf("job %s (%s): %s, %s\n", r.job_id.c_str(), r.name.c_str(), transport::JobStateName(r.state),
              r.reason.c_str());
  std::printf("%llu evaluations in %.1f s (%.0f evals/s), %zu generations\n",
              static_cast<unsigned long long>(r.evaluations), r.elapsed_s,
              r.elapsed_s > 0 ? r.evaluations / r.elapsed_s : 0.0, r.history.size());
  if (r.failed_requests > 0 || r.lost_requests > 0) {
    std::printf("%llu requests could not be evaluated and were retried elsewhere, %llu were lost with their workers "
                "and reassigned\n",
                static_cast<unsigned long long>(r.failed_requests), static_cast<unsigned long long>(r.lost_requests));
    for (const auto& f : r.failures) std::printf("  %s\n", f.c_str());
  }
  if (!r.has_best) {
    std::printf("no candidate was evaluated\n");
    return 0;
  }
  std::printf("best f = %.9g\n\nbest parameters (%s):\n", r.best_f, r.tuning_preset.c_str());
  for (size_t i = 0; i < r.best_x.size() && i < r.free_names.size(); ++i) {
    std::printf("  %-12s %12.6f%s", r.free_names[i].c_str(), r.best_x[i], i % 3 == 2 ? "\n" : "   ");
  }
  std::printf("\n\n%s", r.metrics_text.c_str());
  if (!params_out.empty()) std::printf("parameters written to %s (quadsim --params-file)\n", params_out.c_str());
  if (!plot.empty()) std::printf("convergence plot written to %s\n", plot.c_str());
  return 0;
}

std::filesystem::path SelfDir() { return std::filesystem::read_symlink("/proc/self/exe").parent_path(); }

cli::Child Spawn(const std::vector<std::string>& args, const std::string& log) {
  cli::SpawnOptions o;
  o.log = log;
  o.stop_signal = SIGTERM;
  return cli::Child(args, o);
}

// The local system's processes stop together: SIGTERM to all (each shuts down cleanly: a worker
// hands back what it has not started, the coordinator flushes its store), then up to 5 s each.
void StopAll(std::vector<cli::Child>& children) {
  for (cli::Child& c : children) c.Signal(SIGTERM);
  for (cli::Child& c : children) c.Stop(std::chrono::seconds(5));
  children.clear();
}

// A stored job's metrics for one scenario: f and the ITAE per axis (NaN where absent).
struct ScenarioSummary {
  std::string name;
  double f = NAN, itae[3] = {NAN, NAN, NAN}, rms[3] = {NAN, NAN, NAN};
};
std::vector<ScenarioSummary> Summaries(const std::string& metrics_json) {
  std::vector<ScenarioSummary> out;
  google::protobuf::Value v;
  if (metrics_json.empty() || !google::protobuf::util::JsonStringToMessage(metrics_json, &v).ok() ||
      !v.has_list_value()) {
    return out;
  }
  auto num = [](const google::protobuf::Struct& s, const std::string& k) {
    auto it = s.fields().find(k);
    return it != s.fields().end() && it->second.has_number_value() ? it->second.number_value() : NAN;
  };
  for (const auto& e : v.list_value().values()) {
    if (!e.has_struct_value()) continue;
    ScenarioSummary ss;
    const auto& f = e.struct_value().fields();
    if (auto it = f.find("scenario"); it != f.end()) ss.name = it->second.string_value();
    if (auto it = f.find("result"); it != f.end() && it->second.has_struct_value()) {
      const auto& r = it->second.struct_value();
      ss.f = num(r, "f");
      const char* ax[3] = {"x", "y", "z"};
      for (const char* key : {"itae", "rms_error_m"}) {
        auto jt = r.fields().find(key);
        if (jt == r.fields().end() || !jt->second.has_struct_value()) continue;
        for (int a = 0; a < 3; ++a) {
          (std::string(key) == "itae" ? ss.itae : ss.rms)[a] = num(jt->second.struct_value(), ax[a]);
        }
      }
    }
    out.push_back(ss);
  }
  return out;
}

int Compare(const transport::JobResultMsg& a, const transport::JobResultMsg& b) {
  auto row = [](const std::string& k, const std::string& x, const std::string& y) {
    std::printf("%-22s %24s %24s\n", k.c_str(), x.c_str(), y.c_str());
  };
  auto g = [](double v) { return std::isfinite(v) ? Fmt("%.6g", v) : std::string("-"); };
  row("", a.job_id, b.job_id);
  row("name", a.name, b.name);
  row("state", transport::JobStateName(a.state), transport::JobStateName(b.state));
  row("termination", a.reason, b.reason);
  row("best f", a.has_best ? g(a.best_f) : "-", b.has_best ? g(b.best_f) : "-");
  row("evaluations", std::to_string(a.evaluations), std::to_string(b.evaluations));
  row("generations", std::to_string(a.history.size()), std::to_string(b.history.size()));
  row("elapsed [s]", Fmt("%.1f", a.elapsed_s), Fmt("%.1f", b.elapsed_s));
  row("tuning space", a.tuning_preset, b.tuning_preset);
  const auto sa = Summaries(a.metrics_json), sb = Summaries(b.metrics_json);
  for (size_t i = 0; i < std::max(sa.size(), sb.size()); ++i) {
    const ScenarioSummary ea = i < sa.size() ? sa[i] : ScenarioSummary{}, eb = i < sb.size() ? sb[i] : ScenarioSummary{};
    const std::string sc = !ea.name.empty() ? ea.name : eb.name;
    row("[" + sc + "] f", g(ea.f), g(eb.f));
    const char* ax[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) row("[" + sc + "] ITAE " + ax[k], g(ea.itae[k]), g(eb.itae[k]));
    for (int k = 0; k < 3; ++k) row("[" + sc + "] RMS " + std::string(ax[k]) + " [m]", g(ea.rms[k]), g(eb.rms[k]));
  }
  std::printf("\n%-22s %24s %24s %12s\n", "parameter", a.job_id.c_str(), b.job_id.c_str(), "b - a");
  if (a.best_params.size() == b.best_params.size() && a.has_best && b.has_best) {
    for (size_t i = 0; i < a.best_params.size(); ++i) {
      if (a.best_params[i] == b.best_params[i]) continue;
      const std::string n = quadsim::ParamName(static_cast<int>(i));
      std::printf("%-22s %24.9g %24.9g %12.4g\n", n.c_str(), a.best_params[i], b.best_params[i],
                  b.best_params[i] - a.best_params[i]);
    }
    std::printf("(parameters equal in both are not listed)\n");
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  cli::DieWithParent();
  CLI::App app{"tunectl: submit controller-tuning jobs, watch them, fetch their results."};
  app.require_subcommand(1);
  // --domain, --profile and --timeout may also follow the subcommand.
  app.fallthrough();
  cli::DdsOptions dds;
  cli::AddDdsOptions(app, &dds);
  int timeout_s = 10;
  app.add_option("--timeout", timeout_s, "Seconds to wait for the coordinator to answer")->capture_default_str();

  std::string file, job_id, params_out, plot, store_path, log_dir, export_format, export_out, state_filter,
      name_filter, resume_id;
  std::vector<std::string> compare_ids;
  bool wait = false, json = false, quiet = false, with_dashboard = false;
  int workers = 2, threads = 1, dashboard_port = 8080;
  double wait_limit_s = 86400;

  auto* submit = app.add_subcommand("submit", "Submit a job file (protobuf text format); prints the job id");
  submit->add_option("FILE", file, "Job file")->required()->check(CLI::ExistingFile);
  submit->add_flag("--wait", wait, "Show progress until the job ends, then print the result");
  submit->add_flag("--json", json, "With --wait: print the result as JSON");
  auto* watch = app.add_subcommand("watch", "Show a job's progress until it ends");
  watch->add_option("JOB", job_id, "Job id")->required();
  auto* status = app.add_subcommand("status", "Show the status of one job, or of all jobs");
  status->add_option("JOB", job_id, "Job id");
  status->add_flag("--json", json, "As JSON");
  auto* list = app.add_subcommand("list", "List the jobs, oldest first, with times, algorithm and evaluations");
  list->add_flag("--json", json, "As JSON");
  list->add_option("--state", state_filter, "Only jobs in this state (queued, waiting, running, done, rejected, "
                                            "cancelled, failed, coordinator lost; a prefix is enough)");
  list->add_option("--name", name_filter, "Only jobs whose name contains this text");
  auto* result = app.add_subcommand("result", "Print a finished job's best parameters, metrics and history");
  result->add_option("JOB", job_id, "Job id")->required();
  result->add_flag("--json", json, "As JSON");
  result->add_option("--params-out", params_out, "Write the best parameters in the form quadsim reads");
  result->add_option("--export", export_format, "Print the tuned controller as json, yaml or c-header")
      ->check(CLI::IsMember({"json", "yaml", "c-header"}));
  result->add_option("--export-out", export_out, "With --export: write to this file instead of stdout");
  auto* compare = app.add_subcommand("compare", "Two finished jobs side by side: f, metrics, parameters");
  compare->add_option("JOB", compare_ids, "Two job ids")->required()->expected(2);
  auto* cancel = app.add_subcommand("cancel", "Cancel a job");
  cancel->add_option("JOB", job_id, "Job id")->required();
  auto* wk = app.add_subcommand("workers", "List live workers, their capacity and how busy they are");
  wk->add_flag("--json", json, "As JSON");
  auto* run = app.add_subcommand("run", "Start a coordinator and local workers, run one job, print its result");
  run->add_option("FILE", file, "Job file")->check(CLI::ExistingFile);
  run->add_option("--resume", resume_id, "Continue (or show) job JOB of --store instead of submitting a file");
  run->add_option("--workers", workers, "Local workers to start")->capture_default_str()->check(CLI::Range(0, 64));
  run->add_option("--threads", threads, "Threads per worker")->capture_default_str()->check(CLI::PositiveNumber);
  run->add_option("--store", store_path, "Job store (default: a fresh file under the log directory)");
  run->add_option("--logs", log_dir, "Directory for the processes' logs (default: a temporary one)");
  run->add_flag("--json", json, "Print the result as JSON");
  run->add_option("--params-out", params_out, "Write the best parameters in the form quadsim reads");
  run->add_flag("--dashboard", with_dashboard, "Also start the web dashboard (see --dashboard-port)");
  run->add_option("--dashboard-port", dashboard_port, "Port of the dashboard")->capture_default_str();
  for (auto* sc : {submit, watch, run}) sc->add_flag("--quiet", quiet, "No progress bar");
  for (auto* sc : {submit, result, run}) sc->add_option("--plot", plot, "Write the convergence curve as SVG");
  submit->add_option("--params-out", params_out, "With --wait: write the best parameters for quadsim");
  submit->add_option("--max-wait", wait_limit_s, "With --wait: give up after this many seconds");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }

  const auto timeout = std::chrono::seconds(timeout_s);
  // The local system lives as long as this tunectl: if it is killed, its children are stopped.
  std::vector<cli::Child> children;
  bool made_temp_dir = false;  // `run` made its private directory itself (and removes it after a job done)
  try {
    if (*run) {
      if (file.empty() == resume_id.empty()) {
        throw std::invalid_argument("run: give exactly one of FILE and --resume JOB");
      }
      if (!resume_id.empty() && store_path.empty()) {
        throw std::invalid_argument("run --resume " + resume_id + ": --store is needed (the file the job is in)");
      }
      if (!resume_id.empty() && !std::filesystem::exists(store_path)) {
        throw std::invalid_argument("--store: '" + store_path + "' does not exist");
      }
      // A world of its own, so that this run meets no other system on the machine: a discovery
      // tag nobody else has (its children inherit it), and a domain of its own unless one is given
      // with --domain or $TUNER_DOMAIN.
      std::random_device rd;
      if (app.get_option("--domain")->count() == 0 && std::getenv("TUNER_DOMAIN") == nullptr) {
        dds.domain = 100 + rd() % 120;
      }
      if (std::getenv("TUNER_DISCOVERY_TAG") == nullptr) {
        const std::string tag = "run-" + std::to_string(getpid()) + "-" + std::to_string(rd());
        ::setenv("TUNER_DISCOVERY_TAG", tag.c_str(), 1);
      }
      // The run's directory, store and logs are its user's alone (0700 / 0600), and the default
      // directory has a name no one can guess or take first (mkdtemp).
      umask(077);
      made_temp_dir = log_dir.empty() && store_path.empty();
      if (log_dir.empty()) {
        std::string tmpl = (std::filesystem::temp_directory_path() / "tunectl-run-XXXXXX").string();
        if (mkdtemp(tmpl.data()) == nullptr) {
          throw std::runtime_error("cannot create a private directory in " +
                                   std::filesystem::temp_directory_path().string() + ": " + std::strerror(errno));
        }
        log_dir = tmpl;
      }
      std::filesystem::create_directories(log_dir);
      if (store_path.empty()) store_path = log_dir + "/jobs.sqlite";
      store_path = std::filesystem::absolute(store_path).string();
      const std::string dir = SelfDir().string();
      const std::string domain = std::to_string(dds.domain);
      std::vector<std::string> profile_args;
      if (!dds.profile.empty()) profile_args = {"--profile", dds.profile};
      auto with_profile = [&](std::vector<std::string> a) {
        a.insert(a.end(), profile_args.begin(), profile_args.end());
        return a;
      };
      children.push_back(Spawn(with_profile({dir + "/coordinator", "--domain", domain, "--store", store_path}),
                               log_dir + "/coordinator.log"));
      for (int i = 0; i < workers; ++i) {
        children.push_back(Spawn(with_profile({dir + "/worker", "--domain", domain, "--id", "local-" + std::to_string(i),
                                               "--threads", std::to_string(threads)}),
                                 log_dir + "/worker-" + std::to_string(i) + ".log"));
      }
      std::fprintf(stderr,
                   "started a coordinator and %d worker(s) on DDS domain %u, discovery tag %s (logs in %s)\n",
                   workers, dds.domain, std::getenv("TUNER_DISCOVERY_TAG"), log_dir.c_str());
      if (with_dashboard) {
        children.push_back(Spawn(with_profile({dir + "/dashboard", "--domain", domain, "--port",
                                               std::to_string(dashboard_port)}),
                                 log_dir + "/dashboard.log"));
        std::fprintf(stderr, "dashboard at http://127.0.0.1:%d/ (log in %s/dashboard.log)\n", dashboard_port,
                     log_dir.c_str());
      }
    }
    if (*run || (*submit && wait)) {
      // Ctrl-C ends the wait (and stops the local processes of `run`) and says how to continue.
      struct sigaction sa {};
      sa.sa_handler = OnInterrupt;
      sigemptyset(&sa.sa_mask);
      sigaction(SIGINT, &sa, nullptr);
      sigaction(SIGTERM, &sa, nullptr);
    }
    cli::ApplyDdsOptions(dds);
    service::Client client(dds.domain);

    if (*submit || *run) {
      std::string id = resume_id;
      if (!client.Connect(*run ? std::chrono::seconds(30) : timeout)) {
        std::fprintf(stderr, "tunectl: no coordinator answered on DDS domain %u\n", dds.domain);
        if (!children.empty()) StopAll(children);
        return kExitNoService;
      }
      if (id.empty()) {
        const std::string text = jobspec::ReadFile(file);
        // Catch what a local check can: the coordinator validates again and decides, with its own
        // limits on cost (which it may have raised), so only the structure is checked here.
        jobspec::ToTuningJob(jobspec::ParseJobText(text, file), jobspec::JobLimits::ForWorker(UINT64_MAX));
        id = client.Submit(text);
      }
      if (!client.WaitUntil([&] { return client.Status(id).has_value(); }, timeout)) {
        throw std::runtime_error(resume_id.empty() ? "the coordinator did not acknowledge job " + id
                                                   : "job '" + id + "' is not in " + store_path);
      }
      if (*submit && !wait) {
        std::printf("%s\n", id.c_str());
        return kExitOk;
      }
      std::fprintf(stderr, "job %s %s\n", id.c_str(), resume_id.empty() ? "submitted" : "found in the store");
      const uint64_t total = file.empty() ? 0 : TotalEvaluations(file);
      const auto end = Watch(client, id, quiet, std::chrono::milliseconds(static_cast<long long>(wait_limit_s * 1000)),
                             total);
      int rc = kExitOk;
      if (g_interrupted && !(end && transport::IsTerminal(end->state))) {
        if (*run) {
          StopAll(children);
          std::fprintf(stderr,
                       "\ninterrupted: job %s (generation %u of %u) is stored in %s\n"
                       "resume it with:\n  %s run --resume %s --store %s --workers %d\n",
                       id.c_str(), end ? end->generation : 0, end ? end->generations : 0, store_path.c_str(), argv[0],
                       id.c_str(), store_path.c_str(), std::max(1, workers));
        } else {
          std::fprintf(stderr, "\ninterrupted: job %s goes on; follow it with:\n  %s watch %s --domain %u\n",
                       id.c_str(), argv[0], id.c_str(), dds.domain);
        }
        return kExitInterrupted;
      }
      if (!end || !transport::IsTerminal(end->state)) {
        std::fprintf(stderr, "job %s did not finish in time\n", id.c_str());
        rc = kExitJobNotDone;
      } else if (end->state == JobState::kRejected) {
        std::fprintf(stderr, "job %s rejected: %s\n", id.c_str(), end->message.c_str());
        rc = kExitUsage;
      } else if (auto r = client.Result(id)) {
        PrintResult(*r, json, params_out, plot);
        rc = end->state == JobState::kDone ? kExitOk : kExitJobNotDone;
      }
      if (*run && with_dashboard && isatty(0) == 1 && !g_interrupted) {
        // Someone at a terminal wants to look at the finished job's page.
        std::fprintf(stderr, "the dashboard stays at http://127.0.0.1:%d/ until Ctrl-C\n", dashboard_port);
        while (!g_interrupted) std::this_thread::sleep_for(200ms);
      }
      if (*run) {
        StopAll(children);
        if (made_temp_dir && end && end->state == JobState::kDone) {
          // A job that ended well needs nothing of the run's private directory any more.
          std::error_code ec;
          std::filesystem::remove_all(log_dir, ec);
          std::fprintf(stderr, "removed %s (keep the store and logs with --store FILE or --logs DIR)\n",
                       log_dir.c_str());
        } else {
          std::fprintf(stderr,
                       "job %s is stored in %s; show it again with:\n  %s run --resume %s --store %s --workers 0\n",
                       id.c_str(), store_path.c_str(), argv[0], id.c_str(), store_path.c_str());
        }
      }
      return rc;
    }

    if (!client.Connect(timeout)) {
      std::fprintf(stderr, "tunectl: no coordinator answered on DDS domain %u\n", dds.domain);
      return kExitNoService;
    }
    if (*watch) {
      client.WaitUntil([&] { return client.Status(job_id).has_value(); }, timeout);
      if (!client.Status(job_id)) throw std::invalid_argument("job '" + job_id + "' is unknown");
      signal(SIGINT, OnInterrupt);
      const auto end = Watch(client, job_id, quiet, std::chrono::hours(24 * 365), 0);
      if (g_interrupted && !transport::IsTerminal(end->state)) return kExitInterrupted;
      std::printf("job %s: %s %s\n", job_id.c_str(), transport::JobStateName(end->state), end->message.c_str());
      return end->state == JobState::kDone ? kExitOk : kExitJobNotDone;
    }
    if (*status || *list) {
      std::vector<transport::JobStatusMsg> st;
      if (!job_id.empty()) {
        client.WaitUntil([&] { return client.Status(job_id).has_value(); }, 2s);
        auto s = client.Status(job_id);
        if (!s) throw std::invalid_argument("job '" + job_id + "' is unknown");
        st = {*s};
      } else {
        for (const auto& [id, s] : client.statuses()) {
          const std::string state = transport::JobStateName(s.state);
          if (!state_filter.empty() && state.rfind(state_filter, 0) != 0) continue;
          if (!name_filter.empty() && s.name.find(name_filter) == std::string::npos) continue;
          st.push_back(s);
        }
        // Oldest first; the id breaks ties so that the order is stable.
        std::stable_sort(st.begin(), st.end(), [&](const auto& a, const auto& b) {
          const int64_t ta = TimesOf(client, a).started_ms, tb = TimesOf(client, b).started_ms;
          return ta != tb ? ta < tb : a.job_id < b.job_id;
        });
      }
      if (!state_filter.empty()) {
        static const char* kStates[] = {"queued", "waiting", "running", "done", "rejected", "cancelled", "failed",
                                        "coordinator lost", "paused"};
        bool known = false;
        for (const char* k : kStates) known = known || std::string(k).rfind(state_filter, 0) == 0;
        if (!known) throw std::invalid_argument("--state: '" + state_filter + "' is not a job state");
      }
      if (json) {
        common::JsonWriter w;
        w.BeginArray();
        for (const auto& s : st) {
          const JobTimes t = TimesOf(client, s);
          w.BeginObject();
          w.Field("job_id", s.job_id).Field("name", s.name).Field("state", transport::JobStateName(s.state));
          w.Field("message", s.message).Field("generation", s.generation).Field("generations", s.generations);
          w.Field("evaluations", s.evaluations).Field("best_f", s.best_f).Field("elapsed_s", s.elapsed_s);
          w.Field("evals_per_s", s.evals_per_s).Field("algorithm", s.algorithm);
          w.Field("started_unix_ms", static_cast<long long>(t.started_ms));
          w.Field("finished_unix_ms", static_cast<long long>(t.finished_ms));
          w.EndObject();
        }
        w.EndArray();
        std::cout << w.str() << "\n";
      } else {
        PrintStatusTable(client, st);
      }
      return kExitOk;
    }
    auto fetch = [&](const std::string& id) -> std::optional<transport::JobResultMsg> {
      // An unfinished job has no result. A finished one's result is published for a while after
      // it ends; later (and for jobs too old to be listed) the coordinator reads it from its
      // store when asked.
      client.WaitUntil(
          [&] {
            auto s = client.Status(id);
            if (client.Result(id) || (s && (!transport::IsTerminal(s->state) || s->state == JobState::kRejected))) {
              return true;
            }
            client.RequestResult(id);
            return false;
          },
          5s);
      auto r = client.Result(id);
      if (!r) {
        auto s = client.Status(id);
        if (!s) throw std::invalid_argument("job '" + id + "' is unknown");
        std::fprintf(stderr, "job %s has no result yet (%s %s)\n", id.c_str(), transport::JobStateName(s->state),
                     s->message.c_str());
      }
      return r;
    };
    if (*result) {
      auto r = fetch(job_id);
      if (!r) return kExitJobNotDone;
      return PrintResult(*r, json, params_out, plot, export_format, export_out);
    }
    if (*compare) {
      auto a = fetch(compare_ids[0]);
      auto b = fetch(compare_ids[1]);
      if (!a || !b) return kExitJobNotDone;
      return Compare(*a, *b);
    }
    if (*cancel) {
      client.Cancel(job_id);
      const bool ended = client.WaitUntil(
          [&] {
            auto s = client.Status(job_id);
            return s && transport::IsTerminal(s->state);
          },
          timeout);
      auto s = client.Status(job_id);
      std::printf("job %s: %s\n", job_id.c_str(), s ? transport::JobStateName(s->state) : "unknown");
      return ended ? kExitOk : kExitJobNotDone;
    }
    if (*wk) {
      if (json) {
        common::JsonWriter w;
        w.BeginArray();
        for (const auto& [id, k] : client.Workers()) {
          w.BeginObject();
          w.Field("worker_id", id).Field("host", k.host).Field("threads", k.threads).Field("capacity", k.capacity);
          w.Field("busy", k.in_flight).Field("evaluated", k.evaluated);
          w.Field("build", k.build).Field("compatible", k.compatible);
          w.EndObject();
        }
        w.EndArray();
        std::cout << w.str() << "\n";
        return kExitOk;
      }
      std::printf("%-20s %-20s %8s %9s %6s %12s  %s\n", "worker", "host", "threads", "capacity", "busy", "evaluated",
                  "build");
      for (const auto& [id, w] : client.Workers()) {
        std::printf("%-20s %-20s %8u %9u %6u %12llu  %s%s\n", id.c_str(), w.host.c_str(), w.threads, w.capacity,
                    w.in_flight, static_cast<unsigned long long>(w.evaluated), w.build.c_str(),
                    w.compatible ? "" : " (another build: gets no work)");
      }
      return kExitOk;
    }
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "tunectl: %s\n", e.what());
    if (!children.empty()) StopAll(children);
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tunectl: %s\n", e.what());
    if (!children.empty()) StopAll(children);
    return kExitJobNotDone;
  } catch (...) {
    std::fprintf(stderr, "tunectl: unexpected error\n");
    if (!children.empty()) StopAll(children);
    return kExitJobNotDone;
  }
  return kExitOk;
}
