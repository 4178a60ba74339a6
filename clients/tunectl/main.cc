// tunectl: the command-line client of the tuning service.
#include <CLI/CLI.hpp>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <thread>

#include "cli/dds_options.h"
#include "common/json_writer.h"
#include "common/progress.h"
#include "jobspec/jobspec.h"
#include "report/svg_plot.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;
using transport::JobState;

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

void PrintStatusTable(const std::map<std::string, transport::JobStatusMsg>& st) {
  std::printf("%-14s %-22s %-20s %11s %13s %10s %9s  %s\n", "job", "name", "state", "generation", "best f",
              "evals/s", "elapsed", "message");
  for (const auto& [id, s] : st) {
    std::printf("%-14s %-22s %-20s %5u/%-5u %13.6g %10.1f %8.1fs  %s\n", id.c_str(), s.name.c_str(),
                transport::JobStateName(s.state), s.generation, s.generations, s.best_f, s.evals_per_s,
                s.elapsed_s, s.message.c_str());
  }
}

// A live progress bar until the job ends; returns its final status.
std::optional<transport::JobStatusMsg> Watch(service::Client& c, const std::string& id, bool quiet,
                                             std::chrono::milliseconds timeout) {
  auto draw = [&] {
    if (quiet) return;
    auto st = c.Status(id);
    auto p = c.Progress(id);
    if (!st) {
      common::DrawProgress(0, "job " + id + ": waiting for the coordinator");
      return;
    }
    const uint32_t gen = p ? p->generation : st->generation;
    const uint32_t total = std::max<uint32_t>(1, st->generations);
    std::string label = "gen " + std::to_string(gen) + "/" + std::to_string(total);
    if (p) {
      label += "  best f " + Fmt("%.6g", p->best_f) + "  " + Fmt("%.0f", p->evals_per_s) + " evals/s";
      if (gen > 0 && gen < total) label += "  ETA " + Fmt("%.0f", p->elapsed_s / gen * (total - gen)) + " s";
    }
    if (st->state != JobState::kRunning) label += "  [" + std::string(transport::JobStateName(st->state)) + "]";
    common::DrawProgress(static_cast<double>(gen) / total, label);
  };
  auto end = c.WaitForEnd(id, timeout, draw);
  if (!quiet) {
    draw();
    common::EndProgress();
  }
  return end;
}

