// worker: evaluates candidates for the coordinator on a pool of threads.
#include <CLI/CLI.hpp>

#include <thread>

#include "cli/dds_options.h"
#include "service/worker.h"

int main(int argc, char** argv) {
  CLI::App app{"Tuning worker: simulates the candidates the coordinator sends it."};
  cli::DdsOptions dds;
  cli::AddDdsOptions(app, &dds);
  service::WorkerOptions opt;
  opt.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  app.add_option("--id", opt.worker_id, "Worker id (default: host-pid)");
  app.add_option("--threads", opt.threads, "Evaluation threads (default: the CPU count)")->check(CLI::PositiveNumber);
  app.add_option("--capacity", opt.capacity, "Requests accepted at once (default: 2 x threads)");
  app.add_option("--max-table-bytes", opt.max_table_bytes,
                 "Most memory of the tables this worker prepares for one job (a bigger job is refused)")
      ->capture_default_str();
  app.add_option("--pretend-build", opt.pretend_build,
                 "Announce this scoring-build fingerprint instead of the real one (to test how a coordinator "
                 "treats a worker of another build)");
  CLI11_PARSE(app, argc, argv);
  opt.domain_id = dds.domain;
  cli::ApplyDdsOptions(dds);
  return cli::ServeUntilSignalled("worker", [&](cli::Shutdown& shutdown) {
    service::Worker worker(opt);
    const auto woken = shutdown.OnStop([&] { worker.Wake(); });
    worker.Run(shutdown.flag());
  });
}
