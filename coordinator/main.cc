// coordinator: runs tuning jobs and distributes their evaluations to workers over DDS.
#include <CLI/CLI.hpp>
#include <sys/stat.h>

#include <thread>

#include "cli/dds_options.h"
#include "service/coordinator.h"

int main(int argc, char** argv) {
  CLI::App app{"Tuning coordinator: accepts jobs, runs their optimisers, dispatches evaluations to workers."};
  cli::DdsOptions dds;
  cli::AddDdsOptions(app, &dds);
  service::CoordinatorOptions opt;
  int timeout_ms = static_cast<int>(opt.core.dispatch.request_timeout.count());
  app.add_option("--store", opt.store_path, "SQLite job store (created if missing)")->capture_default_str();
  app.add_option("--request-timeout-ms", timeout_ms, "Reassign a request not answered within this time")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-attempts", opt.core.dispatch.max_attempts,
                 "Failed evaluations of one candidate (each on another worker) before its job fails")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-losses", opt.core.dispatch.max_losses,
                 "Requests of one candidate lost with their workers before its job fails")
      ->capture_default_str()->check(CLI::PositiveNumber);
  int checkpoint_ms = static_cast<int>(opt.core.checkpoint_interval.count());
  app.add_option("--checkpoint-interval-ms", checkpoint_ms,
                 "Store the optimiser's state at most this often (0: after every generation); a crash loses at most "
                 "this much work, which the resumed job does again with the same result")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  int standby_ms = static_cast<int>(opt.standby.count());
  app.add_option("--standby-ms", standby_ms,
                 "If another coordinator serves the domain, wait this long for it to go, then refuse to start")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-jobs", opt.max_active_jobs, "Jobs queued or running at once; more are rejected")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-jobs-per-client", opt.max_jobs_per_client, "Of those, at most this many from one client")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-submission-bytes", opt.max_submission_bytes,
                 "Largest job text accepted; a larger one is rejected before it is stored")
      ->capture_default_str()->check(CLI::PositiveNumber);
  size_t held_mb = opt.core.max_held_bytes >> 20;
  app.add_option("--max-job-memory-mb", held_mb,
                 "What unfinished jobs may hold in memory together (populations and optimiser states, estimated)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  int linger_ms = static_cast<int>(opt.result_linger.count());
  app.add_option("--result-linger-ms", linger_ms,
                 "How long a finished job's result stays published; later it is read from the store on request")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--max-served-results", opt.max_served_results, "Most results published at once")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--max-listed-finished", opt.max_listed_finished,
                 "Statuses of the most recent finished jobs kept published for listings")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  // Tests only (the first N writes of each kind of sample fail, to show that they are tried again):
  // not in --help.
  app.add_option("--fail-writes", opt.fail_writes)->check(CLI::NonNegativeNumber)->group("");
  app.add_option("--audit-fraction", opt.core.audit_fraction,
                 "Share of every generation's candidates scored again by a second worker, besides its best (0-1)")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0));
  bool no_audit = false;
  app.add_flag("--no-audit", no_audit,
               "Trust the workers' scores: no second scoring at all (the replay of each job's best still runs)");
  jobspec::JobLimits& lim = opt.core.limits;
  app.add_option("--max-population", lim.max_population, "Largest population a job may ask for")
      ->capture_default_str();
  app.add_option("--max-scenarios", lim.max_scenarios, "Most scenarios (with held-out ones) per job")
      ->capture_default_str();
  app.add_option("--max-flown-scenarios", lim.max_flown_scenarios,
                 "Most scenarios per job once each uncertainty's plants are drawn (every draw is a flight)")
      ->capture_default_str();
  app.add_option("--max-steps-per-candidate", lim.max_steps_per_candidate,
                 "Most integration steps of one candidate's evaluation, over all scenarios")
      ->capture_default_str();
  app.add_option("--max-job-steps", lim.max_job_steps, "Most integration steps of a whole job")->capture_default_str();
  app.add_option("--max-table-bytes", lim.max_table_bytes,
                 "Most memory of the tables a worker prepares for one job")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  // The store holds every job's text and result: only its owner reads it (0600, journals too).
  umask(077);
  opt.core.audit = !no_audit;
  opt.core.max_held_bytes = held_mb << 20;
  opt.core.dispatch.request_timeout = std::chrono::milliseconds(timeout_ms);
  opt.standby = std::chrono::milliseconds(standby_ms);
  opt.core.checkpoint_interval = std::chrono::milliseconds(checkpoint_ms);
  opt.result_linger = std::chrono::milliseconds(linger_ms);
  opt.domain_id = dds.domain;
  cli::ApplyDdsOptions(dds);
  return cli::ServeUntilSignalled("coordinator", [&](cli::Shutdown& shutdown) {
    service::Coordinator coordinator(opt);
    const auto woken = shutdown.OnStop([&] { coordinator.Wake(); });
    coordinator.Run(shutdown.flag());
  });
}