void WriteParams(const transport::JobResultMsg& r, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::invalid_argument("cannot write '" + path + "'");
  static const char* kSlots[12] = {"K11", "K12", "K21", "K22", "K31", "K32",
                                   "alpha1", "alpha2", "alpha3", "mu1", "mu2", "mu3"};
  static const char* kCh[6] = {"x", "y", "z", "phi", "theta", "psi"};
  out << "# job " << r.job_id << " (" << r.name << "), best f = " << Fmt("%.9g", r.best_f)
      << "; all 72 parameters, for quadsim --params-file\n";
  for (size_t i = 0; i < r.best_params.size(); ++i) {
    out << Fmt("%.17g", r.best_params[i]) << "  # " << kCh[i / 12] << "." << kSlots[i % 12] << "\n";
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

int PrintResult(const transport::JobResultMsg& r, bool json, const std::string& params_out,
                const std::string& plot) {
  if (!params_out.empty()) WriteParams(r, params_out);
  if (!plot.empty()) WriteConvergencePlot(r, plot);
  if (json) {
    common::JsonWriter w;
    w.BeginObject();
    w.Field("job_id", r.job_id).Field("name", r.name).Field("state", transport::JobStateName(r.state));
    w.Field("termination", r.reason).Field("has_best", r.has_best).Field("best_f", r.best_f);
    w.Field("evaluations", r.evaluations).Field("elapsed_s", r.elapsed_s);
    w.Field("tuning_preset", r.tuning_preset);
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

pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    // The local system lives as long as this tunectl: if it is killed, its children are stopped.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    FILE* f = std::fopen(log.c_str(), "a");
    if (f) {
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
    }
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    std::perror("execv");
    _exit(127);
  }
  if (pid < 0) throw std::runtime_error("fork failed");
  return pid;
}

void StopAll(const std::vector<pid_t>& pids) {
  for (pid_t p : pids) kill(p, SIGTERM);
  for (pid_t p : pids) {
    int status = 0;
    for (int i = 0; i < 100; ++i) {
      if (waitpid(p, &status, WNOHANG) == p) break;
      std::this_thread::sleep_for(50ms);
      if (i == 99) {
        kill(p, SIGKILL);
        waitpid(p, &status, 0);
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tunectl: submit controller-tuning jobs, watch them, fetch their results."};
  app.require_subcommand(1);
  cli::DdsOptions dds;
  cli::AddDdsOptions(app, &dds);
  int timeout_s = 10;
  app.add_option("--timeout", timeout_s, "Seconds to wait for the coordinator to answer")->capture_default_str();

  std::string file, job_id, params_out, plot, store_path, log_dir;
  bool wait = false, json = false, quiet = false;
  int workers = 2, threads = 1;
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
  auto* list = app.add_subcommand("list", "List all jobs");
  list->add_flag("--json", json, "As JSON");
  auto* result = app.add_subcommand("result", "Print a finished job's best parameters, metrics and history");
  result->add_option("JOB", job_id, "Job id")->required();
  result->add_flag("--json", json, "As JSON");
  result->add_option("--params-out", params_out, "Write the best parameters in the form quadsim reads");
  auto* cancel = app.add_subcommand("cancel", "Cancel a job");
  cancel->add_option("JOB", job_id, "Job id")->required();
  auto* wk = app.add_subcommand("workers", "List live workers, their capacity and how busy they are");
  auto* run = app.add_subcommand("run", "Start a coordinator and local workers, run one job, print its result");
  run->add_option("FILE", file, "Job file")->required()->check(CLI::ExistingFile);
  run->add_option("--workers", workers, "Local workers to start")->capture_default_str()->check(CLI::Range(1, 64));
  run->add_option("--threads", threads, "Threads per worker")->capture_default_str()->check(CLI::PositiveNumber);
  run->add_option("--store", store_path, "Job store (default: a fresh file under the log directory)");
  run->add_option("--logs", log_dir, "Directory for the processes' logs (default: a temporary one)");
  run->add_flag("--json", json, "Print the result as JSON");
  run->add_option("--params-out", params_out, "Write the best parameters in the form quadsim reads");
  for (auto* sc : {submit, watch, run}) sc->add_flag("--quiet", quiet, "No progress bar");
  for (auto* sc : {submit, result, run}) sc->add_option("--plot", plot, "Write the convergence curve as SVG");
  submit->add_option("--params-out", params_out, "With --wait: write the best parameters for quadsim");
  submit->add_option("--max-wait", wait_limit_s, "With --wait: give up after this many seconds");
  CLI11_PARSE(app, argc, argv);

  const auto timeout = std::chrono::seconds(timeout_s);
  std::vector<pid_t> children;
  try {
    if (*run) {
      // A private domain so that this run meets no other system on the machine.
      if (app.get_option("--domain")->count() == 0) {
        std::random_device rd;
        dds.domain = 100 + rd() % 120;
      }
      if (log_dir.empty()) {
        log_dir = (std::filesystem::temp_directory_path() / ("tunectl-run-" + std::to_string(getpid()))).string();
      }
      std::filesystem::create_directories(log_dir);
      if (store_path.empty()) store_path = log_dir + "/jobs.sqlite";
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
      std::fprintf(stderr, "started a coordinator and %d worker(s) on DDS domain %u (logs in %s)\n", workers,
                   dds.domain, log_dir.c_str());
    }
    cli::ApplyDdsOptions(dds);
    service::Client client(dds.domain);

    if (*submit || *run) {
      const std::string text = jobspec::ReadFile(file);
      // Catch what a local check can: the coordinator validates again and decides.
      jobspec::ToTuningJob(jobspec::ParseJobText(text, file));
      if (!client.Connect(*run ? std::chrono::seconds(30) : timeout)) {
        throw std::runtime_error("no coordinator answered on DDS domain " + std::to_string(dds.domain));
      }
      const std::string id = client.Submit(text);
      if (!client.WaitUntil([&] { return client.Status(id).has_value(); }, timeout)) {
        throw std::runtime_error("the coordinator did not acknowledge job " + id);
      }
      if (*submit && !wait) {
        std::printf("%s\n", id.c_str());
        return 0;
      }
      std::fprintf(stderr, "job %s submitted\n", id.c_str());
      const auto end = Watch(client, id, quiet, std::chrono::milliseconds(static_cast<long long>(wait_limit_s * 1000)));
      int rc = 0;
      if (!end || !transport::IsTerminal(end->state)) {
        std::fprintf(stderr, "job %s did not finish in time\n", id.c_str());
        rc = 1;
      } else if (end->state == JobState::kRejected) {
        std::fprintf(stderr, "job %s rejected: %s\n", id.c_str(), end->message.c_str());
        rc = 2;
      } else if (auto r = client.Result(id)) {
        PrintResult(*r, json, params_out, plot);
        rc = end->state == JobState::kDone ? 0 : 1;
      }
      if (*run) StopAll(children);
      return rc;
    }

    if (!client.Connect(timeout)) {
      std::fprintf(stderr, "tunectl: no coordinator answered on DDS domain %u\n", dds.domain);
      return 1;
    }
    if (*watch) {
      client.WaitUntil([&] { return client.Status(job_id).has_value(); }, timeout);
      if (!client.Status(job_id)) throw std::invalid_argument("job '" + job_id + "' is unknown");
      const auto end = Watch(client, job_id, quiet, std::chrono::hours(24 * 365));
      std::printf("job %s: %s %s\n", job_id.c_str(), transport::JobStateName(end->state), end->message.c_str());
      return end->state == JobState::kDone ? 0 : 1;
    }
    if (*status || *list) {
      std::map<std::string, transport::JobStatusMsg> st = client.statuses();
      if (!job_id.empty()) {
        client.WaitUntil([&] { return client.Status(job_id).has_value(); }, 2s);
        auto s = client.Status(job_id);
        if (!s) throw std::invalid_argument("job '" + job_id + "' is unknown");
        st = {{job_id, *s}};
      }
      if (json) {
        common::JsonWriter w;
        w.BeginArray();
        for (const auto& [id, s] : st) {
          w.BeginObject();
          w.Field("job_id", id).Field("name", s.name).Field("state", transport::JobStateName(s.state));
          w.Field("message", s.message).Field("generation", s.generation).Field("generations", s.generations);
          w.Field("evaluations", s.evaluations).Field("best_f", s.best_f).Field("elapsed_s", s.elapsed_s);
          w.Field("evals_per_s", s.evals_per_s).Field("algorithm", s.algorithm);
          w.EndObject();
        }
        w.EndArray();
        std::cout << w.str() << "\n";
      } else {
        PrintStatusTable(st);
      }
      return 0;
    }
    if (*result) {
      // A finished job's result follows its status; an unfinished one has none to wait for.
      client.WaitUntil(
          [&] {
            auto s = client.Status(job_id);
            return client.Result(job_id).has_value() || (s && !transport::IsTerminal(s->state)) ||
                   (s && s->state == JobState::kRejected);
          },
          3s);
      auto r = client.Result(job_id);
      if (!r) {
        auto s = client.Status(job_id);
        if (!s) throw std::invalid_argument("job '" + job_id + "' is unknown");
        std::fprintf(stderr, "job %s has no result yet (%s %s)\n", job_id.c_str(), transport::JobStateName(s->state),
                     s->message.c_str());
        return 1;
      }
      return PrintResult(*r, json, params_out, plot);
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
      return ended ? 0 : 1;
    }
    if (*wk) {
      std::printf("%-20s %-20s %8s %9s %6s %12s\n", "worker", "host", "threads", "capacity", "busy", "evaluated");
      for (const auto& [id, w] : client.Workers()) {
        std::printf("%-20s %-20s %8u %9u %6u %12llu\n", id.c_str(), w.host.c_str(), w.threads, w.capacity,
                    w.in_flight, static_cast<unsigned long long>(w.evaluated));
      }
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tunectl: %s\n", e.what());
    if (!children.empty()) StopAll(children);
    return 2;
  }
  return 0;
}
